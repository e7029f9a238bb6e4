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
 * Known inputs (issue 15, effects_input): condition.inputs or flight.inputs,
 * parsed alike (api_inputs_parse_v, the range refusals by
 * api_condition_check_v: 422 naming the field); they travel in the
 * condition used to the estimator (a feature where the model's points vary
 * in them) and to the engine. With isolate the condition used is the
 * reference's, so are its inputs.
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
 * points, linear with 2, nearest with 1. The fit and its reports are made
 * once per model version, estimator and extrapolation and kept in memory and
 * in the store (issue 17, "the fit" below); a request evaluates it and
 * validates all it can before (predict_precheck). Estimates are clamped to the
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
#include "api/predict.h"
#include "api/handlers.h"
#include "engine/effects.h"
#include "engine/estim/estimate.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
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
 * below the plane) at 10 R, with in's ambient, effects and options (the fit's
 * report passes ISA sea level, the model's effects, the default options);
 * BVISPL and OASPL. */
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
        memcpy(c.inputs, ps->in[i], sizeof c.inputs); /* the point's own known inputs */
        memcpy(c.input_given, ps->given[i], sizeof c.input_given);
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
    return json_pack(
        "{s:s,s:f,s:f,s:o}", "observers",
        "24 directions: azimuth 0..330 every 30 deg, 15 and 45 deg below the plane, at 10 R; ISA sea level, "
        "the model's effects",
        "bvispl_rms_db", sqrt(sb / n), "oaspl_rms_db", sqrt(so / n), "points", pts);
}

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

/* ---- the fit, once per model version and estimator ----
 *
 * A fit is the estimator fitted to a model's points (estimate_model) and
 * what the answer reports about it that does not depend on the request:
 * the points, the subspace, the shape factor, the extrapolation choice and
 * the leave-one-out report (in parameter space and in dB). It is computed
 * once per (store, model, version of its points, estimator asked,
 * extrapolation) and kept twice: in memory (predict_cache, a small LRU under
 * a mutex; entries are reference counted, so one dropped while a request
 * still evaluates it is freed by that request) and in the store
 * (db_fit_put: the report and what rebuilds the estimator without its
 * refits — the resolved method, the RBF shape factor and the held outputs;
 * a rebuilt fit evaluates bit for bit as the original, estimate.h). A change
 * of the model's points raises its version (db/db_schema.c), so an old fit
 * is never found again; the memory entries of older versions are dropped on
 * the next lookup of the model. */

#define PREDICT_CACHE_MAX  16
#define PREDICT_FIT_FORMAT 1 /* of the stored fit_json */

typedef struct {
    /* key */
    const db_store *store;
    char *store_path, *created_at;
    long long model_id, version;
    int estimator, extrap, np;          /* estimator as asked (-1 auto) */
    int nvary, vary[ENGINE_MAX_INPUTS]; /* the inputs that are features (api_point_set) */
    /* the fit */
    int method;
    estimate_model *em;
    json_t *report;
    int refs, dropped;
    unsigned long used;
} predict_fit;

static pthread_mutex_t cache_mu = PTHREAD_MUTEX_INITIALIZER;
static predict_fit *cache[PREDICT_CACHE_MAX];
static unsigned long cache_clock;
static atomic_long n_estimations, n_fits, n_store_loads;

long api_predict_estimations(void) { return atomic_load(&n_estimations); }
long api_predict_fits(void) { return atomic_load(&n_fits); }
long api_predict_store_loads(void) { return atomic_load(&n_store_loads); }

static void fit_free(predict_fit *f)
{
    if (!f) return;
    estimate_free(f->em);
    json_decref(f->report);
    free(f->store_path);
    free(f->created_at);
    free(f);
}

static int same_model(const predict_fit *f, const predict_fit *k)
{
    return f->store == k->store && f->model_id == k->model_id && strcmp(f->store_path, k->store_path) == 0 &&
           strcmp(f->created_at, k->created_at) == 0;
}

static int same_key(const predict_fit *f, const predict_fit *k)
{
    return same_model(f, k) && f->version == k->version && f->estimator == k->estimator && f->extrap == k->extrap &&
           f->np == k->np;
}

/* Under cache_mu: takes entry i out of the cache. */
static void cache_drop(int i)
{
    predict_fit *f = cache[i];
    cache[i] = NULL;
    if (!f) return;
    if (f->refs)
        f->dropped = 1; /* its last user frees it */
    else
        fit_free(f);
}

