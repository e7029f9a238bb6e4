/* test_resample.c — band-limited resampling of one period
 * (engine/signal/resample.h) against the analytic signal. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/engine.h"
#include "engine/signal/resample.h"

/* s(t) = a0 + sum_k a_k cos(2 pi k t) + b_k sin(2 pi k t), t in [0, 1). */
typedef struct {
    int K;
    double a[64], b[64];
} trig;

static double trig_at(const trig *s, double t)
{
    double v = s->a[0];
    for (int k = 1; k <= s->K; k++) v += s->a[k] * cos(2 * M_PI * k * t) + s->b[k] * sin(2 * M_PI * k * t);
    return v;
}

static trig make(int K, unsigned seed)
{
    trig s = {K, {0}, {0}};
    srand(seed);
    for (int k = 0; k <= K; k++) {
        s.a[k] = (double)rand() / RAND_MAX - 0.5;
        s.b[k] = k ? (double)rand() / RAND_MAX - 0.5 : 0;
    }
    return s;
}

static double run(int n, int m, const double *x, double *y)
{
    char err[128];
    int st = 1;
    resample_workspace *w = resample_alloc(n, m, &st, err, sizeof err);
    if (!w) fail_msg("%s", err);
    assert_int_equal(st, ENGINE_OK);
    assert_int_equal(resample_in_length(w), n);
    assert_int_equal(resample_out_length(w), m);
    assert_int_equal(resample_run(w, x, y), ENGINE_OK);
    resample_free(w);
    return 0;
}

/* A signal with harmonics up to K < min(n, m)/2 - 1 sampled at n points
 * gives the analytic values at the m new points, up- or down-sampling,
 * even and odd lengths. */
static void analytic_points(void **state)
{
    (void)state;
    const int cases[][3] = {{64, 100, 20}, {128, 48, 20}, {63, 90, 25}, {100, 37, 16}, {512, 1536, 60}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int n = cases[c][0], m = cases[c][1], K = cases[c][2];
        trig s = make(K, 7u + (unsigned)c);
        double *x = malloc(sizeof(double) * (size_t)n), *y = malloc(sizeof(double) * (size_t)m);
        assert_non_null(x);
        assert_non_null(y);
        for (int i = 0; i < n; i++) x[i] = trig_at(&s, (double)i / n);
        run(n, m, x, y);
        double worst = 0;
        for (int j = 0; j < m; j++) worst = fmax(worst, fabs(y[j] - trig_at(&s, (double)j / m)));
        if (!(worst < 1e-12)) fail_msg("%d -> %d, K %d: max error %g", n, m, K, worst);
        free(x);
        free(y);
    }
}

/* n -> m -> n with m > n is the identity for any x whose harmonics lie in
 * the band kept, 0 .. n/2 - 1 (resample.h). */
static void round_trip(void **state)
{
    (void)state;
    const int cases[][2] = {{64, 64 + 2}, {64, 96}, {128, 1000}, {50, 51}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int n = cases[c][0], m = cases[c][1];
        trig s = make(n / 2 - 1, 99u + (unsigned)c); /* every harmonic the band keeps */
        double x[128], y[1000], z[128];
        for (int i = 0; i < n; i++) x[i] = trig_at(&s, (double)i / n);
        run(n, m, x, y);
        run(m, n, y, z);
        for (int i = 0; i < n; i++)
            if (!(fabs(z[i] - x[i]) < 1e-12)) fail_msg("%d -> %d -> %d: sample %d off by %g", n, m, n, i, z[i] - x[i]);
    }
}

/* The band: harmonics 0 .. min(n, m)/2 - 1. The Nyquist line of an even
 * length, (-1)^i, is dropped; for an odd length the last harmonic
 * (n - 1)/2 too; a harmonic above the smaller length's band vanishes
 * (no aliasing); a constant stays. */
