/*
 * levels.h — single-event noise metrics from a level history (issue 17).
 *
 * A history is n samples (t_k, L_k) at strictly increasing reception times,
 * the level varying linearly in dB between samples (the quasi-steady level
 * of a rotor: the mean square over a revolution, sampled along the path).
 *
 * - SEL: 10 lg( sum_k ms_k dt_k / (p0^2 * 1 s) ), the energy integral with
 *   the samples' own reception-time weights dt_k (levels_sel_db).
 * - LAmax: the largest sample, refined by the parabola through it and its
 *   neighbours (in dB against time), never below the sample itself.
 * - LASmax: IEC 61672-1 exponential time weighting "slow", tau = 1 s:
 *   L_S(t) = 10 lg( (1/tau) int_{-inf}^{t} ms(x) e^{-(t-x)/tau} dx / p0^2 ),
 *   integrated exactly for a mean square constant over sub-steps of at most
 *   LEVELS_SLOW_SUBSTEP_S (mid-point value, linear-in-dB interpolation).
 *   Before the first sample the mean square is zero.
 * - time above a threshold: the total time the piecewise-linear history is
 *   above it (crossings interpolated).
 * - EPNL: ICAO Annex 16 Vol. I App. 2 / 14 CFR 36 App. A: noy values by the
 *   mathematical formulation (Table A36-3), PNL = 40 + (10/lg 2) lg N with
 *   N = n_max + 0.15 (sum n - n_max), the ten-step tone correction PNLT =
 *   PNL + C_max (Table A36-2; 500 Hz in the middle range), PNLTM the
 *   largest PNLT, the duration correction D = 10 lg( sum_{k1..k2} 10^{PNLT/10}
 *   dt / 10 s ) - PNLTM over the contiguous interval between the first and
 *   the last sample within 10 dB of PNLTM, EPNL = PNLTM + D + Delta_B with the
 *   band-sharing adjustment of Annex 16 Vol. I App. 2 4.4.2: Delta_B = PNLTA -
 *   PNLTM, PNLTA = PNL(kM) + the mean of C over the PNLTM record kM and the
 *   records either side (those that exist), applied only when positive.
 *   Bands: the 24 one-third-octave bands 50 Hz .. 10 kHz (band index 7..30 of
 *   engine/signal/bands.h).
 *
 * Pure numerics, no allocation, thread-safe.
 */
#ifndef FRAME_LEVELS_H
#define FRAME_LEVELS_H

#define LEVELS_SLOW_TAU_S     1.0
#define LEVELS_SLOW_SUBSTEP_S 0.02
#define LEVELS_PNL_BANDS      24
#define LEVELS_PNL_FIRST_BAND 7 /* 50 Hz in bands.h numbering */
#define LEVELS_EPNL_DT_S      0.5

/* SEL (dB re 20 uPa^2 s / 1 s) of mean squares ms[k] (Pa^2) held for dt[k] seconds; -INFINITY without energy. */
double levels_sel_db(const double *ms_pa2, const double *dt_s, int n);
/* Maximum of the history; *t_max (may be NULL) its time. -INFINITY for n < 1. */
double levels_max_db(const double *t_s, const double *l_db, int n, double *t_max);
/* Maximum of the exponentially time-weighted level (time constant tau_s). */
double levels_weighted_max_db(const double *t_s, const double *l_db, int n, double tau_s);
/* Seconds above threshold_db. */
double levels_time_above_s(const double *t_s, const double *l_db, int n, double threshold_db);
/* The history at m uniform times t0 + j dt (linear in dB; below the first and after the last sample: -INFINITY). */
void levels_resample_db(const double *t_s, const double *l_db, int n, double t0_s, double dt_s, int m, double *out);

/* Perceived noisiness (noy) of one band (0..23) at spl_db. */
double levels_noy(int band, double spl_db);
/* PNL (PNdB) of 24 band levels; -INFINITY when no band is noisy. */
double levels_pnl(const double spl_db[LEVELS_PNL_BANDS]);
/* Tone correction C_max (dB) of 24 band levels. */
double levels_tone_correction(const double spl_db[LEVELS_PNL_BANDS]);
/* The band-sharing adjustment Delta_B (dB, >= 0) of n spectra whose PNLTM record is km. */
double levels_band_sharing_db(const double *spl_db, int n, int km);
/* EPNL of n spectra spl_db[k * 24 + i] at dt_s (0.5 s in the standard), band-sharing adjustment included.
 * 0, or -1 without a noisy sample. pnltm, duration_db (may be NULL) receive PNLTM (unadjusted) and D. */
int levels_epnl(const double *spl_db, int n, double dt_s, double *epnl_db, double *pnltm_db, double *duration_db);

#endif
