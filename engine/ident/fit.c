/*
 * fit.c — error metrics (eqs. 3.1-3.2), phase alignment, linear least
 * squares for the loading harmonics, reports, Nelder-Mead refinement.
 * See fit.h.
 */
#include "engine/ident/fit.h"

#include "engine/engine.h"
#include "engine/signal/fftw_lock.h"

#include <fftw3.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_multimin.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ eq. 3.1, 3.2 */

double fit_pnorm(const double *model, const double *meas, int n, double p)
{
    if (!model || !meas || n < 1 || !(p >= 1)) return NAN;
    double m = 0;
    for (int k = 0; k < n; k++) m = fmax(m, fabs(model[k] - meas[k]));
    if (!isfinite(m)) return isnan(m) ? NAN : INFINITY;
    if (m == 0 || isinf(p)) return m;
    double s = 0; /* scaled by the maximum: terms in [0, 1], at least one = 1 */
    for (int k = 0; k < n; k++) s += pow(fabs(model[k] - meas[k]) / m, p);
    return m * pow(s / n, 1.0 / p);
}

double fit_combined(const double *norms, const double *w, int nobs)
{
    if (!norms || nobs < 1) return NAN;
    double F = 0;
    for (int k = 0; k < nobs; k++) F += (w ? w[k] : 1.0) * norms[k]; /* eq. 3.2 */
    return F;
}

/* ------------------------------------------------------------ phase shift */

/* FFTW's planner is not thread-safe: every plan creation and destruction in
 * this module holds the engine's one planner lock (fftw_lock.h). Execution on
 * distinct plans/arrays needs none. */

struct fit_shift_workspace {
    int n, nh;                   /* samples, n/2 + 1 complex bins */
    double *buf;                 /* [n] */
    fftw_complex *A, *B, *C, *S; /* [nh]: meas, model, cross, scratch spectra */
    fftw_plan r2c, c2r;
};

void fit_shift_free(fit_shift_workspace *ws)
{
    if (!ws) return;
    engine_fftw_lock();
    if (ws->r2c) fftw_destroy_plan(ws->r2c);
    if (ws->c2r) fftw_destroy_plan(ws->c2r);
    engine_fftw_unlock();
    fftw_free(ws->buf);
    fftw_free(ws->A);
    fftw_free(ws->B);
    fftw_free(ws->C);
    fftw_free(ws->S);
    free(ws);
}

fit_shift_workspace *fit_shift_alloc(int n, char *err, size_t errn)
{
    if (n < 4 || n > (1 << 20))
        return snprintf(err, errn, "fit: shift workspace needs 4 <= n <= %d samples", 1 << 20), NULL;
    fit_shift_workspace *ws = calloc(1, sizeof *ws);
    if (!ws) return snprintf(err, errn, "fit: out of memory"), NULL;
    ws->n = n;
    ws->nh = n / 2 + 1;
    size_t cb = sizeof(fftw_complex) * (size_t)ws->nh;
    ws->buf = fftw_malloc(sizeof(double) * (size_t)n);
    ws->A = fftw_malloc(cb);
    ws->B = fftw_malloc(cb);
    ws->C = fftw_malloc(cb);
    ws->S = fftw_malloc(cb);
    if (ws->buf && ws->A && ws->B && ws->C && ws->S) {
        engine_fftw_lock();
        ws->r2c = fftw_plan_dft_r2c_1d(n, ws->buf, ws->A, FFTW_ESTIMATE);
        ws->c2r = fftw_plan_dft_c2r_1d(n, ws->S, ws->buf, FFTW_ESTIMATE);
        engine_fftw_unlock();
    }
    if (!ws->r2c || !ws->c2r) {
        fit_shift_free(ws);
        return snprintf(err, errn, "fit: cannot create the FFTW plans for n = %d", n), NULL;
    }
    return ws;
}

static void forward(fit_shift_workspace *ws, const double *x, fftw_complex *X)
{
    memcpy(ws->buf, x, sizeof(double) * (size_t)ws->n);
    fftw_execute_dft_r2c(ws->r2c, ws->buf, X);
}

