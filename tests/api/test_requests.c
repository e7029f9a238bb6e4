/* test_requests.c — the typed request parsers of api/request.c on a
 * temporary store seeded with the demo models: a full /predict body lands in
 * every member of api_predict_request (flight trimmed, isolate mixing the
 * reference with the target's governing parameter, observers rotated into
 * the banked hub frame, grid and interchange options); each invalid member
 * is refused with its field named and the request's status; /hemisphere and
 * /timehistory likewise; and an api_invalid becomes the problem document
 * with the same field and detail. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/metric.h"
#include "api/request.h"
#include "engine/estim/estimate.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

static json_t *jparse(const char *s)
{
    json_error_t e;
    json_t *j = json_loads(s, JSON_REJECT_DUPLICATES, &e);
    if (!j) fail_msg("bad test JSON at %d: %s\n%s", e.column, e.text, s);
    return j;
}

#define ROTOR                                                                                   \
    "\"rotor\":{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}"
#define COND "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}"
#define FLIGHT                                                                                      \
    "\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":1450,\"rotor_rpm\":394,\"flight_path_deg\":-6," \
    "\"altitude_m\":500,\"bank_deg\":20}"

static void near(double a, double b, double tol) { assert_true(fabs(a - b) <= tol); }

/* A /predict body with every member given. */
static void predict_full(void **state)
{
    (void)state;
    json_t *b = jparse("{\"model_id\":1," FLIGHT ",\"estimator\":\"linear\",\"extrapolation\":\"hold\","
                       "\"isolate\":\"mu\",\"reference\":{\"condition\":{\"mu\":0.1,\"mach_hover\":0.6,\"ct\":0.004,"
                       "\"lambda\":0.01}},\"samples\":256,\"effects\":{\"ground_reflection\":true},"
                       "\"options\":{\"spanwise\":12},\"radius_m\":40,\"azimuth_step_deg\":30,"
                       "\"elevation_step_deg\":15,\"elevation_min_deg\":-30,\"elevation_max_deg\":60,"
                       "\"metric\":\"oaspl\",\"format\":\"bands-csv\"}");
    api_predict_request rq;
    api_invalid e;
    assert_int_equal(api_predict_parse(&ctx, b, &rq, &e), 0);
    assert_int_equal(rq.model_id, 1);
    assert_int_equal(rq.estimator, ESTIMATE_LINEAR);
    assert_int_equal(rq.extrap, ESTIMATE_EXTRAP_HOLD);
    /* the flight, as given and trimmed */
    assert_true(rq.target.is_flight);
    near(rq.target.flight.airspeed_m_s, 30.87, 0);
    near(rq.target.flight.mass_kg, 1450, 0);
    near(rq.target.flight.rotor_rpm, 394, 0);
    near(rq.target.flight.flight_path_deg, -6, 0);
    near(rq.target.flight.altitude_m, 500, 0);
    near(rq.target.flight.bank_deg, 20, 0);
    assert_true(rq.target.flight.atm.density_kg_m3 < 1.225); /* above sea level */
    assert_true(rq.target.cond.has_alpha_tpp && rq.target.cond.mu > 0 && rq.target.cond.ct > 0);
    near(rq.target.cond.density_kg_m3, rq.target.flight.atm.density_kg_m3, 0);
    /* isolate: the reference's condition with the target's mu, alpha_tpp from eq. 2.19 */
    assert_int_equal(rq.isolate, API_GOVERNING_MU);
    assert_false(rq.reference.is_flight);
    near(rq.reference.cond.mu, 0.1, 0);
    near(rq.in.cond.mu, rq.target.cond.mu, 0);
    near(rq.in.cond.mach_hover, 0.6, 0);
    near(rq.in.cond.ct, 0.004, 0);
    near(rq.in.cond.lambda, 0.01, 0);
    assert_false(rq.in.cond.has_alpha_tpp);
    near(rq.bank_deg, 0, 0); /* the reference is a condition: no bank */
    /* the model's rotor, the overrides */
    assert_true(rq.in.rotor.r.blades >= 2 && rq.in.rotor.r.radius_m > 1);
    assert_int_equal(rq.in.opt.samples, 256);
    assert_int_equal(rq.in.opt.spanwise, 12);
    /* the grid and the file */
    assert_false(rq.has_observers);
    assert_int_equal(rq.out.metric, API_METRIC_OASPL);
    assert_int_equal(rq.out.format, COMPUTE_FORMAT_FILE);
    near(rq.out.grid.radius_m, 40, 0);
    near(rq.out.grid.az_step_deg, 30, 0);
    near(rq.out.grid.el_step_deg, 15, 0);
    near(rq.out.grid.el_min_deg, -30, 0);
    near(rq.out.grid.el_max_deg, 60, 0);
    assert_true(rq.out.grid.want_harmonics);
    near(rq.out.grid.bank_rad, 0, 0);
    assert_int_equal(rq.out.file.kind, FMT_BANDS_CSV);
    near(rq.out.file.radius_m, 40, 0); /* bands-csv: the evaluated radius */
    assert_false(rq.out.file.absorption);
    assert_true(rq.out.file.fpa_known);
    near(rq.out.file.flight_path_deg, -6, 0);
    near(rq.out.file.weight_kg, 1450, 0);
    assert_string_equal(rq.out.file.weight_source, "flight.mass_kg");
    api_predict_request_free(&rq);
    json_decref(b);
}

