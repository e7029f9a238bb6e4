/* metric.h — the engine's metrics by name, once: the request names
 * ("metric": "bvispl"), the response keys ("bvispl_db") and the member of
 * engine_metrics each stands for. In the order of the responses' metrics
 * objects. */
#ifndef FRAME_API_METRIC_H
#define FRAME_API_METRIC_H

#include <jansson.h>
#include <stddef.h>
#include "engine/engine.h"

typedef enum {
    API_METRIC_OASPL,
    API_METRIC_BVISPL,
    API_METRIC_LFSPL,
    API_METRIC_PEAK_TO_PEAK,
    API_METRIC_DBA,
    API_METRIC_COUNT
} api_metric_id;

typedef struct {
    const char *name; /* request name: "oaspl" */
    const char *key;  /* response key: "oaspl_db" */
    size_t offset;    /* of the double in engine_metrics */
} api_metric_def;

extern const api_metric_def api_metric_table[API_METRIC_COUNT];

/* The names a request may give, as the validation messages list them. */
#define API_METRIC_CHOICES "oaspl, bvispl, lfspl, dba, peak_to_peak"

/* The metric named name (request name), or -1. */
int api_metric_find(const char *name);
double api_metric_value(const engine_metrics *m, int k);
/* {"oaspl_db": ..., ...} (new reference). */
json_t *api_metrics_json(const engine_metrics *m);

#endif
