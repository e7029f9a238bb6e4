/* test_job_life.c — the life of a claimed job (api/jobs.h) on a temporary
 * store: each outcome a runner returns leaves its one effect in the store
 * (failed with the message and the dataset link, cancelled, released with
 * the checkpoint kept, nothing at all for a lost lease), a job of an unknown
 * kind fails with a message, and the monitor turns a cancel request or a
 * lease taken by another worker into env->cancel / env->lost within a
 * second. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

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
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
