/* datasets.h — validation of measurement datasets (CONTRACT.md), shared by
 * POST /datasets and identification. */
#ifndef FRAME_API_DATASETS_H
#define FRAME_API_DATASETS_H

#include "api/validate.h"

#define DATASET_MIN_SAMPLES       16
#define DATASET_MAX_SAMPLES       16384
#define DATASET_MAX_OBSERVERS     512
#define DATASET_MAX_CONDITIONS    256
#define DATASET_MAX_TOTAL_SAMPLES 8000000
#define DATASET_PERIOD_TOL        0.02 /* record length vs one revolution */

typedef struct {
    int conditions, observers;
    long samples;
} dataset_summary;

/* Validates a dataset document in full; fills rotor (free with api_rotor_free
 * whatever the result) and the summary. */
int api_dataset_validate(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_response *res);
/* The same, the refusal into e (no problem document). */
int api_dataset_validate_v(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_invalid *e);
/* The CSV form (see datasets.c) as the JSON document; NULL with a problem. */
json_t *api_dataset_from_csv(const char *text, size_t len, api_response *res);

#endif
