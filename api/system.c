/* system.c — /health, /ready, /openapi.json, /effects and the
 * small shared helpers of the handlers. */
#include "api/handlers.h"
#include "api/plugins.h"
#include "engine/effects.h"
#include "engine/engine.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int api_not_implemented(api_response *res, const char *what, int issue)
{
    return api_problem(res, API_P_NOT_IMPLEMENTED, NULL, "%s is not implemented yet (tracked in issue %d)", what,
                       issue);
}

long long api_parse_id(const char *s)
{
    /* digits only: strtoll would take "+1", " 1" (from %201) and "1\0..." for 1 */
    if (!s || !*s) return 0;
    long long v = 0;
    for (const char *p = s; *p; p++) {
        if (*p < '0' || *p > '9' || v > (LLONG_MAX - (*p - '0')) / 10) return 0;
        v = v * 10 + (*p - '0');
    }
    return v;
}

db_conn *api_conn_v(api_ctx *ctx, api_invalid *e)
{
    char err[256] = "";
    db_conn *c = ctx->store && ctx->db_ready ? db_conn_get(ctx->store, err, sizeof err) : NULL;
    if (!c)
        api_invalid_set(e, API_P_UNAVAILABLE, NULL, "the database is not available%s%s",
                        err[0] || ctx->db_error ? ": " : "",
                        err[0]          ? err
                        : ctx->db_error ? ctx->db_error
                                        : "");
    return c;
}

db_conn *api_conn(api_ctx *ctx, api_response *res)
{
    api_invalid e;
    db_conn *c = api_conn_v(ctx, &e);
    if (!c) api_invalid_problem(res, &e);
    return c;
}

int api_paging(const api_request *req, api_response *res, int *limit, int *offset)
{
    char buf[32];
    *limit = 50;
    *offset = 0;
    if (api_arg(req, "limit", buf, sizeof buf)) {
        char *end;
        long v = strtol(buf, &end, 10);
        if (*end || v < 1 || v > 1000)
            return api_problem(res, API_P_BAD_REQUEST, "limit", "limit must be an integer in 1..1000");
        *limit = (int)v;
    }
    if (api_arg(req, "offset", buf, sizeof buf)) {
        char *end;
        long v = strtol(buf, &end, 10);
        if (*end || v < 0 || v > 100000000)
            return api_problem(res, API_P_BAD_REQUEST, "offset", "offset must be a non-negative integer");
        *offset = (int)v;
    }
    return 0;
}

static json_t *db_status(api_ctx *ctx, int *ok)
{
    json_t *d = json_object();
    *ok = 0;
    if (ctx->store) { /* /health is public: no folder, user or password (db_store_describe) */
        const char *backend;
        char where[256];
        db_store_describe(ctx->store, &backend, where, sizeof where);
        json_object_set_new(d, "backend", json_string(backend));
        json_object_set_new(d, "path", json_string(where));
    }
    if (ctx->store && ctx->db_ready) {
        char err[256];
        db_conn *c = db_conn_get(ctx->store, err, sizeof err);
        if (c) {
            int v = db_schema_version(c);
            *ok = v == DB_SCHEMA_VERSION;
            json_object_set_new(d, "schema_version", json_integer(v));
        } else {
            json_object_set_new(d, "error", json_string(err));
        }
    } else if (ctx->db_error) {
        json_object_set_new(d, "error", json_string(ctx->db_error));
    }
    json_object_set_new(d, "ok", json_boolean(*ok));
    return d;
}

int api_health(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)req;
    int ok;
    json_t *db = db_status(ctx, &ok);
    int qlen = ctx->queue_length ? ctx->queue_length(ctx->host) : 0;
    res->status = 200; /* liveness: the process answers, whatever the database says */
    res->json = json_pack("{s:s,s:s,s:o,s:i,s:i,s:b}", "status", ok ? "ok" : "degraded", "version", FRAME_VERSION,
                          "database", db, "workers", ctx->workers, "queue_length", qlen, "ready", ok);
    return res->status;
}

