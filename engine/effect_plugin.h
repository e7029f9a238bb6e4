/*
 * effect_plugin.h — the interface a physical effect built as a shared object
 * (a plug-in) compiles against. `make install` puts it, with engine/effects.h,
 * under $(PREFIX)/include/frame (pkg-config frame-effect); `make effect
 * SRC=my_effect.c` builds one against the tree. The operator puts the .so in
 * a folder and starts the service with --effects-dir DIR (or
 * FRAME_EFFECTS_DIR); it is loaded at start-up, before any engine workspace
 * exists, and its effects join the registry of engine/effects.h after the
 * built-in ones (README.md, "Adding a physical effect").
 *
 * The one entry point a plug-in exports:
 *
 *     int frame_effect_register(const frame_effect_host *host);
 *
 * It calls host->register_effect(host, &descriptor) once per effect and
 * returns 0 (anything else refuses the whole plug-in). Descriptors, their
 * parameter tables and strings are static storage of the plug-in (it is never
 * unloaded). A plug-in is taken whole or not at all: the host checks every
 * descriptor first (ABI, names, bounds, that no effect or parameter name is
 * already taken) and only then registers them.
 *
 * Versioning (why the structs carry abi and size): fields are only ever
 * appended at the END of frame_effect and of frame_effect_host, and of the
 * hook arguments of effects.h; `size` tells the other side how much of the
 * struct the peer knows, so an older plug-in (smaller size) simply has none
 * of the newer hooks, and a newer plug-in checks host->size before it uses a
 * newer host field. ABI 1 had add_loads only; ABI 2 appended the blade,
 * circulation, wake, core and source stages and the inputs. The host loads
 * descriptors of FRAME_EFFECT_ABI_MIN .. FRAME_EFFECT_ABI and refuses any
 * other, naming the file (a plug-in from a newer frame, or a broken header).
 *
 * Hooks: the same contract as effects_hooks (effects.h): units, frames and
 * ownership are documented there. A hook that fails returns a negative
 * engine_status (ENGINE_EINVAL if nothing fits; a positive value is taken as
 * ENGINE_EINVAL) and fills err[n]; the evaluation then fails with that
 * message, prefixed by the effect's name and the plug-in's file name. Hooks
 * run concurrently on different workspaces (one state each) and must not
 * allocate in add_loads.
 */
#ifndef FRAME_EFFECT_PLUGIN_H
#define FRAME_EFFECT_PLUGIN_H

#include <stddef.h>

#include "engine/effects.h"

#define FRAME_EFFECT_ABI     2
/* The oldest ABI this host still loads: an ABI 1 plug-in (frame_effect up
 * to add_loads, size telling so) has no stage hooks and no inputs. */
#define FRAME_EFFECT_ABI_MIN 1

/* One effect as a plug-in describes it (FRAME_EFFECT_ABI 2). */
typedef struct frame_effect {
    unsigned abi;                /* FRAME_EFFECT_ABI the plug-in was compiled with */
    size_t size;                 /* sizeof(frame_effect) the plug-in was compiled with */
    const char *name;            /* unique among all effects: [a-z0-9_]+ */
    const char *version;         /* the effect's version, e.g. "1.0.0" (kept with every model identified with it) */
    const char *description;     /* what it models */
    const char *signature;       /* the signature it leaves in data, in words */
    const char *components;      /* comma-separated engine components it touches ("bvi" for added loads) */
    int default_on;              /* on in a model that does not say */
    const char *requires;        /* name of an effect this one needs ("bvi": loads are radiated as bvi), or NULL */
    const effects_param *params; /* its own parameters, named "<name>.<param>" */
    int nparams;
    /* hooks (any may be NULL), as effects_hooks of effects.h */
    int (*alloc)(void **state, int blades, int nsections, const double *r, const double *chord, int nazimuth,
                 int wake_revolutions, char *err, size_t n);
    void (*free)(void *state);
    int (*add_loads)(void *state, const effects_context *ctx, effects_loads *loads, char *err, size_t n);
    /* ABI 1 ends here */
    /* ABI 2 (issue 15): the geometry and source stages of effects.h (units,
     * frames, ownership there; any may be NULL, all allocation-free) and the
     * known per-condition inputs the effect reads (effects_input, named
     * "<name>.<input>"; ctx->inputs[ctx->input0 + k]) */
    int (*blade)(void *state, const effects_context *ctx, effects_blade *b, char *err, size_t n);
    int (*circulation)(void *state, const effects_context *ctx, effects_circulation *c, char *err, size_t n);
    int (*wake)(void *state, const effects_context *ctx, effects_wake *w, char *err, size_t n);
    int (*core)(void *state, const effects_context *ctx, effects_core *c, char *err, size_t n);
    int (*source)(void *state, const effects_context *ctx, effects_source *s, char *err, size_t n);
    const effects_input *inputs;
    int ninputs;
    /* ABI 2 ends here; later versions append fields */
} frame_effect;

/* Initialiser of the two version fields: FRAME_EFFECT_INIT, .name = ... */
#define FRAME_EFFECT_INIT .abi = FRAME_EFFECT_ABI, .size = sizeof(frame_effect)

/* What the host hands the entry point. */
typedef struct frame_effect_host {
    unsigned abi;     /* the host's FRAME_EFFECT_ABI */
    size_t size;      /* sizeof(frame_effect_host) in the host */
    const char *file; /* the plug-in's file name, for messages */
    /* Queues one effect of this plug-in; 0, or negative with the reason
     * printed by the host (the plug-in should then return non-zero). */
    int (*register_effect)(const struct frame_effect_host *host, const frame_effect *e);
    void *opaque; /* the host's */
} frame_effect_host;

/* The entry point's name and type (dlsym). */
#define FRAME_EFFECT_ENTRY "frame_effect_register"
typedef int (*frame_effect_entry)(const frame_effect_host *host);

#endif
