/*
 * db.c — the store and its per-thread connections, pragmas and backup. The
 * statement cache, transactions and error mapping are in db_stmt.c, the
 * tables in db_models.c, db_points.c, db_hemispheres.c and db_jobs.c, the
 * schema and its migrations in db_schema.c.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "db/db_int.h"

/* ---- connections ---- */

static void conn_close(db_conn *c)
{
    if (c->pg) dbpg_conn_close(c);
    for (int i = 0; i < DB_STMT_COUNT; i++) sqlite3_finalize(c->stmt[i]);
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
    if (rc < 0) return db_errf(err, n, "journal_mode: %s", sqlite3_errmsg(c->db)), rc;
    if (strcmp(mode, "wal") != 0) return db_errf(err, n, "journal_mode is %s, WAL needed", mode), DB_EIO;
    for (size_t i = 0; i < sizeof pragmas / sizeof *pragmas; i++) {
        rc = sqlite3_exec(c->db, pragmas[i], NULL, NULL, NULL);
        if (rc != SQLITE_OK) return db_fail(c, rc, err, n);
    }
    return DB_OK;
}

static db_conn *conn_open(db_store *s, char *err, size_t n)
{
    db_conn *c = calloc(1, sizeof *c);
    if (!c) return db_errf(err, n, "out of memory"), NULL;
    c->store = s;
    if (s->pg) {
        if (dbpg_conn_open(c, s->path, err, n) < 0) {
            conn_close(c);
            return NULL;
        }
        return c;
    }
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
    if (*pp) *pp = c->next;
    pthread_mutex_unlock(&s->mu);
    conn_close(c);
}

db_conn *db_conn_get(db_store *s, char *err, size_t n)
{
    if (!s) return db_errf(err, n, "no store"), NULL;
    db_conn *c = pthread_getspecific(s->key);
    if (c) return c;
    if (!(c = conn_open(s, err, n))) return NULL;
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

int db_path_is_pg(const char *path)
{
    return path && (strncmp(path, "postgresql://", 13) == 0 || strncmp(path, "postgres://", 11) == 0);
}

db_store *db_store_open(const char *path, char *err, size_t n)
{
    if (!path || !*path) return db_errf(err, n, "no database path"), NULL;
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
    s->pg = db_path_is_pg(path);
    db_conn *c = db_conn_get(s, err, n);
    if (!c || db_migrate(c, &s->migrated, err, n) < 0) {
        db_store_close(s);
        return NULL;
    }
    return s;
}

void db_store_close(db_store *s)
{
    if (!s) return;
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

const char *db_store_path(const db_store *s) { return s ? s->path : NULL; }

db_listener *db_listen(db_store *s, int which, char *err, size_t n)
{
    if (!s || !s->pg) {
        db_errf(err, n, "%s", db_strerror(DB_ENOTSUP));
        return NULL;
    }
    return dbpg_listen(s->path, which == DB_LISTEN_QUEUED ? "frame_jobs_queued" : "frame_jobs", err, n);
}

int db_listen_wait(db_listener *l, int timeout_ms, int64_t *ids, int max)
{
    return l && ids && max > 0 ? dbpg_listen_wait(l, timeout_ms, ids, max) : DB_EINVAL;
}

void db_listen_close(db_listener *l) { dbpg_listen_close(l); }

void db_store_describe(const db_store *s, const char **backend, char *where, size_t n)
{
    *backend = s && s->pg ? "postgresql" : "sqlite";
    if (n) where[0] = 0;
    if (!s || !s->path || !n) return;
    if (s->pg) {
        dbpg_describe(s->path, where, n);
    } else { /* the file name only: the server's folders are not public */
        const char *slash = strrchr(s->path, '/');
        snprintf(where, n, "%s", slash ? slash + 1 : s->path);
    }
}

int db_store_migrated(const db_store *s) { return s ? s->migrated : 0; }

/* Pragmas cannot take bound values, so only these fixed texts are run. */
int db_conn_pragma(db_conn *c, const char *name, char *out, size_t n)
{
    static const char *const allowed[] = {
        "journal_mode", "journal_mode=WAL", "synchronous",       "foreign_keys",    "busy_timeout",
        "user_version", "integrity_check",  "foreign_key_check", "compile_options",
    };
    static const char *const sql[] = {
        "PRAGMA journal_mode",    "PRAGMA journal_mode=WAL",  "PRAGMA synchronous",
        "PRAGMA foreign_keys",    "PRAGMA busy_timeout",      "PRAGMA user_version",
        "PRAGMA integrity_check", "PRAGMA foreign_key_check", "PRAGMA compile_options",
    };
    size_t i = 0, count = sizeof allowed / sizeof *allowed;
    if (!c || !name || !out || n == 0) return DB_EINVAL;
    DB_PG(c, dbpg_unsupported("db_conn_pragma", NULL, 0));
    while (i < count && strcmp(allowed[i], name) != 0) i++;
    if (i == count) return DB_EINVAL;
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
    if (!c || !dest_path || !*dest_path) return db_errf(err, n, "no backup path"), DB_EINVAL;
    DB_PG(c, dbpg_backup(c, dest_path, err, n));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_BACKUP, err, n);
    if (!st) return DB_EIO;
    db_bind_text(st, 1, dest_path);
    int rc = db_step_done(c, st, err, n);
    db_stmt_done(c, DB_STMT_BACKUP, st);
    return rc;
}
