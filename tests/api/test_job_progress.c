/* test_job_progress.c — a job's figures cover every phase and end at its
 * result (issue 19), on a temporary store with the real identify runner:
 *  - progress, evaluations and best error: the refinement after a short
 *    swarm is reported as a phase of its own ("refinement") with the
 *    fraction done well below 1, the fraction never falls, and the finished
 *    job's best_error and evaluations are exactly the result's error and
 *    evaluations (they were the swarm's), with the unit (Pa); while the
 *    refinement runs on the pool, progress and evaluations still advance;
 *  - a cancel during the Pareto phase ends the job cancelled (no model, no
 *    truncated front); a stop (shutdown) there leaves it resumable, and the
 *    resumed job's front is the one an uninterrupted run finds;
 *  - a model without a name is named after its dataset, mode and job;
 *  - a running job whose lease lapsed shows as stale, and a processing job
 *    shows no error figure. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/jobs.h"
#include "tests/support/store.h"

static api_ctx ctx;
static char dir[64];
static int64_t dataset_id;

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static db_conn *conn(void)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    return c;
}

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

/* A dataset of engine-made signals with BVI at four observers (a model
 * without BVI cannot fit them all: the Pareto front is not one point). */
static int64_t synthetic_dataset(void)
{
    const char *rotor = "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,"
                        "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}";
    const char *cond = "{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}";
    char req[2048];
    snprintf(req, sizeof req,
             "{\"rotor\":%s,\"condition\":%s,\"samples\":128,\"effects\":{\"bvi\":true},"
             "\"params\":{\"gamma0\":1.1,\"C\":1.05,\"T0\":0.97,\"T1s\":-0.04,\"D0\":0.07},"
             "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25},"
             "{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
             "{\"azimuth_deg\":120,\"elevation_deg\":45,\"radius_m\":3.25},"
             "{\"azimuth_deg\":90,\"elevation_deg\":20,\"radius_m\":3.25}]}",
             rotor, cond);
    long st;
    json_t *th = call("POST", "/timehistory", req, &st);
    assert_int_equal(st, 200);
    json_t *obs = json_array();
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o) json_array_append_new(
        obs,
        json_pack("{s:s,s:O,s:O,s:O,s:O,s:O,s:f}", "label", (char[]){(char)('a' + i), 0}, "azimuth_deg",
                  json_object_get(o, "azimuth_deg"), "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m",
                  json_object_get(o, "radius_m"), "sample_rate_hz", json_object_get(th, "sample_rate_hz"),
                  "pressure_pa", json_object_get(o, "pressure_pa"), "noise_pa", 0.01));
    json_t *ds = json_pack("{s:s,s:s,s:o,s:[{s:s,s:o,s:s,s:o}]}", "name", "progress run", "source", "synthetic",
                           "rotor", json_loads(rotor, 0, NULL), "conditions", "label", "baseline", "condition",
                           json_loads(cond, 0, NULL), "phase_reference", "once_per_rev", "observers", obs);
    json_decref(th);
    char *text = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    json_t *r = call("POST", "/datasets", text, &st);
    free(text);
    assert_int_equal(st, 201);
    int64_t id = json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    return id;
}

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 1; /* one thread: the phases' budgets are their evaluations */
    dataset_id = synthetic_dataset();
    return dataset_id > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* ---- a job run in a thread, watched through GET /jobs/{id} ---- */

typedef struct {
    db_job_row row;
    api_job_env env;
    atomic_int stop;
    api_job_outcome out;
} job_thread;

static void *job_main(void *arg)
{
    job_thread *t = arg;
    char err[128];
    t->out = api_job_run(&ctx, db_conn_get(ctx.store, err, sizeof err), &t->row, &t->env);
    return NULL;
}

/* Creates and claims an identify job of body; starts it in *t. */
static int64_t start_job(const char *body, job_thread *t, pthread_t *th, const char *owner)
{
    char err[256];
    int64_t id = db_job_create(conn(), "identify", body, NULL, NULL, NULL, err, sizeof err);
    assert_true(id > 0);
    memset(t, 0, sizeof *t);
    assert_int_equal(api_job_claim(&ctx, conn(), owner, &t->row), 1);
    assert_true(t->row.id == id);
    atomic_init(&t->stop, 0);
    t->env = (api_job_env){.owner = owner, .stop = &t->stop, .lease_s = 60};
    assert_int_equal(pthread_create(th, NULL, job_main, t), 0);
    return id;
}

