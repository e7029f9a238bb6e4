/* test_job_life.c — the life of a claimed job (api/jobs.h) on a temporary
 * store: each outcome a runner returns leaves its one effect in the store
 * (failed with the message and the dataset link, cancelled, released with
 * the checkpoint kept, nothing at all for a lost lease), a job of an unknown
 * kind fails with a message, and the monitor turns a cancel request or a
 * lease taken by another worker into env->cancel / env->lost within a
 * second; a real identification stopped as at shutdown leaves its
 * checkpoint and is resumed from it without redoing its generations. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "api/jobs.h"
#include "tests/support/store.h"

#define OWNER "test:1:0"

static api_ctx ctx;
static char dir[64];
static int64_t dataset_id;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static db_conn *conn(void)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    return c;
}

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    int64_t rid = c ? db_rotor_put(c, "r", "{\"name\":\"r\"}", err, sizeof err) : -1;
    dataset_id = rid > 0 ? db_dataset_put(c, "d", "synthetic", rid, "{\"name\":\"d\"}", 1, 1, err, sizeof err) : -1;
    if (dataset_id <= 0) fprintf(stderr, "setup: %s\n", err);
    return dataset_id > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* A new job of kind claimed by OWNER into *row. */
static int64_t claimed(const char *kind, db_job_row *row)
{
    char err[256];
    db_conn *c = conn();
    int64_t id = db_job_create(c, kind, "{}", NULL, NULL, NULL, err, sizeof err);
    assert_true(id > 0);
    memset(row, 0, sizeof *row);
    assert_int_equal(api_job_claim(&ctx, c, OWNER, row), 1);
    assert_true(row->id == id);
    return id;
}

static void reread(int64_t id, db_job_row *row)
{
    db_job_clear(row);
    assert_int_equal(db_job_get(conn(), id, row), DB_OK);
}

/* ---- runners with a fixed end ---- */

static api_job_outcome run_failed(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x, (void)c, (void)job;
    env->dataset_id = dataset_id;
    return api_job_fail(env, "the dataset has %d conditions", 0);
}

static api_job_outcome run_cancelled(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x, (void)c, (void)job, (void)env;
    return API_JOB_CANCELLED;
}

static const unsigned char ckpt[] = {1, 2, 3, 4, 5, 6, 7, 8};

/* Writes progress with a checkpoint, then stops as at shutdown. */
static api_job_outcome run_stopped(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x;
    assert_int_equal(api_job_progress(c, job, env, 0.5, 7, 70, 0.25, "{\"generation\":7}", ckpt, sizeof ckpt), DB_OK);
    atomic_store(env->stop, 1);
    assert_true(api_job_should_stop(env));
    return api_job_stop_outcome(env);
}

static api_job_outcome run_lost(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x, (void)c, (void)job;
    env->dataset_id = dataset_id; /* must not be written either */
    snprintf(env->message, sizeof env->message, "must not be written");
    return API_JOB_LOST;
}

static void run(db_job_row *row, api_job_runner r, api_job_outcome want)
{
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run_with(&ctx, conn(), row, &env, r), want);
}

static void test_failed(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    run(&row, run_failed, API_JOB_FAILED);
    reread(id, &row);
    assert_string_equal(row.state, "failed");
    assert_string_equal(row.error, "the dataset has 0 conditions");
    assert_true(row.dataset_id == dataset_id);
    assert_non_null(row.finished_at);
    assert_null(row.lease_owner);
    db_job_clear(&row);
}

static void test_cancelled(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    run(&row, run_cancelled, API_JOB_CANCELLED);
    reread(id, &row);
    assert_string_equal(row.state, "cancelled");
    assert_string_equal(row.error, "cancelled by request");
    assert_non_null(row.finished_at);
    db_job_clear(&row);
}

static void test_stopped(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    run(&row, run_stopped, API_JOB_STOPPED);
    reread(id, &row);
    /* not finished: released, so the next claim takes it up at once, with the checkpoint */
    assert_string_equal(row.state, "running");
    assert_null(row.finished_at);
    assert_null(row.error);
    assert_true(row.lease_expires == 0);
    assert_true(row.iteration == 7);
    assert_int_equal(row.checkpoint_len, sizeof ckpt);
    assert_memory_equal(row.checkpoint, ckpt, sizeof ckpt);
    db_job_clear(&row);
    db_job_row again = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), "test:1:1", &again), 1);
    assert_true(again.id == id);
    assert_true(again.attempts == 2);
    assert_int_equal(again.checkpoint_len, sizeof ckpt);
    assert_memory_equal(again.checkpoint, ckpt, sizeof ckpt);
    /* end it, so that later tests claim their own jobs */
    assert_int_equal(db_job_finish(conn(), id, "test:1:1", "cancelled", NULL, "test", 0), DB_OK);
    db_job_clear(&again);
}

