/*
 * propagation.h — outdoor propagation from a moving source to a ground
 * receiver (issue 17): ISO 9613-1 atmospheric absorption, Delany-Bazley
 * ground impedance, the spherical-wave reflection coefficient
 * (Chien-Soroka, the form of ECAC Doc 32 / NORAH2), the band-averaged
 * ground factor, the Doppler factor and spherical spreading.
 *
 * Time convention e^{-i omega t}. Normalised impedance Z = Z_s / (rho c).
 *
 * Absorption: ISO 9613-1:1993 eqs. (3)-(5) with Annex B (the existing
 * bands_absorption_db_m of engine/signal/bands.h); propagation_air splits
 * it into the two relaxation frequencies and the constants so that a hot
 * loop evaluates alpha(f) = f^2 [c + cO / (frO + f^2/frO) + cN / (frN +
 * f^2/frN)] without pow/exp (identical to the standard's formula).
 *
 * Ground (Delany & Bazley 1970, in the Miki-free form Doc 32 uses):
 * X = rho0 f / sigma (sigma flow resistivity, Pa s/m^2),
 * Z = 1 + 0.0571 X^-0.754 + i 0.087 X^-0.732.
 * Plane-wave reflection coefficient at grazing angle psi (above the
 * ground plane): R_p = (Z sin psi - 1) / (Z sin psi + 1). Spherical wave
 * (Chien & Soroka 1975): Q = R_p + (1 - R_p) F(w), numerical distance
 * w^2 = i k r2 / 2 (sin psi + 1/Z)^2, F(w) = 1 + i sqrt(pi) w W(w), W the
 * Faddeeva function W(z) = exp(-z^2) erfc(-i z) (Humlicek's 1982 region
 * approximations, relative error < 1e-4, in the lower half plane through
 * W(-z) = 2 exp(-z^2) - W(z)); w = (1 + i)/2 sqrt(k r2) (sin psi + 1/Z).
 * sigma = infinity (or a hard ground) gives Z = infinity, R_p = Q = 1.
 *
 * Ground factor per one-third-octave band (Doc 32): the mean-square ratio of
 * direct plus reflected to direct alone, p = e^{ikr1}/r1 + Q e^{ikr2}/r2,
 * averaged over the band's frequencies f_lo..f_hi (Q taken at the band
 * centre):
 *   G = 1 + |Q|^2 (r1/r2)^2 + 2 |Q| (r1/r2) <cos(k dr + arg Q)>_band,
 *   <cos(k dr + phi)> = [sin(k_hi dr + phi) - sin(k_lo dr + phi)] / ((k_hi - k_lo) dr).
 * Hard ground: G -> 4 (+6 dB) where the band is coherent (k dr << 1) and
 * -> 2 (+3 dB) where it is not (k dr >> 1).
 *
 * Doppler: a source moving with Mach number M_r toward the receiver
 * (component of its velocity along the emission ray over c) is heard at
 * f / (1 - M_r); reception time advances by dt = (1 - M_r) d tau.
 *
 * Pure numerics, no allocation, no state: thread-safe.
 */
#ifndef FRAME_PROPAGATION_H
#define FRAME_PROPAGATION_H

#include <complex.h>

/* ---- ISO 9613-1 absorption ---- */
typedef struct {
    double t_k, rh_pct, p_pa;
    double fro_hz, frn_hz; /* oxygen and nitrogen relaxation frequencies */
    double c0, co, cn;     /* alpha_db_m(f) = f^2 (c0 + co/(frO + f^2/frO) + cn/(frN + f^2/frN)) */
} propagation_air;

/* -1 outside the standard's domain (t_k <= 0, rh < 0, p <= 0), else 0. */
int propagation_air_init(propagation_air *a, double t_k, double rh_pct, double p_pa);
/* Pure-tone absorption coefficient, dB/m. */
double propagation_alpha_db_m(const propagation_air *a, double f_hz);

/* ---- ground ---- */
/* Delany-Bazley normalised impedance at f_hz for flow resistivity sigma (Pa s/m^2), air density rho. */
double complex propagation_delany_bazley(double f_hz, double sigma_pa_s_m2, double rho_kg_m3);
/* Faddeeva function W(z) = exp(-z^2) erfc(-i z). */
double complex propagation_faddeeva(double complex z);
/* Plane-wave reflection coefficient at grazing angle psi (rad) over normalised impedance z (z = INFINITY: 1). */
double complex propagation_plane_reflection(double complex z, double psi_rad);
/* Spherical-wave reflection coefficient Q (Chien-Soroka) for wavenumber k_per_m, image path r2_m, grazing psi. */
double complex propagation_spherical_reflection(double complex z, double k_per_m, double r2_m, double psi_rad);

/* Band-averaged ground factor G (mean-square ratio, >= 0) for the band f_lo..f_hi with reflection coefficient q at
 * its centre, direct path r1, image path r2 (dr = r2 - r1 >= 0), sound speed c. */
double propagation_ground_factor(double complex q, double r1_m, double r2_m, double f_lo_hz, double f_hi_hz,
                                 double c_m_s);

/* ---- geometry ---- */
/* Doppler frequency factor 1 / (1 - mach_r) (mach_r < 1). */
double propagation_doppler(double mach_r);
/* Spherical spreading: mean-square ratio (r_ref / r)^2. */
double propagation_spreading(double r_ref_m, double r_m);

#endif
