/* test_limits.c — what issue 19's probing found in the request parsers, on
 * the JSON API without HTTP (api_dispatch) over a temporary seeded store:
 * requests beyond the work and memory budget are refused with 422 naming a
 * field and stating the asked amount and the limit, before anything large
 * is allocated (the process's peak RSS stays small); parameters outside
 * the bounds GET /effects publishes are refused in /timehistory, /hemisphere,
 * /predict and /identify; misspelt top-level fields are refused; path ids
 * are digits only; a hemisphere name must be UTF-8; CSV datasets are split
 * field by field with every line counted; the hemisphere answers say which
 * radius they use and why. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#include "api/api.h"
#include "api/compute.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

#define ROTOR                                                                                   \
    "\"rotor\":{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}"
#define COND "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}"

static api_response call(const char *method, const char *path, const char *query, const char *body, size_t len,
                         const char *content_type)
{
    api_request rq = {.method = method,
                      .path = path,
                      .query = query,
                      .raw_body = body,
                      .raw_len = body ? (len ? len : strlen(body)) : 0,
                      .content_type = content_type};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    return res;
}

static api_response post(const char *path, const char *body) { return call("POST", path, NULL, body, 0, NULL); }

static const char *field_of(const api_response *r) { return json_string_value(json_object_get(r->json, "field")); }
static const char *detail_of(const api_response *r)
{
    const char *d = json_string_value(json_object_get(r->json, "detail"));
    return d ? d : "";
}

/* A 422 naming field whose detail holds every one of the NULL-terminated words. */
static void refused(api_response *r, const char *field, ...)
{
    if (r->status != 422 || !field_of(r) || strcmp(field_of(r), field))
        fail_msg("expected 422 naming %s, got %d %s: %s", field, r->status, field_of(r) ? field_of(r) : "(none)",
                 detail_of(r));
    va_list ap;
    va_start(ap, field);
    for (const char *w = va_arg(ap, const char *); w; w = va_arg(ap, const char *))
        if (!strstr(detail_of(r), w)) fail_msg("detail \"%s\" lacks \"%s\"", detail_of(r), w);
    va_end(ap);
    api_response_clear(r);
}

