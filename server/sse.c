/* sse.c — see sse.h. The content reader runs in the connection's MHD
 * thread: it polls the job row (SSE_POLL_MS) and, when nothing changed for a
 * while, sends a comment line as keep-alive. Polling inside the reader keeps
 * the HTTP threads simple at the cost of holding one pool thread per poll
 * interval; the UI opens one stream at a time. */
#include "server/sse.h"
#include "api/jobs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define SSE_POLL_MS         150
#define SSE_KEEPALIVE_POLLS 100 /* 15 s */

typedef struct {
    api_ctx *api;
    long long id;
    long long last_iteration; /* last event id sent */
    char last_state[16];
    int sent_any, done, idle;
    char *pending; /* bytes not yet handed to MHD */
    size_t pending_len, pending_off;
} sse_state;

static void set_pending(sse_state *s, char *text)
{
    free(s->pending);
    s->pending = text;
    s->pending_len = text ? strlen(text) : 0;
    s->pending_off = 0;
}

/* Builds the next event, or NULL when nothing changed. */
static char *next_event(sse_state *s)
{
    api_job_view j;
    if (api_job_view_get(s->api, s->id, &j)) {
        s->done = 1;
        return strdup("event: error\ndata: {\"detail\":\"the job is gone\"}\n\n");
    }
    int final = j.final;
    int changed = !s->sent_any || j.iteration > s->last_iteration || strcmp(j.state, s->last_state);
    char *ev = NULL;
    if (changed && (j.iteration > s->last_iteration || final || !s->sent_any)) {
        char *data = json_dumps(j.json, JSON_COMPACT);
        size_t n = (data ? strlen(data) : 0) + 96;
        ev = malloc(n);
        if (ev)
            snprintf(ev, n, "id: %lld\nevent: %s\ndata: %s\n\n", (long long)j.iteration, final ? "end" : "progress",
                     data ? data : "{}");
        free(data);
        s->sent_any = 1;
        if (j.iteration > s->last_iteration) s->last_iteration = j.iteration;
        snprintf(s->last_state, sizeof s->last_state, "%s", j.state);
        if (final) s->done = 1;
    }
    api_job_view_clear(&j);
    return ev;
}

static ssize_t sse_read(void *cls, uint64_t pos, char *buf, size_t max)
{
    (void)pos;
    sse_state *s = cls;
    while (s->pending_off >= s->pending_len) {
        if (s->done) return MHD_CONTENT_READER_END_OF_STREAM;
        char *ev = next_event(s);
        if (ev) {
            set_pending(s, ev);
            s->idle = 0;
            break;
        }
        if (++s->idle >= SSE_KEEPALIVE_POLLS) {
            s->idle = 0;
            set_pending(s, strdup(": keep-alive\n\n"));
            break;
        }
        struct timespec ts = {0, SSE_POLL_MS * 1000000L};
        nanosleep(&ts, NULL);
    }
    size_t n = s->pending_len - s->pending_off;
    if (n > max) n = max;
    memcpy(buf, s->pending + s->pending_off, n);
    s->pending_off += n;
    return (ssize_t)n;
}

static void sse_free(void *cls)
{
    sse_state *s = cls;
    free(s->pending);
    free(s);
}

struct MHD_Response *sse_job_response(api_ctx *api, long long job_id, const char *last_event_id)
{
    sse_state *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->api = api;
    s->id = job_id;
    s->last_iteration = -1;
    if (last_event_id) {
        char *end;
        long long v = strtoll(last_event_id, &end, 10);
        if (*end == 0 && v >= 0) {
            s->last_iteration = v;
            s->sent_any = 1; /* resume: only what is newer (or the end) */
        }
    }
    struct MHD_Response *r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_read, s, sse_free);
    if (!r) {
        free(s);
        return NULL;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "text/event-stream");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    return r;
}