static void test_lost(void **state)
{
    (void)state;
    db_job_row row, before = {0};
    int64_t id = claimed("identify", &row);
    assert_int_equal(db_job_get(conn(), id, &before), DB_OK);
    run(&row, run_lost, API_JOB_LOST);
    reread(id, &row);
    assert_string_equal(row.state, "running");
    assert_string_equal(row.lease_owner, OWNER);
    assert_null(row.error);
    assert_null(row.finished_at);
    assert_true(row.dataset_id == 0);
    assert_true(row.progress == before.progress && row.iteration == before.iteration);
    assert_true(row.lease_expires >= before.lease_expires); /* the monitor may have heartbeaten */
    db_job_clear(&before);
    assert_int_equal(db_job_finish(conn(), id, OWNER, "cancelled", NULL, "test", 0), DB_OK);
    db_job_clear(&row);
}

static void test_unknown_kind(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("astrology", &row);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run(&ctx, conn(), &row, &env), API_JOB_FAILED);
    assert_true(api_job_outcome_final(API_JOB_FAILED));
    reread(id, &row);
    assert_string_equal(row.state, "failed");
    assert_non_null(row.error);
    assert_non_null(strstr(row.error, "no runner for jobs of kind \"astrology\""));
    db_job_clear(&row);
}

/* ---- the monitor ---- */

static double waited_s;

/* Requests the cancel itself, as DELETE /jobs/{id} does, and waits for the monitor. */
static api_job_outcome run_until_cancel(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x;
    assert_true(env->monitored);
    assert_false(api_job_should_stop(env));
    double t0 = now_s();
    assert_int_equal(db_job_cancel(c, job->id), DB_OK);
    while (!api_job_should_stop(env) && now_s() - t0 < 5) sleep_ms(10);
    waited_s = now_s() - t0;
    assert_true(atomic_load(&env->cancel));
    assert_false(atomic_load(&env->lost));
    return api_job_stop_outcome(env);
}

static void test_monitor_cancel(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    run(&row, run_until_cancel, API_JOB_CANCELLED);
    printf("   cancel seen after %.3f s\n", waited_s);
    assert_true(waited_s < 1.0);
    reread(id, &row);
    assert_string_equal(row.state, "cancelled");
    db_job_clear(&row);
}

/* Gives the lease away under the monitor: another worker claims the job. */
static api_job_outcome run_until_lost(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x;
    assert_int_equal(db_job_release(c, job->id, env->owner), DB_OK);
    db_job_row other = {0};
    assert_true(db_job_claim(c, "test:2:0", 60, &other) == job->id);
    db_job_clear(&other);
    double t0 = now_s();
    while (!api_job_should_stop(env) && now_s() - t0 < 5) sleep_ms(10);
    waited_s = now_s() - t0;
    assert_true(atomic_load(&env->lost));
    /* a progress write under a lost lease is refused */
    assert_int_equal(api_job_progress(c, job, env, 0.9, 9, 9, 0, NULL, NULL, 0), DB_ECONFLICT);
    return api_job_stop_outcome(env);
}

static void test_monitor_lost(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    run(&row, run_until_lost, API_JOB_LOST);
    assert_true(waited_s < 1.0);
    reread(id, &row);
    assert_string_equal(row.state, "running");
    assert_string_equal(row.lease_owner, "test:2:0"); /* the other worker's, untouched */
    assert_null(row.error);
    assert_int_equal(db_job_finish(conn(), id, "test:2:0", "cancelled", NULL, "test", 0), DB_OK);
    db_job_clear(&row);
}

/* A runner called without api_job_run (no monitor) sees a cancel through its progress writes. */
static void test_progress_without_monitor(void **state)
{
    (void)state;
    db_job_row row;
    int64_t id = claimed("identify", &row);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_progress(conn(), &row, &env, 0.1, 1, 1, 1, NULL, NULL, 0), DB_OK);
    assert_false(api_job_should_stop(&env));
    assert_int_equal(db_job_cancel(conn(), id), DB_OK);
    assert_int_equal(api_job_progress(conn(), &row, &env, 0.2, 2, 2, 1, NULL, NULL, 0), DB_OK);
    assert_true(api_job_should_stop(&env));
    assert_int_equal(api_job_stop_outcome(&env), API_JOB_CANCELLED);
    api_job_finish(conn(), &row, &env, API_JOB_CANCELLED);
    reread(id, &row);
    assert_string_equal(row.state, "cancelled");
    db_job_clear(&row);
}

