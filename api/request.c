/* request.c — the bodies of /timehistory, /hemisphere and /predict into
 * their typed requests (request.h), validated in the order the handlers
 * always did, with the same fields and messages. */
#include "api/request.h"
#include "api/handlers.h"
#include "api/metric.h"
#include "engine/estim/estimate.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const api_governing_names[API_GOVERNING_COUNT] = {"mu", "mach_hover", "ct", "lambda"};

/* ---- the grid output ---- */

static int opt_bool(const json_t *o, const char *key, int def, int *out, api_invalid *e)
{
    json_t *v = json_object_get(o, key);
    *out = def;
    if (!v) return 0;
    if (!json_is_boolean(v))
        return api_invalid_set(e, API_P_VALIDATION, key, "interchange.%s must be true or false", key);
    *out = json_is_true(v);
    return 0;
}

/* The weight the thrust carries in level, unaccelerated flight. */
static double ideal_weight_kg(const compute_inputs *in)
{
    double omega_r = in->cond.mach_hover * in->cond.sound_speed_m_s, r = in->rotor.r.radius_m;
    return in->cond.ct * in->cond.density_kg_m3 * M_PI * r * r * omega_r * omega_r / UNITS_G0;
}

int api_file_options_parse(fmt_kind kind, const json_t *body, const json_t *flight, const compute_inputs *in,
                           double evaluated_radius_m, fmt_options *o, api_invalid *e)
{
    static const char *const known[] = {"radius_m",     "absorption",      "temperature_k", "relative_humidity_pct",
                                        "pressure_pa",  "flight_path_deg", "weight_kg",     "upper_hemisphere",
                                        "phi_step_deg", "theta_step_deg",  "title",         NULL};
    json_t *x = json_object_get(body, "interchange");
    memset(o, 0, sizeof *o);
    o->kind = kind;
    if (x && !json_is_object(x))
        return api_invalid_set(e, API_P_VALIDATION, "interchange", "interchange must be an object");
    if (x && api_only_keys_v(x, "interchange", known, e)) return e->status;
    double rdef = fmt_default_radius(kind, evaluated_radius_m);
    double fpa_def = 0, w_def = 0;
    o->fpa_known = json_is_number(json_object_get(flight, "flight_path_deg")) ||
                   json_is_number(json_object_get(x, "flight_path_deg"));
    if (json_is_number(json_object_get(flight, "flight_path_deg")))
        fpa_def = json_number_value(json_object_get(flight, "flight_path_deg"));
    o->weight_source = "thrust: C_T rho pi R^2 (Omega R)^2 / g (level, unaccelerated flight)";
    w_def = ideal_weight_kg(in);
    if (json_is_number(json_object_get(flight, "mass_kg"))) {
        w_def = json_number_value(json_object_get(flight, "mass_kg"));
        o->weight_source = "flight.mass_kg";
    }
    if (json_object_get(x, "weight_kg")) o->weight_source = "interchange.weight_kg";
    /* each format's own default radius, kept, and said in the file (issue 19) */
    o->radius_source = json_object_get(x, "radius_m") ? "interchange.radius_m"
                       : kind == FMT_AAM ? "the AAM sphere's standard radius 30.48 m (100 ft): interchange.radius_m "
                                           "not given"
                       : kind == FMT_HEM ? "NORAH2's POLDIST 60 m: interchange.radius_m not given"
                                         : "bands-csv keeps the evaluated radius: interchange.radius_m not given";
    if (api_number_v(x, "radius_m", "interchange", 0, rdef, 0.1, 1e5, &o->radius_m, e) ||
        opt_bool(x, "absorption", kind != FMT_BANDS_CSV, &o->absorption, e) ||
        api_number_v(x, "temperature_k", "interchange", 0, FMT_T_K, 200, 350, &o->t_k, e) ||
        api_number_v(x, "relative_humidity_pct", "interchange", 0, FMT_RH_PCT, 0, 100, &o->rh_pct, e) ||
        api_number_v(x, "pressure_pa", "interchange", 0, FMT_P_PA, 3e4, 1.1e5, &o->p_pa, e) ||
        api_number_v(x, "flight_path_deg", "interchange", 0, fpa_def, -90, 90, &o->flight_path_deg, e) ||
        api_number_v(x, "weight_kg", "interchange", 0, w_def, 0, 1e6, &o->weight_kg, e) ||
        opt_bool(x, "upper_hemisphere", 0, &o->upper, e) ||
        api_number_v(x, "phi_step_deg", "interchange", 0, 10, 1, 90, &o->phi_step, e) ||
        api_number_v(x, "theta_step_deg", "interchange", 0, 5, 1, 90, &o->theta_step, e))
        return e->status;
    if (kind == FMT_HEM && !o->absorption)
        return api_invalid_set(e, API_P_VALIDATION, "interchange.absorption",
                               "norah2-hem levels include the absorption to POLDIST (FREEFIELD 2); "
                               "it cannot be left out");
    if (kind == FMT_HEM && o->upper)
        return api_invalid_set(e, API_P_VALIDATION, "interchange.upper_hemisphere",
                               "norah2-hem holds the lower hemisphere only (PHIOBSAC -90..90)");
    if (fmod(90.0, o->phi_step) > 1e-9 || fmod(180.0, o->theta_step) > 1e-9)
        return api_invalid_set(e, API_P_VALIDATION, "interchange.phi_step_deg",
                               "phi_step_deg must divide 90 and theta_step_deg 180");
    json_t *t = json_object_get(x, "title");
    if (t && !json_is_string(t))
        return api_invalid_set(e, API_P_VALIDATION, "interchange.title", "title must be a string");
    snprintf(o->title, sizeof o->title, "%s", t ? json_string_value(t) : "FRAME model hemisphere");
    return 0;
}

