/* core.c — problems, body parsing, serialisation, query strings, the compute pool hooks.
 * It needs no handler: matching and dispatch live with the route table (routes.c). */
#include "api/api.h"
#include "api/utf8.h"
#include "engine/engine.h"

#include <ctype.h>
#include <malloc.h>
#include <stdatomic.h>
#include <pthread.h>
#include <curl/curl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <string.h>

static const struct {
    int status;
    const char *slug, *title;
} problems[] = {
#define API_P_ROW(name, status, slug, title) {status, slug, title},
    API_PROBLEMS(API_P_ROW)
#undef API_P_ROW
};

int api_problem_status(api_problem_kind kind) { return problems[kind].status; }

int api_engine_problem(api_response *res, int status, const char *field, const char *msg)
{
    if (status == ENGINE_ENOMEM)
        return msg && engine_error_is_enomem(msg) ? api_problem(res, API_P_UNAVAILABLE, field, "%s", msg)
                                                  : api_problem(res, API_P_UNAVAILABLE, field, "out of memory%s%s",
                                                                msg && msg[0] ? ": " : "", msg ? msg : "");
    return api_problem(res, API_P_VALIDATION, field, "the engine refused the request: %s", msg ? msg : "");
}

void api_parallel(const api_ctx *ctx, int n, int nslots, void (*fn)(void *arg, int i, int slot), void *arg)
{
    /* the host's pool also for one slot or one task: it is where a cancelled
     * request (client gone, shutdown) stops handing out work */
    if (ctx && ctx->parallel && ctx->pool && ctx->parallel(ctx->pool, n, nslots, fn, arg) == 0) return;
    for (int i = 0; i < n; i++) fn(arg, i, 0);
}

int api_parallel_slots(const api_ctx *ctx, int n)
{
    int s = ctx && ctx->parallel && ctx->pool_slots > 1 ? ctx->pool_slots : 1;
    return n < s ? (n > 1 ? n : 1) : s;
}

/* jansson's allocations: failures are noted per thread (api_json_oom_take).
 * What jansson holds is counted process-wide (malloc_usable_size, so blocks
 * allocated before the allocator was installed free harmlessly), and while a
 * request body is parsed (parse_cap != 0) its document may not grow beyond
 * API_JSON_PARSE_BUDGET, nor jansson's total beyond API_JSON_LIVE_BUDGET: a
 * 63 MiB body of "0," becomes 32 million integers, 1.3 GB, before any
 * handler could look at it (issue 19). */
static atomic_llong json_live;
static _Thread_local int json_oom;
static _Thread_local size_t parse_cap, parse_used;
static _Thread_local int parse_over; /* 1: this request's budget, 2: the process's */
static void *json_alloc(size_t n)
{
    if (parse_cap) {
        if (parse_used + n > parse_cap) {
            parse_over = 1;
            return NULL;
        }
        if (atomic_load(&json_live) + (long long)n > API_JSON_LIVE_BUDGET) {
            parse_over = 2;
            return NULL;
        }
    }
    void *p = malloc(n);
    if (!p) {
        json_oom = 1;
        return NULL;
    }
    size_t u = malloc_usable_size(p);
    atomic_fetch_add(&json_live, (long long)u);
    if (parse_cap) parse_used += u;
    return p;
}
static void json_release(void *p)
{
    if (p) atomic_fetch_sub(&json_live, (long long)malloc_usable_size(p));
    free(p);
}
static void json_install(void) { json_set_alloc_funcs(json_alloc, json_release); }
static pthread_once_t json_once = PTHREAD_ONCE_INIT;

void api_init(void) { pthread_once(&json_once, json_install); }

int api_json_oom_take(void)
{
    int r = json_oom;
    json_oom = 0;
    return r;
}

