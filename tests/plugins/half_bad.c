/* half_bad.c — a plug-in with two effects, the second claiming a built-in
 * name: the plug-in is refused whole, the first effect must not be registered. */
#include "engine/effect_plugin.h"

static const frame_effect good = {FRAME_EFFECT_INIT,     .name = "half_good", .version = "1",
                                  .description = "fine", .signature = "none", .components = "bvi"};
static const frame_effect bad = {FRAME_EFFECT_INIT,      .name = "tail_rotor", .version = "1",
                                 .description = "taken", .signature = "none",  .components = "bvi"};

int frame_effect_register(const frame_effect_host *host)
{
    if (host->register_effect(host, &good)) return 1;
    return host->register_effect(host, &bad) ? 1 : 0;
}
