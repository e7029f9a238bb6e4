/* test_dedoppler.c — time-domain de-Dopplerization against Appendix A. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/flight/dedoppler.h"

/* Appendix A, Table A.1/A.2, in SI: U = 170 ft/s, a0 = 1100 ft/s, R = 30 ft,
 * fs = 20 kHz; the ground observer at x1 = 1000 ft, x3 = 492 ft from the
 * source's line of flight (the source flies east at 492 ft, the observer on
 * the ground). */
#define FT    0.3048
#define U_S   (170.0 * FT)
#define A0    (1100.0 * FT)
#define RREF  (30.0 * FT)
#define X1G   (1000.0 * FT)
#define X3G   (492.0 * FT)
#define FS    20000.0
#define T_END 12.0 /* the source flies x = 0 .. 2040 ft */

static const double MIC[3] = {X1G, 0.0, 0.0};

/* Eq. A.10 verbatim: source on x1 at U t, observer at (x1, x2, x3) relative
 * to the line of flight. Independent of the engine's solver. */
static double tau_a10(double t, double x1, double x2, double x3)
{
    double M = U_S / A0, q = x1 - U_S * t;
    return t - M * q / (A0 * (1 - M * M)) - sqrt(q * q + (1 - M * M) * (x2 * x2 + x3 * x3)) / (A0 * (1 - M * M));
}

static track *flight_track(void)
{
    enum { N = 121 }; /* 10 Hz tracking */
    double t[N], x[N], y[N], z[N];
    for (int i = 0; i < N; i++) {
        t[i] = 0.1 * i;
        x[i] = U_S * t[i];
        y[i] = 0.0;
        z[i] = X3G;
    }
    char err[128];
    return track_alloc(N, t, x, y, z, NULL, NULL, NULL, 0.0, err, sizeof err);
}

typedef double (*source_fn)(double tau, double f);
static double src_sine(double tau, double f) { return sin(2 * M_PI * f * tau); }
static double src_square(double tau, double f) /* 10 % duty pulse at f */
{
    double ph = tau * f - floor(tau * f);
    return ph < 0.1 ? 1.0 : 0.0;
}

/* Ground recording: Q(tau*) R / r, received from t = 0.5 s to T_END. */
static double *ground_signal(source_fn q, double f, int *n_out, double *t0)
{
    *t0 = 0.5;
    int n = (int)((T_END - 1.0) * FS);
    double *p = malloc(sizeof(double) * (size_t)n);
    for (int i = 0; i < n; i++) {
        double t = *t0 + i / FS, tau = tau_a10(t, X1G, 0.0, -X3G);
        double r = A0 * (t - tau);
        p[i] = q(tau, f) * RREF / r;
    }
    *n_out = n;
    return p;
}

/* Upward crossings of level (linear interpolation), times in s. */
static int crossings(const double *p, int n, double t0, double fs, double level, double *tc, int max)
{
    int m = 0;
    for (int i = 1; i < n && m < max; i++)
        if (p[i - 1] < level && p[i] >= level) tc[m++] = t0 + (i - 1 + (level - p[i - 1]) / (p[i] - p[i - 1])) / fs;
    return m;
}

/* The retarded-time solver against eq. A.10 on a straight line. */
static void test_emission_time(void **state)
{
    (void)state;
    track *tr = flight_track();
    assert_non_null(tr);
    double emax = 0, guess = NAN;
    for (double t = 1.5; t < 11.0; t += 0.01317) {
        double tau, r, mr;
        assert_int_equal(dedoppler_emission_time(tr, MIC, t, A0, guess, &tau, &r, &mr), 0);
        emax = fmax(emax, fabs(tau - tau_a10(t, X1G, 0, -X3G)));
        guess = NAN;
    }
    printf("   emission time vs eq. A.10: max error %.3g s\n", emax);
    assert_true(emax < 1e-9);
    double tau;
    assert_int_equal(dedoppler_emission_time(tr, MIC, 0.2, A0, NAN, &tau, NULL, NULL), -1);
    /* straight-line closed form, stationary source: t - r/a0 */
    double x0[3] = {1, 2, 3}, v0[3] = {0, 0, 0}, mic[3] = {4, 6, 3};
    assert_int_equal(dedoppler_straight_line(x0, v0, 0, mic, 1.0, 340.0, &tau), 0);
    assert_true(fabs(tau - (1.0 - 5.0 / 340.0)) < 1e-14);
    double vs[3] = {400, 0, 0};
    assert_int_equal(dedoppler_straight_line(x0, vs, 0, mic, 1.0, 340.0, &tau), -1);
    track_free(tr);
}

/* Ground instantaneous frequency = f / (1 - M cos theta) (the retarded-time
 * prediction, theta between flight direction and the emission ray), at 15
 * and 150 Hz. */
