/* identify_measure.c — levels, section loads and vortex centres in the
 * identification objective (identify_measure.h). */
#include "api/identify_measure.h"
#include "engine/effects.h"
#include "engine/signal/bands.h"

#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int m_fail(int st, char *field, size_t fn, const char *f, char *msg, size_t mn, const char *m)
{
    if (field && fn) snprintf(field, fn, "%s", f ? f : "");
    if (msg && mn) snprintf(msg, mn, "%s", m);
    return st;
}

void identify_meas_free(identify_meas *m)
{
    if (!m) return;
    free(m->xyz);
    free(m->lv);
    free(m->w);
    free(m->label);
    free(m->sl_buf);
    free(m->vx);
    free(m->vside);
    free(m->vlabel);
    memset(m, 0, sizeof *m);
}

int identify_meas_any(const identify_meas *m) { return m && (m->nlev > 0 || m->has_loads || m->nvx > 0); }

static const char *const slot_key[MEASURE_NMETRICS] = {"oaspl_db", "bvispl_db", "lfspl_db", "dba"};

/* Samples per revolution the levels need: BVISPL's blade-passage harmonic
 * 40 (rotor harmonic 40 b) and the highest measured band's upper edge, below
 * the Nyquist frequency; a power of two in 256 .. 4096. */
static int level_samples(int blades, int top_band, double period_s)
{
    double nh = 40.0 * (blades > 0 ? blades : 1);
    if (top_band >= 0 && period_s > 0) {
        double lo, hi;
        bands_edges(top_band, &lo, &hi);
        if (hi * period_s > nh) nh = hi * period_s;
    }
    int n = 256;
    while (n < 4096 && n < 2 * nh + 2) n *= 2;
    return n;
}

