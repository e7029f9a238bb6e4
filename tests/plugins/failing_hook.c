/* failing_hook.c — a plug-in whose add_loads hook always reports an error:
 * an evaluation with it on must fail with this message (a problem document,
 * a failed job), never crash or be scored as a number. */
#include "engine/effect_plugin.h"

#include <stdio.h>

static int add_loads(void *state, const effects_context *ctx, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)ctx;
    (void)l;
    snprintf(err, n, "the test hook always fails (mu %.3f)", ctx->mu);
    return 3; /* a positive code: the host must still take it as a failure */
}

static const frame_effect effect = {
    FRAME_EFFECT_INIT,   .name = "failing_hook", .version = "1",    .description = "a hook that reports an error",
    .signature = "none", .components = "bvi",    .requires = "bvi", .add_loads = add_loads};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
