/* test_jobs.c — identification jobs through the HTTP API: a dataset made by
 * the engine, POST /identify (202, Location), the job running to a stored
 * model, Idempotency-Key (same body: one job, even when racing; other body:
 * 422), cancel within about a second, Server-Sent Events with Last-Event-ID,
 * and a job surviving kill -9 of its server: taken up after the lease from
 * its checkpoint, finished once. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "tests/support/harness.h"

#include <microhttpd.h>

/* ---- a receiver for job callbacks ---- */
static pthread_mutex_t hook_mu = PTHREAD_MUTEX_INITIALIZER;
static char hook_body[65536];
static int hook_calls, redirect_calls;

static enum MHD_Result hook(void *cls, struct MHD_Connection *con, const char *url, const char *method,
                            const char *version, const char *data, size_t *size, void **ptr)
{
    (void)cls;
    (void)version;
    static int marker;
    if (*ptr == NULL) {
        *ptr = &marker;
        return MHD_YES;
    }
    if (*size) {
        pthread_mutex_lock(&hook_mu);
        size_t n = strlen(hook_body);
        if (n + *size < sizeof hook_body) {
            memcpy(hook_body + n, data, *size);
            hook_body[n + *size] = 0;
        }
        pthread_mutex_unlock(&hook_mu);
        *size = 0;
        return MHD_YES;
    }
    if (strcmp(method, "POST") == 0 && strcmp(url, "/redirect") == 0) { /* a receiver that moved */
        pthread_mutex_lock(&hook_mu);
        redirect_calls++;
        pthread_mutex_unlock(&hook_mu);
        struct MHD_Response *r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
        MHD_add_response_header(r, "Location", "http://127.0.0.1:1/elsewhere");
        enum MHD_Result ret = MHD_queue_response(con, 302, r);
        MHD_destroy_response(r);
        return ret;
    }
    if (strcmp(method, "POST") == 0) {
        pthread_mutex_lock(&hook_mu);
        hook_calls++;
        pthread_mutex_unlock(&hook_mu);
    }
    struct MHD_Response *r = MHD_create_response_from_buffer(2, (void *)"ok", MHD_RESPMEM_PERSISTENT);
    enum MHD_Result ret = MHD_queue_response(con, 200, r);
    MHD_destroy_response(r);
    return ret;
}

static th_server srv;
static long dataset_id, dataset_bvi_id;
static const char *const server_args[] = {"--workers",        "1",           "--job-lease", "2",
                                          "--callback-hosts", "127.0.0.1:*", NULL};

static const char *rotor = "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,"
                           "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}";
static const char *cond = "{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}";

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One dataset condition of engine-made signals (known parameters) at four
 * observers, at condition c (a JSON object text). */
static json_t *make_condition(const char *c, int bvi, const char *label)
{
    char req[2048], cmd[512];
    snprintf(req, sizeof req,
             "{\"rotor\":%s,\"condition\":%s,\"samples\":128,\"effects\":{\"bvi\":%s},"
             "\"params\":{\"gamma0\":1.1,\"C\":1.05,\"T0\":0.97,\"T1s\":-0.04,\"D0\":0.07},"
             "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25,\"label\":\"a\"},"
             "{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25,\"label\":\"b\"},"
             "{\"azimuth_deg\":120,\"elevation_deg\":45,\"radius_m\":3.25,\"label\":\"c\"},"
             "{\"azimuth_deg\":90,\"elevation_deg\":20,\"radius_m\":3.25,\"label\":\"d\"}]}",
             rotor, c, bvi ? "true" : "false");
    snprintf(cmd, sizeof cmd, "%s/frame timehistory", th_build());
    char *out = NULL;
    if (th_run(cmd, req, &out) != 0) return NULL;
    json_t *th = json_loads(out, 0, NULL);
    free(out);
    if (!th) return NULL;
    json_t *obs = json_array();
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o)
    {
        json_array_append_new(obs,
                              json_pack("{s:s,s:O,s:O,s:O,s:O,s:O,s:f}", "label", (char[]){(char)('a' + i), 0},
                                        "azimuth_deg", json_object_get(o, "azimuth_deg"), "elevation_deg",
                                        json_object_get(o, "elevation_deg"), "radius_m", json_object_get(o, "radius_m"),
                                        "sample_rate_hz", json_object_get(th, "sample_rate_hz"), "pressure_pa",
                                        json_object_get(o, "pressure_pa"), "noise_pa", 0.01));
    }
    json_t *jc = json_pack("{s:s,s:o,s:s,s:o}", "label", label, "condition", json_loads(c, 0, NULL), "phase_reference",
                           "once_per_rev", "observers", obs);
    json_decref(th);
    return jc;
}

