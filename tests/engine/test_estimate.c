/* test_estimate.c — the estimators of engine/estimate.h against closed forms:
 * exactness at the data sites, affine reproduction (also on a line and
 * outside the hull), the convex-hull flag, recovery of a smooth 4-D function
 * from 30 scattered points, Rippa's closed-form LOO against refits, and the
 * Bayesian-regularised network on clean and noisy 1-D samples, and the
 * extrapolation modes outside the hull (trend, hold, and auto's choice by
 * extrapolating to left-out hull vertices), and a fit rebuilt from what a
 * first one chose (shape factor, held outputs) evaluating bit for bit as it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "engine/estim/estimate.h"

/* Halton sequence in base b (scattered, deterministic). */
static double halton(int i, int b)
{
    double f = 1, r = 0;
    for (int k = i; k > 0; k /= b) {
        f /= b;
        r += f * (k % b);
    }
    return r;
}

static const int primes[4] = {2, 3, 5, 7};

/* A smooth 4-D function with texture; x in a box of unequal spans (as the
 * governing parameters: mu ~ 0.1, M_H ~ 0.6, C_T ~ 0.003, lambda ~ 0.01). */
static const double lo4[4] = {0.08, 0.55, 0.0025, -0.02}, span4[4] = {0.17, 0.12, 0.0025, 0.05};
static double smooth4(const double *x)
{
    double u[4];
    for (int j = 0; j < 4; j++) u[j] = (x[j] - lo4[j]) / span4[j];
    return sin(1.3 * u[0] + 0.4) + 0.6 * u[1] * u[1] - 0.5 * u[2] * u[3] + 0.3 * exp(-u[3]) + 1.7;
}
static double affine4(const double *x) { return 2.385 + 11.2 * x[0] - 3.1 * x[1] + 410.0 * x[2] + 27.5 * x[3]; }

static void sample4(int n, int offset, double *x)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 4; j++) x[i * 4 + j] = lo4[j] + span4[j] * halton(i + 1 + offset, primes[j]);
}

static void test_exact_at_sites(void **state)
{
    (void)state;
    enum { N = 30 };
    double x[N * 4], y[N * 2], e[2];
    sample4(N, 0, x);
    for (int i = 0; i < N; i++) y[i * 2] = smooth4(x + i * 4), y[i * 2 + 1] = affine4(x + i * 4);
    for (int m = 0; m < ESTIMATE_NMETHODS; m++) {
        if (m == ESTIMATE_NEURAL) continue;
        char err[256] = "";
        estimate_model *em = estimate_fit((estimate_method)m, x, y, N, 4, 2, NULL, err, sizeof err);
        assert_non_null(em);
        assert_int_equal(estimate_subspace_dim(em), 4);
        for (int i = 0; i < N; i++) {
            int ex = -1;
            assert_int_equal(estimate_eval(em, x + i * 4, e, &ex, err, sizeof err), 0);
            assert_int_equal(ex, 0); /* data sites are in the hull */
            assert_true(fabs(e[0] - y[i * 2]) < 1e-8 * (1 + fabs(y[i * 2])));
            assert_true(fabs(e[1] - y[i * 2 + 1]) < 1e-8 * (1 + fabs(y[i * 2 + 1])));
        }
        estimate_free(em);
    }
}

/* Linear interpolation (and the RBF's linear tail) reproduce an affine
 * function everywhere, inside and outside the hull. */
static void test_affine_4d(void **state)
{
    (void)state;
    enum { N = 24, Q = 60 };
    double x[N * 4], y[N], q[Q * 4], e;
    sample4(N, 100, x);
    for (int i = 0; i < N; i++) y[i] = affine4(x + i * 4);
    sample4(Q, 300, q);
    for (int i = 0; i < Q; i++) /* stretch the queries past the box: some outside */
        for (int j = 0; j < 4; j++) q[i * 4 + j] = lo4[j] + (q[i * 4 + j] - lo4[j]) * 1.4 - 0.2 * span4[j];
    int methods[2] = {ESTIMATE_LINEAR, ESTIMATE_RBF}, outside = 0;
    for (int k = 0; k < 2; k++) {
        estimate_model *em = estimate_fit((estimate_method)methods[k], x, y, N, 4, 1, NULL, NULL, 0);
        assert_non_null(em);
        for (int i = 0; i < Q; i++) {
            int ex;
            assert_int_equal(estimate_eval(em, q + i * 4, &e, &ex, NULL, 0), 0);
            outside += ex;
            assert_true(fabs(e - affine4(q + i * 4)) < 1e-8);
        }
        estimate_free(em);
    }
    assert_true(outside > 10); /* the check covered extrapolation too */
}

