/*
 * loading.h — the lower-harmonic loading model of eq. 2.22 on the source
 * azimuth grid, and its unit-harmonic basis.
 *
 * Loads per blade: normal (thrust, +e3) force per span
 *   N(r, psi) = F_nom / b * w(r) * T(psi),  T = T0 + sum_n Tnc cos n psi + Tns sin n psi,
 * in-plane drag opposing the blade's motion D(r, psi) likewise with D(psi),
 * F_nom = C_T rho A (Omega R)^2 (= pi C_T in rho (Omega R)^2 R^2 units), w the
 * triangular weight of blade.h (zero at the hub, peak at the tip, sum w dr
 * = 1 over the blade's strips), applied at the quarter chord.
 *
 * Basis index: 0 = T0, 2n-1 = Tnc, 2n = Tns (n = 1..EFFECTS_HARMONICS), then
 * the same for D starting at LOADING_NBASIS / 2: the order of the core
 * parameter vector from EFFECTS_P_T0 on.
 */
#ifndef FRAME_LOADING_H
#define FRAME_LOADING_H

#include "engine/effects.h"

#define LOADING_NHALF  (1 + 2 * EFFECTS_HARMONICS)
#define LOADING_NBASIS (2 * LOADING_NHALF)

/* Harmonic tables for the grid phi_i = 2 pi i / n: cn[(h-1) n + i] = cos h phi_i,
 * sn likewise, h = 1..EFFECTS_HARMONICS. */
void loading_tables(int n, double *cn, double *sn);

/* Fourier series of coefficients c[0..LOADING_NHALF-1] (c0, c1c, c1s, ...) and
 * its derivative in psi, on the grid. */
void loading_series(const double *c, int n, const double *cn, const double *sn, double *f, double *fd);

/* Unit basis function j (0..LOADING_NHALF-1) and its derivative on the grid. */
void loading_basis(int j, int n, const double *cn, const double *sn, double *f, double *fd);

#endif
