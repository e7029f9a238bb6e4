/*
 * db_jobs.c — the job queue: creation with idempotency keys, leases
 * (claim, heartbeat, progress, finish) and cancellation.
 *
 * Every state change runs in one BEGIN IMMEDIATE transaction, so the
 * read-then-write steps below (find the next job, then take it; read the
 * state, then cancel) are atomic against every other connection and
 * process. A worker "holds" a job while the job is running under its owner
 * name; a claim of an expired lease changes the owner, after which the old
 * owner's heartbeat, progress and finish all give DB_ECONFLICT.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "db/db_int.h"

static const char *const job_states[] = {"queued", "running", "succeeded", "failed", "cancelled"};

/* 1 when s names a state; with finished_only, one of the last three. */
static int state_ok(const char *s, int finished_only)
{
    if (!s) return 0;
    for (size_t i = finished_only ? 2 : 0; i < sizeof job_states / sizeof *job_states; i++)
        if (strcmp(s, job_states[i]) == 0) return 1;
    return 0;
}

static int owner_ok(const char *owner) { return owner && *owner; }

/* ---- rows ---- */

static void *blob_dup(sqlite3_stmt *st, int col, size_t *len, int *oom)
{
    const void *b = sqlite3_column_blob(st, col);
    int n = sqlite3_column_bytes(st, col);
    *len = 0;
    if (!b || n <= 0) return NULL;
    void *d = malloc((size_t)n);
    if (!d) return *oom = 1, NULL;
    memcpy(d, b, (size_t)n);
    *len = (size_t)n;
    return d;
}

/* Columns in DB_JOB_COLS order. A NULL best_error or lease reads as 0. */
static void job_read(sqlite3_stmt *st, db_job_row *j, int copy, int *oom)
{
    j->id = sqlite3_column_int64(st, 0);
    j->kind = db_col(st, 1, copy, oom);
    j->state = db_col(st, 2, copy, oom);
    j->request_json = db_col(st, 3, copy, oom);
    j->progress = sqlite3_column_double(st, 4);
    j->iteration = sqlite3_column_int64(st, 5);
    j->evaluations = sqlite3_column_int64(st, 6);
    j->best_error = sqlite3_column_double(st, 7);
    j->progress_json = db_col(st, 8, copy, oom);
    if (copy) {
        j->checkpoint = blob_dup(st, 9, &j->checkpoint_len, oom);
    } else {
        j->checkpoint = (void *)sqlite3_column_blob(st, 9);
        j->checkpoint_len = (size_t)sqlite3_column_bytes(st, 9);
    }
    j->result_json = db_col(st, 10, copy, oom);
    j->error = db_col(st, 11, copy, oom);
    j->model_id = sqlite3_column_int64(st, 12);
    j->dataset_id = sqlite3_column_int64(st, 13);
    j->idempotency_key = db_col(st, 14, copy, oom);
    j->lease_owner = db_col(st, 15, copy, oom);
    j->lease_expires = sqlite3_column_double(st, 16);
    j->attempts = sqlite3_column_int64(st, 17);
    j->cancel_requested = sqlite3_column_int(st, 18);
    j->created_at = db_col(st, 19, copy, oom);
    j->started_at = db_col(st, 20, copy, oom);
    j->finished_at = db_col(st, 21, copy, oom);
    j->parent_id = sqlite3_column_int64(st, 22);
    j->claimed_by = db_col(st, 23, copy, oom);
}

void db_job_clear(db_job_row *j)
{
    if (!j) return;
    char *s[] = {j->kind,        j->state,       j->request_json,    j->progress_json,
                 j->result_json, j->error,       j->idempotency_key, j->created_at,
                 j->started_at,  j->finished_at, j->lease_owner,     j->claimed_by};
    for (size_t i = 0; i < sizeof s / sizeof *s; i++) free(s[i]);
    free(j->checkpoint);
    memset(j, 0, sizeof *j);
}

