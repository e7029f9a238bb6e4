/* pitch_dissimilarity.c — an effect plug-in (engine/effect_plugin.h): blade 1
 * is rigged with a collective pitch offset dtheta against the other blades (a
 * pitch-link set long, a trim tab bent), an effect in no catalogue.
 *
 * Model, as section loads added to the blades (the add_loads hook): the extra
 * angle of attack dtheta on blade 1 adds, by thin-aerofoil theory (lift-curve
 * slope 2 pi), the section lift per unit span
 *     dL' = 1/2 rho U |U| c 2 pi dtheta,   U = Omega R (r + mu sin psi),
 * i.e. in the engine's units (rho (Omega R)^2 R, r and c in R)
 *     dlift = pi c (r + mu sin psi) |r + mu sin psi| dtheta.
 * The other blades are untouched: the rotor's b-fold symmetry breaks and
 * tones appear at every rotor harmonic, with a 1/rev modulation from the
 * advancing blade's higher dynamic pressure.
 *
 * Build and load (README.md, "Adding a physical effect"):
 *     make effect SRC=examples/effects/pitch_dissimilarity.c OUT=effects/pitch_dissimilarity.so
 *     build/frame-server --effects-dir effects */
#include "engine/effect_plugin.h"

#include <math.h>

static const effects_param params[] = {
    /* name "effect.param", unit, description, default, bounds, linear */
    {"pitch_dissimilarity.dtheta_deg", "deg", "collective pitch of blade 1 above that of the other blades", 0.0, -3.0,
     3.0, 0},
};

/* Allocation-free; its parameter is at ctx->params[ctx->param0] (no lookup by name). */
static int add_loads(void *state, const effects_context *ctx, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    double dtheta = ctx->params[ctx->param0] * M_PI / 180.0;
    for (int i = 0; i < l->nazimuth; i++) { /* blade 1 = the first block of dlift, on its own azimuth grid */
        double psi = 2.0 * M_PI * i / l->nazimuth;
        for (int m = 0; m < l->nsections; m++) {
            double u = l->r[m] + ctx->mu * sin(psi); /* section speed over Omega R */
            l->dlift[(size_t)i * l->nsections + m] += M_PI * l->chord[m] * u * fabs(u) * dtheta;
        }
    }
    return 0;
}

static const frame_effect effect = {
    FRAME_EFFECT_INIT,
    .name = "pitch_dissimilarity",
    .version = "1.0.0",
    .description = "Blade-to-blade pitch dissimilarity: blade 1 has a collective pitch offset (out of track)",
    .signature = "tones at every rotor harmonic, also those that are not multiples of the blade count, strongest "
                 "below the rotor; grows with the advancing blade's dynamic pressure",
    .components = "bvi", /* added loads are radiated as the bvi component (FW-H dipole) */
    .default_on = 0,
    .requires = "bvi", /* loads hooks run with bvi on */
    .params = params,
    .nparams = 1,
    .add_loads = add_loads,
};

/* The one entry point: register the effects, 0 on success. */
int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
