/*
 * db_int.h — what the files of db/ share and nobody else sees: the store and
 * connection structs, the statement cache, transactions and error mapping.
 *
 * Statements: db_stmt() hands out the connection's cached statement for an
 * id (prepared on first use, SQLITE_PREPARE_PERSISTENT) and marks it busy;
 * db_stmt_done() resets it, clears its bindings and frees it for the next
 * user. When the cached one is already busy (a callback reading through the
 * same connection while a list is being stepped) a private statement is
 * prepared instead and finalized by db_stmt_done(), so a callback can never
 * reset the statement its caller is stepping.
 */
#ifndef FRAME_DB_INT_H
#define FRAME_DB_INT_H

#include <libpq-fe.h>
#include <pthread.h>
#include <sqlite3.h>

#include "db/db.h"
#include "db/db_sql.h"

enum {
#define DB_STMT_ENUM(name, sql) DB_STMT_##name,
    DB_STMTS(DB_STMT_ENUM)
#undef DB_STMT_ENUM
        DB_STMT_COUNT
};

struct db_conn {
    sqlite3 *db; /* the SQLite back-end's connection, or NULL */
    PGconn *pg;  /* the PostgreSQL back-end's (db_pg.c), or NULL */
    db_store *store;
    sqlite3_stmt *stmt[DB_STMT_COUNT];
    unsigned char busy[DB_STMT_COUNT];
    db_conn *next; /* in store->conns, under store->mu */
};

struct db_store {
    char *path;
    pthread_key_t key; /* this thread's db_conn */
    pthread_mutex_t mu;
    db_conn *conns; /* every open connection, closed by db_store_close */
    int migrated;   /* migrations applied by db_store_open */
    int pg;         /* 1: path is a postgresql:// URI (db_pg.c) */
};

/* The back-end switch at the top of every public function (after its
 * argument checks): a PostgreSQL connection goes to db_pg.c. */
#define DB_PG(c, call)            \
    do {                          \
        if ((c)->pg) return call; \
    } while (0)

/* Busy wait for a lock before giving up with DB_EBUSY, in ms. */
#define DB_BUSY_TIMEOUT_MS 5000

sqlite3_stmt *db_stmt(db_conn *c, int id, char *err, size_t n);
void db_stmt_done(db_conn *c, int id, sqlite3_stmt *st);

/* One row by id: statement id with key bound as ?1, stepped once; on a row
 * read(st, out, 1, &oom) fills out (copying). DB_OK, DB_ENOTFOUND, an
 * SQLite failure, or DB_EIO when a copy ran out of memory (out cleared
 * by clear then). out is zeroed first by the caller. */
typedef void (*db_row_read_fn)(sqlite3_stmt *st, void *out, int copy, int *oom);
int db_get_row(db_conn *c, int id, int64_t key, void *out, db_row_read_fn read, void (*clear)(void *out));

