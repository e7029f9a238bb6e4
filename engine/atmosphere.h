/*
 * atmosphere.h — ISO 2533 standard atmosphere (troposphere and the lower
 * stratosphere), with an ISA temperature offset.
 *
 * Altitude is geopotential (the standard's tables are in geopotential
 * metres; atmosphere_geopotential() converts a geometric height). The offset
 * follows the usual "ISA + dT" convention of performance work: the pressure
 * at a given (pressure) altitude is the standard one, the temperature is
 * shifted by dT, and the density and speed of sound follow from the gas law.
 *
 * Constants (ISO 2533:1975, Table 1): g0 = 9.80665 m/s^2, R = 287.05287
 * J/(kg K), gamma = 1.4 (UNITS_G0, UNITS_R_AIR, UNITS_GAMMA_AIR of
 * engine/signal/units.h), T0 = 288.15 K, p0 = 101325 Pa,
 * lapse rate 0.0065 K/m up to 11 000 m, isothermal 216.65 K to 20 000 m.
 * Valid from -2000 m to 20 000 m.
 *
 * Pure functions: no state, thread-safe. Errors: 0 on success, negative
 * with a message in err[n] (err may be NULL).
 */
#ifndef FRAME_ATMOSPHERE_H
#define FRAME_ATMOSPHERE_H

#include <stddef.h>

#define ATMOSPHERE_T0             288.15
#define ATMOSPHERE_P0             101325.0
#define ATMOSPHERE_LAPSE          0.0065
#define ATMOSPHERE_TROPOPAUSE_M   11000.0
#define ATMOSPHERE_TOP_M          20000.0
#define ATMOSPHERE_BOTTOM_M       (-2000.0)
#define ATMOSPHERE_EARTH_RADIUS_M 6356766.0

typedef struct {
    double temperature_k;
    double pressure_pa;
    double density_kg_m3;
    double sound_speed_m_s;
} atmosphere_state;

/* The state at geopotential altitude h_m with temperature offset dt_k. */
int atmosphere_isa(double h_m, double dt_k, atmosphere_state *out, char *err, size_t n);

/* Geopotential altitude of the geometric height z_m: H = r0 z / (r0 + z). */
double atmosphere_geopotential(double z_m);

#endif
