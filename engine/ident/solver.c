/*
 * solver.c — the harmonics-solved error of a parameter vector on a set of
 * conditions (solver.h).
 */
#include "engine/ident/solver.h"

#include "engine/effects.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void ident_solver_free(ident_solver *s)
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
    free(s->conds);
    free(s);
}

static ident_solver *fail(ident_solver *s, int *status, int code, char *err, size_t n, const char *msg)
{
    ident_solver_free(s);
    if (msg) engine_error(err, n, code, "%s", msg);
    if (status) *status = code;
    return NULL;
}

ident_solver *ident_solver_alloc(const engine_rotor *rotor, const ident_condition *conds, int ncond, double p,
                                 const unsigned char *effects, int *status, char *err, size_t n)
{
    if (!rotor || !conds || ncond < 1 || !effects || !(p >= 1))
        return fail(NULL, status, ENGINE_EINVAL, err, n, "solver: needs a rotor, conditions, effects and p >= 1");
    ident_solver *s = calloc(1, sizeof *s);
    if (!s) return fail(NULL, status, ENGINE_ENOMEM, err, n, "out of memory for the solver");
    s->rotor = rotor;
    s->ncond = ncond;
    s->p = p;
    s->harm0 = EFFECTS_P_T0;
    int loading = effects_find("loading");
    s->nharm = loading >= 0 && effects[loading] ? EFFECTS_NCORE - EFFECTS_P_T0 : 0;
    size_t nobs = 0;
    for (int c = 0; c < ncond; c++) {
        /* a condition may have no time-history observer (levels, loads or
         * vortices only, api/identify_measure.h) when another has: it adds no rows */
        if (conds[c].nobs < 0 || !conds[c].cond ||
            (conds[c].nobs > 0 && (conds[c].samples < 1 || !conds[c].xyz || !conds[c].meas || !conds[c].w)))
            return fail(s, status, ENGINE_EINVAL, err, n, "solver: a condition without observers or samples");
        s->rows += (size_t)conds[c].nobs * (size_t)conds[c].samples;
        nobs += (size_t)conds[c].nobs;
    }
    if (s->rows == 0) return fail(s, status, ENGINE_EINVAL, err, n, "solver: no condition has observers");
    s->conds = malloc(sizeof *s->conds * (size_t)ncond);
    s->ws = calloc((size_t)ncond, sizeof *s->ws);
    s->shift = calloc((size_t)ncond, sizeof *s->shift);
    /* basis [nharm][rows], then rest, model, meas, roww, target [rows] each */
    s->basis = malloc(sizeof(double) * s->rows * (size_t)(s->nharm + 5));
    s->norms = calloc(2 * nobs + 1, sizeof(double));
    s->q = malloc(sizeof(double) * (size_t)effects_param_count());
    s->off = malloc(sizeof(size_t) * (size_t)(ncond + 1));
    s->obs_off = malloc(sizeof(int) * (size_t)(ncond + 1));
    if (s->nharm) s->lin = fit_linear_alloc((int)s->rows, s->nharm);
    if (!s->conds || !s->ws || !s->shift || !s->basis || !s->norms || !s->q || !s->off || !s->obs_off ||
        (s->nharm && !s->lin))
        return fail(s, status, ENGINE_ENOMEM, err, n, "out of memory for the solver");
    memcpy(s->conds, conds, sizeof *s->conds * (size_t)ncond);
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
        const ident_condition *C = &conds[c];
        if (C->nobs == 0) continue;
        engine_options opt = {0};
        opt.samples = C->samples;
        s->ws[c] = engine_workspace_alloc(rotor, C->xyz, C->nobs, &opt, err, n);
        if (!s->ws[c]) return fail(s, status, ENGINE_EINVAL, err, n, NULL);
        if (C->unknown_phase && !(s->shift[c] = fit_shift_alloc(C->samples, err, n)))
            return fail(s, status, ENGINE_EINVAL, err, n, NULL);
        size_t m = (size_t)C->nobs * (size_t)C->samples;
        memcpy(s->meas + off, C->meas, sizeof(double) * m);
        off += m;
    }
    s->off[ncond] = off;
    s->obs_off[ncond] = ko;
    if (status) *status = ENGINE_OK;
    return s;
}

