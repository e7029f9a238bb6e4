/* refusing_input.c — a plug-in whose blade hook refuses a value of its own
 * input: with refusing_input.fail >= 0.5 (condition.inputs) the hook
 * reports an error, otherwise it changes nothing. The host must turn the
 * refusal into a problem document (/timehistory) or a failed job with the
 * hook's message (/identify), never crash or answer an empty 500
 * (tests/server/test_plugins.c, test_refusing_hook). */
#include "engine/effect_plugin.h"

#include <stdio.h>

static const effects_input inputs[] = {
    {"refusing_input.fail", "", "1: the hook refuses the condition (a test switch)", 0.0, 0.0, 1.0}};

static int blade(void *state, const effects_context *ctx, effects_blade *b, char *err, size_t n)
{
    (void)state;
    (void)b;
    const double v = ctx->inputs[ctx->input0];
    if (v < 0.5) return 0;
    snprintf(err, n, "refusing_input.fail = %g: this condition is refused by the test hook", v);
    return -1; /* ENGINE_EINVAL: a refusal of the condition */
}

static const frame_effect effect = {
    FRAME_EFFECT_INIT,   .name = "refusing_input",
    .version = "1",      .description = "a blade hook that refuses a value of its input",
    .signature = "none", .components = "bvi",
    .blade = blade,      .inputs = inputs,
    .ninputs = 1};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
