/* timehistory.c — POST /timehistory: pressure time histories at observers.
 * Inputs come either explicitly (rotor, condition, params, effects) or from a
 * stored model (model_id: its rotor and effects, and the identified point
 * nearest the condition, in its governing parameters and its known inputs:
 * api_point_nearest, points.h). */
#include "api/request.h"
#include "api/handlers.h"

int api_timehistory(api_ctx *ctx, const api_request *req, api_response *res)
{
    api_timehistory_request rq;
    api_invalid e;
    if (api_timehistory_parse(ctx, req->body, &rq, &e))
        api_invalid_problem(res, &e);
    else
        compute_observers_respond(&rq.in, &rq.obs, res);
    api_timehistory_request_free(&rq);
    return res->status;
}