static void check_ground_frequency(double f)
{
    int n;
    double t0;
    double *p = ground_signal(src_sine, f, &n, &t0);
    int maxc = (int)(f * T_END * 1.3) + 8;
    double *tc = malloc(sizeof(double) * (size_t)maxc);
    int m = crossings(p, n, t0, FS, 0.0, tc, maxc);
    double emax = 0, fmin_ = 1e9, fmax_ = 0;
    for (int i = 1; i < m; i++) {
        double tm = 0.5 * (tc[i] + tc[i - 1]), tau = tau_a10(tm, X1G, 0, -X3G);
        double dx = X1G - U_S * tau, costh = dx / hypot(dx, X3G);
        double pred = f / (1 - U_S / A0 * costh), got = 1.0 / (tc[i] - tc[i - 1]);
        emax = fmax(emax, fabs(got / pred - 1));
        fmin_ = fmin(fmin_, got);
        fmax_ = fmax(fmax_, got);
    }
    printf("   %g Hz ground: %.2f .. %.2f Hz, max error vs f/(1 - M cos theta) %.3g %%\n", f, fmin_, fmax_, 100 * emax);
    assert_true(fmax_ > f * 1.1 && fmin_ < f * 0.92); /* the Doppler sweep is there */
    assert_true(emax < 5e-4);
    free(tc);
    free(p);
}

static void test_ground_frequency(void **state)
{
    (void)state;
    check_ground_frequency(15.0);
    check_ground_frequency(150.0);
}

static void run_virtual(source_fn q, double f, dedoppler_signal *out)
{
    track *tr = flight_track();
    int n;
    double t0;
    double *p = ground_signal(q, f, &n, &t0);
    dedoppler_mic mic = {{X1G, 0, 0}, FS, t0, n, p};
    dedoppler_options opt = {.sound_speed_m_s = A0, .radius_m = RREF};
    char err[160];
    int rc = dedoppler_run(tr, &mic, &opt, out, err, sizeof err);
    if (rc) fail_msg("%s", err);
    free(p);
    track_free(tr);
}

/* The virtual inflight observer hears a steady tone at the source
 * frequency (within 0.5 %) and unit amplitude after 1/r de-propagation. */
static void check_virtual_tone(double f)
{
    dedoppler_signal s;
    run_virtual(src_sine, f, &s);
    assert_true(fabs(s.fs_hz - FS * (1 + U_S / A0)) < 1e-6 * FS);
    int maxc = (int)(f * T_END) + 8;
    double *tc = malloc(sizeof(double) * (size_t)maxc);
    int m = crossings(s.pressure_pa, s.n, s.t0_s, s.fs_hz, 0.0, tc, maxc);
    double emax = 0, amax = 0;
    for (int i = 1; i < m; i++) emax = fmax(emax, fabs(1.0 / (tc[i] - tc[i - 1]) / f - 1));
    for (int k = 0; k < s.n; k++) amax = fmax(amax, fabs(s.pressure_pa[k]));
    printf("   %g Hz virtual: %d cycles, max frequency error %.3g %%, amplitude %.6f\n", f, m - 1, 100 * emax, amax);
    assert_true(m > f * 9);
    assert_true(emax < 5e-3);
    assert_true(fabs(amax - 1.0) < 1e-3);
    /* directions: ahead first (azimuth 180), aft at the end (0); the
     * elevation peaks at 90 overhead; the distance matches the geometry */
    assert_true(fabs(s.azimuth_deg[0] - 180.0) < 1e-6);
    assert_true(fabs(s.azimuth_deg[s.n - 1]) < 1e-6 || fabs(s.azimuth_deg[s.n - 1] - 360) < 1e-6);
    double elmax = 0;
    for (int k = 0; k < s.n; k += 97) {
        double tau = s.t0_s + k / s.fs_hz, dx = X1G - U_S * tau;
        double el = atan2(X3G, fabs(dx)) * 180 / M_PI;
        if (fabs(s.elevation_deg[k] - el) > 1e-6 || fabs(s.distance_m[k] - hypot(dx, X3G)) > 1e-6)
            fail_msg("sample %d: elevation %.6f want %.6f", k, s.elevation_deg[k], el);
        elmax = fmax(elmax, s.elevation_deg[k]);
    }
    assert_true(elmax > 89.9);
    free(tc);
    dedoppler_signal_free(&s);
}

static void test_virtual_tone(void **state)
{
    (void)state;
    check_virtual_tone(15.0);
    check_virtual_tone(150.0);
}

/* Fig. A.12: the 10 % duty square pulse keeps its shape for the virtual
 * observer (width 1/150 s, period 1/15 s), while the ground sees it
 * compressed approaching and stretched receding. */