/* Observers of a banked flight are rotated into the hub frame; a grid's
 * defaults (samples 512, bvispl, json) when none is given. */
static void predict_observers_and_defaults(void **state)
{
    (void)state;
    json_t *b = jparse("{\"model_id\":1," FLIGHT ",\"observers\":[{\"x_m\":0,\"y_m\":10,\"z_m\":0}]}");
    api_predict_request rq;
    api_invalid e;
    assert_int_equal(api_predict_parse(&ctx, b, &rq, &e), 0);
    assert_int_equal(rq.estimator, -1);
    assert_int_equal(rq.extrap, ESTIMATE_EXTRAP_AUTO);
    assert_int_equal(rq.isolate, -1);
    near(rq.bank_deg, 20, 0);
    assert_true(rq.has_observers);
    assert_int_equal(rq.obs.n, 1);
    /* (0, 10, 0) seen from a rotor rolled by 20 deg: (0, 10 cos 20, 10 sin 20) */
    const double b20 = 20 * M_PI / 180;
    near(rq.obs.xyz[0].x_m, 0, 1e-12);
    near(rq.obs.xyz[0].y_m, 10 * cos(b20), 1e-12);
    near(rq.obs.xyz[0].z_m, 10 * sin(b20), 1e-12);
    near(rq.obs.azimuth_deg[0], 90, 1e-9); /* the response keeps the flight-frame angles */
    assert_int_equal(rq.in.opt.samples, 1024);
    api_predict_request_free(&rq);
    json_decref(b);

    b = jparse("{\"model_id\":1," COND "}");
    assert_int_equal(api_predict_parse(&ctx, b, &rq, &e), 0);
    assert_false(rq.target.is_flight);
    assert_int_equal(rq.in.opt.samples, 512);
    assert_int_equal(rq.out.metric, API_METRIC_BVISPL);
    assert_int_equal(rq.out.format, COMPUTE_FORMAT_JSON);
    assert_false(rq.out.grid.want_harmonics);
    near(rq.out.grid.radius_m, 10 * rq.in.rotor.r.radius_m, 1e-12);
    api_predict_request_free(&rq);
    json_decref(b);
}

typedef struct {
    const char *body;
    int status;
    const char *field;
    const char *detail; /* a part of it */
} refusal;

