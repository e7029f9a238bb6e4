/*
 * db_points.c — the identified points of a model and their R*Tree index
 * (model_points_rtree, kept in step by the triggers of db_schema.c).
 *
 * Nearest neighbours (db_point_nearest), in the scaled metric
 * d^2 = sum(((g - p)/scale)^2):
 *   - a model of at most DB_NEAREST_SCAN points, or of no more than k, is
 *     scanned whole (cheaper than the tree for a few dozen rows);
 *   - otherwise a box of half-width r*scale[i] around g is grown (doubling r)
 *     until it holds >= k of the model's points. The k-th best of those,
 *     d_k, is an upper bound of the true k-th distance. If d_k <= r the ball
 *     of radius d_k lies inside the box, so the answer is exact; if not, one
 *     more box query of half-width d_k collects every point of that ball.
 *   r starts from the model's extent (one index-covered aggregate): the
 *   scaled Chebyshev distance from g to the model's bounding box plus its
 *   half-extent times (k/count)^(1/4), the box a uniform cloud would need.
 * Stored R*Tree boxes are float32 rounded outwards, so the tree never misses
 * a point; distances are computed from the exact REAL columns.
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "db/db_int.h"

typedef struct {
    int64_t id;
    double d2; /* scaled squared distance */
} cand;

typedef struct {
    cand *v;
    size_t n, cap;
} cand_set;

/* Columns in DB_POINT_COLS order. */
static void point_read(sqlite3_stmt *st, db_point_row *p, int copy, int *oom)
{
    p->id = sqlite3_column_int64(st, 0);
    p->model_id = sqlite3_column_int64(st, 1);
    p->label = db_col(st, 2, copy, oom);
    p->mu = sqlite3_column_double(st, 3);
    p->mach_hover = sqlite3_column_double(st, 4);
    p->ct = sqlite3_column_double(st, 5);
    p->lambda = sqlite3_column_double(st, 6);
    p->params_json = db_col(st, 7, copy, oom);
    p->fit_json = db_col(st, 8, copy, oom);
    p->inputs_json = db_col(st, 9, copy, oom);
    p->distance = 0;
}

void db_point_clear(db_point_row *p)
{
    if (!p) return;
    free(p->label);
    free(p->params_json);
    free(p->fit_json);
    free(p->inputs_json);
    memset(p, 0, sizeof *p);
}

int64_t db_point_insert(db_conn *c, int64_t model_id, const db_point_row *p, char *err, size_t n)
{
    if (!p || model_id <= 0) return db_errf(err, n, "point: model_id is required"), DB_EINVAL;
    if (!isfinite(p->mu) || !isfinite(p->mach_hover) || !isfinite(p->ct) || !isfinite(p->lambda))
        return db_errf(err, n, "point: mu, mach_hover, ct and lambda must be finite"), DB_EINVAL;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_PUT, err, n);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    db_bind_text(st, 2, p->label);
    sqlite3_bind_double(st, 3, p->mu);
    sqlite3_bind_double(st, 4, p->mach_hover);
    sqlite3_bind_double(st, 5, p->ct);
    sqlite3_bind_double(st, 6, p->lambda);
    db_bind_text(st, 7, p->params_json);
    db_bind_text(st, 8, p->fit_json);
    db_bind_text(st, 9, p->inputs_json);
    return db_insert_done(c, DB_STMT_POINT_PUT, st, err, n);
}

int64_t db_point_put(db_conn *c, const db_point_row *p, char *err, size_t n)
{
    if (!c || !p) return db_errf(err, n, "point: no point"), DB_EINVAL;
    DB_PG(c, dbpg_point_put(c, p, err, n));
    int64_t id = db_tx_begin(c, err, n);
    if (id < 0) return id;
    return db_tx_end(c, db_point_insert(c, p->model_id, p, err, n), err, n);
}

static int model_exists(db_conn *c, int64_t model_id)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_MODEL_EXISTS, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    int rc = sqlite3_step(st);
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_MODEL_EXISTS, st);
    return status;
}

