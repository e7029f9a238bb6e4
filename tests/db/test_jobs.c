/*
 * test_jobs.c — the job queue: lifecycle, leases and their expiry, cancel,
 * idempotency keys (also two threads racing on two connections), concurrent
 * claimers, listing. Each test works in its own mkdtemp directory under /tmp.
 */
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
#include <unistd.h>

#include "db/db.h"
#include "tests/db/pg_fixture.h"

typedef struct {
    char dir[64], path[256];
    db_store *s;
    db_conn *c;
} fixture;

static int teardown(void **state)
{
    fixture *f = *state;
    static const char *const suffix[] = {"", "-wal", "-shm"};
    char p[300];
    db_store_close(f->s);
    for (size_t i = 0; i < sizeof suffix / sizeof *suffix; i++) {
        snprintf(p, sizeof p, "%s%s", f->path, suffix[i]);
        unlink(p);
    }
    rmdir(f->dir);
    free(f);
    return 0;
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    char err[256] = "";
    snprintf(f->dir, sizeof f->dir, "/tmp/frame-jobs-XXXXXX");
    if (!mkdtemp(f->dir)) {
        free(f);
        return -1;
    }
    snprintf(f->path, sizeof f->path, "%s/frame.db", f->dir);
    if (test_pg_uri()) {
        snprintf(f->path, sizeof f->path, "%s", test_pg_uri());
        if (test_pg_reset() < 0) {
            rmdir(f->dir);
            free(f);
            return -1;
        }
    }
    f->s = db_store_open(f->path, err, sizeof err);
    f->c = f->s ? db_conn_get(f->s, err, sizeof err) : NULL;
    *state = f;
    if (f->c) return 0;
    fprintf(stderr, "open: %s\n", err);
    teardown(state);
    return -1;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

static const char request[] = "{\"dataset_id\":3,\"effects\":[\"bvi\"],\"swarm\":48}";

static int64_t create(db_conn *c, const char *key, const char *hash, int *existing)
{
    char err[256] = "";
    int64_t id = db_job_create(c, "identify", request, key, hash, existing, err, sizeof err);
    if (id <= 0) fprintf(stderr, "create: %s\n", err);
    return id;
}

static int64_t make_model(db_conn *c)
{
    int64_t rotor = db_rotor_put(c, "UH-60A", "{\"radius_m\":8.18}", NULL, 0);
    db_model_row m = {.name = "identified", .rotor_id = rotor, .mode = "bvi"};
    int64_t id = db_model_put(c, &m, NULL, 0);
    assert_true(id > 0);
    return id;
}

static int count_model(const db_model_row *row, void *ud)
{
    (void)row;
    ++*(int *)ud;
    return 0;
}

static int count_point(const db_point_row *row, void *ud)
{
    (void)row;
    ++*(int *)ud;
    return 0;
}

static void test_lifecycle(void **state)
{
    fixture *f = *state;
    int existing = -1, cancel = -1;
    int64_t id = create(f->c, NULL, NULL, &existing);
    assert_true(id > 0);
    assert_int_equal(existing, 0);

    db_job_row j = {0};
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "queued");
    assert_string_equal(j.kind, "identify");
    assert_string_equal(j.request_json, request);
    assert_int_equal(j.attempts, 0);
    assert_null(j.started_at);
    assert_null(j.lease_owner);
    assert_non_null(j.created_at);
    db_job_clear(&j);

    double before = (double)time(NULL);
    assert_int_equal(db_job_claim(f->c, "host-a:101:1", 30, &j), id);
    assert_string_equal(j.state, "running");
    assert_string_equal(j.lease_owner, "host-a:101:1");
    assert_int_equal(j.attempts, 1);
    assert_non_null(j.started_at);
    assert_true(j.lease_expires >= before + 29 && j.lease_expires <= before + 32);
    db_job_clear(&j);

    const unsigned char ckpt[] = {0x46, 0x52, 0x00, 0x4d, 0xff, 0x01};
    assert_int_equal(
        db_job_progress(f->c, id, "host-a:101:1", 0.375, 12, 576, 2.25e-3, "{\"generation\":12}", ckpt, sizeof ckpt),
        DB_OK);
    assert_int_equal(db_job_heartbeat(f->c, id, "host-a:101:1", 30, &cancel), DB_OK);
    assert_int_equal(cancel, 0);
    /* NULL progress_json and checkpoint keep the stored ones. */
    assert_int_equal(db_job_progress(f->c, id, "host-a:101:1", 0.5, 16, 768, 1.5e-3, NULL, NULL, 0), DB_OK);
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_true(j.progress == 0.5);
    assert_int_equal(j.iteration, 16);
    assert_int_equal(j.evaluations, 768);
    assert_true(j.best_error == 1.5e-3);
    assert_string_equal(j.progress_json, "{\"generation\":12}");
    assert_int_equal(j.checkpoint_len, sizeof ckpt);
    assert_memory_equal(j.checkpoint, ckpt, sizeof ckpt);
    db_job_clear(&j);

    int64_t model = make_model(f->c);
    assert_int_equal(db_job_finish(f->c, id, "host-a:101:1", "succeeded", "{\"model_id\":1}", NULL, model), DB_OK);
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "succeeded");
    assert_non_null(j.finished_at);
    assert_null(j.lease_owner);
    assert_true(j.lease_expires == 0);
    assert_true(j.progress == 1.0);
    assert_int_equal(j.model_id, model);
    assert_string_equal(j.result_json, "{\"model_id\":1}");
    db_job_clear(&j);

    /* Done is done. */
    assert_int_equal(db_job_claim(f->c, "host-b:7:1", 30, &j), 0);
    assert_null(j.state);
    assert_int_equal(db_job_finish(f->c, id, "host-a:101:1", "failed", NULL, "again", 0), DB_ECONFLICT);
    assert_int_equal(db_job_heartbeat(f->c, id, "host-a:101:1", 30, &cancel), DB_ECONFLICT);
}

