/*
 * db.c — the store, its per-thread connections, the statement cache,
 * transactions and error mapping. Tables live in db_models.c, db_points.c
 * and db_jobs.c; the schema in db_schema.c.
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
#define DB_STATUS_MSG(name, value, msg) case name: return msg;
        DB_STATUS(DB_STATUS_MSG)
#undef DB_STATUS_MSG
    }
    return rc > 0 ? "ok" : "unknown error";
}

void db_errf(char *err, size_t n, const char *fmt, ...)
{
    if (!err || n == 0)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

static int db_code(int rc)
{
    switch (rc & 0xff) {
    case SQLITE_OK: case SQLITE_ROW: case SQLITE_DONE: return DB_OK;
    case SQLITE_BUSY: case SQLITE_LOCKED: return DB_EBUSY;
    case SQLITE_NOTFOUND: return DB_ENOTFOUND;
    case SQLITE_MISUSE: case SQLITE_RANGE: case SQLITE_TOOBIG: case SQLITE_MISMATCH: return DB_EINVAL;
    case SQLITE_CONSTRAINT: break;
    default: return DB_EIO;
    }
    switch (rc) {
    case SQLITE_CONSTRAINT_FOREIGNKEY: return DB_ENOTFOUND; /* a referenced row is missing */
    case SQLITE_CONSTRAINT_UNIQUE: case SQLITE_CONSTRAINT_PRIMARYKEY: return DB_ECONFLICT;
    default: return DB_EINVAL;                              /* CHECK, NOT NULL */
    }
}

int db_fail(db_conn *c, int rc, char *err, size_t n)
{
    int code = db_code(rc);
    if (code == DB_OK)
        return DB_OK;
    db_errf(err, n, "%s (%s)", c && c->db ? sqlite3_errmsg(c->db) : sqlite3_errstr(rc),
            db_strerror(code));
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
    if (!st)
        return;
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
    if (!st)
        return DB_EIO;
    sqlite3_bind_int64(st, 1, key);
    int rc = sqlite3_step(st), oom = 0;
    if (rc == SQLITE_ROW)
        read(st, out, 1, &oom);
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
    if (!st)
        return DB_EIO;
    int rc = db_step_done(c, st, err, n);
    db_stmt_done(c, id, st);
    return rc;
}

int db_tx_begin(db_conn *c, char *err, size_t n)
{
    return run_stmt(c, DB_STMT_BEGIN, err, n);
}

