/*
 * metrics.h — acoustic metrics of one revolution via FFTW.
 *
 * Harmonic n of a signal of N samples over one revolution has amplitude
 * A_n = 2 |X_n| / N (X the DFT; the Nyquist bin counts once) and the
 * phase of cos(n Omega t + phase_n). Levels re 20 uPa, mean removed:
 * OASPL = all harmonics, LFSPL = blade-passage harmonics 1-5, BVISPL =
 * blade-passage harmonics 6-40 (rotor harmonics m b), dBA = every harmonic
 * weighted by IEC 61672 A-weighting at its frequency.
 *
 * Ownership: metrics_workspace owns its FFTW plan and buffers. Plans are
 * created under the engine's one planner lock (fftw_lock.h; FFTW's planner
 * is not thread-safe);
 * metrics_compute on distinct workspaces is thread-safe.
 */
#ifndef FRAME_METRICS_H
#define FRAME_METRICS_H

#include "engine/engine.h"

#define METRICS_BVI_LO 6
#define METRICS_BVI_HI 40
#define METRICS_LF_HI  5

typedef struct metrics_workspace metrics_workspace;

metrics_workspace *metrics_alloc(int samples);
void metrics_free(metrics_workspace *w);

/* Metrics of p[samples] (one revolution of period_s, blades per rotor).
 * amp/phase (each [samples/2 + 1] or NULL) receive the harmonic amplitudes
 * (Pa) and phases (rad) of rotor harmonics 0..samples/2 (harmonic 0: the
 * mean, as |mean| and phase 0 or pi). */
int metrics_compute(metrics_workspace *w, const double *p, double period_s, int blades, engine_metrics *m, double *amp,
                    double *phase);

/* Metrics of p + q (one revolution each) when q holds lines placed at the
 * nearest rotor harmonic from other frequencies (metrics_place): over a long
 * time such a line and p's line at that harmonic do not interfere, so their
 * mean squares add, except at harmonics h with coherent[h] (q's line is
 * truly at h). Peak-to-peak of p + q. */
int metrics_compute_split(metrics_workspace *w, const double *p, const double *q, const unsigned char *coherent,
                          double period_s, int blades, engine_metrics *m);

/* IEC 61672-1 A-weighting in dB at f_hz, and as a mean-square gain
 * 10^(A/10) (no log or pow: the footprint weights every received tone). */
double metrics_a_weighting_db(double f_hz);
double metrics_a_weighting_gain(double f_hz);

/* Band-limited (Fourier) resampling of one period from nlo to nhi >= nlo
 * samples; plans made under the same lock. hi may not alias lo. */
typedef struct metrics_upsampler metrics_upsampler;
metrics_upsampler *metrics_upsampler_alloc(int nlo, int nhi);
void metrics_upsampler_free(metrics_upsampler *u);
void metrics_upsample(metrics_upsampler *u, const double *lo, double *hi);

/* A signal periodic over T / ratio (n samples of that shorter period, e.g.
 * the tail rotor over its own revolution) placed on one period T (n samples)
 * so that the record is exactly periodic: harmonic h (frequency h ratio / T)
 * goes with its amplitude and phase at t = 0 to rotor harmonic
 * round(h ratio), the nearest line a record of length T resolves (error <=
 * 1 / (2 T)), aliased as sampling n times per T aliases it (so the mean
 * square and the value at t = 0 are kept: Parseval). With an integer ratio
 * this is the exact resampling. out may not alias in. */
/* The placed record is added into out. */
typedef struct metrics_placer metrics_placer;
metrics_placer *metrics_placer_alloc(int n);
void metrics_placer_free(metrics_placer *p);
void metrics_place(metrics_placer *p, const double *in, double ratio, double *out);

#endif
