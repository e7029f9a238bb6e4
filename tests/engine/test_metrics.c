/*
 * test_metrics.c — levels of known signals.
 * A pure tone of amplitude A at a blade-passage harmonic in 6..40 gives
 * BVISPL = OASPL = 20 log10(A / sqrt2 / 20e-6); at harmonic 3, LFSPL; IEC
 * 61672 A-weighting is ~0 dB at 1 kHz and -19.1 dB at 100 Hz; harmonic
 * amplitudes and phases; the mean is removed.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>

#include "engine/engine.h"
#include "engine/signal/metrics.h"

#define N 1024

static void tone(double *p, int h, double a, double phase, double mean)
{
    for (int k = 0; k < N; k++) p[k] = mean + a * cos(2 * M_PI * h * k / N + phase);
}

static void bvi_tone(void **state)
{
    (void)state;
    double p[N];
    const double A = 3.7, expect = 20 * log10(A / sqrt(2) / 20e-6);
    tone(p, 10, A, 0.4, 2.5);
    engine_metrics m;
    assert_int_equal(engine_metrics_compute(p, N, 0.0451, &m), 0); /* one blade: harmonic 10 = BP 10 */
    printf("   tone A = %.1f Pa at harmonic 10: OASPL %.6f BVISPL %.6f expected %.6f LFSPL %.1f\n", A, m.oaspl_db,
           m.bvispl_db, expect, m.lfspl_db);
    assert_true(fabs(m.oaspl_db - expect) < 1e-9);
    assert_true(fabs(m.bvispl_db - expect) < 1e-9);
    assert_true(m.lfspl_db < expect - 100);
    assert_true(fabs(m.peak_to_peak_pa - 2 * A) < 1e-9 * A + 2 * A * (1 - cos(M_PI * 10 / N)));
    /* two blades: rotor harmonic 20 is blade-passage harmonic 10 */
    tone(p, 20, A, 1.0, 0.0);
    assert_int_equal(engine_metrics_compute_blades(p, N, 0.0451, 2, &m), 0);
    assert_true(fabs(m.bvispl_db - expect) < 1e-9);
    /* rotor harmonic 13 of a two-bladed rotor is no blade-passage harmonic */
    tone(p, 13, A, 1.0, 0.0);
    assert_int_equal(engine_metrics_compute_blades(p, N, 0.0451, 2, &m), 0);
    assert_true(m.bvispl_db < expect - 100 && fabs(m.oaspl_db - expect) < 1e-9);
}

static void lf_tone(void **state)
{
    (void)state;
    double p[N];
    const double A = 0.42, expect = 20 * log10(A / sqrt(2) / 20e-6);
    tone(p, 3, A, -0.3, 0.0);
    engine_metrics m;
    assert_int_equal(engine_metrics_compute(p, N, 0.05, &m), 0);
    printf("   tone at harmonic 3: LFSPL %.6f expected %.6f\n", m.lfspl_db, expect);
    assert_true(fabs(m.lfspl_db - expect) < 1e-9);
    assert_true(fabs(m.oaspl_db - expect) < 1e-9);
    assert_true(m.bvispl_db < expect - 100);
}

static void a_weighting(void **state)
{
    (void)state;
    double a1k = metrics_a_weighting_db(1000.0), a100 = metrics_a_weighting_db(100.0);
    printf("   A-weighting: %.3f dB at 1 kHz, %.3f dB at 100 Hz, %.3f at 10 kHz\n", a1k, a100,
           metrics_a_weighting_db(10000.0));
    assert_true(fabs(a1k) < 0.01);
    assert_true(fabs(a100 + 19.1) < 0.05);
    assert_true(fabs(metrics_a_weighting_db(10000.0) + 2.5) < 0.05); /* IEC 61672 table: -2.5 dB */
    /* dBA of a 100 Hz tone (harmonic 5 of 20 Hz) */
    double p[N];
    tone(p, 5, 1.0, 0.0, 0.0);
    engine_metrics m;
    assert_int_equal(engine_metrics_compute(p, N, 5.0 / 100.0, &m), 0);
    assert_true(fabs(m.dba - (m.oaspl_db + a100)) < 1e-9);
}

static void harmonics(void **state)
{
    (void)state;
    double p[N], amp[N / 2 + 1], ph[N / 2 + 1];
    for (int k = 0; k < N; k++)
        p[k] = 1.5 + 2.0 * cos(2 * M_PI * 4 * k / N + 0.7) + 0.25 * cos(2 * M_PI * 31 * k / N - 2.1);
    assert_int_equal(engine_harmonics(p, N, amp, ph), 0);
    assert_true(fabs(amp[0] - 1.5) < 1e-12 && fabs(amp[4] - 2.0) < 1e-12 && fabs(amp[31] - 0.25) < 1e-12);
    assert_true(fabs(ph[4] - 0.7) < 1e-12 && fabs(ph[31] + 2.1) < 1e-12);
    assert_true(amp[5] < 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(bvi_tone), cmocka_unit_test(lf_tone),
                                       cmocka_unit_test(a_weighting), cmocka_unit_test(harmonics)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