static void job_read_row(sqlite3_stmt *st, void *out, int copy, int *oom) { job_read(st, out, copy, oom); }
static void job_clear_row(void *out) { db_job_clear(out); }

int db_job_get(db_conn *c, int64_t id, db_job_row *out)
{
    if (!c || !out) return DB_EINVAL;
    memset(out, 0, sizeof *out);
    DB_PG(c, dbpg_job_get(c, id, out));
    return db_get_row(c, DB_STMT_JOB_GET, id, out, job_read_row, job_clear_row);
}

/* ---- creation ---- */

static int same_hash(const char *a, const char *b) { return (!a && !b) || (a && b && strcmp(a, b) == 0); }

/* The job already holding key: its id if body_hash matches, else DB_ECONFLICT. */
static int64_t job_by_key(db_conn *c, const char *key, const char *body_hash, char *err, size_t n)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_BY_KEY, err, n);
    if (!st) return DB_EIO;
    db_bind_text(st, 1, key);
    int rc = sqlite3_step(st);
    int64_t id;
    if (rc == SQLITE_ROW && same_hash(body_hash, db_col_text(st, 1)))
        id = sqlite3_column_int64(st, 0);
    else if (rc == SQLITE_ROW)
        id = DB_ECONFLICT, db_errf(err, n, "idempotency key reused with a different request");
    else
        id = rc == SQLITE_DONE ? DB_EIO : db_fail(c, rc, err, n);
    db_stmt_done(c, DB_STMT_JOB_BY_KEY, st);
    return id;
}

int db_job_has_key(db_conn *c, const char *key)
{
    if (!c || !key || !*key) return 0;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_BY_KEY, NULL, 0);
    if (!st) return 0;
    db_bind_text(st, 1, key);
    int found = sqlite3_step(st) == SQLITE_ROW;
    db_stmt_done(c, DB_STMT_JOB_BY_KEY, st);
    return found;
}

/* The INSERT does nothing when the key is taken (ON CONFLICT DO NOTHING on
 * the UNIQUE key), which is what settles two creators racing: whichever
 * commits second finds the first's row. */
static int64_t job_insert(db_conn *c, const char *kind, const char *request_json, const char *key,
                          const char *body_hash, int *existing, char *err, size_t n)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_INSERT, err, n);
    if (!st) return DB_EIO;
    db_bind_text(st, 1, kind);
    db_bind_text(st, 2, request_json);
    db_bind_text(st, 3, key);
    db_bind_text(st, 4, body_hash);
    int rc = sqlite3_step(st);
    int64_t id = rc == SQLITE_ROW ? sqlite3_column_int64(st, 0) : rc == SQLITE_DONE ? 0 : db_fail(c, rc, err, n);
    db_stmt_done(c, DB_STMT_JOB_INSERT, st);
    if (id != 0) return id;
    *existing = 1;
    return job_by_key(c, key, body_hash, err, n);
}

int64_t db_job_create(db_conn *c, const char *kind, const char *request_json, const char *idempotency_key,
                      const char *body_hash, int *existing, char *err, size_t n)
{
    int dummy;
    if (!existing) existing = &dummy;
    *existing = 0;
    if (!c || !kind || !*kind) return db_errf(err, n, "job: kind is required"), DB_EINVAL;
    const char *key = idempotency_key && *idempotency_key ? idempotency_key : NULL;
    DB_PG(c, dbpg_job_create(c, kind, request_json, key, body_hash, existing, err, n));
    int64_t id = db_tx_begin(c, err, n);
    if (id < 0) return id;
    id = job_insert(c, kind, request_json, key, body_hash, existing, err, n);
    if (id < 0) *existing = 0;
    return db_tx_end(c, id, err, n);
}

/* ---- leases ---- */

/* Runs a bound UPDATE that needs no result; 0 or DB_E*. */
static int update_done(db_conn *c, int id, sqlite3_stmt *st)
{
    int rc = db_step_done(c, st, NULL, 0);
    db_stmt_done(c, id, st);
    return rc;
}

