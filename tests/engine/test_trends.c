/* test_trends.c — BVI trends the seed reports (§5.1, Figs. 5.6, 5.12–5.15),
 * and the direction each effect moves the signal, through the engine's
 * public interface on the OLS rotor (seed Tables 5.1–5.2):
 *  - the BVISPL hot spot grows as the wake nears the disk (λ decreasing);
 *  - as μ grows (0.164, 0.194, 0.224, 0.270 as Figs. 5.12–5.15) the hot spot
 *    grows and turns toward the advancing side; its elevation is reported
 *    as the engine gives it (the seed says "more in-plane");
 *  - for fixed dependent parameters the loading + BVI peak-to-peak is linear
 *    in C_T through zero (Fig. 5.6, model curve);
 *  - compressibility raises BVISPL, more at the higher advancing-tip Mach number. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/trim.h"

static const engine_rotor ols = {
    .blades = 2, .radius_m = 0.957, .chord_m = 0.1039, .thickness_ratio = 0.0971, .twist_deg = -10, .root_cutout = 0.2};

static engine_condition cond_of(double mu, double mh, double ct, double lambda)
{
    return (engine_condition){
        .mu = mu, .mach_hover = mh, .ct = ct, .lambda = lambda, .density_kg_m3 = 1.225, .sound_speed_m_s = 340.294};
}

typedef struct {
    double level, az, el;
} hot_spot;

/* BVISPL over a 15° x 15° hemisphere (0..75° below) at 30 ft: the maximum and
 * the energy-weighted direction of the region within 3 dB of it. */
static hot_spot hemisphere_hot_spot(const engine_condition *c, const unsigned char *effects)
{
    enum { NAZ = 24, NEL = 6 };
    engine_observer obs[NAZ * NEL];
    const double r = 9.144, d2r = M_PI / 180;
    for (int i = 0; i < NEL; i++)
        for (int j = 0; j < NAZ; j++) {
            double el = 15.0 * i * d2r, az = 15.0 * j * d2r;
            obs[i * NAZ + j] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
        }
    engine_options opt = {.samples = 256};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&ols, obs, NAZ * NEL, &opt, err, sizeof err);
    assert_non_null(ws);
    engine_result res;
    assert_int_equal(engine_evaluate(ws, c, NULL, effects, &res, err, sizeof err), 0);
    double mx = -1e9;
    for (int k = 0; k < NAZ * NEL; k++) mx = fmax(mx, res.metrics[k].bvispl_db);
    double sx = 0, sy = 0, sz = 0;
    for (int k = 0; k < NAZ * NEL; k++) {
        double L = res.metrics[k].bvispl_db;
        if (L < mx - 3) continue;
        double w = pow(10, (L - mx) / 10), el = 15.0 * (k / NAZ) * d2r, az = 15.0 * (k % NAZ) * d2r;
        sx += w * cos(el) * cos(az);
        sy += w * cos(el) * sin(az);
        sz += w * sin(el);
    }
    engine_workspace_free(ws);
    hot_spot h = {mx, fmod(atan2(sy, sx) / d2r + 360, 360), atan2(sz, hypot(sx, sy)) / d2r};
    return h;
}

static void test_hot_spot_grows_as_wake_nears_disk(void **state)
{
    (void)state;
    const double lam[] = {0.03, 0.02, 0.0135, 0.008};
    double prev = -1e9;
    for (int k = 0; k < 4; k++) {
        engine_condition c = cond_of(0.164, 0.620, 0.0054, lam[k]);
        hot_spot h = hemisphere_hot_spot(&c, NULL);
        printf("  lambda %.4f: BVISPL hot spot %.1f dB at azimuth %.0f, elevation %.0f\n", lam[k], h.level, h.az, h.el);
        assert_true(h.level > prev + 0.5);
        prev = h.level;
    }
}

static void test_hot_spot_with_advance_ratio(void **state)
{
    (void)state;
    const double mu[] = {0.164, 0.194, 0.224, 0.270};
    hot_spot h[4];
    for (int k = 0; k < 4; k++) {
        engine_condition c = cond_of(mu[k], 0.620, 0.0054, 0.0135);
        h[k] = hemisphere_hot_spot(&c, NULL);
        printf("  mu %.3f: BVISPL hot spot %.1f dB at azimuth %.0f (90 = advancing side), elevation %.0f below the "
               "plane\n",
               mu[k], h[k].level, h[k].az, h[k].el);
    }
    assert_true(h[2].level > h[0].level + 3);                  /* grows */
    assert_true(fabs(h[3].az - 90) < fabs(h[0].az - 90) - 30); /* turns toward the advancing side */
}

/* Peak-to-peak of the loading + BVI components at the 45° microphone, at
 * fixed λ (the governing parameter) and fixed dependent parameters. */
