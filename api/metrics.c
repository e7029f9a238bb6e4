/* metrics.c — Prometheus counters of the service (frame_ prefix). Lock-free:
 * relaxed atomic adds on fixed tables, read when /metrics renders. */
#include "api/api.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ROUTES 64
static const int statuses[] = {200, 201, 202, 204, 304, 400, 401, 404, 405, 409, 413, 415, 422, 500, 501, 503};
#define NSTATUS ((int)(sizeof statuses / sizeof statuses[0]))
static const double buckets[] = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
#define NBUCKET ((int)(sizeof buckets / sizeof buckets[0]))

/* Route MAX_ROUTES - 1 collects unknown paths. */
static long req_count[MAX_ROUTES][NSTATUS + 1];
static long lat_bucket[MAX_ROUTES][NBUCKET + 1];
static long lat_sum_us[MAX_ROUTES];
static long evaluations;

void api_metrics_request(int route, int status, double seconds)
{
    if (route < 0 || route >= MAX_ROUTES - 1) route = MAX_ROUTES - 1;
    int s = NSTATUS;
    for (int i = 0; i < NSTATUS; i++)
        if (statuses[i] == status) s = i;
    __atomic_add_fetch(&req_count[route][s], 1, __ATOMIC_RELAXED);
    int b = NBUCKET;
    for (int i = NBUCKET - 1; i >= 0; i--)
        if (seconds <= buckets[i]) b = i;
    __atomic_add_fetch(&lat_bucket[route][b], 1, __ATOMIC_RELAXED);
    /* microseconds as an integer counter keeps the add atomic */
    __atomic_add_fetch(&lat_sum_us[route], (long)(seconds * 1e6), __ATOMIC_RELAXED);
}

void api_metrics_evaluations(long n) { __atomic_add_fetch(&evaluations, n, __ATOMIC_RELAXED); }

typedef struct {
    char *buf;
    size_t len, cap;
} sbuf;

static void put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    for (;;) {
        va_start(ap, fmt);
        size_t room = b->cap - b->len;
        int n = vsnprintf(b->buf ? b->buf + b->len : NULL, b->buf ? room : 0, fmt, ap);
        va_end(ap);
        if (n < 0) return;
        if (b->buf && (size_t)n < room) {
            b->len += (size_t)n;
            return;
        }
        size_t cap = b->cap ? b->cap * 2 : 8192;
        while (cap < b->len + (size_t)n + 1) cap *= 2;
        char *nb = realloc(b->buf, cap);
        if (!nb) return;
        b->buf = nb;
        b->cap = cap;
    }
}

static const char *route_label(const api_route *routes, int nroutes, int r, char *tmp, size_t n)
{
    if (r == MAX_ROUTES - 1 || r >= nroutes) return "unmatched";
    snprintf(tmp, n, "%s %s", routes[r].method, routes[r].pattern);
    return tmp;
}

char *api_metrics_text(api_ctx *ctx, const api_route *routes, int nroutes, size_t *len)
{
    sbuf b = {0};
    char tmp[160];
    put(&b, "# HELP frame_requests_total HTTP requests by route and status.\n"
            "# TYPE frame_requests_total counter\n");
    for (int r = 0; r < MAX_ROUTES; r++)
        for (int s = 0; s <= NSTATUS; s++) {
            long v = __atomic_load_n(&req_count[r][s], __ATOMIC_RELAXED);
            if (!v) continue;
            put(&b, "frame_requests_total{route=\"%s\",status=\"%s%d\"} %ld\n",
                route_label(routes, nroutes, r, tmp, sizeof tmp), s == NSTATUS ? "other-" : "",
                s == NSTATUS ? 0 : statuses[s], v);
        }
    put(&b, "# HELP frame_request_duration_seconds Request latency by route.\n"
            "# TYPE frame_request_duration_seconds histogram\n");
    for (int r = 0; r < MAX_ROUTES; r++) {
        long total = 0;
        for (int k = 0; k <= NBUCKET; k++) total += __atomic_load_n(&lat_bucket[r][k], __ATOMIC_RELAXED);
        if (!total) continue;
        const char *lab = route_label(routes, nroutes, r, tmp, sizeof tmp);
        long cum = 0;
        for (int k = 0; k < NBUCKET; k++) {
            cum += __atomic_load_n(&lat_bucket[r][k], __ATOMIC_RELAXED);
            put(&b, "frame_request_duration_seconds_bucket{route=\"%s\",le=\"%g\"} %ld\n", lab, buckets[k], cum);
        }
        put(&b, "frame_request_duration_seconds_bucket{route=\"%s\",le=\"+Inf\"} %ld\n", lab, total);
        put(&b, "frame_request_duration_seconds_sum{route=\"%s\"} %.6f\n", lab,
            (double)__atomic_load_n(&lat_sum_us[r], __ATOMIC_RELAXED) * 1e-6);
        put(&b, "frame_request_duration_seconds_count{route=\"%s\"} %ld\n", lab, total);
    }
    put(&b,
        "# HELP frame_queue_length Jobs waiting for a worker.\n# TYPE frame_queue_length gauge\n"
        "frame_queue_length %d\n",
        ctx->queue_length ? ctx->queue_length(ctx->host) : 0);
    put(&b, "# HELP frame_jobs Jobs by state.\n# TYPE frame_jobs gauge\n");
    static const char *states[] = {"queued", "running", "succeeded", "failed", "cancelled"};
    char err[128];
    db_conn *c = ctx->store && ctx->db_ready ? db_conn_get(ctx->store, err, sizeof err) : NULL;
    for (int i = 0; i < 5; i++) put(&b, "frame_jobs{state=\"%s\"} %d\n", states[i], c ? db_job_count(c, states[i]) : 0);
    put(&b,
        "# HELP frame_evaluations_total Engine evaluations.\n# TYPE frame_evaluations_total counter\n"
        "frame_evaluations_total %ld\n",
        __atomic_load_n(&evaluations, __ATOMIC_RELAXED));
    put(&b,
        "# HELP frame_workers Identification worker threads.\n# TYPE frame_workers gauge\n"
        "frame_workers %d\n",
        ctx->workers);
    *len = b.len;
    return b.buf;
}
