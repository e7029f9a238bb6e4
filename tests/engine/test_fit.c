/* test_fit.c — error metrics (eqs. 3.1-3.2), phase alignment, linear least
 * squares / IRLS, observer report and the bounded Nelder-Mead refinement. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "engine/ident/fit.h"

static void near_abs_at(double got, double want, double tol, int line)
{
    if (!(fabs(got - want) <= tol)) fail_msg("line %d: got %.15g, want %.15g (tol %g)", line, got, want, tol);
}
#define near_abs(got, want, tol) near_abs_at((got), (want), (tol), __LINE__)

/* Deterministic standard normal noise (splitmix64 + Box-Muller). */
static double gauss(uint64_t *s)
{
    uint64_t z;
    double u[2];
    for (int i = 0; i < 2; i++) {
        z = (*s += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        u[i] = ((double)((z ^ (z >> 31)) >> 11) + 0.5) * 0x1.0p-53;
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

/* ------------------------------------------------------------ eq. 3.1, 3.2 */

/* d = (1, -2, 3, 0.5):
 *   p = 1: (1 + 2 + 3 + 0.5)/4 = 1.625
 *   p = 2: sqrt((1 + 4 + 9 + 0.25)/4) = sqrt(3.5625) = 1.887458608817687
 *   p = 4: ((1 + 16 + 81 + 0.0625)/4)^(1/4) = 24.515625^(1/4) = 2.225157428...
 *   p -> inf: max |d| = 3; p = 400: 3 (1/4 + tiny)^(1/400) = 3 * 0.996540...
 * The model/measurement pair is offset by 2.385 Pa (only the difference matters). */
static void test_pnorm(void **state)
{
    (void)state;
    const double meas[4] = {2.385, 2.385, 2.385, 2.385};
    double model[4] = {3.385, 0.385, 5.385, 2.885};
    near_abs(fit_pnorm(model, meas, 4, 1), 1.625, 1e-14);
    near_abs(fit_pnorm(model, meas, 4, 2), 1.887458608817687, 1e-14);
    near_abs(fit_pnorm(model, meas, 4, 4), 2.2251574281575204, 1e-13);
    near_abs(fit_pnorm(model, meas, 4, INFINITY), 3.0, 1e-14);
    near_abs(fit_pnorm(model, meas, 4, 400), 3.0 * pow(0.25, 1.0 / 400), 1e-12);
    near_abs(fit_pnorm(model, meas, 4, 1e6), 3.0, 1e-5);
    /* monotone in p */
    double prev = 0;
    for (double p = 1; p < 1e4; p *= 1.7) {
        double v = fit_pnorm(model, meas, 4, p);
        assert_true(v >= prev - 1e-14 && v <= 3.0 + 1e-14);
        prev = v;
    }
    /* no overflow/underflow at extreme amplitudes and p */
    const double big[3] = {1e200, -3e200, 2e200}, zero[3] = {0, 0, 0};
    near_abs(fit_pnorm(big, zero, 3, 50) / 1e200, 3.0 * pow((pow(1.0 / 3, 50) + 1 + pow(2.0 / 3, 50)) / 3, 0.02),
             1e-12);
    const double tiny[2] = {1e-200, 1e-200};
    near_abs(fit_pnorm(tiny, zero, 2, 80) / 1e-200, 1.0, 1e-12);
    assert_true(fit_pnorm(meas, meas, 4, 2) == 0);
    assert_true(isnan(fit_pnorm(model, meas, 4, 0.5)));
    assert_true(isnan(fit_pnorm(model, meas, 0, 2)));
    assert_true(isnan(fit_pnorm(NULL, meas, 4, 2)));
}

/* eq. 3.2: F = sum w_k ||e||_p^k = 2(1.5) + 0.5(2) + 4(0.25) = 5. */
static void test_combined(void **state)
{
    (void)state;
    const double nr[3] = {1.5, 2.0, 0.25}, w[3] = {2, 0.5, 4};
    near_abs(fit_combined(nr, w, 3), 5.0, 1e-15);
    near_abs(fit_combined(nr, NULL, 3), 3.75, 1e-15);
    assert_true(isnan(fit_combined(nr, w, 0)));
}

/* ------------------------------------------------------------ phase shift */

/* BVI-like periodic pulse train at continuous time t (samples), period n:
 * two lower-harmonic loading terms and three sharp Gaussian-derivative
 * impulses (width 2.5 samples, wrapped periodically; band-limited to
 * exp(-30) at Nyquist). */
static double bvi_signal(double t, int n)
{
    const double pos[3] = {101.3, 377.8, 640.2}, amp[3] = {4.0, -2.7, 3.1}, sg = 2.5;
    double s = 0.8 * cos(2 * M_PI * t / n + 0.3) + 0.35 * sin(4 * M_PI * t / n);
    for (int b = 0; b < 3; b++)
        for (int img = -1; img <= 1; img++) {
            double u = (t - pos[b] - img * n) / sg;
            s += amp[b] * (-u) * exp(-0.5 * u * u);
        }
    return s;
}

static double pearson(const double *a, const double *b, int n)
{
    double ma = 0, mb = 0, sab = 0, saa = 0, sbb = 0;
    for (int k = 0; k < n; k++) {
        ma += a[k] / n;
        mb += b[k] / n;
    }
    for (int k = 0; k < n; k++) {
        sab += (a[k] - ma) * (b[k] - mb);
        saa += (a[k] - ma) * (a[k] - ma);
        sbb += (b[k] - mb) * (b[k] - mb);
    }
    return sab / sqrt(saa * sbb);
}

static void test_best_shift(void **state)
{
    (void)state;
    enum { N = 1024 };
    char err[128];
    fit_shift_workspace *ws = fit_shift_alloc(N, err, sizeof err);
    assert_non_null(ws);
    static double model[N], meas[N], clean[N], shifted[N];
    for (int k = 0; k < N; k++) model[k] = bvi_signal(k, N);
    const double shifts[] = {37.0, -123.37, 250.61, 0.0, -0.45, 511.0};
    uint64_t seed = 2385;
    for (size_t c = 0; c < sizeof shifts / sizeof shifts[0]; c++) {
        for (int k = 0; k < N; k++) {
            clean[k] = bvi_signal(k - shifts[c], N); /* analytic delay */
            meas[k] = clean[k] + 0.2 * gauss(&seed); /* noise: 5 % of the 4 Pa pulse */
        }
        double s, corr;
        assert_int_equal(fit_best_shift(ws, model, meas, &s, &corr, shifted), 0);
        /* Cramer-Rao bound of a delay estimate in white noise:
         * sigma_s = sigma / sqrt(sum_k g'(k - s)^2) (~0.04 samples here) */
        double g2 = 0;
        for (int k = 0; k < N; k++) {
            double d = (bvi_signal(k - shifts[c] + 1e-4, N) - bvi_signal(k - shifts[c] - 1e-4, N)) / 2e-4;
            g2 += d * d;
        }
        double crb = 0.2 / sqrt(g2);
        assert_true(crb > 0.01 && crb < 0.1);
        if (!(fabs(s - shifts[c]) <= 4 * crb))
            fail_msg("shift %g recovered as %.6f (4 sigma_CRB = %.4f)", shifts[c], s, 4 * crb);
        /* Pearson of the noisy record with the true delayed signal */
        double want_corr = pearson(clean, meas, N);
        if (!(fabs(corr - want_corr) < 2e-3 && corr > 0.9))
            fail_msg("shift %g: correlation %.6f, want %.6f", shifts[c], corr, want_corr);
        /* the delayed model matches the clean delayed signal to the noise's effect on s */
        double e = fit_pnorm(shifted, clean, N, 2);
        assert_true(e < 0.05);
    }
    /* noiseless: essentially exact */
    for (int k = 0; k < N; k++) meas[k] = bvi_signal(k + 77.25, N);
    double s;
    assert_int_equal(fit_best_shift(ws, model, meas, &s, NULL, NULL), 0);
    near_abs(s, -77.25, 1e-6);
    fit_shift_free(ws);
}

static void test_shift_apply(void **state)
{
    (void)state;
    enum { N = 300 }; /* not a power of two */
    char err[128];
    fit_shift_workspace *ws = fit_shift_alloc(N, err, sizeof err);
    assert_non_null(ws);
    static double x[N], y[N], z[N];
    for (int k = 0; k < N; k++) x[k] = bvi_signal(k * 1024.0 / N, 1024) + 0.1 * k / N;
    /* integer delay = circular rotation */
    assert_int_equal(fit_shift_apply(ws, x, 7, y), 0);
    for (int k = 0; k < N; k++) near_abs(y[k], x[(k - 7 + N) % N], 1e-11);
    /* s and -s cancel (a signal without Nyquist content); in place */
    for (int k = 0; k < N; k++) {
        x[k] = 0;
        for (int h = 1; h <= 100; h++) x[k] += cos(2 * M_PI * h * k / N + 0.1 * h * h) / h;
    }
    memcpy(z, x, sizeof z);
    assert_int_equal(fit_shift_apply(ws, z, 3.3, z), 0);
    assert_int_equal(fit_shift_apply(ws, z, -3.3, z), 0);
    for (int k = 0; k < N; k++) near_abs(z[k], x[k], 1e-11);
    /* a pure tone is delayed exactly */
    for (int k = 0; k < N; k++) x[k] = cos(2 * M_PI * 5 * k / N + 0.4);
    assert_int_equal(fit_shift_apply(ws, x, 2.75, y), 0);
    for (int k = 0; k < N; k++) near_abs(y[k], cos(2 * M_PI * 5 * (k - 2.75) / N + 0.4), 1e-12);
    assert_int_equal(fit_shift_apply(ws, x, NAN, y), -1);
    fit_shift_free(ws);
    assert_null(fit_shift_alloc(3, err, sizeof err));
    assert_non_null(strstr(err, "n <="));
    fit_shift_free(NULL);
}

/* Workspaces allocated, used and freed on four threads at once (plan
 * creation under the module's lock) give the single-thread answer. */
typedef struct {
    double shift;
    int rc;
} shift_job;

static void *shift_thread(void *arg)
{
    enum { N = 512 };
    shift_job *j = arg;
    double model[N], meas[N];
    for (int k = 0; k < N; k++) {
        model[k] = bvi_signal(k * 2.0, 1024);
        meas[k] = bvi_signal(k * 2.0 - 61.7, 1024);
    }
    j->rc = 0;
    for (int r = 0; r < 20 && j->rc == 0; r++) {
        char err[128];
        fit_shift_workspace *ws = fit_shift_alloc(N + (r % 3), err, sizeof err);
        fit_shift_workspace *w2 = fit_shift_alloc(N, err, sizeof err);
        if (!ws || !w2)
            j->rc = -1;
        else
            j->rc = fit_best_shift(w2, model, meas, &j->shift, NULL, NULL);
        fit_shift_free(ws);
        fit_shift_free(w2);
    }
    return NULL;
}

static void test_shift_threads(void **state)
{
    (void)state;
    pthread_t t[4];
    shift_job jobs[4];
    for (int i = 0; i < 4; i++) assert_int_equal(pthread_create(&t[i], NULL, shift_thread, &jobs[i]), 0);
    for (int i = 0; i < 4; i++) {
        pthread_join(t[i], NULL);
        assert_int_equal(jobs[i].rc, 0);
        near_abs(jobs[i].shift, 61.7 / 2.0, 1e-4); /* pulses 1.25 samples wide: nearly band-limited */
        assert_true(jobs[i].shift == jobs[0].shift);
    }
}

/* ------------------------------------------------------------ linear LS */

enum { NOBS = 3, NS = 256, NT = NOBS * NS, M = 6 };
static const double COEF[M] = {1.0, -0.37, 0.52, 0.11, -0.08, 0.23};

/* Unit-harmonic-like basis: column j is harmonic h = j/2 + 1 (cos or sin)
 * with an observer-dependent amplitude and phase, mean free. */
static void make_basis(double *basis)
{
    for (int j = 0; j < M; j++)
        for (int o = 0; o < NOBS; o++)
            for (int i = 0; i < NS; i++) {
                int h = j / 2 + 1;
                double ph = 0.7 * o + 0.2 * j + (j % 2) * M_PI / 2, a = 1.0 + 0.3 * o + 0.1 * j;
                basis[(size_t)j * NT + o * NS + i] = a * cos(2 * M_PI * h * i / NS + ph);
            }
}

static void make_target(const double *basis, const double *c, double *y)
{
    for (int i = 0; i < NT; i++) {
        y[i] = 0;
        for (int j = 0; j < M; j++) y[i] += basis[(size_t)j * NT + i] * c[j];
    }
}

static double max_err(const double *c, const double *want)
{
    double e = 0;
    for (int j = 0; j < M; j++) e = fmax(e, fabs(c[j] - want[j]));
    return e;
}

static void test_linear_exact(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    assert_non_null(ws);
    double c[M], r;
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), 0);
    assert_true(max_err(c, COEF) < 1e-12);
    assert_true(r < 1e-12);
    assert_int_equal(fit_linear_iterations(ws), 1);
    /* IRLS at p = 1 and p = 4 on exact data lands on the same answer */
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 1, c, &r), 0);
    assert_true(max_err(c, COEF) < 1e-9);
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 4, c, &r), 0);
    assert_true(max_err(c, COEF) < 1e-9);
    fit_linear_free(ws);
}

