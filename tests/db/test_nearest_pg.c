/* test_nearest_pg.c — db_point_nearest on PostgreSQL against SQLite on the
 * same points (run with FRAME_TEST_DB by tests/db/test_db_pg.sh; skipped
 * without it): 3000 points of one model (a deterministic pseudo-random
 * cloud, plus exact duplicates for ties) in both stores; for 40 query points,
 * k = 1, 7 and 100, scaled and unscaled, the two back-ends return the same
 * points in the same order (ties by id) at the same distances, and both
 * equal a brute-force ranking computed here. EXPLAIN of the box query the
 * PostgreSQL store issues shows the GiST index model_points_cube. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "db/db.h"
#include "tests/db/pg_fixture.h"

#define NPTS 3000
#define KMAX 100

static db_store *sq, *pg;
static db_conn *csq, *cpg;
static int64_t msq, mpg;
static char dir[64];
static double pts[NPTS][4];

static unsigned long lcg = 12345;
static double rnd(void)
{
    lcg = lcg * 6364136223846793005UL + 1442695040888963407UL;
    return (double)(lcg >> 11) / 9007199254740992.0;
}

static int64_t fill(db_conn *c)
{
    char err[256];
    int64_t rid = db_rotor_put(c, "r", "{\"name\":\"r\"}", err, sizeof err);
    db_model_row m = {.name = "cloud", .rotor_id = rid, .mode = "per_condition"};
    db_point_row *p = calloc(NPTS, sizeof *p);
    char(*lab)[16] = calloc(NPTS, sizeof *lab);
    if (!p || !lab) return -1;
    for (int i = 0; i < NPTS; i++) {
        snprintf(lab[i], sizeof lab[i], "p%d", i);
        p[i] = (db_point_row){.mu = pts[i][0],
                              .mach_hover = pts[i][1],
                              .ct = pts[i][2],
                              .lambda = pts[i][3],
                              .label = lab[i],
                              .params_json = "{}",
                              .fit_json = "{}"};
    }
    int64_t id = db_model_put_points(c, &m, p, NPTS, err, sizeof err);
    if (id <= 0) fprintf(stderr, "fill: %s\n", err);
    free(p);
    free(lab);
    return id;
}

static int setup(void **state)
{
    (void)state;
    if (!test_pg_uri()) return 0;
    for (int i = 0; i < NPTS; i++) {
        if (i % 10 == 9) { /* a duplicate of an earlier point: equal distances, ranked by id */
            memcpy(pts[i], pts[i / 2], sizeof pts[i]);
            continue;
        }
        pts[i][0] = 0.4 * rnd();
        pts[i][1] = 0.5 + 0.2 * rnd();
        pts[i][2] = 0.003 + 0.006 * rnd();
        pts[i][3] = -0.02 + 0.05 * rnd();
    }
    char err[256];
    snprintf(dir, sizeof dir, "/tmp/frame-nearest-XXXXXX");
    if (!mkdtemp(dir) || test_pg_reset() < 0) return -1;
    char path[128];
    snprintf(path, sizeof path, "%s/s.db", dir);
    if (!(sq = db_store_open(path, err, sizeof err)) || !(pg = db_store_open(test_pg_uri(), err, sizeof err))) {
        fprintf(stderr, "setup: %s\n", err);
        return -1;
    }
    csq = db_conn_get(sq, err, sizeof err);
    cpg = db_conn_get(pg, err, sizeof err);
    msq = csq ? fill(csq) : -1;
    mpg = cpg ? fill(cpg) : -1;
    /* the planner's statistics, as a live store has them after autovacuum */
    test_pg_exec("ANALYZE model_points", NULL);
    return msq > 0 && mpg > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    if (!test_pg_uri()) return 0;
    db_store_close(sq);
    db_store_close(pg);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

typedef struct {
    int n;
    char label[KMAX][16];
    double d[KMAX];
} hits;

