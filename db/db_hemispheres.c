/*
 * db_hemispheres.c — measured hemispheres (issue 9): what POST /hemispheres
 * imports from AAM netCDF spheres and NORAH2 .hem files, stored with the
 * governing parameters of their condition when known, so that the
 * conventional method (issue 5) can look up its neighbours.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "db/db_int.h"

static void bind_real_or_null(sqlite3_stmt *st, int i, int known, double v)
{
    if (known)
        sqlite3_bind_double(st, i, v);
    else
        sqlite3_bind_null(st, i);
}

int64_t db_hemisphere_put(db_conn *c, const db_hemisphere_row *h, char *err, size_t n)
{
    if (!c || !h || !h->name || !h->format || !h->meta_json || !h->levels_json)
        return db_errf(err, n, "hemisphere: name, format, meta_json and levels_json are required"), DB_EINVAL;
    if (!(h->radius_m > 0) || h->nphi <= 0 || h->ntheta <= 0 || h->nfreq <= 0)
        return db_errf(err, n, "hemisphere: radius and grid sizes must be positive"), DB_EINVAL;
    if (h->has_condition && !(isfinite(h->mu) && isfinite(h->mach_hover) && isfinite(h->ct) && isfinite(h->lambda)))
        return db_errf(err, n, "hemisphere: governing parameters must be finite"), DB_EINVAL;
    DB_PG(c, dbpg_hemisphere_put(c, h, err, n));
    int64_t rc = db_tx_begin(c, err, n);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_HEMI_PUT, err, n);
    if (!st) return db_tx_end(c, DB_EIO, err, n);
    db_bind_text(st, 1, h->name);
    db_bind_text(st, 2, h->format);
    bind_real_or_null(st, 3, h->has_condition, h->mu);
    bind_real_or_null(st, 4, h->has_condition, h->mach_hover);
    bind_real_or_null(st, 5, h->has_condition, h->ct);
    bind_real_or_null(st, 6, h->has_condition, h->lambda);
    sqlite3_bind_double(st, 7, h->radius_m);
    sqlite3_bind_int(st, 8, h->nphi);
    sqlite3_bind_int(st, 9, h->ntheta);
    sqlite3_bind_int(st, 10, h->nfreq);
    db_bind_text(st, 11, h->condition_json);
    db_bind_text(st, 12, h->meta_json);
    db_bind_text(st, 13, h->levels_json);
    int64_t id = db_insert_done(c, DB_STMT_HEMI_PUT, st, err, n);
    return db_tx_end(c, id, err, n);
}

/* Columns in DB_HEMI_COLS order, then levels_json. */
static void hemi_read(sqlite3_stmt *st, db_hemisphere_row *h, int copy, int *oom)
{
    memset(h, 0, sizeof *h);
    h->id = sqlite3_column_int64(st, 0);
    h->name = db_col(st, 1, copy, oom);
    h->format = db_col(st, 2, copy, oom);
    h->has_condition = sqlite3_column_type(st, 3) != SQLITE_NULL;
    h->mu = h->has_condition ? sqlite3_column_double(st, 3) : NAN;
    h->mach_hover = h->has_condition ? sqlite3_column_double(st, 4) : NAN;
    h->ct = h->has_condition ? sqlite3_column_double(st, 5) : NAN;
    h->lambda = h->has_condition ? sqlite3_column_double(st, 6) : NAN;
    h->radius_m = sqlite3_column_double(st, 7);
    h->nphi = sqlite3_column_int(st, 8);
    h->ntheta = sqlite3_column_int(st, 9);
    h->nfreq = sqlite3_column_int(st, 10);
    h->condition_json = db_col(st, 11, copy, oom);
    h->meta_json = db_col(st, 12, copy, oom);
    h->created_at = db_col(st, 13, copy, oom);
    h->levels_json = db_col(st, 14, copy, oom);
}

void db_hemisphere_clear(db_hemisphere_row *h)
{
    if (!h) return;
    free(h->name);
    free(h->format);
    free(h->condition_json);
    free(h->meta_json);
    free(h->levels_json);
    free(h->created_at);
    memset(h, 0, sizeof *h);
}

static void hemi_read_row(sqlite3_stmt *st, void *out, int copy, int *oom) { hemi_read(st, out, copy, oom); }
static void hemi_clear_row(void *out) { db_hemisphere_clear(out); }

int db_hemisphere_get(db_conn *c, int64_t id, db_hemisphere_row *out)
{
    if (out) memset(out, 0, sizeof *out);
    if (!c || !out) return DB_EINVAL;
    DB_PG(c, dbpg_hemisphere_get(c, id, out));
    return db_get_row(c, DB_STMT_HEMI_GET, id, out, hemi_read_row, hemi_clear_row);
}

int db_hemisphere_list(db_conn *c, int limit, int offset, int (*cb)(const db_hemisphere_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_hemisphere_list(c, limit, offset, cb, ud));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_HEMI_LIST, NULL, 0);
    if (!st) return DB_EIO;
    db_bind_page(st, 1, limit, offset);
    int rc, oom = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_hemisphere_row h;
        hemi_read(st, &h, 0, &oom);
        if (cb(&h, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_HEMI_LIST, st);
    return status;
}
