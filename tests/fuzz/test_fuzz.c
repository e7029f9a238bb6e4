/* test_fuzz.c — a bounded mutational fuzzer of the request parsers (issue
 * 19): the JSON API without HTTP (api_dispatch) on a temporary seeded store,
 * fed with mutations of the example requests (the files of tests/api/cases,
 * examples/ and a few of every route's bodies written here): bytes
 * flipped, inserted, deleted, duplicated; JSON values replaced by extreme
 * ones (1e308, -1, "", null, deep or long arrays, invalid UTF-8), members
 * dropped, added or misspelt; paths with odd ids ("+1", " 1", 0x1, an
 * overflow), methods and media types swapped, query strings with
 * percent-escapes. Every answer must be a status the API gives (never 500)
 * and, from 400 up, a problem document (type, title, status equal to the
 * answer's, detail) as application/problem+json; a success must carry its
 * body. A crash, a sanitizer report (make test-asan) or a leak fails the
 * run.
 *
 * Bounded: FUZZ_ITERATIONS requests (default 3000) and at most FUZZ_SECONDS
 * (default 45; 0: no limit) — `make fuzz` runs a long one. FUZZ_SEED picks
 * the sequence (default 19), so a failure is reproduced by the same seed
 * and count. The work budget of one request is lowered for the run
 * (compute_budget_set) so that a mutation asking for more samples is
 * refused rather than computed for seconds; the budget's own checks are
 * tested in tests/api/test_limits.c. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api.h"
#include "api/compute.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

/* ---- the seeds ---- */

typedef struct {
    char method[8];
    char *path, *query, *body, *ctype;
    size_t len;
    int weight; /* relative chance of being picked */
} seed;

enum { MAX_SEEDS = 128, MAX_BODY = 4 << 20 };
static seed seeds[MAX_SEEDS];
static int nseeds, total_weight;

static void add_seed(const char *method, const char *target, const char *body, size_t len, const char *ctype,
                     int weight)
{
    if (nseeds >= MAX_SEEDS) return;
    seed *s = &seeds[nseeds++];
    snprintf(s->method, sizeof s->method, "%s", method);
    const char *q = strchr(target, '?');
    s->path = q ? strndup(target, (size_t)(q - target)) : strdup(target);
    s->query = q ? strdup(q + 1) : NULL;
    s->body = body ? malloc(len + 1) : NULL;
    if (body) memcpy(s->body, body, len), s->body[len] = 0;
    s->len = body ? len : 0;
    s->ctype = ctype ? strdup(ctype) : NULL;
    s->weight = weight;
    total_weight += weight;
}

static void load_cases(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t n = strlen(e->d_name);
        if (n < 6 || strcmp(e->d_name + n - 5, ".json")) continue;
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        json_error_t err;
        json_t *c = json_load_file(path, 0, &err);
        json_t *r = json_object_get(c, "request");
        const char *m = json_string_value(json_object_get(r, "method")),
                   *p = json_string_value(json_object_get(r, "path"));
        if (!m || !p) {
            json_decref(c);
            continue;
        }
        const char *text = json_string_value(json_object_get(r, "body_text"));
        char *dumped = json_object_get(r, "body") ? json_dumps(json_object_get(r, "body"), JSON_COMPACT) : NULL;
        const char *body = text ? text : dumped;
        add_seed(m, p, body, body ? strlen(body) : 0, json_string_value(json_object_get(r, "content_type")), 4);
        free(dumped);
        json_decref(c);
    }
    closedir(d);
}

static void load_file_seed(const char *method, const char *path, const char *file, int weight)
{
    FILE *f = fopen(file, "rb");
    if (!f) return;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    size_t got = fread(b, 1, (size_t)n, f);
    fclose(f);
    add_seed(method, path, b, got, "application/json", weight);
    free(b);
}

#define ROTOR                                                                                   \
    "\"rotor\":{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}"
#define COND "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}"

