/* dual_vortex.c — an effect plug-in on the circulation hook (engine/effect_plugin.h,
 * ABI 2): under negative tip loading a blade trails a second tip vortex of the
 * opposite sense just inboard of the first (the "dual vortex" of high-speed
 * flight), an effect in no catalogue.
 *
 * Model: one extra trailed vortex (effects_circulation.extra) following the
 * prescribed wake of the tip vortex from the release radius release_r, with
 * strength -ratio Gamma(psi_v) (counter-rotating: ratio > 0) and a constant
 * core core_r. Gamma(psi_v) is the tip vortex's (eq. 2.37 with the hooks'
 * multipliers), so the dual vortex follows its azimuthal variation.
 *
 * Build and load (README.md, "Adding a physical effect"):
 *     make effect SRC=examples/effects/dual_vortex.c OUT=effects/dual_vortex.so
 *     build/frame-server --effects-dir effects */
#include "engine/effect_plugin.h"

static const effects_param params[] = {
    {"dual_vortex.ratio", "", "strength of the counter-rotating vortex over the tip vortex's", 0.0, 0.0, 1.0, 0},
    {"dual_vortex.release_r", "", "its release radius over R", 0.9, 0.7, 1.0, 0},
    {"dual_vortex.core_r", "", "its core radius over R", 0.02, 0.002, 0.1, 0},
};

/* Allocation-free; parameters at ctx->params[ctx->param0 + j]. */
static int circulation(void *state, const effects_context *ctx, effects_circulation *c, char *err, size_t n)
{
    (void)state, (void)err, (void)n;
    const double *q = ctx->params + ctx->param0;
    if (q[0] == 0.0 || c->nextra >= EFFECTS_MAX_EXTRA_VORTICES) return 0;
    c->extra[c->nextra++] = (effects_vortex){-q[0], q[1], q[2]};
    return 0;
}

static const frame_effect effect = {
    FRAME_EFFECT_INIT,
    .name = "dual_vortex",
    .version = "1.0.0",
    .description = "A second, counter-rotating tip vortex released inboard under negative tip loading",
    .signature = "each BVI pulse paired with an inverted one a little later; lower BVI levels where it is strong",
    .components = "bvi",
    .requires = "bvi", /* the wake model runs with bvi on */
    .params = params,
    .nparams = 3,
    .circulation = circulation,
};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
