/* predict.c — POST /predict: estimate the dependent parameters of a stored
 * model at an unmeasured condition and predict its noise (issue 5; seed
 * §3.3-3.4, §5.2-5.3, Appendix B).
 *
 * Request: {model_id, condition | flight, observers[] | hemisphere grid
 * (radius_m, azimuth_step_deg, elevation_step_deg, elevation_min_deg,
 * elevation_max_deg, metric, format), estimator?, samples?, effects?,
 * options?, isolate?, reference?}.
 *
 * flight -> condition: ISO 2533 atmosphere at altitude_m with isa_offset_k
 * (density, sound speed), then trim (eqs. 2.16-2.19) with the model's rotor
 * (radius, solidity b c / (pi R), f_e, cd0), mass, airspeed (true airspeed
 * airspeed_m_s, or indicated_airspeed_m_s taken as equivalent airspeed:
 * V = V_e sqrt(rho0 / rho)), flight path, accel_m_s2 (Q-SAM) and bank_deg
 * (load factor 1 / cos(bank)).
 *
 * Banked flight: observer directions (and the hemisphere grid) are in the
 * flight frame — the hub frame of CONTRACT.md before the roll, x aft along
 * the flight path, z up — and the rotor is rolled by bank_deg about the
 * flight axis (positive = right, i.e. advancing side, down). The engine is
 * evaluated at the hub-frame positions (x, y cos b - z sin b, y sin b +
 * z cos b); responses keep the flight-frame angles and report bank_deg.
 *
 * Estimation: the model's identified points (db_point_list: governing
 * parameters mu, mach_hover, ct, lambda -> params_json) feed the estimator
 * (engine/estimate.h), every registry parameter component-wise (constant ones
 * stay constant). estimator "auto" (default): rbf with 3 or more distinct
 * points, linear with 2, nearest with 1. Estimates are clamped to the
 * registry's bounds (listed in "clamped"). Leave-one-out errors of every
 * parameter that varies across the points are reported ("loo").
 *
 * extrapolation "auto" (default) | "trend" | "hold": outside the convex hull
 * of the points (engine/estimate.h) a parameter either follows the
 * estimator's trend or is held at its value on the hull's boundary; auto
 * decides per parameter by extrapolating to each hull vertex from the other
 * points, and holds when there is nothing to test a trend on (two points).
 * The response's "extrapolation" lists the mode, which varying parameters
 * were held and which followed the trend, and auto's errors at the
 * vertices.
 *
 * isolate (Appendix B): with reference {flight | condition}, the condition
 * used is the reference's, except the named governing parameter, which takes
 * the requested flight's (or condition's) value; the ambient density and
 * sound speed stay the reference's, and alpha_TPP follows from eq. 2.19.
 * So one call per parameter shows the noise change from that parameter
 * alone. */
#include "api/compute.h"
#include "api/formats/interchange.h"
#include "api/points.h"
#include "api/handlers.h"
#include "engine/atmosphere.h"
#include "engine/effects.h"
#include "engine/estim/estimate.h"
#include "engine/trim.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static const char *const governing_names[4] = {"mu", "mach_hover", "ct", "lambda"};

/* ---- flight -> condition ---- */

typedef struct {
    double airspeed_m_s, flight_path_deg, mass_kg, rotor_rpm, altitude_m, isa_offset_k, accel_m_s2, bank_deg;
    int indicated;
    double indicated_m_s;
    atmosphere_state atm;
    trim_result trim;
} predict_flight;

static double rotor_solidity(const engine_rotor *r)
{
    double chord = r->chord_m;
    if (r->nsections > 0) { /* span-weighted mean chord */
        double s = 0, w = 0;
        for (int i = 0; i < r->nsections; i++) s += r->sec_chord_m[i] * r->sec_dr_m[i], w += r->sec_dr_m[i];
        chord = w > 0 ? s / w : 0;
    }
    return r->blades * chord / (M_PI * r->radius_m);
}

