/*
 * wake.h — the Beddoes prescribed wake of the trailed tip vortices
 * (seed §2.2.3.3, eqs. 2.23-2.31).
 *
 * Frame: the hub / tip-path-plane frame of CONTRACT.md, lengths in R:
 * +x aft (psi = 0 downstream), +y advancing side, +z up. The free stream
 * relative to the rotor is mu (cos a, 0, sin a) with a = alpha_TPP (rad,
 * + disk tilted aft): mu_x = mu cos a flows aft in the plane, mu_z = mu sin a
 * flows UP through the disk. Induced inflow lambda_i is + DOWN.
 *
 * Sign conventions relative to the seed. The seed mixes two conventions:
 * in eqs. 2.25-2.26 mu_z is counted positive down (mu_z + lambda_i0 is the
 * total down-flow), in eq. 2.29 mu_z raises the wake (positive up). Here mu_z
 * is always + up, and the total down-flow is lambda_i0 - mu_z:
 *   lambda_i0 = C_T / (2 sqrt((lambda_i0 - mu_z)^2 + mu_x^2))        (2.25)
 *   chi       = |atan(mu_x / (lambda_i0 - mu_z))|                     (2.26)
 * (chi in [0, pi/2]; 0 in hover, pi/2 when the net down-flow vanishes).
 * The vertical position of a wake element is z (+ up) of eq. 2.29 exactly:
 *   z = mu_z phi - lambda_i0 [A chi (cos psi_v + mu_x phi / (2 r_v)
 *                                   - |r_v sin psi_v|^3) + 2 B mu_x sin psi_v + C] phi
 * i.e. the integral (2.23) of the inflow
 *   lambda_i(x, y) = lambda_i0 [A chi (x / r_v - |y|^3) + 2 B mu_x y / r_v + C]
 * along the element's path; the sign of the cubic term follows eq. 2.29 and
 * Beddoes' original model (eq. 2.28 as printed has +|.|^3, inconsistent with
 * eq. 2.29). Top view (2.30) and contraction (2.31):
 *   x = r_v cos psi_v + mu_x phi,  y = r_v sin psi_v
 *   r_v = rr (D + (1 - D) exp(-lambda_1 phi)),  lambda_1 = 0.145 + 27 C_T
 *   (contraction off: r_v = rr)
 * An element trailed by a blade at azimuth psi_v has age phi = psi_b - psi_v
 * (rad) when that blade is at psi_b. Eq. 2.29 is applied at every age (also
 * behind the disk), as in the seed.
 *
 * Pure functions, thread-safe. Errors: 0 or negative with err[n].
 */
#ifndef FRAME_WAKE_H
#define FRAME_WAKE_H

#include <stddef.h>

typedef struct {
    double mu, ct, alpha_tpp; /* governing condition (alpha in rad) */
    double A, B, C;           /* eq. 2.28 */
    double D, rr;             /* eq. 2.31 */
    int contraction;          /* 0: r_v = rr */
} wake_params;

typedef struct {
    wake_params p;
    double mux, muz;  /* mu cos a (aft), mu sin a (up) */
    double lambda_i0; /* eq. 2.25, + down */
    double chi;       /* eq. 2.26, rad */
    double lambda1;   /* eq. 2.31b */
} wake_model;

/* Validate p and solve eqs. 2.25, 2.26, 2.31b. */
int wake_init(wake_model *w, const wake_params *p, char *err, size_t n);

/* Eq. 2.25 alone (+ down) and eq. 2.26. */
int wake_mean_induced_inflow(double mux, double muz, double ct, double *lambda_i0, char *err, size_t n);
double wake_skew_angle(double mux, double muz, double lambda_i0);

/* Eq. 2.31a: vortex radius at age phi (rr if contraction is off). */
double wake_vortex_radius(const wake_model *w, double phi);

/* The prescribed inflow lambda_i(x, y) (+ down) that eq. 2.29 integrates,
 * for an element of radius r_v. */
double wake_inflow(const wake_model *w, double x, double y, double rv);

/* Position (hub frame, in R) of the element trailed at psi_v, age phi. */
void wake_position(const wake_model *w, double psi_v, double phi, double *x, double *y, double *z);

/* The same from precomputed cos/sin psi_v and r_v (the hot path of bvi.c). */
void wake_position_cs(const wake_model *w, double c, double s, double phi, double rv, double *x, double *y, double *z);

#endif
