/* identify.h — identification of dependent parameters from a dataset
 * (seed Chapter 3): the job's request, defaults, and its runner. */
#ifndef FRAME_API_IDENTIFY_H
#define FRAME_API_IDENTIFY_H

#include "api/jobs.h"

#define IDENTIFY_DEFAULT_ITERATIONS 60

/* The runner of "identify" jobs (api_job_runner, see jobs.h): resumes from
 * the job's checkpoint, writes progress and a checkpoint each generation,
 * stores the model with the job's end (API_JOB_DONE), else says how it
 * ended; api_job_run writes that. */
api_job_outcome api_identify_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env);

#endif