/* An UPDATE guarded by (state, owner) changed nothing: say why. */
static int lease_lost(db_conn *c, int64_t id)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_STATE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st);
    int status = rc == SQLITE_ROW ? DB_ECONFLICT : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_JOB_STATE, st);
    return status;
}

/* Ends expired jobs that must not be claimed again. */
static int reap_expired(db_conn *c, double now)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_REAP_CANCELLED, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_double(st, 1, now);
    int rc = update_done(c, DB_STMT_JOB_REAP_CANCELLED, st);
    if (rc < 0 || !(st = db_stmt(c, DB_STMT_JOB_REAP_EXHAUSTED, NULL, 0))) return rc < 0 ? rc : DB_EIO;
    sqlite3_bind_double(st, 1, now);
    sqlite3_bind_int(st, 2, DB_JOB_MAX_ATTEMPTS);
    return update_done(c, DB_STMT_JOB_REAP_EXHAUSTED, st);
}

/* The id of the next claimable job, 0 when none. */
static int64_t job_next(db_conn *c, double now)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_NEXT, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_double(st, 1, now);
    int rc = sqlite3_step(st);
    int64_t id = rc == SQLITE_ROW ? sqlite3_column_int64(st, 0) : rc == SQLITE_DONE ? 0 : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_JOB_NEXT, st);
    return id;
}

static int job_take(db_conn *c, int64_t id, const char *owner, double expires)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_TAKE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    sqlite3_bind_double(st, 3, expires);
    return update_done(c, DB_STMT_JOB_TAKE, st);
}

int64_t db_job_claim(db_conn *c, const char *owner, double lease_s, db_job_row *out)
{
    if (out) memset(out, 0, sizeof *out);
    if (!c || !owner_ok(owner) || !isfinite(lease_s) || lease_s <= 0) return DB_EINVAL;
    DB_PG(c, dbpg_job_claim(c, owner, lease_s, out));
    double now = db_now();
    int64_t id = db_tx_begin(c, NULL, 0);
    if (id < 0) return id;
    if ((id = reap_expired(c, now)) == DB_OK) id = job_next(c, now);
    if (id > 0) {
        int rc = job_take(c, id, owner, now + lease_s);
        if (rc == DB_OK && out) rc = db_job_get(c, id, out);
        if (rc < 0) id = rc;
    }
    id = db_tx_end(c, id, NULL, 0);
    if (id <= 0 && out) db_job_clear(out);
    return id;
}

int db_job_heartbeat(db_conn *c, int64_t id, const char *owner, double lease_s, int *cancel)
{
    if (cancel) *cancel = 0;
    if (!c || !owner_ok(owner) || !isfinite(lease_s) || lease_s <= 0) return DB_EINVAL;
    DB_PG(c, dbpg_job_heartbeat(c, id, owner, lease_s, cancel));
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_HEARTBEAT, NULL, 0);
    if (!st) return (int)db_tx_end(c, DB_EIO, NULL, 0);
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    sqlite3_bind_double(st, 3, db_now() + lease_s);
    int step = sqlite3_step(st);
    if (step == SQLITE_ROW && cancel) *cancel = sqlite3_column_int(st, 0) != 0;
    rc = step == SQLITE_ROW ? DB_OK : step == SQLITE_DONE ? 1 : db_fail(c, step, NULL, 0);
    db_stmt_done(c, DB_STMT_JOB_HEARTBEAT, st);
    if (rc == 1) rc = lease_lost(c, id);
    return (int)db_tx_end(c, rc, NULL, 0);
}

/* Steps a bound UPDATE guarded by the lease; DB_ECONFLICT if it matched nothing. */
static int update_leased(db_conn *c, int stmt, sqlite3_stmt *st, int64_t id)
{
    int rc = db_step_done(c, st, NULL, 0);
    int changed = sqlite3_changes(c->db);
    db_stmt_done(c, stmt, st);
    if (rc == DB_OK && changed == 0) rc = lease_lost(c, id);
    return rc;
}

