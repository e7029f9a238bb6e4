/*
 * test_store.c — the store: schema and migrations, connection settings and
 * threads, rotors/datasets/models/points round trips, lineage, the R*Tree
 * nearest-neighbour and range queries against brute force, backup, the
 * stored fits of the estimators and the version of a model's points.
 * Each test works in its own mkdtemp directory under /tmp, removed at the end.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "db/db.h"
#include "tests/db/pg_fixture.h"

typedef struct {
    char dir[64], path[256];
    db_store *s;
    db_conn *c;
} fixture;

static void remove_db_files(const char *path)
{
    static const char *const suffix[] = {"", "-wal", "-shm", "-journal"};
    char p[300];
    for (size_t i = 0; i < sizeof suffix / sizeof *suffix; i++) {
        snprintf(p, sizeof p, "%s%s", path, suffix[i]);
        unlink(p);
    }
}

static int teardown(void **state)
{
    fixture *f = *state;
    char p[300];
    db_store_close(f->s);
    remove_db_files(f->path);
    snprintf(p, sizeof p, "%s/backup.db", f->dir);
    remove_db_files(p);
    rmdir(f->dir);
    free(f);
    return 0;
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    char err[256] = "";
    snprintf(f->dir, sizeof f->dir, "/tmp/frame-db-XXXXXX");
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

static const char rotor_json[] = "{\"radius_m\":2.385,\"blades\":4,\"chord_m\":0.1905,\"twist_deg\":-8.0}";

static int64_t put_rotor(db_conn *c)
{
    char err[256] = "";
    int64_t id = db_rotor_put(c, "Bo-105 main rotor", rotor_json, err, sizeof err);
    assert_true(id > 0);
    return id;
}

static int64_t put_model(db_conn *c, int64_t rotor, int64_t dataset, int64_t parent, const char *name)
{
    db_model_row m = {.name = (char *)name,
                      .rotor_id = rotor,
                      .dataset_id = dataset,
                      .parent_id = parent,
                      .mode = "bvi",
                      .effects_json = "[\"bvi\",\"thickness\"]",
                      .report_json = "{\"rms_db\":1.73}"};
    char err[256] = "";
    int64_t id = db_model_put(c, &m, err, sizeof err);
    if (id <= 0) fprintf(stderr, "model_put: %s\n", err);
    assert_true(id > 0);
    return id;
}

/* ---- schema and connections ---- */

static void test_schema_version_and_reopen(void **state)
{
    fixture *f = *state;
    char err[256] = "", *name = NULL;
    assert_int_equal(db_schema_version(f->c), DB_SCHEMA_VERSION);
    assert_int_equal(db_store_migrated(f->s), DB_SCHEMA_VERSION);
    assert_string_equal(db_store_path(f->s), f->path);
    int64_t rotor = put_rotor(f->c);
    db_store_close(f->s);

    f->s = db_store_open(f->path, err, sizeof err);
    assert_non_null(f->s);
    f->c = db_conn_get(f->s, err, sizeof err);
    assert_non_null(f->c);
    assert_int_equal(db_store_migrated(f->s), 0); /* nothing re-applied */
    assert_int_equal(db_schema_version(f->c), DB_SCHEMA_VERSION);
    assert_int_equal(db_rotor_get(f->c, rotor, &name, NULL), DB_OK); /* tables kept */
    assert_string_equal(name, "Bo-105 main rotor");
    free(name);
}

static void test_open_refuses_newer_schema_and_bad_path(void **state)
{
    fixture *f = *state;
    char err[256] = "", path[160];
    if (test_pg_uri()) {
        /* the version table of the PostgreSQL schema says 99 */
        db_store_close(f->s);
        f->s = NULL;
        assert_int_equal(test_pg_exec("UPDATE frame_schema SET version = 99", NULL), 0);
        assert_null(db_store_open(test_pg_uri(), err, sizeof err));
        assert_non_null(strstr(err, "newer"));
        assert_null(db_store_open("postgresql:///nonexistent-frame-db?host=/nonexistent-dir", err, sizeof err));
        assert_true(strlen(err) > 0);
    } else {
        snprintf(path, sizeof path, "%s/future.db", f->dir);
        sqlite3 *db = NULL;
        assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
        assert_int_equal(sqlite3_exec(db, "PRAGMA user_version = 99", NULL, NULL, NULL), SQLITE_OK);
        sqlite3_close(db);
        assert_null(db_store_open(path, err, sizeof err));
        assert_non_null(strstr(err, "newer"));
        remove_db_files(path);
    }

    assert_null(db_store_open(NULL, err, sizeof err));
    assert_null(db_store_open("/nonexistent-dir-frame/x.db", err, sizeof err));
    assert_true(strlen(err) > 0);
    assert_null(db_conn_get(NULL, NULL, 0));
    db_store_close(NULL);
}

static void check_pragmas(db_conn *c)
{
    char v[64];
    assert_int_equal(db_conn_pragma(c, "journal_mode", v, sizeof v), DB_OK);
    assert_string_equal(v, "wal");
    assert_int_equal(db_conn_pragma(c, "synchronous", v, sizeof v), DB_OK);
    assert_string_equal(v, "2"); /* FULL */
    assert_int_equal(db_conn_pragma(c, "foreign_keys", v, sizeof v), DB_OK);
    assert_string_equal(v, "1");
    assert_int_equal(db_conn_pragma(c, "busy_timeout", v, sizeof v), DB_OK);
    assert_string_equal(v, "5000");
}

