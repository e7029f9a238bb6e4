/* footprint.h — POST /footprint (issue 17, CONTRACT.md "Ground noise along a
 * flight path"): validation, the direct answer of small requests, the job
 * runner of large ones (kind "footprint"), and the computation both share.
 *
 * Ownership: everything borrows its arguments; api_footprint_compute puts a
 * new document into *out (the caller's reference). */
#ifndef FRAME_API_FOOTPRINT_H
#define FRAME_API_FOOTPRINT_H

#include "api/api.h"
#include "api/jobs.h"

#define FOOTPRINT_MAX_POINTS     20000  /* trajectory points */
#define FOOTPRINT_MAX_EMISSIONS  20000  /* emission times per trajectory */
#define FOOTPRINT_MAX_RECEIVERS  250000 /* receivers + grid points */
#define FOOTPRINT_DIRECT_MAX     30000L /* receivers x emission times answered at once; more becomes a job */
#define FOOTPRINT_MAX_CONDITIONS 64     /* distinct source conditions per request */

/* The handler of POST /footprint: 200 with the answer, or 202 with a job. */
int api_footprint(api_ctx *ctx, const api_request *req, api_response *res);

/* Validates and computes body in full: 0 and *out the answer, or the problem's status with res filled. */
int api_footprint_compute(api_ctx *ctx, const json_t *body, json_t **out, api_response *res);

/* A campaign (api/campaign.h; "campaign": true with alternatives): one child job per trajectory (the main one,
 * then each alternative), whose result holds that trajectory's values exactly ("campaign_part"). When the last
 * has succeeded, the parent's answer from request_json (the parent's) and the n children's results in order:
 * the document the single job gives (its receivers, grid, contours, alternatives with their deltas; the clocks
 * the children's sums). 0 and *doc (the caller's), or -1 with err. */
int api_footprint_campaign_result(const char *request_json, const char *const *child_results, int n, json_t **doc,
                                  char *err, size_t errn);
/* An answer as a job stores it (malloc'd, NULL when out of memory). */
char *api_footprint_result_text(const json_t *doc);

/* The runner of "footprint" jobs (api_job_runner); a campaign's child computes its trajectory only. */
api_job_outcome api_footprint_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env);

#endif
