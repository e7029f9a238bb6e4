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
 * owned by the caller (free()); db_model_clear / db_job_clear /
 * db_point_clear free a struct's strings (and the checkpoint). The *_get
 * functions overwrite *out whole, so clear what it held first;
 * out-parameters may be NULL when not wanted. A row handed to a list
 * callback is borrowed: its strings live until the callback returns (copy
 * what you keep). Callbacks may read through the same connection (e.g.
 * db_point_list inside db_model_list) but must not write through it.
 *
 * Errors: functions return 0 (or a positive id) on success and a negative
 * DB_E* code on failure, with a message in err[n] when err != NULL.
 * Optional strings may be NULL; a missing id gives DB_ENOTFOUND (also when a
 * row refers to a missing rotor, dataset or model); malformed JSON or a
 * missing required field gives DB_EINVAL; a lock held past the busy timeout
 * gives DB_EBUSY.
 */
#ifndef FRAME_DB_H
#define FRAME_DB_H

#include <stddef.h>
#include <stdint.h>

#define DB_SCHEMA_VERSION 5

/* The status list: X(name, value, message). */
#define DB_STATUS(X)                     \
    X(DB_OK, 0, "ok")                    \
    X(DB_ENOTFOUND, -1, "not found")     \
    X(DB_EBUSY, -2, "database busy")     \
    X(DB_ECONFLICT, -3, "conflict")      \
    X(DB_EIO, -4, "database error")      \
    X(DB_EINVAL, -5, "invalid argument") \
    X(DB_ENOTSUP, -6, "not supported by this store")
enum {
#define DB_STATUS_ENUM(name, value, msg) name = value,
    DB_STATUS(DB_STATUS_ENUM)
#undef DB_STATUS_ENUM
};
const char *db_strerror(int rc); /* static text; "ok" for rc >= 0 */

typedef struct db_store db_store;
typedef struct db_conn db_conn;

/* Opens (creating the file, not its directory) and migrates the store; the
 * calling thread's connection is opened on the way. A path starting with
 * postgresql:// or postgres:// is a libpq connection URI and selects the
 * PostgreSQL back-end (db/db_pg.c, db/README.md): the same functions, the
 * same semantics, one libpq connection per thread; a function it does not
 * implement returns DB_ENOTSUP (db_conn_pragma). */
int db_path_is_pg(const char *path);
db_store *db_store_open(const char *path, char *err, size_t n);
void db_store_close(db_store *s);
const char *db_store_path(const db_store *s);
/* What /health may show of the store, no secret in it: *backend "sqlite" or
 * "postgresql"; where[n] the file's name (SQLite) or "host/dbname" from the
 * URI (PostgreSQL; "local/dbname" for a unix socket; never the user, the
 * password or the socket's folder). */
void db_store_describe(const db_store *s, const char **backend, char *where, size_t n);
/* How many migrations db_store_open applied (0 when the file was current). */
int db_store_migrated(const db_store *s);
db_conn *db_conn_get(db_store *s, char *err, size_t n);
int db_schema_version(db_conn *c);
/* Reads one pragma as text into out[n], for /health and the tests. Only a
 * fixed list is accepted (journal_mode, synchronous, foreign_keys,
 * busy_timeout, user_version, integrity_check, ...); others: DB_EINVAL. */
int db_conn_pragma(db_conn *c, const char *name, char *out, size_t n);
/* Online backup of the whole store into a new file (SQLite: VACUUM INTO;
 * PostgreSQL: pg_dump --format=custom, restored with pg_restore); the file
 * must not exist yet (DB_EIO otherwise). */
int db_backup(db_conn *c, const char *dest_path, char *err, size_t n);

/* ---- rotors ---- */
int64_t db_rotor_put(db_conn *c, const char *name, const char *rotor_json, char *err, size_t n);
int db_rotor_get(db_conn *c, int64_t id, char **name, char **rotor_json);

/* ---- datasets ---- */
int64_t db_dataset_put(db_conn *c, const char *name, const char *source, int64_t rotor_id, const char *dataset_json,
                       int nconditions, int nobservers, char *err, size_t n);