static double pp_loading_bvi(double ct, const double *params, const unsigned char *effects)
{
    engine_observer o = {-3.25 * cos(M_PI / 4) * cos(M_PI / 6), 3.25 * cos(M_PI / 4) * sin(M_PI / 6),
                         -3.25 * sin(M_PI / 4)};
    engine_options opt = {.samples = 512};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&ols, &o, 1, &opt, err, sizeof err);
    assert_non_null(ws);
    engine_condition c = cond_of(0.164, 0.620, ct, 0.0135);
    engine_result r;
    assert_int_equal(engine_evaluate(ws, &c, params, effects, &r, err, sizeof err), 0);
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < r.samples; k++) {
        double p = r.component_pa[ENGINE_COMP_LOADING][k] + r.component_pa[ENGINE_COMP_BVI][k];
        lo = fmin(lo, p);
        hi = fmax(hi, p);
    }
    engine_workspace_free(ws);
    return hi - lo;
}

/* Least-squares line through the sweep; returns R^2. */
static double line_fit(const double *x, const double *y, int n, double *slope, double *icpt)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0, ss = 0, st = 0;
    for (int k = 0; k < n; k++) {
        sx += x[k];
        sy += y[k];
        sxx += x[k] * x[k];
        sxy += x[k] * y[k];
    }
    *slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    *icpt = (sy - *slope * sx) / n;
    for (int k = 0; k < n; k++) {
        ss += pow(y[k] - (*icpt + *slope * x[k]), 2);
        st += pow(y[k] - sy / n, 2);
    }
    return 1 - ss / st;
}

/* Fig. 5.6's model curve: with the dependent parameters fixed, the vortex
 * strength (eq. 2.38) and the loading harmonics scale with C_T. At fixed λ
 * the mean wake descent (eq. 2.29 with C = 1) and the skew angle (2.26) do
 * not depend on C_T; the longitudinal and lateral inflow terms (A, B) and
 * the contraction rate (2.31b) do. With those off the geometry is
 * thrust-independent and the peak-to-peak is proportional to C_T (a line
 * through zero) up to the second-order change of α_TPP with C_T at fixed λ
 * (eq. 2.19: it tilts the free stream, μ_x and μ_z, by ~0.3° over the
 * sweep); with them on, the engine's curve bends — reported. */
static void test_peak_to_peak_linear_in_thrust(void **state)
{
    (void)state;
    const double ct[] = {0.0047, 0.0054, 0.0063, 0.0071, 0.0080}; /* the seed's sweep, Figs. 5.6-5.9 */
    double p[512], y[5], slope, icpt;
    unsigned char e[64];
    effects_defaults(p, e);
    p[EFFECTS_P_A] = 0;
    p[EFFECTS_P_B] = 0;
    p[EFFECTS_P_C] = 1;
    e[EFFECTS_WAKE_CONTRACTION] = 0;
    for (int k = 0; k < 5; k++) y[k] = pp_loading_bvi(ct[k], p, e);
    double r2 = line_fit(ct, y, 5, &slope, &icpt);
    printf("  thrust-independent geometry: %.1f .. %.1f Pa, intercept %.3f Pa (%.2f %% of C_T 0.0054), R^2 %.6f\n",
           y[0], y[4], icpt, 100 * icpt / y[1], r2);
    assert_true(r2 > 0.9995);
    assert_true(fabs(icpt) < 0.02 * y[1]);
    for (int k = 0; k < 5; k++) y[k] = pp_loading_bvi(ct[k], NULL, NULL);
    r2 = line_fit(ct, y, 5, &slope, &icpt);
    printf("  full wake model (A, B, contraction scale with lambda_i0): %.1f .. %.1f Pa, intercept %.1f Pa (%.0f %%), "
           "R^2 %.4f\n",
           y[0], y[4], icpt, 100 * icpt / y[1], r2);
    assert_true(r2 > 0.95); /* still close to a line over the seed's range */
}

static void test_compressibility_grows_with_mach(void **state)
{
    (void)state;
    unsigned char on[64], off[64];
    double p[512];
    effects_defaults(p, off);
    memcpy(on, off, sizeof on);
    on[EFFECTS_COMPRESSIBILITY] = 1;
    off[EFFECTS_COMPRESSIBILITY] = 0;
    const double mh[] = {0.50, 0.70};
    double gain[2];
    for (int k = 0; k < 2; k++) {
        engine_condition c = cond_of(0.164, mh[k], 0.0054, 0.0135);
        hot_spot a = hemisphere_hot_spot(&c, off), b = hemisphere_hot_spot(&c, on);
        gain[k] = b.level - a.level;
        printf("  M_AT %.3f: compressibility raises the BVISPL hot spot by %.2f dB\n", mh[k] * 1.164, gain[k]);
    }
    assert_true(gain[0] > 0);
    assert_true(gain[1] > gain[0] + 0.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hot_spot_grows_as_wake_nears_disk),
        cmocka_unit_test(test_hot_spot_with_advance_ratio),
        cmocka_unit_test(test_peak_to_peak_linear_in_thrust),
        cmocka_unit_test(test_compressibility_grows_with_mach),
    };
    return cmocka_run_group_tests_name("engine_trends", tests, NULL, NULL);
}
