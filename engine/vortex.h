/*
 * vortex.h — the trailed tip vortex: Vatistas viscous core, core growth,
 * strength, and the Biot-Savart velocity of straight vortex segments.
 *
 * Non-dimensional: lengths in R, velocities in Omega R, circulation in
 * Omega R^2 (eq. 2.33), wake age phi in radians of rotor rotation.
 *
 *   v_theta = Gamma r / (2 pi (rc^2n + r^2n)^(1/n))       Vatistas, eq. 2.34
 *   rc      = sqrt(r0^2 + 4 Cv phi)   (growth on)        Bhagwat-Leishman, eq. 2.36
 *           = r0                      (growth off)
 *   Gamma   = Gamma0 (gamma0 + gamma1s sin psi_v + gamma1c cos psi_v)   eq. 2.37
 *   Gamma0  = 2 pi C_T / b                                               eq. 2.38
 *
 * Cv: with rc in R and phi in rad, eq. 2.36 is the Lamb-Oseen growth of the
 * radius of peak swirl velocity, rc^2 = 4 alpha_L nu_eff t / R^2 with
 * t = phi / Omega and the Lamb-Oseen constant alpha_L = 1.25643 (the peak of
 * v_theta = Gamma / (2 pi r) (1 - exp(-r^2 / (4 nu t))) lies at
 * r = 2.2418 sqrt(nu t)), i.e. Cv = 1.25643 delta nu / (Omega R^2) (nu the
 * kinematic viscosity, delta the turbulent viscosity factor; Bhagwat &
 * Leishman's r_c = sqrt(r0^2 + 4 alpha_L delta nu t)).
 * Typical values (seed Tables 5.5/5.6): 6e-5 .. 8e-5.
 *
 * Segments: the Biot-Savart law of a straight segment A->B (right-hand rule
 * about A->B) is desingularised with the n = 2 (Bagai-Leishman) core applied
 * to the perpendicular distance h from the segment's line:
 *   v = Gamma/(4 pi) (r1 x r2) [r0.(r1/|r1| - r2/|r2|)] / (|r0|^2 sqrt(rc^4 + h^4)),
 *   r0 = B - A, r1 = P - A, r2 = P - B, h = |r1 x r2| / |r0|,
 * which is the inviscid law times h^2 / sqrt(rc^4 + h^4); for an infinite
 * line it gives exactly eq. 2.34 with n = 2.
 *
 * Pure functions, thread-safe, allocation-free.
 */
#ifndef FRAME_VORTEX_H
#define FRAME_VORTEX_H

#define VORTEX_RC_MIN 1e-6 /* floor of the core radius, in R */

/* Eq. 2.34: tangential velocity at distance r of a vortex of strength gamma,
 * core radius rc, Vatistas exponent n (n = 1 Scully, 2 Bagai-Leishman,
 * large n -> Rankine). */
double vortex_vatistas(double gamma, double r, double rc, double n);

/* Eq. 2.36 (growth != 0) or the constant r0 (growth == 0). */
double vortex_core_radius(double r0, double cv, double phi, int growth);

/* Eq. 2.38 and eq. 2.37. */
double vortex_nominal_strength(double ct, int blades);
double vortex_strength(double gamma_nominal, double g0, double g1c, double g1s, double psi_v);

/* Velocity v[3] induced at p by the segment a->b of strength gamma and core
 * radius rc (n = 2 core, see above). */
void vortex_segment_velocity(const double a[3], const double b[3], double gamma, double rc, const double p[3],
                             double v[3]);

/* The hot kernel of bvi.c. A chain of nn nodes (x, y, z)[k] forms nn - 1
 * segments k -> k+1 with g4pi[k] = Gamma_k / (4 pi) and rc4[k] = rc_k^4.
 * The np points lie on the x axis at (px[i], 0, 0) (the blade turned onto
 * +x). Adds the z velocity to wz[i]. lscr[np] is scratch. */
void vortex_chain_wz_xaxis(int nn, const double *x, const double *y, const double *z, const double *g4pi,
                           const double *rc4, int np, const double *px, double *wz, double *lscr);

/* The same kernel on a chosen instruction set (for tests and benchmarks):
 * VORTEX_ISA_AUTO picks the best the CPU has. Returns ENGINE_EINVAL (-1) if the CPU lacks it. */
enum { VORTEX_ISA_AUTO = 0, VORTEX_ISA_BASE = 1, VORTEX_ISA_AVX2 = 2, VORTEX_ISA_AVX512 = 3 };
int vortex_chain_isa(int isa, int nn, const double *x, const double *y, const double *z, const double *g4pi,
                     const double *rc4, int np, const double *px, double *wz, double *lscr);

#endif
