/* hemisphere.c — POST /hemisphere: a metric over the source hemisphere, from
 * the model (method "physics", the default: inputs as /timehistory's) or
 * between stored measured hemispheres (method "conventional",
 * api/conventional.c), as JSON, CSV or an interchange file. */
#include "api/request.h"
#include "api/handlers.h"

int api_hemisphere(api_ctx *ctx, const api_request *req, api_response *res)
{
    api_hemisphere_request rq;
    api_invalid e;
    compute_grid g = {0};
    if (api_hemisphere_parse(ctx, req->body, &rq, &e))
        api_invalid_problem(res, &e);
    else if (rq.conventional)
        api_hemisphere_conventional(ctx, &rq.conv, res);
    else if (!compute_grid_eval(ctx, &rq.in, &rq.out.grid, &g, res))
        compute_grid_respond(&rq.in, &g, &rq.out, res);
    compute_grid_free(&g);
    api_hemisphere_request_free(&rq);
    return res->status;
}