/* Each invalid member named, with the request's status and message. */
static void predict_refusals(void **state)
{
    (void)state;
    static const refusal cases[] = {
        {"{\"model_id\":1," COND ",\"nonsense\":1}", 422, "nonsense", "unknown field nonsense"},
        {"{" COND "}", 422, "model_id", "model_id (a positive integer) is required"},
        {"{\"model_id\":999," COND "}", 404, "model_id", "no model 999"},
        {"{\"model_id\":1," COND ",\"estimator\":\"magic\"}", 422, "estimator", "estimator must be one of"},
        {"{\"model_id\":1," COND ",\"extrapolation\":\"far\"}", 422, "extrapolation", "extrapolation must be one of"},
        {"{\"model_id\":1," COND ",\"observers\":[],\"radius_m\":5}", 422, "observers", "not both"},
        {"{\"model_id\":1}", 422, "condition", "give exactly one of condition and flight"},
        {"{\"model_id\":1," COND "," FLIGHT "}", 422, "flight", "give exactly one of condition and flight"},
        {"{\"model_id\":1,\"flight\":{\"mass_kg\":1450,\"rotor_rpm\":394}}", 422, "flight.airspeed_m_s",
         "exactly one of airspeed_m_s"},
        {"{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30,\"mass_kg\":-5,\"rotor_rpm\":394}}", 422, "flight.mass_kg",
         "outside"},
        {"{\"model_id\":1," COND ",\"isolate\":\"rpm\",\"reference\":{" COND "}}", 422, "isolate",
         "isolate must be one of mu, mach_hover, ct, lambda"},
        {"{\"model_id\":1," COND ",\"isolate\":\"mu\"}", 422, "reference", "isolate needs a reference"},
        {"{\"model_id\":1," COND ",\"isolate\":\"mu\",\"reference\":{}}", 422, "reference.condition",
         "give exactly one of reference.condition and reference.flight"},
        {"{\"model_id\":1," COND ",\"params\":{}}", 422, "params", "/predict estimates params"},
        {"{\"model_id\":1," COND ",\"samples\":3}", 422, "samples", "outside"},
        {"{\"model_id\":1," COND ",\"options\":{\"chordwise\":1000}}", 422, "options.chordwise", "outside"},
        {"{\"model_id\":1," COND ",\"effects\":{\"magic\":true}}", 422, "effects.magic", "not a known effect"},
        {"{\"model_id\":1," COND ",\"observers\":[{\"azimuth_deg\":0}]}", 422, "observers[0].elevation_deg",
         "is required"},
        {"{\"model_id\":1," COND ",\"metric\":\"loud\"}", 422, "metric",
         "metric must be one of oaspl, bvispl, lfspl, dba, peak_to_peak"},
        {"{\"model_id\":1," COND ",\"format\":\"xls\"}", 422, "format",
         "format must be json, csv, aam-netcdf, norah2-hem or bands-csv"},
        {"{\"model_id\":1," COND ",\"elevation_min_deg\":50,\"elevation_max_deg\":10}", 422, "elevation_max_deg",
         "must not be below"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        json_t *b = jparse(cases[i].body);
        api_predict_request rq;
        api_invalid e;
        int st = api_predict_parse(&ctx, b, &rq, &e);
        if (st != cases[i].status || strcmp(e.field, cases[i].field) || !strstr(e.detail, cases[i].detail))
            fail_msg("case %zu: %d %s: %s", i, st, e.field, e.detail);
        assert_int_equal(e.status, st);
        api_predict_request_free(&rq);
        json_decref(b);
    }
}

/* /hemisphere: the inputs, samples 512 by default, an interchange file's
 * grid and options; method conventional left to its handler. */
static void hemisphere_parse(void **state)
{
    (void)state;
    json_t *b = jparse("{" ROTOR "," COND ",\"format\":\"aam-netcdf\",\"metric\":\"dba\",\"interchange\":{"
                       "\"upper_hemisphere\":true,\"temperature_k\":290,\"title\":\"t\"}}");
    api_hemisphere_request rq;
    api_invalid e;
    assert_int_equal(api_hemisphere_parse(&ctx, b, &rq, &e), 0);
    assert_false(rq.conventional);
    assert_int_equal(rq.in.rotor.r.blades, 2);
    near(rq.in.cond.mu, 0.164, 0);
    assert_int_equal(rq.in.opt.samples, 512);
    assert_int_equal(rq.out.metric, API_METRIC_DBA);
    assert_int_equal(rq.out.format, COMPUTE_FORMAT_FILE);
    near(rq.out.grid.radius_m, FMT_AAM_RADIUS_M, 0);
    near(rq.out.grid.el_min_deg, -90, 0); /* upper_hemisphere */
    near(rq.out.grid.el_max_deg, 90, 0);
    assert_int_equal(rq.out.file.kind, FMT_AAM);
    assert_true(rq.out.file.upper && rq.out.file.absorption);
    near(rq.out.file.t_k, 290, 0);
    near(rq.out.file.rh_pct, FMT_RH_PCT, 0);
    assert_false(rq.out.file.fpa_known);
    assert_string_equal(rq.out.file.title, "t");
    /* the thrust's weight: C_T rho pi R^2 (Omega R)^2 / g */
    double omr = 0.62 * 340.294, R = 0.957;
    near(rq.out.file.weight_kg, 0.0054 * 1.225 * M_PI * R * R * omr * omr / 9.80665, 1e-9);
    api_hemisphere_request_free(&rq);
    json_decref(b);

    b = jparse("{\"method\":\"conventional\",\"hemispheres\":[3,4.5,7],\"parameter\":\"mu\",\"metric\":\"dba\"," COND
               ",\"azimuth_step_deg\":10}");
    assert_int_equal(api_hemisphere_parse(&ctx, b, &rq, &e), 0);
    assert_true(rq.conventional);
    assert_int_equal(rq.conv.n, 3);
    assert_int_equal(rq.conv.id[0], 3);
    assert_int_equal(rq.conv.id[1], 0); /* no integer: refused when read, as hemispheres[1] */
    assert_int_equal(rq.conv.id[2], 7);
    assert_int_equal(rq.conv.parameter, API_GOVERNING_MU);
    assert_int_equal(rq.conv.metric, API_METRIC_DBA);
    near(rq.conv.cond.lambda, 0.0135, 0);
    near(rq.conv.grid.radius_m, 30.48, 0);
    near(rq.conv.grid.az_step_deg, 10, 0);
    api_hemisphere_request_free(&rq);
    json_decref(b);

    static const refusal cases[] = {
        {"{\"method\":\"guess\"}", 422, "method", "method must be \"physics\" (the model) or \"conventional\""},
        {"{\"method\":\"conventional\"}", 422, "hemispheres", "method conventional needs hemispheres"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,2],\"parameter\":\"rpm\"}", 422, "parameter",
         "parameter must be one of lambda, mu, ct, mach_hover"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,2],\"metric\":\"bvispl\"}", 422, "metric",
         "method conventional gives oaspl or dba"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,2]}", 422, "condition", "condition is required"},
        {"{" ROTOR "," COND ",\"flight\":{}}", 422, "flight", "a dimensional flight is turned into a condition"},
        {"{" ROTOR "," COND ",\"model_id\":1}", 422, "rotor", "give either model_id or rotor, not both"},
        {"{" ROTOR "," COND ",\"format\":\"norah2-hem\",\"interchange\":{\"absorption\":false}}", 422,
         "interchange.absorption", "cannot be left out"},
        {"{" ROTOR "," COND ",\"format\":\"aam-netcdf\",\"interchange\":{\"absorption\":1}}", 422, "absorption",
         "interchange.absorption must be true or false"},
        {"{" ROTOR "," COND ",\"format\":\"aam-netcdf\",\"interchange\":{\"phi_step_deg\":7}}", 422,
         "interchange.phi_step_deg", "must divide 90"},
        {"{" ROTOR "," COND ",\"format\":\"aam-netcdf\",\"interchange\":{\"colour\":1}}", 422, "interchange.colour",
         "unknown field interchange.colour"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        b = jparse(cases[i].body);
        int st = api_hemisphere_parse(&ctx, b, &rq, &e);
        if (st != cases[i].status || strcmp(e.field, cases[i].field) || !strstr(e.detail, cases[i].detail))
            fail_msg("case %zu: %d %s: %s", i, st, e.field, e.detail);
        api_hemisphere_request_free(&rq);
        json_decref(b);
    }
}

