/* diagnose.c — GET /models/{id}/compare and GET /models/{id}/diagnose
 * (api/diagnose.h; issue 6). The model's identified parameters are
 * evaluated on the dataset's conditions by the identification solver
 * (api/identify_core.h), the residual located by engine/signal/signature.h,
 * and the catalogued effects the model lacks screened and confirmed by
 * engine/ident/screen.h. */
#include "api/compare_measure.h"
#include "api/diagnose.h"
#include "api/diagnose_measure.h"
#include "api/handlers.h"
#include "api/metric.h"
#include "api/identify_core.h"
#include "api/plugins.h"
#include "api/rotor_match.h"
#include "engine/effects.h"
#include "engine/ident/screen.h"
#include "engine/signal/signature.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DX_MAX_DIRS 8

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

/* ---- the problem: a model, a dataset, the model's parameters per condition ---- */

typedef struct {
    char label[128];
    double g[4];
    double *params;
} dx_point;

typedef struct {
    long long model_id, dataset_id;
    char mode[32];
    int shared, blades, samples;
    api_rotor rotor;
    unsigned char *effects;
    double p;
    identify_cond *conds;
    int ncond;
    double *params;   /* [ncond][np]: the model's vector at each condition */
    int *point;       /* [ncond] index of the point used */
    double *distance; /* [ncond] scaled distance to it (0: identified there) */
    dx_point *points;
    int npoints;
    int search[SCREEN_MAX_SEARCH], nsearch; /* the model's searched (nonlinear) parameters */
    int nsets;                              /* shared: 1 set of all conditions; else one per condition */
    identify_solver **solv;                 /* [nsets] */
    size_t rows;                            /* all conditions' samples */
    double *meas, *model;                   /* [rows] stacked over sets (aligned measurement, model) */
    double noise2;                          /* sum over rows of the noise variance (0: unknown) */
    int has_noise;
    int *oom; /* the handler's flag, set by a report builder whose allocation failed
                                    (the handler then answers 503, not a partial document) */
} dx_problem;

/* Marks P's report as failed for lack of memory; returns 1. */
static int out_of_memory(const dx_problem *P)
{
    if (P->oom) *P->oom = 1;
    return 1;
}

static int set_c0(const dx_problem *P, int s) { return P->shared ? 0 : s; }
static int set_c1(const dx_problem *P, int s) { return P->shared ? P->ncond : s + 1; }
static size_t cond_rows(const identify_cond *C) { return (size_t)C->nobs * (size_t)C->samples; }

static void problem_free(dx_problem *P)
{
    for (int s = 0; P->solv && s < P->nsets; s++) identify_solver_free(P->solv[s]);
    free(P->solv);
    for (int c = 0; P->conds && c < P->ncond; c++) identify_cond_free(&P->conds[c]);
    free(P->conds);
    for (int k = 0; P->points && k < P->npoints; k++) free(P->points[k].params);
    free(P->points);
    free(P->params);
    free(P->point);
    free(P->distance);
    free(P->effects);
    free(P->meas);
    api_rotor_free(&P->rotor);
}

typedef struct {
    dx_problem *P;
    int bad;
} point_ud;

static int point_cb(const db_point_row *r, void *u)
{
    point_ud *ud = u;
    dx_problem *P = ud->P;
    dx_point *np = realloc(P->points, sizeof *np * (size_t)(P->npoints + 1));
    if (!np) return ud->bad = 1;
    P->points = np;
    dx_point *d = &P->points[P->npoints];
    memset(d, 0, sizeof *d);
    snprintf(d->label, sizeof d->label, "%s", r->label ? r->label : "");
    d->g[0] = r->mu;
    d->g[1] = r->mach_hover;
    d->g[2] = r->ct;
    d->g[3] = r->lambda;
    d->params = malloc(sizeof(double) * (size_t)effects_param_count());
    if (!d->params) return ud->bad = 1;
    P->npoints++;
    effects_defaults(d->params, NULL);
    json_t *j = r->params_json ? json_loads(r->params_json, 0, NULL) : NULL;
    api_model_params_prune(j); /* an absent plug-in's parameters (its effect was off: load_model) */
    api_invalid e;             /* stored by the service: known and finite; the swarm's bounds are not the engine's */
    api_params_parse_stored_v(j, "params", d->params, &e);
    json_decref(j);
    return 0;
}

/* The searched parameters from the model's report, or the identification
 * job's default choice for its effects (api/identify_run.c). */
static void model_search(dx_problem *P, const json_t *report)
{
    json_t *list = json_object_get(report, "searched"), *v;
    size_t i;
    json_array_foreach(list, i, v)
    {
        int k = effects_param_index(json_string_value(v));
        if (k >= 0 && P->nsearch < SCREEN_MAX_SEARCH) P->search[P->nsearch++] = k;
    }
    if (list) return;
    int bvi = effects_find("bvi"), wc = effects_find("wake_contraction"), cg = effects_find("core_growth");
    for (int k = 0; k < effects_param_count() && P->nsearch < SCREEN_MAX_SEARCH; k++) {
        const effects_param *d = effects_param_get(k);
        int owner = effects_param_owner(k), take = 0;
        if (d->linear)
            take = 0;
        else if (owner >= 0)
            take = P->effects[owner];
        else if (k <= EFFECTS_P_GAMMA1S) {
            take = P->effects[bvi];
            if (k == EFFECTS_P_D) take = take && P->effects[wc];
            if (k == EFFECTS_P_CV) take = take && P->effects[cg];
        }
        if (take && d->hi > d->lo) P->search[P->nsearch++] = k;
    }
}

static int query_long(const api_request *req, const char *key, long def, long lo, long hi, long *out, api_response *res)
{
    char buf[32];
    *out = def;
    if (!api_arg(req, key, buf, sizeof buf)) return 0;
    char *end;
    long v = strtol(buf, &end, 10);
    if (*end || end == buf || v < lo || v > hi)
        return api_problem(res, API_P_BAD_REQUEST, key, "%s must be an integer in %ld..%ld", key, lo, hi);
    *out = v;
    return 0;
}

