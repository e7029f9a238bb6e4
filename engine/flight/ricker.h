/*
 * ricker.h — a virtual once-per-revolution sensor from the acoustic signal
 * itself (seed §4.3, eqs. 4.2-4.3, Fig. 4.6).
 *
 * The continuous wavelet transform (eq. 4.2)
 *   U(a, t) = integral u(t') a^-1/2 xi((t - t')/a) dt'
 * with the Ricker wavelet (eq. 4.3)
 *   xi(x) = (1 - x^2/sigma^2) exp(-x^2 / (2 sigma^2)) / (sigma^3 sqrt(2 pi)),
 * whose Fourier transform is xi^(w) = w^2 exp(-sigma^2 w^2 / 2) (real, even:
 * a zero-phase band-pass), peaking at w = sqrt(2)/sigma; scale a therefore
 * analyses frequency f = sqrt(2) / (2 pi sigma a). U is computed for every
 * scale by one forward FFT of the (zero-padded) signal and one inverse FFT
 * per scale (GSL radix-2: re-entrant, no planner).
 *
 * Blade passages: at each instant the scale of largest power U^2 over
 * 90-110 % of the nominal blade-passage frequency is taken and its signed U
 * followed; a blade passage is a maximum of it, searched 0.7-1.3 blade
 * periods after the previous one (the first within the first 1.3 periods
 * after the edge transient), refined to a fraction of a sample by a parabola
 * through the three samples around it. One revolution = b passages.
 *
 * Ownership: callers own every array; functions allocate only scratch that
 * they free before returning. Re-entrant.
 * Errors: 0 / -1 with a message in err[n].
 */
#ifndef FRAME_RICKER_H
#define FRAME_RICKER_H

#include <stddef.h>

#define RICKER_MAX_SAMPLES (1 << 25)
#define RICKER_MAX_SCALES  64

typedef struct {
    double passage_hz; /* nominal blade-passage frequency b * f_rotor */
    double lo, hi;     /* band as fractions of it; 0: 0.9 and 1.1 */
    int scales;        /* scales across the band; 0: 11 */
    double sigma;      /* wavelet shape; 0: 1 */
} ricker_options;

/* Scale a (s) whose Ricker wavelet peaks at f_hz. */
double ricker_scale(double f_hz, double sigma);

/* Ricker wavelet xi(x) of eq. 4.3. */
double ricker_wavelet(double x, double sigma);

/* U(a, t_k) of u[n] sampled at fs, for one scale a (s), into out[n]. */
int ricker_transform(const double *u, int n, double fs_hz, double a_s, double sigma, double *out, char *err,
                     size_t errn);

/* Blade-passage times (s, on the clock where sample 0 is at t0_s) into
 * times[max]; *count receives how many. */
int ricker_passages(const double *u, int n, double t0_s, double fs_hz, const ricker_options *opt, double *times,
                    int max, int *count, char *err, size_t errn);

/* Revolution start times from passages: every blades-th passage, starting
 * with the first, after a local quadratic least-squares fit of passage time
 * against passage index over +-smooth passages (0: the raw passages). The
 * rotor speed wanders over seconds while a passage time carries the noise of
 * the band-limited wavelet signal, so the fit (over a few revolutions)
 * removes jitter without following the noise. The first and last start rest
 * on a one-sided fit and are the least certain. Returns the number of starts
 * (revolutions + 1 boundaries). */
int ricker_revolutions(const double *passages, int np, int blades, int smooth, double *starts, int max);

#endif
