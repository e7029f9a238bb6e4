/* identify.h — identification of dependent parameters from a dataset
 * (seed Chapter 3): the job's request, defaults, and its runner. */
#ifndef FRAME_API_IDENTIFY_H
#define FRAME_API_IDENTIFY_H

#include "api/jobs.h"

#define IDENTIFY_DEFAULT_ITERATIONS 60

int api_identify_run(api_ctx *ctx, db_conn *c, const db_job_row *job, const api_job_env *env);

#endif