/* A one-parameter sweep (the demo model: lambda varies, mu, M_H, C_T do
 * not): the points span a line; linear is piecewise linear along it. */
static void test_line_sweep(void **state)
{
    (void)state;
    const double lam[5] = {0.0131, -0.0042, 0.0088, 0.0017, -0.0109}; /* unsorted */
    double x[5 * 4], y[5 * 2];
    for (int i = 0; i < 5; i++) {
        double g[4] = {0.15, 0.626, 0.0033, lam[i]};
        for (int j = 0; j < 4; j++) x[i * 4 + j] = g[j];
        y[i * 2] = 0.873 - 4.1 * lam[i]; /* affine in lambda */
        y[i * 2 + 1] = cos(60 * lam[i]);
    }
    for (int m = 0; m < ESTIMATE_NMETHODS; m++) {
        if (m == ESTIMATE_NEURAL) continue;
        estimate_options o;
        estimate_options_default(&o);
        o.loo = 1;
        char err[256] = "";
        estimate_model *em = estimate_fit((estimate_method)m, x, y, 5, 4, 2, &o, err, sizeof err);
        assert_non_null(em);
        assert_int_equal(estimate_subspace_dim(em), 1);
        double e[2], q[4] = {0.15, 0.626, 0.0033, 0.005};
        int ex;
        for (int i = 0; i < 5; i++) {
            assert_int_equal(estimate_eval(em, x + i * 4, e, &ex, NULL, 0), 0);
            assert_int_equal(ex, 0);
            assert_true(fabs(e[1] - y[i * 2 + 1]) < 1e-9);
        }
        assert_int_equal(estimate_eval(em, q, e, &ex, NULL, 0), 0);
        assert_int_equal(ex, 0);
        if (m != ESTIMATE_NEAREST) assert_true(fabs(e[0] - (0.873 - 4.1 * 0.005)) < 1e-9);
        if (m == ESTIMATE_LINEAR) { /* piecewise linear between 0.0017 and 0.0088 */
            double t = (0.005 - 0.0017) / (0.0088 - 0.0017);
            assert_true(fabs(e[1] - ((1 - t) * cos(60 * 0.0017) + t * cos(60 * 0.0088))) < 1e-12);
        }
        /* beyond the end: extrapolated, still exact on the affine output */
        q[3] = 0.02;
        assert_int_equal(estimate_eval(em, q, e, &ex, NULL, 0), 0);
        assert_int_equal(ex, 1);
        if (m != ESTIMATE_NEAREST) assert_true(fabs(e[0] - (0.873 - 4.1 * 0.02)) < 1e-9);
        /* off the line (another C_T): extrapolated, constant along C_T */
        q[3] = 0.005;
        q[2] = 0.0040;
        double e2[2];
        assert_int_equal(estimate_eval(em, q, e2, &ex, NULL, 0), 0);
        assert_int_equal(ex, 1);
        q[2] = 0.0033;
        assert_int_equal(estimate_eval(em, q, e, NULL, NULL, 0), 0);
        assert_true(fabs(e2[0] - e[0]) < 1e-12 && fabs(e2[1] - e[1]) < 1e-12);
        /* LOO: affine output exact for linear and RBF (interior points and ends) */
        const double *loo = estimate_loo(em);
        assert_non_null(loo);
        for (int i = 0; i < 5; i++) {
            assert_true(isfinite(loo[i * 2]) && isfinite(loo[i * 2 + 1]));
            if (m != ESTIMATE_NEAREST) assert_true(fabs(loo[i * 2]) < 1e-9);
        }
        assert_true(estimate_loo_rms(em, 1) > 0);
        estimate_free(em);
    }
}