int db_dataset_get(db_conn *c, int64_t id, char **dataset_json);
/* The rotor row a dataset refers to (> 0), or DB_ENOTFOUND. */
int64_t db_dataset_rotor(db_conn *c, int64_t id);
typedef struct {
    int64_t id, rotor_id;
    char *name, *source, *created_at;
    int nconditions, nobservers;
} db_dataset_row;
/* Calls cb for each dataset, newest first; cb returns nonzero to stop. */
int db_dataset_list(db_conn *c, int limit, int offset, int (*cb)(const db_dataset_row *row, void *ud), void *ud);

/* ---- models and their identified points ---- */
typedef struct {
    int64_t id, model_id;
    double mu, mach_hover, ct, lambda; /* governing parameters (finite) */
    char *label, *params_json, *fit_json;
    double distance;   /* filled by db_point_nearest */
    char *inputs_json; /* the condition's given inputs {"effect.input": value} (effects_input), or NULL */
} db_point_row;
typedef struct {
    int64_t id, rotor_id, dataset_id, parent_id; /* 0 = none */
    char *name, *mode, *effects_json, *report_json, *created_at;
} db_model_row;
/* name, rotor_id and mode are required; created_at and id are ignored. */
int64_t db_model_put(db_conn *c, const db_model_row *m, char *err, size_t n);
/* A model and its points in one transaction (each point's model_id and id
 * are ignored): either all is stored or nothing. Returns the model id. */
int64_t db_model_put_points(db_conn *c, const db_model_row *m, const db_point_row *pts, size_t npts, char *err,
                            size_t n);
int db_model_get(db_conn *c, int64_t id, db_model_row *out);
int db_model_list(db_conn *c, int limit, int offset, int (*cb)(const db_model_row *row, void *ud), void *ud);
/* Lineage, from the model itself back to its root (cb in that order). */
int db_model_lineage(db_conn *c, int64_t id, int (*cb)(const db_model_row *row, void *ud), void *ud);
void db_model_clear(db_model_row *m);
/* The version of a model's points (raised by every insert, update or delete
 * of one of them) and its created_at (malloc'd; may be NULL when not wanted):
 * with the store and the id, what names a fit of the points. */
int db_model_version(db_conn *c, int64_t id, int64_t *version, char **created_at);

/* ---- fits of the estimators (POST /predict) ----
 * One fit_json per (model, estimator, extrapolation), valid for one version
 * of the model's points (a change of the points drops the model's fits).
 * db_fit_get: DB_ENOTFOUND when there is none for that version. db_fit_put
 * replaces the stored one; DB_ECONFLICT (nothing written) when the model is
 * gone or its points are no longer at version. */
int db_fit_get(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
               char **fit_json);
int db_fit_put(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
               const char *fit_json, char *err, size_t n);
/* Drops every stored fit of a model (they are computed again when asked). */
int db_fit_delete(db_conn *c, int64_t model_id);

int64_t db_point_put(db_conn *c, const db_point_row *p, char *err, size_t n);
/* All points of a model, in insertion order. */
int db_point_list(db_conn *c, int64_t model_id, int (*cb)(const db_point_row *row, void *ud), void *ud);
/* The k points of a model nearest g[4] = (mu, mach_hover, ct, lambda) in the
 * metric sum(((g - p)/scale)^2), through the R*Tree; best first (ties by id),
 * distance = sqrt of that sum. scale NULL = all 1; each scale > 0. Fewer
 * than k rows when the model has fewer points; 1 <= k <= DB_NEAREST_MAX_K.
 * Models of up to DB_NEAREST_SCAN points are scanned instead: exact either
 * way. An unknown model gives DB_ENOTFOUND. */
#define DB_NEAREST_MAX_K 10000
#define DB_NEAREST_SCAN  64
int db_point_nearest(db_conn *c, int64_t model_id, const double g[4], const double scale[4], int k,
                     int (*cb)(const db_point_row *row, void *ud), void *ud);
/* Points with every governing parameter inside [lo[i], hi[i]] (R*Tree range),
 * bounds included, in insertion order. */
int db_point_range(db_conn *c, int64_t model_id, const double lo[4], const double hi[4],
                   int (*cb)(const db_point_row *row, void *ud), void *ud);
void db_point_clear(db_point_row *p);