/* Steps a bound point query (DB_POINT_COLS), calling cb per row. */
static int point_each(db_conn *c, int id, sqlite3_stmt *st, int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    int rc, oom = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_point_row p;
        point_read(st, &p, 0, &oom);
        if (cb(&p, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, id, st);
    return status;
}

int db_point_list(db_conn *c, int64_t model_id, int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_point_list(c, model_id, cb, ud));
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_LIST, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    return point_each(c, DB_STMT_POINT_LIST, st, cb, ud);
}

/* Binds the R*Tree box ?2..?9 from lo[4], hi[4]. */
static void bind_box(sqlite3_stmt *st, const double lo[4], const double hi[4])
{
    for (int i = 0; i < 4; i++) {
        sqlite3_bind_double(st, 2 + 2 * i, lo[i]);
        sqlite3_bind_double(st, 3 + 2 * i, hi[i]);
    }
}

int db_point_range(db_conn *c, int64_t model_id, const double lo[4], const double hi[4],
                   int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    if (!c || !lo || !hi || !cb) return DB_EINVAL;
    for (int i = 0; i < 4; i++)
        if (isnan(lo[i]) || isnan(hi[i])) return DB_EINVAL;
    DB_PG(c, dbpg_point_range(c, model_id, lo, hi, cb, ud));
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_RANGE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    bind_box(st, lo, hi);
    return point_each(c, DB_STMT_POINT_RANGE, st, cb, ud);
}

/* ---- nearest neighbours ---- */

static double dist2(const double g[4], const double s[4], const double p[4])
{
    double d2 = 0;
    for (int i = 0; i < 4; i++) {
        double t = (g[i] - p[i]) / s[i];
        d2 += t * t;
    }
    return d2;
}

static int cand_cmp(const void *a, const void *b)
{
    const cand *x = a, *y = b;
    if (x->d2 != y->d2) return x->d2 < y->d2 ? -1 : 1;
    return (x->id > y->id) - (x->id < y->id);
}

static int cand_push(cand_set *cs, int64_t id, double d2)
{
    if (cs->n == cs->cap) {
        size_t cap = cs->cap ? 2 * cs->cap : 64;
        cand *v = realloc(cs->v, cap * sizeof *v);
        if (!v) return DB_EIO;
        cs->v = v;
        cs->cap = cap;
    }
    cs->v[cs->n++] = (cand){id, d2};
    return DB_OK;
}

/* Collects (id, d2) of the rows of a bound query: id, mu, mach_hover, ct, lambda. */
static int cand_collect(db_conn *c, int id, sqlite3_stmt *st, const double g[4], const double s[4], cand_set *cs)
{
    int rc = SQLITE_DONE, status = DB_OK;
    cs->n = 0;
    while (status == DB_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        double p[4];
        for (int i = 0; i < 4; i++) p[i] = sqlite3_column_double(st, 1 + i);
        status = cand_push(cs, sqlite3_column_int64(st, 0), dist2(g, s, p));
    }
    if (status == DB_OK && rc != SQLITE_DONE) status = db_fail(c, rc, NULL, 0);
    db_stmt_done(c, id, st);
    if (status == DB_OK && cs->n > 1) qsort(cs->v, cs->n, sizeof *cs->v, cand_cmp);
    return status;
}

static int cand_all(db_conn *c, int64_t model_id, const double g[4], const double s[4], cand_set *cs)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_COORDS, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    return cand_collect(c, DB_STMT_POINT_COORDS, st, g, s, cs);
}

/* The model's points in the box of half-width r (scaled) around g. */
static int cand_box(db_conn *c, int64_t model_id, const double g[4], const double s[4], double r, cand_set *cs)
{
    double lo[4], hi[4];
    for (int i = 0; i < 4; i++) {
        lo[i] = g[i] - r * s[i];
        hi[i] = g[i] + r * s[i];
    }
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_BOX, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    bind_box(st, lo, hi);
    return cand_collect(c, DB_STMT_POINT_BOX, st, g, s, cs);
}