/* Bodies of the routes the cases do not cover, written small. */
static void builtin_seeds(void)
{
    static const struct {
        const char *m, *p, *body, *ct;
    } b[] = {
        {"POST", "/hemisphere",
         "{" ROTOR "," COND
         ",\"samples\":64,\"azimuth_step_deg\":45,\"elevation_step_deg\":45,\"format\":\"aam-netcdf\","
         "\"interchange\":{\"upper_hemisphere\":true,\"absorption\":false}}",
         NULL},
        {"POST", "/hemisphere",
         "{" ROTOR "," COND
         ",\"samples\":64,\"azimuth_step_deg\":45,\"elevation_step_deg\":45,\"format\":\"norah2-hem\"}",
         NULL},
        {"POST", "/hemisphere",
         "{" ROTOR "," COND
         ",\"samples\":64,\"azimuth_step_deg\":45,\"elevation_step_deg\":45,\"format\":\"bands-csv\","
         "\"params\":{\"gamma0\":1.2,\"T1c\":0.1},\"effects\":{\"ground_reflection\":true}}",
         NULL},
        {"POST", "/hemisphere",
         "{\"method\":\"conventional\",\"hemispheres\":[1,2],\"parameter\":\"mu\",\"metric\":\"oaspl\"," COND
         ",\"azimuth_step_deg\":45,\"elevation_step_deg\":45}",
         NULL},
        {"POST", "/timehistory",
         "{\"model_id\":1," COND ",\"samples\":64,\"pareto_t\":0.5,\"include\":[\"harmonics\",\"section_loads\"],"
         "\"options\":{\"spanwise\":8,\"thickness_model\":\"compact\"},"
         "\"observers\":[{\"x_m\":1,\"y_m\":2,\"z_m\":-1,\"label\":\"m\\u00e9\"}]}",
         NULL},
        {"POST", "/predict",
         "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30,\"mass_kg\":1450,\"rotor_rpm\":394,\"flight_path_deg\":-6},"
         "\"samples\":64,\"estimator\":\"nearest\",\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,"
         "\"radius_m\":30}]}",
         NULL},
        {"POST", "/identify",
         "{\"dataset_id\":1,\"mode\":\"shared\",\"samples\":64,\"seed\":3,\"swarm\":{\"particles\":8,\"iterations\":2},"
         "\"params\":{\"gamma0\":1.1},\"effects\":{\"bvi\":true},\"name\":\"fuzz\"}",
         NULL},
        {"POST", "/models/combine", "{\"wind_tunnel_model_id\":1,\"flight_test_model_id\":2,\"name\":\"c\"}", NULL},
        {"POST", "/datasets", "{\"hemisphere_id\":1," COND ",\"name\":\"from a sphere\"}", NULL},
        {"GET", "/models/1/history", NULL, NULL},
        {"GET", "/jobs?state=queued&limit=5&offset=0", NULL, NULL},
        {"GET", "/hemispheres/1?grid=frame&radius_m=30&azimuth_step_deg=30&elevation_step_deg=30", NULL, NULL},
        {"GET", "/datasets?limit=2", NULL, NULL},
        {"DELETE", "/jobs/1", NULL, NULL},
    };
    for (size_t i = 0; i < sizeof b / sizeof b[0]; i++)
        add_seed(b[i].m, b[i].p, b[i].body, b[i].body ? strlen(b[i].body) : 0, b[i].ct, 4);
    /* a measured hemisphere to import, written by the service itself */
    api_request rq = {.method = "POST", .path = "/hemisphere"};
    const char *hb = "{" ROTOR "," COND ",\"samples\":64,\"azimuth_step_deg\":45,\"elevation_step_deg\":30,"
                     "\"format\":\"norah2-hem\"}";
    rq.raw_body = hb, rq.raw_len = strlen(hb);
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    if (res.status == 200 && res.text) {
        add_seed("POST", "/hemispheres?name=fuzz&mu=0.1&mach_hover=0.6&ct=0.005&lambda=0.01", res.text, res.text_len,
                 "text/plain", 4);
        api_request im = {.method = "POST",
                          .path = "/hemispheres",
                          .query = "name=one",
                          .raw_body = res.text,
                          .raw_len = res.text_len,
                          .content_type = "text/plain"};
        api_response r2 = {0};
        api_dispatch(&ctx, &im, &r2); /* so that /hemispheres/1 exists */
        api_response_clear(&r2);
    }
    api_response_clear(&res);
}

/* ---- randomness (xorshift64*: the same sequence for the same FUZZ_SEED) ---- */

