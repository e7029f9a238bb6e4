/* abi1_effect.c — a plug-in as the ABI 1 header built it: its frame_effect
 * ends at add_loads (abi 1, size the offset of ABI 2's first field), so the
 * host must take it, with none of the stage hooks and no inputs. */
#include "engine/effect_plugin.h"

#include <stddef.h>

static const effects_param params[] = {{"abi1_effect.lift", "", "a constant section lift", 0.0, -1.0, 1.0, 0}};

static int add_loads(void *state, const effects_context *ctx, effects_loads *l, char *err, size_t n)
{
    (void)state, (void)err, (void)n;
    for (int k = 0; k < l->nazimuth * l->nsections; k++) l->dlift[k] += ctx->params[ctx->param0];
    return 0;
}

/* the ABI 1 layout is the prefix of frame_effect up to add_loads */
static const frame_effect effect = {.abi = 1,
                                    .size = offsetof(frame_effect, blade),
                                    .name = "abi1_effect",
                                    .version = "1.0",
                                    .description = "built against the ABI 1 header",
                                    .signature = "none",
                                    .components = "bvi",
                                    .requires = "bvi",
                                    .params = params,
                                    .nparams = 1,
                                    .add_loads = add_loads};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