/* Count and bounding box of a model's points: ext[0..3] lo, ext[4..7] hi. */
static int64_t point_stats(db_conn *c, int64_t model_id, double ext[8])
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_STATS, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    int rc = sqlite3_step(st);
    int64_t count = rc == SQLITE_ROW ? sqlite3_column_int64(st, 0) : db_fail(c, rc, NULL, 0);
    for (int i = 0; i < 4 && rc == SQLITE_ROW; i++) {
        ext[i] = sqlite3_column_double(st, 1 + 2 * i);
        ext[4 + i] = sqlite3_column_double(st, 2 + 2 * i);
    }
    db_stmt_done(c, DB_STMT_POINT_STATS, st);
    return count;
}

static double first_radius(const double g[4], const double s[4], const double ext[8], int k, int64_t count)
{
    double out = 0, half = 0;
    for (int i = 0; i < 4; i++) {
        double below = (ext[i] - g[i]) / s[i], above = (g[i] - ext[4 + i]) / s[i];
        out = fmax(out, fmax(below, above));
        half = fmax(half, (ext[4 + i] - ext[i]) / s[i] / 2);
    }
    double r = out + half * pow((double)k / (double)count, 0.25);
    return r > 0 ? r : half > 0 ? half * 1e-6 : 1.0;
}

/* Grows the box until it holds >= k points, then makes the answer exact. */
static int cand_tree(db_conn *c, int64_t model_id, const double g[4], const double s[4], int k, int64_t count,
                     const double ext[8], cand_set *cs)
{
    double r = first_radius(g, s, ext, k, count);
    int rc = DB_OK;
    for (int step = 0; step < 200; step++, r *= 2) {
        if ((rc = cand_box(c, model_id, g, s, r, cs)) < 0 || cs->n >= (size_t)k) break;
    }
    if (rc < 0) return rc;
    if (cs->n < (size_t)k) /* cannot happen short of a damaged tree: be exact anyway */
        return cand_all(c, model_id, g, s, cs);
    double dk = sqrt(cs->v[k - 1].d2);
    if (dk <= r) return DB_OK;
    return cand_box(c, model_id, g, s, dk * (1 + 1e-9) + DBL_MIN, cs);
}

/* Reads the full rows of the best k candidates and hands them to cb. */
static int cand_emit(db_conn *c, const cand_set *cs, int k, int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    int status = DB_OK;
    for (size_t i = 0; i < cs->n && i < (size_t)k && status == DB_OK; i++) {
        sqlite3_stmt *st = db_stmt(c, DB_STMT_POINT_GET, NULL, 0);
        if (!st) return DB_EIO;
        sqlite3_bind_int64(st, 1, cs->v[i].id);
        int rc = sqlite3_step(st), oom = 0, stop = 0;
        if (rc == SQLITE_ROW) {
            db_point_row p;
            point_read(st, &p, 0, &oom);
            p.distance = sqrt(cs->v[i].d2);
            stop = cb(&p, ud);
        } else {
            status = rc == SQLITE_DONE ? DB_EIO : db_fail(c, rc, NULL, 0);
        }
        db_stmt_done(c, DB_STMT_POINT_GET, st);
        if (stop) break;
    }
    return status;
}

static int nearest_args_ok(const double g[4], const double s[4], int k)
{
    if (!g || k < 1 || k > DB_NEAREST_MAX_K) return 0;
    for (int i = 0; i < 4; i++)
        if (!isfinite(g[i]) || !isfinite(s[i]) || !(s[i] > 0)) return 0;
    return 1;
}

int db_point_nearest(db_conn *c, int64_t model_id, const double g[4], const double scale[4], int k,
                     int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    static const double ones[4] = {1, 1, 1, 1};
    const double *s = scale ? scale : ones;
    if (!c || !cb || !nearest_args_ok(g, s, k)) return DB_EINVAL;
    DB_PG(c, dbpg_point_nearest(c, model_id, g, s, k, cb, ud));
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    double ext[8];
    int64_t count = point_stats(c, model_id, ext);
    if (count <= 0) return (int)count;
    cand_set cs = {0};
    if (count <= DB_NEAREST_SCAN || count <= k)
        rc = cand_all(c, model_id, g, s, &cs);
    else
        rc = cand_tree(c, model_id, g, s, k, count, ext, &cs);
    if (rc == DB_OK) rc = cand_emit(c, &cs, k, cb, ud);
    free(cs.v);
    return rc;
}
