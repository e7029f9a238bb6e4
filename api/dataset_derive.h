/* dataset_derive.h — a levels dataset derived from a stored dataset of time
 * histories: POST /datasets {"from_dataset": ID, "as_levels": ["dba", "bands_db", ...],
 * "keep_pressure"?: false, "sigma_db"?, "name"?} (issue 17; dataset_derive.c). */
#ifndef FRAME_API_DATASET_DERIVE_H
#define FRAME_API_DATASET_DERIVE_H

#include "api/api.h"

#include <jansson.h>

/* The derived document (to be validated and stored as any POST /datasets body), or NULL with the problem in res. */
json_t *api_dataset_derive_levels(api_ctx *ctx, const json_t *body, api_response *res);

#endif
