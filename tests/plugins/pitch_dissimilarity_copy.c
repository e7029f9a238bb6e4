/* pitch_dissimilarity_copy.c — a second plug-in claiming the effect name
 * pitch_dissimilarity: loaded after pitch_dissimilarity.so it must be refused,
 * the message naming both files. */
#include "engine/effect_plugin.h"

static const effects_param params[] = {
    {"pitch_dissimilarity.dtheta_deg", "deg", "the same name again", 0.0, -1.0, 1.0, 0},
};

static const frame_effect effect = {
    FRAME_EFFECT_INIT,   .name = "pitch_dissimilarity", .version = "0.1",  .description = "a copy",
    .signature = "none", .components = "bvi",           .requires = "bvi", .params = params,
    .nparams = 1};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect); }
