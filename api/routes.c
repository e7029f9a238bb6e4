/* routes.c — every endpoint, once (the way Redis keeps its command table).
 * The server checks method, path, API key and body limit against this table
 * before any handler runs; tests/api/test_routes.c checks it against
 * api/openapi.json both ways. */
#include "api/handlers.h"

#define KiB 1024u
#define MiB (1024u * 1024u)

const api_route api_routes[] = {
    /* method  pattern                    handler               flags                     body      summary */
    {"GET",    "/health",                 api_health,           0,                        0,        "liveness, version, database, workers, queue"},
    {"GET",    "/ready",                  api_ready,            0,                        0,        "readiness: database open and migrated"},
    {"GET",    "/metrics",                api_metrics,          0,                        0,        "Prometheus metrics"},
    {"GET",    "/openapi.json",           api_openapi,          0,                        0,        "this service's OpenAPI 3.1 document"},
    {"GET",    "/effects",                api_effects,          0,                        0,        "catalogue of physical effects"},
    {"POST",   "/timehistory",            api_timehistory,      API_JSON_BODY,            4 * MiB,  "pressure time histories at observers"},
    {"POST",   "/hemisphere",             api_hemisphere,       API_JSON_BODY,            1 * MiB,  "a metric over the source hemisphere"},
    {"POST",   "/predict",                api_predict,          API_JSON_BODY,            1 * MiB,  "estimate parameters and predict at a condition"},
    {"GET",    "/datasets",               api_datasets_list,    0,                        0,        "list measurement datasets"},
    {"POST",   "/datasets",               api_datasets_create,  API_WRITES | API_JSON_BODY, 48 * MiB, "store a measurement dataset"},
    {"GET",    "/datasets/{id}",          api_datasets_get,     0,                        0,        "one dataset"},
    {"POST",   "/identify",               api_identify,         API_WRITES | API_JSON_BODY, 64 * KiB, "start an identification job"},
    {"POST",   "/process",                api_process,          API_WRITES | API_JSON_BODY, 64 * MiB, "start a flight-test processing job"},
    {"GET",    "/jobs",                   api_jobs_list,        0,                        0,        "list jobs"},
    {"GET",    "/jobs/{id}",              api_jobs_get,         0,                        0,        "one job"},
    {"DELETE", "/jobs/{id}",              api_jobs_cancel,      API_WRITES,               0,        "cancel a job"},
    {"GET",    "/jobs/{id}/events",       api_jobs_events,      API_STREAM,               0,        "job progress as Server-Sent Events"},
    {"GET",    "/models",                 api_models_list,      0,                        0,        "list models"},
    {"POST",   "/models/combine",         api_models_combine,   API_WRITES | API_JSON_BODY, 64 * KiB, "combined wind-tunnel and flight-test model (bias factors)"},
    {"GET",    "/models/{id}",            api_models_get,       0,                        0,        "one model"},
    {"GET",    "/models/{id}/compare",    api_models_compare,   0,                        0,        "model against a dataset"},
    {"GET",    "/models/{id}/diagnose",   api_models_diagnose,  0,                        0,        "rank missing physical effects"},
    {"GET",    "/models/{id}/history",    api_models_history,   0,                        0,        "the model's lineage"},
    {"GET",    "/hemispheres",            api_hemispheres_list, 0,                        0,        "list measured hemispheres"},
    {"POST",   "/hemispheres",            api_hemispheres_import, API_WRITES,             32 * MiB, "import a measured hemisphere"},
    {"GET",    "/hemispheres/{id}",       api_hemispheres_get,  0,                        0,        "one measured hemisphere"},
};
const int api_nroutes = (int)(sizeof api_routes / sizeof api_routes[0]);
