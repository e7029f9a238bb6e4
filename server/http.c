/* http.c — libmicrohttpd glue. Every request goes through the api route
 * table (api/routes.c): method and path, then the API key for writing routes,
 * then the route's body limit while the body arrives, then the handler. Paths
 * no route knows are served from the web directory (GET/HEAD only). */
#include "server/http.h"
#include "server/sse.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

struct http_server {
    const server_config *cfg;
    api_ctx *api;
    struct MHD_Daemon *d;
    char web_root[PATH_MAX];
};

typedef struct {
    const api_route *route;
    char id[128];
    char *body;
    size_t len, cap;
    int too_large;
    int status;
    double t0;
    char method[12];
    char path[256];
} conn_state;

static enum MHD_Result send_response(struct MHD_Connection *con, conn_state *st, api_response *res)
{
    size_t len = 0;
    char *body = api_response_body(res, &len);
    if (!body) { /* the document could not be serialised (out of memory): a fixed 500, allocating nothing */
        static const char oom[] = "{\"type\":\"https://frame.example/problems/internal\",\"title\":\"Internal error\","
                                  "\"status\":500,\"detail\":\"out of memory while sending the response\"}";
        struct MHD_Response *r = MHD_create_response_from_buffer(sizeof oom - 1, (void *)oom, MHD_RESPMEM_PERSISTENT);
        if (!r) return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
        st->status = 500;
        enum MHD_Result ret = MHD_queue_response(con, 500, r);
        MHD_destroy_response(r);
        return ret;
    }
    struct MHD_Response *r = MHD_create_response_from_buffer(len, body, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(body);
        return MHD_NO;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, api_response_content_type(res));
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    if (res->location[0]) MHD_add_response_header(r, MHD_HTTP_HEADER_LOCATION, res->location);
    if (res->allow[0]) MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, res->allow);
    if (res->status == 401) MHD_add_response_header(r, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer");
    st->status = res->status;
    enum MHD_Result ret = MHD_queue_response(con, (unsigned)res->status, r);
    MHD_destroy_response(r);
    return ret;
}

static enum MHD_Result send_problem(struct MHD_Connection *con, conn_state *st, api_problem_kind k, const char *field,
                                    const char *detail, const char *allow)
{
    api_response res = {0};
    api_problem(&res, k, field, "%s", detail);
    if (allow) snprintf(res.allow, sizeof res.allow, "%s", allow);
    enum MHD_Result r = send_response(con, st, &res);
    api_response_clear(&res);
    return r;
}