/* The cached fit of key k (a reference the caller releases), or NULL; drops
 * the entries of the same model at other versions or registries. */
static predict_fit *cache_get(const predict_fit *k)
{
    predict_fit *hit = NULL;
    pthread_mutex_lock(&cache_mu);
    for (int i = 0; i < PREDICT_CACHE_MAX; i++) {
        predict_fit *f = cache[i];
        if (!f || !same_model(f, k)) continue;
        if (same_key(f, k)) {
            hit = f;
            f->refs++;
            f->used = ++cache_clock;
        } else if (f->version != k->version || f->np != k->np) {
            cache_drop(i);
        }
    }
    pthread_mutex_unlock(&cache_mu);
    return hit;
}

/* Puts f in the cache (the least recently used free entry makes room) and
 * returns the fit to use, referenced: f, or an equal one another request
 * cached first (f is then freed). A full cache of fits in use leaves f out
 * (dropped: freed at its release). */
static predict_fit *cache_put(predict_fit *f)
{
    pthread_mutex_lock(&cache_mu);
    int slot = -1;
    for (int i = 0; i < PREDICT_CACHE_MAX; i++) {
        predict_fit *c = cache[i];
        if (c && same_key(c, f)) {
            c->refs++;
            c->used = ++cache_clock;
            pthread_mutex_unlock(&cache_mu);
            fit_free(f);
            return c;
        }
        if (!c) {
            if (slot < 0 || cache[slot]) slot = i;
        } else if (!c->refs && (slot < 0 || (cache[slot] && c->used < cache[slot]->used))) {
            slot = i;
        }
    }
    f->refs = 1;
    f->used = ++cache_clock;
    if (slot >= 0) {
        cache_drop(slot);
        cache[slot] = f;
    } else {
        f->dropped = 1;
    }
    pthread_mutex_unlock(&cache_mu);
    return f;
}

static void fit_release(predict_fit *f)
{
    if (!f) return;
    pthread_mutex_lock(&cache_mu);
    int last = --f->refs == 0 && f->dropped;
    pthread_mutex_unlock(&cache_mu);
    if (last) fit_free(f);
}

void api_predict_cache_clear(void)
{
    pthread_mutex_lock(&cache_mu);
    for (int i = 0; i < PREDICT_CACHE_MAX; i++) cache_drop(i);
    pthread_mutex_unlock(&cache_mu);
}

int api_predict_forget(api_ctx *ctx, long long model_id)
{
    pthread_mutex_lock(&cache_mu);
    for (int i = 0; i < PREDICT_CACHE_MAX; i++)
        if (cache[i] && cache[i]->model_id == model_id) cache_drop(i);
    pthread_mutex_unlock(&cache_mu);
    db_conn *c = ctx && ctx->store ? db_conn_get(ctx->store, NULL, 0) : NULL;
    return c ? db_fit_delete(c, model_id) : DB_EIO;
}

static const char *estimator_key(int estimator)
{
    return estimator < 0 ? "auto" : estimate_method_name((estimate_method)estimator);
}

/* The report's members of a fit: points, subspace_dim, rbf_shape_factor,
 * extrapolation, loo (with its "db" from loo_db_json at the reference
 * ambient, the model's effects and the engine's default options). */