static int flight_parse(const json_t *j, const char *path, const engine_rotor *rotor, predict_flight *f,
                        engine_condition *c, api_response *res)
{
    static const char *const known[] = {"airspeed_m_s", "indicated_airspeed_m_s", "flight_path_deg", "mass_kg",
                                        "rotor_rpm", "altitude_m", "isa_offset_k", "accel_m_s2", "bank_deg", NULL};
    memset(f, 0, sizeof *f);
    if (!json_is_object(j)) return api_problem(res, API_P_VALIDATION, path, "%s must be an object", path);
    if (api_only_keys(j, path, known, res)) return res->status;
    int has_tas = json_object_get(j, "airspeed_m_s") != NULL, has_ias = json_object_get(j, "indicated_airspeed_m_s") != NULL;
    char f_as[96];
    snprintf(f_as, sizeof f_as, "%s.airspeed_m_s", path);
    if (has_tas == has_ias)
        return api_problem(res, API_P_VALIDATION, f_as, "%s.flight needs exactly one of airspeed_m_s (true) and "
                           "indicated_airspeed_m_s", path);
    if ((has_tas && api_number(j, "airspeed_m_s", path, 1, 0, 0, 150, &f->airspeed_m_s, res)) ||
        (has_ias && api_number(j, "indicated_airspeed_m_s", path, 1, 0, 0, 150, &f->indicated_m_s, res)) ||
        api_number(j, "flight_path_deg", path, 0, 0, -60, 60, &f->flight_path_deg, res) ||
        api_number(j, "mass_kg", path, 1, 0, 1e-3, 2e5, &f->mass_kg, res) ||
        api_number(j, "rotor_rpm", path, 1, 0, 1, 1e5, &f->rotor_rpm, res) ||
        api_number(j, "altitude_m", path, 0, 0, ATMOSPHERE_BOTTOM_M, ATMOSPHERE_TOP_M, &f->altitude_m, res) ||
        api_number(j, "isa_offset_k", path, 0, 0, -80, 80, &f->isa_offset_k, res) ||
        api_number(j, "accel_m_s2", path, 0, 0, -20, 20, &f->accel_m_s2, res) ||
        api_number(j, "bank_deg", path, 0, 0, -75, 75, &f->bank_deg, res))
        return res->status;
    f->indicated = has_ias;
    char err[256] = "", fld[96];
    snprintf(fld, sizeof fld, "%s.altitude_m", path);
    if (atmosphere_isa(f->altitude_m, f->isa_offset_k, &f->atm, err, sizeof err))
        return api_problem(res, API_P_VALIDATION, fld, "%s", err);
    if (has_ias) f->airspeed_m_s = f->indicated_m_s * sqrt(1.225 / f->atm.density_kg_m3); /* EAS -> TAS */
    trim_flight tf = {f->airspeed_m_s, f->flight_path_deg * M_PI / 180, f->mass_kg, f->rotor_rpm,
                      f->atm.density_kg_m3, f->atm.sound_speed_m_s, rotor->radius_m,
                      rotor->flat_plate_area_m2, rotor_solidity(rotor), rotor->cd0,
                      f->accel_m_s2, f->bank_deg * M_PI / 180};
    if (trim_from_flight(&tf, &f->trim, err, sizeof err))
        return api_problem(res, API_P_VALIDATION, path, "%s: no trim: %s", path, err);
    memset(c, 0, sizeof *c);
    c->mu = f->trim.mu, c->mach_hover = f->trim.mach_hover, c->ct = f->trim.ct, c->lambda = f->trim.lambda;
    c->density_kg_m3 = f->atm.density_kg_m3, c->sound_speed_m_s = f->atm.sound_speed_m_s;
    c->has_alpha_tpp = 1;
    c->alpha_tpp_deg = f->trim.alpha_tpp * 180 / M_PI;
    if (engine_condition_validate(c, err, sizeof err))
        return api_problem(res, API_P_VALIDATION, path, "%s gives a condition out of range: %s", path, err);
    return 0;
}

