/* diagnose_measure.c — diagnose on levels, section loads and vortex
 * centres (api/diagnose_measure.h). */
#include "api/diagnose_measure.h"
#include "api/handlers.h"
#include "api/identify_measure.h"
#include "api/plugins.h"
#include "api/rotor_match.h"
#include "engine/effects.h"
#include "engine/ident/screen.h"
#include "engine/signal/signature.h"

#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DM_MAX_Z 48 /* nuisance columns, at most */
#define DM_TRIALS_1D \
    48 /* trial settings of a one-parameter effect (interference patterns are narrow), then golden refinement */
#define DM_TRIALS    16 /* ... of an effect with several (Halton points) */
#define DM_GOLDEN    8
#define DM_STEP      0.01 /* finite-difference step in bound widths */
#define DM_MAX_P     4    /* an effect's own screened parameters */
#define DM_KINDS     3
#define DM_MAX_SLOTS 8

enum { K_LEV, K_LOAD, K_VX };
static const char *const kind_name[DM_KINDS] = {"levels", "section_loads", "vortices"};
static const char *const slot_key[MEASURE_NMETRICS] = {"oaspl_db", "bvispl_db", "lfspl_db", "dba"};

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

typedef struct {
    char label[128];
    double g[4];
    double *params;
} dm_point;

typedef struct {
    identify_cond ic;
    identify_meas mm;
    identify_meas_eval *ev[DM_MAX_SLOTS];
    int point, has_th;
    double dist;
    size_t off, n;
} dm_cond;

typedef struct {
    long long model_id, dataset_id;
    char mode[32];
    int shared, np, nslots;
    api_rotor rot;
    int have_rotor;
    unsigned char *effects;
    dm_point *pt;
    int npt;
    dm_cond *c;
    int nc;
    double *par; /* [nc][np] the model's vector per condition */
    int nz, zk[DM_MAX_Z], zc[DM_MAX_Z];
    size_t N;
    double *r0;        /* [N] (measured - model) / sigma at the model */
    double *meas, *sg; /* [N] measured value (levels dB, C_n M^2; 0 for vortices) and sigma in the kind's unit */
    unsigned char *kind;
    int *cond, *item, *slot;
    /* the kinds' weights (the request's kind_weights, else the model's identification's, else 1 each:
     * identify_kind_weights_parse, the identification's own reading) and ks[kind] = sqrt(weight), the factor of
     * the kind's normalised residuals, so that the weight multiplies their squares as in the identification's
     * J; a kind of weight 0 has no residual here */
    identify_kind_weights kw;
    double ks[DM_KINDS];
    int th, none; /* th: the dataset has time histories; none: no residual left here (the pressure's alone) */
    double *Q;    /* [DM_MAX_Z][N] orthonormal nuisance basis */
    int q;
    const api_ctx *ctx;
} dm_problem;

static void dm_free(dm_problem *D)
{
    for (int c = 0; D->c && c < D->nc; c++) {
        for (int s = 0; s < DM_MAX_SLOTS; s++) identify_meas_eval_free(D->c[c].ev[s]);
        identify_meas_free(&D->c[c].mm);
        identify_cond_free(&D->c[c].ic);
    }
    free(D->c);
    for (int k = 0; D->pt && k < D->npt; k++) free(D->pt[k].params);
    free(D->pt);
    free(D->par);
    free(D->effects);
    free(D->r0); /* meas and sg live in its block, item and slot in cond's */
    free(D->kind);
    free(D->cond);
    free(D->Q);
    if (D->have_rotor) api_rotor_free(&D->rot);
}

static int point_cb(const db_point_row *r, void *u)
{
    dm_problem *D = u;
    dm_point *np = realloc(D->pt, sizeof *np * (size_t)(D->npt + 1));
    if (!np) return 1;
    D->pt = np;
    dm_point *d = &D->pt[D->npt];
    snprintf(d->label, sizeof d->label, "%s", r->label ? r->label : "");
    d->g[0] = r->mu, d->g[1] = r->mach_hover, d->g[2] = r->ct, d->g[3] = r->lambda;
    d->params = malloc(sizeof(double) * (size_t)effects_param_count());
    if (!d->params) return 1;
    D->npt++;
    effects_defaults(d->params, NULL);
    json_t *j = r->params_json ? json_loads(r->params_json, 0, NULL) : NULL;
    api_model_params_prune(j);
    api_invalid e; /* stored by the service: known and finite */
    api_params_parse_stored_v(j, "params", d->params, &e);
    json_decref(j);
    return 0;
}

/* The point identified at the condition, else the nearest (api/diagnose.c's metric). */
static void match(dm_problem *D, dm_cond *C)
{
    const double g[4] = {C->ic.cond.mu, C->ic.cond.mach_hover, C->ic.cond.ct, C->ic.cond.lambda};
    const double scale[4] = {0.1, 0.1, 0.002, 0.01};
    double best = 1e300;
    for (int k = 0; k < D->npt; k++) {
        double d = 0;
        for (int i = 0; i < 4; i++) d += pow((g[i] - D->pt[k].g[i]) / scale[i], 2);
        d = sqrt(d);
        if (d < 1e-9 && strcmp(D->pt[k].label, C->ic.label)) d = 1e-12;
        if (d < best) best = d, C->point = k;
    }
    C->dist = best < 1e-9 ? 0 : best;
}

/* ---- parameters in unit coordinates of their bounds ---- */
static int logscaled(double lo, double hi) { return lo > 0 && hi / lo >= 100; }
static double to_value(double lo, double hi, double u)
{
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    return logscaled(lo, hi) ? lo * pow(hi / lo, u) : lo + (hi - lo) * u;
}
static double to_unit(double lo, double hi, double x)
{
    double u = logscaled(lo, hi) ? log(x / lo) / log(hi / lo) : (x - lo) / (hi - lo);
    return isfinite(u) ? (u < 0 ? 0 : u > 1 ? 1 : u) : 0.5;
}

/* ---- evaluation: the model's normalised levels, loads, vortex offsets ---- */

/* Condition c at params p with switches eff, workspace slot s: the entries
 * (model - measured) / sigma into f[C->n] (f points at the condition's
 * rows). With fill, the layout and measured values are recorded too. */
static int eval_cond(dm_problem *D, int c, int s, const double *p, const unsigned char *eff, double *f, int fill)
{
    dm_cond *C = &D->c[c];
    identify_meas_out mo;
    char err[256];
    if (identify_meas_eval_run(C->ev[s], &C->ic.cond, p, eff, NULL, &mo, err, sizeof err)) return -1;
    size_t i = 0;
    const identify_meas *m = &C->mm;
    double R = D->rot.r.radius_m;
    if (mo.levels && D->ks[K_LEV] > 0)
        for (int o = 0; o < m->nlev; o++)
            for (int q = 0; q < MEASURE_NSLOTS; q++) {
                if (!m->lv[o].has[q]) continue;
                double v = mo.levels->norm[(size_t)o * MEASURE_NSLOTS + q];
                if (fill) {
                    size_t g = C->off + i;
                    double sd = m->lv[o].sigma_db > 0 ? m->lv[o].sigma_db : MEASURE_DEFAULT_SIGMA_DB;
                    D->kind[g] = K_LEV, D->cond[g] = c, D->item[g] = o, D->slot[g] = q;
                    D->meas[g] = m->lv[o].db[q], D->sg[g] = sd / D->ks[K_LEV]; /* entry x sg: dB */
                }
                if (i < C->n) f[i] = isfinite(v) ? v * D->ks[K_LEV] : 0; /* an observer of weight 0: no residual */
                i++;
            }
    if (mo.loads && D->ks[K_LOAD] > 0)
        for (int k = 0; k < mo.loads->n; k++) {
            if (fill) {
                size_t g = C->off + i;
                D->kind[g] = K_LOAD, D->cond[g] = c, D->item[g] = k, D->slot[g] = 0;
                D->meas[g] = m->sl.cn_m2[k];
                D->sg[g] = (m->sl.sigma > 0 ? m->sl.sigma : MEASURE_DEFAULT_SIGMA_CN) / D->ks[K_LOAD];
            }
            if (i < C->n) f[i] = mo.loads->norm[k] * D->ks[K_LOAD];
            i++;
        }
    if (mo.vortices && D->ks[K_VX] > 0)
        for (int k = 0; k < mo.vortices->n; k++) {
            const measure_vortex_miss *q = &mo.vortices->miss[k];
            double sr = (m->vx[k].sigma_R > 0 ? m->vx[k].sigma_R : MEASURE_DEFAULT_SIGMA_R) * R / D->ks[K_VX];
            const double d3[3] = {q->dx_m, q->dy_m, q->dz_m};
            for (int a = 0; a < 3; a++) {
                if (fill) {
                    size_t g = C->off + i;
                    D->kind[g] = K_VX, D->cond[g] = c, D->item[g] = k, D->slot[g] = a;
                    D->meas[g] = 0, D->sg[g] = sr;
                }
                if (i < C->n) f[i] = d3[a] / sr;
                i++;
            }
        }
    if (fill) C->n = i;
    for (size_t k = 0; k < C->n; k++)
        if (!isfinite(f[k])) return -1;
    return i == C->n ? 0 : -1;
}

