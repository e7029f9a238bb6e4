/*
 * flyover_sim.h — a moving-source flyover simulator for the processing
 * tests (header-only: each test includes it; static inline so unused parts
 * do not warn).
 *
 * A compact source at the hub flies level and straight (heading east, the
 * tip-path plane pitched by pitch_deg) over ground microphones. It radiates
 *  - a known directional main-rotor waveform W(psi, az, el): blade-passage
 *    harmonics 1-5 and two BVI-like pulses per blade passage (derivative-of-
 *    Gaussian, strongest ahead on the advancing side below the disk), the
 *    pressure a co-moving observer at R_ref would hear;
 *  - a tail-rotor tone (its blade-passage frequency and its second harmonic),
 *    geared to the main rotor;
 *  - rotor speed wandering by +-wander around f_main (sinusoidally), so the
 *    rotor phase is psi(tau) = f0 (tau - w Tw/(2 pi) (cos(2 pi tau/Tw + c) - cos c))
 *    revolutions;
 * and each microphone receives it with the retarded time solved exactly
 * (straight line: the quadratic of eq. A.10), 1/r spreading from R_ref, and
 * Gaussian broadband noise added at the microphone.
 *
 * The hub-frame directions are computed here from their definition
 * (CONTRACT.md), independently of engine/dedoppler.c.
 */
#ifndef FRAME_FLYOVER_SIM_H
#define FRAME_FLYOVER_SIM_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <gsl/gsl_fft_real.h>

typedef struct {
    double a0, speed, altitude, x_start, x_end; /* m/s, m/s, m, m, m (flight along +x east) */
    double pitch_deg;                           /* tip-path plane, nose down < 0 */
    double f_main, wander, wander_period_s, wander_phase;
    int blades;
    double tail_ratio, tail_amp_pa; /* f_tail / f_main; tail tone amplitude at R_ref */
    int tail_blades;
    double rref, fs, noise_pa; /* R_ref; mic sample rate; noise rms at the mic */
    double main_scale;         /* multiplies W (1) */
    uint64_t seed;
} sim_params;

static inline sim_params sim_default(void)
{
    sim_params s = {.a0 = 340.3,
                    .speed = 40.0,
                    .altitude = 120.0,
                    .x_start = -650.0,
                    .x_end = 650.0,
                    .pitch_deg = -4.0,
                    .f_main = 6.53,
                    .wander = 0.01,
                    .wander_period_s = 9.0,
                    .wander_phase = 0.7,
                    .blades = 2,
                    .tail_ratio = 6.6156,
                    .tail_amp_pa = 3.0,
                    .tail_blades = 2,
                    .rref = 30.0,
                    .fs = 10000.0,
                    .noise_pa = 0.05,
                    .main_scale = 1.0,
                    .seed = 0x9e3779b97f4a7c15ULL};
    return s;
}

/* main-rotor phase in revolutions at emission time tau (source clock: t = 0 at x_start) */
static inline double sim_psi(const sim_params *s, double tau)
{
    double w = 2 * M_PI / s->wander_period_s;
    return s->f_main * (tau - s->wander / w * (cos(w * tau + s->wander_phase) - cos(s->wander_phase)));
}

static inline double sim_rotor_hz(const sim_params *s, double tau)
{
    return s->f_main * (1 + s->wander * sin(2 * M_PI / s->wander_period_s * tau + s->wander_phase));
}

/* True period of the revolution starting at tau0 (Newton on psi). */
static inline double sim_true_period(const sim_params *s, double tau0)
{
    double target = sim_psi(s, tau0) + 1.0, t = tau0 + 1.0 / s->f_main;
    for (int i = 0; i < 50; i++) {
        double d = (sim_psi(s, t) - target) / sim_rotor_hz(s, t);
        t -= d;
        if (fabs(d) < 1e-13) break;
    }
    return t - tau0;
}

static inline double sim_dgauss(double x, double w) { return -x / w * exp(0.5 - 0.5 * x * x / (w * w)); }

/* W(psi, az, el): the emitted main-rotor waveform at R_ref (Pa); psi in
 * revolutions, angles in degrees. Periodic per blade passage. */
static inline double sim_main_waveform(const sim_params *s, double psi, double az_deg, double el_deg)
{
    const double d = M_PI / 180.0;
    double az = az_deg * d, el = el_deg * d;
    double bp = psi * s->blades; /* blade passages */
    double p = 0.0;
    double ce = cos(el); /* azimuthal variation fades toward the pole: single-valued on the sphere */
    for (int m = 1; m <= 5; m++) {
        double a = (3.0 / m) * (0.55 + 0.45 * sin(el + 0.3)) * (1.0 + 0.2 * cos(az) * ce);
        p += a * cos(2 * M_PI * m * bp + 0.4 * m + 0.05 * sin(el) + 0.03 * cos(az) * ce);
    }
    double x = bp - floor(bp);
    double fwd = exp(-pow((az_deg - 150.0) / 70.0, 2)) + exp(-pow((az_deg - 150.0 + 360.0) / 70.0, 2));
    fwd = fwd * ce + 0.5 * (1 - ce);
    double below = sin(el + 0.2) > 0 ? sin(el + 0.2) : 0.0;
    double b1 = 12.0 * (0.25 + 0.75 * fwd) * (0.3 + 0.7 * below);
    double b2 = 5.0 * (0.5 + 0.5 * cos(az - 4.4) * ce) * (0.4 + 0.6 * sin(el > 0 ? el : 0));
    for (int k = -1; k <= 1; k++) {
        p += b1 * sim_dgauss(x - 0.31 + k, 0.012);
        p += b2 * sim_dgauss(x - 0.62 + k, 0.018);
    }
    return s->main_scale * p;
}

