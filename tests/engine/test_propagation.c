/*
 * test_propagation.c — engine/propagation (issue 17) against published
 * values and closed forms:
 *  - ISO 9613-1 absorption in the factored form against the standard's
 *    Table 1 (the values test_bands.c checks the direct formula with);
 *  - the Faddeeva function against W(iy) = exp(y^2) erfc(y) and
 *    W(x) = exp(-x^2) + 2i/sqrt(pi) D(x) (GSL's Dawson integral);
 *  - Delany-Bazley at X = 1, the hard-ground limit (sigma -> infinity gives
 *    Q = 1, and the two-ray minimum at c / (2 dr) of hard ground), the
 *    plane-wave coefficient -> -1 at grazing while the spherical one does
 *    not, and the ground-effect dip of near-grazing propagation over grass
 *    (deeper than 5 dB, below the hard-ground minimum, +6 dB at 50 Hz);
 *  - the band ground factor: 4 (+6 dB) coherent, -> 2 (+3 dB) incoherent;
 *  - Doppler against f / (1 - M_r) by hand;
 *  - SEL, LAmax, LASmax, time above on histories with closed-form answers;
 *  - PNL of one band by hand (1 kHz at 80 dB: 16 noy, 80 PNdB), its tone
 *    correction by the ten steps by hand (20/3 dB), EPNL of a steady 10 s
 *    event (duration correction 0) and of 20 s (+3.01 dB); the noy table's
 *    SPL(a) equals the crossing of its M(b) and M(c) lines;
 *  - a flyover: an omnidirectional tone in level flight at h, V over hard
 *    ground, receiver on the ground, no absorption: unweighted SEL =
 *    L(h) + 6.02 + 10 lg(pi h / (V 1 s)) within 0.1 dB; A-weighted SEL against
 *    an independent fine-step integral of the same physics; LAmax = L(h) +
 *    A(f) + 6.02 at the closest point; absorption alpha h at the closest
 *    point; over soft ground the fine-step integral of |1 + Q(psi)|^2;
 *  - contour rings: a radially symmetric field R - r gives one counter-clockwise
 *    ring of area pi R^2 within 3 pi h^2 / 4 (the crossings' interpolation error
 *    h^2 / (8 R) plus the chords' sagitta h^2 / (4 R), over the perimeter), its
 *    points at radius R within 3 h^2 / (8 R); an annulus gives an outer ring
 *    and a clockwise hole assigned to it, the area pi (R2^2 - R1^2); a level
 *    below every value gives the grid's rectangle exactly; two separate
 *    peaks give two outer rings.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <complex.h>
#include <gsl/gsl_sf_dawson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "engine/propagation/contour.h"
#include "engine/propagation/footprint.h"
#include "engine/propagation/levels.h"
#include "engine/propagation/propagation.h"
#include "engine/signal/bands.h"
#include "engine/signal/metrics.h"
#include "engine/signal/units.h"

static void absorption_factored(void **state)
{
    (void)state;
    static const struct {
        double t_c, rh;
        int band;
        double db_km;
    } tab[] = {{20, 70, 20, 4.98}, {20, 10, 20, 14.1},  {20, 100, 26, 19.4}, {10, 70, 26, 32.8},
               {30, 70, 20, 7.41}, {-20, 70, 20, 11.5}, {15, 70, 26, 26.4},  {20, 70, 11, 0.339}};
    for (size_t i = 0; i < sizeof tab / sizeof *tab; i++) {
        propagation_air a;
        assert_int_equal(propagation_air_init(&a, tab[i].t_c + 273.15, tab[i].rh, 101325), 0);
        double v = 1e3 * propagation_alpha_db_m(&a, bands_center_hz(tab[i].band));
        printf("alpha %g C %g %% %g Hz: %.4g dB/km (ISO 9613-1 Table 1: %.4g)\n", tab[i].t_c, tab[i].rh,
               bands_nominal_hz(tab[i].band), v, tab[i].db_km);
        assert_true(fabs(v / tab[i].db_km - 1) < 0.005);
    }
    propagation_air a;
    assert_int_equal(propagation_air_init(&a, -1, 50, 101325), -1);
}

static void faddeeva(void **state)
{
    (void)state;
    double worst = 0;
    for (double y = 0; y <= 20; y += 0.37) { /* W(iy) = exp(y^2) erfc(y) = erfcx(y) */
        double ex = y < 25 ? exp(y * y) * erfc(y) : 0;
        double complex w = propagation_faddeeva(I * y);
        worst = fmax(worst, cabs(w - ex) / ex);
    }
    for (double x = -12; x <= 12; x += 0.29) { /* real axis */
        double complex ex = exp(-x * x) + I * 2 / sqrt(M_PI) * gsl_sf_dawson(x);
        worst = fmax(worst, cabs(propagation_faddeeva(x) - ex) / cabs(ex));
    }
    /* lower half plane by the reflection: W(-iy) = 2 exp(y^2) - erfcx(y) */
    double complex wl = propagation_faddeeva(-0.8 * I);
    double exl = 2 * exp(0.64) - exp(0.64) * erfc(0.8);
    worst = fmax(worst, cabs(wl - exl) / exl);
    printf("Faddeeva: worst relative error %.2e\n", worst);
    assert_true(worst < 2e-4);
}

