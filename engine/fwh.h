/*
 * fwh.h — Ffowcs Williams-Hawkings kernels: retarded time, compact
 * Farassat 1A monopole (thickness) and dipole (loading) terms, and the
 * resampling of source-time signals onto a uniform observer-time grid.
 *
 * Frame and formulation. Everything is written in the hub frame (observers
 * fixed in it, as in a wind tunnel) with the medium flowing uniformly through
 * it at velocity u. Each observer point is mapped into the medium-fixed frame
 * at its reception time, where Farassat's Formulation 1A applies unchanged
 * (for a fixed point x, the F1A integrand only needs the source motion
 * relative to the medium: velocity v - u, acceleration, jerk). The emission
 * -> reception delay g solves |d - u g| = c g, d = x - y(tau), in closed form
 * (the wind-tunnel convected form of eq. A.10): no iteration.
 *
 * The engine is source-time dominant: the kernels are evaluated on a uniform
 * grid of source azimuths, which gives the (non-uniform, increasing) reception
 * times; fwh_stencil then builds 4-point Lagrange weights that resample a
 * periodic source-time signal onto the uniform observer-time grid.
 *
 * Units are whatever the caller uses consistently (the engine: lengths in R,
 * time in 1/Omega, density rho0). No allocation, no state.
 */
#ifndef FRAME_FWH_H
#define FRAME_FWH_H

/* A rotating frame: hub h, in-plane unit vectors e1, e2 and the rotation
 * (thrust) axis e3 = e1 x e2; angle phi about e3 measured from e1 toward e2,
 * phi = rate * tau. */
typedef struct {
    double h[3], e1[3], e2[3], e3[3];
    double rate;
} fwh_frame;

/* Medium: velocity u in the frame of the observers, sound speed c. */
typedef struct {
    double u[3];
    double c;
} fwh_medium;

/* Per source-time sample outputs of fwh_kernel (each array [n] or NULL).
 * t: reception time. q: thickness pressure per unit source volume times rho0.
 * k1x, k2x: dipole kernels projected on e3 (n), on the blade's direction of
 * motion e_phi (p) and on its radial direction e_r (r; only k1r is used):
 * the pressure of a force per unit span l (on the fluid) is
 *   p = (dl/dtau . K1 + l . K2) dr. */
typedef struct {
    double *t, *q, *k1n, *k2n, *k1p, *k2p, *k1r;
} fwh_kernel_out;

/* Closed-form propagation delay g >= 0 with |d - u g| = c g (|u| < c). */
double fwh_delay(const double d[3], const double u[3], double c);

/* Emission time tau of the signal received at t by an observer at x_obs(t)
 * = x0 + w t, from a source y(tau) = y0 + v tau, both in a medium at rest:
 * Newton on t - tau - |x(t) - y(tau)|/c = 0 from tau = t (any trajectory
 * would do; this one is used to check the closed forms). Returns tau. */
double fwh_emission_time_linear(double t, const double x0[3], const double w[3], const double y0[3], const double v[3],
                                double c);

/* Evaluate the kernels for a point fixed in the rotating frame at blade
 * coordinates (rho along e_r, xi along e_phi, zeta along e3) over n source
 * azimuths phi_i = 2 pi i / n (cs[i] = cos phi_i, sn[i] = sin phi_i),
 * source times tau_i = tau0 + phi_i / rate, observer at x. */
void fwh_kernel(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
                const double *cs, const double *sn, int n, double tau0, const fwh_kernel_out *out);

/* A section that moves along e3 by z(tau) over the n source samples of
 * fwh_kernel (in the caller's units: z, and its derivatives in source time
 * tau), its load normal tilted toward -e_r by the slope sl (n = e3 - sl e_r,
 * first order) with rate sld = d sl / dtau. The blade hooks of effects.h. */
typedef struct {
    const double *z, *zd, *zdd, *zddd, *sl, *sld; /* [n] each */
} fwh_motion;

/* fwh_kernel for a moving section (mv NULL: fwh_kernel itself). */
void fwh_kernel_moving(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
                       const double *cs, const double *sn, int n, double tau0, const fwh_motion *mv,
                       const fwh_kernel_out *out);

/* Resampling stencil. t[0..n-1] increasing reception times of a signal
 * periodic in source time with t[i + n] = t[i] + period. For the queries
 * q_k = q0 + k dq (k < nq), idx[k] in [0, n) and w[4k..4k+3] such that
 *   s(q_k) = sum_a w[4k+a] s[idx[k] + a]
 * on the source array padded by s[n + a] = s[a], a < 3 (4-point Lagrange on
 * the non-uniform points). */
void fwh_stencil(const double *t, int n, double period, double q0, double dq, int nq, int *idx, double *w);

/* out[k] += sum_a w[4k+a] s[idx[k]+a] for k < nq (s padded as above). */
void fwh_apply(const int *idx, const double *w, int nq, const double *s, double *out);

/* Pad s[n..n+2] = s[0..2]. */
void fwh_pad(double *s, int n);

#endif