static void test_second_claimer_cannot_claim_leased_job(void **state)
{
    fixture *f = *state;
    int64_t a = create(f->c, NULL, NULL, NULL), b = create(f->c, NULL, NULL, NULL);
    assert_int_equal(db_job_claim(f->c, "w1", 30, NULL), a); /* oldest first */
    assert_int_equal(db_job_claim(f->c, "w2", 30, NULL), b);
    assert_int_equal(db_job_claim(f->c, "w3", 30, NULL), 0);
    /* Another worker cannot drive a job it does not hold. */
    assert_int_equal(db_job_heartbeat(f->c, a, "w2", 30, NULL), DB_ECONFLICT);
    assert_int_equal(db_job_progress(f->c, a, "w2", 0.1, 1, 1, 1, NULL, NULL, 0), DB_ECONFLICT);
    assert_int_equal(db_job_finish(f->c, a, "w2", "failed", NULL, "not mine", 0), DB_ECONFLICT);
    assert_int_equal(db_job_heartbeat(f->c, 9999, "w1", 30, NULL), DB_ENOTFOUND);
    assert_int_equal(db_job_progress(f->c, 9999, "w1", 0.1, 1, 1, 1, NULL, NULL, 0), DB_ENOTFOUND);
    assert_int_equal(db_job_finish(f->c, 9999, "w1", "failed", NULL, NULL, 0), DB_ENOTFOUND);
    assert_int_equal(db_job_count(f->c, "running"), 2);
}

static void test_expired_lease_is_reclaimed(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    db_job_row first = {0}, j = {0};
    assert_int_equal(db_job_claim(f->c, "w1", 0.05, &first), id);
    assert_int_equal(db_job_progress(f->c, id, "w1", 0.25, 3, 30, 0.125, "{\"g\":3}", "ab", 2), DB_OK);
    assert_int_equal(db_job_claim(f->c, "w2", 30, NULL), 0); /* still leased */
    sleep_s(0.12);
    assert_int_equal(db_job_claim(f->c, "w2", 30, &j), id);
    assert_int_equal(j.attempts, 2);
    assert_string_equal(j.lease_owner, "w2");
    assert_string_equal(j.started_at, first.started_at); /* started once */
    assert_int_equal(j.checkpoint_len, 2);               /* resumes from the checkpoint */
    assert_memory_equal(j.checkpoint, "ab", 2);
    assert_true(j.progress == 0.25);
    db_job_clear(&j);
    db_job_clear(&first);

    int cancel = -1;
    assert_int_equal(db_job_heartbeat(f->c, id, "w1", 30, &cancel), DB_ECONFLICT);
    assert_int_equal(db_job_progress(f->c, id, "w1", 0.3, 4, 40, 0.1, NULL, NULL, 0), DB_ECONFLICT);
    assert_int_equal(db_job_finish(f->c, id, "w1", "succeeded", "{}", NULL, 0), DB_ECONFLICT);
    assert_int_equal(db_job_heartbeat(f->c, id, "w2", 30, &cancel), DB_OK);
    assert_int_equal(cancel, 0);
    assert_int_equal(db_job_finish(f->c, id, "w2", "failed", NULL, "diverged", 0), DB_OK);
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "failed");
    assert_string_equal(j.error, "diverged");
    assert_true(j.progress == 0.25);
    db_job_clear(&j);
}