static json_t *flight_json(const predict_flight *f)
{
    json_t *j = json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "airspeed_m_s", f->airspeed_m_s, "flight_path_deg",
                          f->flight_path_deg, "mass_kg", f->mass_kg, "rotor_rpm", f->rotor_rpm, "altitude_m",
                          f->altitude_m, "isa_offset_k", f->isa_offset_k, "accel_m_s2", f->accel_m_s2, "bank_deg",
                          f->bank_deg);
    if (f->indicated) json_object_set_new(j, "indicated_airspeed_m_s", json_real(f->indicated_m_s));
    json_object_set_new(j, "atmosphere", json_pack("{s:f,s:f,s:f,s:f}", "temperature_k", f->atm.temperature_k,
                                                   "pressure_pa", f->atm.pressure_pa, "density_kg_m3",
                                                   f->atm.density_kg_m3, "sound_speed_m_s", f->atm.sound_speed_m_s));
    json_object_set_new(j, "trim", json_pack("{s:f,s:f,s:f,s:f,s:f}", "alpha_tpp_deg", f->trim.alpha_tpp * 180 / M_PI,
                                             "load_factor", f->trim.load_factor, "drag_to_weight",
                                             f->trim.drag_to_weight, "hub_force_to_weight", f->trim.hub_force_to_weight,
                                             "tip_speed_m_s", f->trim.tip_speed_m_s));
    return j;
}

/* condition or flight member of obj (path "" at the top, "reference" inside). */
static int condition_or_flight(const json_t *obj, const char *prefix, const engine_rotor *rotor, engine_condition *c,
                               predict_flight *f, int *is_flight, api_response *res)
{
    json_t *jc = json_object_get(obj, "condition"), *jf = json_object_get(obj, "flight");
    char pc[64], pf[64];
    snprintf(pc, sizeof pc, "%s%scondition", prefix, *prefix ? "." : "");
    snprintf(pf, sizeof pf, "%s%sflight", prefix, *prefix ? "." : "");
    if ((jc != NULL) == (jf != NULL))
        return api_problem(res, API_P_VALIDATION, jc ? pf : pc, "give exactly one of %s and %s", pc, pf);
    *is_flight = jf != NULL;
    if (jc) return api_condition_parse(jc, pc, c, res);
    return flight_parse(jf, pf, rotor, f, c, res);
}

/* ---- estimation ---- */

static json_t *loo_json(const estimate_model *em, const api_point_set *ps, const double *spread)
{
    const double *loo = estimate_loo(em);
    json_t *rms = json_object(), *per = json_array();
    int np = ps->np;
    for (int k = 0; k < np; k++) {
        double v = estimate_loo_rms(em, k);
        if (spread[k] > 0 && isfinite(v)) json_object_set_new(rms, effects_param_get(k)->name, json_real(v));
    }
    for (int i = 0; loo && i < ps->n; i++) {
        int mi = estimate_point_index(em, i);
        json_t *e = json_object();
        for (int k = 0; k < np; k++) {
            double v = mi >= 0 ? loo[(size_t)mi * np + k] : NAN;
            if (spread[k] > 0 && isfinite(v)) json_object_set_new(e, effects_param_get(k)->name, json_real(v));
        }
        json_t *o = json_pack("{s:I,s:o}", "point_id", (json_int_t)ps->id[i], "errors", e);
        if (ps->label[i][0]) json_object_set_new(o, "label", json_string(ps->label[i]));
        json_array_append_new(per, o);
    }
    const char *how = estimate_get_method(em) == ESTIMATE_RBF ? "closed form (Rippa) at the chosen shape factor"
                                                              : "refit without each point";
    return json_pack("{s:s,s:s,s:o,s:o}", "space", "parameters", "method", how, "rms", rms, "points", per);
}

/* Leave-one-out errors in dB at the observers: for every identified point
 * (at most PREDICT_LOO_DB_POINTS), the model with the parameters the
 * estimator gives there without that point against the model with the
 * point's own, at 24 directions (azimuth 0..330 every 30 deg, 15 and 45 deg
 * below the plane) at 10 R, with the request's ambient; BVISPL and OASPL. */
