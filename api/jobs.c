/* jobs.c — dispatch of claimed jobs by kind. The identification and
 * processing runners arrive with issues 4 and 8; until then a job of an
 * unknown kind fails with a clear error instead of waiting forever. */
#include "api/jobs.h"
#include "api/identify.h"
#include "api/process.h"

#include <stdio.h>
#include <string.h>

typedef int (*job_runner)(api_ctx *ctx, db_conn *c, const db_job_row *job, const api_job_env *env);

static const struct {
    const char *kind;
    job_runner run;
} runners[] = {
    {"identify", api_identify_run},
    {"process", api_process_run},
};

int api_job_run(api_ctx *ctx, db_conn *c, const db_job_row *job, const api_job_env *env)
{
    for (size_t i = 0; i < sizeof runners / sizeof runners[0]; i++)
        if (job->kind && strcmp(job->kind, runners[i].kind) == 0 && runners[i].run)
            return runners[i].run(ctx, c, job, env);
    char msg[160];
    snprintf(msg, sizeof msg, "no runner for jobs of kind \"%s\" in this version", job->kind ? job->kind : "");
    db_job_finish(c, job->id, env->owner, "failed", NULL, msg, 0);
    return 0;
}

double api_job_lease_s(const api_ctx *ctx)
{
    return ctx && ctx->job_lease_s > 0 ? ctx->job_lease_s : API_JOB_LEASE_S;
}