/* A dataset of the conditions conds[0 .. n), as text. */
static char *make_dataset_of(const char *const *conds, int n, int bvi)
{
    json_t *cs = json_array();
    for (int k = 0; k < n; k++) {
        char label[32];
        snprintf(label, sizeof label, k ? "condition %d" : "baseline", k);
        json_t *jc = make_condition(conds[k], bvi, label);
        if (!jc) {
            json_decref(cs);
            return NULL;
        }
        json_array_append_new(cs, jc);
    }
    json_t *ds = json_pack("{s:s,s:s,s:o,s:o}", "name", "jobs test", "source", "synthetic", "rotor",
                           json_loads(rotor, 0, NULL), "conditions", cs);
    char *s = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    return s;
}

static char *make_dataset(int bvi) { return make_dataset_of(&cond, 1, bvi); }

static json_t *request_json(const char *method, const char *path, const char *body, const char *key, long *status,
                            char *location)
{
    char kh[160];
    snprintf(kh, sizeof kh, "Idempotency-Key: %s", key ? key : "");
    const char *h[] = {"Content-Type: application/json", key ? kh : NULL, NULL};
    th_response r;
    if (th_request(&srv, method, path, body, body ? strlen(body) : 0, h, &r) != 0) return NULL;
    *status = r.status;
    if (location) snprintf(location, 256, "%s", r.location);
    json_t *j = json_loads(r.body, 0, NULL);
    th_response_free(&r);
    return j;
}

static int setup(void **state)
{
    (void)state;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    if (th_server_start(&srv, server_args)) return -1;
    long ids[2], st = 0;
    for (int k = 0; k < 2; k++) {
        char *ds = make_dataset(k);
        if (!ds) return -1;
        json_t *j = request_json("POST", "/datasets", ds, NULL, &st, NULL);
        free(ds);
        ids[k] = j ? (long)json_integer_value(json_object_get(j, "id")) : 0;
        json_decref(j);
        if (st != 201 || ids[k] <= 0) return -1;
    }
    dataset_id = ids[0];
    dataset_bvi_id = ids[1];
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    int rc = th_server_stop(&srv);
    curl_global_cleanup();
    return rc;
}

static long submit(const char *extra, const char *key, long *status)
{
    char body[1024];
    snprintf(body, sizeof body, "{\"dataset_id\":%ld%s}", dataset_id, extra);
    char loc[256] = "";
    json_t *j = request_json("POST", "/identify", body, key, status, loc);
    long id = j ? (long)json_integer_value(json_object_get(j, "job_id")) : 0;
    if (*status == 202) {
        char want[64];
        snprintf(want, sizeof want, "/jobs/%ld", id);
        assert_string_equal(loc, want);
    }
    json_decref(j);
    return id;
}