static int load_model(db_conn *c, dx_problem *P, api_response *res)
{
    db_model_row m = {0};
    if (db_model_get(c, P->model_id, &m) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "id", "no model %lld", P->model_id);
    snprintf(P->mode, sizeof P->mode, "%s", m.mode ? m.mode : "per_condition");
    P->shared = strcmp(P->mode, "shared") == 0;
    char *rname = NULL, *rjson = NULL;
    json_t *rotor = db_rotor_get(c, m.rotor_id, &rname, &rjson) == DB_OK ? json_loads(rjson, 0, NULL) : NULL;
    json_t *eff = m.effects_json ? json_loads(m.effects_json, 0, NULL) : NULL;
    json_t *rep = m.report_json ? json_loads(m.report_json, 0, NULL) : NULL;
    free(rname);
    free(rjson);
    db_model_clear(&m);
    P->effects = calloc((size_t)effects_count(), 1);
    int rc = 0;
    if (!P->effects)
        rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    else if (!rotor)
        rc = api_problem(res, API_P_INTERNAL, "id", "model %lld has no readable rotor", P->model_id);
    else {
        effects_defaults(NULL, P->effects);
        rc = api_rotor_parse(rotor, "model.rotor", &P->rotor, res) ||
             api_model_effects_parse(eff, rep, P->model_id, P->effects, res);
    }
    json_t *pj = json_object_get(rep, "p");
    P->p = json_is_number(pj) && json_number_value(pj) >= 1 ? json_number_value(pj) : 2.0;
    if (!rc) model_search(P, rep);
    json_decref(rotor);
    json_decref(eff);
    json_decref(rep);
    if (rc) return res->status;
    P->blades = P->rotor.r.blades;
    point_ud ud = {P, 0};
    if (db_point_list(c, P->model_id, point_cb, &ud) != DB_OK || ud.bad)
        return api_problem(res, API_P_INTERNAL, NULL, "cannot read the model's points");
    if (P->npoints == 0)
        return api_problem(res, API_P_VALIDATION, "id", "model %lld has no identified points", P->model_id);
    return 0;
}

/* The point identified at condition C (same label and governing
 * parameters), else the nearest in the metric of /timehistory's model_id. */
static void match_point(dx_problem *P, int c)
{
    const identify_cond *C = &P->conds[c];
    const double g[4] = {C->cond.mu, C->cond.mach_hover, C->cond.ct, C->cond.lambda};
    const double scale[4] = {0.1, 0.1, 0.002, 0.01};
    double best = 1e300;
    int bk = 0;
    for (int k = 0; k < P->npoints; k++) {
        double d = 0;
        for (int i = 0; i < 4; i++) d += pow((g[i] - P->points[k].g[i]) / scale[i], 2);
        d = sqrt(d);
        if (d < 1e-9 && strcmp(P->points[k].label, C->label) == 0)
            d = 0;
        else if (d < 1e-9)
            d = 1e-12; /* same condition, another label: still identified there */
        if (d < best) {
            best = d;
            bk = k;
        }
    }
    P->point[c] = bk;
    P->distance[c] = best < 1e-9 ? 0 : best;
    memcpy(P->params + (size_t)c * (size_t)effects_param_count(), P->points[bk].params,
           sizeof(double) * (size_t)effects_param_count());
}

static int load_dataset(db_conn *c, dx_problem *P, api_response *res)
{
    char *doc = NULL;
    if (db_dataset_get(c, P->dataset_id, &doc) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "dataset", "no dataset %lld", P->dataset_id);
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    json_t *conds = json_object_get(ds, "conditions");
    P->ncond = (int)json_array_size(conds);
    if (!ds || P->ncond == 0) {
        json_decref(ds);
        return api_problem(res, API_P_VALIDATION, "dataset", "dataset %lld has no conditions", P->dataset_id);
    }
    int np = effects_param_count();
    P->conds = calloc((size_t)P->ncond, sizeof *P->conds);
    P->params = calloc((size_t)P->ncond * (size_t)np, sizeof(double));
    P->point = calloc((size_t)P->ncond, sizeof(int));
    P->distance = calloc((size_t)P->ncond, sizeof(double));
    if (!P->conds || !P->params || !P->point || !P->distance) {
        json_decref(ds);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    char err[256] = "";
    for (int k = 0; k < P->ncond; k++) {
        if (identify_cond_load(&P->conds[k], json_array_get(conds, (size_t)k), &P->rotor, NULL, P->samples, err,
                               sizeof err)) {
            json_decref(ds);
            P->ncond = k + 1;
            return api_problem(res, API_P_VALIDATION, "dataset", "dataset %lld: %s", P->dataset_id, err);
        }
        match_point(P, k);
    }
    json_decref(ds);
    return 0;
}

/* Evaluates the model's own parameters on every set (no re-solve), aligning
 * unknown-phase records; stacks measurement and model. */
static int evaluate_model(dx_problem *P, api_response *res)
{
    P->nsets = P->shared ? 1 : P->ncond;
    P->solv = calloc((size_t)P->nsets, sizeof *P->solv);
    P->rows = 0;
    for (int c = 0; c < P->ncond; c++) P->rows += cond_rows(&P->conds[c]);
    P->meas = malloc(sizeof(double) * P->rows * 2);
    if (!P->solv || !P->meas) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    P->model = P->meas + P->rows;
    size_t off = 0;
    for (int s = 0; s < P->nsets; s++) {
        char err[256] = "";
        int c0 = set_c0(P, s), c1 = set_c1(P, s);
        P->solv[s] = identify_solver_alloc(&P->rotor, P->conds + c0, c1 - c0, P->p, P->effects, err, sizeof err);
        if (!P->solv[s]) return api_problem(res, API_P_VALIDATION, "dataset", "cannot evaluate the model: %s", err);
        double e = identify_solver_error(P->solv[s], P->params + (size_t)c0 * (size_t)effects_param_count(), P->effects,
                                         0, 1, NULL);
        if (!isfinite(e))
            return api_problem(res, API_P_VALIDATION, "dataset", "the engine cannot evaluate the model here");
        memcpy(P->meas + off, P->solv[s]->meas, sizeof(double) * P->solv[s]->rows);
        memcpy(P->model + off, P->solv[s]->model, sizeof(double) * P->solv[s]->rows);
        off += P->solv[s]->rows;
    }
    P->noise2 = 0;
    for (int c = 0; c < P->ncond; c++)
        for (int o = 0; o < P->conds[c].nobs; o++) {
            double sg = P->conds[c].noise[o];
            if (sg > 0) P->has_noise = 1;
            P->noise2 += (sg > 0 ? sg * sg : 0) * P->conds[c].samples;
        }
    return 0;
}

static int problem_load(api_ctx *ctx, const api_request *req, dx_problem *P, api_response *res)
{
    P->model_id = api_parse_id(req->id);
    if (!P->model_id) return api_problem(res, API_P_NOT_FOUND, "id", "model id must be a positive integer");
    char buf[32];
    if (!api_arg(req, "dataset", buf, sizeof buf))
        return api_problem(res, API_P_BAD_REQUEST, "dataset", "the query must name a dataset: ?dataset=ID");
    P->dataset_id = api_parse_id(buf);
    if (!P->dataset_id) return api_problem(res, API_P_BAD_REQUEST, "dataset", "dataset must be a positive integer id");
    long samples;
    if (query_long(req, "samples", 0, 16, 4096, &samples, res)) return res->status;
    P->samples = (int)samples;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    if (load_model(c, P, res) || api_rotor_check(c, P->model_id, P->dataset_id, "dataset", res) ||
        load_dataset(c, P, res))
        return res->status;
    return evaluate_model(P, res);
}

/* ---- where the residual sits ---- */

static double m_at(const engine_condition *c) { return c->mach_hover * (1.0 + c->mu); }

/* Band energies (Pa^2, mean square) of x over every observer of every
 * condition: per observer into eo[nobs_total][NBANDS] (may be NULL), total
 * into e[NBANDS]. */
static void band_energy(const dx_problem *P, const double *x, double *eo, double *e)
{
    double amp[4097];
    size_t off = 0, k = 0;
    for (int b = 0; b < SIGNATURE_NBANDS; b++) e[b] = 0;
    for (int c = 0; c < P->ncond; c++) {
        const identify_cond *C = &P->conds[c];
        for (int o = 0; o < C->nobs; o++, k++) {
            double be[SIGNATURE_NBANDS];
            signature_harmonics(x + off + (size_t)o * (size_t)C->samples, C->samples, amp);
            signature_bands(amp, C->samples / 2 + 1, P->blades, be);
            for (int b = 0; b < SIGNATURE_NBANDS; b++) {
                e[b] += be[b];
                if (eo) eo[k * SIGNATURE_NBANDS + (size_t)b] = be[b];
            }
        }
        off += cond_rows(C);
    }
}

static json_t *bands_json(const double *e)
{
    json_t *j = json_object();
    double t = 0;
    for (int b = 0; b < SIGNATURE_NBANDS; b++) t += e[b];
    for (int b = 0; b < SIGNATURE_NBANDS; b++)
        json_object_set_new(j, signature_band_name(b),
                            json_pack("{s:o,s:o}", "energy_pa2", num(e[b]), "share", num(t > 0 ? e[b] / t : 0)));
    return j;
}

/* The band holding most of e; its share into *share. */
static int worst_band(const double *e, double *share)
{
    int wb = 0;
    double t = 0;
    for (int b = 0; b < SIGNATURE_NBANDS; b++) {
        t += e[b];
        if (e[b] > e[wb]) wb = b;
    }
    *share = t > 0 ? e[wb] / t : 0;
    return wb;
}

static double energy(const double *x, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) s += x[i] * x[i];
    return s;
}

