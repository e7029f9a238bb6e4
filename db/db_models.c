/*
 * db_models.c — rotors, datasets and models (with their lineage).
 * Points and their R*Tree live in db_points.c.
 */
#include <stdlib.h>
#include <string.h>

#include "db/db_int.h"

/* ---- rotors ---- */

int64_t db_rotor_put(db_conn *c, const char *name, const char *rotor_json, char *err, size_t n)
{
    if (!c || !name || !rotor_json) return db_errf(err, n, "rotor: name and rotor_json are required"), DB_EINVAL;
    DB_PG(c, dbpg_rotor_put(c, name, rotor_json, err, n));
    int64_t rc = db_tx_begin(c, err, n);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_ROTOR_PUT, err, n);
    if (!st) return db_tx_end(c, DB_EIO, err, n);
    db_bind_text(st, 1, name);
    db_bind_text(st, 2, rotor_json);
    return db_tx_end(c, db_insert_done(c, DB_STMT_ROTOR_PUT, st, err, n), err, n);
}

int db_rotor_get(db_conn *c, int64_t id, char **name, char **rotor_json)
{
    if (name) *name = NULL;
    if (rotor_json) *rotor_json = NULL;
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_rotor_get(c, id, name, rotor_json));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_ROTOR_GET, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW) {
        if (name) *name = db_col_dup(st, 0, &oom);
        if (rotor_json) *rotor_json = db_col_dup(st, 1, &oom);
    }
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_ROTOR_GET, st);
    if (oom) {
        if (name) free(*name), *name = NULL;
        if (rotor_json) free(*rotor_json), *rotor_json = NULL;
        status = DB_EIO;
    }
    return status;
}

/* ---- datasets ---- */

int64_t db_dataset_put(db_conn *c, const char *name, const char *source, int64_t rotor_id, const char *dataset_json,
                       int nconditions, int nobservers, char *err, size_t n)
{
    if (!c || !name || !dataset_json || rotor_id <= 0)
        return db_errf(err, n, "dataset: name, rotor_id and dataset_json are required"), DB_EINVAL;
    DB_PG(c, dbpg_dataset_put(c, name, source, rotor_id, dataset_json, nconditions, nobservers, err, n));
    int64_t rc = db_tx_begin(c, err, n);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_DATASET_PUT, err, n);
    if (!st) return db_tx_end(c, DB_EIO, err, n);
    db_bind_text(st, 1, name);
    db_bind_text(st, 2, source);
    sqlite3_bind_int64(st, 3, rotor_id);
    db_bind_text(st, 4, dataset_json);
    sqlite3_bind_int(st, 5, nconditions);
    sqlite3_bind_int(st, 6, nobservers);
    return db_tx_end(c, db_insert_done(c, DB_STMT_DATASET_PUT, st, err, n), err, n);
}

int db_dataset_get(db_conn *c, int64_t id, char **dataset_json)
{
    if (dataset_json) *dataset_json = NULL;
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_dataset_get(c, id, dataset_json));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_DATASET_GET, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW && dataset_json) *dataset_json = db_col_dup(st, 0, &oom);
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_DATASET_GET, st);
    return oom ? DB_EIO : status;
}

int db_dataset_list(db_conn *c, int limit, int offset, int (*cb)(const db_dataset_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_dataset_list(c, limit, offset, cb, ud));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_DATASET_LIST, NULL, 0);
    if (!st) return DB_EIO;
    db_bind_page(st, 1, limit, offset);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_dataset_row d = {
            .id = sqlite3_column_int64(st, 0),
            .rotor_id = sqlite3_column_int64(st, 1),
            .name = db_col_text(st, 2),
            .source = db_col_text(st, 3),
            .created_at = db_col_text(st, 4),
            .nconditions = sqlite3_column_int(st, 5),
            .nobservers = sqlite3_column_int(st, 6),
        };
        if (cb(&d, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_DATASET_LIST, st);
    return status;
}

/* ---- models ---- */

/* Columns in DB_MODEL_COLS order. */
static void model_read(sqlite3_stmt *st, db_model_row *m, int copy, int *oom)
{
    m->id = sqlite3_column_int64(st, 0);
    m->name = db_col(st, 1, copy, oom);
    m->rotor_id = sqlite3_column_int64(st, 2);
    m->dataset_id = sqlite3_column_int64(st, 3); /* NULL reads as 0 = none */
    m->parent_id = sqlite3_column_int64(st, 4);
    m->mode = db_col(st, 5, copy, oom);
    m->effects_json = db_col(st, 6, copy, oom);
    m->report_json = db_col(st, 7, copy, oom);
    m->created_at = db_col(st, 8, copy, oom);
}

void db_model_clear(db_model_row *m)
{
    if (!m) return;
    free(m->name);
    free(m->mode);
    free(m->effects_json);
    free(m->report_json);
    free(m->created_at);
    memset(m, 0, sizeof *m);
}

/* Inside the caller's transaction. */
int64_t db_model_insert(db_conn *c, const db_model_row *m, char *err, size_t n)
{
    if (!m || !m->name || !m->mode || m->rotor_id <= 0)
        return db_errf(err, n, "model: name, rotor_id and mode are required"), DB_EINVAL;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_MODEL_PUT, err, n);
    if (!st) return DB_EIO;
    db_bind_text(st, 1, m->name);
    sqlite3_bind_int64(st, 2, m->rotor_id);
    db_bind_id(st, 3, m->dataset_id);
    db_bind_id(st, 4, m->parent_id);
    db_bind_text(st, 5, m->mode);
    db_bind_text(st, 6, m->effects_json);
    db_bind_text(st, 7, m->report_json);
    return db_insert_done(c, DB_STMT_MODEL_PUT, st, err, n);
}