/* Excess attenuation (dB re free field) of a pure tone: |1 + Q r1/r2 e^{ik(r2-r1)}|^2. */
static double excess_db(double f, double sigma, double hs, double hr, double d)
{
    double c = 343, k = 2 * M_PI * f / c;
    double r1 = sqrt(d * d + (hs - hr) * (hs - hr)), r2 = sqrt(d * d + (hs + hr) * (hs + hr));
    double complex z = propagation_delany_bazley(f, sigma, 1.2);
    double complex q = propagation_spherical_reflection(z, k, r2, asin((hs + hr) / r2));
    return 20 * log10(cabs(1 + q * r1 / r2 * cexp(I * k * (r2 - r1))));
}

static void ground(void **state)
{
    (void)state;
    double complex z = propagation_delany_bazley(1.2e5 / 1.2 * 1.0 / 1e5 * 1e5, 1.2e5, 1.2); /* X = 1 */
    assert_true(fabs(creal(z) - 1.0571) < 1e-9 && fabs(cimag(z) - 0.087) < 1e-9);
    /* hard-ground limit */
    double complex qh = propagation_spherical_reflection(propagation_delany_bazley(500, 1e15, 1.2), 9.2, 100, 0.05);
    assert_true(cabs(qh - 1) < 1e-3);
    assert_true(cabs(propagation_spherical_reflection(INFINITY, 9.2, 100, 0.05) - 1) < 1e-15);
    /* grazing over grass: R_p -> -1, Q stays away from it (the ground wave) */
    double complex zg = propagation_delany_bazley(500, 2e5, 1.2);
    double complex rp = propagation_plane_reflection(zg, 1e-4);
    double complex qg = propagation_spherical_reflection(zg, 2 * M_PI * 500 / 343, 100, 1e-4);
    printf("grazing 500 Hz grass: R_p = %.4f%+.4fi, Q = %.4f%+.4fi\n", creal(rp), cimag(rp), creal(qg), cimag(qg));
    assert_true(cabs(rp + 1) < 5e-3 && cabs(qg + 1) > 0.1);
    /* far from grazing Q -> R_p */
    double complex r45 = propagation_plane_reflection(zg, M_PI / 4);
    double complex q45 = propagation_spherical_reflection(zg, 2 * M_PI * 500 / 343, 1000, M_PI / 4);
    assert_true(cabs(q45 - r45) < 0.01);
    /* the ground-effect dip: source and receiver 1.2 m over grass (200 kPa s/m^2), 15 m apart. Over hard ground the
     * first interference minimum is at the half-wave path difference c / (2 dr) (dr = 0.19 m: ~900 Hz); over soft
     * ground the phase of Q moves it down, into the few-hundred-hertz dip of grassland (the known dip), and at low
     * frequency the ground is hard again (+6 dB) */
    double hs = 1.2, hr = 1.2, dd = 15.0;
    double dr = sqrt(dd * dd + (hs + hr) * (hs + hr)) - dd, fhard = 343 / (2 * dr);
    double fmin = 0, emin = 1e9;
    for (double f = 50; f <= 4000; f *= 1.01) {
        double e = excess_db(f, 2e5, hs, hr, dd);
        if (e < emin) emin = e, fmin = f;
    }
    printf("ground dip (1.2 m, 1.2 m, 15 m, 200 kPa s/m^2): %.1f dB at %.0f Hz (hard-ground minimum at %.0f Hz); "
           "%.2f dB at 50 Hz\n",
           emin, fmin, fhard, excess_db(50, 2e5, hs, hr, dd));
    assert_true(fmin > 150 && fmin < 0.8 * fhard && emin < -5);
    assert_true(excess_db(50, 2e5, hs, hr, dd) > 4); /* near +6 dB at low frequency */
    /* and the hard limit of the same code reproduces the exact two-ray minimum */
    double eh = excess_db(fhard, 1e15, hs, hr, dd);
    assert_true(eh < -20);
    /* band factor: coherent +6, incoherent +3 */
    double lo, hi;
    bands_edges(20, &lo, &hi);
    assert_true(fabs(propagation_ground_factor(1.0, 100, 100, lo, hi, 340) - 4) < 1e-12);
    double gi = propagation_ground_factor(1.0, 100, 110, lo, hi, 340);
    printf("hard ground, 1 kHz band, 10 m path difference: %+.2f dB\n", 10 * log10(gi));
    assert_true(fabs(10 * log10(gi) - 10 * log10(1 + (100.0 / 110) * (100.0 / 110))) < 0.1); /* incoherent sum */
}