int api_ready(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)req;
    int ok;
    json_t *db = db_status(ctx, &ok);
    res->status = ok ? 200 : 503;
    res->content_type = "application/json"; /* a readiness report, also when 503 */
    res->json = json_pack("{s:b,s:o}", "ready", ok, "database", db);
    return res->status;
}

int api_openapi(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)req;
    const char *path = ctx->openapi_path ? ctx->openapi_path : "api/openapi.json";
    json_error_t e;
    json_t *doc = json_load_file(path, 0, &e);
    if (!doc) return api_problem(res, API_P_INTERNAL, NULL, "cannot read %s: %s", path, e.text);
    res->status = 200;
    res->json = doc;
    return 200;
}

static json_t *effect_json(int i)
{
    const effects_effect *e = effects_get(i);
    json_t *params = json_array();
    for (int k = 0; k < effects_param_count(); k++) {
        if (effects_param_owner(k) != i) continue;
        const effects_param *p = effects_param_get(k);
        json_t *pj = json_pack("{s:s,s:s,s:f,s:f,s:f,s:s,s:b}", "name", p->name, "unit", p->unit, "default", p->def,
                               "min", p->lo, "max", p->hi, "description", p->description, "linear", p->linear);
        const char *why = effects_param_bound_reason(k); /* issue 16: why the bounds are where they are */
        if (pj && why) json_object_set_new(pj, "bound_reason", json_string(why));
        json_array_append_new(params, pj);
    }
    json_t *comps = json_array();
    char buf[256];
    snprintf(buf, sizeof buf, "%s", e->components ? e->components : "");
    for (char *save = NULL, *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save))
        json_array_append_new(comps, json_string(t));
    json_t *o = json_pack("{s:s,s:s,s:s,s:o,s:b,s:o}", "name", e->name, "description", e->description, "signature",
                          e->signature, "components", comps, "default_on", e->default_on, "params", params);
    /* the known per-condition inputs it reads (issue 15): given in condition.inputs, never identified */
    json_t *inputs = json_array();
    for (int k = 0; k < effects_input_count(); k++) {
        if (effects_input_owner(k) != i) continue;
        const effects_input *d = effects_input_get(k);
        json_array_append_new(inputs,
                              json_pack("{s:s,s:s,s:s,s:f,s:f,s:f}", "name", d->name, "unit", d->unit ? d->unit : "",
                                        "description", d->description ? d->description : "", "default", d->def, "min",
                                        d->lo, "max", d->hi));
    }
    if (o && inputs)
        json_object_set_new(o, "inputs", inputs);
    else
        json_decref(inputs);
    json_t *origin = api_plugin_origin_json(i); /* a plug-in's effect: file, version, sha256 */
    if (o && origin)
        json_object_set_new(o, "origin", origin);
    else
        json_decref(origin);
    return o;
}

int api_effects(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)ctx;
    (void)req;
    json_t *list = json_array();
    for (int i = 0; i < effects_count(); i++) json_array_append_new(list, effect_json(i));
    json_t *core = json_array();
    for (int k = 0; k < effects_param_count(); k++) {
        if (effects_param_owner(k) != -1) continue;
        const effects_param *p = effects_param_get(k);
        json_t *pj = json_pack("{s:s,s:s,s:f,s:f,s:f,s:s,s:b}", "name", p->name, "unit", p->unit, "default", p->def,
                               "min", p->lo, "max", p->hi, "description", p->description, "linear", p->linear);
        const char *why = effects_param_bound_reason(k);
        if (pj && why) json_object_set_new(pj, "bound_reason", json_string(why));
        json_array_append_new(core, pj);
    }
    res->status = 200;
    res->json = json_pack("{s:o,s:o}", "effects", list, "core_params", core);
    return 200;
}
