/* datasets.h — validation of measurement datasets (CONTRACT.md), shared by
 * POST /datasets and identification. */
#ifndef FRAME_API_DATASETS_H
#define FRAME_API_DATASETS_H

#include "api/validate.h"

#define DATASET_MIN_SAMPLES         16
#define DATASET_MAX_SAMPLES         16384
#define DATASET_MAX_OBSERVERS       512
#define DATASET_MAX_CONDITIONS      256
#define DATASET_MAX_TOTAL_SAMPLES   8000000
#define DATASET_PERIOD_TOL          0.02 /* record length vs one revolution */
/* Observers with levels only cost no time history: a measured sphere has hundreds of cells. */
#define DATASET_MAX_LEVEL_OBSERVERS 8192
#define DATASET_MAX_VORTICES        4096
#define DATASET_MIN_LOAD_SAMPLES    4
#define DATASET_LEVEL_MIN_DB        (-50.0)
#define DATASET_LEVEL_MAX_DB        250.0
#define DATASET_BANDS               31 /* bands_db: /hemisphere's one-third-octave bands (engine/signal/bands.h) */

/* What a dataset holds: observers counts every observer, samples the
 * pressure samples of the time histories, level_observers the observers
 * with levels, section_load_samples the azimuths of every section_loads,
 * vortices the measured vortex centres. */
typedef struct {
    int conditions, observers, level_observers, vortices;
    long samples, section_load_samples;
} dataset_summary;

/* Validates a dataset document in full; fills rotor (free with api_rotor_free
 * whatever the result) and the summary. */
int api_dataset_validate(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_response *res);
/* The same, the refusal into e (no problem document). */
int api_dataset_validate_v(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_invalid *e);
/* The summary of a stored (validated) document, counted without checks. */
void api_dataset_count(const json_t *d, dataset_summary *sum);
/* The summary as the members of a JSON object (the POST answer, GET /datasets). */
void api_dataset_summary_set(json_t *o, const dataset_summary *sum);
/* 0 when condition jc (a stored dataset condition) has an observer with a
 * pressure time history; otherwise 1 with "condition L has levels, section
 * loads and vortices but no pressure time histories; ..." in msg[n]:
 * identification, compare and diagnose use time histories only (issue 14). */
int api_dataset_cond_no_time_history(const json_t *jc, char *msg, size_t n);
/* The CSV form (see datasets.c) as the JSON document; NULL with a problem. */
json_t *api_dataset_from_csv(const char *text, size_t len, api_response *res);

#endif