static void test_square_pulse(void **state)
{
    (void)state;
    const double f = 15.0;
    int n;
    double t0;
    double *p = ground_signal(src_square, f, &n, &t0);
    double *up = malloc(sizeof(double) * 400), *dn = malloc(sizeof(double) * 400);
    double *neg = malloc(sizeof(double) * (size_t)n);
    /* ground: widths from the 0.5-level crossings of the normalised pulse */
    for (int i = 0; i < n; i++) {
        double tau = tau_a10(t0 + i / FS, X1G, 0, -X3G);
        neg[i] = -p[i] * A0 * (t0 + i / FS - tau) / RREF; /* undo 1/r, negate for falling edges */
        p[i] = -neg[i];
    }
    int mu = crossings(p, n, t0, FS, 0.5, up, 400), md = crossings(neg, n, t0, FS, -0.5, dn, 400);
    assert_true(mu > 100 && md > 100);
    double wfirst = dn[1] - up[1], wlast = dn[md - 2] - up[md - 2];
    if (dn[0] < up[0]) {
        wfirst = dn[2] - up[1];
        wlast = dn[md - 1] - up[md - 2];
    }
    double w0 = 0.1 / f;
    printf("   square pulse ground: width %.4f ms approaching, %.4f ms receding (source %.4f ms)\n", 1e3 * wfirst,
           1e3 * wlast, 1e3 * w0);
    assert_true(wfirst < 0.9 * w0 && wlast > 1.1 * w0);
    free(neg);
    free(p);

    dedoppler_signal s;
    run_virtual(src_square, f, &s);
    double *ng = malloc(sizeof(double) * (size_t)s.n);
    for (int k = 0; k < s.n; k++) ng[k] = -s.pressure_pa[k];
    mu = crossings(s.pressure_pa, s.n, s.t0_s, s.fs_hz, 0.5, up, 400);
    md = crossings(ng, s.n, s.t0_s, s.fs_hz, -0.5, dn, 400);
    int off = dn[0] < up[0] ? 1 : 0;
    double ew = 0, ep = 0;
    for (int i = 0; i + off < md && i < mu; i++) ew = fmax(ew, fabs((dn[i + off] - up[i]) / w0 - 1));
    for (int i = 1; i < mu; i++) ep = fmax(ep, fabs((up[i] - up[i - 1]) * f - 1));
    printf("   square pulse virtual: %d pulses, width error %.3g %%, period error %.3g %%\n", mu, 100 * ew, 100 * ep);
    assert_true(mu > 140);
    assert_true(ew < 0.01 && ep < 0.005);
    free(ng);
    free(up);
    free(dn);
    dedoppler_signal_free(&s);
}

/* Hub-frame directions: heading, pitch and roll. */
static void test_direction(void **state)
{
    (void)state;
    double az, el;
    const double down[3] = {0, 0, -1}, north[3] = {0, 1, 0}, east[3] = {1, 0, 0};
    dedoppler_direction(north, 0, 0, 0, &az, &el); /* flying north: ahead */
    assert_true(fabs(az - 180) < 1e-9 && fabs(el) < 1e-9);
    dedoppler_direction(east, 0, 0, 0, &az, &el); /* starboard = advancing */
    assert_true(fabs(az - 90) < 1e-9 && fabs(el) < 1e-9);
    dedoppler_direction(east, 90, 0, 0, &az, &el); /* flying east: east is ahead */
    assert_true(fabs(az - 180) < 1e-9);
    dedoppler_direction(north, 90, 0, 0, &az, &el); /* north is port = retreating */
    assert_true(fabs(az - 270) < 1e-9);
    dedoppler_direction(down, 37, 0, 0, &az, &el);
    assert_true(fabs(el - 90) < 1e-9);
    /* nose down 10 deg: the disk tilts forward; straight down is 10 deg ahead of its normal */
    dedoppler_direction(down, 37, -10, 0, &az, &el);
    assert_true(fabs(az - 180) < 1e-9 && fabs(el - 80) < 1e-9);
    /* right side down 6 deg: straight down appears 6 deg toward the lowered (advancing) side */
    dedoppler_direction(down, 0, 0, 6, &az, &el);
    assert_true(fabs(az - 90) < 1e-9 && fabs(el - 84) < 1e-9);
}

static void test_errors(void **state)
{
    (void)state;
    track *tr = flight_track();
    double p[8] = {0};
    dedoppler_mic mic = {{0, 0, 0}, FS, 0, 8, p};
    dedoppler_options opt = {.sound_speed_m_s = A0, .radius_m = RREF};
    dedoppler_signal s;
    char err[160] = "";
    mic.sample_rate_hz = -1;
    assert_int_equal(dedoppler_run(tr, &mic, &opt, &s, err, sizeof err), -1);
    assert_non_null(strstr(err, "sample_rate_hz"));
    mic.sample_rate_hz = FS;
    mic.n = 2;
    assert_int_equal(dedoppler_run(tr, &mic, &opt, &s, err, sizeof err), -1);
    assert_non_null(strstr(err, "pressure_pa"));
    mic.n = 8;
    mic.start_time_s = 100.0; /* after the track */
    assert_int_equal(dedoppler_run(tr, &mic, &opt, &s, err, sizeof err), -1);
    assert_non_null(strstr(err, "overlap"));
    opt.radius_m = 0;
    assert_int_equal(dedoppler_run(tr, &mic, &opt, &s, err, sizeof err), -1);
    dedoppler_signal_free(&s);
    track_free(tr);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_emission_time), cmocka_unit_test(test_ground_frequency),
        cmocka_unit_test(test_virtual_tone),  cmocka_unit_test(test_square_pulse),
        cmocka_unit_test(test_direction),     cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
