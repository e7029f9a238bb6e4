/* http.c — libmicrohttpd glue. Every request goes through the api route
 * table (api/routes.c): method and path, then the API key for writing routes,
 * then the route's body limit and the server's upload budget while the body
 * arrives, then the handler. Paths no route knows are served from the web
 * directory (GET/HEAD only).
 *
 * A monitor thread (50 ms ticks) resumes suspended event streams (sse.h),
 * raises a request's cancel flag when its client leaves while the handler
 * computes (the compute pool then stops handing out its work, pool.h), and
 * closes connections that never sent a request so they cannot lock others
 * out. Shutdown: stop accepting, let in-flight requests finish and send
 * their answers for --shutdown-grace seconds, then cancel what still
 * computes (answered 503), then stop. */
#include "server/http.h"
#include "server/pool.h"
#include "server/sse.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* One TCP connection (the socket context of MHD_OPTION_NOTIFY_CONNECTION),
 * in the server's list for the monitor thread. Fields under http_server.mu. */
typedef struct conn_rec {
    struct MHD_Connection *con;
    int fd;
    struct sockaddr_storage addr;
    socklen_t addr_len;
    double t_open, t_last;          /* opened; last request ended */
    int requests;                   /* request heads received so far */
    int busy;                       /* a request is in progress */
    struct conn_state *dispatching; /* its handler is running: watch for the client leaving */
    int closing;                    /* the monitor shut the socket down */
    int nul_in_url;                 /* the request line or a query value held %00 (this connection's thread only) */
    struct conn_rec *prev, *next;
} conn_rec;

struct http_server {
    const server_config *cfg;
    api_ctx *api;
    struct MHD_Daemon *d;
    char web_root[PATH_MAX];
    sse_hub *sse;
    pthread_mutex_t mu;
    conn_rec *conns; /* every open connection */
    int nconns;
    pthread_t monitor;
    int monitor_started;
    atomic_int monitor_stop;
    atomic_int draining;       /* shutdown began: answer with Connection: close */
    atomic_int stop_compute;   /* the shutdown grace ran out: cancel every request's compute */
    atomic_int inflight;       /* requests begun and not yet completed (their response not yet sent) */
    atomic_ullong upload_used; /* bytes reserved by request bodies being received */
    double t_shutdown;
};

typedef struct conn_state {
    const api_route *route;
    char id[128];
    char *body;
    size_t len, cap;
    size_t reserved; /* of the upload budget */
    size_t declared; /* Content-Length + 1, when the client declared it */
    int too_large, over_budget;
    int status;
    double t0;
    atomic_int cancel; /* the client left while the handler ran */
    const char *note;  /* for the access log */
    conn_rec *rec;
    http_server *srv;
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
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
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
    if (res->retry_after[0])
        MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, res->retry_after);
    else if (res->status == 503)
        MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, "1");
    if (st->srv && atomic_load(&st->srv->draining)) MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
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

/* Constant-time comparison of the bearer token with the key. The scheme
 * name is case-insensitive (RFC 9110 section 11.1), one or more spaces follow it. */