static void doppler(void **state)
{
    (void)state;
    /* 100 Hz from a source at 50 m/s straight toward the receiver, c = 340: 100 / (1 - 50/340) = 117.24 Hz */
    assert_true(fabs(100 * propagation_doppler(50.0 / 340) - 117.2414) < 1e-3);
    assert_true(fabs(100 * propagation_doppler(-50.0 / 340) - 87.1795) < 1e-3);
    assert_true(fabs(10 * log10(propagation_spreading(10, 100)) + 20) < 1e-12);
}

static void single_event(void **state)
{
    (void)state;
    const double p02 = UNITS_PREF_PA * UNITS_PREF_PA;
    /* 1 Pa^2 for 10 s: SEL = 10 lg(10 / 4e-10) = 103.98 dB */
    double ms[20], dt[20], t[200], l[200];
    for (int k = 0; k < 20; k++) ms[k] = 1, dt[k] = 0.5;
    assert_true(fabs(levels_sel_db(ms, dt, 20) - 10 * log10(10 / p02)) < 1e-9);
    /* LAmax: a parabola in dB sampled off its vertex is recovered */
    for (int k = 0; k < 9; k++) t[k] = k * 0.5, l[k] = 80 - 2 * (t[k] - 2.2) * (t[k] - 2.2);
    double tm, lm = levels_max_db(t, l, 9, &tm);
    assert_true(fabs(lm - 80) < 1e-9 && fabs(tm - 2.2) < 1e-9);
    /* slow weighting: a long steady level reads itself; a 1 s burst reads L + 10 lg(1 - e^-1) */
    for (int k = 0; k < 200; k++) t[k] = k * 0.1, l[k] = 70;
    assert_true(fabs(levels_weighted_max_db(t, l, 200, 1.0) - 70) < 0.01);
    for (int k = 0; k < 200; k++) l[k] = (t[k] >= 5 && t[k] <= 6.0001) ? 90 : -300;
    double burst = levels_weighted_max_db(t, l, 200, 1.0);
    printf("1 s burst at 90 dB: LASmax %.3f dB (expected %.3f)\n", burst, 90 + 10 * log10(1 - exp(-1.0)));
    /* the ramps of the linear-in-dB history add a little; well inside 0.3 dB */
    assert_true(fabs(burst - (90 + 10 * log10(1 - exp(-1.0)))) < 0.3);
    /* time above: a triangle 60 -> 80 -> 60 over 20 s is above 70 for 10 s */
    double tt[3] = {0, 10, 20}, lt[3] = {60, 80, 60};
    assert_true(fabs(levels_time_above_s(tt, lt, 3, 70) - 10) < 1e-12);
    assert_true(fabs(levels_time_above_s(tt, lt, 3, 85)) < 1e-12);
}

