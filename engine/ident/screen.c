/* screen.c — screening a model's missing effects against its residual
 * (engine/ident/screen.h). */
#include "engine/ident/screen.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/signal/filter.h"

#include <gsl/gsl_linalg.h>
#include <gsl/gsl_qrng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void screen_options_default(screen_options *o)
{
    *o = (screen_options){.trials = SCREEN_TRIALS,
                          .trials_1d = SCREEN_TRIALS_1D,
                          .fine = SCREEN_FINE,
                          .golden = SCREEN_GOLDEN,
                          .gn_steps = SCREEN_GN_STEPS,
                          .confirm = SCREEN_CONFIRM,
                          .confirm_iterations = SCREEN_CONFIRM_ITER,
                          .significance = SCREEN_SIGNIFICANCE,
                          .min_share = SCREEN_MIN_SHARE,
                          .confirm_share = SCREEN_CONFIRM_SHARE,
                          .low_bp = SCREEN_LOW_BP};
}

/* ---- the numerical pieces ---- */

int screen_halton(int n, int dim, double *u)
{
    if (n < 0 || dim < 1 || (unsigned)dim > gsl_qrng_halton->max_dimension || (n && !u)) return ENGINE_EINVAL;
    if (n == 0) return ENGINE_OK;
    gsl_qrng *q = gsl_qrng_alloc(gsl_qrng_halton, (unsigned)dim);
    if (!q) return ENGINE_ENOMEM;
    /* GSL's first point is index 1 (the origin, index 0, is skipped) */
    for (int t = 0; t < n; t++) gsl_qrng_get(q, u + (size_t)t * (size_t)dim);
    gsl_qrng_free(q);
    return ENGINE_OK;
}

int screen_spd_solve(double *A, double *b, int n)
{
    if (n < 1 || !A || !b) return ENGINE_EINVAL;
    /* a non-finite entry would pass GSL's pivot test (NAN <= 0 is false)
     * and spread NANs; a non-positive diagonal cannot be positive definite
     * (checked here so that GSL's handler is not reached in that case) */
    for (int i = 0; i < n; i++) {
        if (!(A[i * n + i] > 0) || !isfinite(b[i])) return ENGINE_EINVAL;
        for (int j = 0; j < n; j++)
            if (!isfinite(A[i * n + j])) return ENGINE_EINVAL;
    }
    gsl_matrix_view m = gsl_matrix_view_array(A, (size_t)n, (size_t)n);
    gsl_vector_view x = gsl_vector_view_array(b, (size_t)n);
    if (gsl_linalg_cholesky_decomp1(&m.matrix) != GSL_SUCCESS) return ENGINE_EINVAL;
    if (gsl_linalg_cholesky_svx(&m.matrix, &x.vector) != GSL_SUCCESS) return ENGINE_EINVAL;
    return ENGINE_OK;
}

int screen_golden_max(double (*f)(void *ctx, double u), void *ctx, double a, double b, int iters, double *ubest,
                      double *fbest)
{
    const double g = 0.5 * (sqrt(5.0) - 1);
    int improved = 0;
    for (int it = 0; it < iters; it++) {
        double u1 = b - g * (b - a), u2 = a + g * (b - a);
        double e1 = f(ctx, u1), e2 = f(ctx, u2);
        if (e1 > *fbest) *fbest = e1, *ubest = u1, improved = 1;
        if (e2 > *fbest) *fbest = e2, *ubest = u2, improved = 1;
        if (e1 >= e2)
            b = u2;
        else
            a = u1;
    }
    return improved;
}

/* w -= sum_m (Q_m . w) Q_m: w projected off the orthonormal Q[nq][rows]. */
static void project_off(const double *Q, int nq, size_t rows, double *w)
{
    for (int m = 0; m < nq; m++) {
        const double *qm = Q + (size_t)m * rows;
        double c = 0;
        for (size_t i = 0; i < rows; i++) c += qm[i] * w[i];
        for (size_t i = 0; i < rows; i++) w[i] -= c * qm[i];
    }
}