int db_job_progress(db_conn *c, int64_t id, const char *owner, double progress, int64_t iteration, int64_t evaluations,
                    double best_error, const char *progress_json, const void *checkpoint, size_t checkpoint_len)
{
    if (!c || !owner_ok(owner) || (checkpoint_len && !checkpoint) || checkpoint_len > INT32_MAX) return DB_EINVAL;
    DB_PG(c, dbpg_job_progress(c, id, owner, progress, iteration, evaluations, best_error, progress_json, checkpoint,
                               checkpoint_len));
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_PROGRESS, NULL, 0);
    if (!st) return (int)db_tx_end(c, DB_EIO, NULL, 0);
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    sqlite3_bind_double(st, 3, isfinite(progress) ? progress : 0); /* NaN would bind NULL */
    sqlite3_bind_int64(st, 4, iteration);
    sqlite3_bind_int64(st, 5, evaluations);
    sqlite3_bind_double(st, 6, best_error);
    db_bind_text(st, 7, progress_json);
    if (checkpoint)
        sqlite3_bind_blob(st, 8, checkpoint, (int)checkpoint_len, SQLITE_STATIC);
    else
        sqlite3_bind_null(st, 8);
    return (int)db_tx_end(c, update_leased(c, DB_STMT_JOB_PROGRESS, st, id), NULL, 0);
}

int db_job_live(db_conn *c, int64_t id, const char *owner, double progress, int64_t evaluations, double eta_s)
{
    if (!c || !owner_ok(owner) || !isfinite(progress)) return DB_EINVAL;
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_LIVE, NULL, 0);
    if (!st) return (int)db_tx_end(c, DB_EIO, NULL, 0);
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    sqlite3_bind_double(st, 3, progress);
    sqlite3_bind_int64(st, 4, evaluations);
    if (eta_s >= 0 && isfinite(eta_s))
        sqlite3_bind_double(st, 5, eta_s);
    else
        sqlite3_bind_null(st, 5);
    return (int)db_tx_end(c, update_leased(c, DB_STMT_JOB_LIVE, st, id), NULL, 0);
}

int db_job_finish_ids(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                      const char *error, int64_t model_id, int64_t dataset_id)
{
    if (!c || !owner_ok(owner) || !state_ok(state, 1)) return DB_EINVAL;
    DB_PG(c, dbpg_job_finish_ids(c, id, owner, state, result_json, error, model_id, dataset_id));
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_FINISH, NULL, 0);
    if (!st) return (int)db_tx_end(c, DB_EIO, NULL, 0);
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    db_bind_text(st, 3, state);
    db_bind_text(st, 4, result_json);
    db_bind_text(st, 5, error);
    db_bind_id(st, 6, model_id);
    db_bind_id(st, 7, dataset_id);
    return (int)db_tx_end(c, update_leased(c, DB_STMT_JOB_FINISH, st, id), NULL, 0);
}

int db_job_release(db_conn *c, int64_t id, const char *owner)
{
    if (!c || !owner_ok(owner)) return DB_EINVAL;
    DB_PG(c, dbpg_job_release(c, id, owner));
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_RELEASE, NULL, 0);
    if (!st) return (int)db_tx_end(c, DB_EIO, NULL, 0);
    sqlite3_bind_int64(st, 1, id);
    db_bind_text(st, 2, owner);
    return (int)db_tx_end(c, update_leased(c, DB_STMT_JOB_RELEASE, st, id), NULL, 0);
}

