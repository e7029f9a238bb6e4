/* handlers.h — the handlers of the route table (api/routes.c). Internal. */
#ifndef FRAME_API_HANDLERS_H
#define FRAME_API_HANDLERS_H
#include "api/api.h"
#include "api/validate.h"

#define H(name) int name(api_ctx *ctx, const api_request *req, api_response *res)
H(api_health);
H(api_ready);
H(api_openapi);
H(api_effects);
H(api_timehistory);
H(api_hemisphere);
H(api_predict);
H(api_datasets_list);
H(api_datasets_create);
H(api_datasets_get);
H(api_identify);
H(api_process);
H(api_jobs_list);
H(api_jobs_get);
H(api_jobs_cancel);
H(api_jobs_events);
H(api_jobs_quality);
H(api_models_list);
H(api_models_get);
H(api_models_compare);
H(api_models_diagnose);
H(api_models_history);
H(api_models_combine);
H(api_hemispheres_list);
H(api_hemispheres_import);
H(api_hemispheres_get);
#undef H

/* Stores req's body as a queued job of kind (Idempotency-Key honoured) and
 * answers 202 with the job id and Location. */
int api_job_submit(api_ctx *ctx, db_conn *c, const api_request *req, const char *kind, api_response *res);

/* Answers 501 naming the issue that brings the endpoint. */
int api_not_implemented(api_response *res, const char *what, int issue);
/* Parses a positive integer id; 0 on failure. */
long long api_parse_id(const char *s);
/* Requires the store; fills a 503 problem and returns NULL otherwise. */
db_conn *api_conn(api_ctx *ctx, api_response *res);
/* The same into an api_invalid. */
db_conn *api_conn_v(api_ctx *ctx, api_invalid *e);
/* limit (1..1000, default 50) and offset (>= 0) of a list's query; 0 or a 400 problem. */
int api_paging(const api_request *req, api_response *res, int *limit, int *offset);

#endif
