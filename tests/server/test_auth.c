/* test_auth.c — with --api-key, writing routes need the bearer token (401
 * problem+json otherwise); reading routes stay open. Settings also come from
 * the environment (FRAME_API_KEY). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <curl/curl.h>
#include <jansson.h>
#include <stdlib.h>
#include <string.h>

#include "tests/support/harness.h"

static th_server srv;

static int setup(void **state)
{
    (void)state;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    setenv("FRAME_API_KEY", "k3y-from-env", 1);
    const char *extra[] = {"--api-key", "s3cret-2385", NULL};
    int rc = th_server_start(&srv, extra); /* the flag wins over the environment */
    unsetenv("FRAME_API_KEY");
    return rc;
}

static int teardown(void **state)
{
    (void)state;
    int rc = th_server_stop(&srv);
    curl_global_cleanup();
    return rc;
}

static long status_of(const char *method, const char *path, const char *auth, char *ctype, size_t n)
{
    const char *h[] = {"Content-Type: application/json", auth, NULL};
    th_response r;
    int body = strcmp(method, "DELETE") != 0;
    assert_int_equal(th_request(&srv, method, path, body ? "{}" : NULL, body ? 2 : 0, h, &r), 0);
    long s = r.status;
    if (ctype) snprintf(ctype, n, "%s", r.content_type);
    th_response_free(&r);
    return s;
}

static void test_writes_need_key(void **state)
{
    (void)state;
    char ct[128];
    assert_int_equal(status_of("POST", "/identify", NULL, ct, sizeof ct), 401);
    assert_string_equal(ct, "application/problem+json");
    assert_int_equal(status_of("POST", "/identify", "Authorization: Bearer wrong", NULL, 0), 401);
    assert_int_equal(status_of("POST", "/identify", "Authorization: Bearer k3y-from-env", NULL, 0), 401);
    assert_int_equal(status_of("POST", "/identify", "Authorization: s3cret-2385", NULL, 0), 401);
    assert_int_equal(status_of("DELETE", "/jobs/1", NULL, NULL, 0), 401);
    /* with the key the request reaches its handler */
    assert_int_not_equal(status_of("POST", "/identify", "Authorization: Bearer s3cret-2385", NULL, 0), 401);
    /* the scheme name is case-insensitive (RFC 9110 11.1), the token is not */
    assert_int_not_equal(status_of("POST", "/identify", "Authorization: bearer s3cret-2385", NULL, 0), 401);
    assert_int_not_equal(status_of("POST", "/identify", "Authorization: BEARER  s3cret-2385", NULL, 0), 401);
    assert_int_equal(status_of("POST", "/identify", "Authorization: bearer S3CRET-2385", NULL, 0), 401);
    assert_int_equal(status_of("POST", "/identify", "Authorization: Bearers3cret-2385", NULL, 0), 401);
    assert_int_equal(status_of("DELETE", "/jobs/1", "Authorization: Bearer s3cret-2385", NULL, 0), 404);
}

static void test_reads_stay_open(void **state)
{
    (void)state;
    th_response r;
    assert_int_equal(th_request(&srv, "GET", "/health", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 200);
    th_response_free(&r);
    assert_int_equal(th_request(&srv, "GET", "/models", NULL, 0, NULL, &r), 0);
    assert_int_equal(r.status, 200);
    th_response_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_writes_need_key),
        cmocka_unit_test(test_reads_stay_open),
    };
    return cmocka_run_group_tests_name("server_auth", tests, setup, teardown);
}