static void epnl(void **state)
{
    (void)state;
    double spl[24];
    for (int i = 0; i < 24; i++) spl[i] = -INFINITY;
    spl[13] = 80; /* 1 kHz: n = 10^(0.030103 * 40) = 16 noy, PNL = 40 + 33.22 lg 16 = 80 */
    assert_true(fabs(levels_noy(13, 80) - 16) < 1e-3);
    assert_true(fabs(levels_pnl(spl) - 80) < 1e-3);
    /* steps 1-10 by hand: the lone band is encircled, the background is 0 dB, F = 80 >= 20: C = 20/3 */
    assert_true(fabs(levels_tone_correction(spl) - 20.0 / 3) < 1e-9);
    /* a smooth spectrum has no tone correction */
    for (int i = 0; i < 24; i++) spl[i] = 70 - 0.5 * i;
    assert_true(levels_tone_correction(spl) == 0);
    double hist[40 * 24], e, pm, d;
    for (int k = 0; k < 40; k++)
        for (int i = 0; i < 24; i++) hist[k * 24 + i] = i == 13 ? 80 : -INFINITY;
    assert_int_equal(levels_epnl(hist, 20, 0.5, &e, &pm, &d), 0); /* 20 samples x 0.5 s = 10 s: D = 0 */
    assert_true(fabs(pm - (80 + 20.0 / 3)) < 1e-3 && fabs(d) < 1e-9 && fabs(e - pm) < 1e-9);
    assert_int_equal(levels_epnl(hist, 40, 0.5, &e, &pm, &d), 0); /* 20 s: D = 10 lg 2 */
    assert_true(fabs(d - 10 * log10(2.0)) < 1e-9);
    printf("EPNL: 1 kHz at 80 dB for 20 s: PNLTM %.2f, D %.2f, EPNL %.2f EPNdB\n", pm, d, e);
    /* band sharing (Annex 16 App. 2 4.4.2): the PNLTM record (k = 1) is a flat 90 dB spectrum (C = 0, its PNLT the
     * largest), its neighbours a lone 1 kHz tone at 80 dB (PNL 80, C = 20/3 by hand above): PNLTA = PNL(1) + (20/3 +
     * 0 + 20/3) / 3, so Delta_B = 40/9 dB is added to PNLTM + D */
    double bs[3 * 24];
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 24; i++) bs[k * 24 + i] = k == 1 ? 90 : i == 13 ? 80 : -INFINITY;
    assert_true(levels_tone_correction(bs + 24) == 0 && levels_pnl(bs + 24) > 80 + 20.0 / 3);
    assert_int_equal(levels_epnl(bs, 3, 0.5, &e, &pm, &d), 0);
    printf("band sharing: PNLTM %.2f, D %.2f, EPNL %.2f EPNdB (Delta_B %.3f, expected 40/9 = %.3f)\n", pm, d, e,
           e - pm - d, 40.0 / 9);
    assert_true(fabs(pm - levels_pnl(bs + 24)) < 1e-9);
    assert_true(fabs(e - (pm + d + 40.0 / 9)) < 1e-9);
    assert_true(fabs(levels_band_sharing_db(bs, 3, 1) - 40.0 / 9) < 1e-9);
    /* the reverse (a tone at the PNLTM record only, flat 60 dB neighbours): the mean is below C(kM), nothing added */
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 24; i++) bs[k * 24 + i] = k == 1 ? (i == 13 ? 80 : -INFINITY) : 60;
    assert_int_equal(levels_epnl(bs, 3, 0.5, &e, &pm, &d), 0);
    assert_true(fabs(pm - (80 + 20.0 / 3)) < 1e-3 && fabs(e - (pm + d)) < 1e-9);
    /* at the first record only the record after it is a neighbour: (20/3 + 0) / 2 over a flat record 0 */
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 24; i++) bs[k * 24 + i] = k == 0 ? 90 : i == 13 ? 80 : -INFINITY;
    assert_true(fabs(levels_band_sharing_db(bs, 2, 0) - 10.0 / 3) < 1e-9);
    /* the table's SPL(a): where the M(b) and M(c) lines cross (bands 1-9, 23, 24 have one) */
    static const int finite_a[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 22, 23};
    static const double spl_a[] = {91.0, 85.9, 87.3, 79.9, 79.8, 76.0, 74.0, 74.9, 94.6, 44.3, 50.7};
    for (int q = 0; q < 11; q++) {
        int i = finite_a[q];
        /* just below SPL(a) the M(b) branch, just above the M(c) one: continuous there */
        double below = levels_noy(i, spl_a[q] - 1e-6), above = levels_noy(i, spl_a[q] + 1e-6);
        assert_true(fabs(below / above - 1) < 0.01);
    }
}

