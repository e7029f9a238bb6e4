/* routes.c — every endpoint, once (the way Redis keeps its command table),
 * matching and dispatch over it, and GET /metrics (whose counters are
 * labelled by the table: metrics.c is given the table rather than reaching
 * for it, so that it needs no handler).
 * The server checks method, path, API key and body limit against this table
 * before any handler runs; tests/api/test_routes.c checks it against
 * api/openapi.json both ways. */
#include "api/handlers.h"
#include "api/footprint.h"

#include <stdio.h>
#include <string.h>

#define KiB 1024u
#define MiB (1024u * 1024u)

static int metrics_handler(api_ctx *ctx, const api_request *req, api_response *res);

const api_route api_routes[] = {
    /* method  pattern                    handler               flags                     body      summary */
    {"GET", "/health", api_health, 0, 0, "liveness, version, database, workers, queue"},
    {"GET", "/ready", api_ready, 0, 0, "readiness: database open and migrated"},
    {"GET", "/metrics", metrics_handler, 0, 0, "Prometheus metrics"},
    {"GET", "/openapi.json", api_openapi, 0, 0, "this service's OpenAPI 3.1 document"},
    {"GET", "/effects", api_effects, 0, 0, "catalogue of physical effects"},
    {"POST", "/timehistory", api_timehistory, API_JSON_BODY, 1 * MiB, "pressure time histories at observers"},
    {"POST", "/hemisphere", api_hemisphere, API_JSON_BODY, 64 * KiB, "a metric over the source hemisphere"},
    {"POST", "/predict", api_predict, API_JSON_BODY, 1 * MiB, "estimate parameters and predict at a condition"},
    {"GET", "/datasets", api_datasets_list, 0, 0, "list measurement datasets"},
    {"POST", "/datasets", api_datasets_create, API_WRITES | API_JSON_BODY, 48 * MiB, "store a measurement dataset"},
    {"GET", "/datasets/{id}", api_datasets_get, 0, 0, "one dataset"},
    {"POST", "/identify", api_identify, API_WRITES | API_JSON_BODY, 64 * KiB, "start an identification job"},
    {"POST", "/process", api_process, API_WRITES | API_JSON_BODY, 64 * MiB, "start a flight-test processing job"},
    {"GET", "/jobs", api_jobs_list, 0, 0, "list jobs"},
    {"GET", "/jobs/{id}", api_jobs_get, 0, 0, "one job"},
    {"DELETE", "/jobs/{id}", api_jobs_cancel, API_WRITES, 0, "cancel a job"},
    {"GET", "/jobs/{id}/events", api_jobs_events, API_STREAM, 0, "job progress as Server-Sent Events"},
    {"GET", "/jobs/{id}/result/quality", api_jobs_quality, 0, 0, "a processing job's per-observer quality"},
    {"GET", "/models", api_models_list, 0, 0, "list models"},
    {"POST", "/models/combine", api_models_combine, API_WRITES | API_JSON_BODY, 64 * KiB,
     "combined wind-tunnel and flight-test model (bias factors)"},
    {"GET", "/models/{id}", api_models_get, 0, 0, "one model"},
    {"GET", "/models/{id}/compare", api_models_compare, 0, 0, "model against a dataset"},
    {"GET", "/models/{id}/diagnose", api_models_diagnose, 0, 0, "rank missing physical effects"},
    {"GET", "/models/{id}/history", api_models_history, 0, 0, "the model's lineage"},
    {"GET", "/hemispheres", api_hemispheres_list, 0, 0, "list measured hemispheres"},
    {"POST", "/hemispheres", api_hemispheres_import, API_WRITES, 32 * MiB, "import a measured hemisphere"},
    {"GET", "/hemispheres/{id}", api_hemispheres_get, 0, 0, "one measured hemisphere"},
    {"POST", "/footprint", api_footprint, API_JSON_BODY, 16 * MiB, "ground noise along a flight path (job when large)"},
};
const int api_nroutes = (int)(sizeof api_routes / sizeof api_routes[0]);

