/* wrong_abi.c — a plug-in as a future header would build it (ABI + 1): it
 * must be refused with a message naming the file and both ABI numbers. */
#include "engine/effect_plugin.h"

static const frame_effect effect = {.abi = FRAME_EFFECT_ABI + 1,
                                    .size = sizeof(frame_effect),
                                    .name = "from_the_future",
                                    .version = "9",
                                    .description = "built against another interface",
                                    .signature = "none",
                                    .components = "bvi"};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