int identify_meas_read(identify_meas *m, const json_t *jc, int blades, double period_s, const json_t *weights,
                       char *field, size_t fn, char *msg, size_t mn)
{
    memset(m, 0, sizeof *m);
    const json_t *obs = json_object_get(jc, "observers");
    size_t i;
    json_t *o;
    int nl = 0;
    json_array_foreach(obs, i, o) if (json_object_get(o, "levels")) nl++;
    size_t un = (size_t)(nl > 0 ? nl : 1);
    m->xyz = calloc(un, sizeof *m->xyz);
    m->lv = calloc(un, sizeof *m->lv);
    m->w = calloc(un * 3, sizeof(double));
    m->az = m->w ? m->w + un : NULL;
    m->el = m->w ? m->w + 2 * un : NULL;
    m->label = calloc(un, sizeof *m->label);
    if (!m->xyz || !m->lv || !m->w || !m->label)
        return m_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory for the levels");
    int top_band = -1;
    json_array_foreach(obs, i, o)
    {
        const json_t *L = json_object_get(o, "levels");
        if (!L) continue;
        int k = m->nlev;
        char f[64];
        snprintf(f, sizeof f, "observers[%zu]", i);
        api_invalid e = {0};
        double r;
        if (api_observer_position_v(o, f, &m->xyz[k], &m->az[k], &m->el[k], &r, &e))
            return m_fail(ENGINE_EINVAL, field, fn, f, msg, mn, "an observer with levels has no position");
        const char *lab = json_string_value(json_object_get(o, "label"));
        snprintf(m->label[k], sizeof m->label[k], "%s", lab ? lab : "");
        json_t *pw = json_object_get(o, "weight");
        double w = pw ? json_number_value(pw) : 1.0;
        json_t *wl = lab ? json_object_get(weights, lab) : NULL;
        if (wl) w = json_number_value(wl);
        m->w[k] = w;
        measure_level *lv = &m->lv[k];
        double sg = json_number_value(json_object_get(L, "sigma_db"));
        if (!(sg > 0)) sg = MEASURE_DEFAULT_SIGMA_DB;
        /* a weight w multiplies the squared normalised miss: sigma / sqrt(w); w = 0 drops the observer */
        lv->sigma_db = w > 0 ? sg / sqrt(w) : sg;
        for (int s = 0; s < MEASURE_NMETRICS; s++) {
            json_t *v = json_object_get(L, slot_key[s]);
            if (json_is_number(v) && w > 0) {
                lv->has[s] = 1;
                lv->db[s] = json_number_value(v);
            }
        }
        const json_t *b = json_object_get(L, "bands_db");
        for (int q = 0; q < BANDS_N && b; q++) {
            json_t *v = json_array_get(b, (size_t)q);
            if (json_is_number(v) && w > 0) {
                lv->has[MEASURE_BAND0 + q] = 1;
                lv->db[MEASURE_BAND0 + q] = json_number_value(v);
                if (q > top_band) top_band = q;
            }
        }
        m->nlev++;
    }
    m->samples = level_samples(blades, top_band, period_s);
    const json_t *sl = json_object_get(jc, "section_loads");
    if (sl) {
        const json_t *az = json_object_get(sl, "azimuth_deg"), *cn = json_object_get(sl, "cn_m2"),
                     *cm = json_object_get(sl, "cm_m2");
        int ns = (int)json_array_size(az);
        m->sl_buf = malloc(sizeof(double) * (size_t)(ns > 0 ? ns : 1) * 3);
        if (!m->sl_buf) return m_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory for the loads");
        for (int k = 0; k < ns; k++) {
            m->sl_buf[k] = json_number_value(json_array_get(az, (size_t)k));
            m->sl_buf[ns + k] = json_number_value(json_array_get(cn, (size_t)k));
            m->sl_buf[2 * ns + k] = cm ? json_number_value(json_array_get(cm, (size_t)k)) : NAN;
        }
        m->sl = (measure_section_loads){json_number_value(json_object_get(sl, "r_over_R")), ns, m->sl_buf,
                                        m->sl_buf + ns, cm ? m->sl_buf + 2 * ns : NULL,
                                        /* the dataset's field (api/datasets.c): "sigma" was never stored */
                                        json_number_value(json_object_get(sl, "sigma_cn_m2"))};
        m->has_loads = ns > 0;
    }
    const json_t *vx = json_object_get(jc, "vortices");
    int nv = (int)json_array_size(vx);
    if (nv > 0) {
        m->vx = calloc((size_t)nv, sizeof *m->vx);
        m->vside = calloc((size_t)nv, sizeof *m->vside);
        m->vlabel = calloc((size_t)nv, sizeof *m->vlabel);
        if (!m->vx || !m->vside || !m->vlabel)
            return m_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory for the vortices");
        for (int k = 0; k < nv; k++) {
            const json_t *v = json_array_get(vx, (size_t)k);
            m->vx[k].psi_ref_deg = json_number_value(json_object_get(v, "psi_ref_deg"));
            m->vx[k].x_m = json_number_value(json_object_get(v, "x_m"));
            m->vx[k].y_m = json_number_value(json_object_get(v, "y_m"));
            m->vx[k].z_m = json_number_value(json_object_get(v, "z_m"));
            m->vx[k].core_radius_m = json_number_value(json_object_get(v, "core_radius_m"));
            /* the right age: no older than a vortex can be and still lie over the disc (measure.h) */
            m->vx[k].max_age_deg = measure_vortex_age_window_deg(
                json_number_value(json_object_get(json_object_get(jc, "condition"), "mu")));
            const char *sd = json_string_value(json_object_get(v, "side"));
            const char *lb = json_string_value(json_object_get(v, "label"));
            snprintf(m->vside[k], sizeof m->vside[k], "%s", sd ? sd : "");
            snprintf(m->vlabel[k], sizeof m->vlabel[k], "%s", lb ? lb : "");
        }
        m->nvx = nv;
    }
    return 0;
}

/* ---- one evaluator ---- */

struct identify_meas_eval {
    const identify_meas *m;
    engine_workspace *ews;
    measure_workspace *mw;
    measure_levels set;
    measure_levels_result lr;
    measure_loads_result ld;
    measure_vortex_result vr;
    engine_result r;
};

void identify_meas_eval_free(identify_meas_eval *e)
{
    if (!e) return;
    measure_workspace_free(e->mw);
    engine_workspace_free(e->ews);
    free(e);
}