int screen_gauss_newton(const screen_gn_problem *g, double *x, int steps, double *err_out)
{
    if (!g || !x || g->n > SCREEN_MAX_PARAMS || !g->change || !g->error || !g->D || !g->scratch || !g->r)
        return ENGINE_EINVAL;
    int n = g->n;
    size_t rows = g->rows;
    if (n <= 0) return 0;
    double ebest = g->error(g->ctx, x), *D = g->D, *scratch = g->scratch;
    int kept = 0;
    for (int it = 0; it < steps; it++) {
        if (g->change(g->ctx, x, D)) break;
        for (int j = 0; j < n; j++) {
            double xx[SIGNATURE_MAX_DIRS];
            memcpy(xx, x, sizeof(double) * (size_t)n);
            double h = g->logscale && g->logscale[j] ? xx[j] * g->rel_step : g->abs_step * (g->hi[j] - g->lo[j]);
            if (xx[j] + h > g->hi[j]) h = -h;
            xx[j] += h;
            double *col = D + (size_t)(j + 1) * rows;
            if (g->change(g->ctx, xx, col)) memset(col, 0, sizeof(double) * rows);
            for (size_t i = 0; i < rows; i++) col[i] = (col[i] - D[i]) / h;
        }
        /* (r - d(x)) ~ sum_j delta_j dd/dx_j, every column and the target
         * projected off the nuisance (scratch: the projected derivatives,
         * then the target) */
        for (int j = 0; j <= n; j++) {
            double *w = scratch + (size_t)j * rows;
            if (j < n)
                memcpy(w, D + (size_t)(j + 1) * rows, sizeof(double) * rows);
            else
                for (size_t i = 0; i < rows; i++) w[i] = g->r[i] - D[i];
            project_off(g->Q, g->nq, rows, w);
        }
        const double *t = scratch + (size_t)n * rows;
        double A[SIGNATURE_MAX_DIRS * SIGNATURE_MAX_DIRS], b[SIGNATURE_MAX_DIRS] = {0}, diag = 0;
        for (int a = 0; a < n; a++) {
            for (int c = 0; c < n; c++) {
                double v = 0;
                for (size_t i = 0; i < rows; i++) v += scratch[(size_t)a * rows + i] * scratch[(size_t)c * rows + i];
                A[a * n + c] = v;
            }
            double v = 0;
            for (size_t i = 0; i < rows; i++) v += scratch[(size_t)a * rows + i] * t[i];
            b[a] = v;
            diag = fmax(diag, A[a * n + a]);
        }
        for (int a = 0; a < n; a++) A[a * n + a] += 1e-9 * diag; /* keeps a flat direction from blowing up */
        if (screen_spd_solve(A, b, n)) break;
        double xn[SIGNATURE_MAX_DIRS];
        for (int j = 0; j < n; j++) xn[j] = fmin(g->hi[j], fmax(g->lo[j], x[j] + b[j]));
        double e = g->error(g->ctx, xn);
        if (!(e < ebest)) break;
        ebest = e;
        memcpy(x, xn, sizeof(double) * (size_t)n);
        kept++;
    }
    if (err_out) *err_out = ebest;
    return kept;
}

/* ---- the screening ---- */

typedef struct {
    double *r, *m0; /* residual and model at the start [rows] each (one block) */
    double *q0;     /* the model's parameters, harmonics re-solved */
    double *Q;      /* orthonormal nuisance [nq][rows] */
    int nq;
    double base_error;
} sset;

typedef struct {
    const screen_problem *P;
    const screen_options *o;
    int np, ne;
    size_t maxrows;
    sset *S;                 /* [nsets] */
    double *D, *scratch;     /* [maxrows * SIGNATURE_MAX_DIRS] each */
    double *q, *qc;          /* [np]: a trial's vector; the confirmation's */
    double *rL, *dL;         /* [maxrows] each: low-passed residual and direction */
    unsigned char *on;       /* [ne] the model's switches with the candidate on */
    double *halton;          /* [max trials][SCREEN_MAX_PARAMS] */
    filter_workspace **filt; /* one per distinct record length */
    int nfilt;
} screen_ws;

