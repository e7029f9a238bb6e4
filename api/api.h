/*
 * api.h — JSON requests in, JSON responses out, no HTTP.
 *
 * The route table (api/routes.c) lists every endpoint once: method, path
 * pattern, handler, whether it writes, body limit, summary. The HTTP server
 * (server/) and the offline CLI (cli/) both dispatch through it, so the two
 * print identical JSON for the same request. No libmicrohttpd type appears
 * here; a request is a method, a path, a query string, a parsed body and a
 * few header values.
 *
 * Ownership: an api_request and everything it points to is borrowed by the
 * handler. The handler fills an api_response the caller owns and releases
 * with api_response_clear (json is a jansson reference the response holds;
 * text is malloc'd).
 */
#ifndef FRAME_API_H
#define FRAME_API_H

#include <jansson.h>
#include <stddef.h>
#include <stdio.h>
#include "db/db.h"

#define FRAME_VERSION         "0.1.0"
#define API_MAX_BODY          (64u << 20) /* hard cap on any request body: 64 MiB */
#define API_JSON_MAX_DEPTH    32          /* deeper JSON documents are refused */
/* Memory a request body's parsed JSON may take (413 beyond), and jansson's
 * total across the process past which no new body is parsed (503): the
 * largest real body (64 MiB of measured samples, ~9 bytes a number) parses
 * into some 300 MB. */
#define API_JSON_PARSE_BUDGET (768LL << 20)
#define API_JSON_LIVE_BUDGET  (1536LL << 20)
#define API_QUERY_VALUE_MAX   200 /* longest query value a route takes (bytes); the server answers 414 beyond */

/* The service state that handlers read. Filled by the server or the CLI. */
typedef struct api_ctx {
    db_store *store;            /* may be NULL if the database failed to open */
    int db_ready;               /* opened and migrated */
    const char *db_error;       /* why not, if not */
    int workers;                /* identification worker threads */
    int compute_threads;        /* threads one request may use for a hemisphere */
    const char *openapi_path;   /* api/openapi.json */
    const char *callback_hosts; /* comma-separated hosts callback_url may name */
    double job_lease_s;         /* job lease; a crashed worker's job is taken up after it */
    int max_queued;             /* queued jobs past which a submit is refused (503); 0: API_JOB_MAX_QUEUED */
    /* The host's compute pool (server/pool.h), shared by requests and jobs:
     * parallel(pool, n, nslots, fn, arg) runs fn(arg, i, slot) for i < n on
     * at most nslots participants (the caller among them); pool_slots is
     * the most participants one batch may have. NULL: api_parallel runs
     * the batch in the caller. */
    int (*parallel)(void *pool, int n, int nslots, void (*fn)(void *arg, int i, int slot), void *arg);
    void *pool;
    int pool_slots;
    /* Optional hooks of the host process (server: job queue, metrics). */
    int (*queue_length)(void *host);
    void (*job_submitted)(void *host);
    void *host;
} api_ctx;

typedef struct {
    const char *method;   /* "GET", "POST", "DELETE", ... */
    const char *path;     /* "/models/12/compare" */
    const char *id;       /* the {id} segment of the pattern, or NULL */
    const char *query;    /* raw query string without '?', or NULL (the CLI) */
    json_t *body;         /* parsed JSON body, or NULL */
    const char *raw_body; /* the body as received (CSV uploads), or NULL */
    size_t raw_len;
    const char *content_type;    /* of the body, or NULL */
    const char *idempotency_key; /* Idempotency-Key header, or NULL */
    const char *last_event_id;   /* Last-Event-ID header, or NULL */
    /* instead of query, the host's parsed arguments (the server:
     * libmicrohttpd's): the decoded value of key, or NULL */
    const char *(*arg)(const void *arg_src, const char *key);
    const void *arg_src;
} api_request;

typedef struct {
    int status;
    json_t *json; /* response document (application/json or problem+json) */
    char *text;   /* or a text body (CSV, Prometheus) ... */
    size_t text_len;
    const char *content_type; /* NULL: application/json, or problem+json when status >= 400 */
    char location[160];       /* Location header, when set */
    char allow[64];           /* Allow header (405) */
    int stream_job_events;    /* server streams GET /jobs/{id}/events itself */
    char retry_after[16];     /* Retry-After header (503: the job queue is full), when set */
} api_response;

typedef int (*api_handler)(api_ctx *ctx, const api_request *req, api_response *res);

enum { API_WRITES = 1u, API_JSON_BODY = 2u, API_STREAM = 4u };

typedef struct {
    const char *method;
    const char *pattern; /* "/jobs/{id}" — at most one {id} segment */
    api_handler handler;
    unsigned flags;    /* API_WRITES: needs the API key when one is set */
    size_t body_limit; /* bytes; 0 = no body accepted */
    const char *summary;
} api_route;

extern const api_route api_routes[];
extern const int api_nroutes;

/* Finds the route for method and path. Returns it, or NULL with
 * *path_known = 1 (wrong method; allow[] lists the methods) or 0 (404).
 * id[] receives the {id} segment. */
const api_route *api_route_match(const char *method, const char *path, char *id, size_t idn, int *path_known,
                                 char *allow, size_t allown);
/* The route index (for metrics), or -1. */
int api_route_index(const api_route *r);