/* Convex hull in 2-D (with two constant dimensions) and in 4-D. */
static void test_hull_flag(void **state)
{
    (void)state;
    /* a square with its centre, in (mu, lambda), M_H and C_T fixed */
    const double sq[5][2] = {{0.1, -0.01}, {0.2, -0.01}, {0.2, 0.01}, {0.1, 0.01}, {0.15, 0.0}};
    double x[5 * 4], y[5];
    for (int i = 0; i < 5; i++) {
        x[i * 4] = sq[i][0], x[i * 4 + 1] = 0.62, x[i * 4 + 2] = 0.005, x[i * 4 + 3] = sq[i][1];
        y[i] = 1 + 3 * sq[i][0] - 20 * sq[i][1];
    }
    estimate_model *em = estimate_fit(ESTIMATE_LINEAR, x, y, 5, 4, 1, NULL, NULL, 0);
    assert_non_null(em);
    assert_int_equal(estimate_subspace_dim(em), 2);
    const double in[3][4] = {{0.15, 0.62, 0.005, 0.005}, {0.1, 0.62, 0.005, 0.0}, {0.199, 0.62, 0.005, -0.0099}};
    const double out[3][4] = {{0.21, 0.62, 0.005, 0.0}, {0.15, 0.62, 0.005, 0.0101}, {0.15, 0.63, 0.005, 0.0}};
    for (int i = 0; i < 3; i++) {
        assert_int_equal(estimate_inside(em, in[i]), 1);
        assert_int_equal(estimate_inside(em, out[i]), 0);
    }
    estimate_free(em);

    enum { N = 30 };
    double x4[N * 4], y4[N];
    sample4(N, 0, x4);
    for (int i = 0; i < N; i++) y4[i] = smooth4(x4 + i * 4);
    em = estimate_fit(ESTIMATE_RBF, x4, y4, N, 4, 1, NULL, NULL, 0);
    assert_non_null(em);
    double c[4] = {0}, far[4];
    for (int i = 0; i < N; i++)
        for (int j = 0; j < 4; j++) c[j] += x4[i * 4 + j] / N;
    for (int j = 0; j < 4; j++) far[j] = lo4[j] + 1.3 * span4[j];
    assert_int_equal(estimate_inside(em, c), 1);
    assert_int_equal(estimate_inside(em, far), 0);
    /* each data site is inside; 1.5x farther from the centroid than the
     * site farthest from it is outside */
    int far_i = 0;
    double far_d = 0;
    for (int i = 0; i < N; i++) {
        assert_int_equal(estimate_inside(em, x4 + i * 4), 1);
        double dd = 0;
        for (int j = 0; j < 4; j++) dd += pow((x4[i * 4 + j] - c[j]) / span4[j], 2);
        if (dd > far_d) far_d = dd, far_i = i;
    }
    double p[4];
    for (int j = 0; j < 4; j++) p[j] = c[j] + 1.5 * (x4[far_i * 4 + j] - c[j]);
    assert_int_equal(estimate_inside(em, p), 0);
    estimate_free(em);
}

/* The stated error: smooth4 from 30 Halton points, 200 held-out points in
 * the hull (44 of them). RBF RMS error below 1 % of the function's range
 * (measured 0.1 %), better than Delaunay-linear (2 %), better than nearest;
 * the network below 10 % (measured 0.4 %). */
static void test_recover_smooth_4d(void **state)
{
    (void)state;
    enum { N = 30, Q = 200 };
    double x[N * 4], y[N], q[Q * 4];
    sample4(N, 0, x);
    for (int i = 0; i < N; i++) y[i] = smooth4(x + i * 4);
    sample4(Q, 1000, q);
    double range_lo = INFINITY, range_hi = -INFINITY;
    for (int i = 0; i < Q; i++) {
        double f = smooth4(q + i * 4);
        range_lo = fmin(range_lo, f), range_hi = fmax(range_hi, f);
    }
    double rms[ESTIMATE_NMETHODS] = {0};
    int counted = 0;
    for (int m = 0; m < ESTIMATE_NMETHODS; m++) {
        estimate_options o;
        estimate_options_default(&o);
        estimate_model *em = estimate_fit((estimate_method)m, x, y, N, 4, 1, &o, NULL, 0);
        assert_non_null(em);
        double s = 0;
        int c = 0;
        for (int i = 0; i < Q; i++) {
            if (!estimate_inside(em, q + i * 4)) continue;
            double e;
            assert_int_equal(estimate_eval(em, q + i * 4, &e, NULL, NULL, 0), 0);
            s += (e - smooth4(q + i * 4)) * (e - smooth4(q + i * 4));
            c++;
        }
        rms[m] = sqrt(s / c);
        counted = c;
        if (m == ESTIMATE_RBF) printf("  rbf eps = %.3f\n", estimate_rbf_shape(em));
        estimate_free(em);
    }
    double range = range_hi - range_lo;
    printf("  smooth4, %d held-out points in the hull, range %.3f: RMS error nearest %.4f linear %.4f rbf %.4f "
           "neural %.4f\n",
           counted, range, rms[0], rms[1], rms[2], rms[3]);
    assert_true(counted > 30);
    assert_true(rms[ESTIMATE_RBF] < 0.01 * range);
    assert_true(rms[ESTIMATE_RBF] < rms[ESTIMATE_LINEAR]);
    assert_true(rms[ESTIMATE_LINEAR] < rms[ESTIMATE_NEAREST]);
    assert_true(rms[ESTIMATE_NEURAL] < 0.10 * range);
}