static void ws_free(screen_ws *W)
{
    for (int s = 0; W->S && s < W->P->nsets; s++) {
        free(W->S[s].r);
        free(W->S[s].q0);
        free(W->S[s].Q);
    }
    free(W->S);
    free(W->D);
    free(W->scratch);
    free(W->q);
    free(W->qc);
    free(W->rL);
    free(W->on);
    free(W->halton);
    for (int i = 0; i < W->nfilt; i++) filter_free(W->filt[i]);
    free(W->filt);
}

static filter_workspace *filter_for(const screen_ws *W, int samples)
{
    for (int i = 0; i < W->nfilt; i++)
        if (filter_samples(W->filt[i]) == samples) return W->filt[i];
    return NULL;
}

static int ws_alloc(screen_ws *W, const screen_problem *P, const screen_options *o)
{
    W->P = P;
    W->o = o;
    W->np = effects_param_count();
    W->ne = effects_count();
    int ncond = 0;
    for (int s = 0; s < P->nsets; s++) {
        W->maxrows = P->sets[s].rows > W->maxrows ? P->sets[s].rows : W->maxrows;
        ncond += P->sets[s].ncond;
    }
    int nh = (o->trials > o->trials_1d ? o->trials : o->trials_1d) - 1;
    nh = nh > 0 ? nh : 0;
    W->S = calloc((size_t)P->nsets, sizeof *W->S);
    W->D = malloc(sizeof(double) * W->maxrows * SIGNATURE_MAX_DIRS);
    W->scratch = malloc(sizeof(double) * W->maxrows * SIGNATURE_MAX_DIRS);
    W->q = malloc(sizeof(double) * (size_t)W->np);
    W->qc = malloc(sizeof(double) * (size_t)W->np);
    W->rL = malloc(sizeof(double) * W->maxrows * 2);
    W->on = malloc((size_t)W->ne);
    W->halton = malloc(sizeof(double) * ((size_t)nh * SCREEN_MAX_PARAMS + 1));
    W->filt = calloc((size_t)ncond + 1, sizeof *W->filt);
    if (!W->S || !W->D || !W->scratch || !W->q || !W->qc || !W->rL || !W->on || !W->halton || !W->filt)
        return ENGINE_ENOMEM;
    W->dL = W->rL + W->maxrows;
    int rc = screen_halton(nh, SCREEN_MAX_PARAMS, W->halton);
    if (rc) return rc;
    for (int s = 0; s < P->nsets; s++)
        for (int c = 0; c < P->sets[s].ncond; c++) {
            int N = P->sets[s].samples[c];
            if (N < 2 || filter_for(W, N)) continue;
            if (!(W->filt[W->nfilt] = filter_alloc(N))) return ENGINE_ENOMEM;
            W->nfilt++;
        }
    return ENGINE_OK;
}

