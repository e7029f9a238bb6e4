/* compute.h — the engine behind JSON, shared by /timehistory, /hemisphere
 * and /predict (api/timehistory.c, api/hemisphere.c, api/predict.c): the
 * inputs of an evaluation, the grid, and the response documents. It needs
 * no handler.
 *
 * Ownership: compute_inputs owns its rotor tables, loads, params and
 * effects (compute_inputs_free); compute_grid owns its arrays
 * (compute_grid_free). */
#ifndef FRAME_API_COMPUTE_H
#define FRAME_API_COMPUTE_H

#include "api/validate.h"
#include "api/formats/interchange.h"

typedef struct {
    api_rotor rotor;
    engine_condition cond;
    double *params;         /* [effects_param_count()] */
    unsigned char *effects; /* [effects_count()] */
    engine_options opt;
    api_loads loads;
    long long model_id, point_id;
    double point_distance;
    json_t *source;   /* extra members merged into responses (estimator, ...), owned */
    unsigned include; /* COMPUTE_INCLUDE_* of the request's `include` */
} compute_inputs;

enum { COMPUTE_INCLUDE_SECTION_LOADS = 1u, COMPUTE_INCLUDE_TIP_VORTEX = 2u, COMPUTE_INCLUDE_HARMONICS = 4u };

/* Registry defaults for params and effects. */
int compute_inputs_init(compute_inputs *in, api_invalid *e);
/* rotor (or model_id: its rotor and effects, and the point nearest the
 * condition), condition, params, effects, samples, options, loads. */
int compute_inputs_parse(api_ctx *ctx, const json_t *body, compute_inputs *in, api_invalid *e);
/* The rotor and effects of a stored model (no parameters). */
int compute_inputs_model(api_ctx *ctx, long long model_id, compute_inputs *in, api_invalid *e);
/* samples, options, loads, params, effects members of body over in. */
int compute_inputs_overrides(const json_t *body, compute_inputs *in, api_invalid *e);
void compute_inputs_free(compute_inputs *in);

/* ---- observers (/timehistory) ---- */
/* Evaluates at the observers and fills res with the /timehistory document. */
int compute_observers_respond(const compute_inputs *in, const api_observers *obs, api_response *res);

/* ---- hemisphere grids ---- */
/* The grid types are the interchange writer's (api/formats/interchange.h). */
typedef fmt_grid_spec compute_grid_spec;
typedef fmt_grid compute_grid;

/* radius_m, azimuth_step_deg, elevation_step_deg, elevation_min_deg, elevation_max_deg. */
int compute_grid_parse_v(const json_t *body, double default_radius_m, compute_grid_spec *g, api_invalid *e);
int compute_grid_parse(const json_t *body, double default_radius_m, compute_grid_spec *g, api_response *res);
int compute_grid_eval(api_ctx *ctx, const compute_inputs *in, const compute_grid_spec *spec, compute_grid *out,
                      api_response *res);
void compute_grid_free(compute_grid *g);

/* What a grid request answers with: metric and format (validated), the
 * grid, and the interchange file's options when format names one. */
typedef enum { COMPUTE_FORMAT_JSON, COMPUTE_FORMAT_CSV, COMPUTE_FORMAT_FILE } compute_format;
typedef struct {
    int metric; /* api_metric_id; bvispl by default */
    compute_format format;
    compute_grid_spec grid;
    fmt_options file;          /* format COMPUTE_FORMAT_FILE */
    const char *radius_source; /* why grid.radius_m is what it is (static text): the answer says it */
} compute_grid_output;

/* The hemisphere (or grid) document of out into res. */
int compute_grid_respond(const compute_inputs *in, const compute_grid *g, const compute_grid_output *out,
                         api_response *res);

/* ---- the budget of one request ----
 * A synchronous request may ask for at most COMPUTE_WORK_BUDGET evaluated
 * observer-samples (observers or grid directions x samples per revolution:
 * about 1 us each on one core, so the budget is some 15 s) and an answer
 * of at most COMPUTE_MEMORY_BUDGET bytes (estimated before anything is
 * allocated: the engine's time histories, jansson's nodes and the text).
 * Larger requests are refused with 422 naming the field to reduce and
 * stating the asked amount and the limit (api/openapi.json states both). */
#define COMPUTE_WORK_BUDGET       16777216L    /* observer-samples */
#define COMPUTE_MEMORY_BUDGET     (512L << 20) /* bytes */
/* Bytes per number of a JSON answer: the double, its jansson node and array
 * slot, its text and the copy of the text the host sends. */
#define COMPUTE_JSON_NUMBER_BYTES 96.0

/* The budget in force (COMPUTE_WORK_BUDGET and COMPUTE_MEMORY_BUDGET unless
 * set): a test may lower it for the whole process (the fuzzer does, to keep
 * each request short); 0 keeps a value. Not for the service. */
void compute_budget_set(long work, long bytes);
long compute_work_budget(void);

/* Directions of a grid (azimuths x elevations), as compute_grid_eval lays them out. */
void compute_grid_size(const compute_grid_spec *g, int *naz, int *nel);
/* The work and memory of time histories at nobs observers with in's
 * samples (and include): 0, or 422 naming field (e.g. "observers"). This
 * is the check /timehistory and /predict's observers use. */
int compute_budget_observers(const compute_inputs *in, long nobs, const char *field, api_invalid *e);
/* The same for the grid g with in's samples (file: an interchange format,
 * which keeps every direction's harmonics): 0, or 422 naming the grid
 * field or samples. The check /hemisphere and /predict's grid use. */
int compute_budget_grid(const compute_inputs *in, const compute_grid_spec *g, int file, api_invalid *e);

/* compute_condition_json is api_condition_json (validate.h); compute_metrics_json api_metrics_json (metric.h). */
json_t *compute_condition_json(const engine_condition *c);
json_t *compute_metrics_json(const engine_metrics *m);

#endif
