/*
 * test_bands.c — one-third-octave bands and ISO 9613-1 absorption.
 * Band edges follow IEC 61260-1 (base 10) and tile 8.9 Hz - 11.2 kHz without
 * gap or overlap; a pure tone lands in the band whose edges bracket it
 * (lower edge included); the band sum equals the overall level of the
 * harmonics (metrics_compute's OASPL of the same signal); the absorption
 * coefficient reproduces ISO 9613-1:1993 Table 1 (computed there at exact
 * midband frequencies, 101.325 kPa) to 0.5 %; moving a level out and back
 * is the identity, and spreading alone is 20 lg(r0/r).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>

#include "engine/signal/bands.h"
#include "engine/engine.h"
#include "engine/signal/metrics.h"

static void edges_tile(void **state)
{
    (void)state;
    for (int k = 0; k < BANDS_N; k++) {
        double lo, hi;
        bands_edges(k, &lo, &hi);
        assert_true(fabs(bands_center_hz(k) / bands_nominal_hz(k) - 1) < 0.013); /* preferred vs exact */
        assert_true(fabs(sqrt(lo * hi) / bands_center_hz(k) - 1) < 1e-12);       /* geometric centre */
        assert_true(fabs(hi / lo - pow(10.0, 0.1)) < 1e-12);                     /* one tenth decade */
        assert_int_equal(bands_index(lo), k);                                    /* lower edge in */
        assert_int_equal(bands_index(nextafter(hi, 0)), k);
        assert_int_equal(bands_index(hi), k + 1 < BANDS_N ? k + 1 : -1); /* upper edge out */
        assert_int_equal(bands_index(bands_center_hz(k)), k);
        assert_int_equal(bands_index(bands_nominal_hz(k)), k);
    }
    assert_true(fabs(bands_nominal_hz(0) - 10) < 1e-12 && fabs(bands_nominal_hz(20) - 1000) < 1e-12 &&
                fabs(bands_nominal_hz(30) - 10000) < 1e-12);
    assert_int_equal(bands_index(8.9), -1);
    assert_int_equal(bands_index(11300), -1);
    assert_int_equal(bands_index(0), -1);
    assert_int_equal(bands_index(NAN), -1);
}

/* A 440 Hz tone (band 400: 355-447 Hz) of 2.385 Pa; 447 Hz + 1 ulp is 500. */
static void pure_tone_band(void **state)
{
    (void)state;
    double amp[12] = {0}, ms[BANDS_N], out;
    amp[11] = 2.385; /* harmonic 11 of 40 Hz */
    assert_int_equal(bands_from_harmonics(amp, 12, 40.0, 0, ms, &out), 0);
    for (int k = 0; k < BANDS_N; k++) {
        if (k == 16)
            assert_true(fabs(ms[k] - 2.385 * 2.385 / 2) < 1e-15);
        else
            assert_true(ms[k] == 0);
    }
    assert_true(out == 0);
    assert_true(fabs(bands_level_db(ms[16]) - 20 * log10(2.385 / sqrt(2) / 20e-6)) < 1e-12);
    double lo, hi;
    bands_edges(16, &lo, &hi);
    assert_int_equal(bands_index(hi), 17);
    /* harmonic 0 (the mean) carries no band energy; 12 kHz is outside */
    double amp2[3] = {5.0, 0.0, 1.0};
    assert_int_equal(bands_from_harmonics(amp2, 3, 6000.0, 0, ms, &out), 0);
    for (int k = 0; k < BANDS_N; k++) assert_true(ms[k] == 0);
    assert_true(fabs(out - 0.5) < 1e-15);
    assert_true(bands_level_db(0) == -INFINITY);
    assert_int_equal(bands_from_harmonics(amp2, 3, 0.0, 0, ms, &out), -1);
}

/* Band sum = metrics_compute's OASPL for a rich periodic signal whose
 * harmonics (f1 = 35.3 Hz, up to the Nyquist harmonic 256 = 9.0 kHz) all lie
 * inside the bands; the Nyquist bin counts A^2. */