/* Baseline residual and nuisance of set s. */
static int set_prepare(screen_ws *W, int s, char *err, size_t n)
{
    const screen_problem *P = W->P;
    const screen_set *set = &P->sets[s];
    sset *S = &W->S[s];
    size_t rows = set->rows, np = (size_t)W->np;
    S->q0 = malloc(sizeof(double) * np);
    S->r = malloc(sizeof(double) * rows * 2);
    if (!S->q0 || !S->r) return engine_error(err, n, ENGINE_ENOMEM, "out of memory");
    S->m0 = S->r + rows;
    memcpy(S->q0, set->params, sizeof(double) * np);
    screen_view v = {0};
    S->base_error = P->model.eval(P->model.ctx, s, S->q0, P->effects, 1, S->q0, &v);
    if (!isfinite(S->base_error) || !v.model || !v.meas || (v.nbasis > 0 && !v.basis))
        return engine_error(err, n, ENGINE_EINVAL, "the engine cannot evaluate the model here");
    S->Q = malloc(sizeof(double) * rows * (size_t)(v.nbasis + P->nsearch + 1));
    if (!S->Q) return engine_error(err, n, ENGINE_ENOMEM, "out of memory");
    memcpy(S->m0, v.model, sizeof(double) * rows);
    for (size_t i = 0; i < rows; i++) S->r[i] = v.meas[i] - v.model[i];
    if (v.nbasis > 0) memcpy(S->Q, v.basis, sizeof(double) * rows * (size_t)v.nbasis);
    int nc = v.nbasis;
    double *q = W->q;
    for (int j = 0; j < P->nsearch; j++) { /* the searched parameters' directions */
        const effects_param *d = effects_param_get(P->search[j]);
        double h = 1e-3 * (d->hi - d->lo);
        memcpy(q, S->q0, sizeof(double) * np);
        if (q[P->search[j]] + h > d->hi) h = -h;
        q[P->search[j]] += h;
        if (!isfinite(P->model.eval(P->model.ctx, s, q, P->effects, 0, NULL, &v))) continue;
        double *col = S->Q + (size_t)nc * rows;
        for (size_t i = 0; i < rows; i++) col[i] = (v.model[i] - S->m0[i]) / h;
        nc++;
    }
    S->nq = signature_orthonormalise(S->Q, nc, rows);
    return ENGINE_OK;
}

static double trial_value(const screen_candidate *k, int j, double u)
{
    if (k->logscale[j]) return k->lo[j] * pow(k->hi[j] / k->lo[j], u);
    return k->lo[j] + (k->hi[j] - k->lo[j]) * u;
}

static double unit_of(const screen_candidate *k, int j, double x)
{
    return k->logscale[j] ? log(x / k->lo[j]) / log(k->hi[j] / k->lo[j]) : (x - k->lo[j]) / (k->hi[j] - k->lo[j]);
}

static void cand_init(const screen_problem *P, screen_candidate *k, int e)
{
    const effects_effect *d = effects_get(e);
    k->effect = e;
    k->applicable = 1;
    k->confirmed = NAN;
    if (d->requires >= 0 && !P->effects[d->requires]) {
        k->applicable = 0;
        snprintf(k->why, sizeof k->why, "needs %s, which the model does not include", effects_get(d->requires)->name);
    }
    if (e == EFFECTS_TAIL_ROTOR && !P->has_tail) {
        k->applicable = 0;
        snprintf(k->why, sizeof k->why, "the rotor has no tail_rotor geometry");
    }
    int base = EFFECTS_NCORE;
    for (int i = 0; i < e; i++) base += effects_get(i)->nparams;
    for (int j = 0; j < d->nparams && k->nidx < SCREEN_MAX_PARAMS; j++) {
        const effects_param *p = &d->params[j];
        if (!(p->hi > p->lo)) continue;
        k->idx[k->nidx] = base + j;
        k->lo[k->nidx] = p->lo;
        k->hi[k->nidx] = p->hi;
        k->logscale[k->nidx] = p->lo > 0 && p->hi / p->lo >= 100;
        k->nidx++;
    }
}

/* The model's change when candidate k is on (W->on) with its parameters at
 * x, into d[rows of set s]. */
static int cand_change(screen_ws *W, int s, const screen_candidate *k, const double *x, double *d)
{
    const screen_problem *P = W->P;
    const sset *S = &W->S[s];
    memcpy(W->q, S->q0, sizeof(double) * (size_t)W->np);
    for (int j = 0; j < k->nidx; j++) W->q[k->idx[j]] = x[j];
    screen_view v = {0};
    if (!isfinite(P->model.eval(P->model.ctx, s, W->q, W->on, 0, NULL, &v))) return -1;
    for (size_t i = 0; i < P->sets[s].rows; i++) d[i] = v.model[i] - S->m0[i];
    return 0;
}

/* Keeps rotor harmonics 1 .. low_bp b (blade-passage harmonics
 * 1 .. low_bp, below Nyquist, at most 63) of every record of set s. */