static json_t *get_job(int64_t id)
{
    char path[64];
    long st;
    snprintf(path, sizeof path, "/jobs/%lld", (long long)id);
    json_t *j = call("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    return j;
}

static const char *phase_of(const json_t *j)
{
    const char *p = json_string_value(json_object_get(json_object_get(j, "detail"), "phase"));
    return p ? p : "";
}

static void test_progress_covers_refinement(void **state)
{
    (void)state;
    char body[512];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%lld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\",\"C\",\"rr\"],"
             "\"swarm\":{\"particles\":8,\"iterations\":3,\"stall_generations\":3,\"tolerance\":0,\"refine\":true}}",
             (long long)dataset_id);
    job_thread t;
    pthread_t th;
    int64_t id = start_job(body, &t, &th, "test:1:0");
    double last = 0, at_refine = -1, eta_refine = -1, t_refine = 0, last_refine = -1;
    long swarm_evals = -1, last_refine_evals = -1;
    int saw_swarm = 0, falls = 0, refine_moves = 0;
    for (;;) {
        json_t *j = get_job(id);
        const char *state = json_string_value(json_object_get(j, "state"));
        double p = json_number_value(json_object_get(j, "progress"));
        if (p < last - 1e-12) falls++;
        last = p;
        if (!strcmp(phase_of(j), "swarm")) saw_swarm = 1;
        if (!strcmp(phase_of(j), "refinement") && at_refine < 0) {
            at_refine = p;
            swarm_evals = (long)json_integer_value(json_object_get(j, "evaluations"));
            eta_refine = json_number_value(json_object_get(json_object_get(j, "detail"), "eta_s"));
            t_refine = now_s();
        }
        if (!strcmp(phase_of(j), "refinement")) { /* live figures while the refinement runs on the pool */
            long ev = (long)json_integer_value(json_object_get(j, "evaluations"));
            if (last_refine >= 0 && p > last_refine && ev > last_refine_evals) refine_moves++;
            last_refine = p;
            last_refine_evals = ev;
        }
        int running = !strcmp(state, "running") || !strcmp(state, "queued");
        json_decref(j);
        if (!running) break;
        sleep_ms(2);
    }
    pthread_join(th, NULL);
    db_job_clear(&t.row);
    assert_int_equal(t.out, API_JOB_DONE);
    json_t *j = get_job(id);
    json_t *r = json_object_get(j, "result");
    double err = json_number_value(json_object_get(r, "error"));
    long evals = (long)json_integer_value(json_object_get(r, "evaluations"));
    printf("   refinement began at progress %.4f after %ld of %ld evaluations (ETA then %.2f s, took %.2f s)\n",
           at_refine, swarm_evals, evals, eta_refine, now_s() - t_refine);
    printf("   during the refinement: progress advanced %d times, up to %.4f at %ld evaluations\n", refine_moves,
           last_refine, last_refine_evals);
    printf("   finished: best_error %.6g %s, %lld evaluations; result %.6g Pa, %ld evaluations\n",
           json_number_value(json_object_get(j, "best_error")), json_string_value(json_object_get(j, "error_unit")),
           (long long)json_integer_value(json_object_get(j, "evaluations")), err, evals);
    assert_true(saw_swarm);
    assert_int_equal(falls, 0);
    /* the refinement is reported as such, at a fraction that leaves it its share */
    assert_true(at_refine >= 0);
    assert_true(swarm_evals > 0 && evals > swarm_evals);
    assert_true(at_refine < 0.5);
    assert_true(refine_moves >= 1); /* not frozen at its start for the whole phase */
    /* the finished job's figures are its result's */
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    assert_float_equal(json_number_value(json_object_get(j, "progress")), 1.0, 1e-12);
    assert_float_equal(json_number_value(json_object_get(j, "best_error")), err, 1e-9 * fmax(1, err));
    assert_int_equal(json_integer_value(json_object_get(j, "evaluations")), evals);
    assert_string_equal(json_string_value(json_object_get(j, "error_unit")), "Pa");
    assert_string_equal(json_string_value(json_object_get(j, "phase")), "done");
    /* a model without a name is named after its dataset, mode and job */
    char path[64], want[64];
    snprintf(path, sizeof path, "/models/%lld", (long long)json_integer_value(json_object_get(j, "model_id")));
    json_decref(j);
    long st;
    json_t *m = call("GET", path, NULL, &st);
    const char *name = json_string_value(json_object_get(m, "name"));
    printf("   model name: %s\n", name);
    assert_non_null(strstr(name, "progress run"));
    assert_non_null(strstr(name, "per condition"));
    snprintf(want, sizeof want, "job %lld", (long long)id);
    assert_non_null(strstr(name, want));
    json_decref(m);
}

#define PARETO_BODY                                                                                          \
    "{\"dataset_id\":%lld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],"                              \
    "\"swarm\":{\"particles\":6,\"iterations\":2,\"stall_generations\":2,\"tolerance\":0,\"refine\":false}," \
    "\"pareto\":{\"group_a\":[\"a\",\"d\"],\"group_b\":[\"b\",\"c\"],\"points\":15}}"

