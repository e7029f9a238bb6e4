/* bvi_again.c — a plug-in claiming the built-in effect's name "bvi" and a
 * parameter "bvi.extra": refused, naming the built-in effect it collides with. */
#include "engine/effect_plugin.h"

static const effects_param params[] = {{"bvi.extra", "", "a parameter of a name taken", 0.0, -1.0, 1.0, 0}};

static const frame_effect effect = {
    FRAME_EFFECT_INIT,   .name = "bvi",       .version = "1",   .description = "a second bvi",
    .signature = "none", .components = "bvi", .params = params, .nparams = 1};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