static void band_edges(void **state)
{
    (void)state;
    double x[128], y[256];
    for (int i = 0; i < 64; i++) x[i] = (i % 2 ? -1.0 : 1.0) + 0.25;
    run(64, 256, x, y);
    for (int j = 0; j < 256; j++) assert_true(fabs(y[j] - 0.25) < 1e-13);
    for (int i = 0; i < 63; i++) x[i] = cos(2 * M_PI * 31 * i / 63.0);
    run(63, 128, x, y);
    for (int j = 0; j < 128; j++) assert_true(fabs(y[j]) < 1e-13);
    for (int i = 0; i < 128; i++) x[i] = sin(2 * M_PI * 40 * i / 128.0) + cos(2 * M_PI * 5 * i / 128.0);
    run(128, 64, x, y); /* harmonic 40 is beyond 64/2 - 1 = 31: gone; harmonic 5 stays */
    for (int j = 0; j < 64; j++) assert_true(fabs(y[j] - cos(2 * M_PI * 5 * j / 64.0)) < 1e-13);
    x[0] = 3.0;
    run(1, 8, x, y); /* one sample: no harmonic is kept (min/2 - 1 < 0) */
    for (int j = 0; j < 8; j++) assert_true(y[j] == 0.0);
}

/* Any x (not band-limited: noise) gives the definition of resample.h
 * evaluated term by term, a_k and b_k from the DFT sums of x. */
static void definition(void **state)
{
    (void)state;
    const int cases[][2] = {{40, 64}, {64, 40}, {33, 70}, {70, 33}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int n = cases[c][0], m = cases[c][1], h = (n < m ? n : m) / 2 - 1;
        double x[70], y[70];
        srand(5u + (unsigned)c);
        for (int i = 0; i < n; i++) x[i] = (double)rand() / RAND_MAX - 0.5;
        run(n, m, x, y);
        for (int j = 0; j < m; j++) {
            long double v = 0;
            for (int k = 0; k <= h; k++) {
                long double a = 0, b = 0;
                for (int i = 0; i < n; i++) {
                    a += x[i] * cosl(2 * M_PI * (long double)((long)k * i % n) / n);
                    b += x[i] * sinl(2 * M_PI * (long double)((long)k * i % n) / n);
                }
                a *= (k ? 2.0L : 1.0L) / n;
                b *= 2.0L / n;
                v += a * cosl(2 * M_PI * (long double)((long)k * j % m) / m) +
                     b * sinl(2 * M_PI * (long double)((long)k * j % m) / m);
            }
            if (!(fabsl(y[j] - v) < 1e-13)) fail_msg("%d -> %d: sample %d off by %Lg", n, m, j, y[j] - v);
        }
    }
}

/* The same workspace gives the same answer every call (the c2r transform
 * destroys its input: nothing may leak from one call into the next). */
static void reuse(void **state)
{
    (void)state;
    char err[128];
    resample_workspace *w = resample_alloc(32, 80, NULL, err, sizeof err);
    assert_non_null(w);
    double x[32], y1[80], y2[80];
    for (int i = 0; i < 32; i++) x[i] = sin(2 * M_PI * 3 * i / 32.0) + 0.1 * i;
    resample_run(w, x, y1);
    double junk[32];
    for (int i = 0; i < 32; i++) junk[i] = 1e6 * cos(i);
    resample_run(w, junk, y2);
    resample_run(w, x, y2);
    assert_memory_equal(y1, y2, sizeof y1);
    assert_int_equal(resample_run(w, NULL, y1), ENGINE_EINVAL);
    resample_free(w);
    int st = 0;
    assert_null(resample_alloc(0, 8, &st, err, sizeof err));
    assert_int_equal(st, ENGINE_EINVAL);
    assert_null(resample_alloc(8, RESAMPLE_MAX_SAMPLES + 1, &st, err, sizeof err));
    assert_int_equal(st, ENGINE_EINVAL);
    resample_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(analytic_points), cmocka_unit_test(round_trip), cmocka_unit_test(band_edges),
        cmocka_unit_test(definition),      cmocka_unit_test(reuse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
