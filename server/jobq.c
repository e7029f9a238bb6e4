/* jobq.c — fixed pool of worker threads over the jobs table. A worker
 * claims a job, runs it through api_job_run (which owns the job's life:
 * monitor, runner, outcome) and delivers the callback of a job that ended. */
#include "server/jobq.h"
#include "api/host.h"
#include "api/job_notify.h"
#include "api/jobs.h"
#include "server/callback.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

struct jobq {
    api_ctx *api;
    int n;
    pthread_t *threads;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    atomic_int stop; /* read by the running jobs (api_job_env.stop) */
    int pending;
    /* PostgreSQL: jobs queued on any replica wake the idle workers here (api/job_notify.h) */
    api_job_listener *lst;
    pthread_t listener;
    int listening;
};

static void *listen_main(void *p)
{
    jobq *q = p;
    int64_t ids[64];
    while (!atomic_load(&q->stop)) {
        int n = api_job_listen_wait(q->lst, 200, ids, 64);
        if (n <= 0) continue;
        pthread_mutex_lock(&q->mu);
        q->pending += n;
        pthread_cond_broadcast(&q->cv);
        pthread_mutex_unlock(&q->mu);
    }
    return NULL;
}

typedef struct {
    jobq *q;
    int index;
} worker_arg;

static void *worker(void *p)
{
    worker_arg *w = p;
    jobq *q = w->q;
    char owner[96], host[64] = "host";
    gethostname(host, sizeof host - 1);
    snprintf(owner, sizeof owner, "%s:%d:%d", host, (int)getpid(), w->index);
    char err[256];
    db_conn *c = api_host_conn(q->api, err, sizeof err);
    while (!atomic_load(&q->stop) && c) {
        db_job_row job = {0};
        if (api_job_claim(q->api, c, owner, &job) > 0) {
            api_job_env env = {.owner = owner, .stop = &q->stop, .lease_s = api_job_lease_s(q->api)};
            if (api_job_outcome_final(api_job_run(q->api, c, &job, &env))) callback_deliver(q->api, job.id, &q->stop);
            /* the campaign this child ended: the parent's callback (once: one settle ends it) */
            if (env.ended_parent) callback_deliver(q->api, env.ended_parent, &q->stop);
            api_job_row_clear(&job);
            continue;
        }
        /* nothing to do: sleep until notified, or poll for expired leases */
        pthread_mutex_lock(&q->mu);
        if (!q->pending && !atomic_load(&q->stop)) {
            struct timespec ts;
            clock_gettime(CLOCK_REALTIME, &ts);
            ts.tv_sec += 2;
            pthread_cond_timedwait(&q->cv, &q->mu, &ts);
        }
        if (q->pending) q->pending--;
        pthread_mutex_unlock(&q->mu);
    }
    free(w);
    return NULL;
}

jobq *jobq_start(api_ctx *api, int workers, char *err, size_t n)
{
    jobq *q = calloc(1, sizeof *q);
    if (!q || !(q->threads = calloc((size_t)workers, sizeof *q->threads))) {
        free(q);
        snprintf(err, n, "out of memory");
        return NULL;
    }
    q->api = api;
    /* jobs of an earlier server of this host that was killed: take them up now, not after their lease */
    char host[64] = "host";
    gethostname(host, sizeof host - 1);
    int orphans = api_job_reclaim_orphans(api, host);
    if (orphans > 0) fprintf(stderr, "frame-server: %d job(s) of a stopped server taken up again\n", orphans);
    pthread_mutex_init(&q->mu, NULL);
    pthread_cond_init(&q->cv, NULL);
    for (int i = 0; i < workers; i++) {
        worker_arg *w = malloc(sizeof *w);
        if (!w) break;
        *w = (worker_arg){q, i};
        if (pthread_create(&q->threads[q->n], NULL, worker, w) != 0) {
            free(w);
            break;
        }
        q->n++;
    }
    if (q->n > 0 && (q->lst = api_job_listen(api, 1))) {
        q->listening = pthread_create(&q->listener, NULL, listen_main, q) == 0;
        if (!q->listening) api_job_listen_close(q->lst), q->lst = NULL;
    }
    if (q->n == 0) {
        snprintf(err, n, "cannot start worker threads");
        free(q->threads);
        free(q);
        return NULL;
    }
    api->queue_length = jobq_length;
    api->host = q;
    api->job_submitted = (void (*)(void *))jobq_notify;
    return q;
}

void jobq_notify(jobq *q)
{
    if (!q) return;
    pthread_mutex_lock(&q->mu);
    q->pending++;
    pthread_cond_signal(&q->cv);
    pthread_mutex_unlock(&q->mu);
}

int jobq_length(void *p)
{
    jobq *q = p;
    return q ? api_job_count(q->api, "queued") : 0;
}

void jobq_stop(jobq *q)
{
    if (!q) return;
    pthread_mutex_lock(&q->mu);
    atomic_store(&q->stop, 1);
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
    for (int i = 0; i < q->n; i++) pthread_join(q->threads[i], NULL);
    if (q->listening) pthread_join(q->listener, NULL); /* within one wait (200 ms) */
    api_job_listen_close(q->lst);
    q->api->queue_length = NULL;
    q->api->host = NULL;
    free(q->threads);
    pthread_mutex_destroy(&q->mu);
    pthread_cond_destroy(&q->cv);
    free(q);
}