/* Polls the job until it leaves queued/running or the time is up. */
static json_t *wait_job(long id, double limit_s, const char *until_state)
{
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld", id);
    double t0 = now_s();
    for (;;) {
        long st;
        json_t *j = request_json("GET", path, NULL, NULL, &st, NULL);
        assert_non_null(j);
        const char *s = json_string_value(json_object_get(j, "state"));
        if (until_state ? !strcmp(s, until_state) : (strcmp(s, "queued") && strcmp(s, "running"))) return j;
        if (now_s() - t0 > limit_s) {
            fprintf(stderr, "job %ld still %s after %.0f s\n", id, s, limit_s);
            return j;
        }
        json_decref(j);
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
}

static void test_identify_to_model(void **state)
{
    (void)state;
    long st;
    long id = submit(",\"effects\":{\"bvi\":false},\"search\":[\"gamma0\",\"C\"],"
                     "\"swarm\":{\"particles\":12,\"iterations\":4,\"refine\":false},\"name\":\"small fit\"",
                     NULL, &st);
    assert_int_equal(st, 202);
    json_t *j = wait_job(id, 120, NULL);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    assert_float_equal(json_number_value(json_object_get(j, "progress")), 1.0, 1e-12);
    long model = (long)json_integer_value(json_object_get(j, "model_id"));
    assert_true(model > 0);
    assert_true(json_integer_value(json_object_get(j, "evaluations")) >= 12 * 4);
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/models/%ld", model);
    j = request_json("GET", path, NULL, NULL, &st, NULL);
    assert_int_equal(st, 200);
    json_t *pt = json_array_get(json_object_get(j, "points"), 0);
    assert_non_null(pt);
    json_t *fit = json_object_get(pt, "fit");
    assert_int_equal(json_array_size(json_object_get(fit, "observers")), 4);
    /* without bvi only the loading harmonics shape the signal, and they are solved
     * by least squares, not searched: exact for noise-free data */
    json_t *pp = json_object_get(pt, "params");
    assert_float_equal(json_number_value(json_object_get(pp, "T0")), 0.97, 1e-4);
    assert_float_equal(json_number_value(json_object_get(pp, "T1s")), -0.04, 1e-4);
    assert_float_equal(json_number_value(json_object_get(pp, "D0")), 0.07, 1e-4);
    assert_true(json_number_value(json_object_get(fit, "error")) < 1e-3);
    assert_int_equal(json_integer_value(json_object_get(j, "dataset_id")), dataset_id);
    json_decref(j);
}

/* mode shared: one parameter set for two conditions (one least-squares solve
 * over both): the model has a point per condition with the same parameters,
 * the known harmonics recovered exactly (the joint solve stacks both
 * conditions' rows) and each condition's own fit reported. */
static void test_shared_mode(void **state)
{
    (void)state;
    const char *conds[2] = {cond, "{\"mu\":0.19,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}"};
    char *ds = make_dataset_of(conds, 2, 0);
    assert_non_null(ds);
    long st;
    json_t *j = request_json("POST", "/datasets", ds, NULL, &st, NULL);
    free(ds);
    assert_int_equal(st, 201);
    long two = (long)json_integer_value(json_object_get(j, "id"));
    json_decref(j);
    char body[512];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"mode\":\"shared\",\"effects\":{\"bvi\":false},"
             "\"search\":[\"gamma0\"],\"swarm\":{\"particles\":8,\"iterations\":2,\"refine\":false}}",
             two);
    j = request_json("POST", "/identify", body, NULL, &st, NULL);
    assert_int_equal(st, 202);
    long id = (long)json_integer_value(json_object_get(j, "job_id"));
    json_decref(j);
    j = wait_job(id, 120, NULL);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    long model = (long)json_integer_value(json_object_get(j, "model_id"));
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/models/%ld", model);
    j = request_json("GET", path, NULL, NULL, &st, NULL);
    assert_int_equal(st, 200);
    assert_string_equal(json_string_value(json_object_get(j, "mode")), "shared");
    json_t *pts = json_object_get(j, "points");
    assert_int_equal(json_array_size(pts), 2);
    const char *names[3] = {"T0", "T1s", "D0"};
    const double truth[3] = {0.97, -0.04, 0.07};
    for (size_t k = 0; k < 2; k++) {
        json_t *pt = json_array_get(pts, k), *pp = json_object_get(pt, "params"), *fit = json_object_get(pt, "fit");
        for (int i = 0; i < 3; i++) {
            double v = json_number_value(json_object_get(pp, names[i]));
            assert_float_equal(v, truth[i], 1e-4);
            double v0 = json_number_value(json_object_get(json_object_get(json_array_get(pts, 0), "params"), names[i]));
            assert_true(v == v0); /* one set for both */
        }
        assert_int_equal(json_array_size(json_object_get(fit, "observers")), 4);
        double e = json_number_value(json_object_get(fit, "error"));
        assert_true(e >= 0 && e < 1e-3);
    }
    assert_float_equal(json_number_value(json_object_get(json_object_get(json_array_get(pts, 1), "condition"), "mu")),
                       0.19, 1e-12);
    json_decref(j);
}