/* ---- the flyover ---- */

enum { NE = 241 };
static footprint_emission emi[NE];

static void level_flight(double h, double v, double step, int n, double t0)
{
    for (int k = 0; k < n; k++) {
        double t = t0 + k * step;
        emi[k] = (footprint_emission){.t_s = t,
                                      .pos_m = {v * t, 0, h},
                                      .vel_m_s = {v, 0, 0},
                                      .heading_deg = 90,
                                      .pitch_deg = 0,
                                      .roll_deg = 0,
                                      .weight_s = (k == 0 || k == n - 1) ? step / 2 : step,
                                      .source = 0};
    }
}

static void flyover(void **state)
{
    (void)state;
    const double h = 100, v = 10, fr = 2500, rref = 60, ms0 = 1.0, c = 340, p02 = UNITS_PREF_PA * UNITS_PREF_PA;
    double freq[1] = {fr}, *ms = malloc(sizeof(double) * 36 * 19);
    assert_non_null(ms);
    for (int i = 0; i < 36 * 19; i++) ms[i] = ms0;
    footprint_source s = {.naz = 36,
                          .nel = 19,
                          .ntone = 1,
                          .el0_deg = 0,
                          .el_step_deg = 5,
                          .freq_hz = freq,
                          .ms_pa2 = ms,
                          .r_ref_m = rref};
    /* 240 s at 0.5 s: +-1200 m at 10 m/s, 12 h either side; the tails beyond carry 10 lg(1 - 2 atan(1/12)/pi)
     * ... -> the truncated integral is int_{-T}^{T} = (2/(hV)) atan(V T / h); the formula below uses it */
    level_flight(h, v, 0.5, NE, -60);
    footprint_options o = {
        .sound_speed_m_s = c, .density_kg_m3 = 1.2, .ground = FOOTPRINT_GROUND_HARD, .want_bands = 1};
    footprint_workspace *w = footprint_workspace_alloc(NE, 4);
    assert_non_null(w);
    double rec[3] = {0, 0, 0};
    footprint_history hist;
    assert_int_equal(footprint_receiver(w, &s, 1, emi, NE, &o, rec, &hist), 0);
    /* unweighted SEL from the band levels */
    double e = 0;
    for (int k = 0; k < hist.n; k++)
        for (int b = 0; b < BANDS_N; b++)
            if (isfinite(hist.band_db[k * BANDS_N + b]))
                e += p02 * pow(10, hist.band_db[k * BANDS_N + b] / 10) * hist.dt_s[k];
    double sel = 10 * log10(e / p02);
    double lh = 10 * log10(ms0 * (rref / h) * (rref / h) / p02);
    double T = 60.0;
    double expect = lh + 10 * log10(4.0) + 10 * log10(h * h * 2 * atan(v * T / h) / (h * v)); /* -> pi h / V */
    double infinite = lh + 10 * log10(4.0) + 10 * log10(M_PI * h / v);
    printf("flyover h %g m V %g m/s hard ground: SEL %.3f dB, analytic %.3f (infinite path %.3f)\n", h, v, sel, expect,
           infinite);
    assert_true(fabs(sel - expect) < 0.1);
    /* A-weighted SEL against a fine-step integral of the same physics (independent of the sampling) */
    double ea = 0;
    for (double tau = -60; tau <= 60; tau += 0.001) {
        double x = v * tau, r = sqrt(x * x + h * h), mr = -v * x / (r * c);
        double g = metrics_a_weighting_gain(fr / (1 - mr));
        ea += ms0 * (rref / r) * (rref / r) * 4 * g * (1 - mr) * 0.001;
    }
    double sela = levels_sel_db(hist.ms_a, hist.dt_s, hist.n);
    printf("A-weighted SEL %.3f dB, fine-step integral %.3f\n", sela, 10 * log10(ea / p02));
    assert_true(fabs(sela - 10 * log10(ea / p02)) < 0.05);
    /* LAmax at the closest point: L(h) + A(f) + 6.02 */
    double tm, lamax = levels_max_db(hist.t_s, hist.la_db, hist.n, &tm);
    double ex_max = lh + metrics_a_weighting_db(fr) + 10 * log10(4.0);
    printf("LAmax %.3f dB at %.2f s, expected %.3f at %.2f s\n", lamax, tm, ex_max, h / c);
    assert_true(fabs(lamax - ex_max) < 0.05 && fabs(tm - h / c) < 0.5);
    /* absorption by hand: at 2.5 kHz, 20 C 70 %, the level at the closest point falls by alpha h */
    o.absorption = 1;
    assert_int_equal(propagation_air_init(&o.air, 293.15, 70, 101325), 0);
    assert_int_equal(footprint_receiver(w, &s, 1, emi, NE, &o, rec, &hist), 0);
    double la0 = hist.la_db[120]; /* emission at tau = 0, overhead, M_r = 0 */
    double alpha = bands_absorption_db_m(fr, 293.15, 70, 101325);
    printf("absorption at the closest point: %.3f dB (alpha h = %.3f dB)\n", ex_max - la0, alpha * h);
    assert_true(fabs(ex_max - la0 - alpha * h) < 1e-6);
    /* soft ground (grass, 200 kPa s/m^2), receiver on the ground: direct and image paths are equal, so the ground
     * factor is |1 + Q|^2 with Q at the band centre (2.5 kHz: the Doppler-shifted tone stays in that band at 10 m/s)
     * and the grazing angle psi = asin(h / r); the SEL against the fine-step integral of exactly that */
    o.absorption = 0;
    o.ground = FOOTPRINT_GROUND_SOFT;
    o.flow_resistivity_pa_s_m2 = 2e5;
    assert_int_equal(footprint_receiver(w, &s, 1, emi, NE, &o, rec, &hist), 0);
    double es = 0, fc = bands_center_hz(bands_index(fr));
    double complex zg = propagation_delany_bazley(fc, 2e5, 1.2);
    for (double tau = -60; tau <= 60; tau += 0.001) {
        double x = v * tau, r = sqrt(x * x + h * h), mr = -v * x / (r * c);
        double complex q = propagation_spherical_reflection(zg, 2 * M_PI * fc / c, r, asin(h / r));
        es += ms0 * (rref / r) * (rref / r) * pow(cabs(1 + q), 2) * (1 - mr) * 0.001;
    }
    double eb = 0;
    for (int k = 0; k < hist.n; k++)
        for (int b = 0; b < BANDS_N; b++)
            if (isfinite(hist.band_db[k * BANDS_N + b]))
                eb += p02 * pow(10, hist.band_db[k * BANDS_N + b] / 10) * hist.dt_s[k];
    printf("soft ground, receiver on the ground: SEL %.3f dB, fine-step integral of |1 + Q|^2 %.3f dB (hard: %.3f)\n",
           10 * log10(eb / p02), 10 * log10(es / p02), sel);
    assert_true(fabs(10 * log10(eb / p02) - 10 * log10(es / p02)) < 0.05);
    assert_true(10 * log10(eb / p02) < sel); /* softer than hard ground */
    footprint_workspace_free(w);
    free(ms);
}