static void lowpass(const screen_ws *W, int s, const double *in, double *out)
{
    const screen_set *set = &W->P->sets[s];
    size_t off = 0;
    for (int c = 0; c < set->ncond; c++) {
        int N = set->samples[c], L = W->o->low_bp * W->P->blades;
        L = L < N / 2 ? L : N / 2 - 1;
        L = L < 63 ? L : 63;
        filter_workspace *f = filter_for(W, N);
        for (int o = 0; o < set->nobs[c]; o++, off += (size_t)N) {
            if (f && L >= 1)
                filter_lowpass(f, in + off, out + off, L);
            else
                memset(out + off, 0, sizeof(double) * (size_t)N);
        }
    }
}

typedef struct {
    screen_ws *W;
    int s, j;
    const screen_candidate *k;
    double *x;        /* the trial point (coordinate j varies in a line search) */
    const double *bx; /* the best point so far */
} trial_ctx;

/* Energy of the residual explained by the switched-on change at x alone
 * (full band; -1 when the residual leans the other way) and, for the
 * coarse search, in blade-passage harmonics 1-5 (which decorrelate slowly
 * with delays and phases). */
static double trial_score(screen_ws *W, int s, const screen_candidate *k, const double *x, double *low)
{
    size_t rows = W->P->sets[s].rows;
    const sset *S = &W->S[s];
    double ex, c;
    int rank = 0;
    if (low) *low = -1;
    if (cand_change(W, s, k, x, W->D)) return -1;
    signature_explain(S->Q, S->nq, W->D, 1, rows, S->r, W->scratch, &ex, NULL, &rank, &c);
    /* scratch holds the unit direction (I - P_Z) d / |.| when there is one
     * (rank 1); a vanishing direction leaves scratch as it was */
    if (low && rank > 0) {
        lowpass(W, s, W->scratch, W->dL);
        double dr = 0, dd = 0;
        for (size_t i = 0; i < rows; i++) dr += W->dL[i] * W->rL[i], dd += W->dL[i] * W->dL[i];
        *low = dr > 0 && dd > 0 ? dr * dr / dd : -1;
    }
    return c > 0 ? ex : -1;
}

static double line_score(void *ctx, double u)
{
    trial_ctx *T = ctx;
    memcpy(T->x, T->bx, sizeof(double) * SIGNATURE_MAX_DIRS);
    T->x[T->j] = trial_value(T->k, T->j, u);
    return trial_score(T->W, T->s, T->k, T->x, NULL);
}

/* The forward-difference step of candidate parameter j at x. */
static double deriv_step(const screen_candidate *k, int j, double x)
{
    double h = k->logscale[j] ? x * 0.02 : 0.01 * (k->hi[j] - k->lo[j]);
    return x + h > k->hi[j] ? -h : h;
}

