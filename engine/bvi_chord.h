/*
 * bvi_chord.h — chordwise distribution of the wake-induced (bvi) dipole
 * (issue 16, item 5; options.bvi_chordwise).
 *
 * The compact model radiates a strip's wake-induced lift from one point, the
 * quarter chord, with the velocity induced there. Non-compact: the strip's
 * load is spread over the chord with the flat-plate (thin-airfoil) shape
 *   dp(x) ~ sqrt((1 - x) / (1 + x)),  x in [-1, 1] leading to trailing edge,
 * whose integral is pi and whose centre of pressure is x = -1/2 (the quarter
 * chord), sampled at the Gauss nodes of that weight (Chebyshev polynomials of
 * the fourth kind W_n: x_k = cos(2 pi k / (2n + 1)), k = 1..n, weights
 * (2 pi / (2n + 1)) (1 - x_k), here normalised to sum 1). One node is the
 * compact model exactly (x_1 = -1/2, weight 1). Each node radiates from its
 * own chord position (its own retarded time) and with the velocity induced
 * at its own position: the vortex field is frozen in the air (the prescribed
 * wake's elements move in-plane with the free stream, wake.h), so a point xi
 * ahead of the quarter chord sees at time t what the quarter chord sees at
 * t + xi / U_T, U_T = r Omega + mu cos(alpha) sin(psi) the air's speed past
 * the section (the gust reaches the leading edge first). The node's load is
 * its weight times the strip's lift at that shifted time (the lift chain of
 * bvi.h is linear in the velocity; its slow azimuth dependence through U_T
 * over the shift, a few degrees, is neglected).
 *
 * Non-dimensional as the engine (lengths in R, time in 1/Omega). No
 * allocation, no state.
 */
#ifndef FRAME_BVI_CHORD_H
#define FRAME_BVI_CHORD_H

#define BVI_CHORD_MAX 16 /* chordwise points per strip (options.bvi_chordwise 0..16) */

/* The n-point rule (1 <= n <= BVI_CHORD_MAX): nodes x[n] in (-1, 1) (-1 the
 * leading edge) and weights w[n] summing to 1. 0, or ENGINE_EINVAL for n
 * out of range. */
int bvi_chord_rule(int n, double *x, double *w);

/* Chord offset (along the direction of motion e_phi, + toward the leading
 * edge; the blade reference axis is the quarter chord, blade.h) of node x on
 * a chord c: xi = -(c / 2)(x + 1/2). */
double bvi_chord_xi(double x, double chord);

/* The value at fractional azimuth index u (any real; period np) of a
 * periodic signal f[np], 4-point Lagrange interpolation. */
double bvi_chord_interp(const double *f, int np, double u);

/* One chordwise node's loads of a strip over np source azimuths
 * psi_i = 2 pi i / np (cs, sn: their cos, sin): from the strip's loads at
 * the quarter chord in[4][np] = {L, L', D, D'} (normal, on the blade, + along
 * e3; in-plane, opposing the motion; ' = d / dpsi), the node's
 * out[4][np]: wk times the loads at the shifted azimuth psi_i + s(psi_i),
 * s = rate xi / U_T (U_T = r rate + ut_mu sin psi_i, magnitude floored at
 * ut_min, sign kept), the derivatives times 1 + s'. Radiated from the node's
 * position as the compact source is from the quarter chord. */
typedef struct {
    double xi, r, rate, ut_mu, ut_min, wk;
} bvi_chord_node;
void bvi_chord_loads(const bvi_chord_node *nd, int np, const double *cs, const double *sn, const double *in,
                     double *out);

#endif