/* Rippa's closed form equals refits without each point (same eps). */
static void test_rippa_loo(void **state)
{
    (void)state;
    enum { N = 18 };
    double x[N * 4], y[N], xs[N * 4], ys[N];
    sample4(N, 50, x);
    for (int i = 0; i < N; i++) y[i] = smooth4(x + i * 4);
    estimate_options o;
    estimate_options_default(&o);
    o.loo = 1;
    estimate_model *chosen = estimate_fit(ESTIMATE_RBF, x, y, N, 4, 1, &o, NULL, 0);
    assert_non_null(chosen);
    double eps0 = estimate_rbf_shape(chosen);
    assert_true(eps0 >= ESTIMATE_RBF_EPS_MIN && eps0 <= ESTIMATE_RBF_EPS_MAX);
    estimate_free(chosen);
    /* the identity itself, at a well-conditioned shape factor (at the chosen,
     * small eps the multiquadric system is ill-conditioned and the two agree
     * to ~1e-4 only) */
    o.rbf_eps = 1.0;
    estimate_model *em = estimate_fit(ESTIMATE_RBF, x, y, N, 4, 1, &o, NULL, 0);
    assert_non_null(em);
    double eps = estimate_rbf_shape(em);
    assert_true(eps == 1.0);
    const double *loo = estimate_loo(em);
    assert_non_null(loo);
    /* a refit normalises by the remaining points' range: compare where the
     * left-out point does not set a range (same geometry, same eps) */
    int checked = 0;
    for (int k = 0; k < N; k++) {
        int r = 0;
        for (int i = 0; i < N; i++) {
            if (i == k) continue;
            for (int j = 0; j < 4; j++) xs[r * 4 + j] = x[i * 4 + j];
            ys[r++] = y[i];
        }
        /* the refit's normalisation changes only if point k set a range: skip those */
        int sets_range = 0;
        for (int j = 0; j < 4; j++) {
            double lo = INFINITY, hi = -INFINITY;
            for (int i = 0; i < N; i++) lo = fmin(lo, x[i * 4 + j]), hi = fmax(hi, x[i * 4 + j]);
            sets_range |= x[k * 4 + j] == lo || x[k * 4 + j] == hi;
        }
        if (sets_range) continue;
        estimate_options f = o;
        f.loo = 0;
        f.rbf_eps = eps;
        estimate_model *sub = estimate_fit(ESTIMATE_RBF, xs, ys, N - 1, 4, 1, &f, NULL, 0);
        assert_non_null(sub);
        double e;
        assert_int_equal(estimate_eval(sub, x + k * 4, &e, NULL, NULL, 0), 0);
        /* the subspace basis rotates but distances are invariant: equal to rounding */
        assert_true(fabs((e - y[k]) - loo[k]) < 1e-7 * (1 + fabs(loo[k])));
        checked++;
        estimate_free(sub);
    }
    assert_true(checked >= 6);
    printf("  Rippa LOO checked against %d refits; LOO RMS %.4f\n", checked, estimate_loo_rms(em, 0));
    estimate_free(em);
}