static void test_bad_requests(void **state)
{
    (void)state;
    long st;
    json_t *j = request_json("POST", "/identify", "{\"dataset_id\":999}", NULL, &st, NULL);
    assert_int_equal(st, 404);
    assert_string_equal(json_string_value(json_object_get(j, "field")), "dataset_id");
    json_decref(j);
    char body[256];
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"mode\":\"sometimes\"}", dataset_id);
    j = request_json("POST", "/identify", body, NULL, &st, NULL);
    assert_int_equal(st, 422);
    assert_string_equal(json_string_value(json_object_get(j, "field")), "mode");
    json_decref(j);
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"search\":[\"T1c\"]}", dataset_id);
    j = request_json("POST", "/identify", body, NULL, &st, NULL);
    assert_int_equal(st, 422);
    assert_string_equal(json_string_value(json_object_get(j, "field")), "search[0]");
    json_decref(j);
    snprintf(body, sizeof body, "{\"dataset_id\":%ld,\"callback_url\":\"http://evil.example/x\"}", dataset_id);
    j = request_json("POST", "/identify", body, NULL, &st, NULL);
    assert_int_equal(st, 422);
    assert_string_equal(json_string_value(json_object_get(j, "field")), "callback_url");
    json_decref(j);
}

typedef struct {
    long id, status;
} race_result;
static void *race(void *arg)
{
    race_result *r = arg;
    r->id = submit(",\"seed\":99,\"search\":[\"gamma0\"],\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false}",
                   "race-key-2385", &r->status);
    return NULL;
}

static void test_idempotency(void **state)
{
    (void)state;
    long s1, s2, s3;
    const char *body = ",\"search\":[\"gamma0\"],\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false}";
    long a = submit(body, "key-0001", &s1), b = submit(body, "key-0001", &s2);
    assert_int_equal(s1, 202);
    assert_int_equal(s2, 202);
    assert_int_equal(a, b);
    submit(",\"seed\":5", "key-0001", &s3);
    assert_int_equal(s3, 422);
    pthread_t th[6];
    race_result rr[6];
    for (int i = 0; i < 6; i++) pthread_create(&th[i], NULL, race, &rr[i]);
    for (int i = 0; i < 6; i++) pthread_join(th[i], NULL);
    for (int i = 0; i < 6; i++) {
        assert_int_equal(rr[i].status, 202);
        assert_int_equal(rr[i].id, rr[0].id);
    }
    json_decref(wait_job(rr[0].id, 120, NULL));
    json_decref(wait_job(a, 120, NULL));
}

static void test_cancel(void **state)
{
    (void)state;
    long st;
    long id = submit(",\"swarm\":{\"particles\":40,\"iterations\":1000}", NULL, &st);
    assert_int_equal(st, 202);
    json_decref(wait_job(id, 60, "running"));
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld", id);
    double t0 = now_s();
    json_t *j = request_json("DELETE", path, NULL, NULL, &st, NULL);
    assert_int_equal(st, 202);
    json_decref(j);
    j = wait_job(id, 10, NULL);
    double dt = now_s() - t0;
    printf("  cancelled after %.2f s\n", dt);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "cancelled");
    json_decref(j);
    /* a finished job cannot be cancelled again */
    j = request_json("DELETE", path, NULL, NULL, &st, NULL);
    assert_int_equal(st, 409);
    json_decref(j);
}

static char *sse_get(const char *path, const char *last_id)
{
    char h[64];
    snprintf(h, sizeof h, "Last-Event-ID: %s", last_id ? last_id : "");
    const char *hs[] = {last_id ? h : NULL, NULL};
    th_response r;
    assert_int_equal(th_request(&srv, "GET", path, NULL, 0, hs, &r), 0);
    assert_int_equal(r.status, 200);
    assert_string_equal(r.content_type, "text/event-stream");
    return r.body;
}