identify_meas_eval *identify_meas_eval_alloc(const api_rotor *rotor, const identify_meas *m, char *err, size_t n)
{
    identify_meas_eval *e = calloc(1, sizeof *e);
    if (!e) return snprintf(err, n, "out of memory for the measurement workspaces"), NULL;
    e->m = m;
    engine_options opt = {0};
    opt.samples = m->samples > 0 ? m->samples : 256;
    /* without level observers the section loads and the wake still need an
     * evaluation: one observer far below the hub, its levels unused */
    static const engine_observer below = {0, 0, -10};
    e->ews = engine_workspace_alloc(&rotor->r, m->nlev ? m->xyz : &below, m->nlev ? m->nlev : 1, &opt, err, n);
    measure_sizes sz = {m->nlev, m->has_loads ? m->sl.n : 0, m->nvx};
    if (e->ews) e->mw = measure_workspace_alloc(e->ews, &rotor->r, &sz, err, n);
    if (!e->ews || !e->mw) {
        identify_meas_eval_free(e);
        return NULL;
    }
    e->set = (measure_levels){m->nlev, m->lv, NULL};
    return e;
}

int identify_meas_eval_run(identify_meas_eval *e, const engine_condition *cond, const double *params,
                           const unsigned char *effects, const identify_kind_weights *kw, identify_meas_out *out,
                           char *err, size_t n)
{
    const identify_meas *m = e->m;
    memset(out, 0, sizeof *out);
    int rc = engine_evaluate(e->ews, cond, params, effects, &e->r, err, n);
    if (rc) return rc;
    out->engine = &e->r;
    if (m->nlev && (rc = measure_levels_residual(e->mw, e->ews, &e->r, &e->set, &e->lr, err, n))) return rc;
    if (m->has_loads && (rc = measure_section_loads_residual(e->mw, e->ews, &m->sl, &e->ld, err, n))) return rc;
    if (m->nvx && (rc = measure_vortex_residual(e->mw, e->ews, cond, params, effects, m->vx, m->nvx, &e->vr, err, n)))
        return rc;
    out->levels = m->nlev ? &e->lr : NULL;
    out->loads = m->has_loads ? &e->ld : NULL;
    out->vortices = m->nvx ? &e->vr : NULL;
    out->n_levels = out->levels ? e->lr.count : 0;
    out->n_loads = out->loads ? e->ld.count : 0;
    out->n_vortices = out->vortices ? e->vr.count : 0;
    out->J_levels = out->n_levels ? e->lr.mean_sq : 0;
    out->J_loads = out->n_loads ? e->ld.mean_sq : 0;
    out->J_vortices = out->n_vortices ? e->vr.mean_sq : 0;
    measure_kind_weights w = {1, 1, 1};
    if (kw) w = (measure_kind_weights){kw->levels, kw->section_loads, kw->vortices};
    return measure_objective(&w, out->levels, out->loads, out->vortices, &out->J, err, n);
}

int identify_kind_weights_parse(const json_t *j, identify_kind_weights *kw, api_response *res)
{
    static const char *const known[] = {"pressure", "levels", "section_loads", "vortices", NULL};
    *kw = (identify_kind_weights){1, 1, 1, 1};
    if (!j) return 0;
    if (!json_is_object(j))
        return api_problem(
            res, API_P_VALIDATION, "kind_weights",
            "kind_weights must be an object of kind: weight (pressure, levels, section_loads, vortices)");
    if (api_only_keys(j, "kind_weights", known, res)) return res->status;
    double *dst[4] = {&kw->pressure, &kw->levels, &kw->section_loads, &kw->vortices};
    for (int k = 0; k < 4; k++) {
        json_t *v = json_object_get(j, known[k]);
        if (!v) continue;
        char f[48];
        snprintf(f, sizeof f, "kind_weights.%s", known[k]);
        if (!json_is_number(v) || !isfinite(json_number_value(v)) || json_number_value(v) < 0)
            return api_problem(res, API_P_VALIDATION, f, "%s must be a non-negative number", f);
        *dst[k] = json_number_value(v);
    }
    return 0;
}

/* ---- the job's problem ---- */

struct identify_mproblem {
    const api_rotor *rotor;
    identify_cond *conds;
    int ncond, nthreads, hold;
    identify_kind_weights kw;
    identify_meas *meas;       /* [ncond] */
    identify_meas_eval **eval; /* [nthreads][ncond] (NULL where a condition has none) */
    /* the swarm's coarse subset: a spread subset of the level observers (the
     * loads and vortices borrowed from meas), NULL-able per condition */
    identify_meas *coarse;      /* [ncond], nlev 0 where no subset is used */
    identify_meas_eval **ceval; /* [nthreads][ncond] */
    atomic_int use_coarse;
};

