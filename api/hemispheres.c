/* hemispheres.c — measured hemispheres imported from AAM netCDF or NORAH2
 * .hem files (issue 9). */
#include "api/handlers.h"

int api_hemispheres_list(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)ctx;
    (void)req;
    return api_not_implemented(res, "GET /hemispheres", 9);
}

int api_hemispheres_import(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)ctx;
    (void)req;
    return api_not_implemented(res, "POST /hemispheres", 9);
}

int api_hemispheres_get(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)ctx;
    (void)req;
    return api_not_implemented(res, "GET /hemispheres/{id}", 9);
}