static void *pragma_thread(void *arg)
{
    db_conn *c = db_conn_get(arg, NULL, 0);
    assert_non_null(c);
    check_pragmas(c);
    return NULL;
}

static void test_pragmas_in_force(void **state)
{
    fixture *f = *state;
    char v[64];
    if (test_pg_uri()) { /* SQLite pragmas: refused with DB_ENOTSUP, never run */
        assert_int_equal(db_conn_pragma(f->c, "journal_mode", v, sizeof v), DB_ENOTSUP);
        assert_string_equal(db_strerror(DB_ENOTSUP), "not supported by this store");
        return;
    }
    check_pragmas(f->c);
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, pragma_thread, f->s), 0);
    pthread_join(t, NULL);
    assert_int_equal(db_conn_pragma(f->c, "integrity_check", v, sizeof v), DB_OK);
    assert_string_equal(v, "ok");
    assert_int_equal(db_conn_pragma(f->c, "writable_schema=1", v, sizeof v), DB_EINVAL);
    assert_int_equal(db_conn_pragma(f->c, NULL, v, sizeof v), DB_EINVAL);
}

typedef struct {
    db_store *s;
    db_conn *first, *second;
} thread_conns;

static void *conn_thread(void *arg)
{
    thread_conns *t = arg;
    t->first = db_conn_get(t->s, NULL, 0);
    t->second = db_conn_get(t->s, NULL, 0);
    /* The thread's connection works: a write through it. */
    assert_true(db_rotor_put(t->first, "thread rotor", "{}", NULL, 0) > 0);
    return NULL;
}

static void test_one_connection_per_thread(void **state)
{
    fixture *f = *state;
    thread_conns a = {.s = f->s}, b = {.s = f->s};
    pthread_t ta, tb;
    assert_ptr_equal(db_conn_get(f->s, NULL, 0), f->c);
    assert_int_equal(pthread_create(&ta, NULL, conn_thread, &a), 0);
    assert_int_equal(pthread_create(&tb, NULL, conn_thread, &b), 0);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    assert_non_null(a.first);
    assert_ptr_equal(a.first, a.second);
    assert_ptr_equal(b.first, b.second);
    assert_ptr_not_equal(a.first, f->c);
    assert_ptr_not_equal(b.first, f->c);
    /* Both threads have exited; a later thread is served too (the exited
     * threads' connections were closed by the key destructor). */
    thread_conns c3 = {.s = f->s};
    assert_int_equal(pthread_create(&ta, NULL, conn_thread, &c3), 0);
    pthread_join(ta, NULL);
    assert_non_null(c3.first);
    assert_ptr_equal(db_conn_get(f->s, NULL, 0), f->c);
}

/* ---- rotors and datasets ---- */