/* Matches one pattern against a path; captures the {id} segment. */
static int pattern_match(const char *pat, const char *path, char *id, size_t idn)
{
    while (*pat && *path) {
        if (strncmp(pat, "{id}", 4) == 0) {
            const char *end = strchr(path, '/');
            size_t n = end ? (size_t)(end - path) : strlen(path);
            if (n == 0 || n >= idn) return 0;
            memcpy(id, path, n);
            id[n] = 0;
            path += n;
            pat += 4;
            continue;
        }
        if (*pat != *path) return 0;
        pat++;
        path++;
    }
    return *pat == 0 && *path == 0;
}

const api_route *api_route_match(const char *method, const char *path, char *id, size_t idn, int *path_known,
                                 char *allow, size_t allown)
{
    *path_known = 0;
    if (allow && allown) allow[0] = 0;
    const api_route *hit = NULL;
    for (int i = 0; i < api_nroutes; i++) {
        char tmp[128] = "";
        if (!pattern_match(api_routes[i].pattern, path, tmp, sizeof tmp)) continue;
        *path_known = 1;
        if (allow && strstr(allow, api_routes[i].method) == NULL) {
            size_t k = strlen(allow);
            snprintf(allow + k, allown - k, "%s%s", k ? ", " : "", api_routes[i].method);
        }
        if (!hit && strcmp(api_routes[i].method, method) == 0) {
            hit = &api_routes[i];
            snprintf(id, idn, "%s", tmp[0] && strstr(hit->pattern, "{id}") ? tmp : "");
        }
    }
    return hit;
}

int api_route_index(const api_route *r) { return r ? (int)(r - api_routes) : -1; }

int api_dispatch(api_ctx *ctx, const api_request *req0, api_response *res)
{
    api_init();
    char id[128] = "", allow[64];
    int known;
    const api_route *r = api_route_match(req0->method, req0->path, id, sizeof id, &known, allow, sizeof allow);
    if (!r) {
        if (known) {
            snprintf(res->allow, sizeof res->allow, "%s", allow);
            return api_problem(res, API_P_METHOD, NULL, "%s is not allowed on %s (allowed: %s)", req0->method,
                               req0->path, allow);
        }
        return api_problem(res, API_P_NOT_FOUND, NULL, "no resource at %s", req0->path);
    }
    api_request req = *req0;
    req.id = id[0] ? id : NULL;
    json_t *parsed = NULL;
    /* JSON routes read JSON; curl's default form type is taken as JSON too
     * (curl -d without -H), CSV goes to the handlers that take it, and any
     * other media type is refused with 415. */
    const char *ct = req.content_type;
    int json_type = !ct || strstr(ct, "json") != NULL || strncmp(ct, "application/x-www-form-urlencoded", 33) == 0;
    if ((r->flags & API_JSON_BODY) && !req.body && !json_type && !(ct && strncmp(ct, "text/csv", 8) == 0))
        return api_problem(res, API_P_MEDIA_TYPE, "Content-Type", "%s takes application/json, not %s", r->pattern, ct);
    if ((r->flags & API_JSON_BODY) && !req.body && json_type) {
        parsed = api_parse_body(req.raw_body, req.raw_len, res);
        if (!parsed) return res->status;
        if (!json_is_object(parsed)) {
            json_decref(parsed);
            return api_problem(res, API_P_INVALID_JSON, "body", "the body must be a JSON object");
        }
        req.body = parsed;
    }
    api_json_oom_take(); /* what failed before the handler (a parse answered above) is not its */
    int rc = r->handler(ctx, &req, res);
    if (parsed) json_decref(parsed);
    /* A success built while jansson ran out of memory lacks what failed to be
     * built (json_real, json_array_append_new ... returned NULL or -1 and the
     * document is silently shorter): never answer it. Nor a success without
     * its document. */
    int oom = api_json_oom_take(); /* a refusal built on a failed allocation (a stored document that did not
                                      parse for lack of memory) is no refusal either */
    if ((oom && res->status < 500) || (res->status >= 200 && res->status < 300 && res->status != 204 && !res->json &&
                                       !res->text && !res->stream_job_events)) {
        api_response_clear(res);
        rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory while building the response");
    }
    return rc;
}

char *api_metrics_render(api_ctx *ctx, size_t *len) { return api_metrics_text(ctx, api_routes, api_nroutes, len); }

static int metrics_handler(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)req;
    res->text = api_metrics_render(ctx, &res->text_len);
    if (!res->text) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    res->status = 200;
    res->content_type = "text/plain; version=0.0.4; charset=utf-8";
    return 200;
}
