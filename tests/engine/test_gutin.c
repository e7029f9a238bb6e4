/*
 * test_gutin.c — steady loading noise against Gutin's far-field formula.
 *
 * Gutin (1936) for B blades carrying steady thrust T and torque Q, hover /
 * static, compact chord: the rms pressure of blade-passage harmonic m at
 * distance r and angle theta from the forward (thrust) axis is
 *   p_m = m B Omega / (2 sqrt2 pi c r) | -T cos(theta) + Q c / (Omega R_e^2) |
 *         J_mB(m B Omega R_e sin(theta) / c),
 * summed here over radius for the triangular spanwise distribution
 * (dT/dr and dQ/dr = r dD/dr, every ring's far-field harmonic has the same
 * phase). The engine runs with only the loading effect (T0 = 1, D0 = 0.08,
 * no other harmonic), compact, mu = 0. Observers below the plane are behind
 * the rotor (theta = 90 + elevation). Criterion: the first three harmonics
 * within 0.5 dB at elevations 0..60 deg, at 50 R and 100 R.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <gsl/gsl_sf_bessel.h>
#include <math.h>
#include <stdio.h>

#include "engine/effects.h"
#include "engine/engine.h"

#define NOBS 10

static const double R = 2.385, CH = 0.17, RC = 0.18, RHO = 1.19, A0 = 338.2, MH = 0.58, CT = 0.0061, D0 = 0.08;
static const int B = 3;

/* Gutin rms pressure of blade-passage harmonic m. */
static double gutin(int m, double robs, double el)
{
    const double omega = MH * A0 / R, fnom = CT * RHO * M_PI * R * R * pow(MH * A0, 2);
    const double T = fnom, D = D0 * fnom, st = cos(el), ct = -sin(el);
    const int nq = 4000;
    double sum = 0.0;
    for (int q = 0; q < nq; q++) {
        double r = R * (RC + (1.0 - RC) * (q + 0.5) / nq), dr = R * (1.0 - RC) / nq;
        double wr = 2.0 * r / (R * R * (1.0 - RC * RC)); /* triangular, integral 1 over [rc R, R] */
        double dT = T * wr * dr, dQ = D * wr * dr * r;
        sum += (-dT * ct + dQ * A0 / (omega * r * r)) * gsl_sf_bessel_Jn(m * B, m * B * omega * r * st / A0);
    }
    return m * B * omega / (2.0 * sqrt(2.0) * M_PI * A0 * robs) * fabs(sum);
}

static void gutin_harmonics(void **state)
{
    (void)state;
    engine_rotor rot = {0};
    rot.blades = B;
    rot.radius_m = R;
    rot.chord_m = CH;
    rot.thickness_ratio = 0.12;
    rot.twist_deg = -8.0;
    rot.root_cutout = RC;
    engine_observer ob[NOBS];
    const double dist[2] = {50.0, 100.0}, els[5] = {0, 15, 30, 45, 60};
    for (int d = 0; d < 2; d++)
        for (int e = 0; e < 5; e++) {
            double el = els[e] * M_PI / 180.0, az = (37.0 + 61.0 * e) * M_PI / 180.0, r = dist[d] * R;
            ob[d * 5 + e] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
        }
    engine_options opt = {0};
    opt.samples = 1024;
    opt.thickness_model = ENGINE_THICKNESS_COMPACT;
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&rot, ob, NOBS, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[256];
    unsigned char fx[64] = {0};
    effects_defaults(p, fx);
    for (int i = 0; i < effects_count(); i++) fx[i] = 0;
    fx[EFFECTS_LOADING] = 1;
    for (int i = EFFECTS_P_T0; i < EFFECTS_NCORE; i++) p[i] = 0.0;
    p[EFFECTS_P_T0] = 1.0;
    p[EFFECTS_P_D0] = D0;
    engine_condition c = {0.0, MH, CT, 0.04, RHO, A0, 0, 0.0};
    engine_result res;
    if (engine_evaluate(ws, &c, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    double worst = 0.0;
    for (int o = 0; o < NOBS; o++) {
        double amp[513];
        assert_int_equal(engine_harmonics(res.pressure_pa + (size_t)o * res.samples, res.samples, amp, NULL), 0);
        for (int m = 1; m <= 3; m++) {
            double g = gutin(m, dist[o / 5] * R, els[o % 5] * M_PI / 180.0);
            double db = 20.0 * log10(amp[m * B] / sqrt(2.0) / g);
            printf("   r = %3.0f R  elevation %2.0f  harmonic %d  engine %.4e Pa rms  Gutin %.4e  diff %+.3f dB\n",
                   dist[o / 5], els[o % 5], m, amp[m * B] / sqrt(2.0), g, db);
            worst = fmax(worst, fabs(db));
            assert_true(fabs(db) < 0.5);
        }
    }
    printf("   worst |difference| %.3f dB\n", worst);
    engine_workspace_free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(gutin_harmonics)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