int api_grid_spec_for_format(const char *format, const json_t *body, compute_grid_spec *spec, api_invalid *e)
{
    fmt_kind kind = fmt_find(format);
    if (kind == FMT_NONE) return 0;
    json_t *x = json_object_get(body, "interchange");
    int upper = json_is_true(json_object_get(x, "upper_hemisphere"));
    if (!json_object_get(body, "radius_m")) {
        double r = fmt_default_radius(kind, spec->radius_m);
        if (json_is_number(json_object_get(x, "radius_m"))) r = json_number_value(json_object_get(x, "radius_m"));
        spec->radius_m = r;
    }
    if (!json_object_get(body, "elevation_min_deg")) spec->el_min_deg = upper ? -90 : 0;
    if (!json_object_get(body, "elevation_max_deg")) spec->el_max_deg = 90;
    if (spec->el_max_deg < spec->el_min_deg)
        return api_invalid_set(e, API_P_VALIDATION, "elevation_min_deg",
                               "elevation_min_deg must not exceed elevation_max_deg");
    spec->want_harmonics = 1;
    return 0;
}

int api_grid_output_parse(const json_t *b, const json_t *flight, const compute_inputs *in, double default_radius_m,
                          compute_grid_output *out, api_invalid *e)
{
    memset(out, 0, sizeof *out);
    json_t *m = json_object_get(b, "metric"), *f = json_object_get(b, "format");
    const char *format = json_string_value(f);
    out->metric = m ? api_metric_find(json_string_value(m)) : API_METRIC_BVISPL;
    if (out->metric < 0)
        return api_invalid_set(e, API_P_VALIDATION, "metric", "metric must be one of " API_METRIC_CHOICES);
    fmt_kind kind = fmt_find(format);
    if (f && (!format || (strcmp(format, "json") && strcmp(format, "csv") && kind == FMT_NONE)))
        return api_invalid_set(e, API_P_VALIDATION, "format",
                               "format must be json, csv, aam-netcdf, norah2-hem or bands-csv");
    out->format = kind != FMT_NONE                   ? COMPUTE_FORMAT_FILE
                  : format && !strcmp(format, "csv") ? COMPUTE_FORMAT_CSV
                                                     : COMPUTE_FORMAT_JSON;
    if (compute_grid_parse_v(b, default_radius_m, &out->grid, e)) return e->status;
    int given = json_object_get(b, "radius_m") != NULL;
    out->radius_source = given ? "radius_m of the request" : "the default, 10 rotor radii: radius_m not given";
    if (kind == FMT_NONE) return 0;
    if (!given)
        out->radius_source = json_is_number(json_object_get(json_object_get(b, "interchange"), "radius_m"))
                                 ? "interchange.radius_m: radius_m not given"
                             : kind == FMT_AAM ? "the AAM sphere's standard radius 30.48 m (100 ft): radius_m not given"
                             : kind == FMT_HEM ? "NORAH2's POLDIST 60 m: radius_m not given"
                                               : "the default, 10 rotor radii: radius_m not given";
    out->grid.want_harmonics = 1;
    if (api_grid_spec_for_format(format, b, &out->grid, e)) return e->status;
    return api_file_options_parse(kind, b, flight, in, out->grid.radius_m, &out->file, e);
}

