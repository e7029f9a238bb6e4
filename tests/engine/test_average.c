/* test_average.c — ensemble averaging, re-phasing, main/tail separation and
 * quality, on virtual-observer signals with a known emitted waveform. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fft_real.h>

#include "engine/flight/average.h"
#include "engine/flight/ricker.h"
#include "tests/engine/flyover_sim.h"

static void test_moving_std(void **state)
{
    (void)state;
    double x[9] = {80.1, 81.3, 79.7, 80.9, 85.0, 80.2, 80.8, 79.9, 80.4}, s[9];
    average_moving_std(x, 9, 2, s);
    /* brute force of eq. 4.5 at k = 4 (full window, N = 2) */
    double acc = 0;
    for (int n = 2; n <= 6; n++) {
        double m = 0;
        for (int q = n - 2; q <= n + 2; q++) m += x[q] / 5;
        acc += (x[n] - m) * (x[n] - m);
    }
    assert_true(fabs(s[4] - sqrt(acc / 4)) < 1e-12);
    assert_true(s[4] > s[0]); /* the jump at n = 4 raises the local spread */
    double runs[6] = {80, 90, 82, 92, 78, NAN}, sd[2];
    average_between_runs(runs, 3, 2, sd);
    assert_true(fabs(sd[0] - 2.0) < 1e-12);
    assert_true(fabs(sd[1] - sqrt(2.0)) < 1e-12);
}

/* A pulse shifted by a known fractional lag is found and undone. */
static void test_xcorr_shift(void **state)
{
    (void)state;
    enum { N = 512 };
    double a[N], b[N], w[3 * N];
    const double lag = 7.37;
    for (int j = 0; j < N; j++) {
        a[j] = sim_dgauss((j - 200.0) / N, 0.01) + 0.3 * cos(2 * M_PI * 2 * j / N);
        b[j] = sim_dgauss((j - 200.0 + lag) / N, 0.01) + 0.3 * cos(2 * M_PI * 2 * (j + lag) / N);
    }
    /* b[j] = a[j + lag] -> aligning b to a needs b'[j] = b[j - lag] */
    double got = average_xcorr_lag(a, b, N, 20, w);
    assert_true(fabs(got + lag) < 0.05);
    assert_int_equal(average_circular_shift(b, N, got, w), 0);
    double e = 0;
    for (int j = 0; j < N; j++) e = fmax(e, fabs(b[j] - a[j]));
    assert_true(e < 0.02);
}

typedef struct {
    double *p, *az, *el;
    int n;
    double fs;
} vsig;

/* A virtual-observer signal: the emitted waveform along a path sweeping
 * the hemisphere (elevation 5 -> 85 deg, azimuth 170 -> 20 deg), tail tone,
 * broadband noise (rms noise_pa). */
static vsig make_virtual(const sim_params *s, double T, double noise_pa)
{
    vsig v = {.fs = 10000.0};
    v.n = (int)(T * v.fs);
    v.p = malloc(sizeof(double) * (size_t)v.n);
    v.az = malloc(sizeof(double) * (size_t)v.n);
    v.el = malloc(sizeof(double) * (size_t)v.n);
    uint64_t st = 12345;
    for (int k = 0; k < v.n; k++) {
        double tau = k / v.fs, psi = sim_psi(s, tau);
        v.el[k] = 5 + 80 * tau / T;
        v.az[k] = 170 - 150 * tau / T;
        v.p[k] = sim_main_waveform(s, psi, v.az[k], v.el[k]) + sim_tail_waveform(s, psi) + noise_pa * sim_gauss(&st);
    }
    return v;
}

static void vsig_free(vsig *v)
{
    free(v->p);
    free(v->az);
    free(v->el);
}

static double *starts_from_ricker(const vsig *v, const sim_params *s, int *nst)
{
    ricker_options ro = {.passage_hz = s->blades * s->f_main};
    int maxp = (int)(v->n / v->fs * ro.passage_hz * 1.3), np;
    double *pass = malloc(sizeof(double) * (size_t)maxp), *st = malloc(sizeof(double) * (size_t)maxp);
    char err[128];
    assert_int_equal(ricker_passages(v->p, v->n, 0.0, v->fs, &ro, pass, maxp, &np, err, sizeof err), 0);
    *nst = ricker_revolutions(pass, np, s->blades, 8, st, maxp);
    free(pass);
    return st;
}

