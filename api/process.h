/* process.h — POST /process (CONTRACT.md "Flight-test recordings"): the
 * request validator the handler calls before it queues a job of kind
 * "process", and the job runner that turns the recordings into a
 * "flight_test" measurement dataset of virtual inflight observers
 * (engine/process.h: seed Chapter 4, Appendix A).
 *
 * Ownership: both borrow their arguments. The runner stores the dataset
 * and marks the job succeeded; any other end it returns to api_job_run
 * (jobs.h), which writes it. */
#ifndef FRAME_API_PROCESS_H
#define FRAME_API_PROCESS_H

#include "api/api.h"
#include "api/jobs.h"

#define PROCESS_MAX_TRACK_POINTS  200000
#define PROCESS_MAX_MIC_SAMPLES   20000000L /* per microphone */
#define PROCESS_MAX_TOTAL_SAMPLES 60000000L /* all microphones */

/* Validates a /process body in full; 0, or the problem's status with res
 * filled (422 naming the field by its JSON path). */
int api_process_validate(const json_t *body, api_response *res);

/* The runner of "process" jobs (api_job_runner): API_JOB_DONE with the
 * dataset stored, or how it ended. A stopped job restarts from the
 * beginning on the next claim (no checkpoint). */
api_job_outcome api_process_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env);

#endif