static json_t *fit_report(api_ctx *ctx, const predict_fit *f, const api_point_set *ps, int *oom)
{
    int np = ps->np;
    double *spread = calloc((size_t)np, sizeof(double));
    json_t *r = json_object(), *pts = json_array();
    if (!spread || !r || !pts) {
        free(spread), json_decref(r), json_decref(pts);
        *oom = 1;
        return NULL;
    }
    for (int k = 0; k < np; k++) {
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < ps->n; i++)
            lo = fmin(lo, ps->y[(size_t)i * np + k]), hi = fmax(hi, ps->y[(size_t)i * np + k]);
        spread[k] = hi - lo;
    }
    for (int i = 0; i < ps->n; i++) {
        json_t *o = json_pack("{s:I,s:f,s:f,s:f,s:f}", "point_id", (json_int_t)ps->id[i], "mu", ps->x[4 * i],
                              "mach_hover", ps->x[4 * i + 1], "ct", ps->x[4 * i + 2], "lambda", ps->x[4 * i + 3]);
        if (o && ps->label[i][0]) json_object_set_new(o, "label", json_string(ps->label[i]));
        engine_condition pc = {0};
        memcpy(pc.inputs, ps->in[i], sizeof pc.inputs);
        memcpy(pc.input_given, ps->given[i], sizeof pc.input_given);
        if (o && api_inputs_given(&pc)) json_object_set_new(o, "inputs", api_inputs_json(&pc));
        json_array_append_new(pts, o);
    }
    json_object_set_new(r, "points", pts);
    if (ps->nvary) { /* the inputs the estimator interpolates in, beyond the governing parameters */
        json_t *fi = json_array();
        for (int v = 0; v < ps->nvary; v++)
            json_array_append_new(fi, json_string(effects_input_get(ps->vary[v])->name));
        json_object_set_new(r, "input_features", fi);
    }
    json_object_set_new(r, "subspace_dim", json_integer(estimate_subspace_dim(f->em)));
    if (f->method == ESTIMATE_RBF) json_object_set_new(r, "rbf_shape_factor", json_real(estimate_rbf_shape(f->em)));
    json_object_set_new(r, "extrapolation", extrap_json(f->em, f->extrap, spread, np));
    /* The dB report does not depend on the request: the model's own effects,
     * the engine's default options, the ISA sea-level ambient. */
    compute_inputs ref;
    api_invalid e;
    json_t *lj = loo_json(f->em, ps, spread);
    if (compute_inputs_init(&ref, &e) || compute_inputs_model(ctx, f->model_id, &ref, &e)) {
        *oom = 1; /* the model was read a moment ago: only memory or the store fails here (503) */
    } else {
        atmosphere_state isa;
        if (!atmosphere_isa(0, 0, &isa, NULL, 0)) {
            ref.cond.density_kg_m3 = isa.density_kg_m3;
            ref.cond.sound_speed_m_s = isa.sound_speed_m_s;
            json_t *ldb = loo_db_json(f->em, ps, &ref, oom);
            if (ldb && lj)
                json_object_set_new(lj, "db", ldb);
            else
                json_decref(ldb);
        }
    }
    compute_inputs_free(&ref);
    json_object_set_new(r, "loo", lj);
    free(spread);
    if (!lj || *oom) {
        json_decref(r);
        *oom = 1;
        return NULL;
    }
    return r;
}

/* What the store keeps of a fit: enough to rebuild the estimator without
 * its refits (estimate.h: rbf_eps, hold) and the report. */
static char *fit_store_json(const predict_fit *f)
{
    json_t *hold = json_array();
    for (int k = 0; hold && k < f->np; k++) json_array_append_new(hold, json_integer(estimate_extrap_hold(f->em, k)));
    json_t *j = json_pack("{s:i,s:s,s:i,s:f,s:o,s:O}", "format", PREDICT_FIT_FORMAT, "method",
                          estimate_method_name((estimate_method)f->method), "np", f->np, "rbf_eps",
                          estimate_rbf_shape(f->em), "hold", hold, "report", f->report);
    char *s = j ? json_dumps(j, JSON_COMPACT) : NULL;
    json_decref(j);
    return s;
}

/* The estimator of a stored fit rebuilt on the points (no refits), or
 * nothing (0 without an error: the stored fit does not fit these points or
 * this program and is computed again). */
static int fit_from_store(predict_fit *f, const char *text, const api_point_set *ps, char *err, size_t errn)
{
    json_t *j = json_loads(text, 0, NULL), *hold = json_object_get(j, "hold"), *report = json_object_get(j, "report");
    int method = estimate_method_find(json_string_value(json_object_get(j, "method")));
    if (!j || json_integer_value(json_object_get(j, "format")) != PREDICT_FIT_FORMAT || method < 0 ||
        json_integer_value(json_object_get(j, "np")) != f->np || json_array_size(hold) != (size_t)f->np ||
        !json_is_object(report) || json_array_size(json_object_get(report, "points")) != (size_t)ps->n) {
        json_decref(j);
        return 0;
    }
    unsigned char *h = malloc((size_t)f->np);
    if (!h) {
        json_decref(j);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    }
    for (int k = 0; k < f->np; k++) h[k] = json_integer_value(json_array_get(hold, (size_t)k)) != 0;
    estimate_options opt;
    estimate_options_default(&opt);
    opt.extrap = f->extrap;
    opt.rbf_eps = json_number_value(json_object_get(j, "rbf_eps"));
    opt.hold = h;
    f->em = estimate_fit((estimate_method)method, ps->xf, ps->y, ps->n, ps->dim, f->np, &opt, err, errn);
    free(h);
    if (f->em) {
        f->method = method;
        f->report = json_incref(report);
    }
    json_decref(j);
    return f->em ? 0 : engine_null_status(err) == ENGINE_ENOMEM ? ENGINE_ENOMEM : 0;
}