/* The coarse subset of m: every stride-th level observer, stride =
 * ceil(nlev / IDENTIFY_COARSE_LEVELS); the loads and vortices shared. 0 when
 * m has few enough observers (cm->nlev stays 0), -1 out of memory. */
static int coarse_make(identify_meas *cm, const identify_meas *m)
{
    memset(cm, 0, sizeof *cm);
    if (m->nlev <= IDENTIFY_COARSE_LEVELS) return 0;
    int stride = (m->nlev + IDENTIFY_COARSE_LEVELS - 1) / IDENTIFY_COARSE_LEVELS;
    int n = (m->nlev + stride - 1) / stride;
    cm->xyz = calloc((size_t)n, sizeof *cm->xyz);
    cm->lv = calloc((size_t)n, sizeof *cm->lv);
    if (!cm->xyz || !cm->lv) return -1;
    for (int o = 0, k = 0; o < m->nlev; o += stride, k++) {
        cm->xyz[k] = m->xyz[o];
        cm->lv[k] = m->lv[o];
    }
    cm->nlev = n;
    cm->has_loads = m->has_loads;
    cm->sl = m->sl;
    cm->nvx = m->nvx;
    cm->vx = m->vx;
    cm->samples = m->samples;
    return 0;
}

static void coarse_free(identify_meas *cm)
{
    free(cm->xyz);
    free(cm->lv);
}

void identify_mproblem_coarse(identify_mproblem *M, int on)
{
    if (M) atomic_store(&M->use_coarse, on);
}

void identify_mproblem_free(identify_mproblem *M)
{
    if (!M) return;
    for (int t = 0; M->eval && t < M->nthreads; t++)
        for (int c = 0; c < M->ncond; c++) identify_meas_eval_free(M->eval[(size_t)t * M->ncond + c]);
    for (int t = 0; M->ceval && t < M->nthreads; t++)
        for (int c = 0; c < M->ncond; c++) identify_meas_eval_free(M->ceval[(size_t)t * M->ncond + c]);
    free(M->eval);
    free(M->ceval);
    for (int c = 0; M->coarse && c < M->ncond; c++) coarse_free(&M->coarse[c]);
    free(M->coarse);
    for (int c = 0; M->meas && c < M->ncond; c++) identify_meas_free(&M->meas[c]);
    free(M->meas);
    free(M);
}

identify_mproblem *identify_mproblem_alloc(const api_rotor *rotor, const json_t *jconds, identify_cond *conds,
                                           int ncond, const json_t *rq, char *err, size_t n)
{
    err[0] = 0;
    int any = 0;
    for (int c = 0; c < ncond && !any; c++) {
        const json_t *jc = json_array_get(jconds, (size_t)c);
        size_t i;
        json_t *o;
        any = json_object_get(jc, "section_loads") || json_array_size(json_object_get(jc, "vortices"));
        json_array_foreach(json_object_get(jc, "observers"), i, o) any |= json_object_get(o, "levels") != NULL;
    }
    if (!any) return NULL;
    identify_mproblem *M = calloc(1, sizeof *M);
    if (!M || !(M->meas = calloc((size_t)ncond, sizeof *M->meas))) {
        free(M);
        snprintf(err, n, "out of memory for the measurements");
        return NULL;
    }
    M->rotor = rotor;
    M->conds = conds;
    M->ncond = ncond;
    const char *h = json_string_value(json_object_get(rq, "harmonics"));
    M->hold = h && !strcmp(h, "hold");
    api_response res = {0};
    if (identify_kind_weights_parse(json_object_get(rq, "kind_weights"), &M->kw, &res)) {
        api_response_clear(&res);
        identify_mproblem_free(M);
        snprintf(err, n, "kind_weights are invalid");
        return NULL;
    }
    for (int c = 0; c < ncond; c++) {
        char field[64] = "", msg[192] = "";
        if (identify_meas_read(&M->meas[c], json_array_get(jconds, (size_t)c), rotor->r.blades, conds[c].period_s,
                               json_object_get(rq, "weights"), field, sizeof field, msg, sizeof msg)) {
            snprintf(err, n, "condition %s: %s%s%s", conds[c].label, field, field[0] ? ": " : "", msg);
            identify_mproblem_free(M);
            return NULL;
        }
    }
    return M;
}