/* a field on a (2 n + 1)^2 grid at step h centred on the origin, f(x, y) */
static double *field(int n, double h, double (*f)(double, double))
{
    int m = 2 * n + 1;
    double *v = malloc((size_t)m * m * sizeof *v);
    assert_non_null(v);
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) v[(size_t)i * m + j] = f((j - n) * h, (i - n) * h);
    return v;
}
static double cone(double x, double y) { return 300.0 - hypot(x, y); }
static double ring_field(double x, double y) { return 60.0 - fabs(hypot(x, y) - 250.0); }
static double two_peaks(double x, double y) { return fmax(100.0 - hypot(x - 250, y), 100.0 - hypot(x + 250, y)); }

static void contour(void **state)
{
    (void)state;
    char err[160];
    const int n = 50;
    const double h = 10, R = 300, x0 = -n * h;
    contour_rings r;
    double *v = field(n, h, cone);
    assert_int_equal(contour_rings_level(v, 1, 2 * n + 1, 2 * n + 1, x0, x0, h, 0.0, &r, err, sizeof err), 0);
    double bound = 3 * M_PI * h * h / 4, rbound = 3 * h * h / (8 * R), dr = 0;
    for (int k = 0; k < r.start[1]; k++) dr = fmax(dr, fabs(hypot(r.xy[2 * k], r.xy[2 * k + 1]) - R));
    printf("contour: cone R = %g m at h = %g m: %d ring(s), %d points, area %.1f m^2 vs pi R^2 = %.1f "
           "(bound %.1f); radius off by %.3f m (bound %.3f)\n",
           R, h, r.nrings, r.start[r.nrings], r.total, M_PI * R * R, bound, dr, rbound);
    assert_int_equal(r.nrings, 1);
    assert_true(r.area[0] > 0); /* counter-clockwise */
    assert_int_equal(r.outer[0], 0);
    assert_true(fabs(r.total - M_PI * R * R) < bound);
    assert_true(dr < rbound);
    contour_rings_free(&r);
    /* below every value: the rectangle of the grid points */
    assert_int_equal(contour_rings_level(v, 1, 2 * n + 1, 2 * n + 1, x0, x0, h, -1e6, &r, err, sizeof err), 0);
    printf("contour: level below the field: %d ring, area %.3f m^2 vs the grid's %.3f\n", r.nrings, r.total,
           4.0 * n * n * h * h);
    assert_int_equal(r.nrings, 1);
    assert_true(fabs(r.total - 4.0 * n * n * h * h) < 1e-6);
    contour_rings_free(&r);
    free(v);
    /* an annulus 190..310 m: an outer ring and a clockwise hole inside it */
    v = field(n, h, ring_field);
    assert_int_equal(contour_rings_level(v, 1, 2 * n + 1, 2 * n + 1, x0, x0, h, 0.0, &r, err, sizeof err), 0);
    double want = M_PI * (310.0 * 310.0 - 190.0 * 190.0), b2 = 3 * M_PI * h * h / 4 * (1 + 310.0 / 190.0);
    printf("contour: annulus: %d rings (areas %.1f, %.1f), total %.1f vs %.1f (bound %.1f)\n", r.nrings, r.area[0],
           r.nrings > 1 ? r.area[1] : 0.0, r.total, want, b2);
    assert_int_equal(r.nrings, 2);
    int o = r.area[0] > 0 ? 0 : 1, hole = 1 - o;
    assert_true(r.area[o] > 0 && r.area[hole] < 0);
    assert_int_equal(r.outer[hole], o);
    assert_true(fabs(r.area[o] - M_PI * 310.0 * 310.0) < 3 * M_PI * h * h / 4);
    assert_true(fabs(-r.area[hole] - M_PI * 190.0 * 190.0) < 3 * M_PI * h * h / 4 * 310.0 / 190.0);
    assert_true(fabs(r.total - want) < b2);
    contour_rings_free(&r);
    free(v);
    /* two separate discs of 100 m */
    v = field(n, h, two_peaks);
    assert_int_equal(contour_rings_level(v, 1, 2 * n + 1, 2 * n + 1, x0, x0, h, 0.0, &r, err, sizeof err), 0);
    printf("contour: two discs: %d rings, total %.1f vs %.1f\n", r.nrings, r.total, 2 * M_PI * 1e4);
    assert_int_equal(r.nrings, 2);
    assert_true(r.area[0] > 0 && r.area[1] > 0);
    assert_true(fabs(r.total - 2 * M_PI * 1e4) < 2 * 3 * M_PI * h * h / 4);
    contour_rings_free(&r);
    free(v);
    assert_int_equal(contour_rings_level(NULL, 1, 1, 1, 0, 0, h, 0, &r, err, sizeof err), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(absorption_factored),
        cmocka_unit_test(faddeeva),
        cmocka_unit_test(ground),
        cmocka_unit_test(doppler),
        cmocka_unit_test(single_event),
        cmocka_unit_test(epnl),
        cmocka_unit_test(flyover),
        cmocka_unit_test(contour),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