static uint64_t rng = 19;
static uint64_t rnd(void)
{
    rng ^= rng >> 12, rng ^= rng << 25, rng ^= rng >> 27;
    return rng * 2685821657736338717ull;
}
static size_t below(size_t n) { return n ? (size_t)(rnd() % n) : 0; }

static const char *const tokens[] = {
    "1e308",
    "-1e308",
    "1e-320",
    "-0",
    "0",
    "-1",
    "2",
    "16384",
    "16385",
    "4097",
    "1e9",
    "9223372036854775807",
    "99999999999999999999",
    "0.5",
    "NaN",
    "Infinity",
    "null",
    "true",
    "false",
    "\"\"",
    "[]",
    "{}",
    "[[[[[[[[",
    "]]]]",
    "\"\\u0000\"",
    "\"\\ud800\"",
    "\"\xff\xfe\"",
    "\"\xc0\xaf\"",
    "\"x\"",
    ",",
    ":",
    "\"",
    "\\",
    "{\"a\":1}",
    "\"sampels\"",
    "\"azimuth_step\"",
    "\"format\":\"csv\"",
    "\"format\":\"aam-netcdf\"",
    "\"method\":\"conventional\"",
    "\"model_id\":1",
    "\"model_id\":99",
    "\"samples\":16",
    "\"samples\":16384",
    "\"azimuth_step_deg\":0.5",
    "\"params\":{\"gamma0\":1e308}",
    "\"include\":[\"tip_vortex\"]",
    "\"hemisphere_id\":1",
    "1,,2",
    "\n\n",
    "#",
};
static const char *const json_values[] = {
    "1e308",
    "-1e308",
    "0",
    "-1",
    "0.5",
    "1",
    "2",
    "90",
    "-90",
    "360",
    "720",
    "16",
    "16384",
    "4096",
    "1e-9",
    "1e9",
    "9223372036854775807",
    "null",
    "true",
    "false",
    "\"\"",
    "\"x\"",
    "[]",
    "{}",
    "[1,2,3]",
    "[{}]",
    "\"csv\"",
    "\"aam-netcdf\"",
    "\"norah2-hem\"",
    "\"bands-csv\"",
    "\"oaspl\"",
    "\"dba\"",
    "\"peak_to_peak\"",
    "\"conventional\"",
    "\"physics\"",
    "\"\\u00e9\\u4e2d\"",
    "[0.0001]",
    "{\"mu\":0.1}",
};
static const char *const keys[] = {
    "sampels",   "azimuth_step", "samples",   "params",    "effects",    "options",      "include",
    "observers", "model_id",     "rotor",     "condition", "flight",     "metric",       "format",
    "radius_m",  "interchange",  "method",    "name",      "label",      "hemispheres",  "pareto_t",
    "loads",     "isolate",      "reference", "estimator", "dataset_id", "callback_url", "swarm",
    "weights",   "mode",         "\xff",      "",          "gamma0",     "T0",           "upper_hemisphere"};
static const char *const ids[] = {"1",   "2",    "3",   "0",  "-1",  "+1",   " 1",
                                  "1 ",  "0x1",  "1e0", "01", "1.0", "9999", "99999999999999999999",
                                  "%00", "\xff", "1/2", "",   "a"};
static const char *const queries[] = {"limit=1",
                                      "limit=0",
                                      "limit=-1",
                                      "limit=99999999999",
                                      "offset=-5",
                                      "state=queued",
                                      "state=%FF",
                                      "name=%FF%FE",
                                      "name=ok",
                                      "name=%00x",
                                      "name=",
                                      "grid=frame",
                                      "grid=art",
                                      "grid=x",
                                      "radius_m=1e308",
                                      "radius_m=-1",
                                      "dataset=1",
                                      "dataset=%2B1",
                                      "mu=0.1",
                                      "ct=NaN",
                                      "azimuth_step_deg=0.001",
                                      "elevation_step_deg=90",
                                      "&&&",
                                      "=",
                                      "%",
                                      "%%41",
                                      "mu=0.1&mach_hover=0.6&ct=0.005&lambda=0.01"};