int64_t db_tx_end(db_conn *c, int64_t status, char *err, size_t n)
{
    if (status >= 0) {
        int rc = run_stmt(c, DB_STMT_COMMIT, err, n);
        if (rc == DB_OK)
            return status;
        status = rc;
    }
    if (!sqlite3_get_autocommit(c->db))
        run_stmt(c, DB_STMT_ROLLBACK, NULL, 0);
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

char *db_col_text(sqlite3_stmt *st, int col)
{
    return (char *)sqlite3_column_text(st, col);
}

char *db_col_dup(sqlite3_stmt *st, int col, int *oom)
{
    const char *s = (const char *)sqlite3_column_text(st, col);
    if (!s)
        return NULL;
    char *d = strdup(s);
    if (!d)
        *oom = 1;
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

/* ---- connections ---- */

static void conn_close(db_conn *c)
{
    for (int i = 0; i < DB_STMT_COUNT; i++)
        sqlite3_finalize(c->stmt[i]);
    sqlite3_close_v2(c->db);
    free(c);
}

/* Per-connection settings. journal_mode=WAL persists in the file; the rest
 * are per connection. Constant SQL, no values: sqlite3_exec is enough. */
static int conn_setup(db_conn *c, char *err, size_t n)
{
    static const char *const pragmas[] = {"PRAGMA synchronous=FULL", "PRAGMA foreign_keys=ON"};
    sqlite3_extended_result_codes(c->db, 1);
    sqlite3_busy_timeout(c->db, DB_BUSY_TIMEOUT_MS);
    char mode[16] = "";
    int rc = db_conn_pragma(c, "journal_mode=WAL", mode, sizeof mode);
    if (rc < 0)
        return db_errf(err, n, "journal_mode: %s", sqlite3_errmsg(c->db)), rc;
    if (strcmp(mode, "wal") != 0)
        return db_errf(err, n, "journal_mode is %s, WAL needed", mode), DB_EIO;
    for (size_t i = 0; i < sizeof pragmas / sizeof *pragmas; i++) {
        rc = sqlite3_exec(c->db, pragmas[i], NULL, NULL, NULL);
        if (rc != SQLITE_OK)
            return db_fail(c, rc, err, n);
    }
    return DB_OK;
}

static db_conn *conn_open(db_store *s, char *err, size_t n)
{
    db_conn *c = calloc(1, sizeof *c);
    if (!c)
        return db_errf(err, n, "out of memory"), NULL;
    c->store = s;
    int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
    int rc = sqlite3_open_v2(s->path, &c->db, flags, NULL);
    if (rc != SQLITE_OK) {
        db_errf(err, n, "%s: %s", s->path, c->db ? sqlite3_errmsg(c->db) : sqlite3_errstr(rc));
        conn_close(c);
        return NULL;
    }
    if (conn_setup(c, err, n) < 0) {
        conn_close(c);
        return NULL;
    }
    return c;
}

/* Thread exit: unlink this thread's connection from its store and close it. */
static void conn_release(void *p)
{
    db_conn *c = p, **pp;
    db_store *s = c->store;
    pthread_mutex_lock(&s->mu);
    for (pp = &s->conns; *pp && *pp != c; pp = &(*pp)->next)
        ;
    if (*pp)
        *pp = c->next;
    pthread_mutex_unlock(&s->mu);
    conn_close(c);
}

db_conn *db_conn_get(db_store *s, char *err, size_t n)
{
    if (!s)
        return db_errf(err, n, "no store"), NULL;
    db_conn *c = pthread_getspecific(s->key);
    if (c)
        return c;
    if (!(c = conn_open(s, err, n)))
        return NULL;
    if (pthread_setspecific(s->key, c) != 0) {
        conn_close(c);
        return db_errf(err, n, "pthread_setspecific failed"), NULL;
    }
    pthread_mutex_lock(&s->mu);
    c->next = s->conns;
    s->conns = c;
    pthread_mutex_unlock(&s->mu);
    return c;
}

/* ---- the store ---- */

db_store *db_store_open(const char *path, char *err, size_t n)
{
    if (!path || !*path)
        return db_errf(err, n, "no database path"), NULL;
    db_store *s = calloc(1, sizeof *s);
    if (!s || !(s->path = strdup(path))) {
        free(s);
        return db_errf(err, n, "out of memory"), NULL;
    }
    if (pthread_key_create(&s->key, conn_release) != 0) {
        free(s->path);
        free(s);
        return db_errf(err, n, "pthread_key_create failed"), NULL;
    }
    pthread_mutex_init(&s->mu, NULL);
    db_conn *c = db_conn_get(s, err, n);
    if (!c || db_migrate(c, &s->migrated, err, n) < 0) {
        db_store_close(s);
        return NULL;
    }
    return s;
}

void db_store_close(db_store *s)
{
    if (!s)
        return;
    pthread_setspecific(s->key, NULL);
    pthread_key_delete(s->key); /* no destructor runs for it from here on */
    pthread_mutex_lock(&s->mu);
    while (s->conns) {
        db_conn *c = s->conns;
        s->conns = c->next;
        conn_close(c);
    }
    pthread_mutex_unlock(&s->mu);
    pthread_mutex_destroy(&s->mu);
    free(s->path);
    free(s);
}

const char *db_store_path(const db_store *s)
{
    return s ? s->path : NULL;
}

int db_store_migrated(const db_store *s)
{
    return s ? s->migrated : 0;
}

int db_schema_version(db_conn *c)
{
    if (!c)
        return DB_EINVAL;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_USER_VERSION, NULL, 0);
    if (!st)
        return DB_EIO;
    int rc = sqlite3_step(st);
    int v = rc == SQLITE_ROW ? sqlite3_column_int(st, 0) : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_USER_VERSION, st);
    return v;
}

/* Pragmas cannot take bound values, so only these fixed texts are run. */
int db_conn_pragma(db_conn *c, const char *name, char *out, size_t n)
{
    static const char *const allowed[] = {
        "journal_mode", "journal_mode=WAL", "synchronous", "foreign_keys", "busy_timeout",
        "user_version", "integrity_check", "foreign_key_check", "compile_options",
    };
    static const char *const sql[] = {
        "PRAGMA journal_mode", "PRAGMA journal_mode=WAL", "PRAGMA synchronous", "PRAGMA foreign_keys",
        "PRAGMA busy_timeout", "PRAGMA user_version", "PRAGMA integrity_check",
        "PRAGMA foreign_key_check", "PRAGMA compile_options",
    };
    size_t i = 0, count = sizeof allowed / sizeof *allowed;
    if (!c || !name || !out || n == 0)
        return DB_EINVAL;
    while (i < count && strcmp(allowed[i], name) != 0)
        i++;
    if (i == count)
        return DB_EINVAL;
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(c->db, sql[i], -1, &st, NULL);
    out[0] = '\0';
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *v = (const char *)sqlite3_column_text(st, 0);
        snprintf(out, n, "%s", v ? v : "");
        rc = SQLITE_OK;
    }
    sqlite3_finalize(st);
    return rc == SQLITE_OK || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
}

int db_backup(db_conn *c, const char *dest_path, char *err, size_t n)
{
    if (!c || !dest_path || !*dest_path)
        return db_errf(err, n, "no backup path"), DB_EINVAL;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_BACKUP, err, n);
    if (!st)
        return DB_EIO;
    db_bind_text(st, 1, dest_path);
    int rc = db_step_done(c, st, err, n);
    db_stmt_done(c, DB_STMT_BACKUP, st);
    return rc;
}
