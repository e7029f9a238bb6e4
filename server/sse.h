/* sse.h — GET /jobs/{id}/events: a job's progress as Server-Sent Events.
 * Event id = iteration, so a client reconnecting with Last-Event-ID resumes
 * after the last iteration it saw; the stream ends with event "end" when the
 * job reaches a final state. */
#ifndef FRAME_SERVER_SSE_H
#define FRAME_SERVER_SSE_H

#include <microhttpd.h>
#include "api/api.h"

struct MHD_Response *sse_job_response(api_ctx *api, long long job_id, const char *last_event_id);

#endif
