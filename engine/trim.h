/*
 * trim.h — longitudinal trim and momentum inflow (seed §2.2.3.1).
 *
 *   alpha_TPP = -(D_f + H)/W - gamma - a_x/g                       (2.16)
 *   D_f / W   = f_e mu^2 / (2 A C_T)                                (2.17)
 *   H / W     = sigma cd0 / 8 (1 + 4.6 mu^2) / (mu C_T)             (2.18)
 *   lambda    = -mu tan(alpha_TPP) + C_T / (2 sqrt(lambda^2 + mu^2)) (2.19)
 *
 * Angles in radians; alpha_TPP > 0 is the disk tilted aft (nose up: free
 * stream flowing up through the disk, as in descent), gamma > 0 climbing,
 * a_x > 0 accelerating forward. lambda > 0 flows down through the disk.
 *
 * Eq. 2.18 as printed is the profile-power equivalent drag C_P0/(mu C_T): it
 * grows like 1/mu. The seed lets H be lumped into f_e at low speed; FRAME
 * uses it as printed for mu >= TRIM_HUB_FORCE_MU_FADE and fades it with
 * (mu/TRIM_HUB_FORCE_MU_FADE)^2 below (continuous, zero in hover). cd0 = 0
 * leaves it out (H taken inside f_e).
 *
 * Turns: the load factor n = 1/cos(bank) raises the thrust, T = n W (C_T);
 * the balance along the flight path then reads
 *   alpha_TPP = -D_f/T - H/T - (gamma + a_x/g) / n.
 * Q-SAM: alpha_TPP (and hence lambda) depends on gamma and a_x only through
 * gamma + a_x/g, so an acceleration is acoustically a flight-path change.
 *
 * Pure functions, thread-safe. Errors: 0 on success, negative with a message
 * in err[n] (err may be NULL).
 */
#ifndef FRAME_TRIM_H
#define FRAME_TRIM_H

#include <stddef.h>

#include "engine/signal/units.h"

#define TRIM_HUB_FORCE_MU_FADE 0.05
#define TRIM_G0                UNITS_G0 /* alias kept for api/process.c and tests/engine/test_trim.c */

/* Solve lambda = -v + C_T / (2 sqrt(lambda^2 + mu^2)) for lambda (v = mu
 * tan alpha gives eq. 2.19; mu >= 0, C_T > 0, any v). Bracketing +
 * safeguarded Newton; guess may be anything (NaN: none). In descent where
 * momentum theory has several roots, the largest one is returned (the
 * normal working state); in hover (mu = 0, v = 0) lambda = sqrt(C_T/2). */
int trim_momentum_inflow(double mu, double v, double ct, double guess, double *lambda, char *err, size_t n);

/* Eq. 2.19 for lambda given mu, C_T and alpha_TPP (rad). */
int trim_inflow_ratio(double mu, double ct, double alpha_tpp, double guess, double *lambda, char *err, size_t n);

/* Inverse of eq. 2.19: tan(alpha) = (C_T / (2 sqrt(lambda^2 + mu^2)) - lambda) / mu.
 * In hover (mu = 0) alpha is irrelevant: 0 if lambda is the hover inflow
 * (to 1e-9), else +-pi/2 (axial descent / climb). */
int trim_alpha_from_inflow(double lambda, double mu, double ct, double *alpha_tpp, char *err, size_t n);

/* Eq. 2.17 and 2.18 (with the low-speed fade above); fe_over_a = f_e / (pi R^2). */
double trim_drag_to_weight(double mu, double ct, double fe_over_a);
double trim_hub_force_to_weight(double mu, double ct, double solidity, double cd0);

/* Eq. 2.16 with load factor n (1 in straight flight); angles in rad. */
double trim_alpha_tpp(double mu, double ct, double fe_over_a, double solidity, double cd0, double gamma,
                      double ax_over_g, double load_factor);

/* Q-SAM: the flight path of the steady flight acoustically equivalent to
 * flight path gamma with longitudinal acceleration a_x (rad). */
double trim_qsam_flight_path(double gamma, double ax_over_g);

/* A dimensional flight (SI, angles in rad). */
typedef struct {
    double airspeed_m_s, flight_path_rad, mass_kg, rotor_rpm;
    double density_kg_m3, sound_speed_m_s, radius_m;
    double flat_plate_area_m2, solidity, cd0;
    double accel_m_s2, bank_rad;
} trim_flight;

typedef struct {
    double mu, mach_hover, ct, lambda, alpha_tpp; /* the governing condition */
    double load_factor, drag_to_weight, hub_force_to_weight;
    double tip_speed_m_s;
} trim_result;

int trim_from_flight(const trim_flight *f, trim_result *out, char *err, size_t n);

#endif