int identify_mproblem_threads(identify_mproblem *M, int nthreads, char *err, size_t n)
{
    M->nthreads = nthreads;
    M->eval = calloc((size_t)nthreads * (size_t)M->ncond, sizeof *M->eval);
    M->ceval = calloc((size_t)nthreads * (size_t)M->ncond, sizeof *M->ceval);
    M->coarse = calloc((size_t)M->ncond, sizeof *M->coarse);
    if (!M->eval || !M->ceval || !M->coarse)
        return snprintf(err, n, "out of memory for the measurement workspaces"), -1;
    for (int c = 0; c < M->ncond; c++)
        if (coarse_make(&M->coarse[c], &M->meas[c])) return snprintf(err, n, "out of memory for the coarse subset"), -1;
    for (int t = 0; t < nthreads; t++)
        for (int c = 0; c < M->ncond; c++) {
            if (!identify_meas_any(&M->meas[c])) continue;
            identify_meas_eval *e = identify_meas_eval_alloc(M->rotor, &M->meas[c], err, n);
            if (!e) return -1;
            M->eval[(size_t)t * M->ncond + c] = e;
            if (M->coarse[c].nlev > 0) {
                if (!(e = identify_meas_eval_alloc(M->rotor, &M->coarse[c], err, n))) return -1;
                M->ceval[(size_t)t * M->ncond + c] = e;
            }
        }
    return 0;
}

int identify_mproblem_set_unsolved(const identify_cond *conds, int c0, int c1)
{
    for (int c = c0; c < c1; c++)
        if (conds[c].nobs > 0) return 0;
    return 1;
}

int identify_mproblem_hold(const identify_mproblem *M) { return M && M->hold; }

int identify_mproblem_cond_any(const identify_mproblem *M, int c)
{
    return M && c >= 0 && c < M->ncond && identify_meas_any(&M->meas[c]);
}

int identify_mproblem_searched_harmonic(int k)
{
    /* T0 is held at 1: it is the mean thrust over the nominal C_T rho A (Omega R)^2 and the condition gives C_T;
     * searched from levels it trades against the wake's strength and can reach a thrustless rotor that fits a
     * level map (HART II: T0 0.1) while its airloads are wrong */
    return k == EFFECTS_P_TNC(1) || k == EFFECTS_P_TNS(1) || k == EFFECTS_P_D0;
}

/* J_pressure of condition c (index ci in sv) from the solver's last evaluation. */
static double pressure_part(const identify_cond *C, const identify_solver *sv, int ci, double *wsum)
{
    double s = 0, ws = 0;
    const size_t off = sv->off[ci];
    for (int o = 0; o < C->nobs; o++) {
        const double *mo = sv->model + off + (size_t)o * C->samples, *me = sv->meas + off + (size_t)o * C->samples;
        double rr = 0, mm = 0;
        for (int k = 0; k < C->samples; k++) {
            double d = mo[k] - me[k];
            rr += d * d;
            mm += me[k] * me[k];
        }
        double sg = C->noise[o] > 0 ? C->noise[o] : IDENTIFY_PRESSURE_SIGMA_REL * sqrt(mm / C->samples);
        if (!(sg > 0)) sg = 1e-3; /* a silent record: 1 mPa */
        s += C->w[o] * rr / (C->samples * sg * sg);
        ws += C->w[o];
    }
    *wsum = ws;
    return ws > 0 ? s / ws : 0;
}

static double cond_objective(identify_mproblem *M, int t, int c, int ci, const identify_solver *sv, const double *full,
                             const unsigned char *effects, identify_meas_out *out, double *Jp)
{
    double ws = 0;
    *Jp = M->conds[c].nobs > 0 ? pressure_part(&M->conds[c], sv, ci, &ws) : 0;
    double J = M->kw.pressure * *Jp;
    memset(out, 0, sizeof *out);
    identify_meas_eval *e = M->eval[(size_t)t * M->ncond + c];
    if (atomic_load(&M->use_coarse) && M->ceval[(size_t)t * M->ncond + c]) e = M->ceval[(size_t)t * M->ncond + c];
    if (e) {
        char err[192];
        if (identify_meas_eval_run(e, &M->conds[c].cond, full, effects, &M->kw, out, err, sizeof err)) { return NAN; }
        J += out->J;
    }
    return J;
}