/* Emitted waveform over one revolution at a direction. */
static void emitted(const sim_params *s, double az, double el, int N, double *w)
{
    for (int j = 0; j < N; j++) w[j] = sim_main_waveform(s, (double)j / N, az, el);
}

/* The averaged waveform per bin matches the emitted one (correlation >= 0.95,
 * BVISPL within 1 dB); the tail leaks < 5 % of its energy into the main rotor. */
static void test_separation(void **state)
{
    (void)state;
    sim_params s = sim_default();
    const double T = 30.0;
    vsig v = make_virtual(&s, T, 1.0);
    int nst;
    double *st = starts_from_ricker(&v, &s, &nst);
    average_options o = {.tail_ratio = s.tail_ratio, .bin_deg = 10.0};
    average_result r;
    char err[160];
    if (average_run(v.p, v.n, 0.0, v.fs, v.az, v.el, st, nst, &o, &r, err, sizeof err)) fail_msg("%s", err);
    /* the same signal without the tail rotor, same noise: the difference of the
     * main-rotor averages is the tail's leakage */
    sim_params s0 = s;
    s0.tail_amp_pa = 0.0;
    vsig v0 = make_virtual(&s0, T, 1.0);
    average_result r0;
    if (average_run(v0.p, v0.n, 0.0, v0.fs, v0.az, v0.el, st, nst, &o, &r0, err, sizeof err)) fail_msg("%s", err);
    assert_true(r.nbins >= 6);
    assert_int_equal(r.nbins, r0.nbins);
    int N = r.bins[0].samples;
    double *w = malloc(sizeof(double) * (size_t)N), cmin = 1, dmax = 0, leak = 0;
    double tail_power = s.tail_amp_pa * s.tail_amp_pa * (0.5 + 0.08);
    for (int i = 0; i < r.nbins; i++) {
        average_bin *b = &r.bins[i], *b0 = &r0.bins[i];
        emitted(&s, b->azimuth_deg, b->elevation_deg, N, w);
        double c = sim_best_correlation(w, b->main_pa, N);
        double d = sim_bvispl(b->main_pa, N, s.blades) - sim_bvispl(w, N, s.blades);
        double e = 0;
        for (int j = 0; j < N; j++) e += (b->main_pa[j] - b0->main_pa[j]) * (b->main_pa[j] - b0->main_pa[j]) / N;
        printf("   bin %2d az %6.1f el %5.1f revs %3d: corr %.4f dBVISPL %+.3f dB leak %.2f %% noise %.3f Pa msd %.2f "
               "dB\n",
               i, b->azimuth_deg, b->elevation_deg, b->nrevs, c, d, 100 * e / tail_power, b->noise_pa,
               b->moving_std_db);
        cmin = fmin(cmin, c);
        dmax = fmax(dmax, fabs(d));
        leak = fmax(leak, e / tail_power);
        assert_non_null(b->tail_pa);
        assert_true(b->nfreq > 1 && b->residual_psd != NULL);
    }
    printf("   min correlation %.4f, max |dBVISPL| %.3f dB, max tail leakage %.2f %%\n", cmin, dmax, 100 * leak);
    assert_true(cmin >= 0.95);
    assert_true(dmax <= 1.0);
    assert_true(leak < 0.05);
    /* the residual: white noise of 1 Pa rms at 10 kHz -> PSD 2e-4 Pa^2/Hz one-sided */
    average_bin *b = &r.bins[r.nbins / 2];
    double psd = 0;
    int cnt = 0;
    for (int k = b->nfreq / 4; k < b->nfreq * 3 / 4; k++, cnt++) psd += b->residual_psd[k];
    psd /= cnt;
    printf("   residual PSD %.3g Pa^2/Hz (white noise: %.3g)\n", psd, 2.0 / v.fs);
    assert_true(fabs(psd / (2.0 / v.fs) - 1) < 0.2);
    free(w);
    average_result_free(&r);
    average_result_free(&r0);
    vsig_free(&v);
    vsig_free(&v0);
    free(st);
}

