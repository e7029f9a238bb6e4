/* test_rotor_check.c — a model applies to its own rotor only (issue 19):
 * comparing, diagnosing or re-identifying (parent_model_id) the seeded OLS
 * 1/7-scale model (R 0.957 m, c 0.104 m) against a dataset of the Bell
 * 206B3 main rotor (R 5.09 m, c 0.335 m) is refused with a 422 naming both
 * rotors, while the same model against a dataset of its own rotor geometry
 * (stored as another rotor row) is answered. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

#define FT 0.3048
#define OLS_ROTOR                                                                     \
    "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}"
#define BELL_ROTOR                                                                              \
    "{\"name\":\"Bell 206B3 main rotor\",\"blades\":2,\"radius_m\":5.0902,\"chord_m\":0.33528," \
    "\"thickness_ratio\":0.113,\"twist_deg\":-10,\"root_cutout\":0.2}"

static json_t *call(const char *method, const char *path, const char *body, long *status)
{
    char p[512], *q;
    snprintf(p, sizeof p, "%s", path);
    q = strchr(p, '?');
    if (q) *q++ = 0;
    api_request rq = {.method = method,
                      .path = p,
                      .query = q,
                      .raw_body = body,
                      .raw_len = body ? strlen(body) : 0,
                      .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    *status = res.status;
    json_t *j = res.json ? json_incref(res.json) : NULL;
    api_response_clear(&res);
    return j;
}

/* A dataset of engine-made signals of rotor (JSON) at the seeded models'
 * -6 degree descent condition. */
static long make_dataset(const char *name, const char *rotor, double radius_obs)
{
    const char *cond = "{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,\"lambda\":0.01}";
    char req[2048];
    snprintf(req, sizeof req,
             "{\"rotor\":%s,\"condition\":%s,\"samples\":128,\"effects\":{\"bvi\":false},"
             "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":%g},"
             "{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":%g},"
             "{\"azimuth_deg\":90,\"elevation_deg\":20,\"radius_m\":%g}]}",
             rotor, cond, radius_obs, radius_obs, radius_obs);
    long st;
    json_t *th = call("POST", "/timehistory", req, &st);
    assert_int_equal(st, 200);
    json_t *obs = json_array();
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o) json_array_append_new(
        obs, json_pack("{s:s,s:O,s:O,s:O,s:O,s:O}", "label", (char[]){(char)('a' + i), 0}, "azimuth_deg",
                       json_object_get(o, "azimuth_deg"), "elevation_deg", json_object_get(o, "elevation_deg"),
                       "radius_m", json_object_get(o, "radius_m"), "sample_rate_hz",
                       json_object_get(th, "sample_rate_hz"), "pressure_pa", json_object_get(o, "pressure_pa")));
    json_t *ds = json_pack("{s:s,s:s,s:o,s:[{s:s,s:o,s:s,s:o}]}", "name", name, "source", "synthetic", "rotor",
                           json_loads(rotor, 0, NULL), "conditions", "label", "-6.0 deg descent", "condition",
                           json_loads(cond, 0, NULL), "phase_reference", "once_per_rev", "observers", obs);
    json_decref(th);
    char *text = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    json_t *r = call("POST", "/datasets", text, &st);
    free(text);
    assert_int_equal(st, 201);
    long id = (long)json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    return id;
}

/* The seeded model whose name starts with prefix. */
static long seeded_model(const char *prefix)
{
    long st, id = 0;
    json_t *l = call("GET", "/models", NULL, &st);
    size_t i;
    json_t *m;
    json_array_foreach(json_object_get(l, "models"), i,
                       m) if (!strncmp(json_string_value(json_object_get(m, "name")), prefix, strlen(prefix))) id =
        (long)json_integer_value(json_object_get(m, "id"));
    json_decref(l);
    assert_true(id > 0);
    return id;
}

static void assert_rotor_problem(json_t *p, const char *field)
{
    const char *detail = json_string_value(json_object_get(p, "detail"));
    printf("   %s\n", detail);
    assert_non_null(detail);
    assert_string_equal(json_string_value(json_object_get(p, "field")), field);
    assert_non_null(strstr(detail, "OLS 1/7 scale"));
    assert_non_null(strstr(detail, "Bell 206B3 main rotor"));
    /* the two geometries, as published (seed Tables 5.1 and 5.3) */
    assert_float_equal(json_number_value(json_object_get(json_object_get(p, "model_rotor"), "radius_m")), 3.14 * FT,
                       1e-3);
    assert_float_equal(json_number_value(json_object_get(json_object_get(p, "dataset_rotor"), "radius_m")), 16.7 * FT,
                       1e-3);
}

static void test_other_rotor_refused(void **state)
{
    (void)state;
    long bell = make_dataset("Bell flyover", BELL_ROTOR, 30);
    long ols = seeded_model("OLS");
    char path[128];
    long st;
    const char *what[] = {"compare", "diagnose"};
    for (int k = 0; k < 2; k++) {
        snprintf(path, sizeof path, "/models/%ld/%s?dataset=%ld", ols, what[k], bell);
        json_t *p = call("GET", path, NULL, &st);
        assert_int_equal(st, 422);
        assert_rotor_problem(p, "dataset");
        json_decref(p);
    }
    char body[256];
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"parent_model_id\":%ld,\"effects\":{\"bvi\":false}}", bell, ols);
    json_t *p = call("POST", "/identify", body, &st);
    assert_int_equal(st, 422);
    assert_rotor_problem(p, "parent_model_id");
    json_decref(p);
    /* the Bell model as parent of the Bell dataset: accepted */
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"parent_model_id\":%ld,\"effects\":{\"bvi\":false}}", bell,
             seeded_model("Bell"));
    json_decref(call("POST", "/identify", body, &st));
    assert_int_equal(st, 202);
}

static void test_same_rotor_answered(void **state)
{
    (void)state;
    long ds = make_dataset("OLS run", OLS_ROTOR, 3.25); /* another rotor row, the same geometry */
    char path[128];
    long st;
    snprintf(path, sizeof path, "/models/%ld/compare?dataset=%ld", seeded_model("OLS"), ds);
    json_t *r = call("GET", path, NULL, &st);
    if (st != 200) fprintf(stderr, "%s\n", json_dumps(r, 0));
    assert_int_equal(st, 200);
    json_decref(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_other_rotor_refused),
        cmocka_unit_test(test_same_rotor_answered),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