static void test_events(void **state)
{
    (void)state;
    long st;
    long id =
        submit(",\"search\":[\"gamma0\"],\"swarm\":{\"particles\":6,\"iterations\":3,\"refine\":false}", NULL, &st);
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld/events", id);
    char *all = sse_get(path, NULL); /* streams until the job ends */
    assert_non_null(strstr(all, "event: end"));
    assert_non_null(strstr(all, "\"state\":\"succeeded\""));
    const char *last = strstr(all, "event: end");
    const char *idl = last;
    while (idl > all && strncmp(idl, "id: ", 4)) idl--;
    long last_id = strtol(idl + 4, NULL, 10);
    assert_true(last_id >= 3);
    free(all);
    char lid[32];
    snprintf(lid, sizeof lid, "%ld", last_id);
    char *again = sse_get(path, lid); /* resuming after the last event: only the end */
    assert_null(strstr(again, "event: progress"));
    assert_non_null(strstr(again, "event: end"));
    free(again);
    snprintf(path, sizeof path, "/jobs/%d/events", 99999);
    th_response r;
    th_request(&srv, "GET", path, NULL, 0, NULL, &r);
    assert_int_equal(r.status, 404);
    th_response_free(&r);
}

static void test_survives_kill9(void **state)
{
    (void)state;
    long st;
    long id = submit(",\"effects\":{\"bvi\":false},\"search\":[\"gamma0\",\"C\",\"rr\"],"
                     "\"swarm\":{\"particles\":30,\"iterations\":12,\"refine\":false}",
                     NULL, &st);
    assert_int_equal(st, 202);
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld", id);
    long it = 0;
    for (int i = 0; i < 600 && it < 3; i++) { /* let it checkpoint a few generations */
        json_t *j = request_json("GET", path, NULL, NULL, &st, NULL);
        it = (long)json_integer_value(json_object_get(j, "iteration"));
        json_decref(j);
        struct timespec ts = {0, 50000000};
        nanosleep(&ts, NULL);
    }
    assert_true(it >= 3);
    assert_int_equal(th_server_kill9_restart(&srv, server_args), 0);
    json_t *j = wait_job(id, 180, NULL);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    assert_int_equal(json_integer_value(json_object_get(j, "attempts")), 2);
    /* resumed from the checkpoint: the generations were not all redone (evaluations < 2 runs' worth) */
    long ev = (long)json_integer_value(json_object_get(j, "evaluations"));
    printf("  resumed job: %ld evaluations for 12 generations of 30\n", ev);
    assert_true(ev <= 30 * 13 + 5);
    json_decref(j);
}

static void test_callback(void **state)
{
    (void)state;
    struct MHD_Daemon *d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD, 0, NULL, NULL, hook, NULL, MHD_OPTION_END);
    assert_non_null(d);
    int port = MHD_get_daemon_info(d, MHD_DAEMON_INFO_BIND_PORT)->port;
    char extra[256];
    snprintf(
        extra, sizeof extra,
        ",\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],"
        "\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false},\"callback_url\":\"http://127.0.0.1:%d/hook\"",
        port);
    long st;
    long id = submit(extra, NULL, &st);
    assert_int_equal(st, 202);
    json_decref(wait_job(id, 60, NULL));
    int calls = 0;
    for (int i = 0; i < 100 && !calls; i++) {
        pthread_mutex_lock(&hook_mu);
        calls = hook_calls;
        pthread_mutex_unlock(&hook_mu);
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    MHD_stop_daemon(d);
    assert_int_equal(calls, 1);
    json_t *j = json_loads(hook_body, 0, NULL);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "id")), id);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    json_decref(j);
}

/* A 3xx answer from the receiver is final: one POST, no retries (they
 * would come 0.5, 1.5 and 3.5 s after the first), no redirect followed. */
