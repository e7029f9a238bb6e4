/* metric.c — the metric table (metric.h). */
#include "api/metric.h"

#include <string.h>

const api_metric_def api_metric_table[API_METRIC_COUNT] = {
    [API_METRIC_OASPL] = {"oaspl", "oaspl_db", offsetof(engine_metrics, oaspl_db)},
    [API_METRIC_BVISPL] = {"bvispl", "bvispl_db", offsetof(engine_metrics, bvispl_db)},
    [API_METRIC_LFSPL] = {"lfspl", "lfspl_db", offsetof(engine_metrics, lfspl_db)},
    [API_METRIC_PEAK_TO_PEAK] = {"peak_to_peak", "peak_to_peak_pa", offsetof(engine_metrics, peak_to_peak_pa)},
    [API_METRIC_DBA] = {"dba", "dba", offsetof(engine_metrics, dba)},
};

int api_metric_find(const char *name)
{
    for (int k = 0; name && k < API_METRIC_COUNT; k++)
        if (strcmp(name, api_metric_table[k].name) == 0) return k;
    return -1;
}

double api_metric_value(const engine_metrics *m, int k)
{
    double v;
    memcpy(&v, (const char *)m + api_metric_table[k].offset, sizeof v);
    return v;
}

json_t *api_metrics_json(const engine_metrics *m)
{
    json_t *o = json_object();
    for (int k = 0; o && k < API_METRIC_COUNT; k++)
        json_object_set_new(o, api_metric_table[k].key, json_real(api_metric_value(m, k)));
    return o;
}