/* Delay the spectrum X (copied into S) by s samples and invert into out. */
static void delay_inverse(fit_shift_workspace *ws, const fftw_complex *X, double s, double *out)
{
    int n = ws->n;
    for (int j = 0; j < ws->nh; j++) {
        double th = -2 * M_PI * j * s / n, c = cos(th), sn = sin(th);
        if (2 * j == n) { /* Nyquist bin: keep the signal real */
            sn = 0;
            c = cos(M_PI * s);
        }
        ws->S[j][0] = X[j][0] * c - X[j][1] * sn;
        ws->S[j][1] = X[j][0] * sn + X[j][1] * c;
    }
    fftw_execute_dft_c2r(ws->c2r, ws->S, ws->buf);
    for (int k = 0; k < n; k++) out[k] = ws->buf[k] / n;
}

int fit_shift_apply(fit_shift_workspace *ws, const double *in, double s, double *out)
{
    if (!ws || !in || !out || !isfinite(s)) return -1;
    forward(ws, in, ws->B);
    delay_inverse(ws, ws->B, s, out);
    return 0;
}

/* The band-limited cross-correlation c(s) = sum_j a_j Re(C_j e^{i w j s})
 * (times n) and its first two derivatives. */
static double xcorr_eval(const fit_shift_workspace *ws, double s, double *d1, double *d2)
{
    int n = ws->n;
    double c = 0, c1 = 0, c2 = 0;
    for (int j = 0; j < ws->nh; j++) {
        double a = (j == 0 || 2 * j == n) ? 1.0 : 2.0, w = 2 * M_PI * j / n;
        double cs = cos(w * s), sn = sin(w * s);
        double re = ws->C[j][0] * cs - ws->C[j][1] * sn, im = ws->C[j][0] * sn + ws->C[j][1] * cs;
        c += a * re;
        c1 -= a * w * im;
        c2 -= a * w * w * re;
    }
    *d1 = c1;
    *d2 = c2;
    return c;
}

/* Newton polish of the peak from s0, kept within one sample of jpk. */
static double polish_peak(const fit_shift_workspace *ws, double s0, int jpk)
{
    double d1, d2, best = s0, cbest = xcorr_eval(ws, s0, &d1, &d2), s = s0;
    for (int it = 0; it < 8; it++) {
        if (!(d2 < 0)) break;
        double step = -d1 / d2;
        s += step;
        if (fabs(s - jpk) > 1) break;
        double c = xcorr_eval(ws, s, &d1, &d2);
        if (c >= cbest) {
            cbest = c;
            best = s;
        }
        if (fabs(step) < 1e-12) break;
    }
    return best;
}

static double pearson(const double *a, const double *b, int n)
{
    double ma = 0, mb = 0, sab = 0, saa = 0, sbb = 0;
    for (int k = 0; k < n; k++) {
        ma += a[k];
        mb += b[k];
    }
    ma /= n;
    mb /= n;
    for (int k = 0; k < n; k++) {
        sab += (a[k] - ma) * (b[k] - mb);
        saa += (a[k] - ma) * (a[k] - ma);
        sbb += (b[k] - mb) * (b[k] - mb);
    }
    return (saa > 0 && sbb > 0) ? sab / sqrt(saa * sbb) : 0.0;
}

int fit_best_shift(fit_shift_workspace *ws, const double *model, const double *meas, double *shift, double *corr,
                   double *shifted)
{
    if (!ws || !model || !meas || !shift) return -1;
    int n = ws->n, jpk = 0;
    forward(ws, meas, ws->A);
    forward(ws, model, ws->B);
    for (int j = 0; j < ws->nh; j++) { /* C = MEAS conj(MODEL) */
        ws->C[j][0] = ws->A[j][0] * ws->B[j][0] + ws->A[j][1] * ws->B[j][1];
        ws->C[j][1] = ws->A[j][1] * ws->B[j][0] - ws->A[j][0] * ws->B[j][1];
        ws->S[j][0] = ws->C[j][0];
        ws->S[j][1] = ws->C[j][1];
    }
    fftw_execute_dft_c2r(ws->c2r, ws->S, ws->buf); /* c[j] times n */
    for (int j = 1; j < n; j++)
        if (ws->buf[j] > ws->buf[jpk]) jpk = j;
    if (!isfinite(ws->buf[jpk])) return -1;
    double ym = ws->buf[(jpk + n - 1) % n], y0 = ws->buf[jpk], yp = ws->buf[(jpk + 1) % n];
    double den = ym - 2 * y0 + yp, delta = den < 0 ? 0.5 * (ym - yp) / den : 0.0;
    delta = fmax(-0.5, fmin(0.5, delta));
    double s = polish_peak(ws, jpk + delta, jpk);
    s = fmod(s, (double)n);
    if (s > n / 2.0)
        s -= n;
    else if (s <= -n / 2.0)
        s += n;
    *shift = s;
    if (corr || shifted) {
        double *out = shifted ? shifted : ws->buf;
        delay_inverse(ws, ws->B, s, out);
        if (corr) *corr = pearson(out, meas, n);
    }
    return 0;
}

