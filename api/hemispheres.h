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

/* POST /datasets {"hemisphere_id", "condition"?, "rotor"?, "name"?, "label"?,
 * "source"?, "description"?}: the levels dataset of stored hemisphere
 * hemisphere_id, one observer per ART cell with a value (bands_db of its
 * one-third-octave levels at the file's radius, null where a band has no
 * value; cells without any value skipped). The condition defaults to the
 * hemisphere's, the rotor to the one it carries (only a complete rotor).
 * NULL with a problem in res (404 no such hemisphere). */
json_t *api_dataset_from_hemisphere(api_ctx *ctx, const json_t *body, api_response *res);

#endif