/* The count of condition c's entries (levels measured, load samples, 3 per centre), kinds of weight 0 left out. */
static size_t cond_count(const dm_problem *D, const identify_meas *m)
{
    size_t n = 0;
    for (int o = 0; D->ks[K_LEV] > 0 && o < m->nlev; o++)
        for (int q = 0; q < MEASURE_NSLOTS; q++) n += m->lv[o].has[q];
    if (m->has_loads && D->ks[K_LOAD] > 0) n += (size_t)m->sl.n;
    return n + (D->ks[K_VX] > 0 ? 3 * (size_t)m->nvx : 0);
}

/* The kind weights: the query's kind_weights ("levels:0,section_loads:2": kind:weight pairs, the kinds not named
 * 1, as in an /identify request), else those the model was identified with (its report's kind_weights), else 1
 * each; read by identify_kind_weights_parse, the identification's own reading. 0 or a problem in res. */
static int kind_weights_of(const api_request *req, const json_t *rep, dm_problem *D, api_response *res)
{
    char buf[256];
    json_t *j = NULL;
    if (api_arg(req, "kind_weights", buf, sizeof buf)) {
        j = json_object();
        if (!j) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        char *save = NULL;
        for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
            char *colon = strchr(t, ':'), *end = NULL;
            if (!colon || colon == t) {
                json_decref(j);
                return api_problem(res, API_P_BAD_REQUEST, "kind_weights",
                                   "kind_weights must be kind:weight pairs separated by commas, e.g. levels:1,"
                                   "section_loads:0 (kinds: pressure, levels, section_loads, vortices)");
            }
            *colon = 0;
            double v = strtod(colon + 1, &end);
            /* not a number: a string, which the shared reading refuses naming the field */
            json_object_set_new(j, t, end != colon + 1 && !*end ? json_real(v) : json_string(colon + 1));
        }
    } else if (json_is_object(json_object_get(rep, "kind_weights")))
        j = json_incref(json_object_get(rep, "kind_weights"));
    int rc = identify_kind_weights_parse(j, &D->kw, res);
    json_decref(j);
    if (rc) return rc;
    D->ks[K_LEV] = sqrt(D->kw.levels), D->ks[K_LOAD] = sqrt(D->kw.section_loads), D->ks[K_VX] = sqrt(D->kw.vortices);
    return 0;
}

/* Every condition at its vector par[nc][np] (slot s), f[N]. */
static int eval_all(dm_problem *D, int s, const double *par, const unsigned char *eff, double *f)
{
    for (int c = 0; c < D->nc; c++)
        if (eval_cond(D, c, s, par + (size_t)c * (size_t)D->np, eff, f + D->c[c].off, 0)) return -1;
    return 0;
}