#define PREDICT_LOO_DB_POINTS 16
static json_t *loo_db_json(const estimate_model *em, const api_point_set *ps, const compute_inputs *in)
{
    const double *loo = estimate_loo(em);
    if (!loo) return NULL;
    enum { NOBS = 24, SAMPLES = 256 };
    engine_observer obs[NOBS];
    double r = 10 * in->rotor.r.radius_m;
    for (int k = 0; k < NOBS; k++) {
        double az = (k % 12) * 30 * M_PI / 180, el = (k < 12 ? 15 : 45) * M_PI / 180;
        obs[k] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
    }
    engine_options opt = in->opt;
    opt.samples = SAMPLES;
    opt.loads = NULL;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&in->rotor.r, obs, NOBS, &opt, err, sizeof err);
    int np = ps->np;
    double *q = malloc(sizeof(double) * (size_t)np);
    engine_metrics own[NOBS];
    json_t *pts = json_array();
    double sb = 0, so = 0;
    int n = 0;
    for (int i = 0; ws && q && i < ps->n && i < PREDICT_LOO_DB_POINTS; i++) {
        int mi = estimate_point_index(em, i);
        if (mi < 0) continue;
        engine_condition c = in->cond;
        c.mu = ps->x[4 * i], c.mach_hover = ps->x[4 * i + 1], c.ct = ps->x[4 * i + 2], c.lambda = ps->x[4 * i + 3];
        c.has_alpha_tpp = 0;
        engine_result rr;
        const double *y = ps->y + (size_t)i * np;
        if (engine_evaluate(ws, &c, y, in->effects, &rr, err, sizeof err)) continue;
        memcpy(own, rr.metrics, sizeof own);
        int ok = 1;
        for (int k = 0; k < np; k++) {
            double v = y[k] + loo[(size_t)mi * np + k];
            const effects_param *d = effects_param_get(k);
            q[k] = !isfinite(v) ? (ok = 0, y[k]) : v < d->lo ? d->lo : v > d->hi ? d->hi : v;
        }
        if (!ok || engine_evaluate(ws, &c, q, in->effects, &rr, err, sizeof err)) continue;
        double mb = 0, mo = 0;
        for (int k = 0; k < NOBS; k++) {
            double db = rr.metrics[k].bvispl_db - own[k].bvispl_db, da = rr.metrics[k].oaspl_db - own[k].oaspl_db;
            mb = fmax(mb, fabs(db)), mo = fmax(mo, fabs(da));
            sb += db * db, so += da * da;
        }
        n += NOBS;
        json_t *o = json_pack("{s:I,s:f,s:f}", "point_id", (json_int_t)ps->id[i], "bvispl_max_db", mb, "oaspl_max_db", mo);
        if (ps->label[i][0]) json_object_set_new(o, "label", json_string(ps->label[i]));
        json_array_append_new(pts, o);
    }
    engine_workspace_free(ws);
    free(q);
    if (!n) {
        json_decref(pts);
        return NULL;
    }
    return json_pack("{s:s,s:f,s:f,s:o}", "observers",
                     "24 directions: azimuth 0..330 every 30 deg, 15 and 45 deg below the plane, at 10 R",
                     "bvispl_rms_db", sqrt(sb / n), "oaspl_rms_db", sqrt(so / n), "points", pts);
}

/* Fits the estimator to the model's points and sets in->params at in->cond;
 * adds estimator, extrapolated, loo, ... to *src. */