static const char *const methods[] = {"GET", "POST", "DELETE", "PUT", "PATCH", "HEAD", "OPTIONS", "get"};
static const char *const ctypes[] = {NULL,
                                     "application/json",
                                     "text/csv",
                                     "text/plain",
                                     "application/octet-stream",
                                     "application/x-www-form-urlencoded",
                                     "application/json; charset=latin1",
                                     ""};

/* ---- mutations ---- */

typedef struct {
    char method[16];
    char path[256], query[512];
    char *body;
    size_t len, cap;
    const char *ctype;
} request;

static void setstr(char *d, size_t n, const char *s)
{
    size_t k = strlen(s);
    if (k >= n) k = n - 1;
    memcpy(d, s, k);
    d[k] = 0;
}

static void body_reserve(request *r, size_t n)
{
    if (n + 1 <= r->cap) return;
    r->cap = (n + 1) * 2;
    r->body = realloc(r->body, r->cap);
    assert_non_null(r->body);
}

static void body_insert(request *r, size_t at, const char *s, size_t n)
{
    if (r->len + n > MAX_BODY) return;
    body_reserve(r, r->len + n);
    memmove(r->body + at + n, r->body + at, r->len - at);
    memcpy(r->body + at, s, n);
    r->len += n;
    r->body[r->len] = 0;
}

static void mutate_bytes(request *r)
{
    int ops = 1 + (int)below(4);
    for (int k = 0; k < ops; k++) {
        size_t at = below(r->len + 1);
        switch (below(7)) {
        case 0:
            if (r->len) r->body[below(r->len)] ^= (char)(1u << below(8));
            break;
        case 1:
            if (r->len) r->body[below(r->len)] = (char)below(256);
            break;
        case 2: {
            const char *t = tokens[below(sizeof tokens / sizeof tokens[0])];
            body_insert(r, at, t, strlen(t));
            break;
        }
        case 3: { /* delete a range */
            size_t n = 1 + below(16);
            if (at + n > r->len) n = r->len - at;
            memmove(r->body + at, r->body + at + n, r->len - at - n);
            r->len -= n;
            r->body[r->len] = 0;
            break;
        }
        case 4: { /* duplicate a range */
            size_t n = 1 + below(64);
            if (at + n > r->len) n = r->len - at;
            if (n) {
                char *copy = strndup(r->body + at, n);
                body_insert(r, at, copy, n);
                free(copy);
            }
            break;
        }
        case 5:
            r->len = below(r->len + 1); /* truncate */
            if (r->body) r->body[r->len] = 0;
            break;
        default: { /* a number made extreme */
            for (size_t i = at; i < r->len; i++)
                if (r->body[i] >= '0' && r->body[i] <= '9') {
                    const char *t = tokens[below(12)];
                    body_insert(r, i, t, strlen(t));
                    break;
                }
        }
        }
    }
}

/* A random node of j (objects and arrays), depth-first. */
static json_t *pick_node(json_t *j, int depth)
{
    if (depth > 8 || below(3) == 0) return j;
    size_t n = json_is_object(j) ? json_object_size(j) : json_is_array(j) ? json_array_size(j) : 0;
    if (!n) return j;
    json_t *child = NULL;
    if (json_is_array(j))
        child = json_array_get(j, below(n));
    else {
        size_t k = below(n), i = 0;
        const char *key;
        json_t *v;
        json_object_foreach(j, key, v) if (i++ == k) child = v;
    }
    return json_is_object(child) || json_is_array(child) ? pick_node(child, depth + 1) : j;
}

static json_t *random_value(void)
{
    if (below(8) == 0) { /* a long array: the parsers' limits */
        json_t *a = json_array();
        size_t n = below(5000);
        for (size_t i = 0; i < n; i++) json_array_append_new(a, json_real((double)i * 0.5));
        return a;
    }
    const char *v = json_values[below(sizeof json_values / sizeof json_values[0])];
    return json_loads(v, JSON_DECODE_ANY, NULL);
}