/* Mean-square energy of x per direction class (mean over the observers of
 * the class), counts into cnt. */
static void direction_energy(const dx_problem *P, const double *x, double *e, int *cnt)
{
    for (int d = 0; d < SIGNATURE_NDIRS; d++) e[d] = 0, cnt[d] = 0;
    size_t off = 0;
    for (int c = 0; c < P->ncond; c++) {
        const identify_cond *C = &P->conds[c];
        for (int o = 0; o < C->nobs; o++) {
            int in[SIGNATURE_NDIRS];
            signature_directions(C->az[o], C->el[o], in);
            double ms = energy(x + off + (size_t)o * (size_t)C->samples, (size_t)C->samples) / C->samples;
            for (int d = 0; d < SIGNATURE_NDIRS; d++)
                if (in[d]) e[d] += ms, cnt[d]++;
        }
        off += cond_rows(C);
    }
    for (int d = 0; d < SIGNATURE_NDIRS; d++)
        if (cnt[d]) e[d] /= cnt[d];
}

/* The directions where x is strongest: in-plane vs below vs above,
 * advancing vs retreating, ahead vs aft (each the larger of its pair, with
 * the ratio). */
static json_t *directions_json(const dx_problem *P, const double *x, char *words, size_t nw)
{
    double e[SIGNATURE_NDIRS];
    int cnt[SIGNATURE_NDIRS];
    direction_energy(P, x, e, cnt);
    json_t *j = json_object();
    json_t *by = json_object();
    for (int d = 0; d < SIGNATURE_NDIRS; d++)
        if (cnt[d])
            json_object_set_new(by, signature_direction_name(d),
                                json_pack("{s:o,s:i}", "mean_square_pa2", num(e[d]), "observers", cnt[d]));
    json_object_set_new(j, "by_class", by);
    static const int groups[3][3] = {{SIGNATURE_IN_PLANE, SIGNATURE_BELOW, SIGNATURE_ABOVE},
                                     {SIGNATURE_ADVANCING, SIGNATURE_RETREATING, -1},
                                     {SIGNATURE_AHEAD, SIGNATURE_AFT, -1}};
    static const char *const axes[3] = {"plane", "side", "fore_aft"};
    json_t *worst = json_object();
    if (words && nw) words[0] = 0;
    for (int g = 0; g < 3; g++) {
        int best = -1, second = -1;
        for (int i = 0; i < 3 && groups[g][i] >= 0; i++) {
            int d = groups[g][i];
            if (!cnt[d]) continue;
            if (best < 0 || e[d] > e[best])
                second = best, best = d;
            else if (second < 0 || e[d] > e[second])
                second = d;
        }
        if (best < 0 || second < 0) continue; /* the dataset does not contrast this axis */
        double ratio = e[second] > 0 ? e[best] / e[second] : INFINITY;
        json_object_set_new(worst, axes[g],
                            json_pack("{s:s,s:o,s:s}", "worst", signature_direction_name(best), "ratio", num(ratio),
                                      "against", signature_direction_name(second)));
        if (words && ratio > 1.5) {
            size_t len = strlen(words);
            snprintf(words + len, nw - len, "%s%s (%.1fx %s)", len ? ", " : "", signature_direction_name(best),
                     isfinite(ratio) ? ratio : 99.0, signature_direction_name(second));
        }
    }
    json_object_set_new(j, "worst", worst);
    return j;
}

/* ---- compare ---- */

static json_t *metrics_json(const engine_metrics *m)
{
    return json_pack("{s:o,s:o,s:o,s:o,s:o}", "oaspl_db", num(m->oaspl_db), "bvispl_db", num(m->bvispl_db), "lfspl_db",
                     num(m->lfspl_db), "peak_to_peak_pa", num(m->peak_to_peak_pa), "dba", num(m->dba));
}

static json_t *array_json(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(isfinite(x[i]) ? x[i] : 0.0));
    return a;
}

/* the metrics by response key, in api/metric.h's order */
#define metric_of      api_metric_value
#define metric_name(k) (api_metric_table[k].key)

typedef struct {
    engine_metrics meas, model;
    double pnorm, corr, rms_meas;
} dx_obs;

