/* stage_hooks.c — an ABI 2 plug-in on a stage hook: the circulation hook
 * multiplies the released tip-vortex strength by its parameter gain (the
 * bvi pressure is linear in it), and it declares a known input. */
#include "engine/effect_plugin.h"

static const effects_param params[] = {
    {"stage_hooks.gain", "", "multiplier of the tip-vortex strength", 1.0, 0.0, 4.0, 0}};
static const effects_input inputs[] = {
    {"stage_hooks.offset_deg", "deg", "a known per-condition input (unused by the model)", 0.0, -10.0, 10.0}};

static int circulation(void *state, const effects_context *ctx, effects_circulation *c, char *err, size_t n)
{
    (void)state, (void)err, (void)n;
    for (int j = 0; j < c->nazimuth; j++) c->mul[j] *= ctx->params[ctx->param0];
    return 0;
}

static const frame_effect effect = {FRAME_EFFECT_INIT,
                                    .name = "stage_hooks",
                                    .version = "2.0",
                                    .description = "scales the released tip-vortex strength",
                                    .signature = "bvi levels scale with the gain",
                                    .components = "bvi",
                                    .requires = "bvi",
                                    .params = params,
                                    .nparams = 1,
                                    .circulation = circulation,
                                    .inputs = inputs,
                                    .ninputs = 1};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