/* Fig. 4.11/4.12: a phase error changing from one revolution to the next
 * (the compact-source error of eq. 4.4 for a BVI away from the hub) smears
 * the plain average; re-phasing by cross-correlation keeps the pulses. */
static void test_rephasing(void **state)
{
    (void)state;
    sim_params s = sim_default();
    s.tail_amp_pa = 0;
    const double T = 20.0, fs = 10000.0;
    vsig v = {.fs = fs, .n = (int)(T * fs)};
    v.p = malloc(sizeof(double) * (size_t)v.n);
    v.az = malloc(sizeof(double) * (size_t)v.n);
    v.el = malloc(sizeof(double) * (size_t)v.n);
    uint64_t st = 99, js = 4242;
    double jit[200];
    for (int k = 0; k < 200; k++) jit[k] = 0.004 * sim_gauss(&js); /* revolutions: ~1.4 deg of azimuth rms */
    for (int k = 0; k < v.n; k++) {
        double tau = k / fs, psi = sim_psi(&s, tau);
        v.az[k] = 150.0;
        v.el[k] = 30 + 20 * tau / T;
        v.p[k] = sim_main_waveform(&s, psi + jit[(int)floor(psi) % 200], v.az[k], v.el[k]) + 0.5 * sim_gauss(&st);
    }
    int nst;
    double *starts = starts_from_ricker(&v, &s, &nst);
    average_options o = {.bin_deg = 20.0};
    average_result r1, r0;
    char err[160];
    assert_int_equal(average_run(v.p, v.n, 0, fs, v.az, v.el, starts, nst, &o, &r1, err, sizeof err), 0);
    o.no_rephase = 1;
    assert_int_equal(average_run(v.p, v.n, 0, fs, v.az, v.el, starts, nst, &o, &r0, err, sizeof err), 0);
    assert_int_equal(r1.nbins, 1);
    int N = r1.bins[0].samples;
    double *w = malloc(sizeof(double) * (size_t)N);
    emitted(&s, r1.bins[0].azimuth_deg, r1.bins[0].elevation_deg, N, w);
    double d1 = sim_bvispl(r1.bins[0].main_pa, N, s.blades) - sim_bvispl(w, N, s.blades);
    double d0 = sim_bvispl(r0.bins[0].main_pa, N, s.blades) - sim_bvispl(w, N, s.blades);
    double c1 = sim_best_correlation(w, r1.bins[0].main_pa, N), c0 = sim_best_correlation(w, r0.bins[0].main_pa, N);
    printf(
        "   %d revolutions with phase jitter: re-phased corr %.4f dBVISPL %+.2f dB; plain corr %.4f dBVISPL %+.2f dB\n",
        r1.bins[0].nrevs, c1, d1, c0, d0);
    assert_true(fabs(d1) < 1.0 && c1 > 0.95);
    assert_true(d0 < d1 - 1.0);
    free(w);
    free(starts);
    average_result_free(&r1);
    average_result_free(&r0);
    vsig_free(&v);
}

static void test_errors(void **state)
{
    (void)state;
    double p[64] = {0}, st[3] = {0, 1, 2};
    average_result r;
    char err[160] = "";
    average_options o = {.samples = 1000};
    assert_int_equal(average_run(p, 64, 0, 100, p, p, st, 3, &o, &r, err, sizeof err), -1);
    assert_non_null(strstr(err, "power of two"));
    o.samples = 0;
    assert_int_equal(average_run(p, 64, 0, 100, p, p, st, 3, &o, &r, err, sizeof err), -1);
    assert_non_null(strstr(err, "revolutions"));
    average_result_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_moving_std), cmocka_unit_test(test_xcorr_shift), cmocka_unit_test(test_separation),
        cmocka_unit_test(test_rephasing),  cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