static json_t *observer_json(const dx_problem *P, int c, int o, const double *meas, const double *model,
                             const double *be, dx_obs *out)
{
    const identify_cond *C = &P->conds[c];
    int N = C->samples;
    double *res = malloc(sizeof(double) * (size_t)N), *t = malloc(sizeof(double) * (size_t)N);
    if (!res || !t) {
        free(res);
        free(t);
        memset(out, 0, sizeof *out);
        out_of_memory(P);
        return json_object();
    }
    for (int i = 0; i < N; i++) {
        res[i] = meas[i] - model[i];
        t[i] = C->period_s * i / N;
    }
    fit_report r;
    fit_observer_report_blades(model, meas, N, C->period_s, P->blades, P->p, &r);
    engine_metrics_compute_blades(meas, N, C->period_s, P->blades, &out->meas);
    engine_metrics_compute_blades(model, N, C->period_s, P->blades, &out->model);
    out->pnorm = r.pnorm;
    out->corr = r.corr;
    out->rms_meas = sqrt(energy(meas, (size_t)N) / N);
    int in[SIGNATURE_NDIRS];
    signature_directions(C->az[o], C->el[o], in);
    json_t *dirs = json_array();
    for (int d = 0; d < SIGNATURE_NDIRS; d++)
        if (in[d]) json_array_append_new(dirs, json_string(signature_direction_name(d)));
    json_t *delta = json_object();
    for (int k = 0; k < API_METRIC_COUNT; k++)
        json_object_set_new(delta, metric_name(k), num(metric_of(&out->model, k) - metric_of(&out->meas, k)));
    json_t *j = json_pack("{s:s,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o}", "label", C->olabel[o],
                          "azimuth_deg", num(C->az[o]), "elevation_deg", num(C->el[o]), "radius_m", num(C->r[o]),
                          "directions", dirs, "error", num(r.pnorm), "pnorm_pa", num(r.pnorm), "correlation",
                          num(r.corr), "measured", metrics_json(&out->meas), "modelled", metrics_json(&out->model),
                          "delta", delta, "residual_bands", bands_json(be), "time_s", array_json(t, N), "measured_pa",
                          array_json(meas, N), "modelled_pa", array_json(model, N));
    json_object_set_new(j, "residual_pa", array_json(res, N));
    if (C->noise[o] > 0) json_object_set_new(j, "noise_pa", json_real(C->noise[o]));
    free(res);
    free(t);
    return j;
}

static json_t *condition_json(const engine_condition *c)
{
    return json_pack("{s:o,s:o,s:o,s:o,s:o}", "mu", num(c->mu), "mach_hover", num(c->mach_hover), "ct", num(c->ct),
                     "lambda", num(c->lambda), "m_at", num(m_at(c)));
}

static double governing(const engine_condition *c, int k)
{
    const double v[5] = {c->mu, c->mach_hover, c->ct, c->lambda, m_at(c)};
    return v[k];
}

static const char *const gov_names[5] = {"mu", "mach_hover", "ct", "lambda", "m_at"};

static int varies(const dx_problem *P, int k)
{
    double lo = 1e300, hi = -1e300;
    for (int c = 0; c < P->ncond; c++) {
        double v = governing(&P->conds[c].cond, k);
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
    }
    return P->ncond >= 2 && hi - lo > 1e-9 * (fabs(hi) + fabs(lo) + 1e-30);
}

static json_t *line_json(const signature_line *l)
{
    return json_pack("{s:o,s:o,s:o}", "slope", num(l->slope), "intercept_at_zero", num(l->intercept), "r2", num(l->r2));
}

/* Trends across the conditions of a sweep: each metric against each
 * governing parameter that varies, per observer label present at two or
 * more conditions and for the mean over observers. */
static json_t *trends_json(const dx_problem *P, const dx_obs *ob)
{
    json_t *list = json_array();
    int n = P->ncond;
    double *x = malloc(sizeof(double) * (size_t)n * 3);
    size_t *base = calloc((size_t)n, sizeof(size_t));
    if (!x || !base) {
        free(x);
        free(base);
        out_of_memory(P);
        return list;
    }
    double *ym = x + n, *yd = ym + n;
    for (int c = 1; c < n; c++) base[c] = base[c - 1] + (size_t)P->conds[c - 1].nobs;
    for (int g = 0; g < 5; g++) {
        if (!varies(P, g)) continue;
        for (int k = 0; k < API_METRIC_COUNT; k++) {
            /* observers by the labels of the first condition, then the mean */
            for (int o = -1; o < P->conds[0].nobs; o++) {
                int m = 0;
                for (int c = 0; c < n; c++) {
                    const identify_cond *C = &P->conds[c];
                    double sm = 0, sd = 0;
                    int cnt = 0;
                    for (int q = 0; q < C->nobs; q++) {
                        if (o >= 0 && strcmp(C->olabel[q], P->conds[0].olabel[o])) continue;
                        const dx_obs *d = &ob[base[c] + (size_t)q];
                        double a = metric_of(&d->meas, k), b = metric_of(&d->model, k);
                        if (!isfinite(a) || !isfinite(b)) continue;
                        sm += a, sd += b, cnt++;
                    }
                    if (!cnt) continue;
                    x[m] = governing(&C->cond, g);
                    ym[m] = sm / cnt;
                    yd[m] = sd / cnt;
                    m++;
                }
                signature_line lm, ld;
                if (m < 2 || signature_fit_line(x, ym, m, &lm) || signature_fit_line(x, yd, m, &ld)) continue;
                json_t *t = json_pack("{s:s,s:s,s:s,s:i,s:o,s:o,s:o,s:o}", "metric", metric_name(k), "parameter",
                                      gov_names[g], "observer", o < 0 ? "(mean)" : P->conds[0].olabel[o], "conditions",
                                      m, "measured", line_json(&lm), "modelled", line_json(&ld), "slope_mismatch",
                                      num(ld.slope - lm.slope), "intercept_mismatch", num(ld.intercept - lm.intercept));
                double rel = fabs(lm.slope) > 0 ? (ld.slope - lm.slope) / fabs(lm.slope) : NAN;
                json_object_set_new(t, "relative_slope_mismatch", num(rel));
                json_array_append_new(list, t);
            }
        }
    }
    free(x);
    free(base);
    return list;
}

/* Drift of the per-condition identified parameters against the governing
 * parameters, beside the drift a missing effect would leave: gamma0 rising
 * like 1 / sqrt(1 - M_AT^2) absorbs compressibility (the BVI loads scale
 * with 1 / beta); gamma0 proportional to 1 / C_T is a vortex strength that
 * does not scale with thrust (eq. 2.37 scales Gamma with C_T). */