static void test_small_and_degenerate(void **state)
{
    (void)state;
    double x1[4] = {0.15, 0.626, 0.0033, 0.004}, y1[2] = {0.8, -1.2}, e[2];
    int ex;
    for (int m = 0; m < ESTIMATE_NMETHODS; m++) {
        estimate_options o;
        estimate_options_default(&o);
        o.loo = 1;
        estimate_model *em = estimate_fit((estimate_method)m, x1, y1, 1, 4, 2, &o, NULL, 0);
        assert_non_null(em);
        assert_int_equal(estimate_subspace_dim(em), 0);
        assert_int_equal(estimate_eval(em, x1, e, &ex, NULL, 0), 0);
        assert_int_equal(ex, 0);
        assert_true(e[0] == 0.8 && e[1] == -1.2);
        double q[4] = {0.2, 0.626, 0.0033, 0.004};
        assert_int_equal(estimate_eval(em, q, e, &ex, NULL, 0), 0);
        assert_int_equal(ex, 1);
        assert_true(isnan(estimate_loo_rms(em, 0))); /* nothing to leave out from */
        estimate_free(em);
    }
    /* coincident points are merged (values averaged) */
    double x2[3 * 4] = {0.15, 0.626, 0.0033, 0.004, 0.15, 0.626, 0.0033, 0.004, 0.15, 0.626, 0.0033, 0.010};
    double y2[3] = {1.0, 2.0, 4.0};
    estimate_model *em = estimate_fit(ESTIMATE_RBF, x2, y2, 3, 4, 1, NULL, NULL, 0);
    assert_non_null(em);
    assert_int_equal(estimate_npoints(em), 2);
    assert_int_equal(estimate_point_index(em, 1), 0);
    assert_int_equal(estimate_eval(em, x2, e, NULL, NULL, 0), 0);
    assert_true(fabs(e[0] - 1.5) < 1e-12);
    estimate_free(em);
    /* three points of a triangle (n = d + 1: one simplex, no qhull) */
    double x3[3 * 4] = {0.1, 0.6, 0.003, 0.0, 0.2, 0.6, 0.003, 0.0, 0.1, 0.6, 0.004, 0.0}, y3[3] = {1, 2, 3};
    em = estimate_fit(ESTIMATE_LINEAR, x3, y3, 3, 4, 1, NULL, NULL, 0);
    assert_non_null(em);
    assert_int_equal(estimate_subspace_dim(em), 2);
    double q3[4] = {0.15, 0.6, 0.0035, 0.0};
    assert_int_equal(estimate_eval(em, q3, e, &ex, NULL, 0), 0);
    assert_int_equal(ex, 0);
    assert_true(fabs(e[0] - (1 + 0.5 + 1.0)) < 1e-9); /* 1 + (mu-0.1)/0.1 + 2 (ct-0.003)/0.001 */
    estimate_free(em);
    /* errors */
    char err[256] = "";
    double bad[4] = {NAN, 0, 0, 0};
    assert_null(estimate_fit(ESTIMATE_RBF, bad, y1, 1, 4, 1, NULL, err, sizeof err));
    assert_true(err[0] != 0);
    assert_null(estimate_fit(ESTIMATE_RBF, x1, y1, 0, 4, 1, NULL, err, sizeof err));
    assert_null(estimate_fit((estimate_method)9, x1, y1, 1, 4, 1, NULL, err, sizeof err));
    assert_int_equal(estimate_method_find("rbf"), ESTIMATE_RBF);
    assert_int_equal(estimate_method_find("kriging"), -1);
}

/* A smooth 1-D function, clean: the network fits within 0.02 RMS (range 1.9). */
static void test_nn_smooth_1d(void **state)
{
    (void)state;
    enum { N = 25, Q = 101 };
    double x[N], y[N];
    for (int i = 0; i < N; i++) {
        x[i] = -0.012 + 0.024 * halton(i + 1, 2); /* lambda-like */
        y[i] = 0.8 * sin(2 * M_PI * (x[i] + 0.012) / 0.024) + 0.3 * x[i] / 0.024;
    }
    estimate_options o;
    estimate_options_default(&o);
    estimate_model *em = estimate_fit(ESTIMATE_NEURAL, x, y, N, 1, 1, &o, NULL, 0);
    assert_non_null(em);
    double s = 0;
    int c = 0;
    for (int i = 0; i < Q; i++) {
        double q = -0.012 + 0.024 * i / (Q - 1.0), e;
        if (!estimate_inside(em, &q)) continue;
        assert_int_equal(estimate_eval(em, &q, &e, NULL, NULL, 0), 0);
        double f = 0.8 * sin(2 * M_PI * (q + 0.012) / 0.024) + 0.3 * q / 0.024;
        s += (e - f) * (e - f);
        c++;
    }
    double gamma, alpha, beta;
    assert_int_equal(estimate_nn_hyper(em, 0, &gamma, &alpha, &beta), 0);
    printf("  NN clean sine: RMS error %.4f over %d points, gamma %.1f of %d samples\n", sqrt(s / c), c, gamma, N);
    assert_true(sqrt(s / c) < 0.02);
    estimate_free(em);
}

