/*
 * average.h — rotor harmonic noise separation along one virtual observer's
 * path (seed §4.3, Figs. 4.5, 4.7, 4.12; §4.5 eq. 4.5).
 *
 * Input: one de-Dopplerized signal (uniform in emission time), the hub-frame
 * direction of every sample, and the main rotor's revolution start times
 * (from ricker_* or a once-per-rev sensor). Per angular bin of bin_deg
 * along the path (the great-circle angle swept by the virtual observer,
 * measured at each revolution's middle: many revolutions near the horizon,
 * few underneath, Fig. 4.7):
 *  1. the main rotor: every revolution of the bin resampled to `samples`
 *     points (after a zero-phase FFT low-pass below `samples`/2 rotor
 *     harmonics so that the resampling does not alias), re-phased to the
 *     central revolution by the peak of their circular cross-correlation
 *     (within +-max_lag of a revolution, parabolic sub-sample peak,
 *     Fig. 4.12), and averaged;
 *     (while the tail rotor is still unknown this first pass is a plain
 *     average: the tail tone would steer the cross-correlation);
 *  2. the tail rotor: geared to the main rotor (tail phase = tail_ratio x main
 *     phase), its revolutions are averaged after subtracting the main
 *     rotor's periodic part of step 1;
 *  3. the main rotor again, re-phased, after subtracting the tail's periodic
 *     part; steps 2-3 once more (the iteration of the separation);
 *  4. the residual (signal minus both periodic parts) as a one-sided Welch
 *     power spectral density (Hann, 50 % overlap), Pa^2/Hz.
 * Quality: spread_pa, the RMS over the revolution of the standard deviation
 * across the bin's aligned revolutions; noise_pa = spread_pa / sqrt(K), the
 * standard deviation of the averaged signal (CONTRACT.md noise_pa); and the
 * moving standard deviation of eq. 4.5 of the per-revolution level (dB re
 * 20 uPa) along the whole path, averaged over the bin's revolutions.
 * The first and last revolution of the path are not used (their start
 * times rest on one-sided fits).
 *
 * Ownership: average_run allocates the bins and their arrays;
 * average_result_free releases them. Inputs are borrowed for the call.
 * Re-entrant (GSL radix-2 FFTs, no planner).
 * Errors: 0 / -1 with a message in err[n].
 */
#ifndef FRAME_AVERAGE_H
#define FRAME_AVERAGE_H

#include <stddef.h>

#define AVERAGE_MAX_SAMPLES 8192 /* per revolution */
#define AVERAGE_MAX_BINS    4096

typedef struct {
    int samples;       /* per main revolution, power of two (0: 1024) */
    int tail_samples;  /* per tail revolution, power of two (0: 256) */
    double bin_deg;    /* angular bin along the path (0: 5) */
    int min_revs;      /* fewer revolutions: no bin (0: 2) */
    double tail_ratio; /* f_tail / f_main; 0: no tail rotor */
    double max_lag;    /* re-phasing search, fraction of a revolution (0: 0.03) */
    int no_rephase;    /* 1: plain ensemble average */
    int spectrum_len;  /* Welch segment, power of two (0: 2048) */
    int moving_half;   /* N of eq. 4.5, in revolutions (0: 3) */
} average_options;

typedef struct {
    double azimuth_deg, elevation_deg; /* mean direction of the bin's revolutions */
    double path_deg;                   /* start of the bin along the path */
    int first_rev, nrevs;
    double period_s; /* mean main-rotor period */
    int samples;
    double *main_pa; /* [samples], one main revolution */
    int tail_samples, tail_nrevs;
    double tail_period_s;
    double *tail_pa; /* [tail_samples], one tail revolution (NULL: no tail) */
    double spread_pa, noise_pa;
    double moving_std_db, level_db; /* eq. 4.5 along the path; mean revolution level */
    double *lag_samples;            /* [nrevs] re-phasing shift of each revolution */
    int nfreq;
    double df_hz;
    double *residual_psd; /* [nfreq], Pa^2/Hz at k df_hz */
} average_bin;

typedef struct {
    int nbins;
    average_bin *bins;
} average_result;

/* p[n] at fs from emission time t0_s; az/el[n] per sample (degrees);
 * starts[nstarts] revolution boundaries (s, same clock). */
int average_run(const double *p, int n, double t0_s, double fs_hz, const double *az_deg, const double *el_deg,
                const double *starts, int nstarts, const average_options *opt, average_result *out, char *err,
                size_t errn);
void average_result_free(average_result *r);

/* Eq. 4.5: sigma_k = sqrt(1/(2N) sum_{n=k-N}^{k+N} (x_n - xbar_n)^2), xbar_n the
 * central (2N+1)-point moving average; windows truncated at the ends. */
void average_moving_std(const double *x, int n, int half, double *sigma);

/* Lag (samples, fractional) that best aligns b to a: b shifted by the lag
 * (b'[j] = b[j + lag]) maximises the circular cross-correlation with a,
 * searched over |lag| <= max_lag. N a power of two; work[3 N] scratch. */
double average_xcorr_lag(const double *a, const double *b, int N, int max_lag, double *work);

/* b'[j] = b[j + lag] by a circular Fourier shift (in place); work[N]. */
int average_circular_shift(double *b, int N, double lag, double *work);

/* Standard deviation between repeated runs of a quantity per direction:
 * values[run * n + i] -> std[i] (n - 1 denominator; NAN values skipped). */
void average_between_runs(const double *values, int runs, int n, double *std);

#endif