static void mutate_json(request *r)
{
    json_t *j = r->body ? json_loadb(r->body, r->len, JSON_DECODE_ANY, NULL) : NULL;
    if (!j) j = json_object();
    int ops = 1 + (int)below(3);
    for (int k = 0; k < ops; k++) {
        json_t *node = pick_node(j, 0);
        if (json_is_object(node)) {
            size_t n = json_object_size(node), t = below(n), i = 0;
            const char *key, *victim = NULL;
            json_t *v;
            json_object_foreach(node, key, v) if (i++ == t) victim = key;
            switch (below(4)) {
            case 0:
                if (victim) json_object_del(node, victim);
                break;
            case 1: json_object_set_new(node, keys[below(sizeof keys / sizeof keys[0])], random_value()); break;
            default:
                if (victim) json_object_set_new(node, victim, random_value());
            }
        } else if (json_is_array(node)) {
            size_t n = json_array_size(node);
            switch (below(4)) {
            case 0:
                if (n) json_array_remove(node, below(n));
                break;
            case 1:
                if (n) json_array_set_new(node, below(n), random_value());
                break;
            case 2: /* more of the same */
                for (size_t m = below(64); n && m > 0 && json_array_size(node) < 5000; m--)
                    json_array_append_new(node, json_deep_copy(json_array_get(node, below(n))));
                break;
            default: json_array_append_new(node, random_value());
            }
        }
    }
    char *s = json_dumps(j, JSON_COMPACT | JSON_ENCODE_ANY);
    json_decref(j);
    if (!s) return;
    r->len = 0;
    body_insert(r, 0, s, strlen(s));
    free(s);
}

static void mutate_path(request *r)
{
    if (below(2)) { /* a route of the table with an odd id */
        const api_route *rt = &api_routes[below((size_t)api_nroutes)];
        const char *id = ids[below(sizeof ids / sizeof ids[0])];
        /* diagnose and compare of a real pair run for seconds: only odd ids there */
        if (strstr(rt->pattern, "diagnose") || strstr(rt->pattern, "compare")) id = ids[3 + below(16)];
        const char *brace = strstr(rt->pattern, "{id}");
        if (brace)
            snprintf(r->path, sizeof r->path, "%.*s%s%s", (int)(brace - rt->pattern), rt->pattern, id, brace + 4);
        else
            setstr(r->path, sizeof r->path, rt->pattern);
        if (below(2)) setstr(r->method, sizeof r->method, rt->method);
    } else { /* bytes of the path */
        size_t n = strlen(r->path);
        if (n > 1 && n + 2 < sizeof r->path) {
            static const char odd[] = "/%.+ \xff\x01?#{}";
            size_t at = 1 + below(n - 1);
            if (below(2))
                r->path[at] = odd[below(sizeof odd - 1)];
            else
                memmove(r->path + at + 1, r->path + at, n - at + 1), r->path[at] = odd[below(sizeof odd - 1)];
        }
    }
}

static void mutate_query(request *r)
{
    const char *q = queries[below(sizeof queries / sizeof queries[0])];
    size_t n = strlen(r->query);
    if (below(2) || !n)
        setstr(r->query, sizeof r->query, q);
    else if (n + strlen(q) + 2 < sizeof r->query)
        snprintf(r->query + n, sizeof r->query - n, "&%s", q);
}

static void make_request(request *r)
{
    size_t w = below((size_t)total_weight);
    int i = 0;
    while (w >= (size_t)seeds[i].weight) w -= (size_t)seeds[i++].weight;
    const seed *s = &seeds[i];
    setstr(r->method, sizeof r->method, s->method);
    setstr(r->path, sizeof r->path, s->path);
    setstr(r->query, sizeof r->query, s->query ? s->query : "");
    r->len = 0;
    if (s->body) body_insert(r, 0, s->body, s->len);
    r->ctype = s->ctype;
    int rounds = 1 + (int)below(3);
    for (int k = 0; k < rounds; k++) {
        size_t kind = below(20);
        if (kind < 8)
            mutate_bytes(r);
        else if (kind < 15)
            mutate_json(r);
        else if (kind < 17)
            mutate_path(r);
        else if (kind < 19)
            mutate_query(r);
        else if (below(2))
            setstr(r->method, sizeof r->method, methods[below(sizeof methods / sizeof methods[0])]);
        else
            r->ctype = ctypes[below(sizeof ctypes / sizeof ctypes[0])];
    }
}

/* ---- the oracle ---- */

