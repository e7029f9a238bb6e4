/* jobs.c — the life of a claimed job (see jobs.h): the monitor that keeps
 * the lease and notices a cancel, the dispatch by kind, the outcome written
 * once; and the views of a job the host's queue and observers need. */
#include "api/jobs.h"
#include "api/campaign.h"
#include "api/identify.h"
#include "api/process.h"
#include "api/footprint.h"

#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const struct {
    const char *kind;
    api_job_runner run;
} runners[] = {
    {"identify", api_identify_run},
    {"process", api_process_run},
    {"footprint", api_footprint_run},
};

/* ---- the monitor: a heartbeat every API_JOB_MONITOR_MS on its own connection ---- */

typedef struct {
    api_ctx *ctx;
    int64_t id;
    api_job_env *env;
    atomic_int done;
    pthread_mutex_t mu; /* with cv: api_job_run wakes the monitor to stop it at once */
    pthread_cond_t cv;
} job_monitor;

/* The live figures of a long phase (api_job_live), when the runner publishes them. */
static void live_write(db_conn *c, const job_monitor *m)
{
    api_job_live *L = &m->env->live;
    if (!atomic_load(&L->on) || !L->evaluations) return;
    long ev = __atomic_load_n(L->evaluations, __ATOMIC_RELAXED);
    double budget = atomic_load(&L->budget), p0 = atomic_load(&L->p0), p1 = atomic_load(&L->p1);
    double f = budget > 0 ? (double)(ev - atomic_load(&L->e0)) / budget : 0;
    f = f < 0 ? 0 : f > 0.95 ? 0.95 : f;
    double p = p0 + (p1 - p0) * f, dt = api_now_s() - atomic_load(&L->t0);
    double eta = p > p0 && dt > 0 ? (1 - p) * dt / (p - p0) : -1;
    if (atomic_load(&L->on)) db_job_live(c, m->id, m->env->owner, p, ev, eta);
}

static void *monitor_run(void *arg)
{
    job_monitor *m = arg;
    char err[128];
    db_conn *c = db_conn_get(m->ctx->store, err, sizeof err); /* this thread's own */
    for (unsigned tick = 0; !atomic_load(&m->done); tick++) {
        if (c) {
            int cancel = 0;
            int rc = db_job_heartbeat(c, m->id, m->env->owner, api_job_lease_s(m->ctx), &cancel);
            if (rc == DB_ECONFLICT) atomic_store(&m->env->lost, 1);
            if (cancel) atomic_store(&m->env->cancel, 1);
            if (tick % 2 == 1) live_write(c, m);
        }
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += API_JOB_MONITOR_MS * 1000000L;
        ts.tv_sec += ts.tv_nsec / 1000000000L;
        ts.tv_nsec %= 1000000000L;
        pthread_mutex_lock(&m->mu);
        int w = 0; /* 0: woken (perhaps spuriously) before the deadline */
        while (!atomic_load(&m->done) && w == 0) w = pthread_cond_timedwait(&m->cv, &m->mu, &ts);
        pthread_mutex_unlock(&m->mu);
    }
    return NULL;
}

static void monitor_stop(job_monitor *m, pthread_t th)
{
    pthread_mutex_lock(&m->mu);
    atomic_store(&m->done, 1);
    pthread_cond_signal(&m->cv);
    pthread_mutex_unlock(&m->mu);
    pthread_join(th, NULL);
}

/* ---- the outcome ---- */

/* Ends the job linked to env->dataset_id, or without the link when the
 * store refuses it (the dataset is gone: the job must end all the same). */
static void finish_linked(db_conn *c, const db_job_row *job, const api_job_env *env, const char *state,
                          const char *error)
{
    int rc = db_job_finish_ids(c, job->id, env->owner, state, NULL, error, 0, env->dataset_id);
    if (rc == DB_ENOTFOUND && env->dataset_id) db_job_finish_ids(c, job->id, env->owner, state, NULL, error, 0, 0);
}

void api_job_finish(db_conn *c, const db_job_row *job, const api_job_env *env, api_job_outcome outcome)
{
    switch (outcome) {
    case API_JOB_FAILED: finish_linked(c, job, env, "failed", env->message[0] ? env->message : "the job failed"); break;
    case API_JOB_CANCELLED: finish_linked(c, job, env, "cancelled", "cancelled by request"); break;
    case API_JOB_STOPPED: /* the last checkpoint stands; the next claim takes the job up */
        db_job_release(c, job->id, env->owner);
        break;
    case API_JOB_DONE: /* the runner stored its result with the job's end */
    case API_JOB_LOST: /* someone else's job now */ break;
    }
}

int api_job_outcome_final(api_job_outcome outcome)
{
    return outcome == API_JOB_DONE || outcome == API_JOB_FAILED || outcome == API_JOB_CANCELLED;
}

static api_job_outcome unknown_kind(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)ctx;
    (void)c;
    return api_job_fail(env, "no runner for jobs of kind \"%s\" in this version", job->kind ? job->kind : "");
}

