/* atmosphere.c — ISO 2533 standard atmosphere (see atmosphere.h). */
#include "engine/atmosphere.h"
#include "engine/engine.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stdio.h>

double atmosphere_geopotential(double z_m)
{
    return ATMOSPHERE_EARTH_RADIUS_M * z_m / (ATMOSPHERE_EARTH_RADIUS_M + z_m);
}

/* Standard temperature and pressure at geopotential altitude h (no offset). */
static void standard(double h, double *t, double *p)
{
    const double expo = UNITS_G0 / (UNITS_R_AIR * ATMOSPHERE_LAPSE); /* 5.25588 */
    if (h <= ATMOSPHERE_TROPOPAUSE_M) {
        *t = ATMOSPHERE_T0 - ATMOSPHERE_LAPSE * h;
        *p = ATMOSPHERE_P0 * pow(*t / ATMOSPHERE_T0, expo);
        return;
    }
    double t11 = ATMOSPHERE_T0 - ATMOSPHERE_LAPSE * ATMOSPHERE_TROPOPAUSE_M; /* 216.65 K */
    double p11 = ATMOSPHERE_P0 * pow(t11 / ATMOSPHERE_T0, expo);
    *t = t11;
    *p = p11 * exp(-UNITS_G0 * (h - ATMOSPHERE_TROPOPAUSE_M) / (UNITS_R_AIR * t11));
}

int atmosphere_isa(double h_m, double dt_k, atmosphere_state *out, char *err, size_t n)
{
    if (!out) return engine_error(err, n, ENGINE_EINVAL, "atmosphere: no output (got %g)", 0.0);
    if (!(h_m >= ATMOSPHERE_BOTTOM_M && h_m <= ATMOSPHERE_TOP_M))
        return engine_error(err, n, ENGINE_EINVAL, "altitude_m must lie in [-2000, 20000] m (got %g)", h_m);
    if (!(dt_k > -100.0 && dt_k < 100.0))
        return engine_error(err, n, ENGINE_EINVAL, "isa_offset_k must lie in (-100, 100) K (got %g)", dt_k);
    double t, p;
    standard(h_m, &t, &p);
    t += dt_k;
    out->temperature_k = t;
    out->pressure_pa = p;
    out->density_kg_m3 = p / (UNITS_R_AIR * t);
    out->sound_speed_m_s = sqrt(UNITS_GAMMA_AIR * UNITS_R_AIR * t);
    return 0;
}