/* Maps an SQLite result code to DB_E* and writes the message to err. */
int db_fail(db_conn *c, int rc, char *err, size_t n);
void db_errf(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* BEGIN IMMEDIATE; db_tx_end commits when status >= 0 (returning status, or
 * the commit's error) and rolls back otherwise (returning status). */
int db_tx_begin(db_conn *c, char *err, size_t n);
int64_t db_tx_end(db_conn *c, int64_t status, char *err, size_t n);

/* Runs a statement with no result rows wanted; 0 or a DB_E* code. */
int db_step_done(db_conn *c, sqlite3_stmt *st, char *err, size_t n);

/* Binding and reading helpers. A NULL string binds SQL NULL; an id <= 0
 * binds NULL (0 = none). db_col_dup copies a text column (NULL stays NULL)
 * and sets *oom when a copy fails. db_col_text borrows it. */
void db_bind_text(sqlite3_stmt *st, int i, const char *s);
void db_bind_id(sqlite3_stmt *st, int i, int64_t id);
char *db_col_dup(sqlite3_stmt *st, int col, int *oom);
char *db_col_text(sqlite3_stmt *st, int col);
/* db_col_dup when copy, else db_col_text: one reader fills both the owned
 * rows of *_get and the borrowed rows of the list callbacks. */
char *db_col(sqlite3_stmt *st, int col, int copy, int *oom);
/* LIMIT/OFFSET as bound: limit <= 0 = no limit, offset < 0 = 0. */
void db_bind_page(sqlite3_stmt *st, int i, int limit, int offset);
/* Steps an INSERT, releases it and returns the new rowid or a DB_E* code. */
int64_t db_insert_done(db_conn *c, int id, sqlite3_stmt *st, char *err, size_t n);

/* Inserts inside the caller's transaction (db_models.c, db_points.c). */
int64_t db_model_insert(db_conn *c, const db_model_row *m, char *err, size_t n);
int64_t db_point_insert(db_conn *c, int64_t model_id, const db_point_row *p, char *err, size_t n);

/* Wall-clock time as unix seconds (leases). */
double db_now(void);

/* The migrations (db_schema.c): brings c up to DB_SCHEMA_VERSION, one
 * transaction per version; *applied counts the versions applied. */
int db_migrate(db_conn *c, int *applied, char *err, size_t n);

/* ---- the PostgreSQL back-end (db_pg.c), one per public function ---- */
int dbpg_conn_open(db_conn *c, const char *uri, char *err, size_t n);
void dbpg_conn_close(db_conn *c);
int dbpg_migrate(db_conn *c, int *applied, char *err, size_t n);
int dbpg_schema_version(db_conn *c);
/* DB_ENOTSUP with "<what> is not implemented for the PostgreSQL store". */
int64_t dbpg_job_create_campaign(db_conn *c, const char *kind, const char *request_json, const char *key,
                                 const char *body_hash, const char *const *child_requests, int nchildren, int *existing,
                                 char *err, size_t n);
int dbpg_job_children(db_conn *c, int64_t parent_id, int (*cb)(const db_job_row *row, void *ud), void *ud);
db_listener *dbpg_listen(const char *uri, const char *channel, char *err, size_t n);
int dbpg_listen_wait(db_listener *l, int timeout_ms, int64_t *ids, int max);
void dbpg_listen_close(db_listener *l);
void dbpg_describe(const char *uri, char *where, size_t n);
int dbpg_unsupported(const char *what, char *err, size_t n);
int dbpg_backup(db_conn *c, const char *dest, char *err, size_t n);
int64_t dbpg_rotor_put(db_conn *c, const char *name, const char *rotor_json, char *err, size_t n);
int dbpg_rotor_get(db_conn *c, int64_t id, char **name, char **rotor_json);
int64_t dbpg_dataset_put(db_conn *c, const char *name, const char *source, int64_t rotor_id, const char *dataset_json,
                         int nconditions, int nobservers, char *err, size_t n);
int dbpg_dataset_get(db_conn *c, int64_t id, char **dataset_json);
int64_t dbpg_dataset_rotor(db_conn *c, int64_t id);
int dbpg_dataset_list(db_conn *c, int limit, int offset, int (*cb)(const db_dataset_row *row, void *ud), void *ud);
int64_t dbpg_model_put_points(db_conn *c, const db_model_row *m, const db_point_row *pts, size_t npts, char *err,
                              size_t n);
int dbpg_model_get(db_conn *c, int64_t id, db_model_row *out);
int dbpg_model_list(db_conn *c, int limit, int offset, int (*cb)(const db_model_row *row, void *ud), void *ud);
int dbpg_model_lineage(db_conn *c, int64_t id, int (*cb)(const db_model_row *row, void *ud), void *ud);
int dbpg_model_version(db_conn *c, int64_t id, int64_t *version, char **created_at);
int dbpg_fit_get(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
                 char **fit_json);
int dbpg_fit_put(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
                 const char *fit_json, char *err, size_t n);
int dbpg_fit_delete(db_conn *c, int64_t model_id);
int64_t dbpg_point_put(db_conn *c, const db_point_row *p, char *err, size_t n);
int dbpg_point_list(db_conn *c, int64_t model_id, int (*cb)(const db_point_row *row, void *ud), void *ud);
int dbpg_point_range(db_conn *c, int64_t model_id, const double lo[4], const double hi[4],
                     int (*cb)(const db_point_row *row, void *ud), void *ud);
int dbpg_point_nearest(db_conn *c, int64_t model_id, const double g[4], const double s[4], int k,
                       int (*cb)(const db_point_row *row, void *ud), void *ud);
int64_t dbpg_hemisphere_put(db_conn *c, const db_hemisphere_row *h, char *err, size_t n);
int dbpg_hemisphere_get(db_conn *c, int64_t id, db_hemisphere_row *out);
int dbpg_hemisphere_list(db_conn *c, int limit, int offset, int (*cb)(const db_hemisphere_row *row, void *ud),
                         void *ud);
int dbpg_job_get(db_conn *c, int64_t id, db_job_row *out);
int64_t dbpg_job_create(db_conn *c, const char *kind, const char *request_json, const char *key, const char *body_hash,
                        int *existing, char *err, size_t n);
int64_t dbpg_job_claim(db_conn *c, const char *owner, double lease_s, db_job_row *out);
int dbpg_job_heartbeat(db_conn *c, int64_t id, const char *owner, double lease_s, int *cancel);
int dbpg_job_progress(db_conn *c, int64_t id, const char *owner, double progress, int64_t iteration,
                      int64_t evaluations, double best_error, const char *progress_json, const void *checkpoint,
                      size_t checkpoint_len);
int dbpg_job_finish_ids(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                        const char *error, int64_t model_id, int64_t dataset_id);
int dbpg_job_release(db_conn *c, int64_t id, const char *owner);
int64_t dbpg_job_succeed_with_model(db_conn *c, int64_t id, const char *owner, const db_model_row *m,
                                    const db_point_row *pts, size_t npts, const char *result_json, char *err, size_t n);
int dbpg_job_cancel(db_conn *c, int64_t id);
int dbpg_job_list(db_conn *c, const char *state, int limit, int offset, int (*cb)(const db_job_row *row, void *ud),
                  void *ud);
int dbpg_job_count(db_conn *c, const char *state);

#endif
