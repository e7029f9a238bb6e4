/* dissimilar_effect.c — the test-only effect "dissimilar_blade"
 * (dissimilar_effect.h), written exactly as an effect under engine/effects/
 * is: a parameter table, hooks, a descriptor. Only its registration differs:
 * a built-in effect is one line of the table in engine/effects.c; this one
 * is handed to effects_register() at the start of the test program.
 *
 * Model: blade 1 carries (1 + thrust_offset) times the nominal mean thrust
 * per blade, spread like the core loading model (triangular over the span,
 * zero at the hub, peak at the tip, CONTRACT.md):
 *     dL/dr = thrust_offset * 2 pi C_T r / b     [rho (Omega R)^2 R, r in R]
 * which integrates to thrust_offset * pi C_T / b = thrust_offset * T / b in
 * rho (Omega R)^2 R^2. The other blades are untouched, so the rotor's b-fold
 * symmetry breaks and every rotor harmonic appears. */
#include "tests/support/dissimilar_effect.h"

#include <math.h>
#include <stddef.h>

static const effects_param dissimilar_params[] = {
    {"dissimilar_blade.thrust_offset", "", "extra mean thrust of blade 1 over the nominal thrust per blade", 0.0, -0.3,
     0.3, 0},
};

static int dissimilar_add_loads(void *state, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    double eps = c->params[c->param0], scale = eps * 2.0 * M_PI * c->ct / l->blades;
    for (int i = 0; i < l->nazimuth; i++) /* blade 0: its own azimuth grid */
        for (int m = 0; m < l->nsections; m++) l->dlift[(size_t)i * l->nsections + m] += scale * l->r[m];
    return 0;
}

static const effects_hooks dissimilar_hooks = {NULL, NULL, dissimilar_add_loads};

const effects_effect dissimilar_blade_effect = {
    "dissimilar_blade",
    "Blade-to-blade dissimilarity: blade 1 carries more mean thrust than the others (out of track, pitch-link offset)",
    "tones at every rotor harmonic, also those that are not multiples of the blade count (1/rev, 3/rev, ... for two "
    "blades), strongest below the rotor; scales with C_T",
    "bvi",
    0,
    EFFECTS_BVI,
    dissimilar_params,
    1,
    &dissimilar_hooks};
