/*
 * db.h — the FRAME store: SQLite in WAL mode, one connection per thread.
 *
 * This module owns every SQL statement of the project. It knows nothing of
 * HTTP or of the engine; JSON documents are stored and returned as text.
 *
 * Durability: WAL, synchronous=FULL (an identified model that took minutes
 * must never roll back), busy_timeout, foreign keys on, writes in BEGIN
 * IMMEDIATE transactions, prepared statements only (cached per connection).
 * Schema migrations run through PRAGMA user_version when the store opens.
 *
 * Ownership: a db_store is created by db_store_open and released by
 * db_store_close after every thread has stopped using it. db_conn_get returns
 * the calling thread's connection (opened on first use, closed when the
 * thread exits or at db_store_close); never pass it to another thread.
 * Every char * returned through an out-parameter or struct is malloc'd and
 * owned by the caller (free()); db_job_clear / db_point_clear free a struct's
 * strings. Errors: functions return 0 (or a positive id) on success and a
 * negative DB_E* code on failure, with a message in err[n] when err != NULL.
 */
#ifndef FRAME_DB_H
#define FRAME_DB_H

#include <stddef.h>
#include <stdint.h>

#define DB_SCHEMA_VERSION 1

enum { DB_OK = 0, DB_ENOTFOUND = -1, DB_EBUSY = -2, DB_ECONFLICT = -3, DB_EIO = -4, DB_EINVAL = -5 };

typedef struct db_store db_store;
typedef struct db_conn db_conn;

db_store *db_store_open(const char *path, char *err, size_t n); /* creates dirs? no: the file */
void db_store_close(db_store *s);
const char *db_store_path(const db_store *s);
db_conn *db_conn_get(db_store *s, char *err, size_t n);
int db_schema_version(db_conn *c);
/* Online backup of the whole store into a new file (VACUUM INTO). */
int db_backup(db_conn *c, const char *dest_path, char *err, size_t n);

/* ---- rotors ---- */
int64_t db_rotor_put(db_conn *c, const char *name, const char *rotor_json, char *err, size_t n);
int db_rotor_get(db_conn *c, int64_t id, char **name, char **rotor_json);

/* ---- datasets ---- */
int64_t db_dataset_put(db_conn *c, const char *name, const char *source, int64_t rotor_id,
                       const char *dataset_json, int nconditions, int nobservers,
                       char *err, size_t n);
int db_dataset_get(db_conn *c, int64_t id, char **dataset_json);
typedef struct {
    int64_t id, rotor_id;
    char *name, *source, *created_at;
    int nconditions, nobservers;
} db_dataset_row;
/* Calls cb for each dataset, newest first; cb returns nonzero to stop. */
int db_dataset_list(db_conn *c, int limit, int offset,
                    int (*cb)(const db_dataset_row *row, void *ud), void *ud);

/* ---- models and their identified points ---- */
typedef struct {
    int64_t id, rotor_id, dataset_id, parent_id; /* 0 = none */
    char *name, *mode, *effects_json, *report_json, *created_at;
} db_model_row;
int64_t db_model_put(db_conn *c, const db_model_row *m, char *err, size_t n);
int db_model_get(db_conn *c, int64_t id, db_model_row *out);
int db_model_list(db_conn *c, int limit, int offset,
                  int (*cb)(const db_model_row *row, void *ud), void *ud);
/* Lineage, from the model itself back to its root (cb in that order). */
int db_model_lineage(db_conn *c, int64_t id,
                     int (*cb)(const db_model_row *row, void *ud), void *ud);
void db_model_clear(db_model_row *m);

typedef struct {
    int64_t id, model_id;
    double mu, mach_hover, ct, lambda;  /* governing parameters */
    char *label, *params_json, *fit_json;
    double distance;                    /* filled by db_point_nearest */
} db_point_row;
int64_t db_point_put(db_conn *c, const db_point_row *p, char *err, size_t n);
/* All points of a model, in insertion order. */
int db_point_list(db_conn *c, int64_t model_id,
                  int (*cb)(const db_point_row *row, void *ud), void *ud);
/* The k points of a model nearest g[4] = (mu, mach_hover, ct, lambda) in the
 * metric sum(((g - p)/scale)^2), through the R*Tree; best first. */
int db_point_nearest(db_conn *c, int64_t model_id, const double g[4], const double scale[4],
                     int k, int (*cb)(const db_point_row *row, void *ud), void *ud);
/* Points with every governing parameter inside [lo[i], hi[i]] (R*Tree range). */
int db_point_range(db_conn *c, int64_t model_id, const double lo[4], const double hi[4],
                   int (*cb)(const db_point_row *row, void *ud), void *ud);
void db_point_clear(db_point_row *p);

/* ---- jobs ---- */
typedef struct {
    int64_t id;
    char *kind;            /* "identify", "process" */
    char *state;           /* queued | running | succeeded | failed | cancelled */
    char *request_json, *progress_json, *result_json, *error, *idempotency_key;
    char *created_at, *started_at, *finished_at, *lease_owner;
    double progress, best_error, lease_expires; /* lease as unix seconds */
    int64_t iteration, evaluations, model_id, dataset_id, attempts;
    void *checkpoint; size_t checkpoint_len; /* opaque blob */
    int cancel_requested;
} db_job_row;
/* Creates a queued job. With an idempotency key: if a job with that key
 * exists and body_hash matches, returns its id with *existing = 1; if the
 * hash differs returns DB_ECONFLICT. */
int64_t db_job_create(db_conn *c, const char *kind, const char *request_json,
                      const char *idempotency_key, const char *body_hash,
                      int *existing, char *err, size_t n);
/* Atomically claims the oldest queued job, or a running job whose lease has
 * expired (attempts += 1), for owner; lease for lease_s seconds. Returns the
 * job id (> 0) and fills out, 0 when there is nothing to do. */
int64_t db_job_claim(db_conn *c, const char *owner, double lease_s, db_job_row *out);
/* Heartbeat: extends the lease if owner still holds it; returns DB_ECONFLICT
 * if it lost the lease; sets *cancel when a cancel was requested. */
int db_job_heartbeat(db_conn *c, int64_t id, const char *owner, double lease_s, int *cancel);
int db_job_progress(db_conn *c, int64_t id, const char *owner, double progress,
                    int64_t iteration, int64_t evaluations, double best_error,
                    const char *progress_json, const void *checkpoint, size_t checkpoint_len);
/* Ends a job: state succeeded/failed/cancelled, with result/error. */
int db_job_finish(db_conn *c, int64_t id, const char *owner, const char *state,
                  const char *result_json, const char *error, int64_t model_id);
/* Queued jobs are cancelled at once; running ones get cancel_requested. */
int db_job_cancel(db_conn *c, int64_t id);
int db_job_get(db_conn *c, int64_t id, db_job_row *out);
/* state NULL = all; newest first. */
int db_job_list(db_conn *c, const char *state, int limit, int offset,
                int (*cb)(const db_job_row *row, void *ud), void *ud);
int db_job_count(db_conn *c, const char *state); /* count by state (NULL = all) */
void db_job_clear(db_job_row *j);

#endif