static int count_models(void)
{
    long st;
    json_t *l = call("GET", "/models", NULL, &st);
    int n = (int)json_array_size(json_object_get(l, "models"));
    json_decref(l);
    return n;
}

/* Waits until the job is in its Pareto phase with k >= 1 points done. */
static void wait_pareto(int64_t id)
{
    for (int i = 0; i < 30000; i++) {
        json_t *j = get_job(id);
        int in = !strcmp(phase_of(j), "pareto") && json_integer_value(json_object_get(j, "iteration")) >= 2 + 2 + 1;
        const char *state = json_string_value(json_object_get(j, "state"));
        int over = strcmp(state, "running") != 0;
        json_decref(j);
        if (in) return;
        if (over) fail_msg("job %lld ended before its Pareto phase", (long long)id);
        sleep_ms(2);
    }
    fail_msg("no Pareto phase");
}

static size_t front_of(int64_t model)
{
    char path[64];
    long st;
    snprintf(path, sizeof path, "/models/%lld", (long long)model);
    json_t *m = call("GET", path, NULL, &st);
    size_t n = json_array_size(json_object_get(
        json_object_get(json_object_get(json_array_get(json_object_get(m, "points"), 0), "fit"), "pareto"), "front"));
    json_decref(m);
    return n;
}

static void test_cancel_in_pareto(void **state)
{
    (void)state;
    char body[512];
    snprintf(body, sizeof body, PARETO_BODY, (long long)dataset_id);
    int models = count_models();
    job_thread t;
    pthread_t th;
    int64_t id = start_job(body, &t, &th, "test:2:0");
    wait_pareto(id);
    assert_int_equal(db_job_cancel(conn(), id), DB_OK); /* as DELETE /jobs/{id} */
    pthread_join(th, NULL);
    db_job_clear(&t.row);
    json_t *j = get_job(id);
    printf("   cancelled in the Pareto phase: %s\n", json_string_value(json_object_get(j, "state")));
    assert_int_equal(t.out, API_JOB_CANCELLED);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "cancelled");
    assert_null(json_object_get(j, "model_id"));
    json_decref(j);
    assert_int_equal(count_models(), models); /* no model with a truncated front */
}

static void test_stop_in_pareto_resumes(void **state)
{
    (void)state;
    char body[512];
    snprintf(body, sizeof body, PARETO_BODY, (long long)dataset_id);
    /* an uninterrupted run: its front */
    job_thread t;
    pthread_t th;
    int64_t id = start_job(body, &t, &th, "test:3:0");
    pthread_join(th, NULL);
    db_job_clear(&t.row);
    assert_int_equal(t.out, API_JOB_DONE);
    json_t *j = get_job(id);
    size_t whole = front_of(json_integer_value(json_object_get(j, "model_id")));
    json_decref(j);
    /* the same job stopped (shutdown) in its Pareto phase, then resumed */
    id = start_job(body, &t, &th, "test:3:1");
    wait_pareto(id);
    atomic_store(&t.stop, 1);
    pthread_join(th, NULL);
    db_job_clear(&t.row);
    assert_int_equal(t.out, API_JOB_STOPPED);
    db_job_row row = {0};
    assert_int_equal(db_job_get(conn(), id, &row), DB_OK);
    assert_string_equal(row.state, "running"); /* not succeeded with a part of the front */
    assert_true(row.lease_expires == 0 && row.checkpoint_len > 0);
    assert_true(row.model_id == 0);
    db_job_clear(&row);
    memset(&t, 0, sizeof t);
    assert_int_equal(api_job_claim(&ctx, conn(), "test:3:2", &t.row), 1);
    assert_true(t.row.id == id && t.row.attempts == 2);
    atomic_init(&t.stop, 0);
    t.env = (api_job_env){.owner = "test:3:2", .stop = &t.stop, .lease_s = 60};
    assert_int_equal(api_job_run(&ctx, conn(), &t.row, &t.env), API_JOB_DONE);
    db_job_clear(&t.row);
    j = get_job(id);
    size_t resumed = front_of(json_integer_value(json_object_get(j, "model_id")));
    json_decref(j);
    printf("   Pareto front: %zu points uninterrupted, %zu after a stop and resume (of 15 tried)\n", whole, resumed);
    assert_true(whole >= 2);
    assert_int_equal(resumed, whole);
}

/* ---- views ---- */

