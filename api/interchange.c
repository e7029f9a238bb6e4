/* interchange.c — hemisphere interchange formats (AAM/RNM netCDF, NORAH2
 * .hem): issue 9. Until it lands no interchange format is known, so
 * /hemisphere refuses them with 422 before computing anything. */
#include "api/compute.h"

int api_interchange_known(const char *format)
{
    (void)format;
    return 0;
}

int api_interchange_write(const char *format, const compute_inputs *in, const compute_grid *g, const json_t *body,
                          api_response *res)
{
    (void)in;
    (void)g;
    (void)body;
    return api_problem(res, API_P_VALIDATION, "format", "format %s is not available in this version", format);
}
