/* job_notify.h — news of job changes from the store, for the host's event
 * streams: on PostgreSQL a LISTEN connection (db_listen) hears every
 * replica's progress; on SQLite there is none (one process: its streams
 * poll). Ownership: the listener is the calling thread's until closed. */
#ifndef FRAME_API_JOB_NOTIFY_H
#define FRAME_API_JOB_NOTIFY_H

#include <stdint.h>

#include "api/api.h"

typedef struct api_job_listener api_job_listener;

/* NULL when the store sends no notifications (SQLite) or cannot listen.
 * queued 0: changes of jobs (event streams); 1: jobs newly claimable (workers). */
api_job_listener *api_job_listen(api_ctx *ctx, int queued);
/* Waits up to timeout_ms: how many job ids changed (into ids[max]), 0 on
 * timeout, negative while the store cannot be reached. */
int api_job_listen_wait(api_job_listener *l, int timeout_ms, int64_t *ids, int max);
void api_job_listen_close(api_job_listener *l);

#endif