static int authorized(const server_config *cfg, struct MHD_Connection *con)
{
    if (!cfg->api_key[0]) return 1;
    const char *h = MHD_lookup_connection_value(con, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
    if (!h || strncasecmp(h, "Bearer", 6) != 0 || h[6] != ' ') return 0;
    const char *tok = h + 6;
    while (*tok == ' ') tok++;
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

/* The longest decoded query value (MHD_KeyValueIterator). */
static enum MHD_Result longest_arg(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void)kind;
    (void)key;
    size_t *m = cls, n = value ? strlen(value) : 0;
    if (n > *m) *m = n;
    return MHD_YES;
}

/* Whether the peer of fd closed its end or the socket failed (poll, no wait). */
static int peer_gone(int fd)
{
    struct pollfd p = {.fd = fd, .events = POLLRDHUP};
    return poll(&p, 1, 0) == 1 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR | POLLNVAL));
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
    /* the monitor watches the socket while the handler runs; the compute
     * pool stops handing out this request's work once the client has left
     * or the shutdown grace has run out */
    pthread_mutex_lock(&s->mu);
    if (st->rec) st->rec->dispatching = st;
    pthread_mutex_unlock(&s->mu);
    pool_cancelled_take();
    pool_set_cancel(&st->cancel, &s->stop_compute);
    api_dispatch(s->api, &req, &res);
    pool_set_cancel(NULL, NULL);
    int cut = pool_cancelled_take();
    pthread_mutex_lock(&s->mu);
    if (st->rec) st->rec->dispatching = NULL;
    pthread_mutex_unlock(&s->mu);
    free(st->body); /* handled: its memory and budget go back before the answer is sent */
    st->body = NULL;
    st->len = st->cap = 0;
    if (st->reserved) atomic_fetch_sub(&s->upload_used, (unsigned long long)st->reserved);
    st->reserved = 0;
    if (cut) { /* the answer lacks work that was skipped: never send it */
        api_response_clear(&res);
        if (atomic_load(&st->cancel)) {
            st->note = " (cancelled: the client left)";
            st->status = 499; /* nginx's "client closed request", for the log and metrics only */
            return MHD_NO;    /* nobody to answer: close the connection */
        }
        st->note = " (cancelled: shutdown)";
        return send_problem(con, st, API_P_UNAVAILABLE, NULL,
                            "the server is shutting down and stopped this computation; retry", NULL);
    }
    if (res.stream_job_events && res.status == 200) {
        struct MHD_Response *sr = sse_job_response(s->sse, s->api, con, atoll(st->id), req.last_event_id);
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

/* Takes bytes of the upload budget for st; 0, or -1 when the budget is spent. */
static int reserve_upload(http_server *s, conn_state *st, size_t bytes)
{
    unsigned long long budget = (unsigned long long)s->cfg->upload_budget;
    unsigned long long used = atomic_load(&s->upload_used);
    do {
        if (used + bytes > budget) return -1;
    } while (!atomic_compare_exchange_weak(&s->upload_used, &used, used + bytes));
    st->reserved += bytes;
    return 0;
}

/* Connections open from the address of rec (mutex held). */
static int same_ip_locked(const http_server *s, const conn_rec *rec)
{
    int n = 0;
    for (const conn_rec *c = s->conns; c; c = c->next) {
        if (c->addr.ss_family != rec->addr.ss_family) continue;
        if (c->addr.ss_family == AF_INET && ((const struct sockaddr_in *)&c->addr)->sin_addr.s_addr ==
                                                ((const struct sockaddr_in *)&rec->addr)->sin_addr.s_addr)
            n++;
        else if (c->addr.ss_family == AF_INET6 &&
                 memcmp(&((const struct sockaddr_in6 *)&c->addr)->sin6_addr,
                        &((const struct sockaddr_in6 *)&rec->addr)->sin6_addr, sizeof(struct in6_addr)) == 0)
            n++;
    }
    return n;
}

/* MHD_OPTION_UNESCAPE_CALLBACK: MHD's own decoding, except that an encoded
 * NUL is noted: decoded, it would cut the string short, so /models/1%00
 * would read as /models/1. on_request refuses such a request. */
static size_t unescape_noting_nul(void *cls, struct MHD_Connection *con, char *s)
{
    (void)cls;
    for (const char *p = s; (p = strchr(p, '%')) != NULL; p++)
        if (p[1] == '0' && p[2] == '0') {
            const union MHD_ConnectionInfo *ci = MHD_get_connection_info(con, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
            if (ci && ci->socket_context) ((conn_rec *)ci->socket_context)->nul_in_url = 1;
            break;
        }
    return MHD_http_unescape(s);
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
        atomic_init(&st->cancel, 0);
        atomic_fetch_add(&s->inflight, 1);
        st->srv = s;
        st->t0 = api_now_s();
        snprintf(st->method, sizeof st->method, "%s", method);
        snprintf(st->path, sizeof st->path, "%s", url);
        *con_cls = st;
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(con, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
        int over_ip = 0;
        pthread_mutex_lock(&s->mu);
        st->rec = ci ? ci->socket_context : NULL;
        if (st->rec) {
            st->rec->requests++;
            st->rec->busy = 1;
            over_ip = same_ip_locked(s, st->rec) > s->cfg->per_ip_connections;
        }
        pthread_mutex_unlock(&s->mu);
        if (over_ip) {
            char d[200];
            snprintf(d, sizeof d, "more than %d connections are open from your address; close idle ones and retry",
                     s->cfg->per_ip_connections);
            MHD_set_connection_option(con, MHD_CONNECTION_OPTION_TIMEOUT, 2u);
            st->note = " (over the per-address connection limit)";
            api_response res = {0};
            api_problem(&res, API_P_UNAVAILABLE, NULL, "%s", d);
            size_t len = 0;
            char *body = api_response_body(&res, &len);
            api_response_clear(&res);
            struct MHD_Response *r = body ? MHD_create_response_from_buffer(len, body, MHD_RESPMEM_MUST_FREE) : NULL;
            if (!r) {
                free(body);
                return MHD_NO;
            }
            MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
            MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, "1");
            MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
            st->status = 503;
            enum MHD_Result ret = MHD_queue_response(con, 503, r);
            MHD_destroy_response(r);
            return ret;
        }
        if (st->rec && st->rec->nul_in_url) {
            st->rec->nul_in_url = 0;
            return send_problem(con, st, API_P_BAD_REQUEST, "url",
                                "the path or a query value holds an encoded NUL (%00), which no name or id may contain",
                                NULL);
        }
        size_t longest = 0;
        MHD_get_connection_values(con, MHD_GET_ARGUMENT_KIND, longest_arg, &longest);
        if (longest > API_QUERY_VALUE_MAX) {
            char d[160];
            snprintf(d, sizeof d, "a query value is %zu bytes long; at most %d are taken", longest,
                     API_QUERY_VALUE_MAX);
            return send_problem(con, st, API_P_URI_TOO_LONG, "query", d, NULL);
        }
        int known;
        char allow[64];
        if (strcmp(s->cfg->role, "worker") == 0 && strcmp(url, "/health") != 0 && strcmp(url, "/ready") != 0)
            return send_problem(con, st, API_P_NOT_FOUND, NULL,
                                "this replica runs --role worker: it serves only /health and /ready", NULL);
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
            /* the declared body is reserved up front, so a request the budget cannot take is refused now */
            if (!errno && *end == 0 && n > 0) st->declared = (size_t)n + 1;
            if (st->declared && reserve_upload(s, st, st->declared)) {
                char d[200];
                snprintf(d, sizeof d,
                         "the server is receiving %ld bytes of request bodies already and takes no more now; retry",
                         s->cfg->upload_budget);
                st->note = " (upload budget spent)";
                return send_problem(con, st, API_P_UNAVAILABLE, "body", d, NULL);
            }
        }
        /* a request head came: the connection has its full idle timeout now */
        MHD_set_connection_option(con, MHD_CONNECTION_OPTION_TIMEOUT, (unsigned)s->cfg->timeout_s);
        return MHD_YES;
    }
    if (st->status) { /* a response is queued already: drop the rest of the body */
        *upload_size = 0;
        return MHD_YES;
    }
    if (*upload_size) { /* accumulate the body within the route's limit and the upload budget */
        size_t limit = st->route ? st->route->body_limit : 0;
        if (st->too_large || st->over_budget || st->len + *upload_size > limit) {
            if (!st->over_budget) st->too_large = 1;
        } else {
            if (st->len + *upload_size + 1 > st->cap) {
                size_t cap = st->cap ? st->cap : 4096;
                while (cap < st->len + *upload_size + 1) cap *= 2;
                if (cap > limit + 1) cap = limit + 1;
                if (st->declared && cap > st->declared) cap = st->declared; /* what was reserved is enough */
                if (cap > st->reserved && reserve_upload(s, st, cap - st->reserved)) {
                    st->over_budget = 1; /* refused when the body is in; nothing more is kept */
                    free(st->body);
                    st->body = NULL;
                    st->len = st->cap = 0;
                    *upload_size = 0;
                    return MHD_YES;
                }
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
    if (st->over_budget) {
        char d[200];
        snprintf(d, sizeof d,
                 "the server is receiving %ld bytes of request bodies already and takes no more now; retry",
                 s->cfg->upload_budget);
        st->note = " (upload budget spent)";
        return send_problem(con, st, API_P_UNAVAILABLE, "body", d, NULL);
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
        fprintf(stderr, "%s %s %d %.1f ms%s%s\n", st->method, st->path, st->status, dt * 1e3,
                toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " (aborted)", st->note ? st->note : "");
    }
    pthread_mutex_lock(&s->mu);
    if (st->rec) {
        st->rec->busy = 0;
        st->rec->dispatching = NULL;
        st->rec->t_last = api_now_s();
    }
    pthread_mutex_unlock(&s->mu);
    if (st->reserved) atomic_fetch_sub(&s->upload_used, (unsigned long long)st->reserved);
    free(st->body);
    free(st);
    *con_cls = NULL;
    atomic_fetch_sub(&s->inflight, 1);
}

/* Keeps the list of open connections for the monitor. */
static void on_connection(void *cls, struct MHD_Connection *con, void **socket_context,
                          enum MHD_ConnectionNotificationCode toe)
{
    http_server *s = cls;
    if (toe == MHD_CONNECTION_NOTIFY_STARTED) {
        conn_rec *r = calloc(1, sizeof *r);
        if (!r) return; /* not watched: MHD still serves it */
        r->con = con;
        const union MHD_ConnectionInfo *fi = MHD_get_connection_info(con, MHD_CONNECTION_INFO_CONNECTION_FD);
        r->fd = fi ? fi->connect_fd : -1;
        const union MHD_ConnectionInfo *ai = MHD_get_connection_info(con, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
        if (ai && ai->client_addr) {
            socklen_t len =
                ai->client_addr->sa_family == AF_INET6 ? sizeof(struct sockaddr_in6) : sizeof(struct sockaddr_in);
            memcpy(&r->addr, ai->client_addr, len);
            r->addr_len = len;
        }
        r->t_open = r->t_last = api_now_s();
        pthread_mutex_lock(&s->mu);
        r->next = s->conns;
        if (s->conns) s->conns->prev = r;
        s->conns = r;
        s->nconns++;
        pthread_mutex_unlock(&s->mu);
        *socket_context = r;
        return;
    }
    conn_rec *r = *socket_context; /* closed: MHD closes the socket after this returns */
    if (!r) return;
    pthread_mutex_lock(&s->mu);
    if (r->prev)
        r->prev->next = r->next;
    else
        s->conns = r->next;
    if (r->next) r->next->prev = r->prev;
    s->nconns--;
    pthread_mutex_unlock(&s->mu);
    free(r);
    *socket_context = NULL;
}

#define MONITOR_TICK_NS 50000000L /* 50 ms */

/* Shuts the socket of r down (mutex held, so MHD has not closed it yet);
 * MHD then sees the end of the stream and closes the connection. */
static void close_conn_locked(conn_rec *r)
{
    if (r->closing || r->fd < 0) return;
    r->closing = 1;
    shutdown(r->fd, SHUT_RDWR);
}

/* The monitor thread: resumes SSE streams, notices clients that left while
 * their handler computes, and closes connections that sent no request:
 * after --header-timeout always, and after a second when the connections
 * come close to --max-connections (oldest first, then keep-alive ones
 * idle longest), so idle sockets cannot lock new clients out. */
static void *monitor(void *arg)
{
    http_server *s = arg;
    const int max = s->cfg->max_connections;
    const int high = max - (max / 8 > 4 ? max / 8 : 4); /* keep this many slots free for new clients */
    while (!atomic_load(&s->monitor_stop)) {
        struct timespec ts = {0, MONITOR_TICK_NS};
        nanosleep(&ts, NULL);
        double now = api_now_s();
        sse_hub_tick(s->sse, now);
        pthread_mutex_lock(&s->mu);
        int open = 0;
        for (conn_rec *r = s->conns; r; r = r->next) {
            if (r->dispatching && r->fd >= 0 && !atomic_load(&r->dispatching->cancel) && peer_gone(r->fd))
                atomic_store(&r->dispatching->cancel, 1);
            if (!r->busy && !r->requests && !r->closing && now - r->t_open > s->cfg->header_timeout_s)
                close_conn_locked(r);
            if (!r->closing) open++;
        }
        for (int pass = 0; pass < 2 && open > high; pass++) { /* pass 0: never sent a request; 1: keep-alive idle */
            while (open > high) {
                conn_rec *pick = NULL;
                for (conn_rec *r = s->conns; r; r = r->next) {
                    if (r->busy || r->closing || (pass == 0 ? r->requests != 0 : r->requests == 0)) continue;
                    double t = pass == 0 ? r->t_open : r->t_last;
                    if (now - t < 1.0) continue; /* just opened: its request is probably on the way */
                    if (!pick || t < (pass == 0 ? pick->t_open : pick->t_last)) pick = r;
                }
                if (!pick) break;
                close_conn_locked(pick);
                open--;
            }
        }
        pthread_mutex_unlock(&s->mu);
    }
    return NULL;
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
    pthread_mutex_init(&s->mu, NULL);
    atomic_init(&s->monitor_stop, 0);
    atomic_init(&s->draining, 0);
    atomic_init(&s->stop_compute, 0);
    atomic_init(&s->inflight, 0);
    atomic_init(&s->upload_used, 0);
    if (cfg->web[0] && !realpath(cfg->web, s->web_root)) s->web_root[0] = 0;
    struct sockaddr_storage addr = {0};
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG | MHD_ALLOW_SUSPEND_RESUME;
    struct sockaddr_in *a4 = (struct sockaddr_in *)&addr;
    struct sockaddr_in6 *a6 = (struct sockaddr_in6 *)&addr;
    if (inet_pton(AF_INET, cfg->host, &a4->sin_addr) == 1) {
        a4->sin_family = AF_INET;
        a4->sin_port = htons((uint16_t)cfg->port);
    } else if (inet_pton(AF_INET6, cfg->host, &a6->sin6_addr) == 1) {
        a6->sin6_family = AF_INET6;
        a6->sin6_port = htons((uint16_t)cfg->port);
        /* "::" takes IPv4 clients too (as IPv4-mapped addresses); a specific address only itself */
        flags |= IN6_IS_ADDR_UNSPECIFIED(&a6->sin6_addr) ? MHD_USE_DUAL_STACK : MHD_USE_IPv6;
    } else {
        snprintf(err, n, "--host: \"%s\" is not an IPv4 or IPv6 address", cfg->host);
        pthread_mutex_destroy(&s->mu);
        free(s);
        return NULL;
    }
    if (!(s->sse = sse_hub_create())) {
        snprintf(err, n, "out of memory");
        pthread_mutex_destroy(&s->mu);
        free(s);
        return NULL;
    }
    flags |= MHD_is_feature_supported(MHD_FEATURE_EPOLL) == MHD_YES ? MHD_USE_EPOLL : MHD_USE_POLL;
    /* MHD's own per-address limit resets connections without an answer: it
     * is the hard stop at twice ours; up to it, a request beyond ours gets a 503 */
    long hard_ip = 2L * cfg->per_ip_connections;
    if (hard_ip > cfg->max_connections) hard_ip = cfg->max_connections;
    if (hard_ip < cfg->per_ip_connections) hard_ip = cfg->per_ip_connections;
    /* until a request head arrives a connection has --header-timeout; then --timeout */
    unsigned first_timeout =
        (unsigned)(cfg->header_timeout_s < cfg->timeout_s ? cfg->header_timeout_s : cfg->timeout_s);
    s->d = MHD_start_daemon(flags, (uint16_t)cfg->port, NULL, NULL, on_request, s, MHD_OPTION_SOCK_ADDR,
                            (struct sockaddr *)&addr, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->threads,
                            MHD_OPTION_CONNECTION_LIMIT, (unsigned)cfg->max_connections,
                            MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)hard_ip, MHD_OPTION_CONNECTION_TIMEOUT,
                            first_timeout, MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)cfg->memory_limit,
                            MHD_OPTION_NOTIFY_COMPLETED, on_completed, s, MHD_OPTION_NOTIFY_CONNECTION, on_connection,
                            s, MHD_OPTION_UNESCAPE_CALLBACK, unescape_noting_nul, NULL, MHD_OPTION_END);
    if (!s->d) {
        snprintf(err, n, "cannot listen on %s port %d: %s", cfg->host, cfg->port, strerror(errno));
        sse_hub_free(s->sse);
        pthread_mutex_destroy(&s->mu);
        free(s);
        return NULL;
    }
    if (pthread_create(&s->monitor, NULL, monitor, s) != 0) {
        snprintf(err, n, "cannot start the connection monitor thread");
        MHD_stop_daemon(s->d);
        sse_hub_free(s->sse);
        pthread_mutex_destroy(&s->mu);
        free(s);
        return NULL;
    }
    s->monitor_started = 1;
    return s;
}

int http_port(const http_server *s)
{
    const union MHD_DaemonInfo *i = MHD_get_daemon_info(s->d, MHD_DAEMON_INFO_BIND_PORT);
    return i ? (int)i->port : -1;
}

void http_quiesce(http_server *s)
{
    if (!s || !s->d) return;
    s->t_shutdown = api_now_s();
    atomic_store(&s->draining, 1);
    MHD_quiesce_daemon(s->d);
    sse_hub_shutdown(s->sse); /* event streams end: clients reconnect with Last-Event-ID */
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

void http_stop(http_server *s)
{
    if (!s) return;
    if (s->d) {
        if (!atomic_load(&s->draining)) http_quiesce(s);
        /* in-flight requests finish and their answers go out; after the
         * grace their computations are cancelled (503), and a few seconds
         * later whatever is left (a stalled upload) is cut */
        double grace = s->cfg->shutdown_grace_s;
        while (atomic_load(&s->inflight) > 0 && api_now_s() - s->t_shutdown < grace) sleep_ms(20);
        atomic_store(&s->stop_compute, 1);
        while (atomic_load(&s->inflight) > 0 && api_now_s() - s->t_shutdown < grace + 3) sleep_ms(20);
        if (atomic_load(&s->inflight) > 0)
            fprintf(stderr, "frame-server: %d request(s) still in progress at exit are cut\n",
                    atomic_load(&s->inflight));
    }
    if (s->monitor_started) {
        atomic_store(&s->monitor_stop, 1);
        pthread_join(s->monitor, NULL);
    }
    sse_hub_shutdown(s->sse); /* no suspended connection may remain for MHD_stop_daemon */
    if (s->d) MHD_stop_daemon(s->d);
    sse_hub_free(s->sse);
    pthread_mutex_destroy(&s->mu);
    free(s);
}
