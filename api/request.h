/* request.h — the typed requests of POST /timehistory, /hemisphere and
 * /predict. Each body is parsed once, at the edge (api/request.c), into one
 * of these structs; the evaluation (api/compute.c, the estimation of
 * api/predict.c) and the response writers take the struct, never the body.
 * A refused request comes back as an api_invalid (field and detail exactly
 * as the problem document shows them); the handler turns it into the
 * problem.
 *
 * Parsing a request may read the store (model_id: the model's rotor and
 * effects; /timehistory and /hemisphere also the identified point nearest
 * the condition), so a refusal may also be 404 or 503.
 *
 * Ownership: every request owns what it holds (its *_free, safe on a
 * zeroed or half-parsed request). */
#ifndef FRAME_API_REQUEST_H
#define FRAME_API_REQUEST_H

#include "api/compute.h"
#include "engine/atmosphere.h"
#include "engine/trim.h"

/* ---- the grid output of /hemisphere and /predict ---- */

/* metric, format, radius_m, azimuth_step_deg, elevation_step_deg,
 * elevation_min_deg, elevation_max_deg (radius default default_radius_m)
 * and, for an interchange format, the file's grid and its "interchange"
 * options (flight: the body's flight member, for its flight path and mass,
 * or NULL). in: the inputs the grid is evaluated with (the weight an
 * interchange file states by default follows from their thrust). */
int api_grid_output_parse(const json_t *body, const json_t *flight, const compute_inputs *in, double default_radius_m,
                          compute_grid_output *out, api_invalid *e);
/* The grid an interchange format evaluates: the format's radius (unless
 * the body gives radius_m) and the whole lower hemisphere 0..90 (or
 * -90..90 with interchange.upper_hemisphere) unless the body gives
 * elevation_min_deg / elevation_max_deg; for after compute_grid_parse_v.
 * No change for json and csv. */
int api_grid_spec_for_format(const char *format, const json_t *body, compute_grid_spec *spec, api_invalid *e);
/* The "interchange" options of body for a file of kind. */
int api_file_options_parse(fmt_kind kind, const json_t *body, const json_t *flight, const compute_inputs *in,
                           double evaluated_radius_m, fmt_options *o, api_invalid *e);

/* ---- POST /timehistory ---- */
typedef struct {
    compute_inputs in;
    api_observers obs;
} api_timehistory_request;

int api_timehistory_parse(api_ctx *ctx, const json_t *body, api_timehistory_request *rq, api_invalid *e);
void api_timehistory_request_free(api_timehistory_request *rq);

/* ---- POST /hemisphere ---- */

enum { API_GOVERNING_MU, API_GOVERNING_MACH_HOVER, API_GOVERNING_CT, API_GOVERNING_LAMBDA, API_GOVERNING_COUNT };
extern const char *const api_governing_names[API_GOVERNING_COUNT];

/* method "conventional": the levels interpolated between stored measured
 * hemispheres (api/conventional.c). */
#define API_CONVENTIONAL_MAX 64
typedef struct {
    int n;                              /* 2..API_CONVENTIONAL_MAX */
    long long id[API_CONVENTIONAL_MAX]; /* 0 where the entry is no integer (refused when read) */
    int parameter;                      /* API_GOVERNING_*, lambda by default */
    int metric;                         /* API_METRIC_OASPL (default) or API_METRIC_DBA */
    engine_condition cond;
    compute_grid_spec grid; /* radius 30.48 m by default */
} api_conventional_request;

typedef struct {
    int conventional; /* method "conventional" */
    api_conventional_request conv;
    compute_inputs in; /* method "physics" (default) */
    compute_grid_output out;
} api_hemisphere_request;

int api_hemisphere_parse(api_ctx *ctx, const json_t *body, api_hemisphere_request *rq, api_invalid *e);
/* POST /hemisphere with method "conventional" (api/conventional.c). */
int api_hemisphere_conventional(api_ctx *ctx, const api_conventional_request *rq, api_response *res);
void api_hemisphere_request_free(api_hemisphere_request *rq);

/* ---- POST /predict ---- */

/* A dimensional flight and the condition it trims to. */
typedef struct {
    double airspeed_m_s, flight_path_deg, mass_kg, rotor_rpm, altitude_m, isa_offset_k, accel_m_s2, bank_deg;
    int indicated; /* the airspeed was given as indicated_airspeed_m_s */
    double indicated_m_s;
    atmosphere_state atm;
    trim_result trim;
} api_flight;

/* A condition given either way. */
typedef struct {
    engine_condition cond;
    int is_flight;
    api_flight flight; /* is_flight */
} api_operating_point;

typedef struct {
    long long model_id;
    int estimator;                 /* estimate_method, or -1: auto (chosen by the number of distinct points) */
    int extrap;                    /* estimate_extrap */
    api_operating_point target;    /* condition | flight */
    int isolate;                   /* API_GOVERNING_*, or -1 */
    api_operating_point reference; /* with isolate */
    double bank_deg;               /* of the flight whose condition is used; 0 for a condition */
    compute_inputs in;             /* the model's rotor and effects, the condition used (the target's, or the
                                  reference's with the isolated parameter), samples, options, effects;
                                  params: the estimation's (api/predict.c) */
    int has_observers;
    api_observers obs;       /* has_observers */
    compute_grid_output out; /* otherwise */
} api_predict_request;

int api_predict_parse(api_ctx *ctx, const json_t *body, api_predict_request *rq, api_invalid *e);
void api_predict_request_free(api_predict_request *rq);

#endif
