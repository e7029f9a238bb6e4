/*
 * test_footprint_loop.c — the footprint's propagation against the flight-test
 * simulator of the processing tests (tests/engine/flyover_sim.h: exact
 * retarded time, hub-frame directions from CONTRACT.md's definition, 1/r
 * from R_ref, computed independently of engine/propagation and of
 * dedoppler.c): a directional rotor (blade-passage harmonics, BVI pulses
 * ahead on the advancing side, a tail-rotor tone) flies a level pass with
 * the tip-path plane pitched 4 deg nose down; the sound exposure computed
 * from the simulated microphone recordings themselves (sum of p^2 / fs)
 * equals footprint_receiver's with the source given as the simulator's
 * waveform mean square on a 10 x 5 deg direction grid (free field, no
 * absorption), at a microphone under the track and at one 150 m to the
 * side — within 0.3 dB.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "engine/propagation/footprint.h"
#include "engine/signal/units.h"
#include "tests/engine/flyover_sim.h"

static void loop(void **state)
{
    (void)state;
    sim_params s = sim_default();
    s.noise_pa = 0, s.wander = 0;
    const double T = (s.x_end - s.x_start) / s.speed, p02 = UNITS_PREF_PA * UNITS_PREF_PA;
    /* the source table: mean square over a revolution per direction */
    enum { NAZ = 36, NEL = 25, NPSI = 2048 };
    double *ms = malloc(sizeof(double) * NAZ * NEL), freq[1] = {100.0};
    assert_non_null(ms);
    double tail_ms = 0;
    for (int k = 0; k < NPSI; k++) tail_ms += pow(sim_tail_waveform(&s, (double)k / NPSI), 2) / NPSI;
    for (int i = 0; i < NEL; i++)
        for (int j = 0; j < NAZ; j++) {
            double m = 0;
            for (int k = 0; k < NPSI; k++)
                m += pow(sim_main_waveform(&s, (double)k / NPSI, 10.0 * j, -30 + 5.0 * i), 2);
            ms[i * NAZ + j] = m / NPSI + tail_ms;
        }
    footprint_source src = {.naz = NAZ,
                            .nel = NEL,
                            .ntone = 1,
                            .el0_deg = -30,
                            .el_step_deg = 5,
                            .freq_hz = freq,
                            .ms_pa2 = ms,
                            .r_ref_m = s.rref};
    int ne = (int)floor(T / 0.5) + 1;
    footprint_emission *em = calloc((size_t)ne, sizeof *em);
    assert_non_null(em);
    for (int k = 0; k < ne; k++) {
        double tau = k * 0.5 < T ? k * 0.5 : T;
        sim_source(&s, tau, em[k].pos_m);
        em[k] = (footprint_emission){.t_s = tau,
                                     .pos_m = {em[k].pos_m[0], em[k].pos_m[1], em[k].pos_m[2]},
                                     .vel_m_s = {s.speed, 0, 0},
                                     .heading_deg = 90,
                                     .pitch_deg = s.pitch_deg,
                                     .roll_deg = 0,
                                     .weight_s = (k == 0 || k == ne - 1) ? 0.25 : 0.5};
    }
    footprint_options o = {
        .sound_speed_m_s = s.a0, .density_kg_m3 = 1.2, .ground = FOOTPRINT_GROUND_NONE, .want_bands = 1};
    footprint_workspace *w = footprint_workspace_alloc(ne, 1);
    assert_non_null(w);
    const double mics[2][3] = {{0, 0, 1.2}, {0, -150, 1.2}};
    for (int m = 0; m < 2; m++) {
        /* the recording spans the reception of emissions 0 .. T */
        double x0[3], x1[3];
        sim_source(&s, 0, x0);
        sim_source(&s, T, x1);
        double r0 = sqrt(pow(mics[m][0] - x0[0], 2) + pow(mics[m][1], 2) + pow(mics[m][2] - x0[2], 2));
        double r1 = sqrt(pow(mics[m][0] - x1[0], 2) + pow(mics[m][1], 2) + pow(mics[m][2] - x1[2], 2));
        double t0 = r0 / s.a0, t1 = T + r1 / s.a0;
        int n = (int)((t1 - t0) * s.fs);
        double *p = malloc(sizeof(double) * (size_t)n);
        assert_non_null(p);
        sim_record(&s, mics[m], t0, n, (uint64_t)m + 1, p);
        double e = 0;
        for (int i = 0; i < n; i++) e += p[i] * p[i] / s.fs;
        free(p);
        double sel_rec = 10 * log10(e / p02);
        footprint_history h;
        assert_int_equal(footprint_receiver(w, &src, 1, em, ne, &o, mics[m], &h), 0);
        double ef = 0;
        for (int k = 0; k < h.n; k++)
            for (int b = 0; b < BANDS_N; b++)
                if (isfinite(h.band_db[k * BANDS_N + b]))
                    ef += p02 * pow(10, h.band_db[k * BANDS_N + b] / 10) * h.dt_s[k];
        double sel_fp = 10 * log10(ef / p02);
        printf("microphone (%g, %g, %g) m: SEL from the recording %.2f dB, footprint %.2f dB (%+.2f)\n", mics[m][0],
               mics[m][1], mics[m][2], sel_rec, sel_fp, sel_fp - sel_rec);
        assert_true(fabs(sel_fp - sel_rec) < 0.3);
    }
    footprint_workspace_free(w);
    free(em);
    free(ms);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(loop)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
