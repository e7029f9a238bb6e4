/* hemispheres.h — stored measured hemispheres (api/hemispheres.c) as the
 * other handlers use them. */
#ifndef FRAME_API_HEMISPHERES_H
#define FRAME_API_HEMISPHERES_H

#include "api/handlers.h"
#include "api/formats/interchange.h"

/* Stored hemisphere id resampled on spec's grid (fmt_band_grid_from_sphere);
 * 0, or a problem in res (404 no such hemisphere, 503 out of memory). */
int api_hemisphere_band_grid(api_ctx *ctx, long long id, const fmt_grid_spec *spec, fmt_band_grid *out,
                             api_response *res);

#endif