int64_t db_job_succeed_with_model(db_conn *c, int64_t id, const char *owner, const db_model_row *m,
                                  const db_point_row *pts, size_t npts, const char *result_json, char *err, size_t n)
{
    if (!c || !owner_ok(owner) || !m || (npts && !pts)) return DB_EINVAL;
    DB_PG(c, dbpg_job_succeed_with_model(c, id, owner, m, pts, npts, result_json, err, n));
    int64_t mid = db_tx_begin(c, err, n);
    if (mid < 0) return mid;
    mid = db_model_insert(c, m, err, n);
    for (size_t i = 0; i < npts && mid > 0; i++) {
        int64_t rc = db_point_insert(c, mid, &pts[i], err, n);
        if (rc < 0) mid = rc;
    }
    if (mid > 0) {
        sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_FINISH, err, n);
        if (!st) return db_tx_end(c, DB_EIO, err, n);
        sqlite3_bind_int64(st, 1, id);
        db_bind_text(st, 2, owner);
        db_bind_text(st, 3, "succeeded");
        db_bind_text(st, 4, result_json);
        db_bind_text(st, 5, NULL);
        db_bind_id(st, 6, mid);
        db_bind_id(st, 7, m->dataset_id);
        int rc = update_leased(c, DB_STMT_JOB_FINISH, st, id);
        if (rc < 0) mid = rc;
    }
    return db_tx_end(c, mid, err, n);
}

int db_job_finish(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                  const char *error, int64_t model_id)
{
    return db_job_finish_ids(c, id, owner, state, result_json, error, model_id, 0);
}

/* ---- cancellation and listing ---- */

static int job_cancel_in_tx(db_conn *c, int64_t id)
{
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_STATE, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    int rc = sqlite3_step(st), which = -1;
    const char *state = rc == SQLITE_ROW ? db_col_text(st, 0) : NULL;
    if (state && strcmp(state, "queued") == 0)
        which = DB_STMT_JOB_CANCEL_QUEUED;
    else if (state && strcmp(state, "running") == 0)
        which = DB_STMT_JOB_CANCEL_RUNNING;
    int status = rc == SQLITE_ROW ? DB_ECONFLICT : rc == SQLITE_DONE ? DB_ENOTFOUND : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_JOB_STATE, st);
    if (which < 0) return status;
    if (!(st = db_stmt(c, which, NULL, 0))) return DB_EIO;
    sqlite3_bind_int64(st, 1, id);
    return update_done(c, which, st);
}

/* A campaign's children (queued: cancelled; running: asked to stop) and the
 * parent itself (running under DB_CAMPAIGN_OWNER: cancelled); no-ops for
 * a job without children. */
static int cancel_children_in_tx(db_conn *c, int64_t id)
{
    static const int which[] = {DB_STMT_JOB_CANCEL_CHILDREN_QUEUED, DB_STMT_JOB_CANCEL_CHILDREN_RUNNING,
                                DB_STMT_JOB_CANCEL_PARENT};
    for (size_t i = 0; i < sizeof which / sizeof *which; i++) {
        sqlite3_stmt *st = db_stmt(c, which[i], NULL, 0);
        if (!st) return DB_EIO;
        sqlite3_bind_int64(st, 1, id);
        if (which[i] == DB_STMT_JOB_CANCEL_PARENT) db_bind_text(st, 2, DB_CAMPAIGN_OWNER);
        int rc = update_done(c, which[i], st);
        if (rc < 0) return rc;
    }
    return DB_OK;
}

int db_job_cancel(db_conn *c, int64_t id)
{
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_job_cancel(c, id));
    int rc = db_tx_begin(c, NULL, 0);
    if (rc < 0) return rc;
    rc = job_cancel_in_tx(c, id);
    if (rc != DB_OK && rc != DB_ECONFLICT) return (int)db_tx_end(c, rc, NULL, 0);
    /* committed also for a finished job (DB_ECONFLICT): a failed campaign's children left */
    int rc2 = (int)db_tx_end(c, cancel_children_in_tx(c, id), NULL, 0);
    return rc2 < 0 ? rc2 : rc;
}

/* ---- campaigns ---- */