/* ---- jobs ---- */
typedef struct {
    int64_t id;
    char *kind;  /* "identify", "process" */
    char *state; /* queued | running | succeeded | failed | cancelled */
    char *request_json, *progress_json, *result_json, *error, *idempotency_key;
    char *created_at, *started_at, *finished_at, *lease_owner;
    char *claimed_by;                           /* the last claimant (kept after the job ends) */
    int64_t parent_id;                          /* a campaign's child: its parent job, else 0 */
    double progress, best_error, lease_expires; /* lease as unix seconds */
    int64_t iteration, evaluations, model_id, dataset_id, attempts;
    void *checkpoint;
    size_t checkpoint_len; /* opaque blob */
    int cancel_requested;
} db_job_row;
/* Creates a queued job. With an idempotency key: if a job with that key
 * exists and body_hash matches, returns its id with *existing = 1; if the
 * hash differs returns DB_ECONFLICT. The key is UNIQUE in the table, so
 * concurrent creators get one job. NULL or "" key = none; existing may be
 * NULL. */
/* 1 when a job holds this idempotency key, 0 when none does (or on error). */
int db_job_has_key(db_conn *c, const char *idempotency_key);
int64_t db_job_create(db_conn *c, const char *kind, const char *request_json, const char *idempotency_key,
                      const char *body_hash, int *existing, char *err, size_t n);
/* Atomically claims the oldest queued job, or a running job whose lease has
 * expired (attempts += 1), for owner; lease for lease_s seconds. Returns the
 * job id (> 0) and fills out (may be NULL), 0 when there is nothing to do.
 * attempts counts claims: 1 on the first. On the way it ends expired jobs
 * that had a cancel requested (cancelled) or DB_JOB_MAX_ATTEMPTS claims
 * (failed), so a job that kills its worker is not retried forever.
 * Owner names must be unique per worker (e.g. "host:pid:thread"). */
#define DB_JOB_MAX_ATTEMPTS 5
int64_t db_job_claim(db_conn *c, const char *owner, double lease_s, db_job_row *out);
/* Heartbeat: extends the lease if owner still holds it; returns DB_ECONFLICT
 * if it lost the lease; sets *cancel when a cancel was requested. The owner
 * holds the lease while the job is running under its name: a lapsed lease
 * nobody has claimed yet may still be extended (claims are atomic, so the
 * job still runs once). db_job_progress checks the same way; NULL
 * progress_json / checkpoint keep the stored ones. */
int db_job_heartbeat(db_conn *c, int64_t id, const char *owner, double lease_s, int *cancel);
int db_job_progress(db_conn *c, int64_t id, const char *owner, double progress, int64_t iteration, int64_t evaluations,
                    double best_error, const char *progress_json, const void *checkpoint, size_t checkpoint_len);
/* Live figures of a running job between its progress writes (a long
 * phase): progress and evaluations never go back; eta_s < 0 keeps the
 * stored progress_json, else sets its eta_s. Same lease rule. */
int db_job_live(db_conn *c, int64_t id, const char *owner, double progress, int64_t evaluations, double eta_s);
/* Ends a job: state succeeded/failed/cancelled, with result/error; the
 * owner must hold the lease (DB_ECONFLICT). Clears the lease, sets
 * finished_at; succeeded sets progress 1, the others keep the last one.
 * model_id / dataset_id 0 = leave as is. */
int db_job_finish(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                  const char *error, int64_t model_id);
int db_job_finish_ids(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                      const char *error, int64_t model_id, int64_t dataset_id);
/* Gives the lease up at once (graceful shutdown): the job stays running and
 * the next claim, here or in another process, takes it up from its
 * checkpoint. DB_ECONFLICT if owner does not hold it. */
int db_job_release(db_conn *c, int64_t id, const char *owner);
/* The end of a successful identification in one transaction: the model, its
 * points and the job's final state (succeeded, result, model_id), so a
 * result is never stored without its job or the reverse. Returns the model
 * id, or DB_ECONFLICT when owner lost the lease (nothing written). */
int64_t db_job_succeed_with_model(db_conn *c, int64_t id, const char *owner, const db_model_row *m,
                                  const db_point_row *pts, size_t npts, const char *result_json, char *err, size_t n);
/* Queued jobs are cancelled at once; running ones get cancel_requested;
 * finished ones give DB_ECONFLICT. */