/* ------------------------------------------------------------ linear LS */

struct fit_linear_workspace {
    int N, m, iterations;
    double reg;
    gsl_matrix *Xw, *cov;
    gsl_vector *yw, *c, *cprev, *w;
    gsl_multifit_linear_workspace *mw;
};

void fit_linear_free(fit_linear_workspace *ws)
{
    if (!ws) return;
    gsl_matrix_free(ws->Xw);
    gsl_matrix_free(ws->cov);
    gsl_vector_free(ws->yw);
    gsl_vector_free(ws->c);
    gsl_vector_free(ws->cprev);
    gsl_vector_free(ws->w);
    if (ws->mw) gsl_multifit_linear_free(ws->mw);
    free(ws);
}

fit_linear_workspace *fit_linear_alloc(int N, int m)
{
    if (m < 1 || N < m) return NULL;
    fit_linear_workspace *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    ws->N = N;
    ws->m = m;
    ws->Xw = gsl_matrix_alloc((size_t)N, (size_t)m);
    ws->cov = gsl_matrix_alloc((size_t)m, (size_t)m);
    ws->yw = gsl_vector_alloc((size_t)N);
    ws->w = gsl_vector_alloc((size_t)N);
    ws->c = gsl_vector_calloc((size_t)m);
    ws->cprev = gsl_vector_calloc((size_t)m);
    ws->mw = gsl_multifit_linear_alloc((size_t)N, (size_t)m);
    if (!ws->Xw || !ws->cov || !ws->yw || !ws->w || !ws->c || !ws->cprev || !ws->mw) {
        fit_linear_free(ws);
        return NULL;
    }
    return ws;
}

int fit_linear_set_regularization(fit_linear_workspace *ws, double reg)
{
    if (!ws || !(reg >= 0) || !isfinite(reg)) return -1;
    ws->reg = reg;
    return 0;
}

int fit_linear_iterations(const fit_linear_workspace *ws) { return ws ? ws->iterations : -1; }

void fit_row_weights(const double *obs_w, int nobs, int samples, double *row_w)
{
    for (int k = 0; k < nobs; k++)
        for (int i = 0; i < samples; i++) row_w[(size_t)k * samples + i] = obs_w ? obs_w[k] : 1.0;
}

/* One weighted solve with the current effective weights ws->w into ws->c. */
static int weighted_solve(fit_linear_workspace *ws, const double *basis, const double *y)
{
    size_t N = (size_t)ws->N;
    for (size_t i = 0; i < N; i++) {
        double sw = sqrt(gsl_vector_get(ws->w, i));
        for (int j = 0; j < ws->m; j++) gsl_matrix_set(ws->Xw, i, (size_t)j, sw * basis[(size_t)j * N + i]);
        gsl_vector_set(ws->yw, i, sw * y[i]);
    }
    double chisq, rnorm, snorm;
    size_t rank;
    if (ws->reg == 0) /* truncated SVD: rank-deficient directions dropped */
        return gsl_multifit_linear_tsvd(ws->Xw, ws->yw, 1e-12, ws->c, ws->cov, &chisq, &rank, ws->mw);
    int rc = gsl_multifit_linear_svd(ws->Xw, ws->mw);
    if (rc != GSL_SUCCESS) return rc;
    double smax = gsl_vector_get(ws->mw->S, 0);
    if (!(smax > 0)) return GSL_ESING;
    return gsl_multifit_linear_solve(ws->reg * smax, ws->Xw, ws->yw, ws->c, &rnorm, &snorm, ws->mw);
}

