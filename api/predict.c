/* predict.c — POST /predict: estimate the dependent parameters at an
 * unmeasured condition and predict (issue 5). */
#include "api/compute.h"
#include "api/handlers.h"

int api_predict(api_ctx *ctx, const api_request *req, api_response *res)
{
    (void)ctx;
    (void)req;
    return api_not_implemented(res, "POST /predict", 5);
}