/* Constant-time comparison of the bearer token with the key. */
static int authorized(const server_config *cfg, struct MHD_Connection *con)
{
    if (!cfg->api_key[0]) return 1;
    const char *h = MHD_lookup_connection_value(con, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
    if (!h || strncmp(h, "Bearer ", 7) != 0) return 0;
    const char *tok = h + 7;
    size_t a = strlen(tok), b = strlen(cfg->api_key);
    unsigned diff = (unsigned)(a ^ b);
    for (size_t i = 0; i < a && i < b; i++) diff |= (unsigned)(tok[i] ^ cfg->api_key[i]);
    return diff == 0 && a == b;
}

static const char *mime_of(const char *path)
{
    static const struct {
        const char *ext, *type;
    } types[] = {{".html", "text/html; charset=utf-8"},
                 {".js", "text/javascript; charset=utf-8"},
                 {".mjs", "text/javascript; charset=utf-8"},
                 {".css", "text/css; charset=utf-8"},
                 {".json", "application/json"},
                 {".svg", "image/svg+xml"},
                 {".png", "image/png"},
                 {".ico", "image/x-icon"},
                 {".txt", "text/plain; charset=utf-8"},
                 {".map", "application/json"},
                 {".woff2", "font/woff2"},
                 {".wasm", "application/wasm"}};
    const char *dot = strrchr(path, '.');
    for (size_t i = 0; dot && i < sizeof types / sizeof types[0]; i++)
        if (strcmp(dot, types[i].ext) == 0) return types[i].type;
    return "application/octet-stream";
}

/* Serves a file below the web root; refuses any path that leaves it. */
static enum MHD_Result serve_static(http_server *s, struct MHD_Connection *con, conn_state *st, const char *url)
{
    char missing[320];
    snprintf(missing, sizeof missing, "no resource at %s", url);
    if (!s->web_root[0] || strstr(url, "..") || strchr(url, '\\') || strstr(url, "//"))
        return send_problem(con, st, API_P_NOT_FOUND, NULL, missing, NULL);
    char path[PATH_MAX], real[PATH_MAX];
    const char *rel = strcmp(url, "/") == 0 ? "/index.html" : url;
    if ((size_t)snprintf(path, sizeof path, "%s%s", s->web_root, rel) >= sizeof path || !realpath(path, real) ||
        strncmp(real, s->web_root, strlen(s->web_root)) != 0 ||
        (real[strlen(s->web_root)] != '/' && real[strlen(s->web_root)] != 0))
        return send_problem(con, st, API_P_NOT_FOUND, NULL, missing, NULL);
    int fd = open(real, O_RDONLY | O_CLOEXEC);
    struct stat sb;
    if (fd < 0 || fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        if (fd >= 0) close(fd);
        return send_problem(con, st, API_P_NOT_FOUND, NULL, missing, NULL);
    }
    struct MHD_Response *r = MHD_create_response_from_fd((uint64_t)sb.st_size, fd);
    if (!r) {
        close(fd);
        return MHD_NO;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, mime_of(real));
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    st->status = 200;
    enum MHD_Result ret = MHD_queue_response(con, MHD_HTTP_OK, r);
    MHD_destroy_response(r);
    return ret;
}

/* A query argument as libmicrohttpd parsed it (decoded), for api_arg. */
static const char *query_arg(const void *con, const char *key)
{
    return MHD_lookup_connection_value((struct MHD_Connection *)con, MHD_GET_ARGUMENT_KIND, key);
}

static enum MHD_Result dispatch(http_server *s, struct MHD_Connection *con, conn_state *st, const char *url,
                                const char *method)
{
    api_request req = {0};
    req.method = method;
    req.path = url;
    req.id = st->id[0] ? st->id : NULL;
    req.raw_body = st->body;
    req.raw_len = st->len;
    req.content_type = MHD_lookup_connection_value(con, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    req.idempotency_key = MHD_lookup_connection_value(con, MHD_HEADER_KIND, "Idempotency-Key");
    req.last_event_id = MHD_lookup_connection_value(con, MHD_HEADER_KIND, "Last-Event-ID");
    req.arg = query_arg; /* the query as libmicrohttpd parsed it */
    req.arg_src = con;
    api_response res = {0};
    api_dispatch(s->api, &req, &res);
    if (res.stream_job_events && res.status == 200) {
        struct MHD_Response *sr = sse_job_response(s->api, atoll(st->id), req.last_event_id);
        api_response_clear(&res);
        if (!sr) return MHD_NO;
        st->status = 200;
        enum MHD_Result ok = MHD_queue_response(con, MHD_HTTP_OK, sr);
        MHD_destroy_response(sr);
        return ok;
    }
    enum MHD_Result r = send_response(con, st, &res);
    api_response_clear(&res);
    return r;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *con, const char *url, const char *method,
                                  const char *version, const char *upload, size_t *upload_size, void **con_cls)
{
    (void)version;
    http_server *s = cls;
    conn_state *st = *con_cls;
    if (!st) { /* headers have arrived: route, authorise, check the declared length */
        st = calloc(1, sizeof *st);
        if (!st) return MHD_NO;
        st->t0 = api_now_s();
        snprintf(st->method, sizeof st->method, "%s", method);
        snprintf(st->path, sizeof st->path, "%s", url);
        *con_cls = st;
        int known;
        char allow[64];
        st->route = api_route_match(method, url, st->id, sizeof st->id, &known, allow, sizeof allow);
        if (!st->route) {
            int is_get = strcmp(method, "GET") == 0 || strcmp(method, "HEAD") == 0;
            if (known) {
                char d[160];
                snprintf(d, sizeof d, "%s is not allowed on %s (allowed: %s)", method, url, allow);
                return send_problem(con, st, API_P_METHOD, NULL, d, allow);
            }
            if (!is_get) {
                char d[160];
                snprintf(d, sizeof d, "no resource at %s", url);
                /* a static path exists only for GET: say which methods it takes */
                return send_problem(con, st, API_P_NOT_FOUND, NULL, d, NULL);
            }
            return MHD_YES; /* static file, served when the (empty) body is in */
        }
        if ((st->route->flags & API_WRITES) && !authorized(s->cfg, con))
            return send_problem(con, st, API_P_UNAUTHORIZED, "Authorization",
                                "this route writes: send Authorization: Bearer <api key>", NULL);
        const char *cl = MHD_lookup_connection_value(con, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        if (cl) {
            char *end;
            errno = 0;
            unsigned long long n = strtoull(cl, &end, 10);
            if (!errno && *end == 0 && n > st->route->body_limit && n > 0) {
                char d[160];
                snprintf(d, sizeof d, "the body is %llu bytes; %s %s takes at most %zu", n, method, st->route->pattern,
                         st->route->body_limit);
                return send_problem(con, st, API_P_TOO_LARGE, "body", d, NULL);
            }
        }
        return MHD_YES;
    }
    if (st->status) { /* a response is queued already: drop the rest of the body */
        *upload_size = 0;
        return MHD_YES;
    }
    if (*upload_size) { /* accumulate the body within the route's limit */
        size_t limit = st->route ? st->route->body_limit : 0;
        if (st->too_large || st->len + *upload_size > limit) {
            st->too_large = 1;
        } else {
            if (st->len + *upload_size + 1 > st->cap) {
                size_t cap = st->cap ? st->cap : 4096;
                while (cap < st->len + *upload_size + 1) cap *= 2;
                if (cap > limit + 1) cap = limit + 1;
                char *b = realloc(st->body, cap);
                if (!b) return MHD_NO;
                st->body = b;
                st->cap = cap;
            }
            memcpy(st->body + st->len, upload, *upload_size);
            st->len += *upload_size;
            st->body[st->len] = 0;
        }
        *upload_size = 0;
        return MHD_YES;
    }
    if (st->too_large) {
        char d[160];
        snprintf(d, sizeof d, "the body exceeds the %zu bytes %s %s takes", st->route ? st->route->body_limit : 0,
                 method, st->route ? st->route->pattern : url);
        return send_problem(con, st, API_P_TOO_LARGE, "body", d, NULL);
    }
    if (!st->route) return serve_static(s, con, st, url);
    return dispatch(s, con, st, url, method);
}

static void on_completed(void *cls, struct MHD_Connection *con_unused, void **con_cls,
                         enum MHD_RequestTerminationCode toe)
{
    (void)con_unused;
    http_server *s = cls;
    conn_state *st = *con_cls;
    if (!st) return;
    double dt = api_now_s() - st->t0;
    api_metrics_request(api_route_index(st->route), st->status, dt);
    if (!s->cfg->quiet) {
        fprintf(stderr, "%s %s %d %.1f ms%s\n", st->method, st->path, st->status, dt * 1e3,
                toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " (aborted)");
    }
    free(st->body);
    free(st);
    *con_cls = NULL;
}

http_server *http_start(const server_config *cfg, api_ctx *api, char *err, size_t n)
{
    http_server *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, n, "out of memory");
        return NULL;
    }
    s->cfg = cfg;
    s->api = api;
    if (cfg->web[0] && !realpath(cfg->web, s->web_root)) s->web_root[0] = 0;
    struct sockaddr_in addr = {0};
    addr.sin_family = AF_INET;
    addr.sin_port = htons((uint16_t)cfg->port);
    if (inet_pton(AF_INET, cfg->host, &addr.sin_addr) != 1) {
        snprintf(err, n, "--host: \"%s\" is not an IPv4 address", cfg->host);
        free(s);
        return NULL;
    }
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG | MHD_USE_ITC;
    flags |= MHD_is_feature_supported(MHD_FEATURE_EPOLL) == MHD_YES ? MHD_USE_EPOLL : MHD_USE_POLL;
    s->d = MHD_start_daemon(flags, (uint16_t)cfg->port, NULL, NULL, on_request, s, MHD_OPTION_SOCK_ADDR,
                            (struct sockaddr *)&addr, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->threads,
                            MHD_OPTION_CONNECTION_LIMIT, (unsigned)cfg->max_connections,
                            MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)cfg->per_ip_connections,
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)cfg->timeout_s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                            (size_t)cfg->memory_limit, MHD_OPTION_NOTIFY_COMPLETED, on_completed, s, MHD_OPTION_END);
    if (!s->d) {
        snprintf(err, n, "cannot listen on %s:%d: %s", cfg->host, cfg->port, strerror(errno));
        free(s);
        return NULL;
    }
    return s;
}

int http_port(const http_server *s)
{
    const union MHD_DaemonInfo *i = MHD_get_daemon_info(s->d, MHD_DAEMON_INFO_BIND_PORT);
    return i ? (int)i->port : -1;
}

void http_quiesce(http_server *s)
{
    if (s && s->d) MHD_quiesce_daemon(s->d);
}

void http_stop(http_server *s)
{
    if (!s) return;
    if (s->d) MHD_stop_daemon(s->d);
    free(s);
}