static void test_rotor_round_trip(void **state)
{
    fixture *f = *state;
    char err[256] = "", *name = NULL, *json = NULL;
    int64_t id = put_rotor(f->c);
    assert_int_equal(db_rotor_get(f->c, id, &name, &json), DB_OK);
    assert_string_equal(name, "Bo-105 main rotor");
    assert_string_equal(json, rotor_json);
    free(name);
    free(json);
    assert_int_equal(db_rotor_get(f->c, id, NULL, NULL), DB_OK);
    assert_int_equal(db_rotor_get(f->c, id + 1000, &name, &json), DB_ENOTFOUND);
    assert_null(name);
    assert_null(json);
    assert_int_equal(db_rotor_put(f->c, NULL, rotor_json, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_rotor_put(f->c, "x", NULL, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_rotor_put(f->c, "x", "{\"radius_m\":", err, sizeof err), DB_EINVAL);
    assert_non_null(strstr(err, "CHECK"));
    assert_int_equal(db_rotor_put(NULL, "x", "{}", err, sizeof err), DB_EINVAL);
    assert_int_equal(db_rotor_get(NULL, id, &name, &json), DB_EINVAL);
}

typedef struct {
    int n;
    int64_t ids[16];
    char names[16][32];
    int stop_after;
} collected;

static int collect_dataset(const db_dataset_row *d, void *ud)
{
    collected *c = ud;
    c->ids[c->n] = d->id;
    snprintf(c->names[c->n], sizeof c->names[0], "%s", d->name);
    assert_non_null(d->created_at);
    return ++c->n == c->stop_after;
}

static void test_dataset_round_trip_and_list(void **state)
{
    fixture *f = *state;
    char err[256] = "", *json = NULL, name[32];
    int64_t rotor = put_rotor(f->c), ids[5];
    for (int i = 0; i < 5; i++) {
        snprintf(name, sizeof name, "HART II run %d", 100 + i);
        ids[i] = db_dataset_put(f->c, name, i % 2 ? NULL : "DNW wind tunnel", rotor,
                                "{\"conditions\":[{\"mu\":0.151}]}", 3 + i, 21, err, sizeof err);
        assert_true(ids[i] > 0);
    }
    assert_int_equal(db_dataset_get(f->c, ids[2], &json), DB_OK);
    assert_string_equal(json, "{\"conditions\":[{\"mu\":0.151}]}");
    free(json);
    assert_int_equal(db_dataset_get(f->c, 9999, &json), DB_ENOTFOUND);
    assert_null(json);

    collected got = {0};
    assert_int_equal(db_dataset_list(f->c, 0, 0, collect_dataset, &got), DB_OK);
    assert_int_equal(got.n, 5);
    assert_int_equal(got.ids[0], ids[4]); /* newest first */
    assert_string_equal(got.names[4], "HART II run 100");
    got = (collected){0};
    assert_int_equal(db_dataset_list(f->c, 2, 1, collect_dataset, &got), DB_OK);
    assert_int_equal(got.n, 2);
    assert_int_equal(got.ids[0], ids[3]);
    assert_int_equal(got.ids[1], ids[2]);
    got = (collected){.stop_after = 1};
    assert_int_equal(db_dataset_list(f->c, 0, 0, collect_dataset, &got), DB_OK);
    assert_int_equal(got.n, 1);

    assert_int_equal(db_dataset_put(f->c, "orphan", NULL, rotor + 77, "{}", 1, 1, err, sizeof err), DB_ENOTFOUND);
    assert_int_equal(db_dataset_put(f->c, "neg", NULL, rotor, "{}", -1, 1, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_dataset_put(f->c, NULL, NULL, rotor, "{}", 1, 1, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_dataset_list(f->c, 0, 0, NULL, NULL), DB_EINVAL);
}

/* ---- models ---- */

static void test_model_round_trip(void **state)
{
    fixture *f = *state;
    char err[256] = "";
    int64_t rotor = put_rotor(f->c);
    int64_t ds = db_dataset_put(f->c, "HART II", NULL, rotor, "{}", 2, 2, err, sizeof err);
    int64_t root = put_model(f->c, rotor, 0, 0, "baseline");
    int64_t child = put_model(f->c, rotor, ds, root, "refit");
    db_model_row m = {0};
    assert_int_equal(db_model_get(f->c, child, &m), DB_OK);
    assert_int_equal(m.id, child);
    assert_string_equal(m.name, "refit");
    assert_int_equal(m.rotor_id, rotor);
    assert_int_equal(m.dataset_id, ds);
    assert_int_equal(m.parent_id, root);
    assert_string_equal(m.mode, "bvi");
    assert_string_equal(m.effects_json, "[\"bvi\",\"thickness\"]");
    assert_string_equal(m.report_json, "{\"rms_db\":1.73}");
    assert_int_equal(strlen(m.created_at), strlen("2024-01-01T00:00:00.000Z"));
    assert_int_equal(m.created_at[23], 'Z');
    db_model_clear(&m);
    assert_null(m.name);
    assert_int_equal(db_model_get(f->c, root, &m), DB_OK);
    assert_int_equal(m.dataset_id, 0);
    assert_int_equal(m.parent_id, 0);
    db_model_clear(&m);
    assert_int_equal(db_model_get(f->c, 4242, &m), DB_ENOTFOUND);
    assert_null(m.name);

    db_model_row bad = {.name = "x", .rotor_id = rotor, .mode = "bvi", .parent_id = 4242};
    assert_int_equal(db_model_put(f->c, &bad, err, sizeof err), DB_ENOTFOUND);
    bad.parent_id = 0;
    bad.rotor_id = 0;
    assert_int_equal(db_model_put(f->c, &bad, err, sizeof err), DB_EINVAL);
    bad.rotor_id = rotor;
    bad.mode = NULL;
    assert_int_equal(db_model_put(f->c, &bad, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_model_put(f->c, NULL, err, sizeof err), DB_EINVAL);
    db_model_clear(NULL);
}

static int collect_model(const db_model_row *m, void *ud)
{
    collected *c = ud;
    c->ids[c->n] = m->id;
    snprintf(c->names[c->n], sizeof c->names[0], "%s", m->name);
    return ++c->n == c->stop_after;
}

static void test_model_list_and_lineage(void **state)
{
    fixture *f = *state;
    int64_t rotor = put_rotor(f->c);
    int64_t root = put_model(f->c, rotor, 0, 0, "root");
    int64_t other = put_model(f->c, rotor, 0, 0, "unrelated");
    int64_t child = put_model(f->c, rotor, 0, root, "child");
    int64_t grand = put_model(f->c, rotor, 0, child, "grandchild");
    int64_t sibling = put_model(f->c, rotor, 0, root, "sibling");

    collected got = {0};
    assert_int_equal(db_model_lineage(f->c, grand, collect_model, &got), DB_OK);
    assert_int_equal(got.n, 3);
    assert_int_equal(got.ids[0], grand);
    assert_int_equal(got.ids[1], child);
    assert_int_equal(got.ids[2], root);
    assert_string_equal(got.names[2], "root");
    got = (collected){0};
    assert_int_equal(db_model_lineage(f->c, root, collect_model, &got), DB_OK);
    assert_int_equal(got.n, 1);
    got = (collected){.stop_after = 1};
    assert_int_equal(db_model_lineage(f->c, grand, collect_model, &got), DB_OK);
    assert_int_equal(got.n, 1);
    got = (collected){0};
    assert_int_equal(db_model_lineage(f->c, 9999, collect_model, &got), DB_ENOTFOUND);
    assert_int_equal(got.n, 0);

    got = (collected){0};
    assert_int_equal(db_model_list(f->c, 0, 0, collect_model, &got), DB_OK);
    assert_int_equal(got.n, 5);
    int64_t want[] = {sibling, grand, child, other, root};
    for (int i = 0; i < 5; i++) assert_int_equal(got.ids[i], want[i]);
    got = (collected){0};
    assert_int_equal(db_model_list(f->c, 2, 3, collect_model, &got), DB_OK);
    assert_int_equal(got.n, 2);
    assert_int_equal(got.ids[0], other);
}

/* ---- points ---- */

static double urand(double lo, double hi) { return lo + (hi - lo) * ((double)rand() / RAND_MAX); }

/* Governing parameters of a plausible flight envelope. */
static const double plo[4] = {0.0, 0.55, 0.0040, -0.020};
static const double phi[4] = {0.35, 0.70, 0.0090, 0.060};

static db_point_row random_point(int64_t model, int i, char *label, size_t n)
{
    snprintf(label, n, "cond-%03d", i);
    return (db_point_row){.model_id = model,
                          .label = label,
                          .mu = urand(plo[0], phi[0]),
                          .mach_hover = urand(plo[1], phi[1]),
                          .ct = urand(plo[2], phi[2]),
                          .lambda = urand(plo[3], phi[3]),
                          .params_json = "{\"gamma\":1.25}",
                          .fit_json = "{\"r2\":0.97}"};
}

typedef struct {
    int n;
    db_point_row rows[400];
} point_set;

static int collect_point(const db_point_row *p, void *ud)
{
    point_set *ps = ud;
    ps->rows[ps->n] = *p;
    ps->rows[ps->n].label = NULL; /* borrowed strings are not kept */
    ps->rows[ps->n].params_json = ps->rows[ps->n].fit_json = NULL;
    ps->n++;
    return 0;
}

static void test_point_round_trip(void **state)
{
    fixture *f = *state;
    char err[256] = "", label[32];
    int64_t rotor = put_rotor(f->c), model = put_model(f->c, rotor, 0, 0, "pts");
    db_point_row in[20];
    for (int i = 0; i < 20; i++) {
        in[i] = random_point(model, i, label, sizeof label);
        in[i].label = NULL;
        in[i].id = db_point_put(f->c, &in[i], err, sizeof err);
        assert_true(in[i].id > 0);
    }
    point_set *got = calloc(1, sizeof *got);
    assert_int_equal(db_point_list(f->c, model, collect_point, got), DB_OK);
    assert_int_equal(got->n, 20);
    for (int i = 0; i < 20; i++) {
        assert_int_equal(got->rows[i].id, in[i].id);
        assert_int_equal(got->rows[i].model_id, model);
        assert_true(got->rows[i].mu == in[i].mu && got->rows[i].ct == in[i].ct);
        assert_true(got->rows[i].mach_hover == in[i].mach_hover && got->rows[i].lambda == in[i].lambda);
    }
    free(got);
    assert_int_equal(db_point_list(f->c, model + 100, collect_point, NULL), DB_ENOTFOUND);

    db_point_row bad = in[0];
    bad.ct = NAN;
    assert_int_equal(db_point_put(f->c, &bad, err, sizeof err), DB_EINVAL);
    bad.ct = 0.006;
    bad.model_id = model + 100;
    assert_int_equal(db_point_put(f->c, &bad, err, sizeof err), DB_ENOTFOUND);
    bad.model_id = model;
    bad.fit_json = "not json";
    assert_int_equal(db_point_put(f->c, &bad, err, sizeof err), DB_EINVAL);
    assert_int_equal(db_point_put(f->c, NULL, err, sizeof err), DB_EINVAL);
}

/* A point's known inputs (issue 15, model_points.inputs_json, schema version 5) come back as stored;
 * a point without any has NULL; text that is no JSON is refused like fit_json. */
static int copy_inputs(const db_point_row *p, void *ud)
{
    char(*got)[64] = ud;
    snprintf(got[p->label[0] == 'b'], 64, "%s", p->inputs_json ? p->inputs_json : "(null)");
    return 0;
}

static void test_point_inputs_round_trip(void **state)
{
    fixture *f = *state;
    char err[256] = "", got[2][64] = {"", ""};
    int64_t rotor = put_rotor(f->c);
    db_model_row m = {.name = "inputs", .rotor_id = rotor, .mode = "per_condition"};
    db_point_row pts[2] = {{.label = "a", .mu = 0.1, .mach_hover = 0.6, .ct = 0.005, .lambda = 0.01},
                           {.label = "b",
                            .mu = 0.1,
                            .mach_hover = 0.6,
                            .ct = 0.005,
                            .lambda = 0.01,
                            .inputs_json = "{\"probe.gain\":2.5}"}};
    int64_t id = db_model_put_points(f->c, &m, pts, 2, err, sizeof err);
    assert_true(id > 0);
    assert_int_equal(db_point_list(f->c, id, copy_inputs, got), DB_OK);
    assert_string_equal(got[0], "(null)");
    assert_string_equal(got[1], "{\"probe.gain\":2.5}");
    pts[1].model_id = id;
    pts[1].inputs_json = "not json";
    assert_int_equal(db_point_put(f->c, &pts[1], err, sizeof err), DB_EINVAL);
}

static int count_model(const db_model_row *m, void *ud)
{
    (void)m;
    ++*(int *)ud;
    return 0;
}

static void test_model_put_points_is_atomic(void **state)
{
    fixture *f = *state;
    char err[256] = "", label[32];
    int64_t rotor = put_rotor(f->c);
    db_model_row m = {.name = "batch", .rotor_id = rotor, .mode = "broadband"};
    db_point_row pts[3];
    for (int i = 0; i < 3; i++) pts[i] = random_point(0, i, label, sizeof label);
    int64_t id = db_model_put_points(f->c, &m, pts, 3, err, sizeof err);
    assert_true(id > 0);
    point_set *got = calloc(1, sizeof *got);
    assert_int_equal(db_point_list(f->c, id, collect_point, got), DB_OK);
    assert_int_equal(got->n, 3);
    free(got);

    int before = 0, after = 0;
    db_model_list(f->c, 0, 0, count_model, &before);
    pts[2].lambda = INFINITY;
    assert_int_equal(db_model_put_points(f->c, &m, pts, 3, err, sizeof err), DB_EINVAL);
    db_model_list(f->c, 0, 0, count_model, &after);
    assert_int_equal(after, before); /* the model rolled back with its bad point */
    assert_int_equal(db_model_put_points(f->c, &m, NULL, 2, err, sizeof err), DB_EINVAL);
}

/* A callback may read through the connection its caller is stepping. */
typedef struct {
    db_conn *c;
    int models, points;
} nested;

static int count_points(const db_point_row *p, void *ud)
{
    (void)p;
    ((nested *)ud)->points++;
    return 0;
}

static int nested_model(const db_model_row *m, void *ud)
{
    nested *x = ud;
    db_model_row again = {0};
    x->models++;
    assert_int_equal(db_model_get(x->c, m->id, &again), DB_OK);
    assert_string_equal(again.name, m->name);
    db_model_clear(&again);
    assert_int_equal(db_point_list(x->c, m->id, count_points, x), DB_OK);
    return 0;
}

static void test_callbacks_may_read_reentrantly(void **state)
{
    fixture *f = *state;
    char label[32];
    int64_t rotor = put_rotor(f->c);
    for (int k = 0; k < 3; k++) {
        int64_t model = put_model(f->c, rotor, 0, 0, k ? "b" : "a");
        for (int i = 0; i < 4; i++) {
            db_point_row p = random_point(model, i, label, sizeof label);
            assert_true(db_point_put(f->c, &p, NULL, 0) > 0);
        }
    }
    nested x = {.c = f->c};
    assert_int_equal(db_model_list(f->c, 0, 0, nested_model, &x), DB_OK);
    assert_int_equal(x.models, 3);
    assert_int_equal(x.points, 12);
}

/* ---- nearest neighbours and ranges against brute force ---- */

typedef struct {
    int64_t id;
    double d;
} ref_point;

static int ref_cmp(const void *a, const void *b)
{
    const ref_point *x = a, *y = b;
    if (x->d != y->d) return x->d < y->d ? -1 : 1;
    return (x->id > y->id) - (x->id < y->id);
}

/* npts random points in a new model, plus decoys in another model. */
static int64_t fill_model(fixture *f, int npts, db_point_row *pts)
{
    char label[32];
    int64_t rotor = put_rotor(f->c);
    int64_t decoy = put_model(f->c, rotor, 0, 0, "decoys");
    int64_t model = put_model(f->c, rotor, 0, 0, "cloud");
    db_model_row m = {.name = "more decoys", .rotor_id = rotor, .mode = "bvi"};
    db_point_row *d = calloc(100, sizeof *d);
    for (int i = 0; i < 100; i++) d[i] = random_point(decoy, i, label, sizeof label);
    assert_true(db_model_put_points(f->c, &m, d, 100, NULL, 0) > 0);
    free(d);
    for (int i = 0; i < npts; i++) {
        pts[i] = random_point(model, i, label, sizeof label);
        pts[i].label = NULL;
        pts[i].id = db_point_put(f->c, &pts[i], NULL, 0);
        assert_true(pts[i].id > 0);
    }
    return model;
}

static void check_nearest(db_conn *c, int64_t model, const db_point_row *pts, int npts, const double g[4],
                          const double s[4], int k)
{
    ref_point ref[400] = {{0, 0}};
    for (int i = 0; i < npts; i++) {
        double p[4] = {pts[i].mu, pts[i].mach_hover, pts[i].ct, pts[i].lambda}, d2 = 0;
        for (int j = 0; j < 4; j++) d2 += pow((g[j] - p[j]) / (s ? s[j] : 1), 2);
        ref[i] = (ref_point){pts[i].id, sqrt(d2)};
    }
    qsort(ref, (size_t)npts, sizeof *ref, ref_cmp);
    point_set *got = calloc(1, sizeof *got);
    assert_int_equal(db_point_nearest(c, model, g, s, k, collect_point, got), DB_OK);
    int want = k < npts ? k : npts;
    assert_int_equal(got->n, want);
    for (int i = 0; i < want; i++) {
        assert_int_equal(got->rows[i].id, ref[i].id);
        assert_true(fabs(got->rows[i].distance - ref[i].d) <= 1e-12 * (1 + ref[i].d));
        assert_int_equal(got->rows[i].model_id, model);
    }
    free(got);
}

static void test_nearest_against_brute_force(void **state)
{
    fixture *f = *state;
    enum { NPTS = 200 };
    db_point_row *pts = calloc(NPTS, sizeof *pts);
    srand(20240611);
    int64_t model = fill_model(f, NPTS, pts);
    /* Scales of the order of each parameter's span: mixes 4 magnitudes. */
    const double scale[4] = {0.05, 0.02, 0.0008, 0.012};
    const int ks[] = {1, 3, 8, 17, 64, 199, 200, 250};
    for (int q = 0; q < 40; q++) {
        /* Inside the envelope and up to half a span beyond it. */
        double g[4];
        for (int j = 0; j < 4; j++) {
            double span = phi[j] - plo[j];
            g[j] = urand(plo[j] - 0.5 * span, phi[j] + 0.5 * span);
        }
        check_nearest(f->c, model, pts, NPTS, g, scale, ks[q % 8]);
        check_nearest(f->c, model, pts, NPTS, g, NULL, ks[(q + 3) % 8]);
    }
    /* Exactly on a stored point: distance 0 first. */
    double on[4] = {pts[7].mu, pts[7].mach_hover, pts[7].ct, pts[7].lambda};
    check_nearest(f->c, model, pts, NPTS, on, scale, 5);
    /* Far outside the envelope. */
    double far[4] = {2.0, 0.1, 0.5, -3.0};
    check_nearest(f->c, model, pts, NPTS, far, scale, 4);
    free(pts);
}

static void test_nearest_small_model_and_bad_input(void **state)
{
    fixture *f = *state;
    db_point_row pts[10];
    srand(7);
    int64_t model = fill_model(f, 10, pts);
    const double scale[4] = {0.05, 0.02, 0.0008, 0.012}, g[4] = {0.15, 0.62, 0.0065, 0.01};
    check_nearest(f->c, model, pts, 10, g, scale, 3);  /* scanned: below DB_NEAREST_SCAN */
    check_nearest(f->c, model, pts, 10, g, scale, 30); /* fewer points than k */

    point_set *got = calloc(1, sizeof *got);
    const double neg[4] = {0.05, -0.02, 0.0008, 0.012}, zero[4] = {0.05, 0, 0.0008, 0.012};
    const double nang[4] = {NAN, 0.62, 0.0065, 0.01};
    assert_int_equal(db_point_nearest(f->c, model, g, scale, 0, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, g, scale, DB_NEAREST_MAX_K + 1, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, g, neg, 3, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, g, zero, 3, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, nang, scale, 3, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, NULL, scale, 3, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, model, g, scale, 3, NULL, got), DB_EINVAL);
    assert_int_equal(db_point_nearest(f->c, 9999, g, scale, 3, collect_point, got), DB_ENOTFOUND);
    assert_int_equal(got->n, 0);
    /* A model with no points: no rows, no error. */
    db_model_row m = {0};
    assert_int_equal(db_model_get(f->c, model, &m), DB_OK);
    int64_t empty = put_model(f->c, m.rotor_id, 0, 0, "empty");
    db_model_clear(&m);
    assert_int_equal(db_point_nearest(f->c, empty, g, scale, 3, collect_point, got), DB_OK);
    assert_int_equal(got->n, 0);
    free(got);
}

static void test_range_against_brute_force(void **state)
{
    fixture *f = *state;
    enum { NPTS = 200 };
    db_point_row *pts = calloc(NPTS, sizeof *pts);
    srand(1234);
    int64_t model = fill_model(f, NPTS, pts);
    point_set *got = calloc(1, sizeof *got);
    for (int q = 0; q < 40; q++) {
        double lo[4], hi[4];
        for (int j = 0; j < 4; j++) {
            double a = urand(plo[j], phi[j]), b = urand(plo[j], phi[j]);
            lo[j] = fmin(a, b);
            hi[j] = q % 5 == 0 ? INFINITY : fmax(a, b);
        }
        if (q == 1) /* bounds exactly on a stored point are included */
            for (int j = 0; j < 4; j++) {
                double v = j == 0 ? pts[5].mu : j == 1 ? pts[5].mach_hover : j == 2 ? pts[5].ct : pts[5].lambda;
                lo[j] = hi[j] = v;
            }
        got->n = 0;
        assert_int_equal(db_point_range(f->c, model, lo, hi, collect_point, got), DB_OK);
        int want = 0;
        for (int i = 0; i < NPTS; i++) {
            double p[4] = {pts[i].mu, pts[i].mach_hover, pts[i].ct, pts[i].lambda};
            int in = 1;
            for (int j = 0; j < 4; j++) in = in && p[j] >= lo[j] && p[j] <= hi[j];
            if (!in) continue;
            assert_true(want < got->n);
            assert_int_equal(got->rows[want].id, pts[i].id); /* insertion order */
            want++;
        }
        assert_int_equal(got->n, want);
        if (q == 1) assert_int_equal(want, 1);
    }
    double lo[4] = {0.3, 0, 0, 0}, hi[4] = {0.1, 1, 1, 1};
    got->n = 0;
    assert_int_equal(db_point_range(f->c, model, lo, hi, collect_point, got), DB_OK);
    assert_int_equal(got->n, 0);
    lo[0] = NAN;
    assert_int_equal(db_point_range(f->c, model, lo, hi, collect_point, got), DB_EINVAL);
    assert_int_equal(db_point_range(f->c, 9999, hi, hi, collect_point, got), DB_ENOTFOUND);
    assert_int_equal(db_point_range(f->c, model, NULL, hi, collect_point, got), DB_EINVAL);
    free(got);
    free(pts);
}

/* ---- backup ---- */

static void test_backup_has_the_same_rows(void **state)
{
    fixture *f = *state;
    char err[256] = "", dest[160], label[32], *name = NULL;
    int64_t rotor = put_rotor(f->c);
    int64_t model = put_model(f->c, rotor, 0, 0, "to keep");
    for (int i = 0; i < 30; i++) {
        db_point_row p = random_point(model, i, label, sizeof label);
        assert_true(db_point_put(f->c, &p, NULL, 0) > 0);
    }
    snprintf(dest, sizeof dest, "%s/backup.db", f->dir);
    char restored[320];
    snprintf(restored, sizeof restored, "%s", dest);
    assert_int_equal(db_backup(f->c, dest, err, sizeof err), DB_OK);
    assert_int_not_equal(db_backup(f->c, dest, err, sizeof err), DB_OK); /* never overwrites */
    assert_int_equal(db_backup(f->c, NULL, err, sizeof err), DB_EINVAL);
    if (test_pg_uri()) { /* a pg_dump archive: restore it into a new database and open that */
        const char *u = test_pg_uri(), *q = strstr(u, "///frame?");
        assert_non_null(q); /* tests/support/pg.sh's URI form */
        snprintf(restored, sizeof restored, "%.*s///frame_restored?%s", (int)(q - u), u, q + 9);
        test_pg_exec("DROP DATABASE IF EXISTS frame_restored", NULL);
        assert_int_equal(test_pg_exec("CREATE DATABASE frame_restored", NULL), 0);
        char cmd[1024];
        snprintf(cmd, sizeof cmd, "pg_restore --no-owner -d '%s' '%s'", restored, dest);
        assert_int_equal(system(cmd), 0);
    }

    db_store *b = db_store_open(restored, err, sizeof err);
    assert_non_null(b);
    db_conn *bc = db_conn_get(b, err, sizeof err);
    assert_int_equal(db_store_migrated(b), 0);
    assert_int_equal(db_schema_version(bc), DB_SCHEMA_VERSION);
    assert_int_equal(db_rotor_get(bc, rotor, &name, NULL), DB_OK);
    assert_string_equal(name, "Bo-105 main rotor");
    free(name);
    point_set *orig = calloc(1, sizeof *orig), *copy = calloc(1, sizeof *copy);
    assert_int_equal(db_point_list(f->c, model, collect_point, orig), DB_OK);
    assert_int_equal(db_point_list(bc, model, collect_point, copy), DB_OK);
    assert_int_equal(copy->n, 30);
    assert_memory_equal(orig->rows, copy->rows, 30 * sizeof orig->rows[0]);
    /* The R*Tree came along too. */
    const double g[4] = {0.1, 0.6, 0.005, 0.0};
    copy->n = 0;
    assert_int_equal(db_point_nearest(bc, model, g, NULL, 30, collect_point, copy), DB_OK);
    assert_int_equal(copy->n, 30);
    free(orig);
    free(copy);
    db_store_close(b);
    if (test_pg_uri()) test_pg_exec("DROP DATABASE frame_restored", NULL);
}

/* The fits of /predict (migration 3): a model's version counts the changes of
 * its points, a fit is stored for one version and found only at it, a put
 * for a version the points have left is refused, and a change of the points
 * drops the stored fits (CHECK json_valid refuses malformed text). */
static void test_fits_follow_the_version_of_the_points(void **state)
{
    fixture *f = *state;
    char err[256] = "", label[32], *created = NULL, *got = NULL;
    int64_t rotor = put_rotor(f->c), model = put_model(f->c, rotor, 0, 0, "fits"), v0 = 0, v1 = 0, v2 = 0;
    assert_int_equal(db_model_version(f->c, model, &v0, &created), DB_OK);
    assert_non_null(created);
    free(created);
    assert_int_equal(db_model_version(f->c, model + 100, &v1, NULL), DB_ENOTFOUND);
    db_point_row p = random_point(model, 0, label, sizeof label);
    assert_true(db_point_put(f->c, &p, err, sizeof err) > 0);
    assert_int_equal(db_model_version(f->c, model, &v1, NULL), DB_OK);
    assert_true(v1 > v0); /* a new point is a new version */

    assert_int_equal(db_fit_get(f->c, model, v1, "auto", "auto", &got), DB_ENOTFOUND);
    assert_null(got);
    assert_int_equal(db_fit_put(f->c, model, v1, "auto", "auto", "{\"eps\":0.5}", err, sizeof err), DB_OK);
    assert_int_equal(db_fit_put(f->c, model, v1, "rbf", "hold", "{\"eps\":0.25}", err, sizeof err), DB_OK);
    assert_int_equal(db_fit_put(f->c, model, v1, "auto", "auto", "not json", err, sizeof err) < 0, 1);
    assert_int_equal(db_fit_get(f->c, model, v1, "auto", "auto", &got), DB_OK);
    assert_string_equal(got, "{\"eps\":0.5}");
    free(got);
    assert_int_equal(db_fit_get(f->c, model, v0, "auto", "auto", &got), DB_ENOTFOUND); /* another version */
    assert_int_equal(db_fit_put(f->c, model, v0, "auto", "auto", "{}", err, sizeof err), DB_ECONFLICT);
    assert_int_equal(db_fit_put(f->c, model + 100, 1, "auto", "auto", "{}", err, sizeof err), DB_ECONFLICT);

    /* one more point: a new version, and the fits of the old one are gone */
    p = random_point(model, 1, label, sizeof label);
    assert_true(db_point_put(f->c, &p, err, sizeof err) > 0);
    assert_int_equal(db_model_version(f->c, model, &v2, NULL), DB_OK);
    assert_true(v2 > v1);
    assert_int_equal(db_fit_get(f->c, model, v1, "rbf", "hold", &got), DB_ENOTFOUND);
    if (test_pg_uri()) {
        long fits = -1;
        assert_int_equal(test_pg_exec("SELECT count(*) FROM model_fits", &fits), 0);
        assert_int_equal(fits, 0);
    } else {
        sqlite3 *db = NULL;
        assert_int_equal(sqlite3_open(f->path, &db), SQLITE_OK);
        sqlite3_stmt *st = NULL;
        assert_int_equal(sqlite3_prepare_v2(db, "SELECT count(*) FROM model_fits", -1, &st, NULL), SQLITE_OK);
        assert_int_equal(sqlite3_step(st), SQLITE_ROW);
        assert_int_equal(sqlite3_column_int(st, 0), 0);
        sqlite3_finalize(st);
        sqlite3_close(db);
    }
    /* another model's points leave this one's version alone */
    int64_t other = put_model(f->c, rotor, 0, 0, "other"), v3 = 0;
    p = random_point(other, 2, label, sizeof label);
    assert_true(db_point_put(f->c, &p, err, sizeof err) > 0);
    assert_int_equal(db_model_version(f->c, model, &v3, NULL), DB_OK);
    assert_true(v3 == v2);
}

static int collect_hemi(const db_hemisphere_row *h, void *ud)
{
    int64_t *ids = ud;
    ids[ids[0] + 1] = h->id;
    ids[0]++;
    assert_null(h->levels_json); /* lists come without the levels */
    return 0;
}

/* Measured hemispheres: values back exactly, the condition all or nothing
 * (NaN when unknown), lists newest first, the format CHECKed, the dataset's
 * rotor and the deletion of a model's fits. */
static void test_hemispheres_and_small_lookups(void **state)
{
    fixture *f = *state;
    char err[256] = "";
    db_hemisphere_row h = {.name = "AAM sphere",
                           .format = "aam-netcdf",
                           .meta_json = "{\"source\":\"aam\"}",
                           .levels_json = "{\"bands\":[1,2]}",
                           .condition_json = "{\"mu\":0.15}",
                           .has_condition = 1,
                           .mu = 0.15,
                           .mach_hover = 0.626,
                           .ct = 0.0033,
                           .lambda = -0.1 / 3.0,
                           .radius_m = 30.5,
                           .nphi = 37,
                           .ntheta = 19,
                           .nfreq = 27};
    int64_t a = db_hemisphere_put(f->c, &h, err, sizeof err);
    assert_true(a > 0);
    db_hemisphere_row g = h;
    g.name = "NORAH2 hem";
    g.format = "norah2-hem";
    g.has_condition = 0;
    g.condition_json = NULL;
    int64_t b = db_hemisphere_put(f->c, &g, err, sizeof err);
    assert_true(b > a);
    g.format = "wav";
    assert_int_equal(db_hemisphere_put(f->c, &g, err, sizeof err), DB_EINVAL);
    g.format = "norah2-hem";
    g.levels_json = "{\"bands\":";
    assert_int_equal(db_hemisphere_put(f->c, &g, err, sizeof err), DB_EINVAL);

    db_hemisphere_row o;
    assert_int_equal(db_hemisphere_get(f->c, a, &o), DB_OK);
    assert_string_equal(o.name, "AAM sphere");
    assert_string_equal(o.levels_json, h.levels_json);
    assert_string_equal(o.condition_json, h.condition_json);
    assert_int_equal(o.has_condition, 1);
    assert_true(o.lambda == -0.1 / 3.0 && o.mu == 0.15 && o.ct == 0.0033 && o.radius_m == 30.5);
    assert_int_equal(o.nphi * 10000 + o.ntheta * 100 + o.nfreq, 371927);
    db_hemisphere_clear(&o);
    assert_int_equal(db_hemisphere_get(f->c, b, &o), DB_OK);
    assert_int_equal(o.has_condition, 0);
    assert_true(isnan(o.mu) && isnan(o.lambda));
    assert_null(o.condition_json);
    db_hemisphere_clear(&o);
    assert_int_equal(db_hemisphere_get(f->c, b + 100, &o), DB_ENOTFOUND);
    int64_t ids[4] = {0};
    assert_int_equal(db_hemisphere_list(f->c, 10, 0, collect_hemi, ids), DB_OK);
    assert_int_equal(ids[0], 2);
    assert_true(ids[1] == b && ids[2] == a);

    int64_t rotor = put_rotor(f->c);
    int64_t ds = db_dataset_put(f->c, "d", NULL, rotor, "{}", 1, 1, err, sizeof err);
    assert_true(ds > 0);
    assert_int_equal(db_dataset_rotor(f->c, ds), rotor);
    assert_int_equal(db_dataset_rotor(f->c, ds + 100), DB_ENOTFOUND);
    int64_t model = put_model(f->c, rotor, ds, 0, "m"), v = 0;
    char *fit = NULL;
    assert_int_equal(db_model_version(f->c, model, &v, NULL), DB_OK);
    assert_int_equal(db_fit_put(f->c, model, v, "rbf", "hold", "{\"w\":[1]}", err, sizeof err), DB_OK);
    assert_int_equal(db_fit_get(f->c, model, v, "rbf", "hold", &fit), DB_OK);
    assert_string_equal(fit, "{\"w\":[1]}");
    free(fit);
    assert_int_equal(db_fit_delete(f->c, model), DB_OK);
    assert_int_equal(db_fit_get(f->c, model, v, "rbf", "hold", &fit), DB_ENOTFOUND);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_schema_version_and_reopen, setup, teardown),
        cmocka_unit_test_setup_teardown(test_open_refuses_newer_schema_and_bad_path, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pragmas_in_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_one_connection_per_thread, setup, teardown),
        cmocka_unit_test_setup_teardown(test_rotor_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_dataset_round_trip_and_list, setup, teardown),
        cmocka_unit_test_setup_teardown(test_model_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_model_list_and_lineage, setup, teardown),
        cmocka_unit_test_setup_teardown(test_point_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_point_inputs_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_model_put_points_is_atomic, setup, teardown),
        cmocka_unit_test_setup_teardown(test_callbacks_may_read_reentrantly, setup, teardown),
        cmocka_unit_test_setup_teardown(test_nearest_against_brute_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_nearest_small_model_and_bad_input, setup, teardown),
        cmocka_unit_test_setup_teardown(test_range_against_brute_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_backup_has_the_same_rows, setup, teardown),
        cmocka_unit_test_setup_teardown(test_fits_follow_the_version_of_the_points, setup, teardown),
        cmocka_unit_test_setup_teardown(test_hemispheres_and_small_lookups, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