/* /timehistory: inputs and observers; a refusal becomes the problem
 * document with the same field and detail. */
static void timehistory_parse(void **state)
{
    (void)state;
    json_t *b = jparse("{" ROTOR "," COND ",\"samples\":128,\"include\":[\"harmonics\",\"tip_vortex\"],"
                       "\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
                       "{\"x_m\":-2.385,\"y_m\":1.2,\"z_m\":-0.5,\"label\":\"xyz\"}]}");
    api_timehistory_request rq;
    api_invalid e;
    assert_int_equal(api_timehistory_parse(&ctx, b, &rq, &e), 0);
    assert_int_equal(rq.in.opt.samples, 128);
    assert_int_equal(rq.in.include, COMPUTE_INCLUDE_HARMONICS | COMPUTE_INCLUDE_TIP_VORTEX);
    assert_int_equal(rq.obs.n, 2);
    assert_string_equal(rq.obs.label[1], "xyz");
    near(rq.obs.radius_m[1], sqrt(2.385 * 2.385 + 1.44 + 0.25), 1e-12);
    api_timehistory_request_free(&rq);
    json_decref(b);

    b = jparse("{" ROTOR "," COND ",\"observers\":[{\"azimuth_deg\":0,\"elevation_deg\":0,\"radius_m\":-1}]}");
    assert_int_equal(api_timehistory_parse(&ctx, b, &rq, &e), 422);
    assert_string_equal(e.field, "observers[0].radius_m");
    api_response res = {0};
    assert_int_equal(api_invalid_problem(&res, &e), 422);
    assert_string_equal(json_string_value(json_object_get(res.json, "field")), "observers[0].radius_m");
    assert_string_equal(json_string_value(json_object_get(res.json, "detail")), e.detail);
    assert_int_equal(json_integer_value(json_object_get(res.json, "status")), 422);
    api_response_clear(&res);
    api_timehistory_request_free(&rq);
    json_decref(b);

    /* issue 16's physics switches reach the engine's options; a wrong value is refused naming its field */
    b = jparse("{" ROTOR "," COND ",\"options\":{\"span_refinement\":2,\"gust_response\":\"kussner\","
               "\"ground_plane\":\"level\",\"bvi_chordwise\":4},\"observers\":[{\"azimuth_deg\":0,"
               "\"elevation_deg\":-30,\"radius_m\":3}]}");
    assert_int_equal(api_timehistory_parse(&ctx, b, &rq, &e), 0);
    assert_int_equal(rq.in.opt.span_refinement, 2);
    assert_int_equal(rq.in.opt.gust_response, 1);
    assert_int_equal(rq.in.opt.ground_level, 1);
    assert_int_equal(rq.in.opt.bvi_chordwise, 4);
    api_timehistory_request_free(&rq);
    json_decref(b);
    static const struct {
        const char *options, *field;
    } bad[] = {
        {"{\"gust_response\":\"sears\"}", "options.gust_response"},
        {"{\"gust_response\":1}", "options.gust_response"},
        {"{\"ground_plane\":\"ground\"}", "options.ground_plane"},
        {"{\"span_refinement\":17}", "options.span_refinement"},
        {"{\"span_refinement\":-2}", "options.span_refinement"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        char body[512];
        snprintf(body, sizeof body,
                 "{" ROTOR "," COND ",\"options\":%s,\"observers\":[{\"azimuth_deg\":0,\"elevation_deg\":-30,"
                 "\"radius_m\":3}]}",
                 bad[i].options);
        b = jparse(body);
        assert_int_equal(api_timehistory_parse(&ctx, b, &rq, &e), 422);
        if (strcmp(e.field, bad[i].field) != 0)
            fail_msg("%s: field %s, expected %s", bad[i].options, e.field, bad[i].field);
        api_timehistory_request_free(&rq);
        json_decref(b);
    }

    /* no field: none in the document */
    api_invalid_set(&e, API_P_UNAVAILABLE, NULL, "out of memory");
    assert_int_equal(e.status, 503);
    assert_int_equal(api_invalid_problem(&res, &e), 503);
    assert_null(json_object_get(res.json, "field"));
    api_response_clear(&res);
}

/* The metric table: names, keys and members agree. */
static void metric_table(void **state)
{
    (void)state;
    engine_metrics m = {1, 2, 3, 4, 5}; /* oaspl, bvispl, lfspl, peak_to_peak, dba */
    static const char *const names[] = {"oaspl", "bvispl", "lfspl", "peak_to_peak", "dba"};
    for (int k = 0; k < API_METRIC_COUNT; k++) {
        assert_int_equal(api_metric_find(names[k]), k);
        near(api_metric_value(&m, k), k + 1, 0);
    }
    assert_int_equal(api_metric_find("oaspl_db"), -1);
    assert_int_equal(api_metric_find(NULL), -1);
    json_t *j = api_metrics_json(&m);
    near(json_real_value(json_object_get(j, "peak_to_peak_pa")), 4, 0);
    near(json_real_value(json_object_get(j, "dba")), 5, 0);
    assert_int_equal(json_object_size(j), 5);
    json_decref(j);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(predict_full),      cmocka_unit_test(predict_observers_and_defaults),
        cmocka_unit_test(predict_refusals),  cmocka_unit_test(hemisphere_parse),
        cmocka_unit_test(timehistory_parse), cmocka_unit_test(metric_table),
    };
    return cmocka_run_group_tests_name("api_requests", tests, setup, teardown);
}
