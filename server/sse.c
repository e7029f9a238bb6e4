/* sse.c — see sse.h. The content reader runs in the connection's MHD
 * thread and never waits: it sends what changed, a keep-alive comment after
 * SSE_KEEPALIVE_S without an event, or suspends the connection until the
 * hub's next tick resumes it. */
#include "server/sse.h"
#include "api/job_notify.h"
#include "api/jobs.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SSE_KEEPALIVE_S 15.0 /* a comment after this long without an event */
#define SSE_RECENT      64   /* notifications remembered for streams about to suspend */

typedef struct sse_state {
    sse_hub *hub;
    struct MHD_Connection *con;
    api_ctx *api;
    long long id;
    long long last_iteration; /* last event id sent */
    char last_state[16];
    int sent_any, done, idle;
    double polled_at; /* when next_event last read the job */
    char *pending;    /* bytes not yet handed to MHD */
    size_t pending_len, pending_off;
    /* under the hub's mutex: */
    int suspended;
    double due; /* resume at */
    struct sse_state *prev, *next;
} sse_state;

struct sse_hub {
    pthread_mutex_t mu;
    sse_state *head; /* suspended streams */
    int streams, shutdown;
    double poll_s; /* SSE_POLL_S, or SSE_POLL_NOTIFIED_S while a listener runs */
    /* the store's notifications (api/job_notify.h): started with the first stream */
    int listen_tried, listening;
    atomic_int listen_stop;
    pthread_t listener;
    api_job_listener *lst;
    struct {
        long long id;
        double t;
    } recent[SSE_RECENT]; /* a ring, under mu */
    int recent_next;
};

sse_hub *sse_hub_create(void)
{
    sse_hub *h = calloc(1, sizeof *h);
    if (h) pthread_mutex_init(&h->mu, NULL);
    if (h) h->poll_s = SSE_POLL_S;
    return h;
}

static void unlink_locked(sse_hub *h, sse_state *s)
{
    if (s->prev)
        s->prev->next = s->next;
    else if (h->head == s)
        h->head = s->next;
    if (s->next) s->next->prev = s->prev;
    s->prev = s->next = NULL;
}

/* The listener: each notified job's suspended streams are made due now and resumed. */
static void resume_due(sse_hub *h, double now);

static void *listen_main(void *arg)
{
    sse_hub *h = arg;
    int64_t ids[64];
    while (!atomic_load(&h->listen_stop)) {
        int n = api_job_listen_wait(h->lst, 200, ids, 64);
        if (n <= 0) continue;
        double now = api_now_s();
        pthread_mutex_lock(&h->mu);
        for (int i = 0; i < n; i++) {
            h->recent[h->recent_next].id = (long long)ids[i];
            h->recent[h->recent_next].t = now;
            h->recent_next = (h->recent_next + 1) % SSE_RECENT;
            for (sse_state *s = h->head; s; s = s->next)
                if (s->id == (long long)ids[i]) s->due = 0;
        }
        pthread_mutex_unlock(&h->mu);
        resume_due(h, now);
    }
    return NULL;
}

/* Starts the listener once, on the first stream (the store is the api's). */
static void listen_start_locked(sse_hub *h, api_ctx *api)
{
    if (h->listen_tried) return;
    h->listen_tried = 1;
    if (!(h->lst = api_job_listen(api, 0))) return; /* SQLite: the streams poll */
    atomic_init(&h->listen_stop, 0);
    if (pthread_create(&h->listener, NULL, listen_main, h) != 0) {
        api_job_listen_close(h->lst);
        h->lst = NULL;
        return;
    }
    h->listening = 1;
    h->poll_s = SSE_POLL_NOTIFIED_S;
}

/* Whether job id was notified at or after t (a stream about to suspend missed it). */
static int notified_since_locked(const sse_hub *h, long long id, double t)
{
    for (int i = 0; i < SSE_RECENT; i++)
        if (h->recent[i].id == id && h->recent[i].t >= t) return 1;
    return 0;
}

/* Resumes every suspended stream due by now (all of them when now < 0). */
static void resume_due(sse_hub *h, double now)
{
    pthread_mutex_lock(&h->mu);
    for (sse_state *s = h->head, *nx; s; s = nx) {
        nx = s->next;
        if (now >= 0 && s->due > now) continue;
        unlink_locked(h, s);
        s->suspended = 0;
        MHD_resume_connection(s->con);
    }
    pthread_mutex_unlock(&h->mu);
}

void sse_hub_tick(sse_hub *h, double now)
{
    if (h) resume_due(h, now);
}

void sse_hub_shutdown(sse_hub *h)
{
    if (!h) return;
    pthread_mutex_lock(&h->mu);
    h->shutdown = 1;
    int listening = h->listening;
    h->listening = 0;
    pthread_mutex_unlock(&h->mu);
    if (listening) { /* within one wait (200 ms) */
        atomic_store(&h->listen_stop, 1);
        pthread_join(h->listener, NULL);
        api_job_listen_close(h->lst);
        h->lst = NULL;
    }
    resume_due(h, -1);
}

int sse_hub_streams(sse_hub *h)
{
    if (!h) return 0;
    pthread_mutex_lock(&h->mu);
    int n = h->streams;
    pthread_mutex_unlock(&h->mu);
    return n;
}

void sse_hub_free(sse_hub *h)
{
    if (!h) return;
    pthread_mutex_destroy(&h->mu);
    free(h);
}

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
    s->polled_at = api_now_s();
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
    if (s->pending_off >= s->pending_len) {
        if (s->done) return MHD_CONTENT_READER_END_OF_STREAM;
        char *ev = next_event(s);
        if (ev) {
            set_pending(s, ev);
            s->idle = 0;
        } else if (++s->idle * s->hub->poll_s >= SSE_KEEPALIVE_S) {
            s->idle = 0;
            set_pending(s, strdup(": keep-alive\n\n"));
        }
        if (s->pending_off >= s->pending_len) { /* nothing to say: wait off-thread for the next poll */
            sse_hub *h = s->hub;
            pthread_mutex_lock(&h->mu);
            if (h->shutdown) {
                pthread_mutex_unlock(&h->mu);
                return MHD_CONTENT_READER_END_OF_STREAM;
            }
            /* with a listener the poll is only the fallback; a change heard since this poll: at once */
            s->due = notified_since_locked(h, s->id, s->polled_at) ? 0 : api_now_s() + h->poll_s;
            s->suspended = 1;
            s->prev = NULL;
            s->next = h->head;
            if (h->head) h->head->prev = s;
            h->head = s;
            MHD_suspend_connection(s->con);
            pthread_mutex_unlock(&h->mu);
            return 0; /* legal with a suspended connection: read again once resumed */
        }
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
    sse_hub *h = s->hub;
    pthread_mutex_lock(&h->mu);
    if (s->suspended) unlink_locked(h, s); /* not expected: MHD frees the response after the request ends */
    h->streams--;
    pthread_mutex_unlock(&h->mu);
    free(s->pending);
    free(s);
}

struct MHD_Response *sse_job_response(sse_hub *h, api_ctx *api, struct MHD_Connection *con, long long job_id,
                                      const char *last_event_id)
{
    if (!h) return NULL;
    sse_state *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->hub = h;
    s->con = con;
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
    pthread_mutex_lock(&h->mu);
    h->streams++;
    listen_start_locked(h, api);
    pthread_mutex_unlock(&h->mu);
    struct MHD_Response *r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_read, s, sse_free);
    if (!r) {
        sse_free(s);
        return NULL;
    }
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "text/event-stream");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
    return r;
}