double identify_mproblem_error(identify_mproblem *M, int t, int c0, int c1, const identify_solver *sv,
                               const double *full, const unsigned char *effects)
{
    double J = 0;
    for (int c = c0; c < c1; c++) {
        identify_meas_out out;
        double Jp;
        double j = cond_objective(M, t, c, c - c0, sv, full, effects, &out, &Jp);
        if (!isfinite(j)) return NAN;
        J += j;
    }
    return J;
}

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

double identify_mproblem_report(identify_mproblem *M, int c, int shared, const identify_solver *sv, const double *full,
                                const unsigned char *effects, json_t *rep)
{
    identify_meas_out out;
    double Jp;
    double J = cond_objective(M, 0, c, shared ? c : 0, sv, full, effects, &out, &Jp);
    if (!rep) return J;
    json_t *kinds = json_object();
    if (M->conds[c].nobs > 0)
        json_object_set_new(kinds, "pressure",
                            json_pack("{s:o,s:f,s:i}", "mean_sq_norm", num(Jp), "weight", M->kw.pressure, "observers",
                                      M->conds[c].nobs));
    const identify_meas *m = &M->meas[c];
    if (out.levels) {
        /* BVISPL statistics over the observers that measure it */
        double s = 0, s2 = 0;
        int k = 0;
        json_t *lo = json_array();
        for (int o = 0; o < m->nlev; o++) {
            const double *d = out.levels->diff_db + (size_t)o * MEASURE_NSLOTS;
            const double *md = out.levels->model_db + (size_t)o * MEASURE_NSLOTS;
            json_t *j = json_pack("{s:s}", "label", m->label[o]);
            for (int q = 0; q < MEASURE_NMETRICS; q++)
                if (m->lv[o].has[q]) {
                    char key[32];
                    snprintf(key, sizeof key, "d_%s", slot_key[q]);
                    json_object_set_new(j, key, num(d[q]));
                    json_object_set_new(j, slot_key[q], num(md[q]));
                }
            json_array_append_new(lo, j);
            if (m->lv[o].has[MEASURE_BVISPL]) {
                s += d[MEASURE_BVISPL];
                s2 += d[MEASURE_BVISPL] * d[MEASURE_BVISPL];
                k++;
            }
        }
        json_t *lj = json_pack("{s:o,s:f,s:i,s:o}", "mean_sq_norm", num(out.J_levels), "weight", M->kw.levels,
                               "residuals", out.n_levels, "observers", lo);
        if (k) {
            json_object_set_new(lj, "bvispl_rms_db", json_real(sqrt(s2 / k)));
            json_object_set_new(lj, "bvispl_mean_db", json_real(s / k));
        }
        json_object_set_new(kinds, "levels", lj);
    }
    if (out.loads) {
        double s2 = 0;
        for (int k = 0; k < out.loads->n; k++) s2 += out.loads->diff[k] * out.loads->diff[k];
        json_object_set_new(kinds, "section_loads",
                            json_pack("{s:o,s:f,s:i,s:f,s:f,s:f}", "mean_sq_norm", num(out.J_loads), "weight",
                                      M->kw.section_loads, "residuals", out.n_loads, "rms_cn_m2",
                                      sqrt(s2 / out.loads->n), "mean_measured", out.loads->mean_measured, "mean_model",
                                      out.loads->mean_model));
    }
    if (out.vortices) {
        double s2 = 0;
        for (int k = 0; k < out.vortices->n; k++) s2 += out.vortices->miss[k].dist_R * out.vortices->miss[k].dist_R;
        json_object_set_new(kinds, "vortices",
                            json_pack("{s:o,s:f,s:i,s:f}", "mean_sq_norm", num(out.J_vortices), "weight",
                                      M->kw.vortices, "residuals", out.n_vortices, "rms_distance_R",
                                      sqrt(s2 / out.vortices->n)));
    }
    json_object_set_new(rep, "objective", num(J));
    json_object_set_new(rep, "kinds", kinds);
    json_object_set_new(rep, "error", num(J));
    return J;
}

