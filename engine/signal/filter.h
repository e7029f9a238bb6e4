/*
 * filter.h — keeping a band of harmonics of one periodic record (FFTW).
 *
 * A record is one period of n uniform samples; its harmonic k is the
 * k cycles-per-record component (k = 0 the mean, k = n / 2 Nyquist for even
 * n). filter_harmonics keeps harmonics lo..hi and removes every other: out
 * is the exact trigonometric interpolant of those harmonics, computed by a
 * real-to-complex transform, zeroing, and the inverse (O(n log n)).
 *
 * Ownership: a filter_workspace owns its plans and buffers
 * (filter_free). Plans are made once, at filter_alloc, under the engine's
 * planner lock (engine/signal/fftw_lock.h), so allocation is safe from any
 * thread; one workspace must not be used by two threads at once.
 */
#ifndef FRAME_FILTER_H
#define FRAME_FILTER_H

typedef struct filter_workspace filter_workspace;

/* A workspace for records of n >= 2 samples; NULL when out of memory or
 * n < 2. */
filter_workspace *filter_alloc(int n);
void filter_free(filter_workspace *f);
int filter_samples(const filter_workspace *f);

/* out[n] = harmonics lo..hi of in[n] (both clamped to 0..n/2; none kept
 * when hi < lo, out is then zero). out may equal in. ENGINE_OK, or
 * ENGINE_EINVAL on a NULL argument. Allocation-free. */
int filter_harmonics(filter_workspace *f, const double *in, double *out, int lo, int hi);

/* The low-pass of a record without its mean: harmonics 1..hi. */
int filter_lowpass(filter_workspace *f, const double *in, double *out, int hi);

#endif
