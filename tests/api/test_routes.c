/* test_routes.c — the route table and the OpenAPI document describe the same
 * endpoints, both ways; matching, 404/405 and the {id} capture. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <ctype.h>
#include <stdio.h>
#include <string.h>

#include "api/api.h"

static json_t *doc;

static int setup(void **state)
{
    (void)state;
    json_error_t e;
    doc = json_load_file("api/openapi.json", 0, &e);
    if (!doc) fprintf(stderr, "api/openapi.json: %s (line %d)\n", e.text, e.line);
    return doc ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    json_decref(doc);
    return 0;
}

static void lower(const char *in, char *out, size_t n)
{
    size_t i = 0;
    for (; in[i] && i + 1 < n; i++) out[i] = (char)tolower((unsigned char)in[i]);
    out[i] = 0;
}

static void test_every_route_documented(void **state)
{
    (void)state;
    json_t *paths = json_object_get(doc, "paths");
    assert_non_null(paths);
    for (int i = 0; i < api_nroutes; i++) {
        json_t *p = json_object_get(paths, api_routes[i].pattern);
        if (!p) fprintf(stderr, "missing in openapi.json: %s\n", api_routes[i].pattern);
        assert_non_null(p);
        char m[16];
        lower(api_routes[i].method, m, sizeof m);
        if (!json_object_get(p, m)) fprintf(stderr, "missing in openapi.json: %s %s\n", m, api_routes[i].pattern);
        assert_non_null(json_object_get(p, m));
    }
}

static void test_every_documented_operation_routed(void **state)
{
    (void)state;
    const char *path;
    json_t *item;
    int ops = 0;
    json_object_foreach(json_object_get(doc, "paths"), path, item)
    {
        const char *m;
        json_t *op;
        json_object_foreach(item, m, op)
        {
            static const char *verbs[] = {"get", "post", "put", "delete", "patch", "head", "options"};
            int verb = 0;
            for (size_t k = 0; k < sizeof verbs / sizeof verbs[0]; k++)
                if (!strcmp(m, verbs[k])) verb = 1;
            if (!verb) continue;
            ops++;
            int found = 0;
            for (int i = 0; i < api_nroutes; i++) {
                char lm[16];
                lower(api_routes[i].method, lm, sizeof lm);
                if (!strcmp(api_routes[i].pattern, path) && !strcmp(lm, m)) found = 1;
            }
            if (!found) fprintf(stderr, "documented but not routed: %s %s\n", m, path);
            assert_true(found);
        }
    }
    assert_int_equal(ops, api_nroutes);
}

static void test_writes_need_auth_in_doc(void **state)
{
    (void)state;
    for (int i = 0; i < api_nroutes; i++) {
        if (!(api_routes[i].flags & API_WRITES)) continue;
        char m[16];
        lower(api_routes[i].method, m, sizeof m);
        json_t *op = json_object_get(json_object_get(json_object_get(doc, "paths"), api_routes[i].pattern), m);
        json_t *sec = json_object_get(op, "security");
        if (!sec) sec = json_object_get(doc, "security");
        assert_non_null(sec);
    }
}

static void test_matching(void **state)
{
    (void)state;
    char id[64], allow[64];
    int known;
    const api_route *r = api_route_match("GET", "/models/42/compare", id, sizeof id, &known, allow, sizeof allow);
    assert_non_null(r);
    assert_string_equal(r->pattern, "/models/{id}/compare");
    assert_string_equal(id, "42");
    r = api_route_match("DELETE", "/jobs/7", id, sizeof id, &known, allow, sizeof allow);
    assert_non_null(r);
    assert_string_equal(id, "7");
    r = api_route_match("PATCH", "/jobs/7", id, sizeof id, &known, allow, sizeof allow);
    assert_null(r);
    assert_int_equal(known, 1);
    assert_string_equal(allow, "GET, DELETE");
    r = api_route_match("GET", "/jobs/7/nothing", id, sizeof id, &known, allow, sizeof allow);
    assert_null(r);
    assert_int_equal(known, 0);
    r = api_route_match("GET", "/models/", id, sizeof id, &known, allow, sizeof allow);
    assert_null(r); /* an empty {id} is no id */
}

static void test_query(void **state)
{
    (void)state;
    char v[32];
    assert_int_equal(api_query_get("dataset=12&limit=5", "limit", v, sizeof v), 1);
    assert_string_equal(v, "5");
    assert_int_equal(api_query_get("dataset=12&limit=5", "dataset", v, sizeof v), 1);
    assert_string_equal(v, "12");
    assert_int_equal(api_query_get("name=a%20b+c", "name", v, sizeof v), 1);
    assert_string_equal(v, "a b c");
    assert_int_equal(api_query_get("xlimit=5", "limit", v, sizeof v), 0);
    assert_int_equal(api_query_get(NULL, "limit", v, sizeof v), 0);
}

static void test_callback_hosts(void **state)
{
    (void)state;
    const char *allow = "hooks.example.org, 127.0.0.1:9000";
    assert_true(api_host_allowed("https://hooks.example.org/frame/done", allow));
    assert_true(api_host_allowed("http://127.0.0.1:9000/x", allow));
    assert_false(api_host_allowed("http://evil.example/x", allow));
    assert_false(api_host_allowed("http://127.0.0.1@evil.example/x", allow));
    assert_false(api_host_allowed("http://hooks.example.org.evil.example/", allow));
    assert_false(api_host_allowed("http://127.0.0.1/x", ""));
    assert_false(api_host_allowed("not a url", allow));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_route_documented),
        cmocka_unit_test(test_every_documented_operation_routed),
        cmocka_unit_test(test_writes_need_auth_in_doc),
        cmocka_unit_test(test_matching),
        cmocka_unit_test(test_query),
        cmocka_unit_test(test_callback_hosts),
    };
    return cmocka_run_group_tests_name("api_routes", tests, setup, teardown);
}
