/* test_job_limits.c — what a job submission may carry (issue 19): a
 * callback_url with CR/LF (which would split the log line naming it) or
 * other control characters is refused (422); an Idempotency-Key of more than
 * 255 characters or with control characters is refused (400) instead of
 * stored; the queue is bounded (api_ctx.max_queued): past it 503 with
 * Retry-After, while a known Idempotency-Key still answers its job; the
 * callback allow-list admits host:port pairs, a bare host only on its
 * scheme's default port (RFC 3986 §6.2.3: 80 for http, 443 for https). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/jobs.h"
#include "tests/support/store.h"

static api_ctx ctx;
static char dir[64];
static long dataset_id;

static json_t *post(const char *path, const char *body, const char *key, long *status, char *retry, size_t rn)
{
    api_request rq = {.method = "POST",
                      .path = path,
                      .raw_body = body,
                      .raw_len = strlen(body),
                      .content_type = "application/json",
                      .idempotency_key = key};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    *status = res.status;
    if (retry) snprintf(retry, rn, "%s", res.retry_after);
    json_t *j = res.json ? json_incref(res.json) : NULL;
    api_response_clear(&res);
    return j;
}

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.callback_hosts = "127.0.0.1:*";
    const char *rotor = "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,"
                        "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}";
    const char *cond = "{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}";
    char req[1024];
    snprintf(req, sizeof req,
             "{\"rotor\":%s,\"condition\":%s,\"samples\":64,\"observers\":[{\"azimuth_deg\":180,"
             "\"elevation_deg\":0,\"radius_m\":3.25}]}",
             rotor, cond);
    long st;
    json_t *th = post("/timehistory", req, NULL, &st, NULL, 0);
    if (st != 200) return -1;
    json_t *o = json_array_get(json_object_get(th, "observers"), 0);
    json_t *ds = json_pack("{s:s,s:s,s:o,s:[{s:s,s:o,s:s,s:[{s:s,s:f,s:f,s:f,s:O,s:O}]}]}", "name", "limits", "source",
                           "synthetic", "rotor", json_loads(rotor, 0, NULL), "conditions", "label", "c", "condition",
                           json_loads(cond, 0, NULL), "phase_reference", "once_per_rev", "observers", "label", "a",
                           "azimuth_deg", 180.0, "elevation_deg", 0.0, "radius_m", 3.25, "sample_rate_hz",
                           json_object_get(th, "sample_rate_hz"), "pressure_pa", json_object_get(o, "pressure_pa"));
    char *text = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    json_decref(th);
    json_t *r = post("/datasets", text, NULL, &st, NULL, 0);
    free(text);
    dataset_id = (long)json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    return st == 201 && dataset_id > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

static long identify(const char *extra, const char *key, long *status, char *retry, size_t rn)
{
    char body[4096];
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"search\":[\"gamma0\"]%s}", dataset_id, extra);
    json_t *j = post("/identify", body, key, status, retry, rn);
    long id = (long)json_integer_value(json_object_get(j, "job_id"));
    if (*status >= 400) printf("   %ld: %s\n", *status, json_string_value(json_object_get(j, "detail")));
    json_decref(j);
    return id;
}

static void test_callback_url_control_characters(void **state)
{
    (void)state;
    long st;
    const char *bad[] = {",\"callback_url\":\"http://127.0.0.1:9000/a\\r\\nX-Injected: 1\"",
                         ",\"callback_url\":\"http://127.0.0.1:9000/a\\nb\"",
                         ",\"callback_url\":\"http://127.0.0.1:9000/a\\tb\"",
                         ",\"callback_url\":\"http://127.0.0.1:9000/a b\""};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        identify(bad[i], NULL, &st, NULL, 0);
        assert_int_equal(st, 422);
    }
    identify(",\"callback_url\":\"http://127.0.0.1:9000/hook?job=1\"", NULL, &st, NULL, 0);
    assert_int_equal(st, 202);
}

static void test_idempotency_key_bounds(void **state)
{
    (void)state;
    long st;
    char *key = malloc(100 * 1024 + 1);
    memset(key, 'k', 100 * 1024);
    key[100 * 1024] = 0;
    identify("", key, &st, NULL, 0); /* 100 KB */
    assert_int_equal(st, 400);
    key[256] = 0;
    identify("", key, &st, NULL, 0);
    assert_int_equal(st, 400);
    key[255] = 0; /* the limit itself is accepted */
    identify("", key, &st, NULL, 0);
    assert_int_equal(st, 202);
    identify("", "key\r\nwith-crlf", &st, NULL, 0);
    assert_int_equal(st, 400);
    identify("", "caf\xc3\xa9", &st, NULL, 0); /* not ASCII */
    assert_int_equal(st, 400);
    free(key);
}

static void test_queue_cap(void **state)
{
    (void)state;
    int queued = api_job_count(&ctx, "queued");
    ctx.max_queued = queued + 3;
    long st;
    char retry[16] = "";
    for (int i = 0; i < 3; i++) {
        identify("", NULL, &st, NULL, 0);
        assert_int_equal(st, 202);
    }
    long keyed = 0;
    ctx.max_queued = queued + 4;
    keyed = identify(",\"seed\":7", "cap-key", &st, NULL, 0);
    assert_int_equal(st, 202);
    identify("", NULL, &st, retry, sizeof retry);
    printf("   queue of %d: %ld, Retry-After %s\n", ctx.max_queued, st, retry);
    assert_int_equal(st, 503);
    assert_true(atoi(retry) > 0);
    assert_int_equal(api_job_count(&ctx, "queued"), queued + 4); /* nothing stored */
    /* the same request again with its key: its job, not a refusal */
    assert_int_equal(identify(",\"seed\":7", "cap-key", &st, NULL, 0), keyed);
    assert_int_equal(st, 202);
    ctx.max_queued = 0;
}

static void test_callback_host_port(void **state)
{
    (void)state;
    const char *allow = "hooks.example.org, 127.0.0.1:9000, [::1]:8443, any.example:*";
    assert_true(api_host_allowed("https://hooks.example.org/done", allow));
    assert_true(api_host_allowed("https://hooks.example.org:443/done", allow));
    assert_true(api_host_allowed("http://hooks.example.org/done", allow));
    assert_false(api_host_allowed("https://hooks.example.org:8443/done", allow)); /* another port of the host */
    assert_false(api_host_allowed("http://hooks.example.org:22/", allow));
    assert_true(api_host_allowed("http://127.0.0.1:9000/x", allow));
    assert_false(api_host_allowed("http://127.0.0.1:9001/x", allow));
    assert_false(api_host_allowed("http://127.0.0.1/x", allow));
    assert_true(api_host_allowed("https://[::1]:8443/x", allow));
    assert_false(api_host_allowed("https://[::1]/x", allow));
    assert_true(api_host_allowed("http://any.example:6379/", allow));
    assert_false(api_host_allowed("http://127.0.0.1:9000@evil.example/", allow));
    assert_false(api_host_allowed("http://evil.example:9000/", allow));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_callback_url_control_characters),
        cmocka_unit_test(test_idempotency_key_bounds),
        cmocka_unit_test(test_queue_cap),
        cmocka_unit_test(test_callback_host_port),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