static long peak_rss_kib(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

/* A JSON array of n observers on a 3 m circle. */
static char *observers(int n)
{
    size_t cap = (size_t)n * 64 + 16, k = 0;
    char *s = malloc(cap);
    k += (size_t)snprintf(s + k, cap - k, "[");
    for (int i = 0; i < n; i++)
        k += (size_t)snprintf(s + k, cap - k, "%s{\"azimuth_deg\":%d,\"elevation_deg\":30,\"radius_m\":3}",
                              i ? "," : "", i % 360);
    snprintf(s + k, cap - k, "]");
    return s;
}

/* Issue 19, "what probing found" 2 and 3: the requests that ran for hours or
 * took gigabytes are refused, quickly and without the memory. */
static void test_budget_refusals(void **state)
{
    (void)state;
    char limit[32];
    snprintf(limit, sizeof limit, "%ld", COMPUTE_WORK_BUDGET);
    long rss0 = peak_rss_kib();
    /* 720 x 181 directions x 16384 samples = 2.1e9 observer-samples: hours */
    api_response r = post("/hemisphere", "{" ROTOR "," COND ",\"azimuth_step_deg\":0.5,\"elevation_step_deg\":0.5,"
                                         "\"elevation_min_deg\":-90,\"elevation_max_deg\":90,\"samples\":16384}");
    refused(&r, "azimuth_step_deg", "720 azimuths x 361 elevations", "16384 samples", limit, NULL);
    /* the same at the grid default of 512 samples is still too much: the grid is named, not the samples */
    r = post("/hemisphere", "{" ROTOR "," COND ",\"azimuth_step_deg\":0.5,\"elevation_step_deg\":1}");
    refused(&r, "azimuth_step_deg", limit, NULL);
    /* a fine-enough grid with too many samples: samples is the field to reduce */
    r = post("/hemisphere", "{" ROTOR "," COND ",\"azimuth_step_deg\":2,\"elevation_step_deg\":2,\"samples\":16384}");
    refused(&r, "samples", "16384 samples", limit, NULL);
    /* aam-netcdf, both halves at 0.5 deg: the 259,920 x 8,193 array of harmonics */
    r = post("/hemisphere", "{" ROTOR "," COND ",\"format\":\"aam-netcdf\",\"interchange\":{\"upper_hemisphere\":true},"
                            "\"azimuth_step_deg\":0.5,\"elevation_step_deg\":0.5,\"samples\":16384}");
    refused(&r, "azimuth_step_deg", "observer-samples", NULL);
    /* /timehistory: 1024 observers x 16384 samples (a 62 KB request, over 3 GB before) */
    char *obs = observers(1024);
    size_t n = strlen(obs) + 512;
    char *body = malloc(n);
    snprintf(body, n, "{" ROTOR "," COND ",\"samples\":16384,\"observers\":%s}", obs);
    r = post("/timehistory", body);
    refused(&r, "observers", "1024 observers x 16384 samples", "at most 512 MiB", NULL);
    free(obs), free(body);
    /* 4096 observers (the most there may be) x 16384 samples: beyond the work */
    obs = observers(4096);
    n = strlen(obs) + 512;
    body = malloc(n);
    snprintf(body, n, "{" ROTOR "," COND ",\"samples\":16384,\"observers\":%s}", obs);
    r = post("/timehistory", body);
    refused(&r, "observers", "4096 observers x 16384 samples", limit, NULL);
    /* within the work, beyond the memory: 256 observers x 16384 samples (1.36 GB RSS before) */
    free(obs), free(body);
    obs = observers(256);
    n = strlen(obs) + 512;
    body = malloc(n);
    snprintf(body, n, "{" ROTOR "," COND ",\"samples\":16384,\"observers\":%s}", obs);
    r = post("/timehistory", body);
    refused(&r, "observers", "MiB", "at most 512 MiB", NULL);
    free(body);
    /* /predict at observers and on a grid: the same budget, before any estimation */
    n = strlen(obs) + 512;
    body = malloc(n);
    snprintf(body, n, "{\"model_id\":1," COND ",\"samples\":16384,\"observers\":%s}", obs);
    r = post("/predict", body);
    refused(&r, "observers", "MiB", NULL);
    free(obs), free(body);
    r = post("/predict", "{\"model_id\":1," COND ",\"azimuth_step_deg\":0.5,\"elevation_step_deg\":0.5,"
                         "\"elevation_min_deg\":-90,\"samples\":16384}");
    refused(&r, "azimuth_step_deg", limit, NULL);
    long grown = peak_rss_kib() - rss0;
    printf("  peak RSS grew by %ld KiB over 9 refused requests\n", grown);
    assert_true(grown < 64 * 1024);
}

/* A request within the budget is answered as before. */
static void test_within_budget(void **state)
{
    (void)state;
    api_response r = post("/hemisphere", "{" ROTOR "," COND ",\"azimuth_step_deg\":30,\"elevation_step_deg\":30,"
                                         "\"samples\":64}");
    assert_int_equal(r.status, 200);
    api_response_clear(&r);
}

/* The bounds of parameter name in GET /effects. */
static void effects_bounds(const char *name, double *lo, double *hi)
{
    api_response r = call("GET", "/effects", NULL, NULL, 0, NULL);
    assert_int_equal(r.status, 200);
    char *text = json_dumps(r.json, JSON_COMPACT);
    /* find {"name": name, ..., "min": lo, "max": hi} anywhere in the catalogue */
    json_t *stack[64];
    int sp = 0, found = 0;
    stack[sp++] = r.json;
    while (sp && !found) {
        json_t *x = stack[--sp];
        if (json_is_object(x)) {
            const char *nm = json_string_value(json_object_get(x, "name"));
            if (nm && !strcmp(nm, name) && json_object_get(x, "min") && json_object_get(x, "max")) {
                *lo = json_number_value(json_object_get(x, "min"));
                *hi = json_number_value(json_object_get(x, "max"));
                found = 1;
                break;
            }
            const char *k;
            json_t *v;
            json_object_foreach(x, k, v) if (sp < 64 && (json_is_object(v) || json_is_array(v))) stack[sp++] = v;
        } else if (json_is_array(x)) {
            size_t i;
            json_t *v;
            json_array_foreach(x, i, v) if (sp < 64 && (json_is_object(v) || json_is_array(v))) stack[sp++] = v;
        }
    }
    free(text);
    api_response_clear(&r);
    if (!found) fail_msg("GET /effects has no bounds for %s", name);
}

/* Issue 19, probing 6: gamma0 1e308 and T0 1e300 gave a malformed 200. */
static void test_params_bounds(void **state)
{
    (void)state;
    double lo, hi;
    char b[512];
    effects_bounds("gamma0", &lo, &hi);
    snprintf(b, sizeof b, "[%g, %g]", lo, hi);
    api_response r = post("/timehistory", "{" ROTOR "," COND ",\"samples\":64,\"params\":{\"gamma0\":1e308},"
                                          "\"observers\":[{\"azimuth_deg\":0,\"elevation_deg\":30,\"radius_m\":3}]}");
    refused(&r, "params.gamma0", b, NULL);
    effects_bounds("T0", &lo, &hi);
    snprintf(b, sizeof b, "[%g, %g]", lo, hi);
    r = post("/timehistory", "{" ROTOR "," COND ",\"samples\":64,\"params\":{\"T0\":1e300},"
                             "\"observers\":[{\"azimuth_deg\":0,\"elevation_deg\":30,\"radius_m\":3}]}");
    refused(&r, "params.T0", b, NULL);
    r = post("/hemisphere", "{" ROTOR "," COND ",\"samples\":64,\"params\":{\"T0\":-1}}");
    refused(&r, "params.T0", b, NULL);
    /* /identify starts no job with it */
    effects_bounds("gamma0", &lo, &hi);
    snprintf(b, sizeof b, "[%g, %g]", lo, hi);
    r = post("/identify", "{\"dataset_id\":1,\"params\":{\"gamma0\":1e308}}");
    refused(&r, "params.gamma0", b, NULL);
    /* the bounds themselves are accepted */
    snprintf(b, sizeof b,
             "{" ROTOR "," COND ",\"samples\":64,\"params\":{\"gamma0\":%.17g},\"azimuth_step_deg\":90,"
             "\"elevation_step_deg\":90}",
             hi);
    r = post("/hemisphere", b);
    assert_int_equal(r.status, 200);
    api_response_clear(&r);
}

/* Issue 19, probing 10: misspelt top-level fields were ignored. */
static void test_unknown_fields(void **state)
{
    (void)state;
    api_response r = post("/timehistory", "{" ROTOR "," COND ",\"sampels\":64,"
                                          "\"observers\":[{\"azimuth_deg\":0,\"elevation_deg\":30,\"radius_m\":3}]}");
    refused(&r, "sampels", "unknown field", NULL);
    r = post("/hemisphere", "{" ROTOR "," COND ",\"azimuth_step\":30}");
    refused(&r, "azimuth_step", "unknown field", NULL);
    r = post("/hemisphere", "{\"method\":\"conventional\",\"hemispheres\":[1,2],\"parameters\":\"mu\"," COND "}");
    refused(&r, "parameters", "unknown field", NULL);
}

/* Issue 19, probing 12: /models/+1 and /models/%201 answered model 1. */
static void test_strict_ids(void **state)
{
    (void)state;
    api_response r = call("GET", "/models/1", NULL, NULL, 0, NULL);
    assert_int_equal(r.status, 200);
    api_response_clear(&r);
    /* "+1", " 1" (%201 decoded), "1 ", "0x1", an overflow, a negative number */
    const char *bad[] = {"/models/+1",
                         "/models/ 1",
                         "/models/1 ",
                         "/models/0x1",
                         "/models/-1",
                         "/datasets/+1",
                         "/jobs/ 1",
                         "/hemispheres/+1",
                         "/models/0",
                         "/models/1e0",
                         "/models/99999999999999999999",
                         "/models/+1/history"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        r = call("GET", bad[i], NULL, NULL, 0, NULL);
        if (r.status != 404 && r.status != 400) fail_msg("%s answered %d", bad[i], r.status);
        assert_string_equal(api_response_content_type(&r), "application/problem+json");
        api_response_clear(&r);
    }
}

/* A norah2-hem file the service writes, to import. */
static char *hem_file(size_t *len)
{
    api_response r = post("/hemisphere", "{" ROTOR "," COND ",\"samples\":64,\"format\":\"norah2-hem\","
                                         "\"azimuth_step_deg\":30,\"elevation_step_deg\":30}");
    assert_int_equal(r.status, 200);
    assert_non_null(r.text);
    char *t = r.text;
    *len = r.text_len;
    r.text = NULL;
    api_response_clear(&r);
    return t;
}

static int listed(const char *name)
{
    api_response r = call("GET", "/hemispheres", "limit=1000", NULL, 0, NULL);
    assert_int_equal(r.status, 200);
    json_t *items = json_is_array(r.json) ? r.json : json_object_get(r.json, "items");
    if (!items) items = json_object_get(r.json, "hemispheres");
    size_t i;
    json_t *v;
    int hit = 0;
    json_array_foreach(items, i, v) hit += !strcmp(json_string_value(json_object_get(v, "name")) ?: "", name);
    api_response_clear(&r);
    return hit;
}

/* Issue 19, probing 7: ?name=%FF%FE gave 201 with an empty body. */
static void test_utf8_names(void **state)
{
    (void)state;
    size_t len;
    char *hem = hem_file(&len);
    api_response r = call("POST", "/hemispheres", "name=%FF%FE", hem, len, "text/plain");
    refused(&r, "name", "UTF-8", NULL);
    r = call("POST", "/hemispheres", "name=ok%C0%AF", hem, len, "text/plain"); /* an overlong '/' */
    refused(&r, "name", "UTF-8", NULL);
    r = call("POST", "/hemispheres", "name=caf%C3%A9%20%E2%80%94%20%C2%B5Pa", hem, len, "text/plain");
    assert_int_equal(r.status, 201);
    assert_string_equal(json_string_value(json_object_get(r.json, "name")), "caf\xc3\xa9 \xe2\x80\x94 \xc2\xb5Pa");
    api_response_clear(&r);
    assert_int_equal(listed("caf\xc3\xa9 \xe2\x80\x94 \xc2\xb5Pa"), 1);
    free(hem);
    /* the validator itself on RFC 3629's cases */
    assert_true(api_utf8_valid("a\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80", 10));
    assert_false(api_utf8_valid("\xed\xa0\x80", 3));     /* a surrogate */
    assert_false(api_utf8_valid("\xf4\x90\x80\x80", 4)); /* above U+10FFFF */
    assert_false(api_utf8_valid("\xe2\x82", 2));         /* cut short */
    assert_false(api_utf8_valid("a\0b", 3));             /* a NUL */
}

/* The CSV dataset of tests/api/cases/datasets_csv.json, as text. */
static char *csv_case(void)
{
    json_error_t e;
    json_t *c = json_load_file("tests/api/cases/datasets_csv.json", 0, &e);
    assert_non_null(c);
    char *t = strdup(json_string_value(json_object_get(json_object_get(c, "request"), "body_text")));
    json_decref(c);
    return t;
}

/* text with the first occurrence of from replaced by to. */
static char *replace(const char *text, const char *from, const char *to)
{
    const char *at = strstr(text, from);
    assert_non_null(at);
    size_t n = strlen(text) - strlen(from) + strlen(to) + 1;
    char *s = malloc(n);
    snprintf(s, n, "%.*s%s%s", (int)(at - text), text, to, at + strlen(from));
    return s;
}

static int line_of(const char *text, const char *what)
{
    const char *at = strstr(text, what);
    int l = 1;
    for (const char *p = text; p < at; p++) l += *p == '\n';
    return l;
}

/* Issue 19, parsing: strtok_r(",") took "1,,2" for two columns and blank lines went uncounted. */
static void test_csv_fields_and_lines(void **state)
{
    (void)state;
    char *csv = csv_case();
    api_response r = call("POST", "/datasets", NULL, csv, 0, "text/csv");
    assert_int_equal(r.status, 201); /* the case as it is */
    api_response_clear(&r);
    char want[64];
    /* an empty field between two numbers: refused at its line and column, not shifted */
    char *t = replace(csv, "\n0.938039,1.50082\n", "\n0.938039,,1.50082\n");
    r = call("POST", "/datasets", NULL, t, 0, "text/csv");
    snprintf(want, sizeof want, "line %d, column 2: empty field", line_of(t, "0.938039,,"));
    refused(&r, "csv", want, NULL);
    free(t);
    /* a leading empty field in a two-column file */
    t = replace(csv, "\n0.938039,1.50082\n", "\n,1.50082\n");
    r = call("POST", "/datasets", NULL, t, 0, "text/csv");
    snprintf(want, sizeof want, "line %d, column 1: empty field", line_of(t, "\n,1.50082") + 1);
    refused(&r, "csv", want, NULL);
    free(t);
    /* three blank lines above a bad number: its line number counts them */
    t = replace(csv, "\n1.48064,2.45391\n", "\n\n\n\n1.48064,x\n");
    r = call("POST", "/datasets", NULL, t, 0, "text/csv");
    snprintf(want, sizeof want, "line %d, column 2", line_of(t, "1.48064,x"));
    refused(&r, "csv", want, "not a number", NULL);
    free(t);
    /* invalid UTF-8 in a name */
    t = replace(csv, "# name: OLS baseline from CSV", "# name: OLS \xff baseline");
    r = call("POST", "/datasets", NULL, t, 0, "text/csv");
    refused(&r, "csv", "line 1 is not valid UTF-8", NULL);
    free(t);
    free(csv);
}

/* Issue 19, legibility: the hemisphere CSV says what it holds; each answer which radius and why. */
static void test_hemisphere_metadata(void **state)
{
    (void)state;
    api_response r = post("/hemisphere", "{" ROTOR "," COND ",\"samples\":64,\"format\":\"csv\",\"metric\":\"oaspl\","
                                         "\"azimuth_step_deg\":90,\"elevation_step_deg\":45}");
    assert_int_equal(r.status, 200);
    assert_non_null(r.text);
    /* ten rotor radii: 9.57 m */
    assert_non_null(strstr(r.text, "metric oaspl in dB re 20 \xc2\xb5Pa"));
    assert_non_null(strstr(r.text, "# radius_m: 9.57 (the default, 10 rotor radii: radius_m not given)"));
    assert_non_null(strstr(r.text, "# condition: {\"mu\":0.164"));
    /* the comment block comes first, then the grid's header row */
    assert_true(r.text[0] == '#');
    assert_non_null(strstr(r.text, "\nelevation_deg,0,90,180,270\n"));
    api_response_clear(&r);
    r = post("/hemisphere", "{" ROTOR "," COND ",\"samples\":64,\"radius_m\":20,\"azimuth_step_deg\":90,"
                            "\"elevation_step_deg\":45}");
    assert_int_equal(r.status, 200);
    assert_string_equal(json_string_value(json_object_get(r.json, "radius_source")), "radius_m of the request");
    api_response_clear(&r);
    /* bands-csv states its radius label with the reason */
    r = post("/hemisphere", "{" ROTOR "," COND ",\"samples\":64,\"format\":\"bands-csv\",\"azimuth_step_deg\":90,"
                            "\"elevation_step_deg\":45}");
    assert_int_equal(r.status, 200);
    assert_non_null(strstr(r.text, "bands-csv keeps the evaluated radius"));
    api_response_clear(&r);
}

/* Issue 19, "what probing found" 3: a 63 MiB /process body of zeros parsed
 * into 32 million JSON integers, 1.3 GB, before any handler saw it. The
 * parse stops at the body budget (413 naming body); a body of real samples
 * (~9 bytes a number) of the same order parses and reaches validation. */
static void test_parse_budget(void **state)
{
    (void)state;
    size_t n = (size_t)63 << 20, k = 0;
    char *body = malloc(n + 64);
    assert_non_null(body);
    k += (size_t)sprintf(body, "{\"microphones\":[{\"pressure_pa\":[0");
    while (k + 8 < n) body[k++] = ',', body[k++] = '0';
    k += (size_t)sprintf(body + k, "]}]}");
    long rss0 = peak_rss_kib();
    api_response r = call("POST", "/process", NULL, body, k, "application/json");
    printf("  63 MiB of zeros: %d %s; peak RSS grew by %ld MiB\n", r.status, detail_of(&r),
           (peak_rss_kib() - rss0) >> 10);
    assert_int_equal(r.status, 413);
    assert_string_equal(field_of(&r), "body");
    assert_non_null(strstr(detail_of(&r), "768 MiB"));
    api_response_clear(&r);
    /* 16 MiB of measured-looking samples: parsed, then refused by validation (no rotor), not by the budget */
    n = (size_t)16 << 20, k = 0;
    k += (size_t)sprintf(body, "{\"microphones\":[{\"pressure_pa\":[0.0123456");
    while (k + 16 < n) k += (size_t)sprintf(body + k, ",-0.012345");
    k += (size_t)sprintf(body + k, "]}]}");
    r = call("POST", "/process", NULL, body, k, "application/json");
    assert_int_equal(r.status, 422);
    api_response_clear(&r);
    free(body);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_budget_refusals),     cmocka_unit_test(test_parse_budget),
        cmocka_unit_test(test_within_budget),       cmocka_unit_test(test_params_bounds),
        cmocka_unit_test(test_unknown_fields),      cmocka_unit_test(test_strict_ids),
        cmocka_unit_test(test_utf8_names),          cmocka_unit_test(test_csv_fields_and_lines),
        cmocka_unit_test(test_hemisphere_metadata),
    };
    return cmocka_run_group_tests_name("api_limits", tests, setup, teardown);
}
