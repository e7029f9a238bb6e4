/*
 * db_stmt.c — what every file of db/ builds on (db_int.h): status texts and
 * error mapping, the per-connection statement cache, transactions, binding
 * and column helpers. It needs nothing else of db/, so the store (db.c), the
 * schema (db_schema.c) and the tables depend on it and never on each other
 * in a circle.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "db/db_int.h"

static const char *const stmt_sql[DB_STMT_COUNT] = {
#define DB_STMT_SQL(name, sql) [DB_STMT_##name] = sql,
    DB_STMTS(DB_STMT_SQL)
#undef DB_STMT_SQL
};

/* ---- status ---- */

const char *db_strerror(int rc)
{
    switch (rc) {
#define DB_STATUS_MSG(name, value, msg) \
    case name: return msg;
        DB_STATUS(DB_STATUS_MSG)
#undef DB_STATUS_MSG
    }
    return rc > 0 ? "ok" : "unknown error";
}

void db_errf(char *err, size_t n, const char *fmt, ...)
{
    if (!err || n == 0) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

static int db_code(int rc)
{
    switch (rc & 0xff) {
    case SQLITE_OK:
    case SQLITE_ROW:
    case SQLITE_DONE: return DB_OK;
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return DB_EBUSY;
    case SQLITE_NOTFOUND: return DB_ENOTFOUND;
    case SQLITE_MISUSE:
    case SQLITE_RANGE:
    case SQLITE_TOOBIG:
    case SQLITE_MISMATCH: return DB_EINVAL;
    case SQLITE_CONSTRAINT: break;
    default: return DB_EIO;
    }
    switch (rc) {
    case SQLITE_CONSTRAINT_FOREIGNKEY: return DB_ENOTFOUND; /* a referenced row is missing */
    case SQLITE_CONSTRAINT_UNIQUE:
    case SQLITE_CONSTRAINT_PRIMARYKEY: return DB_ECONFLICT;
    default: return DB_EINVAL; /* CHECK, NOT NULL */
    }
}

int db_fail(db_conn *c, int rc, char *err, size_t n)
{
    int code = db_code(rc);
    if (code == DB_OK) return DB_OK;
    db_errf(err, n, "%s (%s)", c && c->db ? sqlite3_errmsg(c->db) : sqlite3_errstr(rc), db_strerror(code));
    return code;
}

/* ---- statements ---- */

sqlite3_stmt *db_stmt(db_conn *c, int id, char *err, size_t n)
{
    sqlite3_stmt *st = NULL;
    int cached = !c->busy[id];
    if (cached && c->stmt[id]) {
        c->busy[id] = 1;
        return c->stmt[id];
    }
    int rc = sqlite3_prepare_v3(c->db, stmt_sql[id], -1, cached ? SQLITE_PREPARE_PERSISTENT : 0, &st, NULL);
    if (rc != SQLITE_OK) {
        db_fail(c, rc, err, n);
        sqlite3_finalize(st);
        return NULL;
    }
    if (cached) {
        c->stmt[id] = st;
        c->busy[id] = 1;
    }
    return st;
}

void db_stmt_done(db_conn *c, int id, sqlite3_stmt *st)
{
    if (!st) return;
    if (st != c->stmt[id]) {
        sqlite3_finalize(st);
        return;
    }
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    c->busy[id] = 0;
}

int db_get_row(db_conn *c, int id, int64_t key, void *out, db_row_read_fn read, void (*clear)(void *out))
{
    sqlite3_stmt *st = db_stmt(c, id, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, key);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW) read(st, out, 1, &oom);
    int status = rc == SQLITE_ROW ? DB_OK : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, id, st);
    if (oom) {
        clear(out);
        status = DB_EIO;
    }
    return status;
}

int db_step_done(db_conn *c, sqlite3_stmt *st, char *err, size_t n)
{
    int rc = sqlite3_step(st);
    return rc == SQLITE_DONE || rc == SQLITE_ROW ? DB_OK : db_fail(c, rc, err, n);
}

static int run_stmt(db_conn *c, int id, char *err, size_t n)
{
    sqlite3_stmt *st = db_stmt(c, id, err, n);
    if (!st) return DB_EIO;
    int rc = db_step_done(c, st, err, n);
    db_stmt_done(c, id, st);
    return rc;
}

int db_tx_begin(db_conn *c, char *err, size_t n) { return run_stmt(c, DB_STMT_BEGIN, err, n); }

int64_t db_tx_end(db_conn *c, int64_t status, char *err, size_t n)
{
    if (status >= 0) {
        int rc = run_stmt(c, DB_STMT_COMMIT, err, n);
        if (rc == DB_OK) return status;
        status = rc;
    }
    if (!sqlite3_get_autocommit(c->db)) run_stmt(c, DB_STMT_ROLLBACK, NULL, 0);
    return status;
}

/* ---- binding and reading ---- */

void db_bind_text(sqlite3_stmt *st, int i, const char *s)
{
    if (s)
        sqlite3_bind_text(st, i, s, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(st, i);
}

void db_bind_id(sqlite3_stmt *st, int i, int64_t id)
{
    if (id > 0)
        sqlite3_bind_int64(st, i, id);
    else
        sqlite3_bind_null(st, i);
}

char *db_col_text(sqlite3_stmt *st, int col) { return (char *)sqlite3_column_text(st, col); }

char *db_col_dup(sqlite3_stmt *st, int col, int *oom)
{
    const char *s = (const char *)sqlite3_column_text(st, col);
    if (!s) return NULL;
    char *d = strdup(s);
    if (!d) *oom = 1;
    return d;
}

char *db_col(sqlite3_stmt *st, int col, int copy, int *oom)
{
    return copy ? db_col_dup(st, col, oom) : db_col_text(st, col);
}

void db_bind_page(sqlite3_stmt *st, int i, int limit, int offset)
{
    sqlite3_bind_int(st, i, limit > 0 ? limit : -1);
    sqlite3_bind_int(st, i + 1, offset > 0 ? offset : 0);
}

int64_t db_insert_done(db_conn *c, int id, sqlite3_stmt *st, char *err, size_t n)
{
    int rc = db_step_done(c, st, err, n);
    int64_t row = rc < 0 ? rc : sqlite3_last_insert_rowid(c->db);
    db_stmt_done(c, id, st);
    return row;
}

double db_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}