static json_t *drift_json(const dx_problem *P, char *words, size_t nw)
{
    json_t *list = json_array();
    if (words) words[0] = 0;
    if (P->shared || P->ncond < 3) return list;
    int n = P->ncond, np = effects_param_count();
    double *x = malloc(sizeof(double) * (size_t)n * 2);
    if (!x) {
        out_of_memory(P);
        return list;
    }
    double *y = x + n;
    for (int si = 0; si < P->nsearch; si++) {
        int k = P->search[si];
        for (int c = 0; c < n; c++) y[c] = P->params[(size_t)c * (size_t)np + (size_t)k];
        for (int g = 0; g < 5; g++) {
            if (!varies(P, g)) continue;
            for (int c = 0; c < n; c++) x[c] = governing(&P->conds[c].cond, g);
            signature_line l;
            if (signature_fit_line(x, y, n, &l)) continue;
            json_t *d = json_pack("{s:s,s:s,s:o}", "parameter", effects_param_get(k)->name, "against", gov_names[g],
                                  "line", line_json(&l));
            json_t *shapes = json_array();
            if (k == EFFECTS_P_GAMMA0 && (g == 4 || g == 1)) {
                for (int c = 0; c < n; c++) {
                    double m = governing(&P->conds[c].cond, 4);
                    x[c] = 1.0 / sqrt(fmax(1e-6, 1.0 - m * m));
                }
                signature_line s;
                if (!signature_fit_line(x, y, n, &s)) {
                    json_array_append_new(shapes,
                                          json_pack("{s:s,s:s,s:o,s:o}", "shape", "1/sqrt(1-M_AT^2)", "points_to",
                                                    "compressibility", "r2", num(s.r2), "slope", num(s.slope)));
                    if (words && s.slope > 0 && s.r2 > 0.8)
                        snprintf(words, nw, "gamma0 rises like 1/sqrt(1-M_AT^2) across the sweep (r2 %.2f)", s.r2);
                }
            }
            if (k == EFFECTS_P_GAMMA0 && g == 2) {
                for (int c = 0; c < n; c++) x[c] = 1.0 / fmax(1e-9, P->conds[c].cond.ct);
                signature_line s;
                if (!signature_fit_line(x, y, n, &s))
                    json_array_append_new(shapes, json_pack("{s:s,s:s,s:o,s:o}", "shape", "1/C_T", "points_to",
                                                            "a vortex strength that does not scale with thrust", "r2",
                                                            num(s.r2), "slope", num(s.slope)));
            }
            json_object_set_new(d, "candidate_shapes", shapes);
            json_array_append_new(list, d);
        }
    }
    free(x);
    return list;
}

typedef struct {
    int c, o;
    double v;
} dx_rank;

static int rank_desc(const void *a, const void *b)
{
    double x = ((const dx_rank *)a)->v, y = ((const dx_rank *)b)->v;
    return (x < y) - (x > y);
}