/* ---- problems (RFC 9457) ---- */
#define API_PROBLEMS(X)                                                             \
    X(BAD_REQUEST, 400, "bad-request", "The request is not valid")                  \
    X(INVALID_JSON, 400, "invalid-json", "The request body is not valid JSON")      \
    X(VALIDATION, 422, "validation", "A field of the request is invalid")           \
    X(UNAUTHORIZED, 401, "unauthorized", "An API key is required for this request") \
    X(NOT_FOUND, 404, "not-found", "No such resource")                              \
    X(METHOD, 405, "method-not-allowed", "Method not allowed on this resource")     \
    X(TOO_LARGE, 413, "too-large", "The request body is too large")                 \
    X(URI_TOO_LONG, 414, "uri-too-long", "A query argument is too long")            \
    X(MEDIA_TYPE, 415, "unsupported-media-type", "Unsupported content type")        \
    X(CONFLICT, 409, "conflict", "The request conflicts with the resource's state") \
    X(UNAVAILABLE, 503, "unavailable", "The service is not ready")                  \
    X(NOT_IMPLEMENTED, 501, "not-implemented", "Not implemented yet")               \
    X(INTERNAL, 500, "internal", "Internal error")

typedef enum {
#define API_P_ENUM(name, status, slug, title) API_P_##name,
    API_PROBLEMS(API_P_ENUM)
#undef API_P_ENUM
        API_P_COUNT
} api_problem_kind;

/* Sets res to a problem document; field (may be NULL) names the offending
 * field as a JSON path ("rotor.radius_m", "observers[2].elevation_deg"). */
int api_problem(api_response *res, api_problem_kind kind, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
int api_problem_status(api_problem_kind kind);
/* Maps an engine status (engine.h) to a problem: ENGINE_ENOMEM is 503
 * ("out of memory"), every other failure 422 ("the engine refused the
 * request: msg"). */
int api_engine_problem(api_response *res, int status, const char *field, const char *msg);
/* Runs fn(arg, i, slot) for i < n on the host's compute pool (api_ctx.parallel)
 * with at most nslots participants, or in the caller when there is none. */
void api_parallel(const api_ctx *ctx, int n, int nslots, void (*fn)(void *arg, int i, int slot), void *arg);
/* Participants a batch of n tasks gets: min(n, ctx->pool_slots), at least 1. */
int api_parallel_slots(const api_ctx *ctx, int n);
/* Seconds on the monotonic clock (for durations). */
double api_now_s(void);
/* Closes m, an open_memstream(buf, len), into res as a text body of
 * content_type (res owns *buf then): 200, or 500 when the stream failed. */
int api_text_finish(FILE *m, char **buf, size_t *len, const char *content_type, api_response *res);

/* Installs the api's jansson allocator (malloc/free that note a failure on
 * the calling thread). Hosts call it once before any thread uses jansson;
 * api_dispatch calls it too (pthread_once). */
void api_init(void);
/* Whether a jansson allocation failed on this thread since the last call
 * (and resets the note): api_dispatch answers 503 instead of a document
 * that lacks what could not be allocated. */
int api_json_oom_take(void);

/* Parses a request body: JSON with duplicate keys refused and depth bounded.
 * On failure fills res with a 400 problem naming the position and returns NULL. */
json_t *api_parse_body(const char *buf, size_t len, api_response *res);

/* Serialises a response body exactly as the server sends it and the CLI
 * prints it (malloc'd, NUL-terminated). */
char *api_response_body(const api_response *res, size_t *len);
const char *api_response_content_type(const api_response *res);
void api_response_clear(api_response *res);

/* One call: route + handler, as the CLI uses it (server does its own auth). */
int api_dispatch(api_ctx *ctx, const api_request *req, api_response *res);

/* ---- metrics (Prometheus text) ---- */
void api_metrics_request(int route_index, int status, double seconds);
void api_metrics_evaluations(long n);
/* The Prometheus text, counters labelled by the route table (routes.c). */
char *api_metrics_render(api_ctx *ctx, size_t *len);
/* The same labelled by routes[nroutes] (api_metrics_render passes api_routes). */
char *api_metrics_text(api_ctx *ctx, const api_route *routes, int nroutes, size_t *len);

/* Query-string helper: value of key (URL-decoded) into out; 1 found, 0 not.
 * A value that does not fit out is never truncated: out is then "" (which
 * every route refuses as invalid). */
int api_query_get(const char *query, const char *key, char *out, size_t n);
/* A query argument of the request: from the host's parsed arguments
 * (req->arg) when it has them, else from the raw query string; 1 found, 0 not. */
int api_arg(const api_request *req, const char *key, char *out, size_t n);

/* A job as GET /jobs/{id} shows it (new reference). */
json_t *api_job_json(const db_job_row *j);

/* Whether url's host and port are admitted by one of the comma-separated
 * entries of allow (job callbacks): "host:port", "host:*" (any port), or a
 * bare "host" (the URL scheme's default port only: 80 http, 443 https);
 * IPv6 as "[::1]:port". A URL with user info (user@host) never matches. */
int api_host_allowed(const char *url, const char *allow);

/* Seeds an empty store with the demo models (Bell 206B3, OLS). */
int api_seed_demo(api_ctx *ctx, char *err, size_t n);

#endif
