/* validate.h — request objects (rotor, condition, observers, params,
 * effects, options) from JSON to engine structs, validated in one place per
 * object. Every error fills an api_invalid (the offending field by its JSON
 * path and the detail) and returns its nonzero status; the handler turns it
 * into the problem document (api_invalid_problem). The functions without
 * _v do the same into an api_response, for callers that build the problem
 * at once.
 *
 * Ownership: an api_rotor owns the section arrays its engine_rotor points
 * to (api_rotor_free); api_observers owns its arrays (api_observers_free). */
#ifndef FRAME_API_VALIDATE_H
#define FRAME_API_VALIDATE_H

#include "api/api.h"
#include "api/utf8.h"
#include "engine/engine.h"

typedef struct {
    engine_rotor r;
    double *sec; /* storage of the section tables */
    char name[128];
} api_rotor;

typedef struct {
    int n;
    engine_observer *xyz;
    double *azimuth_deg, *elevation_deg, *radius_m;
    char (*label)[64];
} api_observers;

typedef struct {
    engine_loads l;
    double *store;
} api_loads;

/* Why a request is refused: kind (API_P_VALIDATION for a bad field,
 * API_P_UNAVAILABLE out of memory, API_P_NOT_FOUND a missing stored object,
 * ...), its HTTP status (nonzero once set), the field ("" for none) and the
 * detail, exactly as the problem document shows them. */
typedef struct {
    api_problem_kind kind;
    int status;
    char field[160];
    char detail[1024];
} api_invalid;

/* A JSON path ("observers[2].pressure_pa") into out[n], printf-style; a path
 * that does not fit ends in "..." instead of being cut silently. Returns out. */
const char *api_path(char *out, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Fills e; returns e->status. */
int api_invalid_set(api_invalid *e, api_problem_kind kind, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* The problem document of e into res; returns its status. */
int api_invalid_problem(api_response *res, const api_invalid *e);

int api_rotor_parse_v(const json_t *j, const char *path, api_rotor *out, api_invalid *e);
/* A condition; its optional "inputs" object {"effect.input": number} (issue 15, effects_input) fills
 * out->inputs / input_given: an unknown name is refused naming path.inputs.NAME and listing the known
 * inputs, a value outside the input's range with the engine's message under the same field. */
int api_condition_parse_v(const json_t *j, const char *path, engine_condition *out, api_invalid *e);
/* engine_condition_validate on c with api_condition_parse_v's fields: an input out of range names
 * path.inputs.NAME, anything else path with what (a prefix of the engine's message, "" for none). */
int api_condition_check_v(const engine_condition *c, const char *path, const char *what, api_invalid *e);
/* Only the inputs object at path (path = "condition.inputs"), into c (not zeroed first); j NULL: none. */
int api_inputs_parse_v(const json_t *j, const char *path, engine_condition *c, api_invalid *e);
/* The inputs c gives, {"effect.input": value} ({} for none); NULL out of memory. */
json_t *api_inputs_json(const engine_condition *c);
/* 1 when c gives any input. */
int api_inputs_given(const engine_condition *c);
int api_observers_parse_v(const json_t *j, const char *path, api_observers *out, api_invalid *e);
int api_observer_position_v(const json_t *o, const char *f, engine_observer *xyz, double *azimuth_deg,
                            double *elevation_deg, double *radius_m, api_invalid *e);
/* A request's params: known names, finite, within the bounds GET /effects publishes. */
int api_params_parse_v(const json_t *j, const char *path, double *params, api_invalid *e);
/* Params the service stored itself (a model's points): known and finite, not
 * bounded — the loading harmonics are solved by least squares and may leave
 * the swarm's bounds, and a stored model must stay usable. */
int api_params_parse_stored_v(const json_t *j, const char *path, double *params, api_invalid *e);
int api_effects_parse_v(const json_t *j, const char *path, unsigned char *effects, api_invalid *e);
int api_loads_parse_v(const json_t *j, const char *path, api_loads *out, api_invalid *e);
int api_number_v(const json_t *obj, const char *key, const char *path, int required, double def, double lo, double hi,
                 double *out, api_invalid *e);
int api_integer_v(const json_t *obj, const char *key, const char *path, int required, long def, long lo, long hi,
                  long *out, api_invalid *e);
int api_only_keys_v(const json_t *obj, const char *path, const char *const *known, api_invalid *e);

/* 0, or a 422 naming field when s (may be NULL) is no valid UTF-8 text. */
int api_text_v(const char *s, const char *field, api_invalid *e);

int api_rotor_parse(const json_t *j, const char *path, api_rotor *out, api_response *res);
void api_rotor_free(api_rotor *r);
int api_condition_parse(const json_t *j, const char *path, engine_condition *out, api_response *res);
void api_observers_free(api_observers *o);
/* One observer's position (either form), without checking other members. */
int api_observer_position(const json_t *o, const char *f, engine_observer *xyz, double *azimuth_deg,
                          double *elevation_deg, double *radius_m, api_response *res);
/* params: starts from the registry defaults; effects likewise. */
int api_params_parse(const json_t *j, const char *path, double *params, api_response *res);
int api_effects_parse(const json_t *j, const char *path, unsigned char *effects, api_response *res);
void api_loads_free(api_loads *l);
/* A number field: required or default, finite, in [lo, hi]. */
int api_number(const json_t *obj, const char *key, const char *path, int required, double def, double lo, double hi,
               double *out, api_response *res);
int api_integer(const json_t *obj, const char *key, const char *path, int required, long def, long lo, long hi,
                long *out, api_response *res);
/* Refuses members of obj not in the NULL-terminated list known. */
int api_only_keys(const json_t *obj, const char *path, const char *const *known, api_response *res);

json_t *api_params_json(const double *params);
json_t *api_condition_json(const engine_condition *c);
json_t *api_effects_json(const unsigned char *effects);

#endif