static double residual(const fit_linear_workspace *ws, const double *basis, const double *y, size_t i)
{
    double r = y[i];
    for (int j = 0; j < ws->m; j++) r -= basis[(size_t)j * ws->N + i] * gsl_vector_get(ws->c, (size_t)j);
    return r;
}

static int check_linear_input(const fit_linear_workspace *ws, const double *basis, const double *y, const double *rw,
                              double p, double *coef)
{
    if (!ws || !basis || !y || !coef || !(p >= 1) || !isfinite(p)) return -1;
    double wsum = 0;
    for (int i = 0; i < ws->N; i++) {
        if (!isfinite(y[i]) || (rw && !(rw[i] >= 0 && isfinite(rw[i])))) return -1;
        wsum += rw ? rw[i] : 1.0;
    }
    for (size_t k = 0; k < (size_t)ws->N * ws->m; k++)
        if (!isfinite(basis[k])) return -1;
    return wsum > 0 ? 0 : -1;
}

int fit_linear_solve(fit_linear_workspace *ws, const double *basis, const double *target, const double *row_weights,
                     double p, double *coef, double *residual_norm)
{
    if (check_linear_input(ws, basis, target, row_weights, p, coef) != 0) return -1;
    size_t N = (size_t)ws->N;
    double rms = 0;
    for (size_t i = 0; i < N; i++) {
        gsl_vector_set(ws->w, i, row_weights ? row_weights[i] : 1.0);
        rms += target[i] * target[i];
    }
    double eps = fmax(1e-6 * sqrt(rms / N), 1e-300);
    ws->iterations = 0;
    for (;;) {
        gsl_vector_memcpy(ws->cprev, ws->c);
        if (weighted_solve(ws, basis, target) != GSL_SUCCESS) return -1;
        ws->iterations++;
        if (p == 2 || ws->iterations >= FIT_IRLS_MAX_ITER) break;
        if (ws->iterations > 1) {
            double dc = 0, cn = 0;
            for (int j = 0; j < ws->m; j++) {
                dc = fmax(dc, fabs(gsl_vector_get(ws->c, j) - gsl_vector_get(ws->cprev, j)));
                cn = fmax(cn, fabs(gsl_vector_get(ws->c, j)));
            }
            if (dc <= 1e-10 * cn) break;
        }
        for (size_t i = 0; i < N; i++) /* IRLS weights w_i |r_i|^(p-2) */
            gsl_vector_set(ws->w, i,
                           (row_weights ? row_weights[i] : 1.0) *
                               pow(fmax(fabs(residual(ws, basis, target, i)), eps), p - 2));
    }
    for (int j = 0; j < ws->m; j++) coef[j] = gsl_vector_get(ws->c, (size_t)j);
    if (residual_norm) {
        double s = 0, wsum = 0;
        for (size_t i = 0; i < N; i++) {
            double wi = row_weights ? row_weights[i] : 1.0;
            s += wi * pow(fabs(residual(ws, basis, target, i)), p);
            wsum += wi;
        }
        *residual_norm = pow(s / wsum, 1.0 / p);
    }
    for (int j = 0; j < ws->m; j++)
        if (!isfinite(coef[j])) return -1;
    return 0;
}

/* ------------------------------------------------------------ report */

static double level_diff(double a, double b) { return (isfinite(a) && isfinite(b)) ? a - b : NAN; }

int fit_observer_report_blades(const double *model, const double *meas, int n, double period_s, int blades, double p,
                               fit_report *rep)
{
    if (!model || !meas || !rep || n < 2 || !(period_s > 0) || blades < 1 || !(p >= 1)) return -1;
    engine_metrics mm, me;
    if (engine_metrics_compute_blades(model, n, period_s, blades, &mm) != 0 ||
        engine_metrics_compute_blades(meas, n, period_s, blades, &me) != 0)
        return -1;
    rep->pnorm = fit_pnorm(model, meas, n, p);
    rep->d_oaspl_db = level_diff(mm.oaspl_db, me.oaspl_db);
    rep->d_bvispl_db = level_diff(mm.bvispl_db, me.bvispl_db);
    rep->d_lfspl_db = level_diff(mm.lfspl_db, me.lfspl_db);
    rep->d_dba = level_diff(mm.dba, me.dba);
    rep->d_peak_to_peak_pa = mm.peak_to_peak_pa - me.peak_to_peak_pa;
    rep->corr = pearson(model, meas, n);
    return 0;
}