/* 1 % noise (of the target's RMS): coefficients within 5e-3 (the standard
 * error is ~ 0.01 rms_y / (sqrt(768) rms_col) ~ 5e-4); the residual norm is
 * the noise level. */
static void test_linear_noise(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    double rms = 0;
    for (int i = 0; i < NT; i++) rms += y[i] * y[i];
    rms = sqrt(rms / NT);
    uint64_t s = 7;
    for (int i = 0; i < NT; i++) y[i] += 0.01 * rms * gauss(&s);
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    double c[M], r;
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), 0);
    assert_true(max_err(c, COEF) < 5e-3);
    assert_true(r > 0.008 * rms && r < 0.012 * rms);
    fit_linear_free(ws);
}

/* Observer weights: observer 1 carries a large disturbance; weighting it 0
 * recovers the coefficients exactly, weight 1 does not. */
static void test_linear_weights(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT], rw[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    for (int i = 0; i < NS; i++) y[NS + i] += 3.0 * cos(2 * M_PI * 2 * i / NS + 1.1);
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    const double w[NOBS] = {1.0, 0.0, 2.5};
    fit_row_weights(w, NOBS, NS, rw);
    assert_true(rw[0] == 1.0 && rw[NS] == 0.0 && rw[2 * NS + 5] == 2.5);
    double c[M], r;
    assert_int_equal(fit_linear_solve(ws, basis, y, rw, 2, c, &r), 0);
    assert_true(max_err(c, COEF) < 1e-12);
    assert_true(r < 1e-12);
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), 0);
    assert_true(max_err(c, COEF) > 0.1);
    fit_linear_free(ws);
}

