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
#include "api/request.h"
#include "api/points.h"
#include "api/handlers.h"
#include "engine/effects.h"
#include "engine/estim/estimate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *flight_json(const api_flight *f)
{
    json_t *j =
        json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "airspeed_m_s", f->airspeed_m_s, "flight_path_deg",
                  f->flight_path_deg, "mass_kg", f->mass_kg, "rotor_rpm", f->rotor_rpm, "altitude_m", f->altitude_m,
                  "isa_offset_k", f->isa_offset_k, "accel_m_s2", f->accel_m_s2, "bank_deg", f->bank_deg);
    if (f->indicated) json_object_set_new(j, "indicated_airspeed_m_s", json_real(f->indicated_m_s));
    json_object_set_new(j, "atmosphere",
                        json_pack("{s:f,s:f,s:f,s:f}", "temperature_k", f->atm.temperature_k, "pressure_pa",
                                  f->atm.pressure_pa, "density_kg_m3", f->atm.density_kg_m3, "sound_speed_m_s",
                                  f->atm.sound_speed_m_s));
    json_object_set_new(j, "trim",
                        json_pack("{s:f,s:f,s:f,s:f,s:f}", "alpha_tpp_deg", f->trim.alpha_tpp * 180 / M_PI,
                                  "load_factor", f->trim.load_factor, "drag_to_weight", f->trim.drag_to_weight,
                                  "hub_force_to_weight", f->trim.hub_force_to_weight, "tip_speed_m_s",
                                  f->trim.tip_speed_m_s));
    return j;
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
static json_t *loo_db_json(const estimate_model *em, const api_point_set *ps, const compute_inputs *in, int *oom)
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
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&in->rotor.r, obs, NOBS, &opt, err, sizeof err);
    int np = ps->np;
    double *q = malloc(sizeof(double) * (size_t)np);
    engine_metrics own[NOBS];
    json_t *pts = json_array();
    if (!q || !pts ||
        (!ws && engine_null_status(err) == ENGINE_ENOMEM)) { /* out of memory (a refused workspace just has no "db") */
        engine_workspace_free(ws);
        free(q);
        json_decref(pts);
        *oom = 1;
        return NULL;
    }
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
        json_t *o =
            json_pack("{s:I,s:f,s:f}", "point_id", (json_int_t)ps->id[i], "bvispl_max_db", mb, "oaspl_max_db", mo);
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
    json_t *o =
        json_pack("{s:s,s:o,s:o}", "mode", estimate_extrap_name((estimate_extrap)mode), "held", held, "trend", trend);
    if (mode == ESTIMATE_EXTRAP_AUTO) {
        json_object_set_new(o, "validated_vertices", json_integer(nv));
        json_object_set_new(o, "vertex_errors", errs);
    } else {
        json_decref(errs);
    }
    return o;
}

static int estimate_params(api_ctx *ctx, compute_inputs *in, int estimator, int extrap, json_t *src, api_response *res)
{
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    int np = effects_param_count();
    api_point_set ps;
    int lrc = api_point_set_load(c, in->model_id, &ps);
    if (lrc == ENGINE_ENOMEM) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (lrc)
        return api_problem(res, API_P_INTERNAL, "model_id", "the points of model %lld could not be read", in->model_id);
    if (ps.n == 0) {
        api_point_set_free(&ps);
        return api_problem(res, API_P_VALIDATION, "model_id", "model %lld has no identified points", in->model_id);
    }
    /* distinct points decide "auto" */
    estimate_model *probe = estimate_fit(ESTIMATE_NEAREST, ps.x, ps.y, ps.n, 4, np, NULL, NULL, 0);
    int distinct = probe ? estimate_npoints(probe) : ps.n;
    estimate_free(probe);
    int method = estimator;
    if (estimator < 0) /* auto */
        method = distinct >= 3 ? ESTIMATE_RBF : distinct == 2 ? ESTIMATE_LINEAR : ESTIMATE_NEAREST;
    estimate_options opt;
    estimate_options_default(&opt);
    opt.loo = 1;
    opt.extrap = extrap;
    char err[256] = "";
    estimate_model *em = estimate_fit((estimate_method)method, ps.x, ps.y, ps.n, 4, np, &opt, err, sizeof err);
    if (!em) {
        api_point_set_free(&ps);
        if (engine_null_status(err) == ENGINE_ENOMEM) return api_engine_problem(res, ENGINE_ENOMEM, "estimator", err);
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
    if (!spread || !clamped) {
        free(spread);
        json_decref(clamped);
        estimate_free(em);
        api_point_set_free(&ps);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    for (int k = 0; k < np; k++) {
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
    json_object_set_new(src, "extrapolation", extrap_json(em, extrap, spread, np));
    {
        int oom = 0;
        json_t *lj = loo_json(em, &ps, spread), *ldb = loo_db_json(em, &ps, in, &oom);
        if (ldb) json_object_set_new(lj, "db", ldb);
        json_object_set_new(src, "loo", lj);
        if (oom || !lj) {
            free(spread);
            estimate_free(em);
            api_point_set_free(&ps);
            return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        }
    }
    free(spread);
    estimate_free(em);
    api_point_set_free(&ps);
    return 0;
}

/* ---- the handler ---- */

/* What the response says about the condition used (merged into it). */
static json_t *condition_source(const api_predict_request *rq)
{
    json_t *src = json_object();
    if (!src) return NULL;
    if (rq->isolate >= 0) {
        json_t *rs = json_pack("{s:o}", "condition", api_condition_json(&rq->reference.cond));
        if (rs && rq->reference.is_flight) json_object_set_new(rs, "flight", flight_json(&rq->reference.flight));
        json_object_set_new(src, "reference", rs);
        json_object_set_new(src, "target_condition", api_condition_json(&rq->target.cond));
        json_object_set_new(src, "isolate", json_string(api_governing_names[rq->isolate]));
    }
    if (rq->target.is_flight) json_object_set_new(src, "flight", flight_json(&rq->target.flight));
    json_object_set_new(src, "bank_deg", json_real(rq->bank_deg));
    return src;
}

int api_predict(api_ctx *ctx, const api_request *req, api_response *res)
{
    api_predict_request rq;
    api_invalid e;
    if (api_predict_parse(ctx, req->body, &rq, &e)) {
        api_invalid_problem(res, &e);
        api_predict_request_free(&rq);
        return res->status;
    }
    json_t *src = condition_source(&rq);
    int rc = src ? estimate_params(ctx, &rq.in, rq.estimator, rq.extrap, src, res)
                 : api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (!rc) {
        json_decref(rq.in.source);
        rq.in.source = json_incref(src); /* merged into the response by compute_*_respond */
        if (rq.has_observers) {
            compute_observers_respond(&rq.in, &rq.obs, res);
        } else {
            compute_grid g = {0};
            if (!compute_grid_eval(ctx, &rq.in, &rq.out.grid, &g, res)) compute_grid_respond(&rq.in, &g, &rq.out, res);
            compute_grid_free(&g);
        }
    }
    json_decref(src);
    api_predict_request_free(&rq);
    return res->status;
}
