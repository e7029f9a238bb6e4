/* jobs.h — running a claimed job (api side; the server's jobq calls it). */
#ifndef FRAME_API_JOBS_H
#define FRAME_API_JOBS_H

#include "api/api.h"

#define API_JOB_LEASE_S 30.0

typedef struct {
    const char *owner;             /* lease owner, "host:pid:worker" */
    volatile int *stop;            /* set by the server at shutdown: checkpoint and return */
    double lease_s;                /* lease length the worker claimed with */
} api_job_env;

/* The job lease (ctx->job_lease_s, or API_JOB_LEASE_S). */
double api_job_lease_s(const api_ctx *ctx);

/* Runs job (claimed by env->owner) to its end or until *env->stop; returns
 * 0 when the job ended (finished in the store), 1 when it stopped early and
 * left its checkpoint for the next claim. */
int api_job_run(api_ctx *ctx, db_conn *c, const db_job_row *job, const api_job_env *env);

#endif
