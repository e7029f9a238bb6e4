/* jobq.h — the worker pool that runs accepted jobs (identify, process).
 * Jobs live in the store; workers claim them atomically with a lease and a
 * heartbeat, so a crashed server's jobs are taken up again after restart.
 * Ownership: jobq_start borrows api for the pool's lifetime. */
#ifndef FRAME_SERVER_JOBQ_H
#define FRAME_SERVER_JOBQ_H

#include <stddef.h>
#include "api/api.h"

typedef struct jobq jobq;

jobq *jobq_start(api_ctx *api, int workers, char *err, size_t n);
void jobq_notify(jobq *q); /* a job was submitted: wake a worker */
int jobq_length(void *q);  /* queued jobs (api_ctx.queue_length hook) */
void jobq_stop(jobq *q);   /* asks running jobs to checkpoint and stop; joins */

#endif