/* Outliers: 8 samples of 768 corrupted by +-40 (the signal is ~1). p = 1
 * (IRLS) ignores them: coefficients within 1e-4; p = 2 is pulled off by
 * more than ten times that. */
static void test_linear_irls_outliers(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    const int at[8] = {3, 97, 200, 301, 402, 555, 640, 760};
    for (int k = 0; k < 8; k++) y[at[k]] += (k % 2 ? -40.0 : 40.0) * (1 + 0.1 * k);
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    double c1[M], c2[M], r1, r2;
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c2, &r2), 0);
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 1, c1, &r1), 0);
    assert_true(fit_linear_iterations(ws) > 2 && fit_linear_iterations(ws) <= FIT_IRLS_MAX_ITER);
    double e1 = max_err(c1, COEF), e2 = max_err(c2, COEF);
    if (!(e1 < 1e-4 && e1 < 0.1 * e2)) fail_msg("p = 1 error %.3g, p = 2 error %.3g", e1, e2);
    /* r1 is the mean absolute residual: the outliers' sum / 768 */
    double sum = 0;
    for (int k = 0; k < 8; k++) sum += 40.0 * (1 + 0.1 * k);
    near_abs(r1, sum / NT, 1e-3);
    fit_linear_free(ws);
}

/* Regularisation shrinks the coefficient norm; a duplicated column (rank
 * deficient) still gives a finite fit of the data at reg = 0 and reg > 0. */