/* ---- identifiability ---- */

static int ident_central(double x, double lo, double hi, double h) { return x - h >= lo && x + h <= hi; }

void identify_ident_points(int n, const double *x, const double *lo, const double *hi, double *pts)
{
    for (int i = 0; i < n; i++) {
        double h = IDENTIFY_IDENT_STEP * (hi[i] - lo[i]);
        double *a = pts + (size_t)(2 * i) * n, *b = a + n;
        memcpy(a, x, sizeof(double) * (size_t)n);
        memcpy(b, x, sizeof(double) * (size_t)n);
        if (ident_central(x[i], lo[i], hi[i], h)) {
            a[i] = x[i] - h;
            b[i] = x[i] + h;
        } else { /* one-sided into the box: x + s h, x + 2 s h */
            double s = x[i] - h < lo[i] ? 1.0 : -1.0;
            a[i] = x[i] + s * h;
            b[i] = x[i] + 2 * s * h;
        }
    }
}

json_t *identify_ident_json(int n, const double *x, const double *lo, const double *hi, const double *f, double f0,
                            double crit, const char *const *names, const unsigned char *logscale)
{
    json_t *o = json_object();
    for (int i = 0; o && i < n; i++) {
        double w = hi[i] - lo[i], h = IDENTIFY_IDENT_STEP * w;
        double fa = f[2 * i], fb = f[2 * i + 1], c, g;
        int central = ident_central(x[i], lo[i], hi[i], h);
        if (central) {
            c = (fa + fb - 2 * f0) / (h * h);
            g = (fb - fa) / (2 * h);
        } else {
            c = (fb - 2 * fa + f0) / (h * h);
            g = (fa - f0) / h; /* along the inward direction */
        }
        double cu = c * w * w, std_u = cu > 0 && crit > 0 ? sqrt(2 * crit / cu) : INFINITY;
        int det = std_u < IDENTIFY_IDENT_DETERMINED;
        char why[192];
        if (!isfinite(fa) || !isfinite(fb) || fa >= 1e299 || fb >= 1e299)
            snprintf(why, sizeof why, "the engine failed at a probe point: not assessed"), det = 0;
        else if (!central && g * w > 2 * crit / IDENTIFY_IDENT_STEP)
            snprintf(why, sizeof why, "at its bound, the objective rising into the box: the data push it there"),
                det = 1;
        else if (!(cu > 0))
            snprintf(why, sizeof why, "the objective is flat or concave in it: the data do not determine it");
        else if (det)
            snprintf(why, sizeof why, "curvature of the objective: one sigma is %.2g %% of its bound width",
                     100 * std_u);
        else
            snprintf(why, sizeof why, "weak curvature: one sigma is %.2g %% of its bound width (>= %.0f %%)",
                     100 * std_u, 100 * IDENTIFY_IDENT_DETERMINED);
        double std = NAN;
        if (isfinite(std_u)) {
            double s = std_u * w;
            std = logscale && logscale[i] ? pow(10, x[i]) * (pow(10, s) - 1) : s; /* log: the upper one-sigma step */
        }
        json_object_set_new(o, names[i],
                            json_pack("{s:b,s:o,s:o,s:o,s:s}", "determined", det, "std", num(std),
                                      "std_fraction_of_bounds", num(std_u), "curvature", num(cu), "reason", why));
    }
    return o;
}

long identify_mproblem_residuals(const identify_mproblem *M, int c0, int c1)
{
    long n = 0;
    for (int c = c0; M && c < c1; c++) {
        const identify_meas *m = &M->meas[c];
        for (int o = 0; o < m->nlev; o++)
            for (int s = 0; s < MEASURE_NSLOTS; s++) n += m->lv[o].has[s];
        /* the loads' independent content: their mean and harmonics, not every (correlated) sample */
        if (m->has_loads) n += m->sl.n < 2 * MEASURE_HARMONICS + 1 ? m->sl.n : 2 * MEASURE_HARMONICS + 1;
        n += m->nvx;
    }
    return n;
}