/* The response's "extrapolation" object (parameters that vary only). */
static json_t *extrap_json(const estimate_model *em, int mode, const double *spread, int np)
{
    json_t *held = json_array(), *trend = json_array(), *errs = json_object();
    int nv = 0;
    for (int k = 0; k < np; k++) {
        if (!(spread[k] > 0)) continue;
        const char *name = effects_param_get(k)->name;
        json_array_append_new(estimate_extrap_hold(em, k) ? held : trend, json_string(name));
        double et, eh;
        nv = estimate_extrap_errors(em, k, &et, &eh);
        if (nv && isfinite(et) && isfinite(eh))
            json_object_set_new(errs, name, json_pack("{s:f,s:f}", "trend_rms", et, "hold_rms", eh));
    }
    json_t *o = json_pack("{s:s,s:o,s:o}", "mode", estimate_extrap_name((estimate_extrap)mode), "held", held, "trend",
                          trend);
    if (mode == ESTIMATE_EXTRAP_AUTO) {
        json_object_set_new(o, "validated_vertices", json_integer(nv));
        json_object_set_new(o, "vertex_errors", errs);
    } else {
        json_decref(errs);
    }
    return o;
}

static int estimate_params(api_ctx *ctx, compute_inputs *in, const char *estimator, int extrap, json_t *src,
                           api_response *res)
{
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    int np = effects_param_count();
    api_point_set ps;
    if (api_point_set_load(c, in->model_id, &ps))
        return api_problem(res, API_P_INTERNAL, "model_id", "the points of model %lld could not be read", in->model_id);
    if (ps.n == 0) {
        api_point_set_free(&ps);
        return api_problem(res, API_P_VALIDATION, "model_id", "model %lld has no identified points", in->model_id);
    }
    /* distinct points decide "auto" */
    estimate_model *probe = estimate_fit(ESTIMATE_NEAREST, ps.x, ps.y, ps.n, 4, np, NULL, NULL, 0);
    int distinct = probe ? estimate_npoints(probe) : ps.n;
    estimate_free(probe);
    int method = ESTIMATE_RBF;
    if (!estimator || strcmp(estimator, "auto") == 0)
        method = distinct >= 3 ? ESTIMATE_RBF : distinct == 2 ? ESTIMATE_LINEAR : ESTIMATE_NEAREST;
    else
        method = estimate_method_find(estimator);
    estimate_options opt;
    estimate_options_default(&opt);
    opt.loo = 1;
    opt.extrap = extrap;
    char err[256] = "";
    estimate_model *em = estimate_fit((estimate_method)method, ps.x, ps.y, ps.n, 4, np, &opt, err, sizeof err);
    if (!em) {
        api_point_set_free(&ps);
        return api_problem(res, API_P_VALIDATION, "estimator", "the %s estimator failed on model %lld: %s",
                           estimate_method_name((estimate_method)method), in->model_id, err);
    }
    double g[4] = {in->cond.mu, in->cond.mach_hover, in->cond.ct, in->cond.lambda};
    int extrapolated = 0;
    int rc = estimate_eval(em, g, in->params, &extrapolated, err, sizeof err);
    if (rc) {
        estimate_free(em);
        api_point_set_free(&ps);
        return api_problem(res, API_P_VALIDATION, "condition", "estimation failed: %s", err);
    }
    double *spread = calloc((size_t)np, sizeof(double));
    json_t *clamped = json_array();
    for (int k = 0; k < np && spread; k++) {
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < ps.n; i++) lo = fmin(lo, ps.y[(size_t)i * np + k]), hi = fmax(hi, ps.y[(size_t)i * np + k]);
        spread[k] = hi - lo;
        const effects_param *p = effects_param_get(k);
        if (in->params[k] < p->lo || in->params[k] > p->hi) {
            in->params[k] = in->params[k] < p->lo ? p->lo : p->hi;
            json_array_append_new(clamped, json_string(p->name));
        }
    }
    json_t *pts = json_array();
    for (int i = 0; i < ps.n; i++) {
        json_t *o = json_pack("{s:I,s:f,s:f,s:f,s:f}", "point_id", (json_int_t)ps.id[i], "mu", ps.x[4 * i],
                              "mach_hover", ps.x[4 * i + 1], "ct", ps.x[4 * i + 2], "lambda", ps.x[4 * i + 3]);
        if (ps.label[i][0]) json_object_set_new(o, "label", json_string(ps.label[i]));
        json_array_append_new(pts, o);
    }
    json_object_set_new(src, "estimator", json_string(estimate_method_name((estimate_method)method)));
    json_object_set_new(src, "extrapolated", json_boolean(extrapolated));
    json_object_set_new(src, "points", pts);
    json_object_set_new(src, "subspace_dim", json_integer(estimate_subspace_dim(em)));
    if (method == ESTIMATE_RBF) json_object_set_new(src, "rbf_shape_factor", json_real(estimate_rbf_shape(em)));
    json_object_set_new(src, "clamped", clamped);
    if (spread) json_object_set_new(src, "extrapolation", extrap_json(em, extrap, spread, np));
    if (spread) {
        json_t *lj = loo_json(em, &ps, spread), *ldb = loo_db_json(em, &ps, in);
        if (ldb) json_object_set_new(lj, "db", ldb);
        json_object_set_new(src, "loo", lj);
    }
    free(spread);
    estimate_free(em);
    api_point_set_free(&ps);
    return 0;
}