static int known_status(int s)
{
    static const int ok[] = {200, 201, 202, 204, 400, 401, 404, 405, 409, 413, 415, 422, 501, 503};
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
        if (s == ok[i]) return 1;
    return 0;
}

/* NULL when res is a well-formed answer, else what is wrong. */
static const char *check_answer(const api_response *res)
{
    if (!known_status(res->status)) return "a status the API does not give (500 is an internal error)";
    size_t len = 0;
    char *body = api_response_body(res, &len);
    if (!body) return "the answer cannot be serialised";
    free(body);
    if (res->status >= 400) {
        if (strcmp(api_response_content_type(res), "application/problem+json")) return "a 4xx/5xx not problem+json";
        const json_t *p = res->json;
        const char *type = json_string_value(json_object_get(p, "type"));
        if (!json_is_object(p) || !type || strncmp(type, "https://frame.example/problems/", 31) ||
            !json_is_string(json_object_get(p, "title")) || !json_is_string(json_object_get(p, "detail")) ||
            json_integer_value(json_object_get(p, "status")) != res->status)
            return "a problem document without type, title, detail or the answer's status";
        json_t *f = json_object_get(p, "field");
        if (f && !json_is_string(f)) return "a problem's field that is not a string";
        return NULL;
    }
    if (res->status != 204 && !res->json && !res->text && !res->stream_job_events) return "a success without a body";
    return NULL;
}

static void show(const request *r, const api_response *res, const char *why, long it)
{
    fprintf(stderr, "iteration %ld: %s\n  %s %s%s%s (content type %s), status %d\n  body (%zu bytes): %.2000s\n", it,
            why, r->method, r->path, r->query[0] ? "?" : "", r->query, r->ctype ? r->ctype : "none", res->status,
            r->len, r->body ? r->body : "");
    char *a = res->json ? json_dumps(res->json, JSON_COMPACT) : NULL;
    fprintf(stderr, "  answer: %.1000s\n", a ? a : res->text ? res->text : "");
    free(a);
}

static long env_long(const char *name, long def)
{
    const char *v = getenv(name);
    return v && *v ? strtol(v, NULL, 10) : def;
}

static void test_fuzz_dispatch(void **state)
{
    (void)state;
    long iterations = env_long("FUZZ_ITERATIONS", 3000), seconds = env_long("FUZZ_SECONDS", 45);
    rng = (uint64_t)env_long("FUZZ_SEED", 19) * 0x9E3779B97F4A7C15ull | 1;
    compute_budget_set(1L << 18, 64L << 20); /* a few hundred ms of work at most per request */
    load_cases("tests/api/cases");
    load_file_seed("POST", "/datasets", "examples/dataset.json", 2);
    load_file_seed("POST", "/process", "examples/flyover.json", 1);
    builtin_seeds();
    assert_true(nseeds > 30);
    request r = {0};
    long counts[6] = {0}, it = 0, bad = 0;
    double t0 = api_now_s();
    for (; it < iterations && (seconds <= 0 || api_now_s() - t0 < (double)seconds); it++) {
        make_request(&r);
        api_request rq = {.method = r.method,
                          .path = r.path,
                          .query = r.query[0] ? r.query : NULL,
                          .raw_body = r.len ? r.body : NULL,
                          .raw_len = r.len,
                          .content_type = r.ctype};
        api_response res = {0};
        api_dispatch(&ctx, &rq, &res);
        const char *why = check_answer(&res);
        if (why) {
            show(&r, &res, why, it);
            bad++;
        }
        counts[res.status / 100 < 6 ? res.status / 100 : 0]++;
        api_response_clear(&res);
    }
    free(r.body);
    printf("  %ld requests in %.1f s (seed %ld): %ld 2xx, %ld 4xx, %ld 5xx; %ld malformed answers\n", it,
           api_now_s() - t0, env_long("FUZZ_SEED", 19), counts[2], counts[4], counts[5], bad);
    for (int i = 0; i < nseeds; i++)
        free(seeds[i].path), free(seeds[i].query), free(seeds[i].body), free(seeds[i].ctype);
    assert_int_equal(bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_fuzz_dispatch)};
    return cmocka_run_group_tests_name("fuzz_dispatch", tests, setup, teardown);
}
