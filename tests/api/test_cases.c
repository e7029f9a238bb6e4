/* test_cases.c — data-driven API tests (curl's tests/data, jq's .test files):
 * each JSON file of tests/api/cases holds a request and the expected status and
 * fields; the runner calls api_dispatch directly on a temporary store. Keys
 * of "expect": status, content_type, field (the problem's field), and
 * "json" — an object of "path": value, where path is dot/bracket notation
 * into the response ("observers[0].metrics.oaspl_db"); a value may be
 * {"min": x, "max": y} for a numeric range, or {"len": n} for an array. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

/* Follows "a.b[2].c" into j. */
static json_t *lookup(json_t *j, const char *path)
{
    char key[128];
    const char *p = path;
    while (j && *p) {
        if (*p == '.') p++;
        if (*p == '[') {
            char *end;
            long i = strtol(p + 1, &end, 10);
            j = json_array_get(j, (size_t)i);
            p = *end == ']' ? end + 1 : end;
            continue;
        }
        size_t n = strcspn(p, ".[");
        snprintf(key, sizeof key, "%.*s", (int)n, p);
        j = json_object_get(j, key);
        p += n;
    }
    return j;
}

static int check_value(json_t *got, json_t *want, const char *where)
{
    if (json_is_object(want) && (json_object_get(want, "min") || json_object_get(want, "max"))) {
        double x = json_number_value(got);
        json_t *lo = json_object_get(want, "min"), *hi = json_object_get(want, "max");
        if (!json_is_number(got) || (lo && x < json_number_value(lo)) || (hi && x > json_number_value(hi))) {
            fprintf(stderr, "%s: %g not in range\n", where, x);
            return 0;
        }
        return 1;
    }
    if (json_is_object(want) && json_object_get(want, "len")) {
        size_t n = (size_t)json_integer_value(json_object_get(want, "len"));
        if (!json_is_array(got) || json_array_size(got) != n) {
            fprintf(stderr, "%s: array length %zu, want %zu\n", where, json_array_size(got), n);
            return 0;
        }
        return 1;
    }
    if (json_is_number(want) && json_is_number(got))
        return fabs(json_number_value(want) - json_number_value(got)) <= 1e-9 * (1 + fabs(json_number_value(want)));
    if (!json_equal(got, want)) {
        char *g = got ? json_dumps(got, JSON_ENCODE_ANY) : NULL;
        fprintf(stderr, "%s: got %s\n", where, g ? g : "(missing)");
        free(g);
        return 0;
    }
    return 1;
}

static int run_case(const char *file)
{
    json_error_t e;
    json_t *c = json_load_file(file, JSON_REJECT_DUPLICATES, &e);
    if (!c) {
        fprintf(stderr, "%s: %s\n", file, e.text);
        return 0;
    }
    json_t *rq = json_object_get(c, "request"), *ex = json_object_get(c, "expect");
    api_request req = {0};
    req.method = json_string_value(json_object_get(rq, "method"));
    char path[512];
    snprintf(path, sizeof path, "%s", json_string_value(json_object_get(rq, "path")));
    char *q = strchr(path, '?');
    if (q) *q++ = 0;
    req.path = path;
    req.query = q;
    char *body = NULL;
    if (json_object_get(rq, "body"))
        body = json_dumps(json_object_get(rq, "body"), JSON_COMPACT);
    else if (json_object_get(rq, "body_text"))
        body = strdup(json_string_value(json_object_get(rq, "body_text")));
    req.raw_body = body;
    req.raw_len = body ? strlen(body) : 0;
    req.content_type = json_string_value(json_object_get(rq, "content_type"));
    if (!req.content_type) req.content_type = "application/json";
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    int ok = 1;
    long want = (long)json_integer_value(json_object_get(ex, "status"));
    if (res.status != want) {
        char *b = res.json ? json_dumps(res.json, JSON_COMPACT) : NULL;
        fprintf(stderr, "%s: status %d, want %ld: %.400s\n", file, res.status, want, b ? b : "");
        free(b);
        ok = 0;
    }
    const char *ct = json_string_value(json_object_get(ex, "content_type"));
    if (ct && strcmp(ct, api_response_content_type(&res)) != 0) {
        fprintf(stderr, "%s: content type %s\n", file, api_response_content_type(&res));
        ok = 0;
    }
    json_t *field = json_object_get(ex, "field");
    if (field && !check_value(json_object_get(res.json, "field"), field, file)) ok = 0;
    const char *k;
    json_t *v;
    json_object_foreach(json_object_get(ex, "json"), k, v)
    {
        char where[600];
        snprintf(where, sizeof where, "%s: %s", file, k);
        if (!check_value(lookup(res.json, k), v, where)) ok = 0;
    }
    free(body);
    api_response_clear(&res);
    json_decref(c);
    return ok;
}

static void test_cases(void **state)
{
    (void)state;
    DIR *d = opendir("tests/api/cases");
    assert_non_null(d);
    struct dirent *de;
    int n = 0, failed = 0;
    char names[256][128];
    while ((de = readdir(d)) && n < 256)
        if (strstr(de->d_name, ".json") && strlen(de->d_name) < sizeof names[0]) strcpy(names[n++], de->d_name);
    closedir(d);
    for (int i = 0; i < n; i++) {
        char file[160];
        if (snprintf(file, sizeof file, "tests/api/cases/%s", names[i]) >= (int)sizeof file) continue;
        int ok = run_case(file);
        printf("  %s %s\n", ok ? "ok  " : "FAIL", names[i]);
        failed += !ok;
    }
    assert_true(n >= 10);
    assert_int_equal(failed, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_cases)};
    return cmocka_run_group_tests_name("api_cases", tests, setup, teardown);
}