/* A level-frame observer seen from the hub frame of a rotor rolled by
 * bank_rad about the flight axis (as compute_grid_eval does for grids). */
static void bank_rotate(double bank_rad, engine_observer *o)
{
    double y = o->y_m, z = o->z_m, cb = cos(bank_rad), sb = sin(bank_rad);
    o->y_m = y * cb - z * sb;
    o->z_m = y * sb + z * cb;
}

/* ---- the handler ---- */

static const char *const grid_keys[] = {"radius_m", "azimuth_step_deg", "elevation_step_deg", "elevation_min_deg",
                                        "elevation_max_deg", "metric", "format", NULL};

static int has_grid_keys(const json_t *b)
{
    for (int i = 0; grid_keys[i]; i++)
        if (json_object_get(b, grid_keys[i])) return 1;
    return 0;
}

static int parse_request(api_ctx *ctx, const json_t *b, compute_inputs *in, json_t *src, double *bank_deg,
                         api_response *res)
{
    static const char *const known[] = {"model_id", "condition", "flight", "observers", "radius_m",
                                        "azimuth_step_deg", "elevation_step_deg", "elevation_min_deg",
                                        "elevation_max_deg", "metric", "format", "estimator", "samples", "effects",
                                        "options", "isolate", "reference", "params", "extrapolation", NULL};
    if (!json_is_object(b)) return api_problem(res, API_P_VALIDATION, NULL, "the request body must be a JSON object");
    if (api_only_keys(b, "", known, res)) return res->status;
    json_t *mid = json_object_get(b, "model_id");
    if (!json_is_integer(mid) || json_integer_value(mid) <= 0)
        return api_problem(res, API_P_VALIDATION, "model_id", "model_id (a positive integer) is required");
    json_t *est = json_object_get(b, "estimator");
    const char *estimator = json_string_value(est);
    if (est && (!estimator || (strcmp(estimator, "auto") && estimate_method_find(estimator) < 0)))
        return api_problem(res, API_P_VALIDATION, "estimator",
                           "estimator must be one of auto, nearest, linear, rbf, neural");
    json_t *xj = json_object_get(b, "extrapolation");
    int extrap = xj ? estimate_extrap_find(json_string_value(xj)) : ESTIMATE_EXTRAP_AUTO;
    if (extrap < 0)
        return api_problem(res, API_P_VALIDATION, "extrapolation", "extrapolation must be one of auto, trend, hold");
    json_t *obs = json_object_get(b, "observers");
    if (obs && has_grid_keys(b))
        return api_problem(res, API_P_VALIDATION, "observers", "give observers or a hemisphere grid, not both");
    if (compute_inputs_init(in, res) || compute_inputs_model(ctx, json_integer_value(mid), in, res))
        return res->status;
    engine_condition cond, ref;
    predict_flight fl, rf;
    int is_flight = 0, ref_flight = 0;
    if (condition_or_flight(b, "", &in->rotor.r, &cond, &fl, &is_flight, res)) return res->status;
    *bank_deg = is_flight ? fl.bank_deg : 0;
    json_t *iso = json_object_get(b, "isolate"), *rj = json_object_get(b, "reference");
    if (iso || rj) {
        const char *name = json_string_value(iso);
        int which = -1;
        for (int k = 0; name && k < 4; k++)
            if (strcmp(name, governing_names[k]) == 0) which = k;
        if (which < 0)
            return api_problem(res, API_P_VALIDATION, "isolate", "isolate must be one of mu, mach_hover, ct, lambda "
                               "(and comes with a reference)");
        if (!json_is_object(rj))
            return api_problem(res, API_P_VALIDATION, "reference", "isolate needs a reference {flight | condition}");
        static const char *const rknown[] = {"condition", "flight", NULL};
        if (api_only_keys(rj, "reference", rknown, res) ||
            condition_or_flight(rj, "reference", &in->rotor.r, &ref, &rf, &ref_flight, res))
            return res->status;
        json_t *rs = json_pack("{s:o}", "condition", compute_condition_json(&ref));
        if (ref_flight) json_object_set_new(rs, "flight", flight_json(&rf));
        json_object_set_new(src, "reference", rs);
        json_object_set_new(src, "target_condition", compute_condition_json(&cond));
        json_object_set_new(src, "isolate", json_string(governing_names[which]));
        double *gv[4] = {&ref.mu, &ref.mach_hover, &ref.ct, &ref.lambda};
        const double tv[4] = {cond.mu, cond.mach_hover, cond.ct, cond.lambda};
        *gv[which] = tv[which];
        ref.has_alpha_tpp = 0; /* eq. 2.19 from the mixed governing parameters */
        char err[256];
        if (engine_condition_validate(&ref, err, sizeof err))
            return api_problem(res, API_P_VALIDATION, "isolate", "the isolated condition is invalid: %s", err);
        cond = ref;
        *bank_deg = ref_flight ? rf.bank_deg : 0;
    }
    if (is_flight) json_object_set_new(src, "flight", flight_json(&fl));
    json_object_set_new(src, "bank_deg", json_real(*bank_deg));
    in->cond = cond;
    if (json_object_get(b, "params"))
        return api_problem(res, API_P_VALIDATION, "params", "/predict estimates params; use /timehistory to give them");
    if (compute_inputs_overrides(b, in, res)) return res->status;
    return estimate_params(ctx, in, estimator, extrap, src, res);
}