int db_job_cancel(db_conn *c, int64_t id);
int db_job_get(db_conn *c, int64_t id, db_job_row *out);
/* state NULL = all; newest first; limit <= 0 = no limit. Rows come
 * without the checkpoint (db_job_get has it). */
int db_job_list(db_conn *c, const char *state, int limit, int offset, int (*cb)(const db_job_row *row, void *ud),
                void *ud);
int db_job_count(db_conn *c, const char *state); /* count by state (NULL = all) */
void db_job_clear(db_job_row *j);

/* ---- campaigns: one parent job, one child job per group of conditions ----
 * The parent runs under DB_CAMPAIGN_OWNER with a lease that never lapses, so
 * no worker claims it; the children are queued jobs any worker claims. The
 * parent ends through db_job_finish / db_job_succeed_with_model with that
 * owner (once: the guarded update lets one finisher through). db_job_cancel
 * of a parent cancels its queued children, asks the running ones to stop and
 * ends the parent cancelled; of a finished parent it still cancels the
 * children left (and returns DB_ECONFLICT). */
#define DB_CAMPAIGN_OWNER "campaign"
#define DB_CAMPAIGN_LEASE 1e15
/* Creates the parent (running) and its nchildren children (queued) in one
 * transaction; idempotency as db_job_create (an existing key returns the
 * parent without creating anything). Returns the parent's id. */
int64_t db_job_create_campaign(db_conn *c, const char *kind, const char *request_json, const char *idempotency_key,
                               const char *body_hash, const char *const *child_requests, int nchildren, int *existing,
                               char *err, size_t n);
/* The children of a parent in creation order (rows without the checkpoint). */
int db_job_children(db_conn *c, int64_t parent_id, int (*cb)(const db_job_row *row, void *ud), void *ud);

/* ---- job change notifications (PostgreSQL LISTEN/NOTIFY) ----
 * On PostgreSQL every change of a job's iteration or state (and of a child's,
 * for its parent) sends NOTIFY frame_jobs with the job's id (a trigger of
 * migration 4), so a replica's event streams learn of progress made on any
 * replica without polling. db_listen opens a connection of its own (not a
 * thread's) and LISTENs; db_listen_wait waits up to timeout_ms and returns
 * how many job ids it put into ids[max] (0 on timeout), reconnecting when
 * the connection was lost (DB_EIO while it cannot). One thread uses one
 * listener. SQLite has none: db_listen returns NULL with DB_ENOTSUP's
 * message (one process: its streams poll the file). */
typedef struct db_listener db_listener;
enum { DB_LISTEN_CHANGES, DB_LISTEN_QUEUED };
/* which: DB_LISTEN_CHANGES (the above) or DB_LISTEN_QUEUED (a job was
 * created queued: idle workers of every replica may claim it at once). */
db_listener *db_listen(db_store *s, int which, char *err, size_t n);
int db_listen_wait(db_listener *l, int timeout_ms, int64_t *ids, int max);
void db_listen_close(db_listener *l);

/* ---- measured hemispheres (imported AAM netCDF spheres, NORAH2 .hem) ----
 * format is "aam-netcdf" or "norah2-hem"; meta_json and levels_json are
 * required JSON text (levels: the ART grid and its band levels, as
 * api/interchange.h documents); condition_json is optional. has_condition
 * says whether mu, mach_hover, ct, lambda (the governing parameters) are
 * known; only then are they stored (NULL columns otherwise). */
typedef struct {
    int64_t id;
    char *name, *format, *condition_json, *meta_json, *levels_json, *created_at;
    int has_condition;
    double mu, mach_hover, ct, lambda;
    double radius_m;
    int nphi, ntheta, nfreq;
} db_hemisphere_row;
int64_t db_hemisphere_put(db_conn *c, const db_hemisphere_row *h, char *err, size_t n);
int db_hemisphere_get(db_conn *c, int64_t id, db_hemisphere_row *out);
/* Newest first; rows come without levels_json (NULL). */
int db_hemisphere_list(db_conn *c, int limit, int offset, int (*cb)(const db_hemisphere_row *row, void *ud), void *ud);
void db_hemisphere_clear(db_hemisphere_row *h);

#endif