static void test_linear_regularization(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    double c[M], r, n0 = 0, n1 = 0;
    assert_int_equal(fit_linear_set_regularization(ws, 0.3), 0);
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), 0);
    for (int j = 0; j < M; j++) {
        n0 += COEF[j] * COEF[j];
        n1 += c[j] * c[j];
    }
    assert_true(n1 < n0 && r > 1e-3);
    assert_int_equal(fit_linear_set_regularization(ws, -1), -1);
    /* rank deficient: column 5 = column 4 */
    for (int i = 0; i < NT; i++) basis[5 * NT + i] = basis[4 * NT + i];
    make_target(basis, COEF, y);
    for (int k = 0; k < 2; k++) {
        assert_int_equal(fit_linear_set_regularization(ws, k ? 1e-8 : 0), 0);
        assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), 0);
        assert_true(r < 1e-6);
        near_abs(c[4] + c[5], COEF[4] + COEF[5], 1e-6);
    }
    fit_linear_free(ws);
}

static void test_linear_bad_input(void **state)
{
    (void)state;
    static double basis[M * NT], y[NT], rw[NT];
    make_basis(basis);
    make_target(basis, COEF, y);
    assert_null(fit_linear_alloc(3, 4));
    assert_null(fit_linear_alloc(10, 0));
    fit_linear_workspace *ws = fit_linear_alloc(NT, M);
    double c[M], r;
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 0.5, c, &r), -1);
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, INFINITY, c, &r), -1);
    fit_row_weights(NULL, NOBS, NS, rw);
    rw[10] = -1;
    assert_int_equal(fit_linear_solve(ws, basis, y, rw, 2, c, &r), -1);
    memset(rw, 0, sizeof rw);
    assert_int_equal(fit_linear_solve(ws, basis, y, rw, 2, c, &r), -1); /* all weights zero */
    y[3] = NAN;
    assert_int_equal(fit_linear_solve(ws, basis, y, NULL, 2, c, &r), -1);
    assert_int_equal(fit_linear_solve(NULL, basis, y, NULL, 2, c, &r), -1);
    fit_linear_free(ws);
    fit_linear_free(NULL);
}

