/* atmosphere.c — ISO 2533 standard atmosphere (see atmosphere.h). */
#include "engine/atmosphere.h"

#include <math.h>
#include <stdio.h>

static int fail(char *err, size_t n, const char *msg, double v)
{
    if (err && n)
        snprintf(err, n, "%s (got %g)", msg, v);
    return -1;
}

double atmosphere_geopotential(double z_m)
{
    return ATMOSPHERE_EARTH_RADIUS_M * z_m / (ATMOSPHERE_EARTH_RADIUS_M + z_m);
}

/* Standard temperature and pressure at geopotential altitude h (no offset). */
static void standard(double h, double *t, double *p)
{
    const double expo = ATMOSPHERE_G0 / (ATMOSPHERE_R * ATMOSPHERE_LAPSE); /* 5.25588 */
    if (h <= ATMOSPHERE_TROPOPAUSE_M) {
        *t = ATMOSPHERE_T0 - ATMOSPHERE_LAPSE * h;
        *p = ATMOSPHERE_P0 * pow(*t / ATMOSPHERE_T0, expo);
        return;
    }
    double t11 = ATMOSPHERE_T0 - ATMOSPHERE_LAPSE * ATMOSPHERE_TROPOPAUSE_M; /* 216.65 K */
    double p11 = ATMOSPHERE_P0 * pow(t11 / ATMOSPHERE_T0, expo);
    *t = t11;
    *p = p11 * exp(-ATMOSPHERE_G0 * (h - ATMOSPHERE_TROPOPAUSE_M) / (ATMOSPHERE_R * t11));
}

int atmosphere_isa(double h_m, double dt_k, atmosphere_state *out, char *err, size_t n)
{
    if (!out)
        return fail(err, n, "atmosphere: no output", 0.0);
    if (!(h_m >= ATMOSPHERE_BOTTOM_M && h_m <= ATMOSPHERE_TOP_M))
        return fail(err, n, "altitude_m must lie in [-2000, 20000] m", h_m);
    if (!(dt_k > -100.0 && dt_k < 100.0))
        return fail(err, n, "isa_offset_k must lie in (-100, 100) K", dt_k);
    double t, p;
    standard(h_m, &t, &p);
    t += dt_k;
    out->temperature_k = t;
    out->pressure_pa = p;
    out->density_kg_m3 = p / (ATMOSPHERE_R * t);
    out->sound_speed_m_s = sqrt(ATMOSPHERE_GAMMA * ATMOSPHERE_R * t);
    return 0;
}
