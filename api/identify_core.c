/* identify_core.c — dataset conditions in engine terms and the
 * harmonics-solved evaluation shared by identification and diagnostics
 * (identify_core.h). */
#include "api/identify_core.h"
#include "engine/effects.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Band-limited periodic resampling of x[n] to y[m] (direct DFT: one-off). */
static void resample(const double *x, int n, double *y, int m)
{
    int h = (n < m ? n : m) / 2 - 1;
    double a[8193], b[8193];
    if (h > 8192) h = 8192;
    for (int k = 0; k <= h; k++) {
        double sa = 0, sb = 0;
        for (int i = 0; i < n; i++) {
            double t = 2 * M_PI * k * i / n;
            sa += x[i] * cos(t);
            sb += x[i] * sin(t);
        }
        a[k] = sa * (k ? 2.0 : 1.0) / n;
        b[k] = sb * 2.0 / n;
    }
    for (int j = 0; j < m; j++) {
        double s = 0;
        for (int k = 0; k <= h; k++) {
            double t = 2 * M_PI * k * j / m;
            s += a[k] * cos(t) + b[k] * sin(t);
        }
        y[j] = s;
    }
}

static void remove_mean(double *x, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += x[i];
    s /= n;
    for (int i = 0; i < n; i++) x[i] -= s;
}

/* ---- loading the problem from the job's request and its dataset ---- */

int identify_cond_load(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                     int samples_req, char *err, size_t n)
{
    api_response res = {0};
    int rc = api_condition_parse(json_object_get(jc, "condition"), "condition", &c->cond, &res);
    if (rc) {
        snprintf(err, n, "dataset condition: %s", json_string_value(json_object_get(res.json, "detail")));
        api_response_clear(&res);
        return -1;
    }
    snprintf(c->label, sizeof c->label, "%s", json_string_value(json_object_get(jc, "label")));
    const char *ph = json_string_value(json_object_get(jc, "phase_reference"));
    c->unknown_phase = ph && strcmp(ph, "unknown") == 0;
    json_t *obs = json_object_get(jc, "observers");
    c->nobs = (int)json_array_size(obs);
    c->period_s = 2 * M_PI * rotor->r.radius_m / (c->cond.mach_hover * c->cond.sound_speed_m_s);
    int nmax = 0;
    for (int i = 0; i < c->nobs; i++) {
        int k = (int)json_array_size(json_object_get(json_array_get(obs, (size_t)i), "pressure_pa"));
        if (k > nmax) nmax = k;
    }
    c->samples = samples_req > 0 ? samples_req : (nmax < IDENTIFY_DEFAULT_SAMPLES ? nmax : IDENTIFY_DEFAULT_SAMPLES);
    if (c->samples % 2) c->samples++;
    size_t no = (size_t)c->nobs, ns = (size_t)c->samples;
    c->xyz = calloc(no, sizeof *c->xyz);
    c->az = calloc(no * 6 + no * ns, sizeof(double));
    c->olabel = calloc(no, sizeof *c->olabel);
    if (!c->xyz || !c->az || !c->olabel) return snprintf(err, n, "out of memory"), -1;
    c->el = c->az + no;
    c->r = c->el + no;
    c->w = c->r + no;
    c->noise = c->w + no;
    c->meas = c->noise + 2 * no;
    for (int i = 0; i < c->nobs; i++) {
        json_t *o = json_array_get(obs, (size_t)i);
        if (api_observer_position(o, "observer", &c->xyz[i], &c->az[i], &c->el[i], &c->r[i], &res)) {
            api_response_clear(&res);
            return snprintf(err, n, "observer %d has no position", i), -1;
        }
        const char *lab = json_string_value(json_object_get(o, "label"));
        snprintf(c->olabel[i], sizeof c->olabel[i], "%s", lab ? lab : "");
        json_t *pw = json_object_get(o, "weight");
        c->w[i] = pw ? json_number_value(pw) : 1.0;
        json_t *wl = lab ? json_object_get(weights, lab) : NULL;
        if (wl) c->w[i] = json_number_value(wl);
        c->noise[i] = json_number_value(json_object_get(o, "noise_pa"));
        json_t *pa = json_object_get(o, "pressure_pa");
        int k = (int)json_array_size(pa);
        double *x = malloc(sizeof(double) * (size_t)k);
        if (!x) return snprintf(err, n, "out of memory"), -1;
        for (int j = 0; j < k; j++) x[j] = json_number_value(json_array_get(pa, (size_t)j));
        double *y = c->meas + (size_t)i * ns;
        if (k == c->samples) memcpy(y, x, sizeof(double) * (size_t)k);
        else resample(x, k, y, c->samples);
        free(x);
        remove_mean(y, c->samples);
    }
    return 0;
}

void identify_cond_free(identify_cond *c)
{
    free(c->xyz);
    free(c->az);
    free(c->olabel);
}

/* ---- the harmonics-solved evaluation ---- */

