/* compare_measure.h — GET /models/{id}/compare on the measurement kinds
 * beyond time histories (issue 14): per condition, the levels at every
 * observer (measured, modelled, difference; whether the observers lie on a
 * plane, and the plane), blade 1's section-load curve with its difference
 * and harmonics, and each measured vortex centre against the model's
 * nearest tip vortex of the right age (engine/ident/measure.h's age window:
 * no older than 2 / mu rad, the convection time across the disc).
 *
 * Called first by api_models_compare (api/diagnose.c): returns 0 with
 * *extra NULL when the dataset carries no such kind (the time-history
 * compare goes on alone); for a dataset with time histories too, 0 with
 * *extra the per-condition measurement block (the caller adds it as
 * "measurements"); for a dataset without any time history, the whole
 * answer into res and its status (200, or the problem). */
#ifndef FRAME_API_COMPARE_MEASURE_H
#define FRAME_API_COMPARE_MEASURE_H

#include "api/api.h"

int api_compare_measure(api_ctx *ctx, const api_request *req, api_response *res, json_t **extra);

#endif
