/* test_filter.c — the harmonic band filter of a periodic record
 * (engine/signal/filter.h): sinusoids below the cut-off are kept exactly,
 * those above and the mean removed, the filter is linear, and odd lengths,
 * in-place use and bad arguments behave. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/engine.h"
#include "engine/signal/filter.h"

/* a cos(2 pi k i / n) + b sin(2 pi k i / n) added to x[n] */
static void add_tone(double *x, int n, int k, double a, double b)
{
    for (int i = 0; i < n; i++) {
        double t = 2 * M_PI * (double)k * i / n;
        x[i] += a * cos(t) + b * sin(t);
    }
}

static double max_diff(const double *x, const double *y, int n)
{
    double m = 0;
    for (int i = 0; i < n; i++) m = fmax(m, fabs(x[i] - y[i]));
    return m;
}

/* Harmonics 1, 3, 10 (at the cut-off) stay, 0 (the mean), 11, 30 and 64
 * (Nyquist) go. */
static void test_lowpass_keeps_and_removes(void **state)
{
    (void)state;
    enum { N = 128 };
    double x[N] = {0}, want[N] = {0}, out[N];
    add_tone(want, N, 1, 1.5, -0.5);
    add_tone(want, N, 3, 0.25, 2.0);
    add_tone(want, N, 10, -0.7, 0.3);
    memcpy(x, want, sizeof x);
    for (int i = 0; i < N; i++) x[i] += 3.0; /* the mean */
    add_tone(x, N, 11, 0.9, 0.9);
    add_tone(x, N, 30, -2.0, 1.0);
    add_tone(x, N, 64, 1.0, 0.0);
    filter_workspace *f = filter_alloc(N);
    assert_non_null(f);
    assert_int_equal(filter_samples(f), N);
    assert_int_equal(filter_lowpass(f, x, out, 10), ENGINE_OK);
    assert_true(max_diff(out, want, N) < 1e-12);
    /* with the mean kept (harmonics 0..10) */
    assert_int_equal(filter_harmonics(f, x, out, 0, 10), ENGINE_OK);
    for (int i = 0; i < N; i++) assert_true(fabs(out[i] - want[i] - 3.0) < 1e-12);
    /* a band: harmonics 11..30 only */
    double band[N] = {0};
    add_tone(band, N, 11, 0.9, 0.9);
    add_tone(band, N, 30, -2.0, 1.0);
    assert_int_equal(filter_harmonics(f, x, out, 11, 30), ENGINE_OK);
    assert_true(max_diff(out, band, N) < 1e-12);
    /* Nyquist alone */
    assert_int_equal(filter_harmonics(f, x, out, 64, 64), ENGINE_OK);
    for (int i = 0; i < N; i++) assert_true(fabs(out[i] - (i % 2 ? -1.0 : 1.0)) < 1e-12);
    filter_free(f);
}

/* L(a x + b y) = a L(x) + b L(y) for arbitrary records; in place equals out
 * of place; an odd length works. */
static void test_linear_inplace_odd(void **state)
{
    (void)state;
    enum { N = 45 };
    double x[N], y[N], z[N], lx[N], ly[N], lz[N];
    uint64_t s = 12345;
    for (int i = 0; i < N; i++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        x[i] = (double)(s >> 11) * 0x1.0p-53 - 0.5;
        y[i] = sin(0.37 * i * i) + (i == 7 ? 4.0 : 0.0); /* a spike: every harmonic */
    }
    filter_workspace *f = filter_alloc(N);
    assert_non_null(f);
    for (int i = 0; i < N; i++) z[i] = 2.5 * x[i] - 1.25 * y[i];
    filter_lowpass(f, x, lx, 7);
    filter_lowpass(f, y, ly, 7);
    filter_lowpass(f, z, lz, 7);
    for (int i = 0; i < N; i++) assert_true(fabs(lz[i] - (2.5 * lx[i] - 1.25 * ly[i])) < 1e-12);
    /* projection: filtering twice changes nothing */
    double twice[N];
    filter_lowpass(f, lx, twice, 7);
    assert_true(max_diff(twice, lx, N) < 1e-12);
    /* in place */
    memcpy(twice, x, sizeof x);
    filter_lowpass(f, twice, twice, 7);
    assert_true(max_diff(twice, lx, N) < 1e-15);
    /* an odd record's top harmonic (22) is kept whole */
    double t[N] = {0}, o[N];
    add_tone(t, N, 22, 0.4, -1.1);
    filter_harmonics(f, t, o, 22, 22);
    assert_true(max_diff(o, t, N) < 1e-12);
    filter_free(f);
}

static void test_edges(void **state)
{
    (void)state;
    assert_null(filter_alloc(1));
    assert_null(filter_alloc(0));
    filter_workspace *f = filter_alloc(16);
    assert_non_null(f);
    double x[16], out[16];
    for (int i = 0; i < 16; i++) x[i] = i, out[i] = 99;
    assert_int_equal(filter_lowpass(f, x, out, 0), ENGINE_OK); /* nothing kept */
    for (int i = 0; i < 16; i++) assert_true(out[i] == 0.0);
    assert_int_equal(filter_lowpass(f, NULL, out, 3), ENGINE_EINVAL);
    assert_int_equal(filter_lowpass(NULL, x, out, 3), ENGINE_EINVAL);
    /* hi beyond Nyquist is clamped: everything but the mean */
    assert_int_equal(filter_lowpass(f, x, out, 1000), ENGINE_OK);
    for (int i = 0; i < 16; i++) assert_true(fabs(out[i] - (x[i] - 7.5)) < 1e-12);
    filter_free(f);
    filter_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lowpass_keeps_and_removes),
        cmocka_unit_test(test_linear_inplace_odd),
        cmocka_unit_test(test_edges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
