/* test_http.c — frame-server over loopback: health, problems (400, 401, 404,
 * 405, 413, 422), static files and path traversal, metrics, OpenAPI, the
 * seeded demo models, graceful shutdown, and the CLI's two modes agreeing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <jansson.h>
#include <curl/curl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/support/harness.h"

static th_server srv;

static int setup(void **state)
{
    (void)state;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return th_server_start(&srv, NULL);
}

static int teardown(void **state)
{
    (void)state;
    int rc = th_server_stop(&srv);
    curl_global_cleanup();
    return rc == 0 ? 0 : -1; /* graceful shutdown on SIGTERM exits 0 */
}

static json_t *get_json(const char *method, const char *path, const char *body, long want, th_response *r)
{
    assert_int_equal(th_request(&srv, method, path, body, body ? strlen(body) : 0, NULL, r), 0);
    if (r->status != want) fprintf(stderr, "%s %s -> %ld: %s\n", method, path, r->status, r->body);
    assert_int_equal(r->status, want);
    json_error_t e;
    json_t *j = json_loads(r->body, 0, &e);
    assert_non_null(j);
    return j;
}

/* A problem document: the right media type, status member and field. */
static void assert_problem(const char *method, const char *path, const char *body, size_t len,
                           const char *const *headers, long status, const char *field)
{
    th_response r;
    assert_int_equal(th_request(&srv, method, path, body, len, headers, &r), 0);
    if (r.status != status) fprintf(stderr, "%s %s -> %ld: %s\n", method, path, r.status, r.body);
    assert_int_equal(r.status, status);
    assert_string_equal(r.content_type, "application/problem+json");
    json_t *j = json_loads(r.body, 0, NULL);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "status")), status);
    assert_non_null(json_string_value(json_object_get(j, "title")));
    assert_non_null(json_string_value(json_object_get(j, "detail")));
    if (field) assert_string_equal(json_string_value(json_object_get(j, "field")), field);
    json_decref(j);
    th_response_free(&r);
}

static void test_health(void **state)
{
    (void)state;
    th_response r;
    json_t *j = get_json("GET", "/health", NULL, 200, &r);
    assert_string_equal(json_string_value(json_object_get(j, "status")), "ok");
    assert_non_null(json_string_value(json_object_get(j, "version")));
    assert_true(json_is_true(json_object_get(json_object_get(j, "database"), "ok")));
    assert_true(json_integer_value(json_object_get(j, "workers")) >= 1);
    assert_int_equal(json_integer_value(json_object_get(j, "queue_length")), 0);
    /* /health is public: it names the store's file, not the server's folders (issue 19) */
    const char *dbpath = json_string_value(json_object_get(json_object_get(j, "database"), "path"));
    assert_non_null(dbpath);
    assert_string_equal(dbpath, "frame.db");
    assert_null(strchr(dbpath, '/'));
    json_decref(j);
    th_response_free(&r);
    j = get_json("GET", "/ready", NULL, 200, &r);
    assert_true(json_is_true(json_object_get(j, "ready")));
    json_decref(j);
    th_response_free(&r);
}