int api_predict(api_ctx *ctx, const api_request *req, api_response *res)
{
    const json_t *b = req->body;
    compute_inputs in;
    memset(&in, 0, sizeof in);
    json_t *src = json_object();
    double bank_deg = 0;
    int rc = parse_request(ctx, b, &in, src, &bank_deg, res);
    if (!rc) {
        json_decref(in.source);
        in.source = json_incref(src); /* merged into the response by compute_*_respond */
    }
    const double bank = bank_deg * M_PI / 180;
    if (!rc && json_object_get(b, "observers")) {
        api_observers obs = {0};
        if (!api_observers_parse(json_object_get(b, "observers"), "observers", &obs, res)) {
            for (int i = 0; i < obs.n; i++) bank_rotate(bank, &obs.xyz[i]);
            compute_observers_respond(&in, &obs, res);
        }
        api_observers_free(&obs);
    } else if (!rc) {
        compute_grid_spec spec;
        compute_grid g = {0};
        const char *format = json_string_value(json_object_get(b, "format"));
        if (!json_object_get(b, "samples")) in.opt.samples = 512;
        rc = compute_check_metric_format(b, res) || compute_grid_parse(b, 10 * in.rotor.r.radius_m, &spec, res);
        if (!rc) {
            spec.want_harmonics = compute_format_needs_harmonics(format);
            if (spec.want_harmonics) rc = api_interchange_grid_spec(format, b, &spec, res);
            spec.bank_rad = bank;
        }
        if (!rc) rc = compute_grid_eval(ctx, &in, &spec, &g, res);
        if (!rc) compute_grid_respond(&in, &g, b, res);
        compute_grid_free(&g);
    }
    json_decref(src);
    compute_inputs_free(&in);
    return res->status;
}