static inline double sim_tail_waveform(const sim_params *s, double psi_main)
{
    double bt = s->tail_ratio * psi_main * s->tail_blades + 0.137;
    return s->tail_amp_pa * (cos(2 * M_PI * bt) + 0.4 * cos(4 * M_PI * bt + 1.0));
}

/* source position at source time tau (level, east) */
static inline void sim_source(const sim_params *s, double tau, double x[3])
{
    x[0] = s->x_start + s->speed * tau;
    x[1] = 0.0;
    x[2] = s->altitude;
}

/* Hub-frame direction of ground vector d for heading east, pitch p. */
static inline void sim_direction(const sim_params *s, const double d[3], double *az, double *el)
{
    double th = s->pitch_deg * M_PI / 180.0;
    /* forward = east; pitched forward axis and normal; starboard = south */
    double f1[3] = {cos(th), 0, sin(th)}, u1[3] = {-sin(th), 0, cos(th)}, rt[3] = {0, -1, 0};
    double hx = -(d[0] * f1[0] + d[2] * f1[2]), hy = d[1] * rt[1], hz = d[0] * u1[0] + d[2] * u1[2];
    double r = sqrt(hx * hx + hy * hy + hz * hz);
    *az = atan2(hy, hx) * 180.0 / M_PI;
    if (*az < 0) *az += 360.0;
    *el = asin(-hz / r) * 180.0 / M_PI;
}

/* exact emission time (straight line, the quadratic of eq. A.10) */
static inline double sim_emission(const sim_params *s, const double mic[3], double t)
{
    double q = mic[0] - s->x_start - s->speed * t, M = s->speed / s->a0;
    double y2 = mic[1] * mic[1] + (mic[2] - s->altitude) * (mic[2] - s->altitude);
    return t - M * q / (s->a0 * (1 - M * M)) - sqrt(q * q + (1 - M * M) * y2) / (s->a0 * (1 - M * M));
}

static inline double sim_gauss(uint64_t *st)
{
    double u[2];
    for (int i = 0; i < 2; i++) { /* xorshift64* */
        *st ^= *st >> 12;
        *st ^= *st << 25;
        *st ^= *st >> 27;
        u[i] = ((*st * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
    }
    return sqrt(-2 * log(u[0] + 1e-300)) * cos(2 * M_PI * u[1]);
}

/* Recording of one microphone from reception time t0 for n samples
 * (recording clock = source clock). noise_seed decorrelates microphones. */
static inline void sim_record(const sim_params *s, const double mic[3], double t0, int n, uint64_t noise_seed,
                              double *p)
{
    uint64_t st = s->seed ^ (noise_seed * 0x2545F4914F6CDD1DULL) ^ 0x1234567ULL;
    for (int i = 0; i < n; i++) {
        double t = t0 + i / s->fs, tau = sim_emission(s, mic, t), x[3], az, el;
        sim_source(s, tau, x);
        double d[3] = {mic[0] - x[0], mic[1] - x[1], mic[2] - x[2]};
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        sim_direction(s, d, &az, &el);
        double psi = sim_psi(s, tau);
        double src = sim_main_waveform(s, psi, az, el) + sim_tail_waveform(s, psi);
        p[i] = src * s->rref / r + s->noise_pa * sim_gauss(&st);
    }
}

/* ---- what the tests measure on a recovered revolution (independent of the
 * engine's metrics) ---- */

/* Max over circular lags of the Pearson correlation of a and b (one revolution each). */
static inline double sim_best_correlation(const double *a, const double *b, int N)
{
    double ma = 0, mb = 0, sa = 0, sb = 0, best = -1;
    for (int j = 0; j < N; j++) {
        ma += a[j] / N;
        mb += b[j] / N;
    }
    for (int j = 0; j < N; j++) {
        sa += (a[j] - ma) * (a[j] - ma);
        sb += (b[j] - mb) * (b[j] - mb);
    }
    for (int l = 0; l < N; l++) {
        double s = 0;
        for (int j = 0; j < N; j++) s += (a[j] - ma) * (b[(j + l) % N] - mb);
        best = fmax(best, s / sqrt(sa * sb));
    }
    return best;
}

/* BVISPL: blade-passage harmonics 6-40 (rotor harmonics 6b..40b) of one
 * revolution of N samples (a power of two), dB re 20 uPa, by GSL's FFT. */
static inline double sim_bvispl(const double *p, int N, int blades)
{
    double *x = malloc(sizeof(double) * (size_t)N), e = 0;
    memcpy(x, p, sizeof(double) * (size_t)N);
    gsl_fft_real_radix2_transform(x, 1, (size_t)N);
    for (int m = 6; m <= 40 && m * blades < N / 2; m++) {
        double a = 2 * hypot(x[m * blades], x[N - m * blades]) / N; /* amplitude */
        e += a * a / 2;
    }
    free(x);
    return 10 * log10(e / (20e-6 * 20e-6));
}

#endif