static void test_not_found_and_method(void **state)
{
    (void)state;
    assert_problem("GET", "/no/such/thing", NULL, 0, NULL, 404, NULL);
    assert_problem("POST", "/no/such/thing", "{}", 2, NULL, 404, NULL);
    assert_problem("GET", "/models/99999", NULL, 0, NULL, 404, "id");
    assert_problem("GET", "/models/abc", NULL, 0, NULL, 404, "id");
    th_response r;
    assert_int_equal(th_request(&srv, "DELETE", "/health", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 405);
    assert_non_null(strstr(r.allow, "GET"));
    th_response_free(&r);
    assert_int_equal(th_request(&srv, "PUT", "/jobs/3", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 405);
    assert_non_null(strstr(r.allow, "GET"));
    assert_non_null(strstr(r.allow, "DELETE"));
    th_response_free(&r);
}

static void test_bad_json(void **state)
{
    (void)state;
    const char *h[] = {"Content-Type: application/json", NULL};
    assert_problem("POST", "/timehistory", "{\"rotor\": ", 10, h, 400, "body");
    const char *dup = "{\"samples\": 64, \"samples\": 128}";
    assert_problem("POST", "/timehistory", dup, strlen(dup), h, 400, "body");
    char deep[200];
    memset(deep, '[', 100);
    memset(deep + 100, ']', 100);
    assert_problem("POST", "/timehistory", deep, sizeof deep, h, 400, "body");
    assert_problem("POST", "/timehistory", "[1,2]", 5, h, 400, "body");
    assert_problem("POST", "/timehistory", "", 0, h, 400, "body");
}

static void test_validation_names_field(void **state)
{
    (void)state;
    const char *h[] = {"Content-Type: application/json", NULL};
    const char *b1 = "{\"rotor\":{\"blades\":2,\"radius_m\":-0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971},"
                     "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
                     "\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25}]}";
    assert_problem("POST", "/timehistory", b1, strlen(b1), h, 422, "rotor.radius_m");
    const char *b2 = "{\"rotor\":{\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971},"
                     "\"condition\":{\"mu\":1.5,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
                     "\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25}]}";
    assert_problem("POST", "/timehistory", b2, strlen(b2), h, 422, "condition.mu");
    const char *b3 = "{\"rotor\":{\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971},"
                     "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
                     "\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
                     "{\"azimuth_deg\":150,\"elevation_deg\":\"low\",\"radius_m\":3.25}]}";
    assert_problem("POST", "/timehistory", b3, strlen(b3), h, 422, "observers[1].elevation_deg");
    const char *b4 = "{\"rotor\":{\"blades\":2,\"radius\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971}}";
    assert_problem("POST", "/timehistory", b4, strlen(b4), h, 422, NULL);
    assert_problem("GET", "/jobs?state=sleeping", NULL, 0, NULL, 400, "state");
    assert_problem("GET", "/models?limit=0", NULL, 0, NULL, 400, "limit");
}

static void test_too_large(void **state)
{
    (void)state;
    size_t n = 2u << 20; /* /hemisphere takes 1 MiB */
    char *big = malloc(n);
    memset(big, ' ', n);
    big[0] = '{';
    big[n - 1] = '}';
    const char *h[] = {"Content-Type: application/json", NULL};
    assert_problem("POST", "/hemisphere", big, n, h, 413, "body");
    /* chunked upload without a Content-Length is cut off as it arrives */
    const char *hc[] = {"Content-Type: application/json", "Transfer-Encoding: chunked", NULL};
    assert_problem("POST", "/hemisphere", big, n, hc, 413, "body");
    free(big);
}

/* A query value longer than any route takes is refused (414), never
 * truncated and read as a shorter one (issue 19); one that fits is read whole. */
static void test_query_too_long(void **state)
{
    (void)state;
    char path[512];
    int n = snprintf(path, sizeof path, "/hemispheres?name=");
    memset(path + n, 'a', 300);
    path[n + 300] = 0;
    assert_problem("GET", path, NULL, 0, NULL, 414, "query");
    /* a limit of 40 digits: as a whole out of range (400), where a 31-digit prefix would be too */
    char lim[128];
    n = snprintf(lim, sizeof lim, "/models?limit=");
    memset(lim + n, '1', 40);
    lim[n + 40] = 0;
    assert_problem("GET", lim, NULL, 0, NULL, 400, "limit");
    /* and a space-padded number stays invalid instead of being cut to "5" */
    assert_problem("GET",
                   "/models?limit=5%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20%20"
                   "%20%20%20%20%20%20%20%20%20x",
                   NULL, 0, NULL, 400, "limit");
}

/* An encoded NUL would cut the decoded path short (/models/1%00 read as
 * /models/1): refused as a whole, in the path and in a query value (issue 19). */
static void test_encoded_nul(void **state)
{
    (void)state;
    assert_problem("GET", "/models/1%00", NULL, 0, NULL, 400, "url");
    assert_problem("GET", "/hemispheres?name=a%00b", NULL, 0, NULL, 400, "url");
    /* an encoded percent sign followed by zeros is no NUL: the strict id parser refuses it */
    assert_problem("GET", "/models/1%2500", NULL, 0, NULL, 404, NULL);
    th_response r;
    assert_int_equal(th_request(&srv, "GET", "/models/1", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 200);
    th_response_free(&r);
}

static void test_static_files(void **state)
{
    (void)state;
    th_response r;
    assert_int_equal(th_request(&srv, "GET", "/", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 200);
    assert_string_equal(r.content_type, "text/html; charset=utf-8");
    assert_non_null(strstr(r.body, "<html"));
    th_response_free(&r);
    /* path traversal out of web/: refused whatever the spelling */
    assert_problem("GET", "/../Makefile", NULL, 0, NULL, 404, NULL);
    assert_problem("GET", "/%2e%2e/Makefile", NULL, 0, NULL, 404, NULL);
    assert_problem("GET", "/..%2fMakefile", NULL, 0, NULL, 404, NULL);
    assert_problem("GET", "//etc/passwd", NULL, 0, NULL, 404, NULL);
    assert_problem("GET", "/no-such-file.js", NULL, 0, NULL, 404, NULL);
}

static void test_metrics_and_openapi(void **state)
{
    (void)state;
    th_response r;
    assert_int_equal(th_request(&srv, "GET", "/metrics", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.content_type, "text/plain"));
    assert_non_null(strstr(r.body, "frame_requests_total{route=\"GET /health\",status=\"200\"}"));
    assert_non_null(strstr(r.body, "frame_request_duration_seconds_bucket"));
    assert_non_null(strstr(r.body, "frame_jobs{state=\"queued\"} 0"));
    assert_non_null(strstr(r.body, "frame_queue_length 0"));
    th_response_free(&r);
    json_t *j = get_json("GET", "/openapi.json", NULL, 200, &r);
    assert_int_equal(strncmp(json_string_value(json_object_get(j, "openapi")), "3.1", 3), 0);
    assert_non_null(json_object_get(json_object_get(j, "paths"), "/timehistory"));
    json_decref(j);
    th_response_free(&r);
}

/* The store is seeded with the two demo models of the seed, four points each;
 * the trim equations put lambda lower the steeper the descent. */
static void test_seeded_models(void **state)
{
    (void)state;
    th_response r;
    json_t *j = get_json("GET", "/models", NULL, 200, &r);
    json_t *list = json_object_get(j, "models");
    assert_int_equal(json_array_size(list), 2);
    json_decref(j);
    th_response_free(&r);
    for (int id = 1; id <= 2; id++) {
        char path[64];
        snprintf(path, sizeof path, "/models/%d", id);
        j = get_json("GET", path, NULL, 200, &r);
        json_t *pts = json_object_get(j, "points");
        assert_int_equal(json_array_size(pts), 4);
        double prev = 1;
        for (size_t k = 0; k < 4; k++) {
            json_t *c = json_object_get(json_array_get(pts, k), "condition");
            assert_float_equal(json_number_value(json_object_get(c, "mu")), 0.15, 1e-12);
            assert_float_equal(json_number_value(json_object_get(c, "mach_hover")), 0.626, 1e-12);
            assert_float_equal(json_number_value(json_object_get(c, "ct")), 0.0033, 1e-12);
            double lam = json_number_value(json_object_get(c, "lambda"));
            assert_true(lam < prev); /* -3, -6, -7.5, -9 deg: lambda falls */
            assert_true(lam > -0.05 && lam < 0.05);
            prev = lam;
        }
        assert_non_null(json_object_get(j, "rotor"));
        json_decref(j);
        th_response_free(&r);
    }
    j = get_json("GET", "/models/1/history", NULL, 200, &r);
    assert_int_equal(json_array_size(json_object_get(j, "versions")), 1);
    json_decref(j);
    th_response_free(&r);
}

static void test_jobs_and_later_endpoints(void **state)
{
    (void)state;
    th_response r;
    json_t *j = get_json("GET", "/jobs", NULL, 200, &r);
    assert_int_equal(json_array_size(json_object_get(j, "jobs")), 0);
    json_decref(j);
    th_response_free(&r);
    assert_problem("GET", "/jobs/5", NULL, 0, NULL, 404, "id");
    assert_problem("GET", "/models/1/diagnose?dataset=999", NULL, 0, NULL, 404, "dataset");
    assert_problem("GET", "/models/1/compare", NULL, 0, NULL, 400, "dataset");
}

/* The CLI offline (in-process, same database) and through --url print the same bytes. */
static void test_cli_modes_agree(void **state)
{
    (void)state;
    const char *th = "{\"rotor\":{\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971},"
                     "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},\"samples\":64,"
                     "\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25}]}";
    const char *bad = "{\"rotor\":{\"blades\":2,\"radius_m\":-1}}";
    const char *reqs[][2] = {{"models 1", ""},    {"effects", ""},      {"jobs", ""},     {"GET /no/such", ""},
                             {"timehistory", th}, {"timehistory", bad}, {"history 2", ""}};
    for (size_t i = 0; i < sizeof reqs / sizeof reqs[0]; i++) {
        char cmd1[1024], cmd2[1024];
        char *o1 = NULL, *o2 = NULL;
        snprintf(cmd1, sizeof cmd1, "%s/frame --db %s %s", th_build(), srv.db, reqs[i][0]);
        snprintf(cmd2, sizeof cmd2, "%s/frame --url %s %s", th_build(), srv.base, reqs[i][0]);
        int rc1 = th_run(cmd1, reqs[i][1], &o1), rc2 = th_run(cmd2, reqs[i][1], &o2);
        assert_non_null(o1);
        assert_non_null(o2);
        assert_true(strlen(o1) > 2);
        assert_string_equal(o1, o2);
        assert_int_equal(rc1, rc2);
        free(o1);
        free(o2);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_health),
        cmocka_unit_test(test_not_found_and_method),
        cmocka_unit_test(test_bad_json),
        cmocka_unit_test(test_validation_names_field),
        cmocka_unit_test(test_too_large),
        cmocka_unit_test(test_query_too_long),
        cmocka_unit_test(test_encoded_nul),
        cmocka_unit_test(test_static_files),
        cmocka_unit_test(test_metrics_and_openapi),
        cmocka_unit_test(test_seeded_models),
        cmocka_unit_test(test_jobs_and_later_endpoints),
        cmocka_unit_test(test_cli_modes_agree),
    };
    return cmocka_run_group_tests_name("server_http", tests, setup, teardown);
}
