/* job_env.c — what a job runner calls while it works (see jobs.h): whether
 * to stop and with which outcome, a failure's message, its progress writes.
 * Kept apart from the dispatcher (jobs.c) so that the runners, which call
 * these, and the dispatcher, which calls the runners, form no cycle. */
#include "api/jobs.h"

#include <stdarg.h>
#include <stdio.h>

double api_job_lease_s(const api_ctx *ctx) { return ctx && ctx->job_lease_s > 0 ? ctx->job_lease_s : API_JOB_LEASE_S; }

int api_job_should_stop(const api_job_env *env)
{
    return (env->stop && atomic_load(env->stop)) || atomic_load(&env->cancel) || atomic_load(&env->lost);
}

api_job_outcome api_job_stop_outcome(const api_job_env *env)
{
    if (atomic_load(&env->lost)) return API_JOB_LOST;
    if (atomic_load(&env->cancel)) return API_JOB_CANCELLED;
    return API_JOB_STOPPED;
}

api_job_outcome api_job_fail(api_job_env *env, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(env->message, sizeof env->message, fmt, ap);
    va_end(ap);
    return API_JOB_FAILED;
}

int api_job_progress(db_conn *c, const db_job_row *job, api_job_env *env, double progress, int64_t iteration,
                     int64_t evaluations, double best_error, const char *progress_json, const void *checkpoint,
                     size_t checkpoint_len)
{
    int rc = db_job_progress(c, job->id, env->owner, progress, iteration, evaluations, best_error, progress_json,
                             checkpoint, checkpoint_len);
    if (rc == DB_OK && !env->monitored) { /* nobody else keeps the lease: do it here */
        int cancel = 0;
        rc = db_job_heartbeat(c, job->id, env->owner, env->lease_s > 0 ? env->lease_s : API_JOB_LEASE_S, &cancel);
        if (cancel) atomic_store(&env->cancel, 1);
    }
    /* any refused write counts as a lost lease, as the runners always did:
     * the job is someone else's (or the store's) now, write nothing more */
    if (rc != DB_OK) atomic_store(&env->lost, 1);
    return rc;
}