/* The fit of the request's model and estimator (referenced; fit_release),
 * or NULL with the problem in res. */
static predict_fit *fit_get(api_ctx *ctx, const compute_inputs *in, int estimator, int extrap, api_response *res)
{
    db_conn *c = api_conn(ctx, res);
    if (!c) return NULL;
    predict_fit *k = calloc(1, sizeof *k);
    if (!k) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory"), NULL;
    k->store = ctx->store, k->model_id = in->model_id, k->estimator = estimator, k->extrap = extrap;
    k->np = effects_param_count();
    int64_t version = 0;
    int vrc = db_model_version(c, in->model_id, &version, &k->created_at);
    k->version = version;
    k->store_path = strdup(db_store_path(ctx->store) ? db_store_path(ctx->store) : "");
    if (vrc == DB_ENOTFOUND) {
        fit_free(k);
        return api_problem(res, API_P_NOT_FOUND, "model_id", "no model %lld", in->model_id), NULL;
    }
    if (vrc || !k->created_at || !k->store_path) {
        fit_free(k);
        return api_problem(res, vrc == DB_EIO || !vrc ? API_P_UNAVAILABLE : API_P_INTERNAL, "model_id",
                           "model %lld cannot be read now", in->model_id),
               NULL;
    }
    predict_fit *hit = cache_get(k);
    if (hit) {
        fit_free(k);
        return hit;
    }
    api_point_set ps;
    int lrc = api_point_set_load(c, in->model_id, &ps);
    if (lrc) {
        fit_free(k);
        if (lrc == ENGINE_ENOMEM) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory"), NULL;
        return api_problem(res, API_P_INTERNAL, "model_id", "the points of model %lld could not be read", in->model_id),
               NULL;
    }
    if (ps.n == 0) {
        api_point_set_free(&ps);
        fit_free(k);
        return api_problem(res, API_P_VALIDATION, "model_id", "model %lld has no identified points", in->model_id),
               NULL;
    }
    if (ps.dim > ESTIMATE_MAX_DIM) {
        int nv = ps.nvary;
        api_point_set_free(&ps);
        fit_free(k);
        return api_problem(res, API_P_VALIDATION, "model_id",
                           "model %lld's points vary in %d known inputs; the estimators take at most %d besides the "
                           "four governing parameters",
                           in->model_id, nv, ESTIMATE_MAX_DIM - 4),
               NULL;
    }
    k->nvary = ps.nvary; /* the query's features (kept with the cached fit) */
    memcpy(k->vary, ps.vary, sizeof k->vary);
    char err[256] = "";
    /* the store's fit of this version, if there is one */
    char *stored = NULL;
    if (db_fit_get(c, in->model_id, k->version, estimator_key(estimator), estimate_extrap_name((estimate_extrap)extrap),
                   &stored) == DB_OK &&
        stored) {
        int src = fit_from_store(k, stored, &ps, err, sizeof err);
        free(stored);
        if (src == ENGINE_ENOMEM) {
            api_point_set_free(&ps);
            fit_free(k);
            return api_engine_problem(res, ENGINE_ENOMEM, "estimator", err), NULL;
        }
        if (k->em) {
            atomic_fetch_add(&n_store_loads, 1);
            api_point_set_free(&ps);
            return cache_put(k);
        }
    }
    /* computed: distinct points decide "auto" */
    estimate_model *probe = estimate_fit(ESTIMATE_NEAREST, ps.xf, ps.y, ps.n, ps.dim, k->np, NULL, NULL, 0);
    int distinct = probe ? estimate_npoints(probe) : ps.n;
    estimate_free(probe);
    int method = estimator;
    if (estimator < 0) method = distinct >= 3 ? ESTIMATE_RBF : distinct == 2 ? ESTIMATE_LINEAR : ESTIMATE_NEAREST;
    estimate_options opt;
    estimate_options_default(&opt);
    opt.loo = 1;
    opt.extrap = extrap;
    k->method = method;
    k->em = estimate_fit((estimate_method)method, ps.xf, ps.y, ps.n, ps.dim, k->np, &opt, err, sizeof err);
    if (!k->em) {
        api_point_set_free(&ps);
        fit_free(k);
        if (engine_null_status(err) == ENGINE_ENOMEM)
            return api_engine_problem(res, ENGINE_ENOMEM, "estimator", err), NULL;
        return api_problem(res, API_P_VALIDATION, "estimator", "the %s estimator failed on model %lld: %s",
                           estimate_method_name((estimate_method)method), in->model_id, err),
               NULL;
    }
    /* What is kept must be whole: a value jansson could not allocate
     * anywhere in the report (or earlier in this request) answers 503 and
     * keeps nothing. */
    int oom = api_json_oom_take();
    k->report = fit_report(ctx, k, &ps, &oom);
    oom |= api_json_oom_take();
    api_point_set_free(&ps);
    if (!k->report || oom) {
        fit_free(k);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory"), NULL;
    }
    atomic_fetch_add(&n_fits, 1);
    char *text = fit_store_json(k);
    /* A store that cannot keep it (busy, read-only, a newer version) only
     * costs the next process the fit again. */
    if (text)
        db_fit_put(c, in->model_id, k->version, estimator_key(estimator), estimate_extrap_name((estimate_extrap)extrap),
                   text, NULL, 0);
    free(text);
    return cache_put(k);
}