/* ---- POST /timehistory ---- */

/* The members compute_inputs_parse reads (flight: refused with a pointer to /predict). */
#define COMPUTE_INPUT_KEYS                                                                                     \
    "rotor", "model_id", "condition", "flight", "params", "effects", "samples", "options", "loads", "include", \
        "pareto_t"
static const char *const timehistory_keys[] = {COMPUTE_INPUT_KEYS, "observers", NULL};

int api_timehistory_parse(api_ctx *ctx, const json_t *body, api_timehistory_request *rq, api_invalid *e)
{
    memset(rq, 0, sizeof *rq);
    if (api_only_keys_v(body, "", timehistory_keys, e) || compute_inputs_parse(ctx, body, &rq->in, e) ||
        api_observers_parse_v(json_object_get(body, "observers"), "observers", &rq->obs, e))
        return e->status;
    return compute_budget_observers(&rq->in, rq->obs.n, "observers", e);
}

void api_timehistory_request_free(api_timehistory_request *rq)
{
    compute_inputs_free(&rq->in);
    api_observers_free(&rq->obs);
}

/* ---- POST /hemisphere ---- */

static int conventional_parse(const json_t *b, api_conventional_request *rq, api_invalid *e)
{
    json_t *ids = json_object_get(b, "hemispheres");
    if (!json_is_array(ids) || json_array_size(ids) < 2 || json_array_size(ids) > API_CONVENTIONAL_MAX)
        return api_invalid_set(e, API_P_VALIDATION, "hemispheres",
                               "method conventional needs hemispheres: the ids of 2..%d stored measured hemispheres",
                               API_CONVENTIONAL_MAX);
    rq->n = (int)json_array_size(ids);
    for (int k = 0; k < rq->n; k++) {
        json_t *v = json_array_get(ids, (size_t)k);
        rq->id[k] = json_is_integer(v) ? json_integer_value(v) : 0;
    }
    const char *param = json_string_value(json_object_get(b, "parameter"));
    rq->parameter = param ? -1 : API_GOVERNING_LAMBDA;
    for (int k = 0; param && k < API_GOVERNING_COUNT; k++)
        if (!strcmp(param, api_governing_names[k])) rq->parameter = k;
    if (rq->parameter < 0)
        return api_invalid_set(e, API_P_VALIDATION, "parameter", "parameter must be one of lambda, mu, ct, mach_hover");
    const char *metric = json_string_value(json_object_get(b, "metric"));
    rq->metric = !metric || !strcmp(metric, "oaspl") ? API_METRIC_OASPL : !strcmp(metric, "dba") ? API_METRIC_DBA : -1;
    if (rq->metric < 0)
        return api_invalid_set(e, API_P_VALIDATION, "metric",
                               "measured hemispheres hold 1/3-octave bands: method conventional gives oaspl or dba "
                               "(bvispl and lfspl need the model's harmonics)");
    if (api_condition_parse_v(json_object_get(b, "condition"), "condition", &rq->cond, e)) return e->status;
    return compute_grid_parse_v(b, FMT_AAM_RADIUS_M, &rq->grid, e);
}

#define GRID_KEYS "radius_m", "azimuth_step_deg", "elevation_step_deg", "elevation_min_deg", "elevation_max_deg"
static const char *const hemisphere_keys[] = {COMPUTE_INPUT_KEYS, GRID_KEYS,     "method", "metric",
                                              "format",           "interchange", NULL};
static const char *const conventional_keys[] = {"method",    "hemispheres", "parameter", "metric",
                                                "condition", GRID_KEYS,     NULL};

int api_hemisphere_parse(api_ctx *ctx, const json_t *b, api_hemisphere_request *rq, api_invalid *e)
{
    memset(rq, 0, sizeof *rq);
    const char *method = json_string_value(json_object_get(b, "method"));
    if (json_object_get(b, "method") && (!method || (strcmp(method, "physics") && strcmp(method, "conventional"))))
        return api_invalid_set(e, API_P_VALIDATION, "method",
                               "method must be \"physics\" (the model) or \"conventional\"");
    if (method && !strcmp(method, "conventional")) {
        rq->conventional = 1;
        if (api_only_keys_v(b, "", conventional_keys, e)) return e->status;
        return conventional_parse(b, &rq->conv, e);
    }
    if (api_only_keys_v(b, "", hemisphere_keys, e) || compute_inputs_parse(ctx, b, &rq->in, e)) return e->status;
    if (!json_object_get(b, "samples")) rq->in.opt.samples = 512;
    if (api_grid_output_parse(b, json_object_get(b, "flight"), &rq->in, 10 * rq->in.rotor.r.radius_m, &rq->out, e))
        return e->status;
    return compute_budget_grid(&rq->in, &rq->out.grid, rq->out.grid.want_harmonics, e);
}