int api_models_compare(api_ctx *ctx, const api_request *req, api_response *res)
{
    int oom = 0;
    dx_problem P = {.oom = &oom};
    json_t *mx = NULL; /* levels, section loads, vortices (api/compare_measure.h) */
    int ms = api_compare_measure(ctx, req, res, &mx);
    if (ms) return ms;
    if (problem_load(ctx, req, &P, res)) {
        json_decref(mx);
        problem_free(&P);
        return res->status;
    }
    size_t nobs = 0;
    for (int c = 0; c < P.ncond; c++) nobs += (size_t)P.conds[c].nobs;
    dx_obs *ob = calloc(nobs, sizeof *ob);
    double *be = calloc(nobs * SIGNATURE_NBANDS, sizeof(double)), *resid = malloc(sizeof(double) * P.rows);
    dx_rank *rk = calloc(nobs, sizeof *rk), *fl = calloc(nobs, sizeof *fl);
    if (!ob || !be || !resid || !rk || !fl) {
        free(ob);
        free(be);
        free(resid);
        free(rk);
        free(fl);
        json_decref(mx);
        problem_free(&P);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    double etot[SIGNATURE_NBANDS], total = 0, noise_floor = 0;
    for (size_t i = 0; i < P.rows; i++) resid[i] = P.meas[i] - P.model[i];
    band_energy(&P, resid, be, etot);
    json_t *conds = json_array(), *failures = json_array();
    size_t off = 0, k = 0;
    for (int c = 0; c < P.ncond; c++) {
        identify_cond *C = &P.conds[c];
        json_t *obs = json_array();
        double ce = 0, nf = 0;
        for (int o = 0; o < C->nobs; o++, k++) {
            size_t i = off + (size_t)o * (size_t)C->samples;
            json_array_append_new(obs,
                                  observer_json(&P, c, o, P.meas + i, P.model + i, be + k * SIGNATURE_NBANDS, &ob[k]));
            ce += C->w[o] * ob[k].pnorm;
            nf += C->w[o] * (C->noise[o] > 0 ? C->noise[o] : 0);
            rk[k] = (dx_rank){c, o, ob[k].pnorm};
            int wm = -1;
            double wd = 0;
            for (int q = 0; q < API_METRIC_COUNT; q++) {
                if (q == 3) continue; /* levels only */
                double d = metric_of(&ob[k].model, q) - metric_of(&ob[k].meas, q);
                if (isfinite(d) && fabs(d) > fabs(wd)) wd = d, wm = q;
            }
            fl[k] = (dx_rank){c, o * 8 + (wm < 0 ? 0 : wm), fabs(wd)};
        }
        json_t *cj = json_pack("{s:s,s:o,s:o,s:b,s:o,s:o}", "label", C->label, "condition", condition_json(&C->cond),
                               "error", num(ce), "extrapolated", P.distance[c] > 0, "point_distance",
                               num(P.distance[c]), "observers", obs);
        json_object_set_new(cj, "point_label", json_string(P.points[P.point[c]].label));
        if (nf > 0) json_object_set_new(cj, "noise_floor", json_real(nf));
        json_array_append_new(conds, cj);
        total += ce;
        noise_floor += nf;
        off += cond_rows(C);
    }
    qsort(rk, nobs, sizeof *rk, rank_desc);
    qsort(fl, nobs, sizeof *fl, rank_desc);
    json_t *worst = json_array();
    for (size_t i = 0; i < nobs && i < 5; i++) {
        const identify_cond *C = &P.conds[rk[i].c];
        json_array_append_new(worst, json_pack("{s:s,s:s,s:o,s:o,s:o}", "condition", C->label, "observer",
                                               C->olabel[rk[i].o], "pnorm_pa", num(rk[i].v), "azimuth_deg",
                                               num(C->az[rk[i].o]), "elevation_deg", num(C->el[rk[i].o])));
    }
    for (size_t i = 0; i < nobs && fl[i].v > 1.0; i++) {
        const identify_cond *C = &P.conds[fl[i].c];
        int o = fl[i].o / 8, q = fl[i].o % 8;
        double d = metric_of(&ob[0].model, 0); /* placeholder overwritten below */
        size_t kk = 0;
        for (int c = 0; c < fl[i].c; c++) kk += (size_t)P.conds[c].nobs;
        kk += (size_t)o;
        d = metric_of(&ob[kk].model, q) - metric_of(&ob[kk].meas, q);
        char what[96];
        snprintf(what, sizeof what, "%s %.1f dB %s", metric_name(q), fabs(d), d < 0 ? "low" : "high");
        json_array_append_new(failures,
                              json_pack("{s:s,s:s,s:s,s:s,s:o}", "condition", C->label, "observer", C->olabel[o],
                                        "what", what, "metric", metric_name(q), "delta", num(d)));
    }
    char dwords[256], drift_words[256];
    double share;
    int wb = worst_band(etot, &share);
    json_t *summary =
        json_pack("{s:o,s:o,s:o,s:[{s:s,s:o}],s:o,s:o}", "worst_observers", worst, "directions",
                  directions_json(&P, resid, dwords, sizeof dwords), "bands", bands_json(etot), "worst_bands", "band",
                  signature_band_name(wb), "share", num(share), "trends", trends_json(&P, ob), "parameter_drift",
                  drift_json(&P, drift_words, sizeof drift_words));
    char text[768];
    snprintf(text, sizeof text, "error %.4g Pa%s; the residual sits in the %s band (%.0f %% of its energy)%s%s%s%s",
             total,
             noise_floor > 0 ? (total > 1.5 * noise_floor ? " (above the noise floor)" : " (at the noise floor)") : "",
             signature_band_name(wb), 100 * share, dwords[0] ? ", strongest " : "", dwords, drift_words[0] ? "; " : "",
             drift_words);
    json_object_set_new(summary, "text", json_string(text));
    res->json = json_pack("{s:I,s:I,s:s,s:o,s:o,s:i,s:o,s:o,s:o}", "model_id", (json_int_t)P.model_id, "dataset_id",
                          (json_int_t)P.dataset_id, "mode", P.mode, "p", num(P.p), "error", num(total), "blades",
                          P.blades, "conditions", conds, "summary", summary, "failures", failures);
    if (noise_floor > 0) json_object_set_new(res->json, "noise_floor", json_real(noise_floor));
    if (mx) json_object_set_new(res->json, "measurements", mx);
    mx = NULL;
    json_object_set_new(res->json, "bands_definition",
                        json_string("rotor harmonic n of one averaged revolution; blade-passage harmonic k = n / b: "
                                    "lower_harmonics k = 1..5, bvi k = 6..40, high k > 40, non_blade_passage: n not a "
                                    "multiple of b (tail rotor, blade-to-blade differences, other sources); "
                                    "energies are mean squares (Pa^2) of the residual, measured - modelled"));
    free(ob);
    free(be);
    free(resid);
    free(rk);
    free(fl);
    problem_free(&P);
    if (oom || !res->json) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    res->status = 200;
    return 200;
}

/* ---- diagnose ----
 *
 * The screening and its confirmation are engine/ident/screen.h's; this file
 * hands it the model as callbacks on the identification solver (one set of
 * conditions sharing a parameter vector: one set in a shared model, one per
 * condition otherwise) and reports its candidates. */

static double dx_eval(void *ctx, int s, const double *params, const unsigned char *effects, int solve, double *solved,
                      screen_view *v)
{
    identify_solver *sv = ((dx_problem *)ctx)->solv[s];
    double e = identify_solver_error(sv, params, effects, solve, 0, solved);
    if (v) *v = (screen_view){.model = sv->model, .meas = sv->meas, .basis = sv->basis, .nbasis = sv->nharm};
    return e;
}

static double dx_refit(void *ctx, int s, double *params, const unsigned char *effects, const int *idx, int n,
                       const double *lo, const double *hi, int iters)
{
    return identify_solver_refit(((dx_problem *)ctx)->solv[s], params, effects, idx, n, lo, hi, iters);
}

/* The screening problem of P: sets[nsets] and their record layout lay[2 ncond]
 * (allocated here, freed by the caller). */
static int dx_screen_problem(dx_problem *P, screen_problem *S, screen_set **sets, int **lay)
{
    int np = effects_param_count();
    *sets = calloc((size_t)P->nsets, sizeof **sets);
    *lay = malloc(sizeof(int) * 2 * (size_t)P->ncond);
    if (!*sets || !*lay) return -1;
    int *nobs = *lay, *samples = *lay + P->ncond;
    for (int c = 0; c < P->ncond; c++) nobs[c] = P->conds[c].nobs, samples[c] = P->conds[c].samples;
    for (int s = 0; s < P->nsets; s++) {
        int c0 = set_c0(P, s);
        (*sets)[s] = (screen_set){.rows = P->solv[s]->rows,
                                  .ncond = set_c1(P, s) - c0,
                                  .nobs = nobs + c0,
                                  .samples = samples + c0,
                                  .params = P->params + (size_t)c0 * (size_t)np};
    }
    *S = (screen_problem){.nsets = P->nsets,
                          .sets = *sets,
                          .blades = P->blades,
                          .effects = P->effects,
                          .has_tail = P->rotor.r.tail.present,
                          .search = P->search,
                          .nsearch = P->nsearch,
                          .noise2 = P->noise2,
                          .has_noise = P->has_noise,
                          .model = {.ctx = P, .eval = dx_eval, .refit = dx_refit}};
    return 0;
}

/* Top harmonics (rotor harmonic numbers) of x's energy summed over every observer. */
static json_t *top_harmonics(const dx_problem *P, const double *x, int ntop)
{
    int H = 0;
    for (int c = 0; c < P->ncond; c++) H = P->conds[c].samples / 2 > H ? P->conds[c].samples / 2 : H;
    double *e = calloc((size_t)H + 1, sizeof(double)), amp[4097];
    if (!e) {
        out_of_memory(P);
        return json_array();
    }
    size_t off = 0;
    for (int c = 0; c < P->ncond; c++) {
        const identify_cond *C = &P->conds[c];
        for (int o = 0; o < C->nobs; o++) {
            signature_harmonics(x + off + (size_t)o * (size_t)C->samples, C->samples, amp);
            for (int n = 1; n <= C->samples / 2; n++) e[n] += 0.5 * amp[n] * amp[n];
        }
        off += cond_rows(C);
    }
    json_t *list = json_array();
    for (int t = 0; t < ntop; t++) {
        int bn = 0;
        for (int n = 1; n <= H; n++)
            if (e[n] > (bn ? e[bn] : 0)) bn = n;
        if (!bn) break;
        json_array_append_new(list, json_integer(bn));
        e[bn] = -1;
    }
    free(e);
    return list;
}

/* Observers where x is strongest (labels, condition-qualified when the
 * dataset has several conditions). */
static json_t *top_observers(const dx_problem *P, const double *x, int ntop, char *words, size_t nw)
{
    size_t nobs = 0, off = 0, k = 0;
    for (int c = 0; c < P->ncond; c++) nobs += (size_t)P->conds[c].nobs;
    dx_rank *rk = calloc(nobs, sizeof *rk);
    if (!rk) {
        if (words) words[0] = 0;
        out_of_memory(P);
        return json_array();
    }
    for (int c = 0; c < P->ncond; c++) {
        const identify_cond *C = &P->conds[c];
        for (int o = 0; o < C->nobs; o++, k++)
            rk[k] = (dx_rank){c, o, energy(x + off + (size_t)o * (size_t)C->samples, (size_t)C->samples) / C->samples};
        off += cond_rows(C);
    }
    qsort(rk, nobs, sizeof *rk, rank_desc);
    json_t *list = json_array();
    if (words) words[0] = 0;
    for (size_t i = 0; i < nobs && (int)json_array_size(list) < ntop; i++) {
        const identify_cond *C = &P->conds[rk[i].c];
        int dup = 0;
        for (size_t j = 0; j < json_array_size(list); j++)
            dup |= !strcmp(json_string_value(json_array_get(list, j)), C->olabel[rk[i].o]);
        if (dup) continue;
        json_array_append_new(list, json_string(C->olabel[rk[i].o]));
        if (words) {
            size_t len = strlen(words);
            snprintf(words + len, nw - len, "%s%s (az %.0f, el %.0f)", len ? ", " : "", C->olabel[rk[i].o],
                     C->az[rk[i].o], C->el[rk[i].o]);
        }
    }
    free(rk);
    return list;
}

/* How x's energy per condition trends with each governing parameter that
 * varies (the strongest correlation). */
static json_t *energy_trend(const dx_problem *P, const double *x, char *words, size_t nw)
{
    if (words) words[0] = 0;
    if (P->ncond < 3) return json_null();
    double *e = calloc((size_t)P->ncond * 2, sizeof(double));
    if (!e) {
        out_of_memory(P);
        return json_null();
    }
    double *g = e + P->ncond;
    size_t off = 0;
    for (int c = 0; c < P->ncond; c++) {
        e[c] = sqrt(energy(x + off, cond_rows(&P->conds[c])) / (double)cond_rows(&P->conds[c]));
        off += cond_rows(&P->conds[c]);
    }
    json_t *best = json_null();
    double br2 = -1;
    for (int k = 0; k < 5; k++) {
        if (!varies(P, k)) continue;
        for (int c = 0; c < P->ncond; c++) g[c] = governing(&P->conds[c].cond, k);
        signature_line l;
        if (signature_fit_line(g, e, P->ncond, &l) || l.r2 <= br2) continue;
        br2 = l.r2;
        json_decref(best);
        best = json_pack("{s:s,s:o,s:o}", "parameter", gov_names[k], "slope_pa", num(l.slope), "r2", num(l.r2));
        if (words && l.r2 > 0.6)
            snprintf(words, nw, "%s with %s (r2 %.2f)", l.slope > 0 ? "grows" : "falls", gov_names[k], l.r2);
    }
    free(e);
    return best;
}

/* Bands, directions, observers, harmonics and trend of x, with the words. */
static json_t *where_json(const dx_problem *P, const double *x, char *text, size_t nt)
{
    double eb[SIGNATURE_NBANDS], share;
    band_energy(P, x, NULL, eb);
    int wb = worst_band(eb, &share);
    char dw[256], ow[256], tw[128];
    json_t *j =
        json_pack("{s:o,s:s,s:o,s:o,s:o,s:o}", "bands", bands_json(eb), "band", signature_band_name(wb), "directions",
                  directions_json(P, x, dw, sizeof dw), "observers", top_observers(P, x, 3, ow, sizeof ow), "harmonics",
                  top_harmonics(P, x, 6), "trend", energy_trend(P, x, tw, sizeof tw));
    snprintf(text, nt, "in the %s band (%.0f %% of its energy)%s%s, at %s%s%s", signature_band_name(wb), 100 * share,
             dw[0] ? ", strongest " : "", dw, ow, tw[0] ? "; it " : "", tw);
    return j;
}

static json_t *cand_json(const dx_problem *P, const screen_candidate *k, const char *drift_words)
{
    const effects_effect *d = effects_get(k->effect);
    json_t *j = json_pack("{s:s}", "effect", d->name);
    if (!k->applicable) {
        json_object_set_new(j, "applicable", json_false());
        json_object_set_new(j, "explained_share", json_real(0));
        json_object_set_new(j, "expected_error_reduction", json_real(0));
        json_object_set_new(j, "evidence", json_pack("{s:s}", "summary", k->why));
        return j;
    }
    char where[768] = "", text[1536];
    json_t *ev = k->explained > 0 ? where_json(P, k->proj, where, sizeof where) : json_object();
    json_object_set_new(j, "applicable", json_true());
    json_object_set_new(j, "explained_share", num(k->share));
    json_object_set_new(j, "expected_error_reduction", num(k->reduction));
    json_object_set_new(j, "score", num(k->score));
    json_object_set_new(j, "dof", json_integer((json_int_t)k->dof));
    json_object_set_new(j, "above_noise_share", num(k->above_noise));
    json_object_set_new(j, "significant", json_boolean(k->significant));
    if (isfinite(k->confirmed)) json_object_set_new(j, "confirmed_error", json_real(k->confirmed));
    json_t *bp = json_object(), *amp = json_array();
    for (int i = 0; i < k->nidx; i++)
        json_object_set_new(bp, effects_param_get(k->idx[i])->name,
                            num(isfinite(k->confirmed) ? k->confirmed_params[i] : k->best[i]));
    for (int s = 0; s < P->nsets; s++) json_array_append_new(amp, num(k->amplitude[s]));
    json_object_set_new(ev, "suggested_params", bp);
    json_object_set_new(ev, "amplitude", amp);
    const char *dw = k->effect == EFFECTS_COMPRESSIBILITY && drift_words[0] ? drift_words : "";
    if (dw[0]) json_object_set_new(ev, "drift", json_string(dw));
    if (k->explained > 0)
        snprintf(text, sizeof text,
                 "explains %.0f %% of the residual energy (score %.3g for %d directions%s); "
                 "the part it explains sits %s%s%s. Signature: %s: %s",
                 100 * k->share, k->score, (int)k->dof,
                 k->significant ? ", beyond the noise floor" : ", within the noise", where, dw[0] ? "; " : "", dw,
                 d->name, d->signature);
    else
        snprintf(text, sizeof text, "its signature (%s) does not appear in the residual", d->signature);
    json_object_set_new(ev, "summary", json_string(text));
    json_object_set_new(j, "evidence", ev);
    return j;
}

static const char *band_hint(int band)
{
    switch (band) {
    case SIGNATURE_OTHER:
        return "energy at rotor harmonics that are not blade-passage harmonics: the blades are not alike (track, "
               "pitch, mass or damage) or another source turns with the rotor";
    case SIGNATURE_LOWER:
        return "blade-passage harmonics 1-5: steady and low-harmonic loads the model's loading harmonics do not "
               "carry (in-plane forces, interaction with the fuselage)";
    case SIGNATURE_BVI:
        return "blade-passage harmonics 6-40: a wake geometry or vortex strength the prescribed wake does not capture";
    default: return "above blade-passage harmonic 40: impulsive sources (delocalised shocks) or broadband noise";
    }
}

static json_t *unexplained_json(const dx_problem *P, const double *u, double eu, double er, double enoise,
                                int any_significant)
{
    char where[768], text[1536];
    json_t *j = where_json(P, u, where, sizeof where);
    double above = eu - enoise;
    json_object_set_new(j, "share", num(er > 0 ? eu / er : 0));
    json_object_set_new(j, "noise_share", num(er > 0 ? fmin(1, enoise / er) : 0));
    json_object_set_new(j, "above_noise_share", num(er > 0 ? fmax(0, above) / er : 0));
    json_object_set_new(j, "energy_pa2", num(eu));
    json_object_set_new(j, "noise_energy_pa2", num(enoise));
    double eb[SIGNATURE_NBANDS], share;
    band_energy(P, u, NULL, eb);
    int wb = worst_band(eb, &share);
    int beyond = enoise > 0 ? above > 0.5 * enoise : 1;
    if (!beyond)
        snprintf(text, sizeof text,
                 "%sthe residual left is at the noise floor (%.3g Pa^2 against %.3g expected "
                 "from noise_pa)",
                 any_significant ? "" : "no catalogued effect is missing: ", eu, enoise);
    else
        snprintf(text, sizeof text,
                 "%s%.0f %% of the residual energy is above the noise floor and unexplained; it "
                 "sits %s. Look for: %s",
                 any_significant ? "" : "no catalogued effect explains the residual beyond the noise floor. ",
                 er > 0 ? 100 * fmax(0, above) / er : 0, where, band_hint(wb));
    json_object_set_new(j, "beyond_noise", json_boolean(beyond));
    json_object_set_new(j, "summary", json_string(text));
    return j;
}

int api_models_diagnose(api_ctx *ctx, const api_request *req, api_response *res)
{
    int oom = 0;
    dx_problem P = {.oom = &oom};
    screen_options opt;
    screen_options_default(&opt);
    long nconfirm, iters;
    if (query_long(req, "confirm", SCREEN_CONFIRM, 0, 5, &nconfirm, res) ||
        query_long(req, "confirm_iterations", SCREEN_CONFIRM_ITER, 0, 2000, &iters, res))
        return res->status;
    opt.confirm = (int)nconfirm;
    opt.confirm_iterations = (int)iters;
    json_t *mx = NULL; /* levels, section loads, vortices (api/diagnose_measure.h) */
    int ms = api_diagnose_measure(ctx, req, res, &mx);
    if (ms) return ms;
    if (problem_load(ctx, req, &P, res)) {
        json_decref(mx);
        problem_free(&P);
        return res->status;
    }
    screen_problem SP;
    screen_set *sets = NULL;
    int *lay = NULL;
    screen_result R = {0};
    char err[256] = "";
    int rc = dx_screen_problem(&P, &SP, &sets, &lay) ? ENGINE_ENOMEM : screen_run(&SP, &opt, &R, err, sizeof err);
    double *u = rc ? NULL : malloc(sizeof(double) * P.rows);
    if (!rc && !u) rc = ENGINE_ENOMEM;
    free(sets);
    free(lay);
    if (rc) {
        json_decref(mx);
        screen_result_free(&R);
        problem_free(&P);
        if (rc == ENGINE_ENOMEM) return api_engine_problem(res, rc, NULL, "out of memory");
        return api_problem(res, API_P_INTERNAL, NULL, "diagnosis failed: %s", err);
    }
    const screen_candidate *K = R.cand;
    int nk = R.ncand;
    char drift_words[256];
    json_t *drift = drift_json(&P, drift_words, sizeof drift_words);
    json_t *cands = json_array();
    for (int i = 0; i < nk; i++) json_array_append_new(cands, cand_json(&P, &K[i], drift_words));
    /* what the leading candidate leaves (all of it when none is significant) */
    memcpy(u, R.resid, sizeof(double) * P.rows);
    int any = nk > 0 && K[0].applicable && K[0].significant;
    if (any)
        for (size_t i = 0; i < P.rows; i++) u[i] -= K[0].proj[i];
    double noise_floor = 0;
    for (int c = 0; c < P.ncond; c++)
        for (int o = 0; o < P.conds[c].nobs; o++) noise_floor += P.conds[c].w[o] * fmax(0, P.conds[c].noise[o]);
    res->json = json_pack(
        "{s:I,s:I,s:s,s:o,s:o,s:o,s:o,s:o,s:o}", "model_id", (json_int_t)P.model_id, "dataset_id",
        (json_int_t)P.dataset_id, "mode", P.mode, "error", num(R.base_error), "noise_floor", num(noise_floor),
        "residual_energy_pa2", num(R.residual_energy), "candidates", cands, "unexplained",
        unexplained_json(&P, u, energy(u, P.rows), R.residual_energy, R.noise_energy, any), "parameter_drift", drift);
    json_object_set_new(res->json, "method",
                        json_string("screening: the residual with the loading harmonics re-solved is projected on "
                                    "each missing effect's signal directions (switched on at trial values of its "
                                    "parameters, derivatives at the best), after the loading harmonics and the "
                                    "model's searched parameters are projected out; score = explained energy / "
                                    "noise variance (chi-squared with dof directions if the effect is absent); "
                                    "confirmation: a short warm-started Nelder-Mead re-fit with the effect on"));
    api_diagnose_measure_merge(res->json, mx);
    free(u);
    screen_result_free(&R);
    problem_free(&P);
    if (oom || !res->json) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    res->status = 200;
    return 200;
}