static void test_callback_redirect(void **state)
{
    (void)state;
    struct MHD_Daemon *d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD, 0, NULL, NULL, hook, NULL, MHD_OPTION_END);
    assert_non_null(d);
    int port = MHD_get_daemon_info(d, MHD_DAEMON_INFO_BIND_PORT)->port;
    char extra[256];
    snprintf(extra, sizeof extra,
             ",\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],\"seed\":31,"
             "\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false},"
             "\"callback_url\":\"http://127.0.0.1:%d/redirect\"",
             port);
    long st;
    long id = submit(extra, NULL, &st);
    assert_int_equal(st, 202);
    json_decref(wait_job(id, 60, NULL));
    struct timespec ts = {5, 0};
    nanosleep(&ts, NULL);
    pthread_mutex_lock(&hook_mu);
    int calls = redirect_calls;
    pthread_mutex_unlock(&hook_mu);
    MHD_stop_daemon(d);
    printf("  302 from the receiver: %d POST(s)\n", calls);
    assert_int_equal(calls, 1);
}

/* A model without bvi fitted to data with BVI cannot match every observer:
 * the Pareto front between two observer groups trades one group's error for
 * the other's, and a query picks a point of it with pareto_t. */
static void test_pareto(void **state)
{
    (void)state;
    char body[512];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false},"
             "\"pareto\":{\"group_a\":[\"a\",\"d\"],\"group_b\":[\"b\",\"c\"],\"points\":5}}",
             dataset_bvi_id);
    long st;
    json_t *j = request_json("POST", "/identify", body, NULL, &st, NULL);
    assert_int_equal(st, 202);
    long id = (long)json_integer_value(json_object_get(j, "job_id"));
    json_decref(j);
    j = wait_job(id, 120, NULL);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    long model = (long)json_integer_value(json_object_get(j, "model_id"));
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/models/%ld", model);
    j = request_json("GET", path, NULL, NULL, &st, NULL);
    json_t *front = json_object_get(
        json_object_get(json_object_get(json_array_get(json_object_get(j, "points"), 0), "fit"), "pareto"), "front");
    size_t n = json_array_size(front);
    printf("  Pareto front: %zu non-dominated points of 5\n", n);
    assert_true(n >= 2);
    for (size_t i = 1; i < n; i++) { /* more weight on group a (larger t): group a's error does not grow */
        json_t *p0 = json_array_get(front, i - 1), *p1 = json_array_get(front, i);
        assert_true(json_number_value(json_object_get(p1, "t")) > json_number_value(json_object_get(p0, "t")));
        assert_true(json_number_value(json_object_get(p1, "error_a")) <=
                    json_number_value(json_object_get(p0, "error_a")) + 1e-9);
        assert_true(json_number_value(json_object_get(p1, "error_b")) >=
                    json_number_value(json_object_get(p0, "error_b")) - 1e-9);
    }
    json_decref(j);
    /* the trade-off picked at query time */
    double pp[2];
    for (int k = 0; k < 2; k++) {
        snprintf(body, sizeof body,
                 "{\"model_id\":%ld,\"condition\":%s,\"pareto_t\":%d,\"samples\":64,"
                 "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25}]}",
                 model, cond, k);
        j = request_json("POST", "/timehistory", body, NULL, &st, NULL);
        assert_int_equal(st, 200);
        assert_non_null(json_object_get(j, "pareto"));
        pp[k] = json_number_value(json_object_get(
            json_object_get(json_array_get(json_object_get(j, "observers"), 0), "metrics"), "oaspl_db"));
        json_decref(j);
    }
    assert_true(fabs(pp[0] - pp[1]) > 1e-6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_identify_to_model),
        cmocka_unit_test(test_shared_mode),
        cmocka_unit_test(test_bad_requests),
        cmocka_unit_test(test_idempotency),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_events),
        cmocka_unit_test(test_callback),
        cmocka_unit_test(test_callback_redirect),
        cmocka_unit_test(test_pareto),
        cmocka_unit_test(test_survives_kill9),
    };
    return cmocka_run_group_tests_name("server_jobs", tests, setup, teardown);
}