/* Sets in->params at in->cond from the model's fit; adds estimator,
 * extrapolated, clamped and the fit's report to *src. */
static int estimate_params(api_ctx *ctx, compute_inputs *in, int estimator, int extrap, json_t *src, api_response *res)
{
    atomic_fetch_add(&n_estimations, 1);
    predict_fit *f = fit_get(ctx, in, estimator, extrap, res);
    if (!f) return res->status;
    int np = f->np;
    char err[256] = "";
    double g[ESTIMATE_MAX_DIM];
    api_point_features(&in->cond, f->vary, f->nvary, g);
    int extrapolated = 0;
    if (estimate_eval(f->em, g, in->params, &extrapolated, err, sizeof err)) {
        fit_release(f);
        return api_problem(res, API_P_VALIDATION, "condition", "estimation failed: %s", err);
    }
    json_t *clamped = json_array();
    for (int k = 0; k < np; k++) {
        const effects_param *p = effects_param_get(k);
        if (in->params[k] < p->lo || in->params[k] > p->hi) {
            in->params[k] = in->params[k] < p->lo ? p->lo : p->hi;
            json_array_append_new(clamped, json_string(p->name));
        }
    }
    json_t *report = json_deep_copy(f->report);
    json_object_set_new(src, "estimator", json_string(estimate_method_name((estimate_method)f->method)));
    fit_release(f);
    json_object_set_new(src, "extrapolated", json_boolean(extrapolated));
    json_object_set_new(src, "clamped", clamped);
    if (!clamped || !report || json_object_update(src, report)) {
        json_decref(report);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    json_decref(report);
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

/* What the engine would refuse, found before the estimation: the rotor, the
 * options and the observers (or the grid's directions, through a workspace of
 * one of them: the count and finiteness of the rest are the parser's), the
 * condition, and effects that need what the rotor lacks. Only what depends
 * on the estimated parameters is left to the evaluation. */
static int predict_precheck(const api_predict_request *rq, api_response *res)
{
    const compute_inputs *in = &rq->in;
    char err[256] = "";
    if (engine_condition_validate(&in->cond, err, sizeof err))
        return api_problem(res, API_P_VALIDATION, "condition", "the condition is invalid: %s", err);
    if (in->effects[EFFECTS_TAIL_ROTOR] && !in->rotor.r.tail.present)
        return api_problem(res, API_P_VALIDATION, "effects.tail_rotor",
                           "effect tail_rotor needs rotor.tail_rotor geometry (the model's rotor has none)");
    engine_observer one = {rq->out.grid.radius_m, 0, 0};
    const engine_observer *obs = rq->has_observers ? rq->obs.xyz : &one;
    engine_workspace *ws = engine_workspace_alloc(&in->rotor.r, obs, 1, &in->opt, err, sizeof err);
    if (!ws) return api_engine_problem(res, engine_null_status(err), NULL, err);
    engine_workspace_free(ws);
    return 0;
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
    if (predict_precheck(&rq, res)) {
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
