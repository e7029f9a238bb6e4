/* sse.h — GET /jobs/{id}/events: a job's progress as Server-Sent Events.
 * Event id = iteration, so a client reconnecting with Last-Event-ID resumes
 * after the last iteration it saw; the stream ends with event "end" when the
 * job reaches a final state.
 *
 * No HTTP thread waits for a job: when a stream has nothing to send, its
 * content reader suspends the connection (MHD_suspend_connection) and
 * registers it with the hub; the server's monitor thread calls sse_hub_tick,
 * which resumes each stream one poll interval later, and the reader polls
 * the job again. Any number of open streams thus costs no thread.
 *
 * Ownership: the hub belongs to the HTTP server; a stream's state belongs to
 * its MHD response. */
#ifndef FRAME_SERVER_SSE_H
#define FRAME_SERVER_SSE_H

#include <microhttpd.h>
#include "api/api.h"

#define SSE_POLL_S          0.15 /* a suspended stream looks at its job again after this */
/* On a store that notifies job changes (PostgreSQL LISTEN/NOTIFY: progress
 * made on any replica) a stream is resumed when its job changes, and polls
 * only this often as a fallback. */
#define SSE_POLL_NOTIFIED_S 1.0

typedef struct sse_hub sse_hub;

sse_hub *sse_hub_create(void);
/* Resumes the streams whose poll interval has passed (now: api_now_s()). */
void sse_hub_tick(sse_hub *h, double now);
/* Shutdown: every stream ends (resumed now, no new suspension); afterwards
 * no connection is suspended, as MHD_stop_daemon requires. */
void sse_hub_shutdown(sse_hub *h);
/* Streams open (suspended or not). */
int sse_hub_streams(sse_hub *h);
void sse_hub_free(sse_hub *h);

/* The response streaming job job_id's events on connection con. */
struct MHD_Response *sse_job_response(sse_hub *h, api_ctx *api, struct MHD_Connection *con, long long job_id,
                                      const char *last_event_id);

#endif