static void cand_screen_set(screen_ws *W, int s, screen_candidate *k, size_t off)
{
    const screen_options *o = W->o;
    const sset *S = &W->S[s];
    size_t rows = W->P->sets[s].rows;
    double *D = W->D, *scratch = W->scratch;
    lowpass(W, s, S->r, W->rL);
    double x[SIGNATURE_MAX_DIRS] = {0}, bx[SIGNATURE_MAX_DIRS] = {0}, best = -1, bkey = -1;
    int ntrial = k->nidx == 0 ? 1 : k->nidx == 1 ? o->trials_1d : o->trials;
    /* coarse: defaults, then a Halton sequence over the bounds */
    for (int t = 0; t < ntrial; t++) {
        for (int j = 0; j < k->nidx; j++)
            x[j] = t == 0 ? effects_param_get(k->idx[j])->def
                          : trial_value(k, j, W->halton[(size_t)(t - 1) * SCREEN_MAX_PARAMS + (size_t)j]);
        double low = -1, full = trial_score(W, s, k, x, k->nidx ? &low : NULL);
        double key = k->nidx ? fmax(full, low) : full;
        if (key > bkey) {
            bkey = key;
            best = full;
            memcpy(bx, x, sizeof x);
        }
    }
    /* fine: each parameter on a grid of o->fine points within one coarse
     * spacing, then golden-section around the best of them */
    for (int j = 0; bkey >= 0 && j < k->nidx && o->fine > 0; j++) {
        double w = 1.0 / pow((double)ntrial, 1.0 / k->nidx), ub = unit_of(k, j, bx[j]);
        memcpy(x, bx, sizeof x);
        for (int f = 0; f <= o->fine; f++) {
            double u = ub - w + 2 * w * f / o->fine;
            if (u < 0 || u > 1) continue;
            x[j] = trial_value(k, j, u);
            double e = trial_score(W, s, k, x, NULL);
            if (e > best) best = e, bx[j] = x[j];
        }
        ub = unit_of(k, j, bx[j]);
        double a = fmax(0, ub - 2 * w / o->fine), b = fmin(1, ub + 2 * w / o->fine), u = ub;
        trial_ctx T = {W, s, j, k, x, bx};
        if (screen_golden_max(line_score, &T, a, b, o->golden, &u, &best)) bx[j] = trial_value(k, j, u);
    }
    if (best < 0) { /* nothing leans the candidate's way */
        for (int j = 0; j < k->nidx; j++) bx[j] = effects_param_get(k->idx[j])->def;
    }
    memcpy(k->best + (size_t)s * (size_t)(k->nidx ? k->nidx : 1), bx, sizeof(double) * (size_t)k->nidx);
    int nd = 0;
    if (best >= 0 && !cand_change(W, s, k, bx, D)) nd = 1;
    for (int j = 0; nd && j < k->nidx; j++) { /* derivatives at the best trial */
        double xx[SIGNATURE_MAX_DIRS];
        memcpy(xx, bx, sizeof xx);
        double h = deriv_step(k, j, xx[j]);
        xx[j] += h;
        double *col = D + (size_t)nd * rows;
        if (cand_change(W, s, k, xx, col)) continue;
        for (size_t i = 0; i < rows; i++) col[i] = (col[i] - D[i]) / h;
        nd++;
    }
    double ex = 0, coef[SIGNATURE_MAX_DIRS] = {0}, dd = 0;
    int rank = 0;
    if (nd) {
        signature_explain(S->Q, S->nq, D, nd, rows, S->r, scratch, &ex, k->proj + off, &rank, coef);
        for (size_t i = 0; i < rows; i++) dd += scratch[i] * D[i]; /* |d~| along the unit direction */
    }
    k->amplitude[s] = dd > 0 ? coef[0] / dd : 0;
    k->explained += ex;
    k->dof += rank;
}

typedef struct {
    screen_ws *W;
    int s;
    const screen_candidate *k;
} gn_ctx;

static int gn_change(void *ctx, const double *x, double *d)
{
    gn_ctx *g = ctx;
    return cand_change(g->W, g->s, g->k, x, d);
}

/* The error with the candidate on at x and the harmonics solved. */
static double gn_error(void *ctx, const double *x)
{
    gn_ctx *g = ctx;
    const screen_problem *P = g->W->P;
    memcpy(g->W->q, g->W->S[g->s].q0, sizeof(double) * (size_t)g->W->np);
    for (int j = 0; j < g->k->nidx; j++) g->W->q[g->k->idx[j]] = x[j];
    return P->model.eval(P->model.ctx, g->s, g->W->q, g->W->on, 1, NULL, NULL);
}

/* Confirmation: a linearised warm start of the candidate's parameters
 * (Gauss-Newton with the nuisance projected out), then the caller's short
 * re-fit with the effect on over the model's searched parameters and the
 * candidate's, each within a box around its start (a local re-fit, not a
 * new search). */
