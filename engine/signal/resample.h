/*
 * resample.h — band-limited (Fourier) resampling of one period.
 *
 * x[n] holds one period of a periodic signal sampled uniformly; y[m]
 * receives the same period at m uniform samples, y_j = s(j T / m), where s
 * is the trigonometric interpolant of x truncated to the harmonics
 * k = 0 .. h, h = min(n, m)/2 - 1 (integer division):
 *     s(t) = a_0 + sum_{k=1..h} a_k cos(2 pi k t/T) + b_k sin(2 pi k t/T),
 *     a_k = (2 - [k = 0]) / n sum_i x_i cos(2 pi k i/n),  b_k = 2/n sum_i x_i sin(2 pi k i/n).
 * The Nyquist line of an even length is dropped (a real series does not
 * determine its sine part, and keeping half of it would make n -> m -> n
 * depend on the phase), and for an odd min(n, m) the last harmonic
 * (min-1)/2 is dropped too: exactly what identification's former direct-DFT
 * resampler did, so a condition loads the same samples as before. Hence
 * n -> m -> n reproduces x exactly (to rounding) when m > n and x has no
 * content at or above harmonic n/2 (for odd n: (n-1)/2).
 *
 * Computed by FFTW (r2c of length n, c2r of length m); the plans are made
 * once in resample_alloc under the engine's planner lock (fftw_lock.h), and
 * resample_run neither plans nor allocates.
 *
 * Ownership: a workspace owns its plans and buffers (resample_free); one per
 * thread (resample_run on distinct workspaces is thread-safe).
 */
#ifndef FRAME_ENGINE_SIGNAL_RESAMPLE_H
#define FRAME_ENGINE_SIGNAL_RESAMPLE_H

#include <stddef.h>

#define RESAMPLE_MAX_SAMPLES (1 << 24)

typedef struct resample_workspace resample_workspace;

/* From n to m samples, 1 <= n, m <= RESAMPLE_MAX_SAMPLES. NULL with err
 * filled (engine_error: ENGINE_EINVAL, ENGINE_ENOMEM) and *status set when
 * status is not NULL. */
resample_workspace *resample_alloc(int n, int m, int *status, char *err, size_t errn);
void resample_free(resample_workspace *w);
int resample_in_length(const resample_workspace *w);
int resample_out_length(const resample_workspace *w);

/* y[m] from x[n] (may not alias). ENGINE_OK, or ENGINE_EINVAL on NULL. */
int resample_run(resample_workspace *w, const double *x, double *y);

#endif