void identify_solver_free(identify_solver *s)
{
    if (!s) return;
    for (int c = 0; c < s->ncond; c++) {
        if (s->ws) engine_workspace_free(s->ws[c]);
        if (s->shift) fit_shift_free(s->shift[c]);
    }
    free(s->ws);
    free(s->shift);
    fit_linear_free(s->lin);
    free(s->basis);
    free(s->norms);
    free(s->q);
    free(s->off);
    free(s->obs_off);
    free(s);
}

identify_solver *identify_solver_alloc(const api_rotor *rotor, identify_cond *conds, int ncond, double p,
                                       const unsigned char *effects, char *err, size_t n)
{
    identify_solver *s = calloc(1, sizeof *s);
    if (!s) return snprintf(err, n, "out of memory"), NULL;
    s->rotor = rotor;
    s->conds = conds;
    s->ncond = ncond;
    s->p = p;
    s->harm0 = EFFECTS_P_T0;
    int loading = effects_find("loading");
    s->nharm = loading >= 0 && effects[loading] ? EFFECTS_NCORE - EFFECTS_P_T0 : 0;
    size_t nobs = 0;
    for (int c = 0; c < ncond; c++) {
        s->rows += (size_t)conds[c].nobs * (size_t)conds[c].samples;
        nobs += (size_t)conds[c].nobs;
    }
    s->ws = calloc((size_t)ncond, sizeof *s->ws);
    s->shift = calloc((size_t)ncond, sizeof *s->shift);
    s->basis = malloc(sizeof(double) * s->rows * (size_t)(s->nharm + 5));
    s->norms = calloc(2 * nobs + 1, sizeof(double));
    s->q = malloc(sizeof(double) * (size_t)effects_param_count());
    s->off = malloc(sizeof(size_t) * (size_t)(ncond + 1));
    s->obs_off = malloc(sizeof(int) * (size_t)(ncond + 1));
    if (s->nharm) s->lin = fit_linear_alloc((int)s->rows, s->nharm);
    if (!s->ws || !s->shift || !s->basis || !s->norms || !s->q || !s->off || !s->obs_off || (s->nharm && !s->lin)) {
        identify_solver_free(s);
        return snprintf(err, n, "out of memory for the solver"), NULL;
    }
    s->rest = s->basis + s->rows * (size_t)s->nharm;
    s->model = s->rest + s->rows;
    s->meas = s->model + s->rows;
    s->roww = s->meas + s->rows;
    s->target = s->roww + s->rows;
    s->shifts = s->norms + nobs;

    size_t off = 0;
    int ko = 0;
    for (int c = 0; c < ncond; c++) {
        s->off[c] = off;
        s->obs_off[c] = ko;
        ko += conds[c].nobs;
        identify_cond *C = &conds[c];
        engine_options opt = {0};
        opt.samples = C->samples;
        s->ws[c] = engine_workspace_alloc(&rotor->r, C->xyz, C->nobs, &opt, err, n);
        if (!s->ws[c] || (C->unknown_phase && !(s->shift[c] = fit_shift_alloc(C->samples, err, n)))) {
            identify_solver_free(s);
            return NULL;
        }
        size_t m = (size_t)C->nobs * (size_t)C->samples;
        memcpy(s->meas + off, C->meas, sizeof(double) * m);
        off += m;
    }
    return s;
}

/* Aligns each unknown-phase record of condition c to the model. */
static void align_condition(identify_solver *s, int c, size_t off)
{
    identify_cond *C = &s->conds[c];
    if (!C->unknown_phase) return;
    for (int o = 0; o < C->nobs; o++) {
        size_t k = (size_t)o * (size_t)C->samples;
        double sh = 0;
        fit_best_shift(s->shift[c], C->meas + k, s->model + off + k, &sh, NULL, NULL);
        fit_shift_apply(s->shift[c], C->meas + k, sh, s->meas + off + k);
        s->shifts[s->obs_off[c] + o] = sh;
    }
}

/* model = rest + basis coef for every condition. */
static int solve_harmonics(identify_solver *s, double *q)
{
    for (size_t i = 0; i < s->rows; i++) s->target[i] = s->meas[i] - s->rest[i];
    double coef[EFFECTS_NCORE];
    if (fit_linear_solve(s->lin, s->basis, s->target, s->roww, s->p, coef, NULL)) return -1;
    for (int j = 0; j < s->nharm; j++) q[s->harm0 + j] = coef[j];
    for (size_t i = 0; i < s->rows; i++) {
        double v = s->rest[i];
        for (int j = 0; j < s->nharm; j++) v += coef[j] * s->basis[(size_t)j * s->rows + i];
        s->model[i] = v;
    }
    return 0;
}