int fit_observer_report(const double *model, const double *meas, int n, double period_s, double p, fit_report *rep)
{
    return fit_observer_report_blades(model, meas, n, period_s, 1, p, rep);
}

/* ------------------------------------------------------------ Nelder-Mead */

typedef struct {
    int dim;
    const double *lo, *hi;
    double (*f)(const double *x, void *ud);
    void *ud;
    double x[FIT_NM_MAX_DIM];
} nm_ctx;

/* x from unit coordinates u, clamped into the box; returns sum (u - clamp u)^2. */
static double nm_point(nm_ctx *c, const gsl_vector *u)
{
    double pen = 0;
    for (int k = 0; k < c->dim; k++) {
        double uk = gsl_vector_get(u, (size_t)k), uc = fmin(1.0, fmax(0.0, uk));
        pen += (uk - uc) * (uk - uc);
        c->x[k] = fmin(c->hi[k], c->lo[k] + uc * (c->hi[k] - c->lo[k]));
    }
    return pen;
}

static double nm_eval(const gsl_vector *u, void *params)
{
    nm_ctx *c = params;
    double pen = nm_point(c, u), fv = c->f(c->x, c->ud);
    if (!isfinite(fv)) fv = 1e300;
    double v = fv + (1 + fabs(fv)) * 1e3 * pen;
    return isfinite(v) ? fmin(v, 1e300) : 1e300;
}

static int nm_check(int dim, const double *x, const double *lo, const double *hi, double (*f)(const double *, void *),
                    int max_iter, double tol)
{
    if (dim < 1 || dim > FIT_NM_MAX_DIM || !x || !lo || !hi || !f || max_iter < 1 || !(tol > 0)) return -1;
    for (int k = 0; k < dim; k++)
        if (!(isfinite(lo[k]) && isfinite(hi[k]) && lo[k] < hi[k]) || isnan(x[k])) return -1;
    return 0;
}

int fit_refine_nelder_mead(int dim, double *x, const double *lo, const double *hi,
                           double (*f)(const double *x, void *ud), void *ud, int max_iter, double tol, double *fx)
{
    if (nm_check(dim, x, lo, hi, f, max_iter, tol) != 0) return -1;
    nm_ctx c = {.dim = dim, .lo = lo, .hi = hi, .f = f, .ud = ud};
    gsl_multimin_function F = {.f = nm_eval, .n = (size_t)dim, .params = &c};
    gsl_vector *u = gsl_vector_alloc((size_t)dim), *step = gsl_vector_alloc((size_t)dim);
    gsl_multimin_fminimizer *s = gsl_multimin_fminimizer_alloc(gsl_multimin_fminimizer_nmsimplex2, (size_t)dim);
    int rc = -1;
    if (!u || !step || !s) goto out;
    for (int k = 0; k < dim; k++) {
        double uk = (x[k] - lo[k]) / (hi[k] - lo[k]);
        gsl_vector_set(u, (size_t)k, fmin(1.0, fmax(0.0, uk)));
        gsl_vector_set(step, (size_t)k, FIT_NM_STEP);
    }
    if (gsl_multimin_fminimizer_set(s, &F, u, step) != GSL_SUCCESS) goto out;
    rc = 1;
    double fbest = gsl_multimin_fminimizer_minimum(s);
    for (int it = 0, still = 0; it < max_iter; it++) {
        int st = gsl_multimin_fminimizer_iterate(s);
        double fnow = gsl_multimin_fminimizer_minimum(s);
        still = fnow < fbest ? 0 : still + 1;
        fbest = fmin(fbest, fnow);
        if (st == GSL_ENOPROG || gsl_multimin_fminimizer_size(s) < tol || still >= FIT_NM_STALL * dim) {
            rc = 0;
            break;
        }
        if (st != GSL_SUCCESS) {
            rc = -1;
            break;
        }
    }
    if (rc >= 0) {
        nm_point(&c, gsl_multimin_fminimizer_x(s));
        memcpy(x, c.x, sizeof(double) * (size_t)dim);
        if (fx) *fx = f(x, ud);
    }
out:
    gsl_multimin_fminimizer_free(s);
    gsl_vector_free(u);
    gsl_vector_free(step);
    return rc;
}