double api_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int api_text_finish(FILE *m, char **buf, size_t *len, const char *content_type, api_response *res)
{
    if (fclose(m) != 0 || !*buf) {
        free(*buf);
        *buf = NULL;
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    res->text = *buf;
    res->text_len = *len;
    res->content_type = content_type;
    return res->status = 200;
}

int api_problem(api_response *res, api_problem_kind kind, const char *field, const char *fmt, ...)
{
    char detail[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    api_utf8_sanitize(detail); /* it may quote the request's bytes (a path): jansson takes UTF-8 only */
    char type[128];
    snprintf(type, sizeof type, "https://frame.example/problems/%s", problems[kind].slug);
    if (res->json) json_decref(res->json);
    res->status = problems[kind].status;
    res->json = json_pack("{s:s,s:s,s:i,s:s}", "type", type, "title", problems[kind].title, "status", res->status,
                          "detail", detail);
    if (field && res->json) {
        char f[256];
        snprintf(f, sizeof f, "%s", field);
        api_utf8_sanitize(f);
        json_object_set_new(res->json, "field", json_string(f));
    }
    return res->status;
}

/* Nesting depth of a JSON text, outside strings; -1 when unbalanced. */
static int json_depth(const char *s, size_t n)
{
    int depth = 0, max = 0, in_str = 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (in_str) {
            if (c == '\\')
                i++;
            else if (c == '"')
                in_str = 0;
        } else if (c == '"')
            in_str = 1;
        else if (c == '{' || c == '[') {
            if (++depth > max) max = depth;
        } else if (c == '}' || c == ']')
            depth--;
    }
    return max;
}

json_t *api_parse_body(const char *buf, size_t len, api_response *res)
{
    if (!buf || len == 0) {
        api_problem(res, API_P_INVALID_JSON, "body", "the request needs a JSON body");
        return NULL;
    }
    if (json_depth(buf, len) > API_JSON_MAX_DEPTH) {
        api_problem(res, API_P_INVALID_JSON, "body", "JSON nesting deeper than %d levels", API_JSON_MAX_DEPTH);
        return NULL;
    }
    json_error_t e;
    parse_cap = API_JSON_PARSE_BUDGET, parse_used = 0, parse_over = 0;
    json_t *j = json_loadb(buf, len, JSON_REJECT_DUPLICATES, &e);
    parse_cap = 0;
    if (!j && parse_over == 1) {
        api_problem(res, API_P_TOO_LARGE, "body",
                    "the body's JSON would take more than %d MiB of memory once parsed (about 40 bytes per number: "
                    "%zu bytes of short numbers are too many); send fewer values per request",
                    (int)(API_JSON_PARSE_BUDGET >> 20), len);
        return NULL;
    }
    if (!j && parse_over == 2) {
        api_problem(res, API_P_UNAVAILABLE, "body",
                    "the server holds %d MiB of parsed requests already and takes no more now; retry",
                    (int)(API_JSON_LIVE_BUDGET >> 20));
        return NULL;
    }
    if (!j) {
        api_problem(res, API_P_INVALID_JSON, "body", "line %d, column %d: %s", e.line, e.column, e.text);
        return NULL;
    }
    return j;
}

const char *api_response_content_type(const api_response *res)
{
    if (res->content_type) return res->content_type;
    return res->status >= 400 ? "application/problem+json" : "application/json";
}

char *api_response_body(const api_response *res, size_t *len)
{
    char *s;
    if (res->text) {
        s = malloc(res->text_len + 1);
        if (!s) return NULL;
        memcpy(s, res->text, res->text_len);
        s[res->text_len] = 0;
        *len = res->text_len;
        return s;
    }
    if (!res->json) {
        s = strdup("");
        *len = 0;
        return s;
    }
    s = json_dumps(res->json, JSON_COMPACT | JSON_REAL_PRECISION(10));
    if (!s) return NULL;
    size_t n = strlen(s);
    char *t = realloc(s, n + 2);
    if (!t) {
        free(s);
        return NULL;
    }
    t[n] = '\n';
    t[n + 1] = 0;
    *len = n + 1;
    return t;
}

void api_response_clear(api_response *res)
{
    if (res->json) json_decref(res->json);
    free(res->text);
    memset(res, 0, sizeof *res);
}

static int hexval(int c)
{
    if (c >= '0' && c <= '9') return c - '0';
    c = tolower(c);
    return (c >= 'a' && c <= 'f') ? c - 'a' + 10 : -1;
}

int api_query_get(const char *query, const char *key, char *out, size_t n)
{
    if (!query || !n) return 0;
    size_t klen = strlen(key);
    const char *p = query;
    while (*p) {
        const char *amp = strchr(p, '&');
        size_t len = amp ? (size_t)(amp - p) : strlen(p);
        if (len > klen && strncmp(p, key, klen) == 0 && p[klen] == '=') {
            size_t o = 0, i;
            for (i = klen + 1; i < len && o + 1 < n; i++) {
                int c = (unsigned char)p[i];
                if (c == '+')
                    c = ' ';
                else if (c == '%' && i + 2 < len + 1 && hexval(p[i + 1]) >= 0 && hexval(p[i + 2]) >= 0) {
                    c = hexval(p[i + 1]) * 16 + hexval(p[i + 2]);
                    i += 2;
                }
                out[o++] = (char)c;
            }
            out[o] = 0;
            if (i < len) out[0] = 0; /* did not fit: never a truncated value */
            return 1;
        }
        if (!amp) break;
        p = amp + 1;
    }
    return 0;
}

int api_arg(const api_request *req, const char *key, char *out, size_t n)
{
    if (!req || !n) return 0;
    if (!req->arg) return api_query_get(req->query, key, out, n);
    const char *v = req->arg(req->arg_src, key);
    if (!v) return 0;
    if (strlen(v) >= n) { /* does not fit: never a truncated value */
        out[0] = 0;
        return 1;
    }
    memcpy(out, v, strlen(v) + 1);
    return 1;
}

/* Whether the allow-list entry t ("host", "host:port", "host:*", "[v6]:port")
 * admits host (as curl gives it, IPv6 in brackets) on port. A bare host
 * admits its scheme's default port only (port == defport). */
static int entry_allows(const char *t, const char *host, long port, long defport)
{
    char name[256];
    const char *colon = NULL;
    if (t[0] == '[') { /* [v6] or [v6]:port */
        const char *close = strchr(t, ']');
        if (!close) return 0;
        colon = close[1] == ':' ? close + 1 : NULL;
        if (close[1] && !colon) return 0;
    } else {
        colon = strrchr(t, ':');
        if (colon && strchr(t, ':') != colon) colon = NULL; /* a bare IPv6 address: no port */
    }
    size_t hl = colon ? (size_t)(colon - t) : strlen(t);
    if (hl == 0 || hl >= sizeof name) return 0;
    memcpy(name, t, hl);
    name[hl] = 0;
    size_t hn = strlen(host);
    int bracketed = hn > 2 && host[0] == '[' && host[hn - 1] == ']'; /* IPv6: [::1] or ::1 in the list */
    int same =
        curl_strequal(name, host) || (bracketed && strlen(name) == hn - 2 && curl_strnequal(name, host + 1, hn - 2));
    if (!same) return 0;
    if (!colon) return port == defport;
    if (strcmp(colon + 1, "*") == 0) return 1;
    char *end;
    long p = strtol(colon + 1, &end, 10);
    return *end == 0 && end != colon + 1 && p == port;
}

int api_host_allowed(const char *url, const char *allow)
{
    if (!url || !allow || !*allow) return 0;
    /* libcurl's URL parser, the one that delivers the callback: the host
     * and port compared are the ones curl will connect to */
    CURLU *u = curl_url();
    char *host = NULL, *user = NULL, *password = NULL, *port = NULL, *scheme = NULL;
    int ok = 0;
    if (u && curl_url_set(u, CURLUPART_URL, url, 0) == CURLUE_OK &&
        curl_url_get(u, CURLUPART_HOST, &host, 0) == CURLUE_OK && host &&
        curl_url_get(u, CURLUPART_SCHEME, &scheme, 0) == CURLUE_OK && scheme &&
        curl_url_get(u, CURLUPART_PORT, &port, CURLU_DEFAULT_PORT) == CURLUE_OK && port) {
        /* user@host: refuse rather than trust that every reader takes the same part for the host */
        int userinfo = curl_url_get(u, CURLUPART_USER, &user, 0) == CURLUE_OK ||
                       curl_url_get(u, CURLUPART_PASSWORD, &password, 0) == CURLUE_OK;
        long defport = curl_strequal(scheme, "https") ? 443 : curl_strequal(scheme, "http") ? 80 : -1;
        long pn = strtol(port, NULL, 10);
        char list[1024];
        snprintf(list, sizeof list, "%s", allow);
        for (char *save = NULL, *t = strtok_r(list, ", ", &save); t && !userinfo && !ok;
             t = strtok_r(NULL, ", ", &save))
            ok = entry_allows(t, host, pn, defport);
    }
    curl_free(host);
    curl_free(user);
    curl_free(password);
    curl_free(port);
    curl_free(scheme);
    curl_url_cleanup(u);
    return ok;
}