static void test_stale_lease(void **state)
{
    (void)state;
    char err[256];
    int64_t id = db_job_create(conn(), "identify", "{}", NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_true(db_job_claim(conn(), "test:4:0", 0.05, &row) == id); /* a worker that then dies */
    assert_int_equal(db_job_progress(conn(), id, "test:4:0", 0.4, 7, 70, 2.5, NULL, NULL, 0), DB_OK);
    json_t *j = get_job(id);
    assert_string_equal(json_string_value(json_object_get(j, "lease")), "held");
    assert_true(json_is_false(json_object_get(j, "stale")));
    json_decref(j);
    sleep_ms(120);
    j = get_job(id);
    printf("   lease %s, stale %s, expired %.2f s ago\n", json_string_value(json_object_get(j, "lease")),
           json_is_true(json_object_get(j, "stale")) ? "true" : "false",
           json_number_value(json_object_get(j, "lease_expired_s")));
    assert_string_equal(json_string_value(json_object_get(j, "state")), "running");
    assert_string_equal(json_string_value(json_object_get(j, "lease")), "expired");
    assert_true(json_is_true(json_object_get(j, "stale")));
    assert_true(json_number_value(json_object_get(j, "lease_expired_s")) > 0);
    json_decref(j);
    assert_int_equal(db_job_finish(conn(), id, "test:4:0", "cancelled", NULL, "test", 0), DB_OK);
    db_job_clear(&row);
}

static void test_lists_are_summaries(void **state)
{
    (void)state;
    char err[256];
    /* a processing job's result with a large quality part */
    json_t *q = json_array();
    for (int i = 0; i < 200; i++) {
        json_t *psd = json_array();
        for (int k = 0; k < 500; k++) json_array_append_new(psd, json_real(1e-4 * k));
        json_array_append_new(q,
                              json_pack("{s:i,s:{s:f,s:o}}", "index", i, "residual", "df_hz", 2.0, "psd_pa2_hz", psd));
    }
    json_t *res = json_pack("{s:i,s:i,s:o}", "dataset_id", 1, "observers", 200, "quality", q);
    char *rs = json_dumps(res, JSON_COMPACT);
    json_decref(res);
    size_t big = strlen(rs);
    int64_t id = db_job_create(conn(), "process", "{}", NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_true(db_job_claim(conn(), "test:5:0", 60, &row) == id);
    /* a processing job's progress: per cent of its runs, no error figure */
    assert_int_equal(db_job_progress(conn(), id, "test:5:0", 0.95, 100, 0, 0, "{\"phase\":\"processing\"}", NULL, 0),
                     DB_OK);
    json_t *j = get_job(id);
    assert_null(json_object_get(j, "best_error"));
    json_decref(j);
    assert_int_equal(db_job_finish(conn(), id, "test:5:0", "succeeded", rs, NULL, 0), DB_OK);
    free(rs);
    db_job_clear(&row);
    long st;
    json_t *l = call("GET", "/jobs", NULL, &st);
    char *lt = json_dumps(l, JSON_COMPACT);
    json_t *first = json_array_get(json_object_get(l, "jobs"), 0);
    assert_int_equal(json_integer_value(json_object_get(first, "id")), id);
    assert_null(json_object_get(first, "result"));
    assert_non_null(json_object_get(first, "result_href"));
    size_t list_len = strlen(lt);
    free(lt);
    json_decref(l);
    char path[96];
    snprintf(path, sizeof path, "/jobs/%lld", (long long)id);
    j = call("GET", path, NULL, &st);
    char *jt = json_dumps(j, JSON_COMPACT);
    size_t job_len = strlen(jt);
    free(jt);
    json_t *qr = json_object_get(json_object_get(j, "result"), "quality");
    assert_int_equal(json_integer_value(json_object_get(qr, "count")), 200);
    snprintf(path, sizeof path, "/jobs/%lld/result/quality", (long long)id);
    assert_string_equal(json_string_value(json_object_get(qr, "href")), path);
    assert_int_equal(json_integer_value(json_object_get(json_object_get(j, "result"), "observers")), 200);
    json_decref(j);
    json_t *qq = call("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    assert_int_equal(json_array_size(json_object_get(qq, "quality")), 200);
    json_decref(qq);
    snprintf(path, sizeof path, "/jobs/%lld?include=quality", (long long)id);
    j = call("GET", path, NULL, &st);
    assert_int_equal(json_array_size(json_object_get(json_object_get(j, "result"), "quality")), 200);
    json_decref(j);
    printf("   result %zu bytes; GET /jobs %zu bytes, GET /jobs/{id} %zu bytes\n", big, list_len, job_len);
    assert_true(list_len < big / 20 && job_len < big / 20);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_progress_covers_refinement), cmocka_unit_test(test_cancel_in_pareto),
        cmocka_unit_test(test_stop_in_pareto_resumes),     cmocka_unit_test(test_stale_lease),
        cmocka_unit_test(test_lists_are_summaries),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