static void band_sum_is_overall(void **state)
{
    (void)state;
    enum { N = 512 };
    const double T = 1 / 35.3;
    static double p[N], amp[N / 2 + 1];
    for (int k = 0; k < N; k++) {
        double t = (double)k / N;
        p[k] = 0.4 + 3.1 * cos(2 * M_PI * 2 * t) + 1.7 * sin(2 * M_PI * 7 * t + 0.3) + 0.6 * cos(2 * M_PI * 40 * t) +
               0.05 * cos(2 * M_PI * 255 * t) + 0.11 * (k % 2 ? -1 : 1); /* Nyquist */
    }
    metrics_workspace *w = metrics_alloc(N);
    assert_non_null(w);
    engine_metrics m;
    assert_int_equal(metrics_compute(w, p, T, 2, &m, amp, NULL), 0);
    metrics_free(w);
    double ms[BANDS_N], lv[BANDS_N], out;
    assert_int_equal(bands_from_harmonics(amp, N / 2 + 1, 1 / T, 1, ms, &out), 0);
    for (int k = 0; k < BANDS_N; k++) lv[k] = bands_level_db(ms[k]);
    assert_true(out < 1e-20);
    printf("band sum %.6f dB, OASPL %.6f dB\n", bands_sum_db(lv, BANDS_N), m.oaspl_db);
    assert_true(fabs(bands_sum_db(lv, BANDS_N) - m.oaspl_db) < 1e-9);
}

/* ISO 9613-1:1993 Table 1 (dB/km at 101.325 kPa, exact midband
 * frequencies), three significant figures; a sample across temperature,
 * humidity and frequency. */
static void absorption_table(void **state)
{
    (void)state;
    static const struct {
        double t_c, rh;
        int band; /* index: 7 = 50 Hz, 11 = 125, 13 = 200, 20 = 1 k, 26 = 4 k, 29 = 8 k */
        double db_km;
    } tab[] = {
        {20, 70, 20, 4.98}, {20, 10, 20, 14.1},  {20, 100, 20, 5.42}, {20, 70, 11, 0.339}, {20, 70, 13, 0.776},
        {20, 10, 26, 109},  {20, 100, 26, 19.4}, {20, 10, 7, 0.270},  {10, 70, 20, 3.66},  {10, 70, 26, 32.8},
        {30, 70, 20, 7.41}, {30, 70, 26, 23.1},  {0, 70, 20, 4.64},   {-20, 10, 20, 1.65}, {-20, 70, 20, 11.5},
        {15, 70, 26, 26.4}, {50, 70, 29, 80.3},  {-10, 10, 29, 14.2},
    };
    double worst = 0;
    for (size_t i = 0; i < sizeof tab / sizeof *tab; i++) {
        double a = 1e3 * bands_absorption_db_m(bands_center_hz(tab[i].band), tab[i].t_c + 273.15, tab[i].rh, 101325);
        double rel = fabs(a / tab[i].db_km - 1);
        worst = rel > worst ? rel : worst;
        if (rel > 0.005)
            printf("%g C %g %% %g Hz: %.4g dB/km, table %.4g\n", tab[i].t_c, tab[i].rh, bands_nominal_hz(tab[i].band),
                   a, tab[i].db_km);
        assert_true(rel < 0.005);
    }
    printf("ISO 9613-1 Table 1: %zu entries, worst relative difference %.2f %%\n", sizeof tab / sizeof *tab,
           100 * worst);
    /* lower pressure: less absorption at 4 kHz (the vibrational terms scale with pa) */
    assert_true(bands_absorption_db_m(4000, 293.15, 70, 90000) < bands_absorption_db_m(4000, 293.15, 70, 101325));
    assert_true(isnan(bands_absorption_db_m(-1, 293.15, 70, 101325)));
    assert_true(isnan(bands_absorption_db_m(1000, 293.15, 70, 0)));
}

static void move_levels(void **state)
{
    (void)state;
    double a = bands_absorption_db_m(bands_center_hz(27), 298.15, 70, 101325); /* 5 kHz */
    double l60 = bands_move_db(83.4, 30.48, 60, a);
    assert_true(fabs(l60 - (83.4 + 20 * log10(30.48 / 60) - a * (60 - 30.48))) < 1e-12);
    assert_true(fabs(bands_move_db(l60, 60, 30.48, a) - 83.4) < 1e-12);
    assert_true(fabs(bands_move_db(71.0, 10, 20, 0) - (71.0 - 20 * log10(2))) < 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(edges_tile), cmocka_unit_test(pure_tone_band),
                                       cmocka_unit_test(band_sum_is_overall), cmocka_unit_test(absorption_table),
                                       cmocka_unit_test(move_levels)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
