/* plugins.h — effect plug-ins (engine/effect_plugin.h) loaded from a folder
 * at start-up by the host (frame-server --effects-dir, frame --effects-dir),
 * where they come from (GET /effects), what a model was identified with, and
 * the check that a stored model's effects are all present.
 *
 * Only a host process calls api_plugins_load, once, at start-up, before any
 * engine workspace exists (effects_register refuses otherwise): a request
 * never adds a plug-in. Everything else is read-only afterwards and
 * thread-safe. */
#ifndef FRAME_API_PLUGINS_H
#define FRAME_API_PLUGINS_H

#include <stddef.h>

#include "api/validate.h"

/* Loads every "*.so" of dir in sorted (strcmp) order. NULL or "": nothing.
 * 0, or -1 with err naming the file and the reason (wrong ABI, a name
 * collision naming both, no entry point, ...); plug-ins before the refused
 * one stay registered (a host stops on -1). */
int api_plugins_load(const char *dir, char *err, size_t n);

/* Number of effects loaded from plug-ins. */
int api_plugins_count(void);

/* {"file","version","sha256"} of registry effect i when a plug-in brought
 * it, else NULL (a new reference). */
json_t *api_plugin_origin_json(int effect);

/* [{"effect","file","version","sha256"}] of the plug-in effects switched on
 * in effects[effects_count()]: what a model records it was identified with
 * (NULL when none is on). */
json_t *api_plugins_used_json(const unsigned char *effects);

/* A stored model's effects (its effects_json object) into out: like
 * api_effects_parse_v, but an effect this process does not know is refused
 * with 409 naming it (and the plug-in the model's report records for it,
 * report may be NULL) when the model has it on, and ignored when off. */
int api_model_effects_parse_v(const json_t *effects, const json_t *report, long long model_id, unsigned char *out,
                              api_invalid *e);

/* The same into a problem document (for callers without an api_invalid). */
int api_model_effects_parse(const json_t *effects, const json_t *report, long long model_id, unsigned char *out,
                            api_response *res);

/* Removes from a stored point's params object the parameters of effects this
 * process does not have ("<effect>.<param>" with <effect> unknown): a model
 * that had such an effect off needs none of them (api_model_effects_parse_v
 * refuses the model when it had it on). */
void api_model_params_prune(json_t *params);

/* 1 when a plug-in hook failed on the calling thread since the last call
 * (its message, as the evaluation reported it, into err[n]), else 0. */
int api_plugins_hook_error(char *err, size_t n);

/* SHA-256 of the file at path as 64 lowercase hex digits + NUL: 0 or -1. */
int api_sha256_file(const char *path, char hex[65]);

#endif