static int evaluate_all(identify_solver *s, const double *q, const unsigned char *effects, int rest_basis)
{
    size_t off = 0;
    char err[256];
    for (int c = 0; c < s->ncond; c++) {
        identify_cond *C = &s->conds[c];
        size_t m = (size_t)C->nobs * (size_t)C->samples;
        engine_result r;
        if (engine_evaluate(s->ws[c], &C->cond, q, effects, &r, err, sizeof err)) return -1;
        memcpy((rest_basis ? s->rest : s->model) + off, r.pressure_pa, sizeof(double) * m);
        if (rest_basis) {
            const double *b;
            int nb = 0;
            if (engine_loading_basis(s->ws[c], &C->cond, q, effects, &b, &nb, err, sizeof err) || nb < s->nharm)
                return -1;
            for (int j = 0; j < s->nharm; j++)
                memcpy(s->basis + (size_t)j * s->rows + off, b + (size_t)j * m, sizeof(double) * m);
        }
        off += m;
    }
    return 0;
}

double identify_solver_error(identify_solver *s, const double *params, const unsigned char *effects, int solve,
                             int align, double *solved)
{
    double *q = s->q;
    memcpy(q, params, sizeof(double) * (size_t)effects_param_count());
    solve = solve && s->nharm > 0;
    for (int c = 0; c < s->ncond; c++) /* the weights as they are now */
        fit_row_weights(s->conds[c].w, s->conds[c].nobs, s->conds[c].samples, s->roww + s->off[c]);
    if (solve)
        for (int j = 0; j < s->nharm; j++) q[s->harm0 + j] = 0;
    if (evaluate_all(s, q, effects, solve)) return NAN;
    s->evaluations++;
    if (solve && align) {
        /* unknown phase: align the records first to the model with the given
         * harmonics (params'), so the first solve does not fit harmonics to
         * misaligned records (the identification job does the same) */
        for (size_t i = 0; i < s->rows; i++) {
            double v = s->rest[i];
            for (int j = 0; j < s->nharm; j++) v += params[s->harm0 + j] * s->basis[(size_t)j * s->rows + i];
            s->model[i] = v;
        }
        size_t off = 0;
        for (int c = 0; c < s->ncond; c++) {
            align_condition(s, c, off);
            off += (size_t)s->conds[c].nobs * (size_t)s->conds[c].samples;
        }
    }
    if (solve && solve_harmonics(s, q)) return NAN;
    if (align) {
        size_t off = 0;
        int any = 0;
        for (int c = 0; c < s->ncond; c++) {
            any |= s->conds[c].unknown_phase;
            align_condition(s, c, off);
            off += (size_t)s->conds[c].nobs * (size_t)s->conds[c].samples;
        }
        if (any && solve && solve_harmonics(s, q)) return NAN;
    }
    if (solved) memcpy(solved, q, sizeof(double) * (size_t)effects_param_count());
    double e = 0;
    size_t off = 0, k = 0;
    for (int c = 0; c < s->ncond; c++) {
        identify_cond *C = &s->conds[c];
        for (int o = 0; o < C->nobs; o++) {
            size_t i = off + (size_t)o * (size_t)C->samples;
            s->norms[k + (size_t)o] = fit_pnorm(s->model + i, s->meas + i, C->samples, s->p);
        }
        e += fit_combined(s->norms + k, C->w, C->nobs);
        off += (size_t)C->nobs * (size_t)C->samples;
        k += (size_t)C->nobs;
    }
    return isfinite(e) ? e : NAN;
}

typedef struct {
    identify_solver *s;
    const double *base;
    double *full;
    const unsigned char *effects;
    const int *idx;
    int nidx;
} refit_ud;

static double refit_f(const double *x, void *ud)
{
    refit_ud *u = ud;
    memcpy(u->full, u->base, sizeof(double) * (size_t)effects_param_count());
    for (int i = 0; i < u->nidx; i++) u->full[u->idx[i]] = x[i];
    double e = identify_solver_error(u->s, u->full, u->effects, 1, 0, NULL);
    return isfinite(e) ? e : 1e300;
}

double identify_solver_refit(identify_solver *s, double *params, const unsigned char *effects, const int *idx,
                             int nidx, const double *lo, const double *hi, int max_iter)
{
    int np = effects_param_count();
    double e0 = identify_solver_error(s, params, effects, 1, 1, params);
    if (nidx <= 0 || !isfinite(e0)) return e0;
    double *base = malloc(sizeof(double) * (size_t)np * 2), *x = malloc(sizeof(double) * (size_t)nidx);
    if (!base || !x) {
        free(base);
        free(x);
        return e0;
    }
    memcpy(base, params, sizeof(double) * (size_t)np);
    for (int i = 0; i < nidx; i++) x[i] = params[idx[i]];
    refit_ud u = {s, base, base + np, effects, idx, nidx};
    double fx = e0;
    if (fit_refine_nelder_mead(nidx, x, lo, hi, refit_f, &u, max_iter, 1e-6, &fx) >= 0 && fx < e0) {
        for (int i = 0; i < nidx; i++) base[idx[i]] = x[i];
        e0 = identify_solver_error(s, base, effects, 1, 1, params);
    } else {
        identify_solver_error(s, params, effects, 1, 1, params);
    }
    free(base);
    free(x);
    return e0;
}