static void test_lapsed_lease_not_yet_claimed_can_be_renewed(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    assert_int_equal(db_job_claim(f->c, "w1", 0.02, NULL), id);
    sleep_s(0.05);
    assert_int_equal(db_job_heartbeat(f->c, id, "w1", 30, NULL), DB_OK);
    assert_int_equal(db_job_claim(f->c, "w2", 30, NULL), 0);
}

static void test_job_killing_its_workers_fails(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    for (int i = 1; i <= DB_JOB_MAX_ATTEMPTS; i++) {
        db_job_row j = {0};
        assert_int_equal(db_job_claim(f->c, "crashy", 0.01, &j), id);
        assert_int_equal(j.attempts, i);
        db_job_clear(&j);
        sleep_s(0.03);
    }
    assert_int_equal(db_job_claim(f->c, "crashy", 0.01, NULL), 0);
    db_job_row j = {0};
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "failed");
    assert_non_null(strstr(j.error, "lease expired"));
    assert_non_null(j.finished_at);
    db_job_clear(&j);
}

static void test_cancel_queued(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    assert_int_equal(db_job_cancel(f->c, id), DB_OK);
    db_job_row j = {0};
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "cancelled");
    assert_non_null(j.finished_at);
    assert_null(j.started_at);
    db_job_clear(&j);
    assert_int_equal(db_job_claim(f->c, "w1", 30, NULL), 0);
    assert_int_equal(db_job_cancel(f->c, id), DB_ECONFLICT);
    assert_int_equal(db_job_cancel(f->c, 9999), DB_ENOTFOUND);
    assert_int_equal(db_job_cancel(NULL, id), DB_EINVAL);
}

static void test_cancel_running(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    int cancel = -1;
    assert_int_equal(db_job_claim(f->c, "w1", 30, NULL), id);
    assert_int_equal(db_job_progress(f->c, id, "w1", 0.4, 20, 960, 3.5e-4, "{\"g\":20}", NULL, 0), DB_OK);
    assert_int_equal(db_job_cancel(f->c, id), DB_OK);
    assert_int_equal(db_job_cancel(f->c, id), DB_OK); /* asking twice is fine */
    db_job_row j = {0};
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "running"); /* the worker ends it */
    assert_int_equal(j.cancel_requested, 1);
    db_job_clear(&j);
    assert_int_equal(db_job_heartbeat(f->c, id, "w1", 30, &cancel), DB_OK);
    assert_int_equal(cancel, 1);
    assert_int_equal(db_job_finish(f->c, id, "w1", "cancelled", NULL, "cancelled by request", 0), DB_OK);
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "cancelled");
    assert_true(j.progress == 0.4); /* keeps its last progress */
    assert_int_equal(j.iteration, 20);
    assert_non_null(j.finished_at);
    db_job_clear(&j);
    assert_int_equal(db_job_cancel(f->c, id), DB_ECONFLICT);
}

static void test_cancelled_job_of_dead_worker_is_ended(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    assert_int_equal(db_job_claim(f->c, "w1", 0.02, NULL), id);
    assert_int_equal(db_job_cancel(f->c, id), DB_OK);
    sleep_s(0.05);
    assert_int_equal(db_job_claim(f->c, "w2", 30, NULL), 0);
    assert_int_equal(db_job_count(f->c, "cancelled"), 1);
}