/* ------------------------------------------------------------ report */

/* A model twice the measurement: every level +20 log10 2 = 6.0206 dB,
 * peak-to-peak + that of the measurement, correlation 1, p-norm = the RMS
 * of the measurement (p = 2). */
static void test_report_scaled(void **state)
{
    (void)state;
    enum { N = 1024 };
    static double meas[N], model[N];
    double rms = 0, mx = -INFINITY, mn = INFINITY;
    for (int k = 0; k < N; k++) {
        meas[k] = bvi_signal(k, N);
        model[k] = 2 * meas[k];
        rms += meas[k] * meas[k];
        mx = fmax(mx, meas[k]);
        mn = fmin(mn, meas[k]);
    }
    rms = sqrt(rms / N);
    fit_report rep;
    const double period = 1.0 / 6.53, db6 = 20 * log10(2.0); /* 6.0206 dB */
    assert_int_equal(fit_observer_report(model, meas, N, period, 2, &rep), 0);
    near_abs(rep.d_oaspl_db, db6, 1e-9);
    near_abs(db6, 6.0206, 1e-4);
    near_abs(rep.d_bvispl_db, db6, 1e-9);
    near_abs(rep.d_lfspl_db, db6, 1e-9);
    near_abs(rep.d_dba, db6, 1e-9);
    near_abs(rep.d_peak_to_peak_pa, mx - mn, 1e-9 * (mx - mn));
    near_abs(rep.corr, 1.0, 1e-12);
    near_abs(rep.pnorm, rms, 1e-12);
    /* two-bladed counting gives the same ratio */
    assert_int_equal(fit_observer_report_blades(model, meas, N, period, 2, 2, &rep), 0);
    near_abs(rep.d_bvispl_db, db6, 1e-9);
    /* identity: zero differences */
    assert_int_equal(fit_observer_report(meas, meas, N, period, 1, &rep), 0);
    near_abs(rep.d_oaspl_db, 0, 1e-12);
    near_abs(rep.pnorm, 0, 0);
    /* inverted: correlation -1 */
    for (int k = 0; k < N; k++) model[k] = -meas[k];
    assert_int_equal(fit_observer_report(model, meas, N, period, 2, &rep), 0);
    near_abs(rep.corr, -1.0, 1e-12);
    near_abs(rep.d_oaspl_db, 0, 1e-9);
    assert_int_equal(fit_observer_report(model, meas, N, 0, 2, &rep), -1);
    assert_int_equal(fit_observer_report(model, meas, N, period, 0.9, &rep), -1);
}