void api_hemisphere_request_free(api_hemisphere_request *rq) { compute_inputs_free(&rq->in); }

/* ---- POST /predict: flight -> condition ---- */

static double rotor_solidity(const engine_rotor *r)
{
    double chord = r->chord_m;
    if (r->nsections > 0) { /* span-weighted mean chord */
        double s = 0, w = 0;
        for (int i = 0; i < r->nsections; i++) s += r->sec_chord_m[i] * r->sec_dr_m[i], w += r->sec_dr_m[i];
        chord = w > 0 ? s / w : 0;
    }
    return r->blades * chord / (M_PI * r->radius_m);
}

static int flight_parse(const json_t *j, const char *path, const engine_rotor *rotor, api_flight *f,
                        engine_condition *c, api_invalid *e)
{
    static const char *const known[] = {"airspeed_m_s",
                                        "indicated_airspeed_m_s",
                                        "flight_path_deg",
                                        "mass_kg",
                                        "rotor_rpm",
                                        "altitude_m",
                                        "isa_offset_k",
                                        "accel_m_s2",
                                        "bank_deg",
                                        "inputs",
                                        NULL};
    memset(f, 0, sizeof *f);
    if (!json_is_object(j)) return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object", path);
    if (api_only_keys_v(j, path, known, e)) return e->status;
    int has_tas = json_object_get(j, "airspeed_m_s") != NULL;
    int has_ias = json_object_get(j, "indicated_airspeed_m_s") != NULL;
    char f_as[96];
    snprintf(f_as, sizeof f_as, "%s.airspeed_m_s", path);
    if (has_tas == has_ias)
        return api_invalid_set(e, API_P_VALIDATION, f_as,
                               "%s.flight needs exactly one of airspeed_m_s (true) and indicated_airspeed_m_s", path);
    if ((has_tas && api_number_v(j, "airspeed_m_s", path, 1, 0, 0, 150, &f->airspeed_m_s, e)) ||
        (has_ias && api_number_v(j, "indicated_airspeed_m_s", path, 1, 0, 0, 150, &f->indicated_m_s, e)) ||
        api_number_v(j, "flight_path_deg", path, 0, 0, -60, 60, &f->flight_path_deg, e) ||
        api_number_v(j, "mass_kg", path, 1, 0, 1e-3, 2e5, &f->mass_kg, e) ||
        api_number_v(j, "rotor_rpm", path, 1, 0, 1, 1e5, &f->rotor_rpm, e) ||
        api_number_v(j, "altitude_m", path, 0, 0, ATMOSPHERE_BOTTOM_M, ATMOSPHERE_TOP_M, &f->altitude_m, e) ||
        api_number_v(j, "isa_offset_k", path, 0, 0, -80, 80, &f->isa_offset_k, e) ||
        api_number_v(j, "accel_m_s2", path, 0, 0, -20, 20, &f->accel_m_s2, e) ||
        api_number_v(j, "bank_deg", path, 0, 0, -75, 75, &f->bank_deg, e))
        return e->status;
    f->indicated = has_ias;
    char err[256] = "", fld[96];
    snprintf(fld, sizeof fld, "%s.altitude_m", path);
    if (atmosphere_isa(f->altitude_m, f->isa_offset_k, &f->atm, err, sizeof err))
        return api_invalid_set(e, API_P_VALIDATION, fld, "%s", err);
    if (has_ias) f->airspeed_m_s = f->indicated_m_s * sqrt(1.225 / f->atm.density_kg_m3); /* EAS -> TAS */
    trim_flight tf = {f->airspeed_m_s,
                      f->flight_path_deg * M_PI / 180,
                      f->mass_kg,
                      f->rotor_rpm,
                      f->atm.density_kg_m3,
                      f->atm.sound_speed_m_s,
                      rotor->radius_m,
                      rotor->flat_plate_area_m2,
                      rotor_solidity(rotor),
                      rotor->cd0,
                      f->accel_m_s2,
                      f->bank_deg * M_PI / 180};
    if (trim_from_flight(&tf, &f->trim, err, sizeof err))
        return api_invalid_set(e, API_P_VALIDATION, path, "%s: no trim: %s", path, err);
    memset(c, 0, sizeof *c);
    /* the known inputs (issue 15) travel with a flight state as with a condition: same parser, same 422s */
    char fin[96];
    snprintf(fin, sizeof fin, "%s.inputs", path);
    if (api_inputs_parse_v(json_object_get(j, "inputs"), fin, c, e)) return e->status;
    c->mu = f->trim.mu, c->mach_hover = f->trim.mach_hover, c->ct = f->trim.ct, c->lambda = f->trim.lambda;
    c->density_kg_m3 = f->atm.density_kg_m3, c->sound_speed_m_s = f->atm.sound_speed_m_s;
    c->has_alpha_tpp = 1;
    c->alpha_tpp_deg = f->trim.alpha_tpp * 180 / M_PI;
    char what[128];
    snprintf(what, sizeof what, "%s gives a condition out of range: ", path);
    return api_condition_check_v(c, path, what, e);
}

