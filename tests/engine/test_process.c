/* test_process.c — the whole Chapter 4 chain on a synthetic flyover:
 * level flight over a line of ground microphones, the received signals made
 * by the moving-source simulator (exact retarded time, 1/r), processed back
 * to virtual inflight observers and compared with the emitted waveform. */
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

#include "engine/flight/process.h"
#include "tests/engine/flyover_sim.h"

#define NMIC 3
static const double MICS[NMIC][3] = {{0.0, 0.0, 1.2}, {35.0, -150.0, 1.5}, {-20.0, 120.0, 1.1}};

typedef struct {
    sim_params s;
    track *tr;
    double *rec[NMIC];
    dedoppler_mic mic[NMIC];
} flyover;

/* Tracking at 5 Hz on the exact line; recordings cover the whole pass. */
static void flyover_make(flyover *f, const sim_params *s)
{
    f->s = *s;
    double T = (s->x_end - s->x_start) / s->speed;
    int nt = (int)(T * 5) + 1;
    double *t = malloc(sizeof(double) * (size_t)nt * 4), *x = t + nt, *y = x + nt, *z = y + nt;
    for (int i = 0; i < nt; i++) {
        t[i] = 0.2 * i;
        double p[3];
        sim_source(s, t[i], p);
        x[i] = p[0];
        y[i] = p[1];
        z[i] = p[2];
    }
    char err[128];
    f->tr = track_alloc(nt, t, x, y, z, NULL, NULL, NULL, 0.0, err, sizeof err);
    assert_non_null(f->tr);
    free(t);
    double t0 = 2.2;
    int n = (int)((T - 0.5 - t0) * s->fs);
    for (int m = 0; m < NMIC; m++) {
        f->rec[m] = malloc(sizeof(double) * (size_t)n);
        sim_record(s, MICS[m], t0, n, (uint64_t)m + 1, f->rec[m]);
        f->mic[m] = (dedoppler_mic){{MICS[m][0], MICS[m][1], MICS[m][2]}, s->fs, t0, n, f->rec[m]};
    }
}

static void flyover_free(flyover *f)
{
    track_free(f->tr);
    for (int m = 0; m < NMIC; m++) free(f->rec[m]);
}

static process_options options(const sim_params *s)
{
    process_options o = {.blades = s->blades,
                         .main_rotor_hz = s->f_main,
                         .tail_rotor_hz = s->f_main * s->tail_ratio,
                         .sound_speed_m_s = s->a0,
                         .radius_m = s->rref,
                         .bin_deg = 5.0,
                         .has_attitude = 1,
                         .tpp_pitch_deg = s->pitch_deg,
                         .min_revs = 3};
    return o;
}

static int count_progress(void *ud, double f)
{
    int *n = ud;
    (*n)++;
    return f < 0 ? 1 : 0;
}

static int stop_progress(void *ud, double f)
{
    (void)ud;
    (void)f;
    return 1;
}

static void test_flyover(void **state)
{
    (void)state;
    sim_params s = sim_default();
    flyover f, f0;
    flyover_make(&f, &s);
    sim_params s0 = s;
    s0.tail_amp_pa = 0.0; /* same flight and noise, no tail rotor */
    flyover_make(&f0, &s0);
    process_options o = options(&s);
    process_result r, r0;
    char err[200];
    int calls = 0;
    if (process_run(f.tr, f.mic, NMIC, &o, &r, count_progress, &calls, err, sizeof err)) fail_msg("%s", err);
    assert_int_equal(calls, NMIC);
    if (process_run(f0.tr, f0.mic, NMIC, &o, &r0, NULL, NULL, err, sizeof err)) fail_msg("%s", err);

    /* periods against the simulator's rotor phase (inner revolutions) */
    double pmax = 0, prms = 0;
    int pc = 0;
    for (int m = 0; m < NMIC; m++)
        for (int k = 1; k + 2 < r.mics[m].nstarts; k++) {
            double *st = r.mics[m].starts_s;
            double e = (st[k + 1] - st[k]) / sim_true_period(&s, st[k]) - 1;
            pmax = fmax(pmax, fabs(e));
            if (getenv("PDEBUG") && fabs(e) > 6e-4)
                printf("mic %d rev %d/%d t %.3f err %.4f %%\n", m, k, r.mics[m].nstarts, st[k], 100 * e);
            prms += e * e;
            pc++;
        }
    prms = sqrt(prms / pc);
    printf("   %d revolutions: period error max %.4f %%, rms %.4f %%\n", pc, 100 * pmax, 100 * prms);

    int N = r.obs[0].bin.samples, nb = 0;
    double *w = malloc(sizeof(double) * (size_t)N), cmin = 1, dmax = 0, lmax = 0;
    double tail_power = s.tail_amp_pa * s.tail_amp_pa * (0.5 + 0.08);
    assert_int_equal(r.nobs, r0.nobs);
    for (int i = 0; i < r.nobs; i++) {
        average_bin *b = &r.obs[i].bin, *b0 = &r0.obs[i].bin;
        for (int j = 0; j < N; j++) w[j] = sim_main_waveform(&s, (double)j / N, b->azimuth_deg, b->elevation_deg);
        double c = sim_best_correlation(w, b->main_pa, N);
        double d = sim_bvispl(b->main_pa, N, s.blades) - sim_bvispl(w, N, s.blades), e = 0;
        for (int j = 0; j < N; j++) e += (b->main_pa[j] - b0->main_pa[j]) * (b->main_pa[j] - b0->main_pa[j]) / N;
        if (getenv("PROCESS_VERBOSE") || c < 0.95 || fabs(d) > 1)
            printf("   mic %d az %6.1f el %5.1f revs %3d: corr %.4f dBVISPL %+.3f leak %.3f %% noise %.3f Pa\n",
                   r.obs[i].mic, b->azimuth_deg, b->elevation_deg, b->nrevs, c, d, 100 * e / tail_power, b->noise_pa);
        cmin = fmin(cmin, c);
        dmax = fmax(dmax, fabs(d));
        lmax = fmax(lmax, e / tail_power);
        nb++;
    }
    printf("   %d virtual observers (elevation %.1f..%.1f on mic 0): min correlation %.4f, "
           "max |dBVISPL| %.3f dB, max tail leakage %.3f %%\n",
           nb, r.mics[0].elevation_min_deg, r.mics[0].elevation_max_deg, cmin, dmax, 100 * lmax);
    assert_true(nb >= 30);
    assert_true(pmax < 1e-3);
    assert_true(cmin >= 0.95);
    assert_true(dmax <= 1.0);
    assert_true(lmax < 0.05);
    free(w);
    process_result_free(&r);
    process_result_free(&r0);
    flyover_free(&f0);

    /* a stop request ends the run after the first microphone */
    assert_int_equal(process_run(f.tr, f.mic, NMIC, &o, &r, stop_progress, NULL, err, sizeof err), 1);
    assert_int_equal(r.nobs, 0);
    /* errors name the field */
    o.blades = 0;
    assert_int_equal(process_run(f.tr, f.mic, NMIC, &o, &r, NULL, NULL, err, sizeof err), -1);
    assert_non_null(strstr(err, "blades"));
    o = options(&s);
    dedoppler_mic bad = f.mic[1];
    bad.start_time_s = 500.0;
    assert_int_equal(process_run(f.tr, &bad, 1, &o, &r, NULL, NULL, err, sizeof err), -1);
    assert_non_null(strstr(err, "microphones[0]"));
    flyover_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_flyover),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