int64_t db_job_create_campaign(db_conn *c, const char *kind, const char *request_json, const char *idempotency_key,
                               const char *body_hash, const char *const *child_requests, int nchildren, int *existing,
                               char *err, size_t n)
{
    int dummy;
    if (!existing) existing = &dummy;
    *existing = 0;
    if (!c || !kind || !*kind || nchildren < 1 || !child_requests)
        return db_errf(err, n, "campaign: kind and children are required"), DB_EINVAL;
    const char *key = idempotency_key && *idempotency_key ? idempotency_key : NULL;
    DB_PG(c,
          dbpg_job_create_campaign(c, kind, request_json, key, body_hash, child_requests, nchildren, existing, err, n));
    int64_t id = db_tx_begin(c, err, n);
    if (id < 0) return id;
    id = job_insert(c, kind, request_json, key, body_hash, existing, err, n);
    if (id > 0 && !*existing) {
        sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_PARENT_START, err, n);
        int rc = st ? DB_OK : DB_EIO;
        if (st) {
            sqlite3_bind_int64(st, 1, id);
            db_bind_text(st, 2, DB_CAMPAIGN_OWNER);
            sqlite3_bind_double(st, 3, DB_CAMPAIGN_LEASE);
            rc = update_done(c, DB_STMT_JOB_PARENT_START, st);
        }
        for (int i = 0; i < nchildren && rc == DB_OK; i++) {
            if (!(st = db_stmt(c, DB_STMT_JOB_INSERT_CHILD, err, n))) {
                rc = DB_EIO;
                break;
            }
            db_bind_text(st, 1, kind);
            db_bind_text(st, 2, child_requests[i]);
            sqlite3_bind_int64(st, 3, id);
            int64_t cid = db_insert_done(c, DB_STMT_JOB_INSERT_CHILD, st, err, n);
            if (cid < 0) rc = (int)cid;
        }
        if (rc < 0) id = rc;
    }
    if (id < 0) *existing = 0;
    return db_tx_end(c, id, err, n);
}

int db_job_children(db_conn *c, int64_t parent_id, int (*cb)(const db_job_row *row, void *ud), void *ud)
{
    if (!c || !cb) return DB_EINVAL;
    DB_PG(c, dbpg_job_children(c, parent_id, cb, ud));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_JOB_CHILDREN, NULL, 0);
    if (!st) return DB_EIO;
    sqlite3_bind_int64(st, 1, parent_id);
    int rc, oom = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_job_row j;
        job_read(st, &j, 0, &oom);
        if (cb(&j, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_JOB_CHILDREN, st);
    return status;
}

int db_job_list(db_conn *c, const char *state, int limit, int offset, int (*cb)(const db_job_row *row, void *ud),
                void *ud)
{
    if (!c || !cb || (state && !state_ok(state, 0))) return DB_EINVAL;
    DB_PG(c, dbpg_job_list(c, state, limit, offset, cb, ud));
    int which = state ? DB_STMT_JOB_LIST_STATE : DB_STMT_JOB_LIST_ALL;
    sqlite3_stmt *st = db_stmt(c, which, NULL, 0);
    if (!st) return DB_EIO;
    db_bind_page(st, 1, limit, offset);
    if (state) db_bind_text(st, 3, state);
    int rc, oom = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        db_job_row j;
        job_read(st, &j, 0, &oom);
        if (cb(&j, ud)) break;
    }
    int status = rc == SQLITE_ROW || rc == SQLITE_DONE ? DB_OK : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, which, st);
    return status;
}

int db_job_count(db_conn *c, const char *state)
{
    if (!c || (state && !state_ok(state, 0))) return DB_EINVAL;
    DB_PG(c, dbpg_job_count(c, state));
    int which = state ? DB_STMT_JOB_COUNT_STATE : DB_STMT_JOB_COUNT_ALL;
    sqlite3_stmt *st = db_stmt(c, which, NULL, 0);
    if (!st) return DB_EIO;
    if (state) db_bind_text(st, 1, state);
    int rc = sqlite3_step(st);
    int count = rc == SQLITE_ROW ? sqlite3_column_int(st, 0) : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, which, st);
    return count;
}