static double gauss(uint64_t *s)
{
    /* Box-Muller from a 64-bit LCG */
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    double u1 = ((*s >> 11) + 0.5) / 9007199254740992.0;
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    double u2 = ((*s >> 11) + 0.5) / 9007199254740992.0;
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/* Noisy samples (sigma = 0.1): evidence-based regularisation does not chase
 * the noise: held-out error against the noisy test samples is close to
 * sigma, against the truth well below it, and the training residual is not
 * far below sigma. */
static void test_nn_noisy_1d(void **state)
{
    (void)state;
    enum { N = 60, Q = 400 };
    const double sigma = 0.1;
    double x[N], y[N];
    uint64_t s = 12345;
    for (int i = 0; i < N; i++) {
        x[i] = 2.0 * i / (N - 1.0) - 1.0;
        y[i] = tanh(2 * x[i]) + 0.4 * x[i] * x[i] + sigma * gauss(&s);
    }
    estimate_options o;
    estimate_options_default(&o);
    estimate_model *em = estimate_fit(ESTIMATE_NEURAL, x, y, N, 1, 1, &o, NULL, 0);
    assert_non_null(em);
    double train = 0, test_noisy = 0, test_true = 0;
    for (int i = 0; i < N; i++) {
        double e;
        estimate_eval(em, &x[i], &e, NULL, NULL, 0);
        train += (e - y[i]) * (e - y[i]) / N;
    }
    for (int i = 0; i < Q; i++) {
        double q = -0.995 + 1.99 * halton(i + 1, 3), e;
        estimate_eval(em, &q, &e, NULL, NULL, 0);
        double f = tanh(2 * q) + 0.4 * q * q, yn = f + sigma * gauss(&s);
        test_noisy += (e - yn) * (e - yn) / Q;
        test_true += (e - f) * (e - f) / Q;
    }
    double gamma, alpha, beta;
    estimate_nn_hyper(em, 0, &gamma, &alpha, &beta);
    printf("  NN noisy (sigma %.2f): train RMS %.4f, test RMS vs noisy %.4f, vs truth %.4f, gamma %.1f of %d\n", sigma,
           sqrt(train), sqrt(test_noisy), sqrt(test_true), gamma, N);
    assert_true(sqrt(train) > 0.75 * sigma);
    assert_true(sqrt(test_noisy) < 1.25 * sigma);
    assert_true(sqrt(test_true) < 0.5 * sigma);
    assert_true(gamma < 0.5 * N);
    estimate_free(em);
}

/* Deterministic: the same seed gives the same network. */
static void test_nn_deterministic(void **state)
{
    (void)state;
    double x[8], y[8], a, b;
    for (int i = 0; i < 8; i++) x[i] = i * 0.37, y[i] = sin(x[i]);
    estimate_model *m1 = estimate_fit(ESTIMATE_NEURAL, x, y, 8, 1, 1, NULL, NULL, 0);
    estimate_model *m2 = estimate_fit(ESTIMATE_NEURAL, x, y, 8, 1, 1, NULL, NULL, 0);
    double q = 1.111;
    estimate_eval(m1, &q, &a, NULL, NULL, 0);
    estimate_eval(m2, &q, &b, NULL, NULL, 0);
    assert_true(a == b);
    estimate_free(m1);
    estimate_free(m2);
}

/* Outside the hull: TREND continues, HOLD takes the boundary value (the ray
 * from the centroid), AUTO keeps an affine output's trend (its left-out
 * vertices are reproduced exactly) and holds a step-like one (a sigmoid:
 * continuing its steep middle overshoots both ends). */
static void test_extrapolation_modes(void **state)
{
    (void)state;
    char err[256];
    /* 1-D, 4 points: output 0 affine, output 1 a sigmoid */
    double x[4], y[8];
    for (int i = 0; i < 4; i++) {
        x[i] = i;
        y[2 * i] = 2 - 0.5 * i;
        y[2 * i + 1] = tanh(3 * (i - 1.5));
    }
    const double xq = 4.0, sig_true = tanh(3 * 2.5);
    for (int m = ESTIMATE_LINEAR; m <= ESTIMATE_RBF; m++) {
        estimate_options o;
        estimate_options_default(&o);
        double yt[2], yh[2], ya[2];
        int ex;
        o.extrap = ESTIMATE_EXTRAP_TREND;
        estimate_model *t = estimate_fit((estimate_method)m, x, y, 4, 1, 2, &o, err, sizeof err);
        o.extrap = ESTIMATE_EXTRAP_HOLD;
        estimate_model *h = estimate_fit((estimate_method)m, x, y, 4, 1, 2, &o, err, sizeof err);
        o.extrap = ESTIMATE_EXTRAP_AUTO;
        estimate_model *a = estimate_fit((estimate_method)m, x, y, 4, 1, 2, &o, err, sizeof err);
        assert_non_null(t), assert_non_null(h), assert_non_null(a);
        assert_int_equal(estimate_eval(t, &xq, yt, &ex, err, sizeof err), 0);
        assert_int_equal(ex, 1);
        assert_int_equal(estimate_eval(h, &xq, yh, &ex, err, sizeof err), 0);
        assert_int_equal(estimate_eval(a, &xq, ya, &ex, err, sizeof err), 0);
        double et, eh;
        int nv = estimate_extrap_errors(a, 1, &et, &eh);
        printf("  %s: affine trend %.4f hold %.4f auto %.4f (true %.4f); sigmoid trend %.4f hold %.4f auto %.4f "
               "(true %.4f); vertices %d, sigmoid rms trend %.3f hold %.3f\n",
               estimate_method_name((estimate_method)m), yt[0], yh[0], ya[0], 2 - 0.5 * xq, yt[1], yh[1], ya[1],
               sig_true, nv, et, eh);
        assert_true(fabs(yt[0] - (2 - 0.5 * xq)) < 1e-6); /* trend: affine carried on */
        assert_true(fabs(yh[0] - (2 - 0.5 * 3)) < 1e-9);  /* hold: the end of the interval */
        assert_true(fabs(yh[1] - y[7]) < 1e-9);
        assert_int_equal(nv, 2); /* the two ends of the line */
        assert_int_equal(estimate_extrap_hold(a, 0), 0);
        assert_int_equal(estimate_extrap_hold(a, 1), 1);
        assert_true(fabs(ya[0] - yt[0]) < 1e-12 && fabs(ya[1] - yh[1]) < 1e-12);
        assert_true(eh < 0.2 * et); /* why: the vertices' errors */
        assert_true(fabs(ya[1] - sig_true) < 0.05 && fabs(ya[1] - sig_true) < fabs(yt[1] - sig_true));
        /* inside the hull the modes agree */
        const double xi = 1.7;
        assert_int_equal(estimate_eval(t, &xi, yt, &ex, err, sizeof err), 0);
        assert_int_equal(ex, 0);
        assert_int_equal(estimate_eval(a, &xi, ya, &ex, err, sizeof err), 0);
        assert_true(fabs(yt[0] - ya[0]) < 1e-15 && fabs(yt[1] - ya[1]) < 1e-15);
        estimate_free(t), estimate_free(h), estimate_free(a);
    }
    /* two points: nothing to test a trend on, AUTO holds */
    {
        double x2[2] = {0, 1}, y2[2] = {0, 1}, q = 2, v;
        estimate_options o;
        estimate_options_default(&o);
        o.extrap = ESTIMATE_EXTRAP_AUTO;
        estimate_model *a = estimate_fit(ESTIMATE_LINEAR, x2, y2, 2, 1, 1, &o, err, sizeof err);
        assert_non_null(a);
        assert_int_equal(estimate_extrap_errors(a, 0, NULL, NULL), 0);
        assert_int_equal(estimate_extrap_hold(a, 0), 1);
        assert_int_equal(estimate_eval(a, &q, &v, NULL, err, sizeof err), 0);
        assert_true(fabs(v - 1) < 1e-12);
        estimate_free(a);
    }
    /* 2-D, the unit square's corners and centre, f = 2 x + 3 y: HOLD at
     * (0.5, 3) is f at (0.5, 1) where the ray from the centroid leaves the
     * square, and at (2, 2) f at the corner (1, 1); AUTO keeps the trend */
    {
        double xs[10] = {0, 0, 1, 0, 0, 1, 1, 1, 0.5, 0.5}, ys[5];
        for (int i = 0; i < 5; i++) ys[i] = 2 * xs[2 * i] + 3 * xs[2 * i + 1];
        estimate_options o;
        estimate_options_default(&o);
        o.extrap = ESTIMATE_EXTRAP_HOLD;
        estimate_model *h = estimate_fit(ESTIMATE_LINEAR, xs, ys, 5, 2, 1, &o, err, sizeof err);
        o.extrap = ESTIMATE_EXTRAP_AUTO;
        estimate_model *a = estimate_fit(ESTIMATE_LINEAR, xs, ys, 5, 2, 1, &o, err, sizeof err);
        assert_non_null(h), assert_non_null(a);
        double q1[2] = {0.5, 3}, q2[2] = {2, 2}, v;
        int ex;
        assert_int_equal(estimate_eval(h, q1, &v, &ex, err, sizeof err), 0);
        assert_int_equal(ex, 1);
        assert_true(fabs(v - (1 + 3)) < 1e-7); /* the hull test's tolerance, ESTIMATE_HULL_TOL */
        assert_int_equal(estimate_eval(h, q2, &v, &ex, err, sizeof err), 0);
        assert_true(fabs(v - 5) < 1e-7);
        assert_int_equal(estimate_extrap_errors(a, 0, NULL, NULL), 4); /* the corners, not the centre */
        assert_int_equal(estimate_extrap_hold(a, 0), 0);
        assert_int_equal(estimate_eval(a, q2, &v, &ex, err, sizeof err), 0);
        assert_true(fabs(v - 10) < 1e-9);
        estimate_free(h), estimate_free(a);
    }
}

/* The fit/evaluate split (issue 17): a fit rebuilt on the same points with
 * the first fit's shape factor and extrapolation choice (opt.rbf_eps,
 * opt.hold) and no LOO evaluates bit for bit as the first, inside and
 * outside the hull, for every method, without AUTO's vertex refits (no
 * vertex errors reported). The sigmoid output is the one AUTO holds, so a
 * rebuild that ignored hold would differ outside. */
static void test_rebuilt_fit_is_the_same(void **state)
{
    (void)state;
    char err[256];
    double x[4], y[8]; /* test_extrapolation_modes' points: linear and rbf hold output 1 only */
    for (int i = 0; i < 4; i++) {
        x[i] = i;
        y[2 * i] = 2 - 0.5 * i;
        y[2 * i + 1] = tanh(3 * (i - 1.5));
    }
    for (int m = ESTIMATE_NEAREST; m < ESTIMATE_NMETHODS; m++) {
        estimate_options o;
        estimate_options_default(&o);
        o.extrap = ESTIMATE_EXTRAP_AUTO;
        o.loo = 1;
        o.nn_epochs = 60;
        estimate_model *a = estimate_fit((estimate_method)m, x, y, 4, 1, 2, &o, err, sizeof err);
        assert_non_null(a);
        unsigned char hold[2] = {(unsigned char)estimate_extrap_hold(a, 0), (unsigned char)estimate_extrap_hold(a, 1)};
        estimate_options r = o;
        r.loo = 0;
        r.rbf_eps = estimate_rbf_shape(a);
        r.hold = hold;
        estimate_model *b = estimate_fit((estimate_method)m, x, y, 4, 1, 2, &r, err, sizeof err);
        assert_non_null(b);
        assert_null(estimate_loo(b));
        assert_int_equal(estimate_extrap_errors(b, 1, NULL, NULL), 0);
        for (int k = 0; k < 2; k++) assert_int_equal(estimate_extrap_hold(b, k), hold[k]);
        if (m == ESTIMATE_LINEAR || m == ESTIMATE_RBF) assert_true(hold[0] == 0 && hold[1] == 1);
        for (double q = -3; q <= 6; q += 0.23) {
            double ya[2], yb[2];
            int ea, eb;
            assert_int_equal(estimate_eval(a, &q, ya, &ea, err, sizeof err), 0);
            assert_int_equal(estimate_eval(b, &q, yb, &eb, err, sizeof err), 0);
            assert_int_equal(ea, eb);
            assert_memory_equal(ya, yb, sizeof ya);
        }
        estimate_free(a), estimate_free(b);
    }
}

int main(void)
{
    gsl_set_error_handler_off();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_at_sites),       cmocka_unit_test(test_affine_4d),
        cmocka_unit_test(test_line_sweep),           cmocka_unit_test(test_hull_flag),
        cmocka_unit_test(test_recover_smooth_4d),    cmocka_unit_test(test_rippa_loo),
        cmocka_unit_test(test_small_and_degenerate), cmocka_unit_test(test_nn_smooth_1d),
        cmocka_unit_test(test_nn_noisy_1d),          cmocka_unit_test(test_nn_deterministic),
        cmocka_unit_test(test_extrapolation_modes),  cmocka_unit_test(test_rebuilt_fit_is_the_same),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
