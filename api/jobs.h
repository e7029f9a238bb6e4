/* jobs.h — the life of a claimed job (identify, process), one owner for it.
 *
 * A runner (api_identify_run, api_process_run) does the work and says how it
 * ended; it never finishes, fails or releases the job in the store itself,
 * with one exception: a runner that succeeds stores its result (and its
 * model or dataset) in the same transaction that marks the job succeeded,
 * and returns API_JOB_DONE. Everything else — the heartbeat that keeps the
 * lease and notices a cancel, marking the job failed or cancelled, releasing
 * it at shutdown — is done once, here, for every kind (api_job_run), and the
 * server's queue (server/jobq.c) only claims, calls and delivers callbacks.
 *
 * Cross-thread flags are C11 atomics.
 *
 * Files: api/job_env.c holds what a runner calls (api_job_should_stop,
 * api_job_stop_outcome, api_job_fail, api_job_progress, api_job_lease_s),
 * api/jobs.c the dispatch, the monitor and the outcome, so that the runners
 * and the dispatcher do not depend on each other in a cycle. */
#ifndef FRAME_API_JOBS_H
#define FRAME_API_JOBS_H

#include <stdatomic.h>
#include "api/api.h"

#define API_JOB_LEASE_S         30.0
#define API_JOB_MONITOR_MS      250  /* heartbeat period: a cancel stops a job within a second */
#define API_JOB_MAX_QUEUED      1000 /* default cap of queued jobs (api_ctx.max_queued, --max-queued) */
#define API_JOB_QUEUE_RETRY_S   30   /* Retry-After of a submit refused because the queue is full */
#define API_IDEMPOTENCY_KEY_MAX 255  /* characters of an Idempotency-Key (printable ASCII) */

typedef enum {
    API_JOB_DONE = 0,  /* the runner stored its result; the job is succeeded */
    API_JOB_FAILED,    /* env->message says why: the job is marked failed */
    API_JOB_STOPPED,   /* shutdown (env->stop): the last checkpoint stands, the lease is released */
    API_JOB_CANCELLED, /* a cancel request was seen: the job is marked cancelled */
    API_JOB_LOST       /* the lease went to another worker: nothing is written */
} api_job_outcome;

/* Live figures of a long phase (a refinement on the compute pool, during
 * which the runner's thread writes nothing): the runner fills the fields,
 * then sets on; while on, the monitor writes about twice a second progress
 * p0 + (p1 - p0) * min(0.95, (evaluations - e0) / budget) and the time to
 * go at the rate of the phase so far. Every field is atomic: the monitor
 * reads them on its own thread. */
typedef struct {
    atomic_int on;
    const long *evaluations; /* the runner's counter (updated with __atomic builtins) */
    atomic_long e0;          /* evaluations at the phase's start */
    _Atomic double budget;   /* evaluations the phase may take */
    _Atomic double p0, p1;   /* progress at the phase's start and end */
    _Atomic double t0;       /* api_now_s() at its start */
} api_job_live;

typedef struct {
    const char *owner; /* lease owner, "host:pid:worker" */
    atomic_int *stop;  /* set by the host at shutdown (may be NULL) */
    double lease_s;    /* lease length the worker claimed with */
    /* set by the job's monitor while the runner works (api_job_run) */
    atomic_int cancel; /* DELETE /jobs/{id} was seen */
    atomic_int lost;   /* the lease is someone else's now */
    /* filled by the runner */
    char message[512];  /* API_JOB_FAILED: why, one line */
    int64_t dataset_id; /* a dataset the job concerns, linked also when it fails, or 0 */
    /* set by api_job_run while its monitor heartbeats the lease; a runner
     * called without it (tests) heartbeats in api_job_progress instead */
    int monitored;
    api_job_live live; /* set by the runner during a long phase (see above) */
    /* set by api_job_run: a campaign's parent this child's end ended (its callback is due), or 0 */
    int64_t ended_parent;
} api_job_env;

typedef api_job_outcome (*api_job_runner)(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env);

/* The job lease (ctx->job_lease_s, or API_JOB_LEASE_S). */
double api_job_lease_s(const api_ctx *ctx);

/* Whether the runner should stop now: shutdown, cancel or a lost lease. */
int api_job_should_stop(const api_job_env *env);
/* The outcome a runner returns when api_job_should_stop says so: LOST before
 * CANCELLED before STOPPED. */
api_job_outcome api_job_stop_outcome(const api_job_env *env);
/* API_JOB_FAILED with env->message = the formatted text. */
api_job_outcome api_job_fail(api_job_env *env, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Claims the next runnable job for owner (db_job_claim): 1 and *job filled,
 * 0 when there is none, negative on a store error. */
int api_job_claim(api_ctx *ctx, db_conn *c, const char *owner, db_job_row *job);
/* Runs a claimed job to its end: starts the monitor (a heartbeat every
 * API_JOB_MONITOR_MS on its own connection, into env->cancel and env->lost),
 * calls the runner of the job's kind, stops the monitor and writes the
 * outcome (failed with the message, cancelled, released; nothing for DONE
 * and LOST). Returns the outcome. */
api_job_outcome api_job_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env);
/* Writes an outcome as api_job_run does (for callers that run a runner
 * themselves, e.g. tests). */
void api_job_finish(db_conn *c, const db_job_row *job, const api_job_env *env, api_job_outcome outcome);

/* ---- extensions of the contract ---- */

/* api_job_run with a given runner instead of the one of the job's kind
 * (NULL: the job fails as one of an unknown kind); the tests' entry. */
api_job_outcome api_job_run_with(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env, api_job_runner run);
/* Whether the outcome leaves the job in a final state in the store (done,
 * failed, cancelled): the host then delivers its callback. */
int api_job_outcome_final(api_job_outcome outcome);
/* A runner's progress write (db_job_progress, the checkpoint may be NULL)
 * under the job's lease. A write the store refuses means the lease is gone:
 * env->lost is set and the code returned. Without a monitor (env->monitored
 * 0) it also heartbeats the lease and notes a cancel in env->cancel. */
int api_job_progress(db_conn *c, const db_job_row *job, api_job_env *env, double progress, int64_t iteration,
                     int64_t evaluations, double best_error, const char *progress_json, const void *checkpoint,
                     size_t checkpoint_len);

/* ---- for the host's queue and observers (server/ reaches db/ only through api/) ---- */

/* At start-up: gives up the leases of running jobs whose owner
 * ("host:pid:worker") is a process of this host (host) that no longer
 * exists (killed, crashed), so that they are taken up at once rather than
 * when their lease runs out; their progress is the last they wrote. A pid
 * that is alive (or not ours to signal) is left alone. Returns how many. */
int api_job_reclaim_orphans(api_ctx *ctx, const char *host);
/* Frees what a claimed job row holds (api_job_claim). */
void api_job_row_clear(db_job_row *job);
/* Jobs in a state (NULL: all) in ctx's store, 0 without one. */
int api_job_count(api_ctx *ctx, const char *state);

/* A job as its observers see it (events stream, callback): state,
 * iteration, the GET /jobs/{id} document, its request's callback_url. */
typedef struct {
    char state[16];
    int64_t iteration;
    int final;          /* succeeded, failed or cancelled */
    json_t *json;       /* as GET /jobs/{id} shows it (owned) */
    char *callback_url; /* malloc'd, or NULL when the request named none */
} api_job_view;
/* 0 and *v filled, or -1 when the job (or the store) is not there. */
int api_job_view_get(api_ctx *ctx, int64_t id, api_job_view *v);
void api_job_view_clear(api_job_view *v);

#endif
