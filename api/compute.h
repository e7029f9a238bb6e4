/* compute.h — the engine behind JSON, shared by /timehistory, /hemisphere,
 * /predict and the interchange formats.
 *
 * Ownership: compute_inputs owns its rotor tables, loads, params and
 * effects (compute_inputs_free); compute_grid owns its arrays
 * (compute_grid_free). */
#ifndef FRAME_API_COMPUTE_H
#define FRAME_API_COMPUTE_H

#include "api/validate.h"

typedef struct {
    api_rotor rotor;
    engine_condition cond;
    double *params;             /* [effects_param_count()] */
    unsigned char *effects;     /* [effects_count()] */
    engine_options opt;
    api_loads loads;
    long long model_id, point_id;
    double point_distance;
    json_t *source;             /* extra members merged into responses (estimator, ...), owned */
    unsigned include;           /* COMPUTE_INCLUDE_* of the request's `include` */
} compute_inputs;

enum { COMPUTE_INCLUDE_SECTION_LOADS = 1u, COMPUTE_INCLUDE_TIP_VORTEX = 2u, COMPUTE_INCLUDE_HARMONICS = 4u };

/* Registry defaults for params and effects. */
int compute_inputs_init(compute_inputs *in, api_response *res);
/* rotor (or model_id: its rotor and effects, and the point nearest the
 * condition), condition, params, effects, samples, options, loads. */
int compute_inputs_parse(api_ctx *ctx, const json_t *body, compute_inputs *in, api_response *res);
/* The rotor and effects of a stored model (no parameters). */
int compute_inputs_model(api_ctx *ctx, long long model_id, compute_inputs *in, api_response *res);
/* samples, options, loads, params, effects members of body over in. */
int compute_inputs_overrides(const json_t *body, compute_inputs *in, api_response *res);
void compute_inputs_free(compute_inputs *in);

/* ---- observers (/timehistory) ---- */
/* Evaluates at the observers and fills res with the /timehistory document. */
int compute_observers_respond(const compute_inputs *in, const api_observers *obs, api_response *res);

/* ---- hemisphere grids ---- */
typedef struct {
    double radius_m, az_step_deg, el_step_deg, el_min_deg, el_max_deg;
    int want_harmonics;        /* keep each direction's harmonic amplitudes */
    double bank_rad;           /* directions given in the level flight frame of a rotor rolled by this
                                  angle about the flight axis (x), advancing side down positive; 0 = none */
} compute_grid_spec;

typedef struct {
    int naz, nel, nharm, blades;
    double *az, *el;           /* [naz], [nel] degrees (CONTRACT.md angles) */
    double radius_m, period_s;
    engine_metrics *metrics;   /* [nel * naz], direction (i, j) at i * naz + j */
    double *amp_pa;            /* [nel * naz * nharm]: rotor harmonics 0..nharm-1, Pa amplitude; or NULL */
} compute_grid;

/* radius_m, azimuth_step_deg, elevation_step_deg, elevation_min_deg, elevation_max_deg. */
int compute_grid_parse(const json_t *body, double default_radius_m, compute_grid_spec *g, api_response *res);
int compute_grid_eval(api_ctx *ctx, const compute_inputs *in, const compute_grid_spec *spec, compute_grid *out,
                      api_response *res);
void compute_grid_free(compute_grid *g);
/* metric (oaspl, bvispl, lfspl, dba, peak_to_peak) and format (json, csv, or
 * an interchange format) of body → res. */
int compute_grid_respond(const compute_inputs *in, const compute_grid *g, const json_t *body, api_response *res);
/* Validates body's metric and format (before a long evaluation). */
int compute_check_metric_format(const json_t *body, api_response *res);
/* Whether format needs harmonic amplitudes (the interchange formats). */
int compute_format_needs_harmonics(const char *format);

/* ---- interchange formats (api/interchange.c) ---- */
/* 1 if format is an interchange format this build writes. */
int api_interchange_known(const char *format);
/* Writes the grid in format into res (text or binary body, content type). */
int api_interchange_write(const char *format, const compute_inputs *in, const compute_grid *g,
                          const json_t *body, api_response *res);

/* POST /hemisphere with method "conventional" (api/conventional.c). */
int api_hemisphere_conventional(api_ctx *ctx, const json_t *body, api_response *res);

json_t *compute_condition_json(const engine_condition *c);
json_t *compute_metrics_json(const engine_metrics *m);

#endif
