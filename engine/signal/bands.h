/*
 * bands.h — one-third-octave band levels from a harmonic spectrum, and
 * ISO 9613-1 atmospheric absorption, for the hemisphere interchange formats.
 *
 * Bands: IEC 61260-1 base-10 one-third-octave bands, band number x = -20..10
 * (index k = x + 20 = 0..30), exact midband frequency fm = 1000 * 10^(x/10)
 * Hz (nominal 10, 12.5, 16, ... 10000), edges fm * 10^(-1/20) and
 * fm * 10^(+1/20). Edge convention: a frequency f belongs to band k when
 * lo_k <= f < hi_k (lower edge in, upper edge out), so a tone exactly on a
 * shared edge lands in the upper band and every f in [8.913, 11220.2) Hz
 * lands in exactly one band.
 *
 * Energy: harmonic n of a periodic signal (amplitude A_n, frequency n f1)
 * has mean square A_n^2 / 2; the Nyquist bin of an even-length DFT (a
 * cosine sampled at its extrema) A_n^2; harmonic 0 (the mean) none. Each
 * harmonic's mean square goes whole into its band, so the band sum is the
 * overall level of the harmonics inside 8.9 Hz - 11.2 kHz; the energy
 * outside is reported separately.
 *
 * Pure numerics: no allocation, no global state.
 */
#ifndef FRAME_BANDS_H
#define FRAME_BANDS_H

#define BANDS_N        31
#define BANDS_FLOOR_DB (-100.0) /* levels below it are "no energy" in the formats */

/* Nominal (preferred) midband frequency of band k, Hz (10 ... 10000). */
double bands_nominal_hz(int k);
/* Exact midband frequency 1000 * 10^((k - 20)/10), Hz. */
double bands_center_hz(int k);
/* Band edges lo, hi (Hz) of band k; either pointer may be NULL. */
void bands_edges(int k, double *lo_hz, double *hi_hz);
/* Band index of f_hz under the edge convention above, or -1 outside. */
int bands_index(double f_hz);

/* Mean square (Pa^2) per band of harmonics amp_pa[0..nharm-1] (Pa
 * amplitude; harmonic n at n * f1_hz). last_is_nyquist: amp_pa[nharm-1] is
 * the Nyquist bin of an even-length DFT. ms_pa2[BANDS_N] receives the band
 * energies; *outside_pa2 (may be NULL) the energy of harmonics n >= 1 that
 * fall in no band. Returns 0, or -1 on bad arguments. */
int bands_from_harmonics(const double *amp_pa, int nharm, double f1_hz, int last_is_nyquist, double *ms_pa2,
                         double *outside_pa2);

/* 10 lg(ms / pref^2); -INFINITY for ms <= 0. */
double bands_level_db(double ms_pa2);
/* Energy sum of n levels in dB (non-finite entries contribute nothing);
 * -INFINITY when none does. */
double bands_sum_db(const double *level_db, int n);

/* ISO 9613-1:1993 eqs. (3)-(5) and Annex B: pure-tone absorption
 * coefficient in dB/m at f_hz for temperature t_k (K), relative humidity
 * rh_pct (%) and pressure p_pa (Pa). NAN outside its domain (f <= 0,
 * t_k <= 0, rh < 0, p <= 0). */
double bands_absorption_db_m(double f_hz, double t_k, double rh_pct, double p_pa);
/* A level moved from radius r0 to r (m) with spherical spreading and the
 * absorption alpha (dB/m) over the path between:
 * L(r) = L(r0) + 20 lg(r0 / r) - alpha (r - r0). */
double bands_move_db(double level_r0_db, double r0_m, double r_m, double alpha_db_m);

#endif