/* condition or flight member of obj (prefix "" at the top, "reference" inside). */
static int operating_point_parse(const json_t *obj, const char *prefix, const engine_rotor *rotor,
                                 api_operating_point *op, api_invalid *e)
{
    json_t *jc = json_object_get(obj, "condition"), *jf = json_object_get(obj, "flight");
    char pc[64], pf[64];
    snprintf(pc, sizeof pc, "%s%scondition", prefix, *prefix ? "." : "");
    snprintf(pf, sizeof pf, "%s%sflight", prefix, *prefix ? "." : "");
    if ((jc != NULL) == (jf != NULL))
        return api_invalid_set(e, API_P_VALIDATION, jc ? pf : pc, "give exactly one of %s and %s", pc, pf);
    op->is_flight = jf != NULL;
    if (jc) return api_condition_parse_v(jc, pc, &op->cond, e);
    return flight_parse(jf, pf, rotor, &op->flight, &op->cond, e);
}

/* ---- POST /predict ---- */

static const char *const grid_keys[] = {
    "radius_m", "azimuth_step_deg", "elevation_step_deg", "elevation_min_deg", "elevation_max_deg", "metric", "format",
    NULL};

static int has_grid_keys(const json_t *b)
{
    for (int i = 0; grid_keys[i]; i++)
        if (json_object_get(b, grid_keys[i])) return 1;
    return 0;
}

/* isolate and reference: the condition used is the reference's with the
 * isolated governing parameter the target's (alpha_TPP from eq. 2.19). */
static int isolate_parse(const json_t *b, api_predict_request *rq, api_invalid *e)
{
    json_t *iso = json_object_get(b, "isolate"), *rj = json_object_get(b, "reference");
    const char *name = json_string_value(iso);
    for (int k = 0; name && k < API_GOVERNING_COUNT; k++)
        if (strcmp(name, api_governing_names[k]) == 0) rq->isolate = k;
    if (rq->isolate < 0)
        return api_invalid_set(e, API_P_VALIDATION, "isolate",
                               "isolate must be one of mu, mach_hover, ct, lambda (and comes with a reference)");
    if (!json_is_object(rj))
        return api_invalid_set(e, API_P_VALIDATION, "reference", "isolate needs a reference {flight | condition}");
    static const char *const rknown[] = {"condition", "flight", NULL};
    if (api_only_keys_v(rj, "reference", rknown, e) ||
        operating_point_parse(rj, "reference", &rq->in.rotor.r, &rq->reference, e))
        return e->status;
    engine_condition c = rq->reference.cond;
    double *gv[API_GOVERNING_COUNT] = {&c.mu, &c.mach_hover, &c.ct, &c.lambda};
    const engine_condition *t = &rq->target.cond;
    const double tv[API_GOVERNING_COUNT] = {t->mu, t->mach_hover, t->ct, t->lambda};
    *gv[rq->isolate] = tv[rq->isolate];
    c.has_alpha_tpp = 0; /* eq. 2.19 from the mixed governing parameters */
    char err[256];
    if (engine_condition_validate(&c, err, sizeof err))
        return api_invalid_set(e, API_P_VALIDATION, "isolate", "the isolated condition is invalid: %s", err);
    rq->in.cond = c;
    rq->bank_deg = rq->reference.is_flight ? rq->reference.flight.bank_deg : 0;
    return 0;
}