api_job_outcome api_job_run_with(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env, api_job_runner run)
{
    atomic_store(&env->cancel, 0);
    atomic_store(&env->lost, 0);
    atomic_store(&env->live.on, 0); /* no live figures until the runner publishes them */
    env->live.evaluations = NULL;
    env->message[0] = 0;
    env->dataset_id = 0;
    if (!(env->lease_s > 0)) env->lease_s = api_job_lease_s(ctx);
    job_monitor m = {.ctx = ctx, .id = job->id, .env = env};
    atomic_init(&m.done, 0);
    pthread_mutex_init(&m.mu, NULL);
    pthread_cond_init(&m.cv, NULL);
    pthread_t th;
    /* without a monitor thread the runner's progress writes heartbeat instead */
    env->monitored = ctx->store && pthread_create(&th, NULL, monitor_run, &m) == 0;
    api_job_outcome o = (run ? run : unknown_kind)(ctx, c, job, env);
    if (env->monitored) monitor_stop(&m, th); /* before the outcome: no heartbeat after a release */
    env->monitored = 0;
    pthread_mutex_destroy(&m.mu);
    pthread_cond_destroy(&m.cv);
    api_job_finish(c, job, env, o);
    /* a campaign's child: the parent ends with its last child (api/campaign.h) */
    env->ended_parent = 0;
    if (job->parent_id && api_job_outcome_final(o) && api_campaign_settle(ctx, c, job->parent_id))
        env->ended_parent = job->parent_id;
    return o;
}

api_job_outcome api_job_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env)
{
    api_job_runner run = NULL;
    for (size_t i = 0; i < sizeof runners / sizeof runners[0] && !run; i++)
        if (job->kind && strcmp(job->kind, runners[i].kind) == 0) run = runners[i].run;
    return api_job_run_with(ctx, c, job, env, run);
}

/* ---- the queue's and the observers' views ---- */

int api_job_claim(api_ctx *ctx, db_conn *c, const char *owner, db_job_row *job)
{
    int64_t id = db_job_claim(c, owner, api_job_lease_s(ctx), job);
    return id > 0 ? 1 : id == 0 ? 0 : (int)id;
}

void api_job_row_clear(db_job_row *job) { db_job_clear(job); }

typedef struct {
    const char *host;
    int n;
    int64_t id[64];
    char owner[64][96];
} orphans;

/* Collects (no writes inside a listing) the running jobs of dead local owners. */
static int orphan_cb(const db_job_row *j, void *ud)
{
    orphans *o = ud;
    const char *w = j->lease_owner;
    size_t hl = strlen(o->host);
    if (!w || strncmp(w, o->host, hl) || w[hl] != ':' || o->n >= 64) return o->n >= 64;
    char *end;
    long pid = strtol(w + hl + 1, &end, 10);
    if (*end != ':' || pid <= 0 || pid == (long)getpid()) return 0;
    if (kill((pid_t)pid, 0) == 0 || errno != ESRCH) return 0; /* alive, or not ours to ask */
    o->id[o->n] = j->id;
    snprintf(o->owner[o->n], sizeof o->owner[0], "%s", w);
    o->n++;
    return 0;
}

int api_job_reclaim_orphans(api_ctx *ctx, const char *host)
{
    char err[128];
    db_conn *c = ctx && ctx->store && host && *host ? db_conn_get(ctx->store, err, sizeof err) : NULL;
    if (!c) return 0;
    orphans o = {.host = host};
    db_job_list(c, "running", 0, 0, orphan_cb, &o);
    int n = 0;
    for (int i = 0; i < o.n; i++) n += db_job_release(c, o.id[i], o.owner[i]) == DB_OK;
    return n;
}

int api_job_count(api_ctx *ctx, const char *state)
{
    char err[128];
    db_conn *c = ctx && ctx->store ? db_conn_get(ctx->store, err, sizeof err) : NULL;
    int n = c ? db_job_count(c, state) : 0;
    return n > 0 ? n : 0;
}

int api_job_view_get(api_ctx *ctx, int64_t id, api_job_view *v)
{
    memset(v, 0, sizeof *v);
    char err[128];
    db_conn *c = ctx && ctx->store ? db_conn_get(ctx->store, err, sizeof err) : NULL;
    db_job_row j = {0};
    if (!c || db_job_get(c, id, &j) != DB_OK) return -1;
    snprintf(v->state, sizeof v->state, "%s", j.state ? j.state : "");
    v->iteration = j.iteration;
    v->final = strcmp(v->state, "queued") && strcmp(v->state, "running");
    v->json = api_job_json(&j);
    api_campaign_view(ctx, c, &j, v->json, &v->iteration); /* a campaign's parent: its children's figures */
    json_t *rq = j.request_json ? json_loads(j.request_json, 0, NULL) : NULL;
    const char *url = json_string_value(json_object_get(rq, "callback_url"));
    v->callback_url = url ? strdup(url) : NULL;
    int oom = !v->json || (url && !v->callback_url);
    json_decref(rq);
    db_job_clear(&j);
    if (oom) {
        api_job_view_clear(v);
        return -1;
    }
    return 0;
}

void api_job_view_clear(api_job_view *v)
{
    json_decref(v->json);
    free(v->callback_url);
    memset(v, 0, sizeof *v);
}