static void cand_confirm(screen_ws *W, screen_candidate *k)
{
    const screen_problem *P = W->P;
    int np = W->np;
    double *q = W->qc, total = 0;
    for (int s = 0; s < P->nsets; s++) {
        int idx[SCREEN_MAX_SEARCH + SIGNATURE_MAX_DIRS], n = 0;
        double lo[SCREEN_MAX_SEARCH + SIGNATURE_MAX_DIRS], hi[SCREEN_MAX_SEARCH + SIGNATURE_MAX_DIRS];
        double *bx = k->best + (size_t)s * (size_t)k->nidx;
        gn_ctx g = {W, s, k};
        screen_gn_problem gp = {.n = k->nidx,
                                .lo = k->lo,
                                .hi = k->hi,
                                .logscale = k->logscale,
                                .rel_step = 0.02,
                                .abs_step = 0.01,
                                .Q = W->S[s].Q,
                                .nq = W->S[s].nq,
                                .r = W->S[s].r,
                                .rows = P->sets[s].rows,
                                .change = gn_change,
                                .error = gn_error,
                                .ctx = &g,
                                .D = W->D,
                                .scratch = W->scratch};
        screen_gauss_newton(&gp, bx, W->o->gn_steps, NULL);
        memcpy(q, W->S[s].q0, sizeof(double) * (size_t)np);
        for (int j = 0; j < k->nidx; j++) q[k->idx[j]] = bx[j];
        for (int j = 0; j < P->nsearch + k->nidx; j++) {
            int pi = j < P->nsearch ? P->search[j] : k->idx[j - P->nsearch];
            const effects_param *d = effects_param_get(pi);
            int own = j >= P->nsearch, lg = own && k->logscale[j - P->nsearch];
            double x = q[pi], w = (own ? 0.05 : 1.0) * (d->hi - d->lo);
            idx[n] = pi;
            lo[n] = fmax(d->lo, lg ? x / 1.15 : x - w);
            hi[n] = fmin(d->hi, lg ? x * 1.15 : x + w);
            if (hi[n] > lo[n]) n++;
        }
        if (P->model.refit)
            total += P->model.refit(P->model.ctx, s, q, W->on, idx, n, lo, hi, W->o->confirm_iterations);
        else
            total += P->model.eval(P->model.ctx, s, q, W->on, 1, q, NULL);
        if (s == 0)
            for (int j = 0; j < k->nidx; j++) k->confirmed_params[j] = q[k->idx[j]];
    }
    k->confirmed = total;
}

static int cand_order(const void *a, const void *b)
{
    const screen_candidate *x = a, *y = b;
    if (x->applicable != y->applicable) return y->applicable - x->applicable;
    return (x->explained < y->explained) - (x->explained > y->explained);
}

static double energy(const double *x, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) s += x[i] * x[i];
    return s;
}

void screen_result_free(screen_result *r)
{
    if (!r) return;
    for (int i = 0; r->cand && i < r->ncand; i++) {
        free(r->cand[i].best);
        free(r->cand[i].amplitude);
        free(r->cand[i].proj);
        free(r->cand[i].confirmed_params);
    }
    free(r->cand);
    free(r->resid);
    memset(r, 0, sizeof *r);
}

static int check_problem(const screen_problem *P, char *err, size_t n)
{
    if (!P || P->nsets < 1 || !P->sets || !P->effects || !P->model.eval || P->blades < 1)
        return engine_error(err, n, ENGINE_EINVAL, "screen: no sets, switches, blades or model");
    if (P->nsearch < 0 || P->nsearch > SCREEN_MAX_SEARCH || (P->nsearch && !P->search))
        return engine_error(err, n, ENGINE_EINVAL, "screen: searched parameters must be 0..%d", SCREEN_MAX_SEARCH);
    for (int i = 0; i < P->nsearch; i++)
        if (P->search[i] < 0 || P->search[i] >= effects_param_count())
            return engine_error(err, n, ENGINE_EINVAL, "screen: searched parameter %d out of range", P->search[i]);
    for (int s = 0; s < P->nsets; s++) {
        const screen_set *set = &P->sets[s];
        size_t rows = 0;
        for (int c = 0; c < set->ncond; c++) rows += (size_t)set->nobs[c] * (size_t)set->samples[c];
        if (!set->params || set->ncond < 1 || rows != set->rows || rows == 0)
            return engine_error(err, n, ENGINE_EINVAL, "screen: set %d: records do not add up to its rows", s);
    }
    return ENGINE_OK;
}

