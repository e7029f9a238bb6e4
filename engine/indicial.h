/*
 * indicial.h — Leishman-Beddoes incompressible indicial (Wagner) response of
 * a blade section to an angle-of-attack history (seed §2.2.3.4, eqs. 2.39-2.41).
 *
 *   alpha_e(s) = alpha(s) - X(s) - Y(s)                                  (2.39)
 *   X(s) = X(s - ds) e^(-b1 ds) + A1 dalpha e^(-b1 ds / 2)                (2.40a)
 *   Y(s) = Y(s - ds) e^(-b2 ds) + A2 dalpha e^(-b2 ds / 2)                (2.40b)
 *   s    = (2 / c) int V dt  (semi-chords travelled)                     (2.41)
 *
 * The recursion is Beddoes' mid-point evaluation of the Duhamel integral of
 * the exponential approximation of the Wagner function
 *   phi(s) = 1 - A1 e^(-b1 s) - A2 e^(-b2 s),
 * A1 = 0.165, b1 = 0.0455, A2 = 0.335, b2 = 0.3 (R. T. Jones' approximation as
 * used by Leishman, "Principles of Helicopter Aerodynamics", 2nd ed., §8.14;
 * Leishman & Beddoes, J. AHS 34(3), 1989).
 * beta2 = 1 - M^2 scales the exponents (b_i beta^2, Leishman's subsonic
 * similarity of the circulatory indicial response); 1 = incompressible.
 *
 * Periodic form: over one revolution the steady-periodic solution is found
 * exactly (the recursion is linear: X_start = X_end(from 0) / (1 - prod e^(-b ds))),
 * so there is no start-up transient, whatever the section's reduced
 * frequency.
 *
 * Pure functions, thread-safe, allocation-free.
 */
#ifndef FRAME_INDICIAL_H
#define FRAME_INDICIAL_H

/* Gust (Kuessner) response, the option for a convecting vortex (issue 16,
 * item 4): a travelling sharp-edged gust builds the lift from zero,
 *   psi(s) = 1 - G1 e^(-g1 s) - G2 e^(-g2 s),  psi(0) = 0, psi(inf) = 1,
 * G1 = G2 = 0.5, g1 = 0.13, g2 = 1.0 (Leishman, "Principles of Helicopter
 * Aerodynamics", 2nd ed., §8.16.2, the exponential approximation of the
 * Kuessner function). The same mid-point recursion (eqs. 2.40) with these
 * constants gives the effective gust angle. The seed's Wagner response
 * (below) stays the default. */
#define INDICIAL_G1  0.5
#define INDICIAL_GB1 0.13
#define INDICIAL_G2  0.5
#define INDICIAL_GB2 1.0
enum { INDICIAL_WAGNER = 0, INDICIAL_KUSSNER = 1 };

#define INDICIAL_A1 0.165
#define INDICIAL_B1 0.0455
#define INDICIAL_A2 0.335
#define INDICIAL_B2 0.3

/* The Wagner-function approximation phi(s) (phi(0) = 0.5, phi(inf) = 1). */
double indicial_wagner(double s);

/* The Kuessner-function approximation psi(s). */
double indicial_kussner(double s);

/* alpha[j * stride] for j = 0..n-1; ds[j] >= 0 is the reduced-time step from
 * sample j-1 to sample j (for periodic != 0, ds[0] closes the period from
 * sample n-1 to 0; otherwise ds[0] is unused and the section starts in the
 * steady state at alpha[0]). Writes alpha_e[j * stride] (may alias alpha).
 * Returns 0, or ENGINE_EINVAL (-1) on bad arguments (n < 1, negative or non-finite ds). */
int indicial_response(int n, const double *alpha, int stride, const double *ds, double beta2, int periodic,
                      double *alpha_e);
/* The same with the response function chosen: INDICIAL_WAGNER (=
 * indicial_response) or INDICIAL_KUSSNER; ENGINE_EINVAL for another model. */
int indicial_response_model(int model, int n, const double *alpha, int stride, const double *ds, double beta2,
                            int periodic, double *alpha_e);

#endif