/* Aligns each unknown-phase record of condition c to the model: the delay
 * maximising the circular cross-correlation, applied to the original record. */
static void align_condition(ident_solver *s, int c)
{
    const ident_condition *C = &s->conds[c];
    if (!C->unknown_phase) return;
    size_t off = s->off[c];
    for (int o = 0; o < C->nobs; o++) {
        size_t k = (size_t)o * (size_t)C->samples;
        double sh = 0;
        fit_best_shift(s->shift[c], C->meas + k, s->model + off + k, &sh, NULL, NULL);
        fit_shift_apply(s->shift[c], C->meas + k, sh, s->meas + off + k);
        s->shifts[s->obs_off[c] + o] = sh;
    }
}

/* The harmonics by weighted least squares on meas - rest into q;
 * model = rest + basis coef for every condition. */
static int solve_harmonics(ident_solver *s, double *q)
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

/* The engine on every condition: the total into model, or (rest_basis)
 * p_rest into rest and the unit-harmonic basis into basis. */
static int evaluate_all(ident_solver *s, const double *q, const unsigned char *effects, int rest_basis)
{
    char err[256];
    for (int c = 0; c < s->ncond; c++) {
        const ident_condition *C = &s->conds[c];
        size_t off = s->off[c], m = (size_t)C->nobs * (size_t)C->samples;
        if (m == 0) continue;
        engine_result r;
        if (engine_evaluate(s->ws[c], C->cond, q, effects, &r, err, sizeof err)) return -1;
        memcpy((rest_basis ? s->rest : s->model) + off, r.pressure_pa, sizeof(double) * m);
        if (rest_basis) {
            const double *b;
            int nb = 0;
            if (engine_loading_basis(s->ws[c], C->cond, q, effects, &b, &nb, err, sizeof err) || nb < s->nharm)
                return -1;
            for (int j = 0; j < s->nharm; j++)
                memcpy(s->basis + (size_t)j * s->rows + off, b + (size_t)j * m, sizeof(double) * m);
        }
    }
    return 0;
}

double ident_solver_error(ident_solver *s, const double *params, const unsigned char *effects, int solve, int align,
                          double *solved)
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
         * misaligned records */
        for (size_t i = 0; i < s->rows; i++) {
            double v = s->rest[i];
            for (int j = 0; j < s->nharm; j++) v += params[s->harm0 + j] * s->basis[(size_t)j * s->rows + i];
            s->model[i] = v;
        }
        for (int c = 0; c < s->ncond; c++) align_condition(s, c);
    }
    if (solve && solve_harmonics(s, q)) return NAN;
    if (align) {
        int any = 0;
        for (int c = 0; c < s->ncond; c++) {
            any |= s->conds[c].unknown_phase;
            align_condition(s, c);
        }
        if (any && solve && solve_harmonics(s, q)) return NAN;
    }
    if (solved) memcpy(solved, q, sizeof(double) * (size_t)effects_param_count());
    double e = 0;
    for (int c = 0; c < s->ncond; c++) {
        const ident_condition *C = &s->conds[c];
        if (C->nobs == 0) continue; /* no time history: adds nothing */
        size_t k = (size_t)s->obs_off[c];
        for (int o = 0; o < C->nobs; o++) {
            size_t i = s->off[c] + (size_t)o * (size_t)C->samples;
            s->norms[k + (size_t)o] = fit_pnorm(s->model + i, s->meas + i, C->samples, s->p);
        }
        e += fit_combined(s->norms + k, C->w, C->nobs);
    }
    return isfinite(e) ? e : NAN;
}

typedef struct {
    ident_solver *s;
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
    double e = ident_solver_error(u->s, u->full, u->effects, 1, 0, NULL);
    return isfinite(e) ? e : 1e300;
}

double ident_solver_refit(ident_solver *s, double *params, const unsigned char *effects, const int *idx, int nidx,
                          const double *lo, const double *hi, int max_iter)
{
    int np = effects_param_count();
    double e0 = ident_solver_error(s, params, effects, 1, 1, params);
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
        e0 = ident_solver_error(s, base, effects, 1, 1, params);
    } else {
        ident_solver_error(s, params, effects, 1, 1, params);
    }
    free(base);
    free(x);
    return e0;
}