static int hit_cb(const db_point_row *p, void *ud)
{
    hits *h = ud;
    snprintf(h->label[h->n], sizeof h->label[0], "%s", p->label);
    h->d[h->n++] = p->distance;
    return 0;
}

typedef struct {
    int i;
    double d2;
} ranked;

static int rank_cmp(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    if (x->d2 != y->d2) return x->d2 < y->d2 ? -1 : 1;
    return x->i - y->i; /* insertion order = id order */
}

static void test_same_as_sqlite(void **state)
{
    (void)state;
    if (!test_pg_uri()) skip();
    static ranked all[NPTS];
    const double scales[2][4] = {{1, 1, 1, 1}, {0.1, 0.05, 0.002, 0.01}};
    const int ks[3] = {1, 7, KMAX};
    int compared = 0;
    for (int q = 0; q < 40; q++) {
        double g[4] = {0.5 * rnd() - 0.05, 0.48 + 0.24 * rnd(), 0.002 + 0.008 * rnd(), -0.03 + 0.07 * rnd()};
        if (q % 8 == 0) memcpy(g, pts[q * 7], sizeof g); /* on a point (and its duplicate) */
        for (int sc = 0; sc < 2; sc++) {
            for (int i = 0; i < NPTS; i++) {
                double d2 = 0;
                for (int j = 0; j < 4; j++) d2 += pow((g[j] - pts[i][j]) / scales[sc][j], 2);
                all[i] = (ranked){i, d2};
            }
            qsort(all, NPTS, sizeof *all, rank_cmp);
            for (int kk = 0; kk < 3; kk++) {
                hits a = {0}, b = {0};
                assert_int_equal(db_point_nearest(csq, msq, g, scales[sc], ks[kk], hit_cb, &a), DB_OK);
                assert_int_equal(db_point_nearest(cpg, mpg, g, scales[sc], ks[kk], hit_cb, &b), DB_OK);
                assert_int_equal(a.n, ks[kk]);
                assert_int_equal(b.n, ks[kk]);
                for (int i = 0; i < ks[kk]; i++) {
                    char want[16];
                    snprintf(want, sizeof want, "p%d", all[i].i);
                    assert_string_equal(a.label[i], want);
                    assert_string_equal(b.label[i], want);
                    assert_true(fabs(a.d[i] - b.d[i]) <= 1e-12 * (1 + a.d[i]));
                }
                compared++;
            }
        }
    }
    printf("   %d queries: PostgreSQL = SQLite = brute force (ids, order, distances)\n", compared);
}

static void test_explain_uses_gist(void **state)
{
    (void)state;
    if (!test_pg_uri()) skip();
    PGconn *c = PQconnectdb(test_pg_uri());
    assert_int_equal(PQstatus(c), CONNECTION_OK);
    char sql[1024];
    /* the box query of dbpg_point_nearest (db_pg.c PG_POINT_BOX) for a small box */
    snprintf(sql, sizeof sql,
             "EXPLAIN SELECT id FROM model_points WHERE cube(ARRAY[model_id::float8, mu, mach_hover, ct, lambda]) <@ "
             "cube(ARRAY[%lld::float8, 0.19, 0.59, 0.0055, 0.004], ARRAY[%lld::float8, 0.21, 0.61, 0.0065, 0.006]) "
             "AND model_id = %lld",
             (long long)mpg, (long long)mpg, (long long)mpg);
    PGresult *r = PQexec(c, sql);
    assert_int_equal(PQresultStatus(r), PGRES_TUPLES_OK);
    int gist = 0;
    for (int i = 0; i < PQntuples(r); i++) {
        printf("   %s\n", PQgetvalue(r, i, 0));
        gist |= strstr(PQgetvalue(r, i, 0), "model_points_cube") != NULL;
    }
    PQclear(r);
    PQfinish(c);
    assert_true(gist);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_same_as_sqlite),
        cmocka_unit_test(test_explain_uses_gist),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