static void test_idempotency(void **state)
{
    fixture *f = *state;
    char err[256] = "";
    int existing = -1;
    int64_t a = create(f->c, "req-7f3a", "sha256:aa01", &existing);
    assert_true(a > 0);
    assert_int_equal(existing, 0);
    assert_int_equal(create(f->c, "req-7f3a", "sha256:aa01", &existing), a);
    assert_int_equal(existing, 1);
    assert_int_equal(db_job_create(f->c, "identify", request, "req-7f3a", "sha256:bb02", &existing, err, sizeof err),
                     DB_ECONFLICT);
    assert_int_equal(existing, 0);
    assert_true(strlen(err) > 0);
    assert_int_equal(db_job_create(f->c, "identify", request, "req-7f3a", NULL, &existing, err, sizeof err),
                     DB_ECONFLICT);
    /* No key (NULL or ""): every call is a new job. */
    int64_t b = create(f->c, NULL, "h", NULL), c = create(f->c, NULL, "h", NULL);
    int64_t d = create(f->c, "", "h", NULL), e = create(f->c, "", "h", NULL);
    assert_true(b > a && c > b && d > c && e > d);
    assert_int_equal(db_job_count(f->c, NULL), 5);
    /* Still the same job after it ran. */
    assert_int_equal(db_job_claim(f->c, "w", 30, NULL), a);
    assert_int_equal(create(f->c, "req-7f3a", "sha256:aa01", &existing), a);
    assert_int_equal(existing, 1);

    assert_int_equal(db_job_create(f->c, NULL, request, NULL, NULL, NULL, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_job_create(f->c, "identify", "{bad", NULL, NULL, NULL, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_job_create(NULL, "identify", request, NULL, NULL, NULL, err, sizeof err), DB_EINVAL);
}

/* ---- races between threads, each on its own connection ---- */

typedef struct {
    db_store *s;
    pthread_barrier_t *go;
    const char *key;
    int64_t id;
    int existing;
    db_conn *conn;
} racer;

static void *create_racer(void *arg)
{
    racer *r = arg;
    r->conn = db_conn_get(r->s, NULL, 0);
    pthread_barrier_wait(r->go);
    r->id = db_job_create(r->conn, "identify", request, r->key, "sha256:cafe", &r->existing, NULL, 0);
    return NULL;
}

static void test_idempotency_race(void **state)
{
    fixture *f = *state;
    char key[32];
    pthread_barrier_t go;
    for (int round = 0; round < 25; round++) {
        snprintf(key, sizeof key, "race-%02d", round);
        racer r[2] = {{.s = f->s, .go = &go, .key = key}, {.s = f->s, .go = &go, .key = key}};
        pthread_t t[2];
        pthread_barrier_init(&go, NULL, 2);
        for (int i = 0; i < 2; i++) assert_int_equal(pthread_create(&t[i], NULL, create_racer, &r[i]), 0);
        for (int i = 0; i < 2; i++) pthread_join(t[i], NULL);
        pthread_barrier_destroy(&go);
        assert_non_null(r[0].conn);
        assert_ptr_not_equal(r[0].conn, r[1].conn);
        assert_true(r[0].id > 0);
        assert_int_equal(r[0].id, r[1].id);
        assert_int_equal(r[0].existing + r[1].existing, 1);
    }
    assert_int_equal(db_job_count(f->c, NULL), 25);
}

typedef struct {
    db_store *s;
    pthread_barrier_t *go;
    char owner[16];
    int n;
    int64_t ids[64];
} claimer;

static void *claim_racer(void *arg)
{
    claimer *w = arg;
    db_conn *c = db_conn_get(w->s, NULL, 0);
    pthread_barrier_wait(w->go);
    int64_t id;
    while ((id = db_job_claim(c, w->owner, 30, NULL)) > 0) w->ids[w->n++] = id;
    assert_int_equal(id, 0);
    return NULL;
}

static void test_concurrent_claimers_never_share_a_job(void **state)
{
    fixture *f = *state;
    enum { JOBS = 60, WORKERS = 3 };
    for (int i = 0; i < JOBS; i++) assert_true(create(f->c, NULL, NULL, NULL) > 0);
    pthread_barrier_t go;
    pthread_barrier_init(&go, NULL, WORKERS);
    claimer w[WORKERS];
    pthread_t t[WORKERS];
    for (int i = 0; i < WORKERS; i++) {
        w[i] = (claimer){.s = f->s, .go = &go};
        snprintf(w[i].owner, sizeof w[i].owner, "w%d", i);
        assert_int_equal(pthread_create(&t[i], NULL, claim_racer, &w[i]), 0);
    }
    for (int i = 0; i < WORKERS; i++) pthread_join(t[i], NULL);
    pthread_barrier_destroy(&go);
    int seen[JOBS + 1] = {0}, total = 0;
    for (int i = 0; i < WORKERS; i++)
        for (int k = 0; k < w[i].n; k++) {
            assert_true(w[i].ids[k] >= 1 && w[i].ids[k] <= JOBS);
            assert_int_equal(seen[w[i].ids[k]]++, 0);
            total++;
        }
    assert_int_equal(total, JOBS);
    assert_int_equal(db_job_count(f->c, "running"), JOBS);
}

/* ---- listing ---- */

typedef struct {
    int n;
    int64_t ids[16];
} job_ids;

static int collect_job(const db_job_row *j, void *ud)
{
    job_ids *x = ud;
    assert_null(j->checkpoint);
    assert_non_null(j->state);
    x->ids[x->n++] = j->id;
    return 0;
}

static void test_list_and_count(void **state)
{
    fixture *f = *state;
    int64_t id[5];
    for (int i = 0; i < 5; i++) id[i] = create(f->c, NULL, NULL, NULL);
    assert_int_equal(db_job_claim(f->c, "w", 30, NULL), id[0]);
    assert_int_equal(db_job_progress(f->c, id[0], "w", 0.1, 1, 1, 1, NULL, "blob", 4), DB_OK);
    assert_int_equal(db_job_cancel(f->c, id[3]), DB_OK);
    assert_int_equal(db_job_count(f->c, NULL), 5);
    assert_int_equal(db_job_count(f->c, "queued"), 3);
    assert_int_equal(db_job_count(f->c, "running"), 1);
    assert_int_equal(db_job_count(f->c, "cancelled"), 1);
    assert_int_equal(db_job_count(f->c, "succeeded"), 0);
    assert_int_equal(db_job_count(f->c, "paused"), DB_EINVAL);

    job_ids got = {0};
    assert_int_equal(db_job_list(f->c, NULL, 0, 0, collect_job, &got), DB_OK);
    assert_int_equal(got.n, 5);
    for (int i = 0; i < 5; i++) assert_int_equal(got.ids[i], id[4 - i]); /* newest first */
    got = (job_ids){0};
    assert_int_equal(db_job_list(f->c, "queued", 2, 1, collect_job, &got), DB_OK);
    assert_int_equal(got.n, 2);
    assert_int_equal(got.ids[0], id[2]);
    assert_int_equal(got.ids[1], id[1]);
    got = (job_ids){0};
    assert_int_equal(db_job_list(f->c, "running", 0, 0, collect_job, &got), DB_OK);
    assert_int_equal(got.n, 1);
    assert_int_equal(db_job_list(f->c, "nonsense", 0, 0, collect_job, &got), DB_EINVAL);
    assert_int_equal(db_job_list(f->c, NULL, 0, 0, NULL, NULL), DB_EINVAL);
}

static void test_bad_arguments(void **state)
{
    fixture *f = *state;
    int64_t id = create(f->c, NULL, NULL, NULL);
    db_job_row j = {0};
    assert_int_equal(db_job_claim(f->c, NULL, 30, &j), DB_EINVAL);
    assert_int_equal(db_job_claim(f->c, "", 30, &j), DB_EINVAL);
    assert_int_equal(db_job_claim(f->c, "w", 0, &j), DB_EINVAL);
    assert_int_equal(db_job_claim(f->c, "w", NAN, &j), DB_EINVAL);
    assert_int_equal(db_job_claim(NULL, "w", 30, &j), DB_EINVAL);
    assert_int_equal(db_job_claim(f->c, "w", 30, &j), id);
    db_job_clear(&j);
    assert_int_equal(db_job_heartbeat(f->c, id, NULL, 30, NULL), DB_EINVAL);
    assert_int_equal(db_job_heartbeat(f->c, id, "w", -1, NULL), DB_EINVAL);
    assert_int_equal(db_job_progress(f->c, id, "w", 0.1, 1, 1, 1, NULL, NULL, 8), DB_EINVAL);
    assert_int_equal(db_job_finish(f->c, id, "w", "running", NULL, NULL, 0), DB_EINVAL);
    assert_int_equal(db_job_finish(f->c, id, "w", NULL, NULL, NULL, 0), DB_EINVAL);
    assert_int_equal(db_job_finish(f->c, id, "w", "succeeded", NULL, NULL, 424242), DB_ENOTFOUND); /* no such model */
    assert_int_equal(db_job_get(f->c, 9999, &j), DB_ENOTFOUND);
    assert_null(j.state);
    assert_int_equal(db_job_get(f->c, id, NULL), DB_EINVAL);
    db_job_clear(NULL);
    /* The job is still intact and finishable. */
    assert_int_equal(db_job_finish_ids(f->c, id, "w", "succeeded", "{}", NULL, 0, 0), DB_OK);
}

/* Release hands the job on at once, with its checkpoint (binary, zeros
 * included); the end of an identification stores model, points and the
 * job's state in one transaction, and a worker that lost the lease writes
 * nothing at all. */
static void test_release_and_succeed_with_model(void **state)
{
    fixture *f = *state;
    static const unsigned char ckpt[] = {0x00, 0xff, 0x00, 0x5c, 0x78, 0x27, 0x00, 0x01};
    db_job_row j = {0};
    int64_t id = create(f->c, NULL, NULL, NULL);
    assert_true(id > 0);
    assert_int_equal(db_job_claim(f->c, "w1", 30, NULL), id);
    assert_int_equal(db_job_progress(f->c, id, "w1", 0.25, 3, 40, 0.5, "{}", ckpt, sizeof ckpt), DB_OK);
    assert_int_equal(db_job_release(f->c, id, "w2"), DB_ECONFLICT); /* not its lease */
    assert_int_equal(db_job_release(f->c, id, "w1"), DB_OK);
    assert_int_equal(db_job_claim(f->c, "w2", 30, &j), id); /* no wait for the 30 s lease */
    assert_int_equal(j.attempts, 2);
    assert_int_equal(j.iteration, 3);
    assert_int_equal(j.checkpoint_len, sizeof ckpt);
    assert_memory_equal(j.checkpoint, ckpt, sizeof ckpt);
    db_job_clear(&j);

    int64_t rotor = db_rotor_put(f->c, "UH-60A", "{\"radius_m\":8.18}", NULL, 0);
    db_model_row m = {.name = "fit", .rotor_id = rotor, .mode = "bvi"};
    db_point_row pts[2] = {{.mu = 0.15, .mach_hover = 0.626, .ct = 0.0033, .lambda = 0.011, .label = "a"},
                           {.mu = 0.2, .mach_hover = 0.6, .ct = 0.005, .lambda = -0.01, .label = "b"}};
    char err[256] = "";
    assert_int_equal(db_job_succeed_with_model(f->c, id, "w1", &m, pts, 2, "{}", err, sizeof err), DB_ECONFLICT);
    int before = 0;
    assert_int_equal(db_model_list(f->c, 0, 0, count_model, &before), DB_OK);
    assert_int_equal(before, 0); /* the refused end left no model behind */
    int64_t mid = db_job_succeed_with_model(f->c, id, "w2", &m, pts, 2, "{\"ok\":true}", err, sizeof err);
    assert_true(mid > 0);
    assert_int_equal(db_job_get(f->c, id, &j), DB_OK);
    assert_string_equal(j.state, "succeeded");
    assert_int_equal(j.model_id, mid);
    assert_true(j.progress == 1.0);
    assert_null(j.lease_owner);
    db_job_clear(&j);
    int npts = 0;
    assert_int_equal(db_point_list(f->c, mid, count_point, &npts), DB_OK);
    assert_int_equal(npts, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_lifecycle, setup, teardown),
        cmocka_unit_test_setup_teardown(test_second_claimer_cannot_claim_leased_job, setup, teardown),
        cmocka_unit_test_setup_teardown(test_expired_lease_is_reclaimed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_lapsed_lease_not_yet_claimed_can_be_renewed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_job_killing_its_workers_fails, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cancel_queued, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cancel_running, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cancelled_job_of_dead_worker_is_ended, setup, teardown),
        cmocka_unit_test_setup_teardown(test_idempotency, setup, teardown),
        cmocka_unit_test_setup_teardown(test_idempotency_race, setup, teardown),
        cmocka_unit_test_setup_teardown(test_concurrent_claimers_never_share_a_job, setup, teardown),
        cmocka_unit_test_setup_teardown(test_list_and_count, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_arguments, setup, teardown),
        cmocka_unit_test_setup_teardown(test_release_and_succeed_with_model, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