int screen_run(const screen_problem *P, const screen_options *opt, screen_result *out, char *err, size_t n)
{
    screen_options def;
    if (!opt) screen_options_default(&def), opt = &def;
    memset(out, 0, sizeof *out);
    int rc = check_problem(P, err, n);
    if (rc) return rc;
    screen_ws W = {0};
    rc = ws_alloc(&W, P, opt);
    if (rc) {
        ws_free(&W);
        return engine_error(err, n, rc, "%s", engine_status_text(rc));
    }
    for (int s = 0; s < P->nsets && !rc; s++) rc = set_prepare(&W, s, err, n);
    size_t rows = 0;
    for (int s = 0; s < P->nsets; s++) rows += P->sets[s].rows;
    double er = 0, sigma2 = P->has_noise ? P->noise2 / (double)rows : 0;
    int nq = 0;
    for (int s = 0; s < P->nsets && !rc; s++) {
        er += energy(W.S[s].r, P->sets[s].rows);
        nq += W.S[s].nq;
    }
    double enoise = P->noise2 * fmax(0, 1 - (double)nq / (double)rows);
    int ne = W.ne, nk = 0;
    out->cand = rc ? NULL : calloc((size_t)ne, sizeof *out->cand);
    out->resid = rc ? NULL : malloc(sizeof(double) * rows);
    if (!rc && (!out->cand || !out->resid)) rc = engine_error(err, n, ENGINE_ENOMEM, "out of memory");
    for (int e = 0; e < ne && !rc; e++) {
        if (P->effects[e] || effects_get(e)->no_screen) continue; /* on already, or not a screening candidate */
        screen_candidate *k = &out->cand[nk++];
        out->ncand = nk;
        cand_init(P, k, e);
        k->best = calloc((size_t)P->nsets * (size_t)(k->nidx + 1), sizeof(double));
        k->amplitude = calloc((size_t)P->nsets, sizeof(double));
        k->proj = calloc(rows, sizeof(double));
        k->confirmed_params = calloc((size_t)k->nidx + 1, sizeof(double));
        if (!k->best || !k->amplitude || !k->proj || !k->confirmed_params) {
            rc = engine_error(err, n, ENGINE_ENOMEM, "out of memory");
            break;
        }
        if (!k->applicable) continue;
        memcpy(W.on, P->effects, (size_t)ne);
        W.on[e] = 1;
        size_t off = 0;
        for (int s = 0; s < P->nsets; s++) {
            cand_screen_set(&W, s, k, off);
            off += P->sets[s].rows;
        }
        k->share = er > 0 ? k->explained / er : 0;
        k->reduction = 1 - sqrt(fmax(0, 1 - k->share));
        k->score = sigma2 > 0 ? k->explained / sigma2 : NAN;
        double chance = k->dof * sigma2, excess = er - enoise;
        k->above_noise = excess > 0 ? fmax(0, k->explained - chance) / excess : 0;
        k->significant = (sigma2 > 0 ? k->score > k->dof + opt->significance * sqrt(2 * fmax(1, k->dof)) : 1) &&
                         k->above_noise >= opt->min_share && k->share >= opt->min_share / 2;
    }
    if (rc) {
        ws_free(&W);
        screen_result_free(out);
        return rc;
    }
    qsort(out->cand, (size_t)nk, sizeof *out->cand, cand_order);
    for (int i = 0; i < nk && i < opt->confirm; i++) {
        screen_candidate *k = &out->cand[i];
        if (!k->applicable || !(k->share > opt->confirm_share) || opt->confirm_iterations <= 0) continue;
        memcpy(W.on, P->effects, (size_t)ne);
        W.on[k->effect] = 1;
        cand_confirm(&W, k);
    }
    size_t off = 0;
    for (int s = 0; s < P->nsets; s++) {
        memcpy(out->resid + off, W.S[s].r, sizeof(double) * P->sets[s].rows);
        off += P->sets[s].rows;
        out->base_error += W.S[s].base_error;
    }
    out->rows = rows;
    out->residual_energy = er;
    out->noise_energy = enoise;
    ws_free(&W);
    return ENGINE_OK;
}
