/* test_diagnose_loop.c — the whole loop of issue 6 through the HTTP API of
 * a running frame-server: a dataset made by the engine with a hidden effect
 * (unsteady_aero on, plus noise), POST /identify without it, GET compare
 * (the failure in the BVI band), GET diagnose (unsteady_aero first, well
 * clear), POST /identify with parent_model_id and the effect on, and GET
 * history showing the error fall below half, near the noise floor. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tests/support/harness.h"

static th_server srv;
static const char *const server_args[] = {"--workers", "1", NULL};

static json_t *req(const char *method, const char *path, const char *body, long *status)
{
    const char *h[] = {"Content-Type: application/json", NULL};
    th_response r;
    if (th_request(&srv, method, path, body, body ? strlen(body) : 0, h, &r) != 0) return NULL;
    *status = r.status;
    json_t *j = json_loads(r.body, 0, NULL);
    th_response_free(&r);
    return j;
}

static double noise(unsigned *s)
{
    double u1 = (rand_r(s) + 1.0) / (RAND_MAX + 2.0), u2 = (rand_r(s) + 1.0) / (RAND_MAX + 2.0);
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

static long make_dataset(void)
{
    const char *th_rq =
        "{\"rotor\":{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971,"
        "\"twist_deg\":-10,\"root_cutout\":0.2},\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,"
        "\"lambda\":0.0135},\"samples\":256,\"params\":{\"gamma0\":1.1},\"observers\":["
        "{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25},{\"azimuth_deg\":120,\"elevation_deg\":35,"
        "\"radius_m\":3.25},"
        "{\"azimuth_deg\":240,\"elevation_deg\":35,\"radius_m\":3.25},{\"azimuth_deg\":20,\"elevation_deg\":30,"
        "\"radius_m\":3.25}]}";
    long st;
    json_t *th = req("POST", "/timehistory", th_rq, &st);
    assert_int_equal(st, 200);
    json_t *in = json_loads(th_rq, 0, NULL);
    json_t *obs = json_array();
    unsigned seed = 7;
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o)
    {
        json_t *p = json_array();
        size_t k;
        json_t *v;
        json_array_foreach(json_object_get(o, "pressure_pa"), k, v)
            json_array_append_new(p, json_real(json_number_value(v) + 0.05 * noise(&seed)));
        char lab[24];
        snprintf(lab, sizeof lab, "m%zu", i + 1);
        json_array_append_new(
            obs,
            json_pack("{s:s,s:O,s:O,s:O,s:O,s:o,s:f}", "label", lab, "azimuth_deg", json_object_get(o, "azimuth_deg"),
                      "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m", json_object_get(o, "radius_m"),
                      "sample_rate_hz", json_object_get(th, "sample_rate_hz"), "pressure_pa", p, "noise_pa", 0.05));
    }
    json_t *ds =
        json_pack("{s:s,s:s,s:O,s:[{s:s,s:O,s:s,s:o}]}", "name", "hidden unsteady_aero", "source", "simulation",
                  "rotor", json_object_get(in, "rotor"), "conditions", "label", "baseline", "condition",
                  json_object_get(in, "condition"), "phase_reference", "once_per_rev", "observers", obs);
    char *s = json_dumps(ds, JSON_COMPACT);
    json_t *r = req("POST", "/datasets", s, &st);
    assert_int_equal(st, 201);
    long id = (long)json_integer_value(json_object_get(r, "id"));
    free(s);
    json_decref(r);
    json_decref(ds);
    json_decref(in);
    json_decref(th);
    return id;
}

static long identify(const char *body)
{
    long st;
    json_t *j = req("POST", "/identify", body, &st);
    assert_int_equal(st, 202);
    long id = (long)json_integer_value(json_object_get(j, "job_id"));
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld", id);
    for (int t = 0; t < 1200; t++) {
        j = req("GET", path, NULL, &st);
        const char *s = json_string_value(json_object_get(j, "state"));
        if (s && strcmp(s, "queued") && strcmp(s, "running")) {
            assert_string_equal(s, "succeeded");
            long mid = (long)json_integer_value(json_object_get(j, "model_id"));
            json_decref(j);
            return mid;
        }
        json_decref(j);
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    fail_msg("job %ld did not finish", id);
    return 0;
}

static void test_loop(void **state)
{
    (void)state;
    long ds = make_dataset(), st;
    char body[1024], path[128];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"effects\":{\"unsteady_aero\":false},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":12,\"iterations\":10,\"stall_generations\":5},\"name\":\"baseline\"}",
             ds);
    long m1 = identify(body);
    snprintf(path, sizeof path, "/models/%ld/compare?dataset=%ld", m1, ds);
    json_t *cmp = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *bands = json_object_get(json_object_get(cmp, "summary"), "bands");
    assert_true(json_number_value(json_object_get(json_object_get(bands, "bvi"), "share")) > 0.5);
    double e1 = json_number_value(json_object_get(cmp, "error"));
    snprintf(path, sizeof path, "/models/%ld/diagnose?dataset=%ld", m1, ds);
    json_t *dx = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *c = json_object_get(dx, "candidates");
    assert_string_equal(json_string_value(json_object_get(json_array_get(c, 0), "effect")), "unsteady_aero");
    double s1 = json_number_value(json_object_get(json_array_get(c, 0), "explained_share"));
    double s2 = json_number_value(json_object_get(json_array_get(c, 1), "explained_share"));
    printf("  diagnose: unsteady_aero %.3f, second %.3f; confirmed %.4g\n", s1, s2,
           json_number_value(json_object_get(json_array_get(c, 0), "confirmed_error")));
    assert_true(s1 > 2.5 * s2);
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"parent_model_id\":%ld,\"effects\":{\"unsteady_aero\":true},"
             "\"search\":[\"gamma0\"],\"swarm\":{\"particles\":12,\"iterations\":10,\"stall_generations\":5},"
             "\"name\":\"with unsteady_aero\"}",
             ds, m1);
    long m2 = identify(body);
    snprintf(path, sizeof path, "/models/%ld/history", m2);
    json_t *h = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *v = json_object_get(h, "versions");
    assert_int_equal(json_array_size(v), 2);
    double e2 = json_number_value(json_object_get(json_array_get(v, 0), "error"));
    double floor = json_number_value(json_object_get(cmp, "noise_floor"));
    printf("  history: %.4g -> %.4g Pa (noise floor %.4g)\n", e1, e2, floor);
    assert_true(fabs(json_number_value(json_object_get(json_array_get(v, 1), "error")) - e1) < 1e-6 * (1 + e1));
    assert_true(e2 <= 0.5 * e1 && e2 <= 1.5 * floor);
    json_decref(h);
    json_decref(dx);
    json_decref(cmp);
}

static int setup(void **state)
{
    (void)state;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return th_server_start(&srv, server_args);
}

static int teardown(void **state)
{
    (void)state;
    int rc = th_server_stop(&srv);
    curl_global_cleanup();
    return rc;
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_loop)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