/* The real runners end through the same path: an identification of a
 * dataset that is gone fails with a message naming it. */
static void test_identify_dataset_gone(void **state)
{
    (void)state;
    char err[256];
    db_conn *c = conn();
    int64_t id = db_job_create(c, "identify", "{\"dataset_id\":987654}", NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_int_equal(api_job_claim(&ctx, c, OWNER, &row), 1);
    assert_true(row.id == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run(&ctx, c, &row, &env), API_JOB_FAILED);
    reread(id, &row);
    assert_string_equal(row.state, "failed");
    assert_non_null(strstr(row.error, "dataset 987654 is gone"));
    db_job_clear(&row);
}

/* A job whose server was killed (kill -9) is taken up at the next start at
 * once, not after its lease (issue 19): the owner's pid is gone. A job of a
 * live process, or of this one, is left alone. */
static void test_orphan_reclaimed(void **state)
{
    (void)state;
    pid_t child = fork();
    if (child == 0) _exit(0);
    assert_true(child > 0);
    waitpid(child, NULL, 0); /* its pid is now free: a dead owner */
    char host[64] = "host", dead[96], alive[96], self[96], err[256];
    gethostname(host, sizeof host - 1);
    snprintf(dead, sizeof dead, "%s:%d:0", host, (int)child);
    snprintf(alive, sizeof alive, "%s:%d:0", host, (int)getppid());
    snprintf(self, sizeof self, "%s:%d:3", host, (int)getpid());
    const char *owners[3] = {dead, alive, self};
    int64_t ids[3];
    for (int k = 0; k < 3; k++) {
        ids[k] = db_job_create(conn(), "identify", "{}", NULL, NULL, NULL, err, sizeof err);
        db_job_row row = {0};
        assert_true(db_job_claim(conn(), owners[k], 600, &row) == ids[k]); /* a long lease */
        db_job_clear(&row);
    }
    assert_int_equal(api_job_reclaim_orphans(&ctx, host), 1);
    db_job_row row = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), "test:9:0", &row), 1); /* at once */
    assert_true(row.id == ids[0] && row.attempts == 2);
    db_job_clear(&row);
    assert_int_equal(api_job_claim(&ctx, conn(), "test:9:1", &row), 0); /* the others keep their leases */
    assert_int_equal(db_job_finish(conn(), ids[0], "test:9:0", "cancelled", NULL, "test", 0), DB_OK);
    for (int k = 1; k < 3; k++)
        assert_int_equal(db_job_finish(conn(), ids[k], owners[k], "cancelled", NULL, "test", 0), DB_OK);
}

/* ---- a real identification stopped as at shutdown, then resumed ---- */