int64_t db_model_put(db_conn *c, const db_model_row *m, char *err, size_t n)
{
    return db_model_put_points(c, m, NULL, 0, err, n);
}

int64_t db_model_put_points(db_conn *c, const db_model_row *m, const db_point_row *pts, size_t npts, char *err,
                            size_t n)
{
    if (!c || !m || (npts && !pts)) return db_errf(err, n, "model: no model"), DB_EINVAL;
    DB_PG(c, dbpg_model_put_points(c, m, pts, npts, err, n));
    int64_t id = db_tx_begin(c, err, n);
    if (id < 0) return id;
    id = db_model_insert(c, m, err, n);
    for (size_t i = 0; i < npts && id > 0; i++) {
        int64_t rc = db_point_insert(c, id, &pts[i], err, n);
        if (rc < 0) id = rc;
    }
    return db_tx_end(c, id, err, n);
}

static void model_read_row(sqlite3_stmt *st, void *out, int copy, int *oom) { model_read(st, out, copy, oom); }
static void model_clear_row(void *out) { db_model_clear(out); }

int db_model_get(db_conn *c, int64_t id, db_model_row *out)
{
    if (!c || !out) return DB_EINVAL;
    memset(out, 0, sizeof *out);
    DB_PG(c, dbpg_model_get(c, id, out));
    return db_get_row(c, DB_STMT_MODEL_GET, id, out, model_read_row, model_clear_row);
}

/* Steps a bound model query, calling cb per row; *rows counts them. */
static int model_each(db_conn *c, int id, sqlite3_stmt *st, int *rows, int (*cb)(const db_model_row *row, void *ud),
                      void *ud)
{
    int rc, oom = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_model_row m;
        model_read(st, &m, 0, &oom);
        ++*rows;
        if (cb(&m, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, id, st);
    return status;
}

int db_model_list(db_conn *c, int limit, int offset, int (*cb)(const db_model_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_model_list(c, limit, offset, cb, ud));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_MODEL_LIST, NULL, 0);
    if (!st) return DB_EIO;
    db_bind_page(st, 1, limit, offset);
    int rows = 0;
    return model_each(c, DB_STMT_MODEL_LIST, st, &rows, cb, ud);
}

int db_model_lineage(db_conn *c, int64_t id, int (*cb)(const db_model_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_model_lineage(c, id, cb, ud));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_MODEL_LINEAGE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rows = 0;
    int rc = model_each(c, DB_STMT_MODEL_LINEAGE, st, &rows, cb, ud);
    return rc == DB_OK && rows == 0 ? DB_ENOTFOUND : rc;
}

int64_t db_dataset_rotor(db_conn *c, int64_t id)
{
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_dataset_rotor(c, id));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_DATASET_ROTOR, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st);
    int64_t v = rc == SQLITE_ROW    ? sqlite3_column_int64(st, 0)
                : rc == SQLITE_DONE ? DB_ENOTFOUND
                                    : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_DATASET_ROTOR, st);
    return v;
}

int db_model_version(db_conn *c, int64_t id, int64_t *version, char **created_at)
{
    if (version) *version = 0;
    if (created_at) *created_at = NULL;
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_model_version(c, id, version, created_at));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_MODEL_VERSION, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW) {
        if (version) *version = sqlite3_column_int64(st, 0);
        if (created_at) *created_at = db_col_dup(st, 1, &oom);
    }
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_MODEL_VERSION, st);
    return oom ? DB_EIO : status;
}

/* ---- fits of the estimators ---- */

int db_fit_get(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
               char **fit_json)
{
    if (fit_json) *fit_json = NULL;
    if (!c || !estimator || !extrapolation) return DB_EINVAL;
    DB_PG(c, dbpg_fit_get(c, model_id, version, estimator, extrapolation, fit_json));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_FIT_GET, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    db_bind_text(st, 2, estimator);
    db_bind_text(st, 3, extrapolation);
    sqlite3_bind_int64(st, 4, version);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW && fit_json) *fit_json = db_col_dup(st, 0, &oom);
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_FIT_GET, st);
    return oom ? DB_EIO : status;
}

int db_fit_put(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
               const char *fit_json, char *err, size_t n)
{
    if (!c || !estimator || !extrapolation || !fit_json)
        return db_errf(err, n, "fit: estimator, extrapolation and fit_json are required"), DB_EINVAL;
    DB_PG(c, dbpg_fit_put(c, model_id, version, estimator, extrapolation, fit_json, err, n));
    int64_t rc = db_tx_begin(c, err, n);
    if (rc < 0) return (int)rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_FIT_PUT, err, n);
    if (!st) return (int)db_tx_end(c, DB_EIO, err, n);
    sqlite3_bind_int64(st, 1, model_id);
    db_bind_text(st, 2, estimator);
    db_bind_text(st, 3, extrapolation);
    sqlite3_bind_int64(st, 4, version);
    db_bind_text(st, 5, fit_json);
    int s = db_step_done(c, st, err, n);
    db_stmt_done(c, DB_STMT_FIT_PUT, st);
    if (s == DB_OK && sqlite3_changes(c->db) == 0) {
        db_errf(err, n, "model %lld is not at version %lld", (long long)model_id, (long long)version);
        s = DB_ECONFLICT;
    }
    return (int)db_tx_end(c, s, err, n);
}

int db_fit_delete(db_conn *c, int64_t model_id)
{
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_fit_delete(c, model_id));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_FIT_DELETE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, model_id);
    int rc = db_step_done(c, st, NULL, 0);
    db_stmt_done(c, DB_STMT_FIT_DELETE, st);
    return rc;
}