int api_predict_parse(api_ctx *ctx, const json_t *b, api_predict_request *rq, api_invalid *e)
{
    static const char *const known[] = {"model_id",
                                        "condition",
                                        "flight",
                                        "observers",
                                        "radius_m",
                                        "azimuth_step_deg",
                                        "elevation_step_deg",
                                        "elevation_min_deg",
                                        "elevation_max_deg",
                                        "metric",
                                        "format",
                                        "estimator",
                                        "samples",
                                        "effects",
                                        "options",
                                        "isolate",
                                        "reference",
                                        "params",
                                        "extrapolation",
                                        NULL};
    memset(rq, 0, sizeof *rq);
    rq->isolate = -1;
    rq->estimator = -1;
    if (!json_is_object(b)) return api_invalid_set(e, API_P_VALIDATION, NULL, "the request body must be a JSON object");
    if (api_only_keys_v(b, "", known, e)) return e->status;
    json_t *mid = json_object_get(b, "model_id");
    if (!json_is_integer(mid) || json_integer_value(mid) <= 0)
        return api_invalid_set(e, API_P_VALIDATION, "model_id", "model_id (a positive integer) is required");
    rq->model_id = json_integer_value(mid);
    json_t *est = json_object_get(b, "estimator");
    const char *estimator = json_string_value(est);
    if (est && (!estimator || (strcmp(estimator, "auto") && estimate_method_find(estimator) < 0)))
        return api_invalid_set(e, API_P_VALIDATION, "estimator",
                               "estimator must be one of auto, nearest, linear, rbf, neural");
    if (estimator && strcmp(estimator, "auto")) rq->estimator = estimate_method_find(estimator);
    json_t *xj = json_object_get(b, "extrapolation");
    rq->extrap = xj ? estimate_extrap_find(json_string_value(xj)) : ESTIMATE_EXTRAP_AUTO;
    if (rq->extrap < 0)
        return api_invalid_set(e, API_P_VALIDATION, "extrapolation", "extrapolation must be one of auto, trend, hold");
    json_t *obs = json_object_get(b, "observers");
    if (obs && has_grid_keys(b))
        return api_invalid_set(e, API_P_VALIDATION, "observers", "give observers or a hemisphere grid, not both");
    if (compute_inputs_init(&rq->in, e) || compute_inputs_model(ctx, rq->model_id, &rq->in, e)) return e->status;
    if (operating_point_parse(b, "", &rq->in.rotor.r, &rq->target, e)) return e->status;
    rq->in.cond = rq->target.cond;
    rq->bank_deg = rq->target.is_flight ? rq->target.flight.bank_deg : 0;
    if ((json_object_get(b, "isolate") || json_object_get(b, "reference")) && isolate_parse(b, rq, e)) return e->status;
    if (json_object_get(b, "params"))
        return api_invalid_set(e, API_P_VALIDATION, "params",
                               "/predict estimates params; use /timehistory to give them");
    if (compute_inputs_overrides(b, &rq->in, e)) return e->status;
    if (obs) {
        rq->has_observers = 1;
        if (api_observers_parse_v(obs, "observers", &rq->obs, e) ||
            compute_budget_observers(&rq->in, rq->obs.n, "observers", e))
            return e->status;
        const double bank = rq->bank_deg * M_PI / 180, cb = cos(bank), sb = sin(bank);
        for (int i = 0; i < rq->obs.n; i++) { /* a level-frame observer seen from the banked hub frame */
            engine_observer *o = &rq->obs.xyz[i];
            double y = o->y_m, z = o->z_m;
            o->y_m = y * cb - z * sb;
            o->z_m = y * sb + z * cb;
        }
        return 0;
    }
    if (!json_object_get(b, "samples")) rq->in.opt.samples = 512;
    if (api_grid_output_parse(b, json_object_get(b, "flight"), &rq->in, 10 * rq->in.rotor.r.radius_m, &rq->out, e))
        return e->status;
    rq->out.grid.bank_rad = rq->bank_deg * M_PI / 180;
    return compute_budget_grid(&rq->in, &rq->out.grid, rq->out.grid.want_harmonics, e);
}

void api_predict_request_free(api_predict_request *rq)
{
    compute_inputs_free(&rq->in);
    api_observers_free(&rq->obs);
}