static json_t *post(const char *path, const char *body)
{
    api_request rq = {
        .method = "POST", .path = path, .raw_body = body, .raw_len = strlen(body), .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    if (res.status >= 300) fail_msg("%s: %d %s", path, res.status, json_dumps(res.json, 0));
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

/* A dataset of engine-made signals at four observers. */
static int64_t synthetic_dataset(void)
{
    const char *rotor = "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,"
                        "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}";
    const char *cond = "{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}";
    char req[2048];
    snprintf(req, sizeof req,
             "{\"rotor\":%s,\"condition\":%s,\"samples\":128,\"effects\":{\"bvi\":false},"
             "\"params\":{\"gamma0\":1.1,\"C\":1.05,\"T0\":0.97,\"T1s\":-0.04,\"D0\":0.07},"
             "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25},"
             "{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
             "{\"azimuth_deg\":120,\"elevation_deg\":45,\"radius_m\":3.25},"
             "{\"azimuth_deg\":90,\"elevation_deg\":20,\"radius_m\":3.25}]}",
             rotor, cond);
    json_t *th = post("/timehistory", req);
    json_t *obs = json_array();
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o) json_array_append_new(
        obs,
        json_pack("{s:s,s:O,s:O,s:O,s:O,s:O,s:f}", "label", (char[]){(char)('a' + i), 0}, "azimuth_deg",
                  json_object_get(o, "azimuth_deg"), "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m",
                  json_object_get(o, "radius_m"), "sample_rate_hz", json_object_get(th, "sample_rate_hz"),
                  "pressure_pa", json_object_get(o, "pressure_pa"), "noise_pa", 0.01));
    json_t *ds = json_pack("{s:s,s:s,s:o,s:[{s:s,s:o,s:s,s:o}]}", "name", "job life", "source", "synthetic", "rotor",
                           json_loads(rotor, 0, NULL), "conditions", "label", "baseline", "condition",
                           json_loads(cond, 0, NULL), "phase_reference", "once_per_rev", "observers", obs);
    json_decref(th);
    char *text = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    json_t *r = post("/datasets", text);
    free(text);
    int64_t id = json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    assert_true(id > 0);
    return id;
}

typedef struct {
    db_job_row *row;
    api_job_env *env;
    api_job_outcome out;
} job_thread;

static void *job_main(void *arg)
{
    job_thread *t = arg;
    char err[128];
    t->out = api_job_run(&ctx, db_conn_get(ctx.store, err, sizeof err), t->row, t->env);
    return NULL;
}

#define SWARM_PARTICLES   12
#define SWARM_GENERATIONS 16

static void test_identify_stop_resume(void **state)
{
    (void)state;
    int64_t ds = synthetic_dataset();
    char body[512], err[256];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%lld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\",\"C\",\"rr\"],"
             "\"swarm\":{\"particles\":%d,\"iterations\":%d,\"stall_generations\":%d,\"tolerance\":0,"
             "\"refine\":false},\"samples\":128}",
             (long long)ds, SWARM_PARTICLES, SWARM_GENERATIONS, SWARM_GENERATIONS);
    db_conn *c = conn();
    int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_int_equal(api_job_claim(&ctx, c, OWNER, &row), 1);
    assert_true(row.id == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    job_thread t = {&row, &env, API_JOB_DONE};
    pthread_t th;
    assert_int_equal(pthread_create(&th, NULL, job_main, &t), 0);
    db_job_row now = {0};
    for (int k = 0; k < 2000; k++) { /* a few generations checkpointed, then shut down */
        db_job_clear(&now);
        assert_int_equal(db_job_get(c, id, &now), DB_OK);
        if (now.iteration >= 3 || strcmp(now.state, "running")) break;
        sleep_ms(5);
    }
    atomic_store(&stop, 1);
    pthread_join(th, NULL);
    db_job_clear(&now);
    db_job_clear(&row);
    assert_int_equal(t.out, API_JOB_STOPPED);
    reread(id, &now);
    assert_string_equal(now.state, "running");
    assert_true(now.lease_expires == 0); /* released */
    assert_null(now.error);
    assert_true(now.iteration >= 3 && now.iteration < SWARM_GENERATIONS);
    assert_true(now.checkpoint_len > 0);
    long first = (long)now.evaluations;
    printf("   stopped after generation %lld, %ld evaluations\n", (long long)now.iteration, first);
    db_job_clear(&now);
    /* the next claim (attempt 2) resumes from the checkpoint and finishes */
    assert_int_equal(api_job_claim(&ctx, c, "test:1:1", &row), 1);
    assert_true(row.id == id && row.attempts == 2 && row.checkpoint_len > 0);
    atomic_store(&stop, 0);
    api_job_env env2 = {.owner = "test:1:1", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run(&ctx, c, &row, &env2), API_JOB_DONE);
    reread(id, &row);
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    assert_true(row.model_id > 0);
    /* one run's worth of evaluations (no generation redone): the swarm's
     * generations, plus the final solve; a second run would double it */
    printf("   resumed: %lld evaluations in all for %d generations of %d\n", (long long)row.evaluations,
           SWARM_GENERATIONS, SWARM_PARTICLES);
    assert_true(row.evaluations > first);
    assert_true(row.evaluations <= SWARM_PARTICLES * (SWARM_GENERATIONS + 1) + 5);
    db_job_clear(&row);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_failed),
        cmocka_unit_test(test_cancelled),
        cmocka_unit_test(test_stopped),
        cmocka_unit_test(test_lost),
        cmocka_unit_test(test_unknown_kind),
        cmocka_unit_test(test_monitor_cancel),
        cmocka_unit_test(test_monitor_lost),
        cmocka_unit_test(test_progress_without_monitor),
        cmocka_unit_test(test_identify_dataset_gone),
        cmocka_unit_test(test_orphan_reclaimed),
        cmocka_unit_test(test_identify_stop_resume),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
