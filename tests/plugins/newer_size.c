/* newer_size.c — a plug-in as a later header of the same ABI would build it:
 * its frame_effect has a field appended (a hook this host does not know), so
 * its size is larger. The host must take it, reading the fields it knows. */
#include "engine/effect_plugin.h"

typedef struct {
    frame_effect base;
    int (*future_hook)(void *state); /* appended by a later header */
} frame_effect_next;

static const effects_param params[] = {{"newer_size.gain", "", "a parameter", 0.0, -1.0, 1.0, 0}};

static int future(void *state)
{
    (void)state;
    return 0;
}

static const frame_effect_next effect = {{.abi = FRAME_EFFECT_ABI,
                                          .size = sizeof(frame_effect_next),
                                          .name = "newer_size",
                                          .version = "2.1",
                                          .description = "built against a later header of the same ABI",
                                          .signature = "none",
                                          .components = "bvi",
                                          .requires = "bvi",
                                          .params = params,
                                          .nparams = 1},
                                         future};

int frame_effect_register(const frame_effect_host *host) { return host->register_effect(host, &effect.base); }