/* ------------------------------------------------------------ Nelder-Mead */

typedef struct {
    int calls;
    double a[4];
} quad_ud;

/* Shifted, anisotropic quadratic with a hole of NaN far from the minimum. */
static double quad(const double *x, void *ud)
{
    quad_ud *q = ud;
    q->calls++;
    if (x[0] < -4.9) return NAN;
    double s = 0;
    for (int k = 0; k < 4; k++) s += (k + 1) * (x[k] - q->a[k]) * (x[k] - q->a[k]);
    return s + 0.5;
}

static void test_nelder_mead(void **state)
{
    (void)state;
    const double lo[4] = {-5, -1, 0.2, -3}, hi[4] = {5, 2.385, 1, 3};
    quad_ud q = {0, {1.234, -0.567, 0.8, 2.5}};
    double x[4] = {-4, 2, 0.3, 0}, fx;
    assert_int_equal(fit_refine_nelder_mead(4, x, lo, hi, quad, &q, 5000, 1e-9, &fx), 0);
    for (int k = 0; k < 4; k++) near_abs(x[k], q.a[k], 1e-5);
    near_abs(fx, 0.5, 1e-9);
    /* minimum outside the box in dims 1 and 2: lands on the walls, inside */
    quad_ud q2 = {0, {1.234, 3.0, 0.05, 2.5}};
    double y[4] = {9, 9, 9, 9}; /* start outside: clamped */
    assert_int_equal(fit_refine_nelder_mead(4, y, lo, hi, quad, &q2, 5000, 1e-9, &fx), 0);
    for (int k = 0; k < 4; k++) assert_true(y[k] >= lo[k] && y[k] <= hi[k]);
    near_abs(y[0], 1.234, 1e-5);
    near_abs(y[1], 2.385, 1e-6);
    near_abs(y[2], 0.2, 1e-6);
    near_abs(y[3], 2.5, 1e-5);
    near_abs(fx, quad(y, &q2), 0);
    /* iteration cap */
    double z[4] = {0, 0, 0.5, 0};
    assert_int_equal(fit_refine_nelder_mead(4, z, lo, hi, quad, &q, 3, 1e-12, &fx), 1);
    assert_true(fx < INFINITY);
    /* bad input */
    assert_int_equal(fit_refine_nelder_mead(0, z, lo, hi, quad, &q, 10, 1e-6, &fx), -1);
    assert_int_equal(fit_refine_nelder_mead(4, z, hi, lo, quad, &q, 10, 1e-6, &fx), -1);
    assert_int_equal(fit_refine_nelder_mead(4, z, lo, hi, NULL, &q, 10, 1e-6, &fx), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pnorm),
        cmocka_unit_test(test_combined),
        cmocka_unit_test(test_best_shift),
        cmocka_unit_test(test_shift_apply),
        cmocka_unit_test(test_shift_threads),
        cmocka_unit_test(test_linear_exact),
        cmocka_unit_test(test_linear_noise),
        cmocka_unit_test(test_linear_weights),
        cmocka_unit_test(test_linear_irls_outliers),
        cmocka_unit_test(test_linear_regularization),
        cmocka_unit_test(test_linear_bad_input),
        cmocka_unit_test(test_report_scaled),
        cmocka_unit_test(test_nelder_mead),
    };
    return cmocka_run_group_tests_name("fit", tests, NULL, NULL);
}
