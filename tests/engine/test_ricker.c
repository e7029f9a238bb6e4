/* test_ricker.c — Ricker wavelet transform and rotor periods from the signal. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/flight/ricker.h"
#include "tests/engine/flyover_sim.h"

/* Eq. 4.3 integrates to zero and has unit-free shape: xi(0) = 1/(sigma^3 sqrt(2 pi)),
 * zeros at |x| = sigma; the FFT transform equals the direct convolution of eq. 4.2. */
static void test_transform_vs_direct(void **state)
{
    (void)state;
    const double sigma = 1.0, fs = 2000.0;
    assert_true(fabs(ricker_wavelet(0, sigma) - 1 / sqrt(2 * M_PI)) < 1e-15);
    assert_true(fabs(ricker_wavelet(1.0, 1.0)) < 1e-15);
    double integral = 0;
    for (double x = -12; x <= 12; x += 1e-3) integral += ricker_wavelet(x, 1.3) * 1e-3;
    assert_true(fabs(integral) < 1e-9);
    enum { N = 3000 };
    double u[N], U[N];
    for (int k = 0; k < N; k++)
        u[k] = sin(2 * M_PI * 11.3 * k / fs) + 0.4 * sin(2 * M_PI * 31.0 * k / fs + 1) + (k == 1500 ? 30.0 : 0.0);
    double a = ricker_scale(13.06, sigma);
    char err[128];
    assert_int_equal(ricker_transform(u, N, fs, a, sigma, U, err, sizeof err), 0);
    double emax = 0, umax = 0;
    for (int k = 800; k < 2200; k += 37) { /* direct eq. 4.2 */
        double s = 0;
        for (int j = 0; j < N; j++) s += u[j] / sqrt(a) * ricker_wavelet((k - j) / fs / a, sigma) / fs;
        emax = fmax(emax, fabs(s - U[k]));
        umax = fmax(umax, fabs(s));
    }
    printf("   FFT transform vs direct eq. 4.2: max error %.3g (of %.3g)\n", emax, umax);
    assert_true(emax < 1e-6 * umax);
}

/* The analysed frequency of scale a is sqrt(2)/(2 pi sigma a): a tone there
 * gives the largest response over neighbouring scales. */
static void test_scale_peak(void **state)
{
    (void)state;
    enum { N = 8192 };
    const double fs = 4000.0, f = 13.06;
    double *u = malloc(sizeof(double) * N), *U = malloc(sizeof(double) * N);
    for (int k = 0; k < N; k++) u[k] = cos(2 * M_PI * f * k / fs);
    double best = 0, fbest = 0;
    char err[128];
    for (double fa = 0.8 * f; fa <= 1.2 * f; fa += 0.01 * f) {
        assert_int_equal(ricker_transform(u, N, fs, ricker_scale(fa, 1.0), 1.0, U, err, sizeof err), 0);
        double m = 0;
        for (int k = N / 4; k < 3 * N / 4; k++) m = fmax(m, fabs(U[k]));
        m /= sqrt(ricker_scale(fa, 1.0)); /* remove the a^1/2 of eq. 4.2 */
        if (m > best) {
            best = m;
            fbest = fa;
        }
    }
    assert_true(fabs(fbest / f - 1) < 0.011);
    free(u);
    free(U);
}

/* Periods of a virtual-observer signal (main rotor wandering +-1 %, tail
 * rotor, broadband noise, directivity sweeping) within 0.1 % of the truth. */
static void test_periods(void **state)
{
    (void)state;
    sim_params s = sim_default();
    const double fs = 10000.0, T = 24.0;
    int n = (int)(T * fs);
    double *u = malloc(sizeof(double) * (size_t)n);
    uint64_t st = 77;
    for (int k = 0; k < n; k++) {
        double tau = k / fs, psi = sim_psi(&s, tau);
        double el = 5 + 80 * tau / T, az = 180 - 170 * tau / T;
        u[k] = sim_main_waveform(&s, psi, az, el) + sim_tail_waveform(&s, psi) + 1.0 * sim_gauss(&st);
    }
    ricker_options o = {.passage_hz = s.blades * s.f_main};
    int maxp = (int)(T * o.passage_hz * 1.2), np = 0;
    double *pass = malloc(sizeof(double) * (size_t)maxp), *starts = malloc(sizeof(double) * (size_t)maxp);
    char err[128];
    assert_int_equal(ricker_passages(u, n, 0.0, fs, &o, pass, maxp, &np, err, sizeof err), 0);
    int nr = ricker_revolutions(pass, np, s.blades, 8, starts, maxp);
    double emax = 0, erms = 0;
    int cnt = 0;
    /* the first and last revolution rest on a one-sided fit; the processing
     * drops them (average.h) and so does this check */
    for (int k = 1; k + 2 < nr; k++) {
        double tp = sim_true_period(&s, starts[k]), e = (starts[k + 1] - starts[k]) / tp - 1;
        emax = fmax(emax, fabs(e));
        erms += e * e;
        cnt++;
    }
    erms = sqrt(erms / cnt);
    double expect = 0; /* revolutions in the record */
    expect = sim_psi(&s, T) - sim_psi(&s, 0);
    printf("   %d passages, %d revolutions (true %.1f); period error (inner) max %.4f %%, rms %.4f %%\n", np, nr - 1,
           expect, 100 * emax, 100 * erms);
    assert_true(nr - 1 >= (int)expect - 2);
    assert_true(emax < 1e-3);
    free(u);
    free(pass);
    free(starts);
}

static void test_errors(void **state)
{
    (void)state;
    double u[64] = {0}, t[8];
    int np;
    char err[128] = "";
    ricker_options o = {.passage_hz = 0};
    assert_int_equal(ricker_passages(u, 64, 0, 1000, &o, t, 8, &np, err, sizeof err), -1);
    o.passage_hz = 13;
    assert_int_equal(ricker_passages(u, 64, 0, 1000, &o, t, 8, &np, err, sizeof err), -1);
    assert_non_null(strstr(err, "shorter"));
    assert_int_equal(ricker_transform(u, 64, 1000, -1, 1, u, err, sizeof err), -1);
    assert_int_equal(ricker_revolutions(t, 0, 2, 4, t, 8), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_transform_vs_direct),
        cmocka_unit_test(test_scale_peak),
        cmocka_unit_test(test_periods),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