static double dot(const double *a, const double *b, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* ---- loading ---- */

static int searched_list(dm_problem *D, const json_t *rep, int *k, int nmax)
{
    int n = 0;
    json_t *v;
    size_t i;
    json_array_foreach(json_object_get(rep, "searched"), i, v)
    {
        int q = effects_param_index(json_string_value(v));
        if (q >= 0 && n < nmax && effects_param_get(q)->hi > effects_param_get(q)->lo) k[n++] = q;
    }
    if (!json_object_get(rep, "searched")) { /* the job's default for a wake model */
        const char *def[] = {"gamma0", "rr", "r0"};
        for (int j = 0; j < 3 && n < nmax; j++)
            if (D->effects[effects_find("bvi")]) k[n++] = effects_param_index(def[j]);
    }
    return n;
}

static int load(api_ctx *ctx, const api_request *req, dm_problem *D, json_t *ds, api_response *res)
{
    db_conn *db = api_conn(ctx, res);
    if (!db) return res->status;
    db_model_row m = {0};
    if (db_model_get(db, D->model_id, &m) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "id", "no model %lld", D->model_id);
    snprintf(D->mode, sizeof D->mode, "%s", m.mode ? m.mode : "per_condition");
    D->shared = strcmp(D->mode, "shared") == 0;
    char *rname = NULL, *rjson = NULL;
    json_t *rotor = db_rotor_get(db, m.rotor_id, &rname, &rjson) == DB_OK ? json_loads(rjson, 0, NULL) : NULL;
    json_t *eff = m.effects_json ? json_loads(m.effects_json, 0, NULL) : NULL;
    json_t *rep = m.report_json ? json_loads(m.report_json, 0, NULL) : NULL;
    free(rname);
    free(rjson);
    db_model_clear(&m);
    D->np = effects_param_count();
    D->effects = calloc((size_t)effects_count(), 1);
    int rc = 0, sk[DM_MAX_Z], ns = 0;
    if (!D->effects)
        rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    else if (!rotor)
        rc = api_problem(res, API_P_INTERNAL, "id", "model %lld has no readable rotor", D->model_id);
    else {
        effects_defaults(NULL, D->effects);
        rc = api_rotor_parse(rotor, "model.rotor", &D->rot, res);
        D->have_rotor = !rc;
        rc = rc || api_model_effects_parse(eff, rep, D->model_id, D->effects, res);
    }
    if (!rc) ns = searched_list(D, rep, sk, DM_MAX_Z);
    if (!rc) rc = kind_weights_of(req, rep, D, res);
    json_decref(rotor);
    json_decref(eff);
    json_decref(rep);
    if (rc) return res->status;
    if (api_rotor_check(db, D->model_id, D->dataset_id, "dataset", res)) return res->status;
    if (db_point_list(db, D->model_id, point_cb, D) != DB_OK)
        return api_problem(res, API_P_INTERNAL, NULL, "cannot read the model's points");
    if (D->npt == 0)
        return api_problem(res, API_P_VALIDATION, "id", "model %lld has no identified points", D->model_id);
    json_t *jconds = json_object_get(ds, "conditions");
    int n = (int)json_array_size(jconds);
    D->c = calloc((size_t)(n ? n : 1), sizeof *D->c);
    D->par = calloc((size_t)(n ? n : 1) * (size_t)D->np, sizeof(double));
    if (!D->c || !D->par) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    D->nslots = api_parallel_slots(ctx, DM_TRIALS);
    D->nslots = D->nslots > DM_MAX_SLOTS ? DM_MAX_SLOTS : D->nslots;
    for (int i = 0; i < n; i++) {
        json_t *jc = json_array_get(jconds, (size_t)i);
        dm_cond *C = &D->c[D->nc];
        char err[256] = "", field[64] = "", msg[256] = "";
        if (identify_cond_load_any(&C->ic, jc, &D->rot, NULL, 0, err, sizeof err) ||
            identify_meas_read(&C->mm, jc, D->rot.r.blades, C->ic.period_s, NULL, field, sizeof field, msg,
                               sizeof msg)) {
            D->nc++;
            return api_problem(res, API_P_VALIDATION, "dataset", "dataset %lld: %s%s", D->dataset_id, err, msg);
        }
        D->nc++;
        C->has_th = C->ic.nobs > 0;
        if (!identify_meas_any(&C->mm)) continue; /* its time histories are the pressure diagnosis's */
        for (int s = 0; s < D->nslots; s++)
            if (!(C->ev[s] = identify_meas_eval_alloc(&D->rot, &C->mm, err, sizeof err)))
                return api_problem(res, API_P_UNAVAILABLE, NULL, "cannot evaluate condition %s: %s", C->ic.label, err);
        match(D, C);
        memcpy(D->par + (size_t)(D->nc - 1) * (size_t)D->np, D->pt[C->point].params, sizeof(double) * (size_t)D->np);
        C->off = D->N;
        C->n = cond_count(D, &C->mm);
        D->N += C->n;
    }
    if (!D->N && D->th) return D->none = 1, 0; /* every kind here weighted 0: the time histories' diagnosis alone */
    if (!D->N)
        return api_problem(res, API_P_VALIDATION, "dataset",
                           "dataset %lld has no measurements (beyond time histories) of a kind weighted above 0",
                           D->dataset_id);
    D->r0 = malloc(sizeof(double) * D->N * 3);
    D->kind = malloc(D->N);
    D->cond = malloc(sizeof(int) * D->N * 3);
    D->Q = malloc(sizeof(double) * D->N * DM_MAX_Z);
    if (!D->r0 || !D->kind || !D->cond || !D->Q) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    D->meas = D->r0 + D->N, D->sg = D->meas + D->N;
    D->item = D->cond + D->N, D->slot = D->item + D->N;
    /* the nuisance: each searched parameter per condition (shared: one for all), and the harmonics
       identification searches where a condition has no time history */
    for (int j = 0; j < ns; j++)
        for (int c = 0; c < (D->shared ? 1 : D->nc); c++)
            if (D->nz < DM_MAX_Z && D->c[c].n) D->zk[D->nz] = sk[j], D->zc[D->nz++] = D->shared ? -1 : c;
    const char *harm[] = {"T1c", "T1s", "D0"};
    for (int c = 0; c < D->nc; c++)
        for (int j = 0; j < 3 && D->c[c].n && !D->c[c].has_th; j++)
            if (D->nz < DM_MAX_Z) D->zk[D->nz] = effects_param_index(harm[j]), D->zc[D->nz++] = c;
    return 0;
}

/* ---- the screening ---- */

typedef struct {
    int effect, applicable, nidx, idx[DM_MAX_P], dof, significant, confirmed; /* confirmed: -1 not tried, 0 no, 1 yes */
    char why[160];
    double lo[DM_MAX_P], hi[DM_MAX_P], best[DM_MAX_P], direct[DM_MAX_P]; /* best by projection, by chi2 on */
    double explained, score, share, amplitude, direct_chi2;
    double confirmed_chi2, confirmed_params[DM_MAX_P];
    double *proj; /* [N] the part of r it explains */
} dm_cand;

/* params of every condition with candidate k on at unit settings u. */
static void cand_params(const dm_problem *D, const dm_cand *k, const double *u, double *par)
{
    memcpy(par, D->par, sizeof(double) * (size_t)D->nc * (size_t)D->np);
    for (int c = 0; c < D->nc; c++)
        for (int j = 0; j < k->nidx; j++)
            par[(size_t)c * (size_t)D->np + (size_t)k->idx[j]] = to_value(k->lo[j], k->hi[j], u[j]);
}

typedef struct {
    dm_problem *D;
    const dm_cand *k;
    const unsigned char *on;
    const double *u; /* [n][DM_MAX_P] */
    double *par;     /* [nslots][nc][np] */
    double *f;       /* [n][N] */
    int bad;
} trial_job;

static void trial_fn(void *arg, int i, int slot)
{
    trial_job *T = arg;
    dm_problem *D = T->D;
    double *par = T->par + (size_t)slot * (size_t)D->nc * (size_t)D->np;
    cand_params(D, T->k, T->u + (size_t)i * DM_MAX_P, par);
    if (eval_all(D, slot, par, T->on, T->f + (size_t)i * D->N)) T->bad = 1;
}

/* The trials u[n] of k evaluated in parallel: model changes d = f - f0 into out[n][N]. */
static int run_trials(dm_problem *D, const dm_cand *k, const unsigned char *on, const double *u, int n, double *out,
                      double *par)
{
    trial_job T = {D, k, on, u, par, out, 0};
    api_parallel(D->ctx, n, D->nslots, trial_fn, &T);
    if (T.bad) return -1;
    for (int t = 0; t < n; t++)
        for (size_t i = 0; i < D->N; i++) out[(size_t)t * D->N + i] = out[(size_t)t * D->N + i] + D->r0[i];
    return 0; /* f = model - meas normalised, r0 = meas - model: f + r0 = the change */
}

/* Explained energy of r0 by direction d off the nuisance (0 unless r0 leans d's way). */
static double explain1(const dm_problem *D, const double *d, double *scratch, double *amp)
{
    double ex = 0, coef = 0, dd = 0;
    int rank = 0;
    signature_explain(D->Q, D->q, d, 1, D->N, D->r0, scratch, &ex, NULL, &rank, &coef);
    if (rank < 1 || coef <= 0) return *amp = 0, 0;
    signature_explain(D->Q, D->q, d, 1, D->N, d, scratch, &dd, NULL, NULL, NULL);
    *amp = dd > 0 ? coef / sqrt(dd) : 0;
    return ex;
}

static double halton(int i, int b)
{
    double f = 1, r = 0;
    for (i++; i > 0; i /= b) f /= b, r += f * (i % b);
    return r;
}

static int cand_init(const dm_problem *D, dm_cand *k, int e)
{
    const effects_effect *d = effects_get(e);
    memset(k, 0, sizeof *k);
    k->effect = e;
    k->applicable = 1;
    k->confirmed_chi2 = NAN;
    if (d->requires >= 0 && !D->effects[d->requires])
        k->applicable = 0,
        snprintf(k->why, sizeof k->why, "needs %s, which the model does not include", effects_get(d->requires)->name);
    if (e == EFFECTS_TAIL_ROTOR && !D->rot.r.tail.present)
        k->applicable = 0, snprintf(k->why, sizeof k->why, "the rotor has no tail_rotor geometry");
    int base = effects_param_first(e);
    for (int j = 0; base >= 0 && j < d->nparams && k->nidx < DM_MAX_P; j++) {
        const effects_param *p = &d->params[j];
        if (!(p->hi > p->lo)) continue;
        k->idx[k->nidx] = base + j, k->lo[k->nidx] = p->lo, k->hi[k->nidx] = p->hi;
        k->nidx++;
    }
    return 0;
}

/* Screens candidate k: trial settings, golden refinement (one parameter),
 * then the directions (change and derivatives) at the best. ws: [(DM_TRIALS_1D + 1) N] scratch. */
static int screen_cand(dm_problem *D, dm_cand *k, double *ws, double *par)
{
    unsigned char *on = malloc((size_t)effects_count());
    if (!on) return -1;
    memcpy(on, D->effects, (size_t)effects_count());
    on[k->effect] = 1;
    double u[DM_TRIALS_1D * DM_MAX_P] = {0}, bu[DM_MAX_P] = {0}, amp = 0, best = -1,
                            *scratch = ws + DM_TRIALS_1D * D->N;
    int n = k->nidx == 0 ? 1 : k->nidx == 1 ? DM_TRIALS_1D : DM_TRIALS;
    for (int t = 0; t < n; t++)
        for (int j = 0; j < k->nidx; j++)
            u[t * DM_MAX_P + j] = k->nidx == 1 ? (t + 0.5) / n : halton(t, j == 0 ? 2 : j == 1 ? 3 : j == 2 ? 5 : 7);
    int rc = run_trials(D, k, on, u, n, ws, par);
    double bd = INFINITY, du[DM_MAX_P] = {0};
    for (int t = 0; !rc && t < n; t++) {
        double a, ex = explain1(D, ws + (size_t)t * D->N, scratch, &a), chi = 0;
        if (ex > best) best = ex, amp = a, memcpy(bu, u + t * DM_MAX_P, sizeof bu);
        for (size_t i = 0; i < D->N; i++) chi += pow(D->r0[i] - ws[(size_t)t * D->N + i], 2);
        if (chi < bd) bd = chi, memcpy(du, u + t * DM_MAX_P, sizeof du);
    }
    if (!rc && k->nidx == 1) { /* golden section within one trial spacing either side */
        double a = fmax(0, bu[0] - 1.0 / n), b = fmin(1, bu[0] + 1.0 / n), g = (sqrt(5) - 1) / 2;
        for (int it = 0; !rc && it < DM_GOLDEN; it++) {
            double x[2] = {b - g * (b - a), a + g * (b - a)}, ex[2], am[2], xx[2 * DM_MAX_P] = {0};
            xx[0] = x[0], xx[DM_MAX_P] = x[1];
            if ((rc = run_trials(D, k, on, xx, 2, ws, par))) break;
            ex[0] = explain1(D, ws, scratch, &am[0]);
            ex[1] = explain1(D, ws + D->N, scratch, &am[1]);
            int w = ex[1] > ex[0];
            if (ex[w] > best) best = ex[w], amp = am[w], bu[0] = x[w];
            if (w)
                a = x[0];
            else
                b = x[1];
        }
    }
    /* directions at the best: the change, and its derivative along each parameter */
    double U[(DM_MAX_P + 1) * DM_MAX_P];
    for (int j = 0; j <= k->nidx; j++) {
        memcpy(U + j * DM_MAX_P, bu, sizeof bu);
        if (j) U[j * DM_MAX_P + j - 1] += bu[j - 1] + DM_STEP <= 1 ? DM_STEP : -DM_STEP;
    }
    if (!rc) rc = run_trials(D, k, on, U, k->nidx + 1, ws, par);
    if (!rc) {
        for (int j = 1; j <= k->nidx; j++)
            for (size_t i = 0; i < D->N; i++) ws[(size_t)j * D->N + i] -= ws[i];
        int rank = 0;
        k->proj = malloc(sizeof(double) * D->N);
        double *sc = malloc(sizeof(double) * D->N * (size_t)(k->nidx + 1));
        if (!k->proj || !sc)
            rc = -1;
        else
            signature_explain(D->Q, D->q, ws, k->nidx + 1, D->N, D->r0, sc, &k->explained, k->proj, &rank, NULL);
        free(sc);
        k->dof = rank;
        if (best <= 0) k->explained = 0; /* r does not lean the effect's way anywhere */
        double chi = 0;
        for (size_t i = 0; i < D->N; i++) chi += pow(D->r0[i] - ws[i], 2);
        k->direct_chi2 = chi;
    }
    for (int j = 0; j < k->nidx; j++)
        k->best[j] = to_value(k->lo[j], k->hi[j], bu[j]), k->direct[j] = to_value(k->lo[j], k->hi[j], du[j]);
    k->amplitude = amp;
    free(on);
    return rc;
}

/* ---- confirmation: damped Gauss-Newton on the candidate's and the nuisance parameters ---- */

typedef struct {
    int nv;
    int isz[DM_MAX_P + DM_MAX_Z]; /* 0: candidate parameter j, 1: nuisance column */
    int j[DM_MAX_P + DM_MAX_Z];
    double lo[DM_MAX_P + DM_MAX_Z], hi[DM_MAX_P + DM_MAX_Z];
} dm_vars;

static void vars_apply(const dm_problem *D, const dm_cand *k, const dm_vars *V, const double *u, double *par)
{
    memcpy(par, D->par, sizeof(double) * (size_t)D->nc * (size_t)D->np);
    for (int v = 0; v < V->nv; v++) {
        double x = to_value(V->lo[v], V->hi[v], u[v]);
        int p = V->isz[v] ? D->zk[V->j[v]] : k->idx[V->j[v]], zc = V->isz[v] ? D->zc[V->j[v]] : -1;
        for (int c = 0; c < D->nc; c++)
            if (zc < 0 || zc == c) par[(size_t)c * (size_t)D->np + (size_t)p] = x;
    }
}

typedef struct {
    dm_problem *D;
    const dm_cand *k;
    const dm_vars *V;
    const unsigned char *on;
    const double *u; /* [n][nv] */
    double *par, *f;
    int bad;
} gn_job;

static void gn_fn(void *arg, int i, int slot)
{
    gn_job *G = arg;
    dm_problem *D = G->D;
    double *par = G->par + (size_t)slot * (size_t)D->nc * (size_t)D->np;
    vars_apply(D, G->k, G->V, G->u + (size_t)i * (size_t)G->V->nv, par);
    if (eval_all(D, slot, par, G->on, G->f + (size_t)i * D->N)) G->bad = 1;
}

/* Re-fit of candidate k (on) with the nuisance from its best setting, at
 * most budget evaluations; the chi-squared reached (NAN on failure). */
static double confirm_from(dm_problem *D, dm_cand *k, const double *start, int budget, double *par, double *out)
{
    dm_vars V = {0};
    for (int j = 0; j < k->nidx; j++) V.isz[V.nv] = 0, V.j[V.nv] = j, V.lo[V.nv] = k->lo[j], V.hi[V.nv++] = k->hi[j];
    for (int z = 0; z < D->nz; z++) {
        const effects_param *p = effects_param_get(D->zk[z]);
        V.isz[V.nv] = 1, V.j[V.nv] = z, V.lo[V.nv] = p->lo, V.hi[V.nv++] = p->hi;
    }
    int nv = V.nv;
    size_t N = D->N;
    unsigned char *on = malloc((size_t)effects_count());
    double *u = malloc(sizeof(double) * (size_t)(nv + 1) * (size_t)nv * 2),
           *f = malloc(sizeof(double) * N * (size_t)(nv + 1)), *A = malloc(sizeof(double) * (size_t)(nv * nv + 2 * nv));
    if (!on || !u || !f || !A) {
        free(on), free(u), free(f), free(A);
        return NAN;
    }
    memcpy(on, D->effects, (size_t)effects_count());
    on[k->effect] = 1;
    double *x = u + (size_t)(nv + 1) * (size_t)nv, *g = A + nv * nv, *dx = g + nv;
    for (int v = 0; v < nv; v++) {
        int zc = V.isz[v] ? D->zc[V.j[v]] : -1;
        double val =
            V.isz[v] ? D->par[(size_t)(zc < 0 ? 0 : zc) * (size_t)D->np + (size_t)D->zk[V.j[v]]] : start[V.j[v]];
        x[v] = to_unit(V.lo[v], V.hi[v], val);
    }
    gn_job G = {D, k, &V, on, u, par, f, 0};
    double chi = NAN, lambda = 1e-3;
    int used = 0;
    while (used + nv + 1 <= budget) {
        /* f(x) and the Jacobian by forward differences */
        for (int t = 0; t <= nv; t++) {
            memcpy(u + (size_t)t * (size_t)nv, x, sizeof(double) * (size_t)nv);
            if (t) u[(size_t)t * (size_t)nv + t - 1] += x[t - 1] + DM_STEP <= 1 ? DM_STEP : -DM_STEP;
        }
        G.bad = 0;
        api_parallel(D->ctx, nv + 1, D->nslots, gn_fn, &G);
        used += nv + 1;
        if (G.bad) break;
        chi = dot(f, f, N);
        for (int a = 0; a < nv; a++) {
            double ha = u[(size_t)(a + 1) * (size_t)nv + a] - x[a];
            for (size_t i = 0; i < N; i++) f[(size_t)(a + 1) * N + i] = (f[(size_t)(a + 1) * N + i] - f[i]) / ha;
        }
        for (int a = 0; a < nv; a++) {
            g[a] = dot(f + (size_t)(a + 1) * N, f, N);
            for (int b = 0; b <= a; b++)
                A[a * nv + b] = A[b * nv + a] = dot(f + (size_t)(a + 1) * N, f + (size_t)(b + 1) * N, N);
        }
        int moved = 0;
        double *fn =
            f + N; /* reused for the trial step's residual (the Jacobian is no longer needed after the solve) */
        double *A0 = malloc(sizeof(double) * (size_t)(nv * nv));
        if (!A0) break;
        memcpy(A0, A, sizeof(double) * (size_t)(nv * nv));
        for (int tries = 0; tries < 4 && used < budget; tries++) {
            memcpy(A, A0, sizeof(double) * (size_t)(nv * nv));
            for (int a = 0; a < nv; a++) A[a * nv + a] += lambda * (A0[a * nv + a] + 1e-9) + 1e-12;
            gsl_matrix_view M = gsl_matrix_view_array(A, (size_t)nv, (size_t)nv);
            gsl_vector_view B = gsl_vector_view_array(g, (size_t)nv), X = gsl_vector_view_array(dx, (size_t)nv);
            gsl_error_handler_t *old = gsl_set_error_handler_off();
            int bad =
                gsl_linalg_cholesky_decomp1(&M.matrix) || gsl_linalg_cholesky_solve(&M.matrix, &B.vector, &X.vector);
            gsl_set_error_handler(old);
            if (bad) {
                lambda *= 10;
                continue;
            }
            double *ut = u; /* the first row of u is x itself: reuse row 0 for the trial point */
            for (int a = 0; a < nv; a++) ut[a] = fmin(1, fmax(0, x[a] - dx[a]));
            G.f = fn;
            G.bad = 0;
            api_parallel(D->ctx, 1, 1, gn_fn, &G);
            G.f = f;
            used++;
            double ct = G.bad ? INFINITY : dot(fn, fn, N);
            if (ct < chi) {
                memcpy(x, ut, sizeof(double) * (size_t)nv);
                chi = ct;
                lambda = fmax(1e-6, lambda / 4);
                moved = 1;
                break;
            }
            lambda *= 8;
        }
        free(A0);
        if (!moved) break;
    }
    if (isfinite(chi)) {
        /* the chi-squared at the final x (when the loop ended after an accepted step it is chi) */
        for (int v = 0, j = 0; v < nv; v++)
            if (!V.isz[v] && j < DM_MAX_P) out[j++] = to_value(V.lo[v], V.hi[v], x[v]);
    }
    free(on), free(u), free(f), free(A);
    return chi;
}

/* The confirmation from the setting that explains most and from the one
 * whose switched-on chi2 is least (interference makes the objective of a
 * reflection or a second source multimodal), half the budget each; the
 * better re-fit. */
static double confirm_cand(dm_problem *D, dm_cand *k, int budget, double *par)
{
    double pa[DM_MAX_P] = {0}, pb[DM_MAX_P] = {0};
    int same = 1;
    for (int j = 0; j < k->nidx; j++) same &= fabs(k->best[j] - k->direct[j]) <= 1e-12 * fabs(k->best[j]);
    double a = confirm_from(D, k, k->best, same ? budget : budget / 2, par, pa);
    double b = same ? NAN : confirm_from(D, k, k->direct, budget / 2, par, pb);
    int useb = isfinite(b) && (!isfinite(a) || b < a);
    memcpy(k->confirmed_params, useb ? pb : pa, sizeof pa);
    return useb ? b : a;
}

/* ---- evidence in the measurements' terms ---- */

/* The slot the level evidence speaks of: BVISPL if measured, else the first metric measured. */
static int lead_slot(const dm_problem *D)
{
    int has[MEASURE_NSLOTS] = {0};
    for (size_t i = 0; i < D->N; i++)
        if (D->kind[i] == K_LEV) has[D->slot[i]] = 1;
    if (has[MEASURE_BVISPL]) return MEASURE_BVISPL;
    for (int q = 0; q < MEASURE_NSLOTS; q++)
        if (has[q]) return q;
    return -1;
}

static const char *slot_name(int q)
{
    static char b[32];
    if (q < MEASURE_NMETRICS) return slot_key[q];
    snprintf(b, sizeof b, "band %d", q - MEASURE_BAND0);
    return b;
}

/* Levels: what the model misses, or what vector v (normalised, meas - model convention) does to the model. */
static json_t *levels_evidence(const dm_problem *D, int c, const double *v, int is_resid, char *w, size_t nw)
{
    int q = lead_slot(D);
    w[0] = 0;
    if (q < 0) return json_null();
    const identify_meas *m = &D->c[c].mm;
    double s = 0, s2 = 0, big = 0;
    int n = 0, at = -1;
    /* measured and model hot spots per side (y > 0 advancing) */
    int hm[2] = {-1, -1}, hd[2] = {-1, -1};
    double lm[2] = {0}, ld[2] = {0};
    for (size_t i = D->c[c].off; i < D->c[c].off + D->c[c].n; i++) {
        if (D->kind[i] != K_LEV || D->slot[i] != q) continue;
        double d = v[i] * D->sg[i]; /* dB: measured - model, or the change */
        s += d, s2 += d * d, n++;
        if (fabs(d) > fabs(big)) big = d, at = D->item[i];
        int o = D->item[i], sd = m->xyz[o].y_m > 0 ? 0 : 1;
        double meas = D->meas[i], model = D->meas[i] - D->r0[i] * D->sg[i] + (is_resid ? 0 : d);
        if (hm[sd] < 0 || meas > lm[sd]) hm[sd] = o, lm[sd] = meas;
        if (hd[sd] < 0 || model > ld[sd]) hd[sd] = o, ld[sd] = model;
    }
    if (!n) return json_null();
    json_t *hs = json_array();
    const char *side[2] = {"advancing", "retreating"};
    size_t len = 0;
    if (is_resid)
        len += (size_t)snprintf(w, nw, "%s %s %.1f dB on average (rms %.1f dB)", slot_name(q),
                                s / n > 0 ? "low by" : "high by", fabs(s / n), sqrt(s2 / n));
    else
        len +=
            (size_t)snprintf(w, nw, "%s %s %.1f dB on average, most (%+.1f dB) at %s (x %.2f, y %.2f m)", slot_name(q),
                             s > 0 ? "raised by" : "lowered by", fabs(s / n), big, at >= 0 ? m->label[at] : "?",
                             at >= 0 ? m->xyz[at].x_m : 0, at >= 0 ? m->xyz[at].y_m : 0);
    for (int k = 0; k < 2; k++) {
        if (hm[k] < 0) continue;
        double dl = ld[k] - lm[k], dx = m->xyz[hd[k]].x_m - m->xyz[hm[k]].x_m,
               dy = m->xyz[hd[k]].y_m - m->xyz[hm[k]].y_m;
        json_array_append_new(hs, json_pack("{s:s,s:s,s:f,s:s,s:f,s:f,s:f,s:f}", "side", side[k], "measured_observer",
                                            m->label[hm[k]], "measured_db", lm[k], "model_observer", m->label[hd[k]],
                                            "model_db", ld[k], "level_difference_db", dl, "dx_m", dx, "dy_m", dy));
        if (len < nw && (fabs(dl) >= 0.5 || hypot(dx, dy) > 0.05))
            len += (size_t)snprintf(w + len, nw - len, "; %s%s-side hot spot %.1f dB %s",
                                    is_resid ? "" : "with it the ", side[k], fabs(dl), dl < 0 ? "low" : "high");
        if (len < nw && hypot(dx, dy) > 0.05)
            len += (size_t)snprintf(w + len, nw - len, " and %.2f m %s", hypot(dx, dy),
                                    fabs(dx) >= fabs(dy) ? (dx < 0 ? "upstream" : "downstream")
                                                         : (dy * (k ? -1 : 1) > 0 ? "further out" : "further in"));
    }
    return json_pack("{s:s,s:f,s:f,s:o,s:s,s:f,s:o}", "metric", slot_name(q), "mean_db", s / n, "rms_db", sqrt(s2 / n),
                     "largest_db", num(big), "largest_at", at >= 0 ? m->label[at] : "", "observers", (double)n,
                     "hot_spots", hs);
}

/* Loads: the harmonic of v (C_n M^2) that carries most, with the measured and model content there. */
static json_t *loads_evidence(const dm_problem *D, int c, const double *v, int is_resid, char *w, size_t nw)
{
    w[0] = 0;
    const identify_meas *m = &D->c[c].mm;
    if (!m->has_loads) return json_null();
    int n = 0;
    size_t i0 = 0;
    for (size_t i = D->c[c].off; i < D->c[c].off + D->c[c].n; i++)
        if (D->kind[i] == K_LOAD) {
            if (!n) i0 = i;
            n++;
        }
    if (n < 3) return json_null();
    double *f = malloc(sizeof(double) * (size_t)n * 3);
    if (!f) return json_null();
    double *fm = f + n, *fd = fm + n;
    for (int k = 0; k < n; k++) {
        f[k] = v[i0 + (size_t)k] * D->sg[i0 + (size_t)k];
        fm[k] = D->meas[i0 + (size_t)k];
        fd[k] = fm[k] - D->r0[i0 + (size_t)k] * D->sg[i0 + (size_t)k];
    }
    int nh = (n - 1) / 2 < MEASURE_HARMONICS ? (n - 1) / 2 : MEASURE_HARMONICS;
    double mean, amp[MEASURE_HARMONICS + 1], ph[MEASURE_HARMONICS + 1], mm, am[MEASURE_HARMONICS + 1],
        pm[MEASURE_HARMONICS + 1], md, ad[MEASURE_HARMONICS + 1], pd[MEASURE_HARMONICS + 1];
    char err[128];
    json_t *j = json_null();
    if (!measure_harmonics(m->sl.azimuth_deg, f, n, nh, &mean, amp, ph, err, sizeof err) &&
        !measure_harmonics(m->sl.azimuth_deg, fm, n, nh, &mm, am, pm, err, sizeof err) &&
        !measure_harmonics(m->sl.azimuth_deg, fd, n, nh, &md, ad, pd, err, sizeof err)) {
        int hb = 1;
        double s2 = 0;
        for (int h = 1; h <= nh; h++)
            if (amp[h] > amp[hb]) hb = h;
        for (int k = 0; k < n; k++) s2 += f[k] * f[k];
        json_t *a = json_array();
        for (int h = 1; h <= nh; h++) json_array_append_new(a, num(amp[h]));
        j = json_pack("{s:f,s:f,s:f,s:i,s:f,s:f,s:o}", "r_over_R", m->sl.r_over_R, "rms_cn_m2", sqrt(s2 / n),
                      "mean_cn_m2", mean, "largest_harmonic", hb, "measured_amplitude", am[hb], "model_amplitude",
                      ad[hb], "amplitude_by_harmonic", a);
        if (is_resid)
            snprintf(w, nw,
                     "C_n M^2 at %.2f R misses the %d/rev content (measured amplitude %.3g, model %.3g; "
                     "difference rms %.3g)",
                     m->sl.r_over_R, hb, am[hb], ad[hb], sqrt(s2 / n));
        else if (sqrt(s2 / n) > 1e-6)
            snprintf(w, nw, "C_n M^2 at %.2f R changes most at %d/rev (amplitude %.3g)", m->sl.r_over_R, hb, amp[hb]);
        else
            snprintf(w, nw, "C_n M^2 unchanged");
    }
    free(f);
    return j;
}

/* Vortices: v's offsets per reference azimuth (model - measured for the residual: r = meas - model so the model
 * sits at -v). */
static json_t *vortices_evidence(const dm_problem *D, int c, const double *v, int is_resid, char *w, size_t nw)
{
    w[0] = 0;
    const identify_meas *m = &D->c[c].mm;
    if (!m->nvx) return json_null();
    double R = D->rot.r.radius_m;
    json_t *list = json_array();
    size_t len = 0;
    double worst = -1;
    for (int k = 0; k < m->nvx; k++) {
        int first = 1;
        for (int q = 0; q < k; q++) first &= fabs(m->vx[q].psi_ref_deg - m->vx[k].psi_ref_deg) > 1e-9;
        if (!first) continue;
        double s[3] = {0};
        int n = 0;
        for (size_t i = D->c[c].off; i < D->c[c].off + D->c[c].n; i++)
            if (D->kind[i] == K_VX && fabs(m->vx[D->item[i]].psi_ref_deg - m->vx[k].psi_ref_deg) < 1e-9) {
                s[D->slot[i]] += -v[i] * D->sg[i] / R; /* model - measured, in R */
                n += D->slot[i] == 0;
            }
        for (int a = 0; a < 3; a++) s[a] /= n ? n : 1;
        json_array_append_new(list, json_pack("{s:f,s:i,s:f,s:f,s:f}", "psi_ref_deg", m->vx[k].psi_ref_deg, "centres",
                                              n, "dx_R", s[0], "dy_R", s[1], "dz_R", s[2]));
        double big = fabs(s[2]) >= fabs(s[0]) ? fabs(s[2]) : fabs(s[0]);
        if (big > worst) {
            worst = big;
            if (fabs(s[2]) >= fabs(s[0]))
                len = (size_t)snprintf(w, nw, "vortex positions %.2f R too %s at psi = %.0f deg", fabs(s[2]),
                                       (s[2] > 0) == (is_resid != 0) ? "high" : "low", m->vx[k].psi_ref_deg);
            else
                len = (size_t)snprintf(w, nw, "vortex positions %.2f R too far %s at psi = %.0f deg", fabs(s[0]),
                                       (s[0] > 0) == (is_resid != 0) ? "downstream" : "upstream", m->vx[k].psi_ref_deg);
            if (!is_resid && big < 0.005)
                snprintf(w, nw, "leaves the vortex centres where they are");
            else if (!is_resid && len < nw) /* for a candidate's change the sense is "moves them" */
                snprintf(w, nw, "moves vortex centres %.2f R %s at psi = %.0f deg", big,
                         fabs(s[2]) >= fabs(s[0]) ? (s[2] < 0 ? "up" : "down") : (s[0] < 0 ? "aft" : "forward"),
                         m->vx[k].psi_ref_deg);
        }
    }
    return json_pack("{s:o}", "by_reference_azimuth", list);
}

/* Per condition and kind, the evidence of v (normalised), with the words. */
static json_t *evidence(const dm_problem *D, const double *v, int is_resid, char *text, size_t nt)
{
    json_t *conds = json_array();
    size_t len = 0;
    text[0] = 0;
    for (int c = 0; c < D->nc; c++) {
        if (!D->c[c].n) continue;
        char w[3][384];
        json_t *j = json_pack("{s:s,s:o,s:o,s:o}", "label", D->c[c].ic.label, "levels",
                              levels_evidence(D, c, v, is_resid, w[0], sizeof w[0]), "section_loads",
                              loads_evidence(D, c, v, is_resid, w[1], sizeof w[1]), "vortices",
                              vortices_evidence(D, c, v, is_resid, w[2], sizeof w[2]));
        char words[1200] = "";
        size_t wl = 0;
        for (int k = 0; k < 3; k++)
            if (w[k][0] && wl < sizeof words)
                wl += (size_t)snprintf(words + wl, sizeof words - wl, "%s%s", wl ? "; " : "", w[k]);
        json_object_set_new(j, "text", json_string(words));
        json_array_append_new(conds, j);
        if (len < nt)
            len += (size_t)snprintf(text + len, nt - len, "%s%s%s%s", len ? " | " : "",
                                    D->nc > 1 ? D->c[c].ic.label : "", D->nc > 1 ? ": " : "", words);
    }
    return conds;
}

/* Energy of v per kind into e[DM_KINDS]. */
static void kind_energy(const dm_problem *D, const double *v, double *e, int *cnt)
{
    for (int k = 0; k < DM_KINDS; k++) e[k] = 0, cnt[k] = 0;
    for (size_t i = 0; i < D->N; i++) e[D->kind[i]] += v[i] * v[i], cnt[D->kind[i]]++;
}

static json_t *cand_json(const dm_problem *D, const dm_cand *k, const double *rt, double et /* the model's chi2 */)
{
    const effects_effect *d = effects_get(k->effect);
    json_t *j = json_pack("{s:s,s:b}", "effect", d->name, "applicable", k->applicable);
    if (!k->applicable) {
        json_object_set_new(j, "explained_share", json_real(0));
        json_object_set_new(j, "expected_error_reduction", json_real(0));
        json_object_set_new(j, "score", json_real(0));
        json_object_set_new(j, "evidence", json_pack("{s:s}", "summary", k->why));
        return j;
    }
    json_object_set_new(j, "explained_share", num(k->share));
    json_object_set_new(j, "expected_error_reduction", num(1 - sqrt(fmax(0, 1 - k->share))));
    json_object_set_new(j, "score", num(k->score));
    json_object_set_new(j, "dof", json_integer(k->dof));
    json_object_set_new(j, "significant", json_boolean(k->significant));
    json_object_set_new(j, "amplitude", num(k->amplitude));
    json_object_set_new(j, "switched_on_chi2", num(k->direct_chi2));
    if (k->confirmed >= 0) json_object_set_new(j, "confirmed", json_boolean(k->confirmed));
    if (isfinite(k->confirmed_chi2)) {
        json_object_set_new(j, "confirmed_chi2", json_real(k->confirmed_chi2));
        json_object_set_new(j, "confirmed_reduced_chi2",
                            num(k->confirmed_chi2 / fmax(1, (double)D->N - D->q - k->nidx)));
    }
    json_t *sp = json_object();
    for (int i = 0; i < k->nidx; i++)
        json_object_set_new(sp, effects_param_get(k->idx[i])->name,
                            num(isfinite(k->confirmed_chi2) ? k->confirmed_params[i] : k->best[i]));
    double ek[DM_KINDS], er[DM_KINDS];
    int cnt[DM_KINDS];
    json_t *by = json_object();
    if (k->proj) {
        kind_energy(D, k->proj, ek, cnt);
        kind_energy(D, rt, er, cnt);
        for (int q = 0; q < DM_KINDS; q++)
            if (cnt[q])
                json_object_set_new(by, kind_name[q],
                                    json_pack("{s:o,s:o}", "explained_share", num(er[q] > 0 ? ek[q] / er[q] : 0),
                                              "residuals", json_integer(cnt[q])));
    }
    char where[2400] = "", text[3800];
    json_t *ev = k->proj && k->explained > 0
                     ? json_pack("{s:o}", "conditions", evidence(D, k->proj, 0, where, sizeof where))
                     : json_object();
    json_object_set_new(ev, "suggested_params", sp);
    json_object_set_new(ev, "by_kind", by);
    if (k->explained > 0)
        snprintf(text, sizeof text,
                 "explains %.0f %% of the normalised residual (score %.3g for %d directions%s); switched on it %s. "
                 "Signature: %s",
                 100 * k->share, k->score, k->dof,
                 k->significant ? ", beyond the noise floor"
                 : k->score > k->dof + SCREEN_SIGNIFICANCE * sqrt(2.0 * k->dof)
                     ? ", beyond the noise but too small a share"
                     : ", within the noise",
                 where, d->signature);
    else
        snprintf(text, sizeof text, "its signature (%s) does not appear in the residual", d->signature);
    if (k->confirmed == 0) {
        size_t len = strlen(text);
        snprintf(text + len, sizeof text - len,
                 ". NOT CONFIRMED: re-fitted with it (and the searched parameters) the chi-squared is %.4g against "
                 "the model's %.4g: the effect cannot follow the direction the screening credits it with",
                 k->confirmed_chi2, et);
    } else if (k->confirmed == 1) {
        size_t len = strlen(text);
        snprintf(text + len, sizeof text - len,
                 ". Confirmed: re-fitted with it the chi-squared falls from %.4g to %.4g", et, k->confirmed_chi2);
    }
    json_object_set_new(ev, "summary", json_string(text));
    json_object_set_new(j, "evidence", ev);
    return j;
}

static int cand_cmp(const void *a, const void *b)
{
    const dm_cand *x = a, *y = b;
    if (x->applicable != y->applicable) return y->applicable - x->applicable;
    return (x->score < y->score) - (x->score > y->score);
}

static json_t *diagnose(dm_problem *D, int nconfirm, int budget, int *fail)
{
    size_t N = D->N;
    double *par = malloc(sizeof(double) * (size_t)D->nc * (size_t)D->np * (size_t)(DM_MAX_SLOTS + 1));
    double *ws = malloc(sizeof(double) * N * (DM_TRIALS_1D + DM_MAX_P + 2));
    double *rt = malloc(sizeof(double) * N * 2);
    int ne = effects_count();
    dm_cand *K = calloc((size_t)ne, sizeof *K);
    if (!par || !ws || !rt || !K) {
        free(par), free(ws), free(rt), free(K);
        return *fail = ENGINE_ENOMEM, NULL;
    }
    /* the model: layout, r0 = measured - model */
    for (int c = 0; c < D->nc; c++)
        if (D->c[c].n && eval_cond(D, c, 0, D->par + (size_t)c * (size_t)D->np, D->effects, D->r0 + D->c[c].off, 1)) {
            free(par), free(ws), free(rt), free(K);
            return *fail = ENGINE_EINVAL, NULL;
        }
    for (size_t i = 0; i < N; i++) D->r0[i] = -D->r0[i];
    /* the nuisance columns, by forward differences in unit coordinates (one condition each unless shared) */
    int rc = 0;
    for (int z = 0; z < D->nz && !rc; z++) {
        const effects_param *p = effects_param_get(D->zk[z]);
        memcpy(par, D->par, sizeof(double) * (size_t)D->nc * (size_t)D->np);
        double *col = D->Q + (size_t)z * N;
        for (size_t i = 0; i < N; i++) col[i] = 0;
        for (int c = 0; c < D->nc && !rc; c++) {
            if (!D->c[c].n || (D->zc[z] >= 0 && D->zc[z] != c)) continue;
            double *pc = par + (size_t)c * (size_t)D->np;
            double u = to_unit(p->lo, p->hi, pc[D->zk[z]]), h = u + DM_STEP <= 1 ? DM_STEP : -DM_STEP;
            pc[D->zk[z]] = to_value(p->lo, p->hi, u + h);
            rc = eval_cond(D, c, 0, pc, D->effects, col + D->c[c].off, 0);
            for (size_t i = D->c[c].off; i < D->c[c].off + D->c[c].n; i++) col[i] = (col[i] + D->r0[i]) / h;
        }
    }
    D->q = rc ? 0 : signature_orthonormalise(D->Q, D->nz, N);
    /* r~ = r0 off the nuisance */
    memcpy(rt, D->r0, sizeof(double) * N);
    for (int j = 0; j < D->q; j++) {
        double a = dot(D->Q + (size_t)j * N, D->r0, N);
        for (size_t i = 0; i < N; i++) rt[i] -= a * D->Q[(size_t)j * N + i];
    }
    double E = dot(D->r0, D->r0, N), Et = dot(rt, rt, N), nu = (double)N - D->q;
    int nk = 0;
    for (int e = 0; e < ne && !rc; e++) {
        if (D->effects[e]) continue;
        dm_cand *k = &K[nk++];
        cand_init(D, k, e);
        if (k->applicable && screen_cand(D, k, ws, par)) rc = -1;
        k->score = k->explained; /* already in noise variances: the entries are normalised */
        k->share = Et > 0 ? k->explained / Et : 0;
        k->significant = k->applicable && k->dof > 0 && k->score > k->dof + SCREEN_SIGNIFICANCE * sqrt(2.0 * k->dof) &&
                         k->share >= SCREEN_MIN_SHARE;
    }
    qsort(K, (size_t)nk, sizeof *K, cand_cmp);
    for (int i = 0; i < nk && i < nconfirm && !rc; i++)
        if (K[i].applicable && K[i].explained > 0 && K[i].share >= SCREEN_CONFIRM_SHARE)
            K[i].confirmed_chi2 = confirm_cand(D, &K[i], budget, par);
    /* confirmed when the re-fit with the effect lowers the chi-squared by at least half of what the
       screening credits it with (the linearised score can credit a direction the effect cannot
       follow at its own amplitude) */
    for (int i = 0; i < nk; i++)
        K[i].confirmed = !isfinite(K[i].confirmed_chi2) ? -1 : E - K[i].confirmed_chi2 >= 0.5 * K[i].score;
    json_t *out = NULL;
    if (!rc) {
        char text[3200], rtext[2400];
        json_t *cands = json_array();
        for (int i = 0; i < nk; i++) json_array_append_new(cands, cand_json(D, &K[i], rt, E));
        int any = nk > 0 && K[0].significant && K[0].confirmed != 0;
        /* what is left after the leading significant candidate */
        memcpy(rt + N, rt, sizeof(double) * N);
        if (any)
            for (size_t i = 0; i < N; i++) rt[N + i] -= K[0].proj[i];
        double Eu = dot(rt + N, rt + N, N), nu_u = nu - (any ? K[0].dof : 0);
        double thr = SCREEN_SIGNIFICANCE * sqrt(2.0 * fmax(1, nu_u));
        int beyond = Eu - nu_u > thr;
        json_t *ce = evidence(D, D->r0, 1, rtext, sizeof rtext);
        if (beyond)
            snprintf(text, sizeof text,
                     "%sthe residual left (chi2 %.4g over %.0f degrees of freedom, %.2f per residual) is above the "
                     "noise floor; it reads: %s",
                     any ? "" : "no catalogued effect explains the residual beyond the noise floor: ", Eu, nu_u,
                     Eu / fmax(1, nu_u), rtext);
        else
            snprintf(text, sizeof text,
                     "%sthe residual left is at the noise floor (chi2 %.4g over %.0f degrees of freedom, %.2f per "
                     "residual; threshold %.4g)",
                     any ? "" : "no catalogued effect is missing: ", Eu, nu_u, Eu / fmax(1, nu_u), nu_u + thr);
        double ek[DM_KINDS];
        int cnt[DM_KINDS];
        kind_energy(D, D->r0, ek, cnt);
        json_t *kinds = json_object();
        for (int q = 0; q < DM_KINDS; q++)
            if (cnt[q])
                json_object_set_new(
                    kinds, kind_name[q],
                    json_pack("{s:i,s:f,s:f}", "residuals", cnt[q], "chi2", ek[q], "reduced_chi2", ek[q] / cnt[q]));
        json_t *nz = json_array();
        for (int z = 0; z < D->nz; z++)
            json_array_append_new(nz, json_pack("{s:s,s:s}", "parameter", effects_param_get(D->zk[z])->name,
                                                "condition", D->zc[z] < 0 ? "(all)" : D->c[D->zc[z]].ic.label));
        out = json_pack("{s:o,s:o,s:o,s:o,s:o,s:i,s:o,s:o,s:o}", "error", num(E), "noise_floor", num((double)N),
                        "residuals", json_integer((json_int_t)N), "kinds", kinds, "nuisance", nz, "nuisance_rank", D->q,
                        "evidence", ce, "candidates", cands, "unexplained",
                        json_pack("{s:f,s:f,s:f,s:f,s:b,s:s,s:s}", "chi2", Eu, "degrees_of_freedom", nu_u,
                                  "reduced_chi2", Eu / fmax(1, nu_u), "threshold_chi2", nu_u + thr, "beyond_noise",
                                  beyond, "text", rtext, "summary", text));
        json_object_set_new(out, "residual_text", json_string(rtext));
        if (!out) rc = ENGINE_ENOMEM;
    }
    for (int i = 0; i < nk; i++) free(K[i].proj);
    free(K), free(par), free(ws), free(rt);
    if (rc) *fail = rc == ENGINE_ENOMEM ? rc : ENGINE_EINVAL;
    return out;
}

static const char *METHOD =
    "the residual r = (measured - model) / sigma over every level, C_n M^2 sample and vortex-centre component "
    "(each normalised by its own uncertainty); the model's searched parameters (and T1c, T1s, D0 where a condition "
    "has no time history) projected out as nuisance; each missing effect switched on at trial settings of its "
    "parameters, the best (r leaning its way) kept with the derivatives there; score = explained chi2 (chi-squared "
    "with dof directions if the effect is absent); confirmation: a damped Gauss-Newton re-fit of the effect's and "
    "the nuisance parameters; the residual is at the noise floor while chi2 - nu <= 6 sqrt(2 nu)";

int api_diagnose_measure(api_ctx *ctx, const api_request *req, api_response *res, json_t **extra)
{
    *extra = NULL;
    char buf[32];
    long long model_id = api_parse_id(req->id);
    if (!model_id || !api_arg(req, "dataset", buf, sizeof buf)) return 0; /* the caller's refusals */
    long long dataset_id = api_parse_id(buf);
    if (!dataset_id) return 0;
    db_conn *db = api_conn(ctx, res);
    if (!db) return res->status;
    char *doc = NULL;
    if (db_dataset_get(db, dataset_id, &doc) != DB_OK) return 0;
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    int any = 0, th = 0;
    size_t i, k;
    json_t *jc, *o;
    json_array_foreach(json_object_get(ds, "conditions"), i, jc)
    {
        any |= json_object_get(jc, "section_loads") || json_array_size(json_object_get(jc, "vortices"));
        json_array_foreach(json_object_get(jc, "observers"), k, o)
        {
            any |= json_object_get(o, "levels") != NULL;
            th |= json_object_get(o, "pressure_pa") != NULL;
        }
    }
    if (!any) {
        json_decref(ds);
        return 0;
    }
    long confirm = SCREEN_CONFIRM, budget = SCREEN_CONFIRM_ITER;
    if (api_arg(req, "confirm", buf, sizeof buf)) confirm = strtol(buf, NULL, 10); /* validated by the caller too */
    if (api_arg(req, "confirm_iterations", buf, sizeof buf)) budget = strtol(buf, NULL, 10);
    if (confirm < 0 || confirm > 5 || budget < 0 || budget > 2000) {
        json_decref(ds);
        return api_problem(res, API_P_BAD_REQUEST, "confirm", "confirm must be 0..5 and confirm_iterations 0..2000");
    }
    dm_problem D = {.model_id = model_id, .dataset_id = dataset_id, .ctx = ctx, .th = th};
    int rc = load(ctx, req, &D, ds, res);
    json_decref(ds);
    json_t *out = NULL;
    if (!rc && D.none) {
        dm_free(&D);
        return 0;
    }
    if (!rc) {
        int fail = 0;
        out = diagnose(&D, (int)confirm, (int)budget, &fail);
        if (!out)
            rc = fail == ENGINE_ENOMEM ? api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory")
                                       : api_problem(res, API_P_VALIDATION, "dataset",
                                                     "the engine cannot evaluate the model on the dataset");
    }
    if (!rc) {
        json_object_set_new(out, "method", json_string(METHOD));
        json_object_set_new(out, "errors",
                            json_string("chi2: sum of squared normalised residuals, each kind's weighted by its "
                                        "kind_weights entry; noise_floor: its expectation (the residual count) if "
                                        "the model were right"));
        json_object_set_new(out, "kind_weights",
                            json_pack("{s:f,s:f,s:f,s:f}", "pressure", D.kw.pressure, "levels", D.kw.levels,
                                      "section_loads", D.kw.section_loads, "vortices", D.kw.vortices));
    }
    const char *mode = D.mode[0] ? D.mode : "per_condition";
    char modebuf[32];
    snprintf(modebuf, sizeof modebuf, "%s", mode);
    dm_free(&D);
    if (rc) return res->status;
    if (th) {
        *extra = out;
        return 0;
    }
    json_object_set_new(out, "model_id", json_integer((json_int_t)model_id));
    json_object_set_new(out, "dataset_id", json_integer((json_int_t)dataset_id));
    json_object_set_new(out, "mode", json_string(modebuf));
    res->json = out;
    res->status = 200;
    return 200;
}

void api_diagnose_measure_merge(json_t *answer, json_t *mx)
{
    if (!answer || !mx) {
        json_decref(mx);
        return;
    }
    json_t *pc = json_object_get(answer, "candidates"), *mc = json_object_get(mx, "candidates"), *c, *m;
    json_t *wp = json_object_get(json_object_get(mx, "kind_weights"), "pressure");
    double w_pressure = wp ? json_number_value(wp) : 1; /* the time histories' weight in the summed score */
    size_t i, j;
    json_array_foreach(pc, i, c)
    {
        const char *e = json_string_value(json_object_get(c, "effect"));
        double s = w_pressure * json_number_value(json_object_get(c, "score")),
               dof = w_pressure > 0 ? json_number_value(json_object_get(c, "dof")) : 0;
        json_array_foreach(mc, j, m)
        {
            if (!e || strcmp(e, json_string_value(json_object_get(m, "effect"))
                                    ? json_string_value(json_object_get(m, "effect"))
                                    : ""))
                continue;
            s += json_number_value(json_object_get(m, "score"));
            dof += json_number_value(json_object_get(m, "dof"));
            json_object_set_new(c, "measurements",
                                json_pack("{s:O,s:O,s:O,s:O}", "score", json_object_get(m, "score"), "dof",
                                          json_object_get(m, "dof") ? json_object_get(m, "dof") : json_null(),
                                          "explained_share", json_object_get(m, "explained_share"), "evidence",
                                          json_object_get(m, "evidence")));
        }
        json_object_set_new(c, "combined_score", json_real(isfinite(s) ? s : 0));
        json_object_set_new(c, "combined_dof", json_real(isfinite(dof) ? dof : 0));
    }
    /* re-rank: applicable first, then by the summed score (insertion sort of a short list) */
    size_t n = json_array_size(pc);
    for (i = 1; i < n; i++)
        for (j = i; j > 0; j--) {
            json_t *a = json_array_get(pc, j - 1), *b = json_array_get(pc, j);
            int aa = json_is_true(json_object_get(a, "applicable")),
                ab = json_is_true(json_object_get(b, "applicable"));
            double sa = json_number_value(json_object_get(a, "combined_score")),
                   sb = json_number_value(json_object_get(b, "combined_score"));
            if (ab > aa || (ab == aa && sb > sa)) {
                json_incref(a);
                json_array_set(pc, j - 1, b);
                json_array_set_new(pc, j, a);
            } else
                break;
        }
    json_object_set_new(answer, "measurements", mx);
}
