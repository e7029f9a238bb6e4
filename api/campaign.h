/* campaign.h — identification campaigns (issue 18): a per_condition
 * identification over many conditions as ONE parent job with one child job
 * per group of conditions, which any worker (any replica) claims.
 *
 * Rule: a request with "campaign": true (or {"group": g}, g conditions per
 * child, default 1) in mode per_condition over more than one condition (more
 * than g) is split; anything else runs as one job, as before. Each child is
 * the parent's request with "campaign_child": {"conditions": [indices]} (no
 * "campaign", no "callback_url": the parent's callback is sent once, by the
 * worker whose child's end ended the parent); it identifies its conditions as any
 * per_condition job would (checkpoints, leases, takeover) and stores its
 * points in its own result, not as a model. When the last child has
 * succeeded, the model (every condition, in the dataset's order) and the
 * parent's end are written in one transaction (db_job_succeed_with_model
 * under DB_CAMPAIGN_OWNER: one writer wins). A failed or cancelled child
 * fails (cancels) the parent with its message and cancels the others;
 * DELETE of the parent cancels the children (db_job_cancel). GET
 * /jobs/{id} of a parent shows the children's counts, states and claimants,
 * and the overall progress (api_campaign_view). Works the same on SQLite
 * (one process) and PostgreSQL (replicas).
 *
 * Footprints (kind "footprint"): "campaign": true with alternatives is one
 * child per trajectory (the main one, then each alternative) with
 * "campaign_child": {"trajectory": k}; each child stores its trajectory's
 * values exactly, and the last child's success writes the parent's answer,
 * the document the single job gives (api_footprint_campaign_result): same
 * receivers, grid, contours, alternatives and their deltas. */
#ifndef FRAME_API_CAMPAIGN_H
#define FRAME_API_CAMPAIGN_H

#include <jansson.h>
#include <stddef.h>

#include "api/api.h"
#include "db/db.h"

#define API_CAMPAIGN_MAX_CHILDREN 10000

/* Validates body's "campaign" member (absent is fine): 0, or the problem in res. */
int api_campaign_check(const json_t *body, api_response *res);
/* The children's requests when body (of a job of kind "identify" or
 * "footprint") asks for a campaign that splits (see the rules above): a
 * malloc'd array of *n malloc'd strings, or NULL (*n = 0) for a single job.
 * *oom set when memory ran out. */
char **api_campaign_children(db_conn *c, const char *kind, const json_t *body, int *n, int *oom);
void api_campaign_children_free(char **kids, int n);
/* After a child ended (any final outcome): ends the parent when it can (all
 * children succeeded: the model; one failed or was cancelled: the parent
 * too, the others cancelled). Safe to call from any replica, any number of
 * times. */
/* Returns 1 when this call ended the parent (its callback is then due, once). */
int api_campaign_settle(api_ctx *ctx, db_conn *c, int64_t parent_id);
/* For a parent job: adds "campaign" (children counts by state, claimants,
 * child ids) to o and sets o's progress, evaluations and iteration from
 * the children; *iteration (may be NULL) gets the aggregated iteration. A
 * running parent whose children all ended is settled on the way. No-op for
 * other jobs. */
void api_campaign_view(api_ctx *ctx, db_conn *c, const db_job_row *j, json_t *o, int64_t *iteration);

#endif
