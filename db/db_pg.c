/*
 * db_pg.c — the PostgreSQL back-end (libpq) behind the functions of db.h.
 *
 * Chosen by db_store_open when the path is a postgresql:// or postgres://
 * URI (db/README.md). Each public function of the db/ files starts with DB_PG(c,
 * dbpg_...): a connection of a PostgreSQL store carries a PGconn and goes
 * here, a SQLite one never does. The semantics are those db.h documents for
 * SQLite; the SQL is PostgreSQL's own dialect and lives in this file.
 *
 * Values travel as text parameters (int64 as decimal, doubles as %.17g, so
 * they round-trip exactly; NaN as SQL NULL, which is what SQLite stores for
 * it), the checkpoint as a binary parameter. Results are whole PGresults, so
 * a list callback may read through the same connection while its caller
 * loops (nothing is being stepped). Transactions are READ COMMITTED; the job
 * claim takes its row with FOR UPDATE SKIP LOCKED, so concurrent claimers in
 * any number of processes never block on or share a job; an idempotency key
 * is settled by the UNIQUE index (INSERT ... ON CONFLICT DO NOTHING waits for
 * the racing insert to commit, then the key's row is visible).
 *
 * db_backup runs pg_dump (custom format, restore with pg_restore) on the
 * store's URI; PG_DUMP in the environment names another pg_dump. Not
 * implemented for PostgreSQL: db_conn_pragma (SQLite pragmas; DB_ENOTSUP).
 */
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <math.h>
#include <poll.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "db/db_int.h"

/* The text of a timestamp, the same as SQLite's strftime('%Y-%m-%dT%H:%M:%fZ'). */
#define PG_NOW          "to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')"
/* Serialises migrations of processes opening the same new database. */
#define PG_MIGRATE_LOCK "SELECT pg_advisory_xact_lock(7236016431)"

/* ---- parameters ---- */

#define PG_MAX_ARGS 16
typedef struct {
    const char *v[PG_MAX_ARGS];
    int len[PG_MAX_ARGS], fmt[PG_MAX_ARGS], n;
    char buf[PG_MAX_ARGS][32];
} pgargs;

static void a_text(pgargs *a, const char *s)
{
    a->v[a->n] = s;
    a->len[a->n] = 0;
    a->fmt[a->n++] = 0;
}

static void a_i64(pgargs *a, int64_t x)
{
    snprintf(a->buf[a->n], sizeof a->buf[a->n], "%lld", (long long)x);
    a_text(a, a->buf[a->n]);
}

static void a_id(pgargs *a, int64_t x)
{
    if (x > 0)
        a_i64(a, x);
    else
        a_text(a, NULL);
}

static void a_dbl(pgargs *a, double x)
{
    if (isnan(x)) return a_text(a, NULL);
    if (isinf(x)) return a_text(a, x > 0 ? "Infinity" : "-Infinity");
    snprintf(a->buf[a->n], sizeof a->buf[a->n], "%.17g", x);
    a_text(a, a->buf[a->n]);
}

static void a_blob(pgargs *a, const void *b, size_t len)
{
    a->v[a->n] = b;
    a->len[a->n] = (int)len;
    a->fmt[a->n++] = 1;
}

/* LIMIT NULL is LIMIT ALL. */
static void a_page(pgargs *a, int limit, int offset)
{
    if (limit > 0)
        a_i64(a, limit);
    else
        a_text(a, NULL);
    a_i64(a, offset > 0 ? offset : 0);
}

/* ---- errors and execution ---- */

static int pg_code(const PGresult *r)
{
    const char *s = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : NULL;
    if (!s) return DB_EIO;
    if (strcmp(s, "23503") == 0) return DB_ENOTFOUND;                           /* a referenced row is missing */
    if (strcmp(s, "23505") == 0) return DB_ECONFLICT;                           /* unique */
    if (strncmp(s, "23", 2) == 0 || strncmp(s, "22", 2) == 0) return DB_EINVAL; /* check, not null, bad json */
    if (strcmp(s, "40001") == 0 || strcmp(s, "40P01") == 0 || strcmp(s, "55P03") == 0 || strcmp(s, "57014") == 0)
        return DB_EBUSY;
    return DB_EIO;
}

/* The server's message; a CHECK violation starts as SQLite's does, so the
 * messages of the two back-ends name the same cause. */
static void pg_err(db_conn *c, const PGresult *r, int code, char *err, size_t n)
{
    char msg[512];
    const char *state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : NULL;
    snprintf(msg, sizeof msg, "%s%s", state && strcmp(state, "23514") == 0 ? "CHECK constraint failed: " : "",
             PQerrorMessage(c->pg));
    size_t l = strlen(msg);
    while (l && isspace((unsigned char)msg[l - 1])) msg[--l] = '\0';
    db_errf(err, n, "%s (%s)", msg, db_strerror(code));
}

/* Runs sql with a's parameters; the result (rows or none) or NULL with *status. */
static PGresult *pg_run(db_conn *c, const char *sql, const pgargs *a, int *status, char *err, size_t n)
{
    if (PQstatus(c->pg) == CONNECTION_BAD) PQreset(c->pg); /* the server restarted or the link broke */
    PGresult *r =
        PQexecParams(c->pg, sql, a ? a->n : 0, NULL, a ? a->v : NULL, a ? a->len : NULL, a ? a->fmt : NULL, 0);
    ExecStatusType st = PQresultStatus(r);
    if (r && (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK)) {
        *status = DB_OK;
        return r;
    }
    *status = pg_code(r);
    pg_err(c, r, *status, err, n);
    PQclear(r);
    return NULL;
}

/* A statement whose rows are not wanted: 0 or DB_E*; *changed = rows affected. */
static int pg_do(db_conn *c, const char *sql, const pgargs *a, int *changed, char *err, size_t n)
{
    int status;
    PGresult *r = pg_run(c, sql, a, &status, err, n);
    if (changed) *changed = r ? atoi(PQcmdTuples(r)) : 0;
    PQclear(r);
    return status;
}

/* The first column of the first row as int64 (> 0 ids, counts); DB_ENOTFOUND without a row. */
static int64_t pg_one(db_conn *c, const char *sql, const pgargs *a, char *err, size_t n)
{
    int status;
    PGresult *r = pg_run(c, sql, a, &status, err, n);
    if (!r) return status;
    int64_t v = PQntuples(r) > 0 ? strtoll(PQgetvalue(r, 0, 0), NULL, 10) : DB_ENOTFOUND;
    PQclear(r);
    return v;
}

static int pg_begin(db_conn *c, char *err, size_t n) { return pg_do(c, "BEGIN", NULL, NULL, err, n); }

static int64_t pg_end(db_conn *c, int64_t status, char *err, size_t n)
{
    if (status >= 0) {
        int rc = pg_do(c, "COMMIT", NULL, NULL, err, n);
        if (rc == DB_OK) return status;
        status = rc;
    }
    if (PQtransactionStatus(c->pg) != PQTRANS_IDLE) pg_do(c, "ROLLBACK", NULL, NULL, NULL, 0);
    return status;
}

/* ---- reading ---- */

static int64_t g_i64(const PGresult *r, int row, int col)
{
    return PQgetisnull(r, row, col) ? 0 : strtoll(PQgetvalue(r, row, col), NULL, 10);
}

static double g_dbl(const PGresult *r, int row, int col)
{
    return PQgetisnull(r, row, col) ? 0 : strtod(PQgetvalue(r, row, col), NULL);
}

static char *g_str(const PGresult *r, int row, int col, int copy, int *oom)
{
    if (PQgetisnull(r, row, col)) return NULL;
    char *s = PQgetvalue(r, row, col);
    if (!copy) return s;
    char *d = strdup(s);
    if (!d) *oom = 1;
    return d;
}

/* The *_clear of db.h, here again: db_pg.c is called by the table files and
 * must not call back into them (the file layering has no cycles). */
static void free_all(char **s, size_t n)
{
    for (size_t i = 0; i < n; i++) free(s[i]);
}

static void model_clear(db_model_row *m)
{
    char *s[] = {m->name, m->mode, m->effects_json, m->report_json, m->created_at};
    free_all(s, sizeof s / sizeof *s);
    memset(m, 0, sizeof *m);
}

static void hemi_clear(db_hemisphere_row *h)
{
    char *s[] = {h->name, h->format, h->condition_json, h->meta_json, h->levels_json, h->created_at};
    free_all(s, sizeof s / sizeof *s);
    memset(h, 0, sizeof *h);
}

static void job_clear(db_job_row *j)
{
    char *s[] = {j->kind,        j->state,       j->request_json,    j->progress_json,
                 j->result_json, j->error,       j->idempotency_key, j->created_at,
                 j->started_at,  j->finished_at, j->lease_owner,     j->claimed_by};
    free_all(s, sizeof s / sizeof *s);
    free(j->checkpoint);
    memset(j, 0, sizeof *j);
}

/* ---- connections and migrations ---- */

static void pg_quiet(void *arg, const char *message) { (void)arg, (void)message; }

int dbpg_conn_open(db_conn *c, const char *uri, char *err, size_t n)
{
    c->pg = PQconnectdb(uri);
    if (!c->pg) return db_errf(err, n, "postgresql: out of memory"), DB_EIO;
    if (PQstatus(c->pg) != CONNECTION_OK) {
        pg_err(c, NULL, DB_EIO, err, n);
        return DB_EIO;
    }
    PQsetNoticeProcessor(c->pg, pg_quiet, NULL); /* NOTICEs of IF NOT EXISTS are not errors */
    /* A lock held past the busy timeout gives DB_EBUSY, as with SQLite. */
    char sql[96];
    snprintf(sql, sizeof sql, "SET lock_timeout = %d; SET TIME ZONE 'UTC'", DB_BUSY_TIMEOUT_MS);
    PGresult *r = PQexec(c->pg, sql);
    int ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
    if (!ok) pg_err(c, NULL, DB_EIO, err, n);
    return ok ? DB_OK : DB_EIO;
}

void dbpg_conn_close(db_conn *c) { PQfinish(c->pg); }

static const char *const pg_migrations[] = {
    /* 1: rotors, datasets, models and their points, jobs (SQLite's 1). The
     * (mu, M_H, C_T, lambda) index is a GiST index over the 5-d cube (model,
     * mu, M_H, C_T, lambda) (the cube extension ships with PostgreSQL and
     * is trusted: a database owner may create it): a box query of one model
     * is a containment test on it. */
    "CREATE EXTENSION IF NOT EXISTS cube;"
    /* SQLite's json_valid(): a CHECK (not a cast error) refuses bad JSON. */
    "CREATE FUNCTION frame_json_valid(t text) RETURNS boolean LANGUAGE plpgsql IMMUTABLE AS $$"
    " BEGIN PERFORM t::json; RETURN true; EXCEPTION WHEN others THEN RETURN false; END $$;"
    "CREATE TABLE rotors ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  name text NOT NULL,"
    "  rotor_json text NOT NULL CHECK (frame_json_valid(rotor_json)),"
    "  created_at text NOT NULL DEFAULT " PG_NOW ");"
    "CREATE TABLE datasets ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  name text NOT NULL,"
    "  source text,"
    "  rotor_id bigint NOT NULL REFERENCES rotors(id),"
    "  dataset_json text NOT NULL CHECK (frame_json_valid(dataset_json)),"
    "  nconditions integer NOT NULL DEFAULT 0 CHECK (nconditions >= 0),"
    "  nobservers integer NOT NULL DEFAULT 0 CHECK (nobservers >= 0),"
    "  created_at text NOT NULL DEFAULT " PG_NOW ");"
    "CREATE INDEX datasets_rotor ON datasets(rotor_id);"
    "CREATE TABLE models ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  name text NOT NULL,"
    "  rotor_id bigint NOT NULL REFERENCES rotors(id),"
    "  dataset_id bigint REFERENCES datasets(id),"
    "  parent_id bigint REFERENCES models(id),"
    "  mode text NOT NULL,"
    "  effects_json text CHECK (effects_json IS NULL OR frame_json_valid(effects_json)),"
    "  report_json text CHECK (report_json IS NULL OR frame_json_valid(report_json)),"
    "  created_at text NOT NULL DEFAULT " PG_NOW ");"
    "CREATE INDEX models_rotor ON models(rotor_id);"
    "CREATE INDEX models_dataset ON models(dataset_id);"
    "CREATE INDEX models_parent ON models(parent_id);"
    "CREATE TABLE model_points ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  model_id bigint NOT NULL REFERENCES models(id) ON DELETE CASCADE,"
    "  label text,"
    "  mu float8 NOT NULL, mach_hover float8 NOT NULL, ct float8 NOT NULL, lambda float8 NOT NULL,"
    "  params_json text CHECK (params_json IS NULL OR frame_json_valid(params_json)),"
    "  fit_json text CHECK (fit_json IS NULL OR frame_json_valid(fit_json)));"
    "CREATE INDEX model_points_model ON model_points(model_id, id);"
    "CREATE INDEX model_points_cube ON model_points USING gist"
    "  (cube(ARRAY[model_id::float8, mu, mach_hover, ct, lambda]));"
    "CREATE TABLE jobs ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  kind text NOT NULL,"
    "  state text NOT NULL DEFAULT 'queued'"
    "    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),"
    "  request_json text CHECK (request_json IS NULL OR frame_json_valid(request_json)),"
    "  progress float8 NOT NULL DEFAULT 0,"
    "  iteration bigint NOT NULL DEFAULT 0,"
    "  evaluations bigint NOT NULL DEFAULT 0,"
    "  best_error float8,"
    "  progress_json text,"
    "  checkpoint bytea,"
    "  result_json text,"
    "  error text,"
    "  model_id bigint REFERENCES models(id),"
    "  dataset_id bigint REFERENCES datasets(id),"
    "  idempotency_key text UNIQUE,"
    "  body_hash text,"
    "  lease_owner text,"
    "  lease_expires float8,"
    "  attempts integer NOT NULL DEFAULT 0,"
    "  cancel_requested integer NOT NULL DEFAULT 0,"
    "  created_at text NOT NULL DEFAULT " PG_NOW ","
    "  started_at text,"
    "  finished_at text,"
    "  updated_at text NOT NULL DEFAULT " PG_NOW ");"
    "CREATE INDEX jobs_state ON jobs(state, id);",
    /* 2: measured hemispheres (SQLite's 2). */
    "CREATE TABLE hemispheres ("
    "  id bigint GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY,"
    "  name text NOT NULL,"
    "  format text NOT NULL CHECK (format IN ('aam-netcdf', 'norah2-hem')),"
    "  mu float8, mach_hover float8, ct float8, lambda float8,"
    "  radius_m float8 NOT NULL CHECK (radius_m > 0),"
    "  nphi integer NOT NULL CHECK (nphi > 0),"
    "  ntheta integer NOT NULL CHECK (ntheta > 0),"
    "  nfreq integer NOT NULL CHECK (nfreq > 0),"
    "  condition_json text CHECK (condition_json IS NULL OR frame_json_valid(condition_json)),"
    "  meta_json text NOT NULL CHECK (frame_json_valid(meta_json)),"
    "  levels_json text NOT NULL CHECK (frame_json_valid(levels_json)),"
    "  created_at text NOT NULL DEFAULT " PG_NOW ","
    "  CHECK ((mu IS NULL) = (mach_hover IS NULL) AND (mu IS NULL) = (ct IS NULL)"
    "         AND (mu IS NULL) = (lambda IS NULL)));"
    "CREATE INDEX hemispheres_condition ON hemispheres(mu, mach_hover, ct, lambda);",
    /* 3: models.version and the stored fits (SQLite's 3): one trigger
     * raises the version of the model(s) a point change touches and drops
     * their fits, in the same transaction. */
    "ALTER TABLE models ADD COLUMN version bigint NOT NULL DEFAULT 1;"
    "CREATE TABLE model_fits ("
    "  model_id bigint NOT NULL REFERENCES models(id) ON DELETE CASCADE,"
    "  estimator text NOT NULL,"
    "  extrapolation text NOT NULL,"
    "  version bigint NOT NULL,"
    "  fit_json text NOT NULL CHECK (frame_json_valid(fit_json)),"
    "  created_at text NOT NULL DEFAULT " PG_NOW ","
    "  PRIMARY KEY (model_id, estimator, extrapolation));"
    "CREATE FUNCTION model_points_version() RETURNS trigger LANGUAGE plpgsql AS $$"
    " BEGIN"
    "  IF TG_OP <> 'INSERT' THEN"
    "    UPDATE models SET version = version + 1 WHERE id = OLD.model_id;"
    "    DELETE FROM model_fits WHERE model_id = OLD.model_id;"
    "  END IF;"
    "  IF TG_OP = 'INSERT' OR (TG_OP = 'UPDATE' AND NEW.model_id <> OLD.model_id) THEN"
    "    UPDATE models SET version = version + 1 WHERE id = NEW.model_id;"
    "    DELETE FROM model_fits WHERE model_id = NEW.model_id;"
    "  END IF;"
    "  RETURN NULL;"
    " END $$;"
    "CREATE TRIGGER model_points_version AFTER INSERT OR UPDATE OR DELETE ON model_points"
    "  FOR EACH ROW EXECUTE FUNCTION model_points_version();",
    /* 4: campaigns (SQLite's 4): the parent of a child job, the last claimant. */
    "ALTER TABLE jobs ADD COLUMN parent_id bigint REFERENCES jobs(id);"
    "ALTER TABLE jobs ADD COLUMN claimed_by text;"
    "CREATE INDEX jobs_parent ON jobs(parent_id, id);"
    /* progress fan-out to every replica's event streams (db_listen) */
    "CREATE FUNCTION frame_jobs_notify() RETURNS trigger LANGUAGE plpgsql AS $$"
    "BEGIN"
    "  PERFORM pg_notify('frame_jobs', NEW.id::text);"
    "  IF NEW.parent_id IS NOT NULL THEN PERFORM pg_notify('frame_jobs', NEW.parent_id::text); END IF;"
    "  RETURN NULL;"
    "END $$;"
    "CREATE TRIGGER jobs_notify AFTER UPDATE ON jobs FOR EACH ROW"
    "  WHEN (OLD.iteration IS DISTINCT FROM NEW.iteration OR OLD.state IS DISTINCT FROM NEW.state)"
    "  EXECUTE FUNCTION frame_jobs_notify();"
    /* a queued job (a submit, a campaign's children, a released lease): wake every replica's idle workers */
    "CREATE FUNCTION frame_jobs_queued() RETURNS trigger LANGUAGE plpgsql AS $$"
    "BEGIN PERFORM pg_notify('frame_jobs_queued', NEW.id::text); RETURN NULL; END $$;"
    "CREATE TRIGGER jobs_queued AFTER INSERT OR UPDATE OF lease_expires ON jobs FOR EACH ROW"
    "  WHEN (NEW.state = 'queued' OR (NEW.state = 'running' AND NEW.lease_expires = 0))"
    "  EXECUTE FUNCTION frame_jobs_queued();",
    /* 5: the known inputs of a point's condition (issue 15, effects_input): a JSON object
     * {"effect.input": value} of the inputs the condition gave, NULL for none. */
    "ALTER TABLE model_points ADD COLUMN inputs_json text"
    "  CHECK (inputs_json IS NULL OR frame_json_valid(inputs_json));",
};

_Static_assert(sizeof pg_migrations / sizeof *pg_migrations == DB_SCHEMA_VERSION,
               "one PostgreSQL migration per schema version");

int dbpg_schema_version(db_conn *c)
{
    int64_t exists = pg_one(c,
                            "SELECT count(*) FROM pg_tables WHERE schemaname = current_schema() "
                            "AND tablename = 'frame_schema'",
                            NULL, NULL, 0);
    if (exists <= 0) return exists < 0 ? (int)exists : 0;
    int64_t v = pg_one(c, "SELECT version FROM frame_schema", NULL, NULL, 0);
    return v == DB_ENOTFOUND ? 0 : (int)v;
}

/* The version table, created under the migration lock. */
static int pg_bootstrap(db_conn *c, char *err, size_t n)
{
    int rc = pg_begin(c, err, n);
    if (rc < 0) return rc;
    rc = pg_do(c, PG_MIGRATE_LOCK, NULL, NULL, err, n);
    if (rc == DB_OK)
        rc = pg_do(c, "CREATE TABLE IF NOT EXISTS frame_schema (version integer NOT NULL)", NULL, NULL, err, n);
    if (rc == DB_OK)
        rc = pg_do(c, "INSERT INTO frame_schema SELECT 0 WHERE NOT EXISTS (SELECT 1 FROM frame_schema)", NULL, NULL,
                   err, n);
    return (int)pg_end(c, rc, err, n);
}

static int pg_apply(db_conn *c, int version, int *applied, char *err, size_t n)
{
    int rc = pg_begin(c, err, n);
    if (rc < 0) return rc;
    rc = pg_do(c, PG_MIGRATE_LOCK, NULL, NULL, err, n);
    int now = rc < 0 ? rc : dbpg_schema_version(c); /* another process may have been first */
    if (now < 0) return (int)pg_end(c, now, err, n);
    if (now < version) {
        PGresult *r = PQexec(c->pg, pg_migrations[version - 1]);
        if (PQresultStatus(r) != PGRES_COMMAND_OK) {
            int code = pg_code(r);
            pg_err(c, r, code, err, n);
            PQclear(r);
            return (int)pg_end(c, code, NULL, 0);
        }
        PQclear(r);
        pgargs a = {.n = 0};
        a_i64(&a, version);
        rc = pg_do(c, "UPDATE frame_schema SET version = $1::integer", &a, NULL, err, n);
        if (rc < 0) return (int)pg_end(c, rc, NULL, 0);
        ++*applied;
    }
    return (int)pg_end(c, DB_OK, err, n);
}

int dbpg_migrate(db_conn *c, int *applied, char *err, size_t n)
{
    *applied = 0;
    int rc = pg_bootstrap(c, err, n);
    if (rc < 0) return rc;
    int v = dbpg_schema_version(c);
    if (v < 0) return db_errf(err, n, "cannot read the schema version"), v;
    if (v > DB_SCHEMA_VERSION)
        return db_errf(err, n, "schema version %d is newer than this program's %d", v, DB_SCHEMA_VERSION), DB_EINVAL;
    for (int next = v + 1; next <= DB_SCHEMA_VERSION; next++)
        if ((rc = pg_apply(c, next, applied, err, n)) < 0) return rc;
    return DB_OK;
}

void dbpg_describe(const char *uri, char *where, size_t n)
{
    const char *host = NULL, *dbname = NULL;
    PQconninfoOption *o = PQconninfoParse(uri, NULL);
    for (PQconninfoOption *p = o; p && p->keyword; p++) {
        if (!strcmp(p->keyword, "host") && p->val && *p->val) host = p->val;
        if (!strcmp(p->keyword, "dbname") && p->val && *p->val) dbname = p->val;
    }
    /* a socket folder (or several hosts, one of them a folder) is the server's business */
    int local = !host || strchr(host, '/');
    snprintf(where, n, "%s/%s", local ? "local" : host, dbname ? dbname : "");
    PQconninfoFree(o);
}

/* ---- LISTEN/NOTIFY (db_listen) ---- */

struct db_listener {
    char *uri;
    char listen[64]; /* "LISTEN <channel>" */
    PGconn *pg;
};

static int listener_connect(db_listener *l)
{
    if (l->pg && PQstatus(l->pg) == CONNECTION_OK) return 0;
    PQfinish(l->pg);
    l->pg = PQconnectdb(l->uri);
    if (PQstatus(l->pg) != CONNECTION_OK) return -1;
    PQsetNoticeProcessor(l->pg, pg_quiet, NULL);
    PGresult *r = PQexec(l->pg, l->listen);
    int ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
    return ok ? 0 : -1;
}

db_listener *dbpg_listen(const char *uri, const char *channel, char *err, size_t n)
{
    db_listener *l = calloc(1, sizeof *l);
    if (!l || !(l->uri = strdup(uri))) {
        free(l);
        db_errf(err, n, "out of memory");
        return NULL;
    }
    snprintf(l->listen, sizeof l->listen, "LISTEN %s", channel);
    if (listener_connect(l)) {
        db_errf(err, n, "LISTEN: %s", l->pg ? PQerrorMessage(l->pg) : "no connection");
        dbpg_listen_close(l);
        return NULL;
    }
    return l;
}

int dbpg_listen_wait(db_listener *l, int timeout_ms, int64_t *ids, int max)
{
    if (listener_connect(l)) { /* the server went away: try again at the next wait */
        struct pollfd none = {.fd = -1};
        poll(&none, 0, timeout_ms);
        return DB_EIO;
    }
    int got = 0;
    PGnotify *nt;
    PQconsumeInput(l->pg);
    if (!(nt = PQnotifies(l->pg))) {
        struct pollfd p = {.fd = PQsocket(l->pg), .events = POLLIN};
        if (poll(&p, 1, timeout_ms) <= 0) return 0;
        if (!PQconsumeInput(l->pg)) return DB_EIO;
        nt = PQnotifies(l->pg);
    }
    for (; nt; nt = PQnotifies(l->pg)) {
        int64_t id = strtoll(nt->extra, NULL, 10);
        int dup = 0;
        for (int i = 0; i < got; i++) dup |= ids[i] == id;
        if (id > 0 && !dup && got < max) ids[got++] = id;
        PQfreemem(nt);
    }
    return got;
}

void dbpg_listen_close(db_listener *l)
{
    if (!l) return;
    PQfinish(l->pg);
    free(l->uri);
    free(l);
}

int dbpg_unsupported(const char *what, char *err, size_t n)
{
    db_errf(err, n, "%s is not implemented for the PostgreSQL store", what);
    return DB_ENOTSUP;
}

extern char **environ;

int dbpg_backup(db_conn *c, const char *dest, char *err, size_t n)
{
    /* the file must not exist yet, as with VACUUM INTO: never overwrite a backup */
    int fd = open(dest, O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) return db_errf(err, n, "%s: cannot create (it must not exist yet)", dest), DB_EIO;
    close(fd);
    const char *dump = getenv("PG_DUMP");
    char *const argv[] = {(char *)(dump && *dump ? dump : "pg_dump"),
                          "--format=custom",
                          "--no-password",
                          "--file",
                          (char *)dest,
                          "--dbname",
                          c->store->path,
                          NULL};
    pid_t pid;
    int rc = posix_spawnp(&pid, argv[0], NULL, NULL, argv, environ), status = 0;
    if (rc == 0) {
        while (waitpid(pid, &status, 0) < 0)
            if (errno != EINTR) {
                status = -1;
                break;
            }
    }
    if (rc != 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        unlink(dest);
        if (rc != 0) return db_errf(err, n, "%s: %s", argv[0], strerror(rc)), DB_EIO;
        return db_errf(err, n, "%s failed (exit status %d)", argv[0], WIFEXITED(status) ? WEXITSTATUS(status) : -1),
               DB_EIO;
    }
    return DB_OK;
}

/* ---- rotors and datasets ---- */

static int64_t pg_insert(db_conn *c, const char *sql, const pgargs *a, char *err, size_t n)
{
    int rc = pg_begin(c, err, n);
    if (rc < 0) return rc;
    return pg_end(c, pg_one(c, sql, a, err, n), err, n);
}

int64_t dbpg_rotor_put(db_conn *c, const char *name, const char *rotor_json, char *err, size_t n)
{
    pgargs a = {.n = 0};
    a_text(&a, name);
    a_text(&a, rotor_json);
    return pg_insert(c, "INSERT INTO rotors(name, rotor_json) VALUES ($1, $2) RETURNING id", &a, err, n);
}

int dbpg_rotor_get(db_conn *c, int64_t id, char **name, char **rotor_json)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r = pg_run(c, "SELECT name, rotor_json FROM rotors WHERE id = $1", &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK && name) *name = g_str(r, 0, 0, 1, &oom);
    if (status == DB_OK && rotor_json) *rotor_json = g_str(r, 0, 1, 1, &oom);
    PQclear(r);
    if (oom) {
        if (name) free(*name), *name = NULL;
        if (rotor_json) free(*rotor_json), *rotor_json = NULL;
        status = DB_EIO;
    }
    return status;
}

int64_t dbpg_dataset_put(db_conn *c, const char *name, const char *source, int64_t rotor_id, const char *dataset_json,
                         int nconditions, int nobservers, char *err, size_t n)
{
    pgargs a = {.n = 0};
    a_text(&a, name);
    a_text(&a, source);
    a_i64(&a, rotor_id);
    a_text(&a, dataset_json);
    a_i64(&a, nconditions);
    a_i64(&a, nobservers);
    return pg_insert(c,
                     "INSERT INTO datasets(name, source, rotor_id, dataset_json, nconditions, nobservers) "
                     "VALUES ($1, $2, $3, $4, $5, $6) RETURNING id",
                     &a, err, n);
}

/* One text column of the row with that id; DB_ENOTFOUND without one. */
static int pg_get_text(db_conn *c, const char *sql, int64_t id, char **out)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r = pg_run(c, sql, &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK && out) *out = g_str(r, 0, 0, 1, &oom);
    PQclear(r);
    return oom ? DB_EIO : status;
}

int dbpg_dataset_get(db_conn *c, int64_t id, char **dataset_json)
{
    return pg_get_text(c, "SELECT dataset_json FROM datasets WHERE id = $1", id, dataset_json);
}

int64_t dbpg_dataset_rotor(db_conn *c, int64_t id)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    return pg_one(c, "SELECT rotor_id FROM datasets WHERE id = $1", &a, NULL, 0);
}

int dbpg_dataset_list(db_conn *c, int limit, int offset, int (*cb)(const db_dataset_row *row, void *ud), void *ud)
{
    pgargs a = {.n = 0};
    a_page(&a, limit, offset);
    int status;
    PGresult *r = pg_run(c,
                         "SELECT id, rotor_id, name, source, created_at, nconditions, nobservers "
                         "FROM datasets ORDER BY id DESC LIMIT $1 OFFSET $2",
                         &a, &status, NULL, 0);
    if (!r) return status;
    for (int i = 0, oom = 0; i < PQntuples(r); i++) {
        db_dataset_row d = {
            .id = g_i64(r, i, 0),
            .rotor_id = g_i64(r, i, 1),
            .name = g_str(r, i, 2, 0, &oom),
            .source = g_str(r, i, 3, 0, &oom),
            .created_at = g_str(r, i, 4, 0, &oom),
            .nconditions = (int)g_i64(r, i, 5),
            .nobservers = (int)g_i64(r, i, 6),
        };
        if (cb(&d, ud)) break;
    }
    PQclear(r);
    return DB_OK;
}

/* ---- models ---- */

#define PG_MODEL_COLS "id, name, rotor_id, dataset_id, parent_id, mode, effects_json, report_json, created_at"

static void model_read(const PGresult *r, int i, db_model_row *m, int copy, int *oom)
{
    m->id = g_i64(r, i, 0);
    m->name = g_str(r, i, 1, copy, oom);
    m->rotor_id = g_i64(r, i, 2);
    m->dataset_id = g_i64(r, i, 3);
    m->parent_id = g_i64(r, i, 4);
    m->mode = g_str(r, i, 5, copy, oom);
    m->effects_json = g_str(r, i, 6, copy, oom);
    m->report_json = g_str(r, i, 7, copy, oom);
    m->created_at = g_str(r, i, 8, copy, oom);
}

static int64_t model_insert(db_conn *c, const db_model_row *m, char *err, size_t n)
{
    if (!m || !m->name || !m->mode || m->rotor_id <= 0)
        return db_errf(err, n, "model: name, rotor_id and mode are required"), DB_EINVAL;
    pgargs a = {.n = 0};
    a_text(&a, m->name);
    a_i64(&a, m->rotor_id);
    a_id(&a, m->dataset_id);
    a_id(&a, m->parent_id);
    a_text(&a, m->mode);
    a_text(&a, m->effects_json);
    a_text(&a, m->report_json);
    return pg_one(c,
                  "INSERT INTO models(name, rotor_id, dataset_id, parent_id, mode, effects_json, report_json) "
                  "VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING id",
                  &a, err, n);
}

static int64_t point_insert(db_conn *c, int64_t model_id, const db_point_row *p, char *err, size_t n)
{
    if (!p || model_id <= 0) return db_errf(err, n, "point: model_id is required"), DB_EINVAL;
    if (!isfinite(p->mu) || !isfinite(p->mach_hover) || !isfinite(p->ct) || !isfinite(p->lambda))
        return db_errf(err, n, "point: mu, mach_hover, ct and lambda must be finite"), DB_EINVAL;
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    a_text(&a, p->label);
    a_dbl(&a, p->mu);
    a_dbl(&a, p->mach_hover);
    a_dbl(&a, p->ct);
    a_dbl(&a, p->lambda);
    a_text(&a, p->params_json);
    a_text(&a, p->fit_json);
    a_text(&a, p->inputs_json);
    return pg_one(c,
                  "INSERT INTO model_points(model_id, label, mu, mach_hover, ct, lambda, params_json, fit_json, "
                  "inputs_json) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) RETURNING id",
                  &a, err, n);
}

/* A model and its points inside the caller's transaction. */
static int64_t model_with_points(db_conn *c, const db_model_row *m, const db_point_row *pts, size_t npts, char *err,
                                 size_t n)
{
    int64_t id = model_insert(c, m, err, n);
    for (size_t i = 0; i < npts && id > 0; i++) {
        int64_t rc = point_insert(c, id, &pts[i], err, n);
        if (rc < 0) id = rc;
    }
    return id;
}

int64_t dbpg_model_put_points(db_conn *c, const db_model_row *m, const db_point_row *pts, size_t npts, char *err,
                              size_t n)
{
    int64_t id = pg_begin(c, err, n);
    if (id < 0) return id;
    return pg_end(c, model_with_points(c, m, pts, npts, err, n), err, n);
}

/* Runs a model query; cb per row (borrowed); *rows counts them. */
static int model_each(db_conn *c, const char *sql, const pgargs *a, int *rows,
                      int (*cb)(const db_model_row *row, void *ud), void *ud)
{
    int status, oom = 0;
    PGresult *r = pg_run(c, sql, a, &status, NULL, 0);
    if (!r) return status;
    *rows = PQntuples(r);
    for (int i = 0; i < *rows; i++) {
        db_model_row m;
        model_read(r, i, &m, 0, &oom);
        if (cb(&m, ud)) break;
    }
    PQclear(r);
    return DB_OK;
}

int dbpg_model_get(db_conn *c, int64_t id, db_model_row *out)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r = pg_run(c, "SELECT " PG_MODEL_COLS " FROM models WHERE id = $1", &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK) model_read(r, 0, out, 1, &oom);
    PQclear(r);
    if (oom) model_clear(out), status = DB_EIO;
    return status;
}

int dbpg_model_list(db_conn *c, int limit, int offset, int (*cb)(const db_model_row *row, void *ud), void *ud)
{
    pgargs a = {.n = 0};
    a_page(&a, limit, offset);
    int rows = 0;
    return model_each(c, "SELECT " PG_MODEL_COLS " FROM models ORDER BY id DESC LIMIT $1 OFFSET $2", &a, &rows, cb, ud);
}

int dbpg_model_lineage(db_conn *c, int64_t id, int (*cb)(const db_model_row *row, void *ud), void *ud)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int rows = 0;
    int rc = model_each(c,
                        "WITH RECURSIVE lin(id, depth) AS (SELECT $1::bigint, 0 UNION ALL "
                        "SELECT m.parent_id, lin.depth + 1 FROM models m JOIN lin ON m.id = lin.id "
                        "WHERE m.parent_id IS NOT NULL AND lin.depth < 100000) "
                        "SELECT m.id, m.name, m.rotor_id, m.dataset_id, m.parent_id, m.mode, m.effects_json, "
                        "m.report_json, m.created_at FROM lin JOIN models m ON m.id = lin.id ORDER BY lin.depth",
                        &a, &rows, cb, ud);
    return rc == DB_OK && rows == 0 ? DB_ENOTFOUND : rc;
}

int dbpg_model_version(db_conn *c, int64_t id, int64_t *version, char **created_at)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r = pg_run(c, "SELECT version, created_at FROM models WHERE id = $1", &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK && version) *version = g_i64(r, 0, 0);
    if (status == DB_OK && created_at) *created_at = g_str(r, 0, 1, 1, &oom);
    PQclear(r);
    return oom ? DB_EIO : status;
}

int dbpg_fit_get(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
                 char **fit_json)
{
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    a_text(&a, estimator);
    a_text(&a, extrapolation);
    a_i64(&a, version);
    int status, oom = 0;
    PGresult *r = pg_run(c,
                         "SELECT fit_json FROM model_fits WHERE model_id = $1 AND estimator = $2 "
                         "AND extrapolation = $3 AND version = $4",
                         &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK && fit_json) *fit_json = g_str(r, 0, 0, 1, &oom);
    PQclear(r);
    return oom ? DB_EIO : status;
}

int dbpg_fit_put(db_conn *c, int64_t model_id, int64_t version, const char *estimator, const char *extrapolation,
                 const char *fit_json, char *err, size_t n)
{
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    a_text(&a, estimator);
    a_text(&a, extrapolation);
    a_i64(&a, version);
    a_text(&a, fit_json);
    int rc = pg_begin(c, err, n), changed = 0;
    if (rc < 0) return rc;
    /* Only for the version the model still has: an older fit is never stored. */
    rc = pg_do(c,
               "INSERT INTO model_fits(model_id, estimator, extrapolation, version, fit_json) "
               "SELECT $1::bigint, $2::text, $3::text, $4::bigint, $5::text WHERE EXISTS "
               "(SELECT 1 FROM models WHERE id = $1::bigint AND version = $4::bigint) "
               "ON CONFLICT (model_id, estimator, extrapolation) DO UPDATE SET version = excluded.version, "
               "fit_json = excluded.fit_json, created_at = excluded.created_at",
               &a, &changed, err, n);
    if (rc == DB_OK && changed == 0) {
        db_errf(err, n, "model %lld is not at version %lld", (long long)model_id, (long long)version);
        rc = DB_ECONFLICT;
    }
    return (int)pg_end(c, rc, err, n);
}

int dbpg_fit_delete(db_conn *c, int64_t model_id)
{
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    return pg_do(c, "DELETE FROM model_fits WHERE model_id = $1", &a, NULL, NULL, 0);
}

/* ---- points ---- */

#define PG_POINT_COLS "id, model_id, label, mu, mach_hover, ct, lambda, params_json, fit_json, inputs_json"

static void point_read(const PGresult *r, int i, db_point_row *p, int copy, int *oom)
{
    p->id = g_i64(r, i, 0);
    p->model_id = g_i64(r, i, 1);
    p->label = g_str(r, i, 2, copy, oom);
    p->mu = g_dbl(r, i, 3);
    p->mach_hover = g_dbl(r, i, 4);
    p->ct = g_dbl(r, i, 5);
    p->lambda = g_dbl(r, i, 6);
    p->params_json = g_str(r, i, 7, copy, oom);
    p->fit_json = g_str(r, i, 8, copy, oom);
    p->inputs_json = g_str(r, i, 9, copy, oom);
    p->distance = 0;
}

int64_t dbpg_point_put(db_conn *c, const db_point_row *p, char *err, size_t n)
{
    int64_t id = pg_begin(c, err, n);
    if (id < 0) return id;
    return pg_end(c, point_insert(c, p->model_id, p, err, n), err, n);
}

static int model_exists(db_conn *c, int64_t model_id)
{
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    int64_t v = pg_one(c, "SELECT 1 FROM models WHERE id = $1", &a, NULL, 0);
    return v < 0 ? (int)v : DB_OK;
}

static int point_each(db_conn *c, const char *sql, const pgargs *a, int (*cb)(const db_point_row *row, void *ud),
                      void *ud)
{
    int status, oom = 0;
    PGresult *r = pg_run(c, sql, a, &status, NULL, 0);
    if (!r) return status;
    for (int i = 0; i < PQntuples(r); i++) {
        db_point_row p;
        point_read(r, i, &p, 0, &oom);
        if (cb(&p, ud)) break;
    }
    PQclear(r);
    return DB_OK;
}

int dbpg_point_list(db_conn *c, int64_t model_id, int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    return point_each(c, "SELECT " PG_POINT_COLS " FROM model_points WHERE model_id = $1 ORDER BY id", &a, cb, ud);
}

int dbpg_point_range(db_conn *c, int64_t model_id, const double lo[4], const double hi[4],
                     int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    for (int i = 0; i < 4; i++) {
        a_dbl(&a, lo[i]);
        a_dbl(&a, hi[i]);
    }
    /* The cube containment uses the GiST index; float8 cubes are exact, the
     * BETWEENs only restate it on the columns. */
    return point_each(c,
                      "SELECT " PG_POINT_COLS " FROM model_points WHERE "
                      "cube(ARRAY[model_id::float8, mu, mach_hover, ct, lambda]) <@ "
                      "cube(ARRAY[$1::float8, $2::float8, $4::float8, $6::float8, $8::float8], "
                      "ARRAY[$1::float8, $3::float8, $5::float8, $7::float8, $9::float8]) "
                      "AND model_id = $1::bigint AND mu BETWEEN $2::float8 AND $3::float8 "
                      "AND mach_hover BETWEEN $4::float8 AND $5::float8 AND ct BETWEEN $6::float8 AND $7::float8 "
                      "AND lambda BETWEEN $8::float8 AND $9::float8 ORDER BY id",
                      &a, cb, ud);
}

typedef struct {
    int row;
    int64_t id;
    double d2;
} pg_cand;

static int cand_cmp(const void *x, const void *y)
{
    const pg_cand *a = x, *b = y;
    if (a->d2 != b->d2) return a->d2 < b->d2 ? -1 : 1;
    return (a->id > b->id) - (a->id < b->id);
}

/* Exact k nearest by a scan of the model's points, distances computed here in
 * the same arithmetic as the SQLite back-end (db_points.c). */
/* Candidates of a point query (PG_POINT_COLS rows) sorted by scaled distance. */
static int pg_cands(db_conn *c, const char *sql, const pgargs *a, const double g[4], const double s[4], PGresult **out,
                    pg_cand **v, int *rows)
{
    int status;
    PQclear(*out);
    free(*v);
    *v = NULL;
    *rows = 0;
    PGresult *r = *out = pg_run(c, sql, a, &status, NULL, 0);
    if (!r) return status;
    int n = PQntuples(r);
    if (n && !(*v = malloc((size_t)n * sizeof **v))) return DB_EIO;
    for (int i = 0; i < n; i++) {
        double d2 = 0;
        for (int j = 0; j < 4; j++) {
            double t = (g[j] - g_dbl(r, i, 3 + j)) / s[j];
            d2 += t * t;
        }
        (*v)[i] = (pg_cand){i, g_i64(r, i, 0), d2};
    }
    if (n > 1) qsort(*v, (size_t)n, sizeof **v, cand_cmp);
    *rows = n;
    return DB_OK;
}

/* The model's points in the box of half-width r (scaled) around g, through
 * the GiST index on cube(model_id, mu, M_H, C_T, lambda). */
#define PG_POINT_BOX                                                           \
    "SELECT " PG_POINT_COLS " FROM model_points WHERE "                        \
    "cube(ARRAY[model_id::float8, mu, mach_hover, ct, lambda]) <@ "            \
    "cube(ARRAY[$1::float8, $2::float8, $4::float8, $6::float8, $8::float8], " \
    "ARRAY[$1::float8, $3::float8, $5::float8, $7::float8, $9::float8]) AND model_id = $1::bigint"

static int pg_box(db_conn *c, int64_t model_id, const double g[4], const double s[4], double r, PGresult **out,
                  pg_cand **v, int *rows)
{
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    for (int i = 0; i < 4; i++) {
        a_dbl(&a, g[i] - r * s[i]);
        a_dbl(&a, g[i] + r * s[i]);
    }
    return pg_cands(c, PG_POINT_BOX, &a, g, s, out, v, rows);
}

/* The first box: as db_points.c's, the distance from g to the model's
 * bounding box plus the half-extent a uniform cloud of k points would need. */
static double pg_first_radius(const double g[4], const double s[4], const double ext[8], int k, int64_t count)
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

int dbpg_point_nearest(db_conn *c, int64_t model_id, const double g[4], const double s[4], int k,
                       int (*cb)(const db_point_row *row, void *ud), void *ud)
{
    int rc = model_exists(c, model_id);
    if (rc < 0) return rc;
    pgargs a = {.n = 0};
    a_i64(&a, model_id);
    int status;
    PGresult *st = pg_run(c,
                          "SELECT count(*), min(mu), min(mach_hover), min(ct), min(lambda), max(mu), "
                          "max(mach_hover), max(ct), max(lambda) FROM model_points WHERE model_id = $1",
                          &a, &status, NULL, 0);
    if (!st) return status;
    int64_t count = g_i64(st, 0, 0);
    double ext[8];
    for (int i = 0; i < 8; i++) ext[i] = g_dbl(st, 0, 1 + i);
    PQclear(st);
    PGresult *r = NULL;
    pg_cand *v = NULL;
    int rows = 0, oom = 0;
    if (count <= DB_NEAREST_SCAN || count <= k) { /* small: a scan is exact and cheapest */
        rc = pg_cands(c, "SELECT " PG_POINT_COLS " FROM model_points WHERE model_id = $1", &a, g, s, &r, &v, &rows);
    } else { /* grow the box until it holds k points; then the ball of the k-th distance, exact */
        double rad = pg_first_radius(g, s, ext, k, count);
        for (int step = 0; step < 200; step++, rad *= 2)
            if ((rc = pg_box(c, model_id, g, s, rad, &r, &v, &rows)) < 0 || rows >= k) break;
        if (rc == DB_OK && rows >= k && sqrt(v[k - 1].d2) > rad)
            rc = pg_box(c, model_id, g, s, sqrt(v[k - 1].d2) * (1 + 1e-9) + DBL_MIN, &r, &v, &rows);
    }
    for (int i = 0; rc == DB_OK && i < rows && i < k; i++) {
        db_point_row p;
        point_read(r, v[i].row, &p, 0, &oom);
        p.distance = sqrt(v[i].d2);
        if (cb(&p, ud)) break;
    }
    free(v);
    PQclear(r);
    return rc;
}

/* ---- hemispheres ---- */

#define PG_HEMI_COLS                                                                \
    "id, name, format, mu, mach_hover, ct, lambda, radius_m, nphi, ntheta, nfreq, " \
    "condition_json, meta_json, created_at"

int64_t dbpg_hemisphere_put(db_conn *c, const db_hemisphere_row *h, char *err, size_t n)
{
    pgargs a = {.n = 0};
    a_text(&a, h->name);
    a_text(&a, h->format);
    a_dbl(&a, h->has_condition ? h->mu : NAN);
    a_dbl(&a, h->has_condition ? h->mach_hover : NAN);
    a_dbl(&a, h->has_condition ? h->ct : NAN);
    a_dbl(&a, h->has_condition ? h->lambda : NAN);
    a_dbl(&a, h->radius_m);
    a_i64(&a, h->nphi);
    a_i64(&a, h->ntheta);
    a_i64(&a, h->nfreq);
    a_text(&a, h->condition_json);
    a_text(&a, h->meta_json);
    a_text(&a, h->levels_json);
    return pg_insert(c,
                     "INSERT INTO hemispheres(name, format, mu, mach_hover, ct, lambda, radius_m, nphi, ntheta, "
                     "nfreq, condition_json, meta_json, levels_json) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, "
                     "$10, $11, $12, $13) RETURNING id",
                     &a, err, n);
}

static void hemi_read(const PGresult *r, int i, db_hemisphere_row *h, int copy, int *oom)
{
    memset(h, 0, sizeof *h);
    h->id = g_i64(r, i, 0);
    h->name = g_str(r, i, 1, copy, oom);
    h->format = g_str(r, i, 2, copy, oom);
    h->has_condition = !PQgetisnull(r, i, 3);
    h->mu = h->has_condition ? g_dbl(r, i, 3) : NAN;
    h->mach_hover = h->has_condition ? g_dbl(r, i, 4) : NAN;
    h->ct = h->has_condition ? g_dbl(r, i, 5) : NAN;
    h->lambda = h->has_condition ? g_dbl(r, i, 6) : NAN;
    h->radius_m = g_dbl(r, i, 7);
    h->nphi = (int)g_i64(r, i, 8);
    h->ntheta = (int)g_i64(r, i, 9);
    h->nfreq = (int)g_i64(r, i, 10);
    h->condition_json = g_str(r, i, 11, copy, oom);
    h->meta_json = g_str(r, i, 12, copy, oom);
    h->created_at = g_str(r, i, 13, copy, oom);
    h->levels_json = g_str(r, i, 14, copy, oom);
}

int dbpg_hemisphere_get(db_conn *c, int64_t id, db_hemisphere_row *out)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r =
        pg_run(c, "SELECT " PG_HEMI_COLS ", levels_json FROM hemispheres WHERE id = $1", &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK) hemi_read(r, 0, out, 1, &oom);
    PQclear(r);
    if (oom) hemi_clear(out), status = DB_EIO;
    return status;
}

int dbpg_hemisphere_list(db_conn *c, int limit, int offset, int (*cb)(const db_hemisphere_row *row, void *ud), void *ud)
{
    pgargs a = {.n = 0};
    a_page(&a, limit, offset);
    int status, oom = 0;
    PGresult *r = pg_run(c, "SELECT " PG_HEMI_COLS ", NULL FROM hemispheres ORDER BY id DESC LIMIT $1 OFFSET $2", &a,
                         &status, NULL, 0);
    if (!r) return status;
    for (int i = 0; i < PQntuples(r); i++) {
        db_hemisphere_row h;
        hemi_read(r, i, &h, 0, &oom);
        if (cb(&h, ud)) break;
    }
    PQclear(r);
    return DB_OK;
}

/* ---- jobs ---- */

#define PG_JOB_COLS_A "id, kind, state, request_json, progress, iteration, evaluations, best_error, progress_json, "
#define PG_JOB_COLS_B                                                                           \
    ", result_json, error, model_id, dataset_id, idempotency_key, lease_owner, lease_expires, " \
    "attempts, cancel_requested, created_at, started_at, finished_at, parent_id, claimed_by"

static void job_read(const PGresult *r, int i, db_job_row *j, int copy, int *oom)
{
    j->id = g_i64(r, i, 0);
    j->kind = g_str(r, i, 1, copy, oom);
    j->state = g_str(r, i, 2, copy, oom);
    j->request_json = g_str(r, i, 3, copy, oom);
    j->progress = g_dbl(r, i, 4);
    j->iteration = g_i64(r, i, 5);
    j->evaluations = g_i64(r, i, 6);
    j->best_error = g_dbl(r, i, 7);
    j->progress_json = g_str(r, i, 8, copy, oom);
    j->checkpoint = NULL;
    j->checkpoint_len = 0;
    if (copy && !PQgetisnull(r, i, 9)) {
        size_t len = 0;
        unsigned char *b = PQunescapeBytea((const unsigned char *)PQgetvalue(r, i, 9), &len);
        if (!b) {
            *oom = 1;
        } else if (len > 0) {
            j->checkpoint = malloc(len);
            if (j->checkpoint)
                memcpy(j->checkpoint, b, len), j->checkpoint_len = len;
            else
                *oom = 1;
        }
        PQfreemem(b);
    }
    j->result_json = g_str(r, i, 10, copy, oom);
    j->error = g_str(r, i, 11, copy, oom);
    j->model_id = g_i64(r, i, 12);
    j->dataset_id = g_i64(r, i, 13);
    j->idempotency_key = g_str(r, i, 14, copy, oom);
    j->lease_owner = g_str(r, i, 15, copy, oom);
    j->lease_expires = g_dbl(r, i, 16);
    j->attempts = g_i64(r, i, 17);
    j->cancel_requested = (int)g_i64(r, i, 18);
    j->created_at = g_str(r, i, 19, copy, oom);
    j->started_at = g_str(r, i, 20, copy, oom);
    j->finished_at = g_str(r, i, 21, copy, oom);
    j->parent_id = g_i64(r, i, 22);
    j->claimed_by = g_str(r, i, 23, copy, oom);
}

int dbpg_job_get(db_conn *c, int64_t id, db_job_row *out)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int status, oom = 0;
    PGresult *r =
        pg_run(c, "SELECT " PG_JOB_COLS_A "checkpoint" PG_JOB_COLS_B " FROM jobs WHERE id = $1", &a, &status, NULL, 0);
    if (!r) return status;
    if (PQntuples(r) == 0) status = DB_ENOTFOUND;
    if (status == DB_OK) job_read(r, 0, out, 1, &oom);
    PQclear(r);
    if (oom) job_clear(out), status = DB_EIO;
    return status;
}

static int same_hash(const char *a, const char *b) { return (!a && !b) || (a && b && strcmp(a, b) == 0); }

/* The job an idempotency key already names (*existing = 1), or DB_ECONFLICT
 * when that job was created from another request body. */
static int64_t job_by_key(db_conn *c, const char *key, const char *body_hash, int *existing, char *err, size_t n)
{
    *existing = 1;
    pgargs k = {.n = 0};
    a_text(&k, key);
    int status;
    int64_t id;
    PGresult *r = pg_run(c, "SELECT id, body_hash FROM jobs WHERE idempotency_key = $1", &k, &status, err, n);
    if (!r) return *existing = 0, status;
    if (PQntuples(r) == 0)
        id = DB_EIO;
    else if (same_hash(body_hash, PQgetisnull(r, 0, 1) ? NULL : PQgetvalue(r, 0, 1)))
        id = g_i64(r, 0, 0);
    else
        id = DB_ECONFLICT, db_errf(err, n, "idempotency key reused with a different request");
    PQclear(r);
    if (id < 0) *existing = 0;
    return id;
}

int64_t dbpg_job_create(db_conn *c, const char *kind, const char *request_json, const char *key, const char *body_hash,
                        int *existing, char *err, size_t n)
{
    pgargs a = {.n = 0};
    a_text(&a, kind);
    a_text(&a, request_json);
    a_text(&a, key);
    a_text(&a, body_hash);
    /* No transaction: the INSERT is atomic, and the SELECT after a conflict
     * sees the committed row of the racing creator. */
    int64_t id = pg_one(c,
                        "INSERT INTO jobs(kind, state, request_json, idempotency_key, body_hash) "
                        "VALUES ($1, 'queued', $2, $3, $4) ON CONFLICT (idempotency_key) DO NOTHING RETURNING id",
                        &a, err, n);
    if (id != DB_ENOTFOUND) return id;
    return job_by_key(c, key, body_hash, existing, err, n);
}

/* A guarded UPDATE changed nothing: DB_ECONFLICT if the job exists, else DB_ENOTFOUND. */
static int lease_lost(db_conn *c, int64_t id)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int64_t v = pg_one(c, "SELECT 1 FROM jobs WHERE id = $1", &a, NULL, 0);
    return v < 0 ? (int)v : DB_ECONFLICT;
}

int64_t dbpg_job_claim(db_conn *c, const char *owner, double lease_s, db_job_row *out)
{
    double now = db_now();
    pgargs a = {.n = 0};
    a_dbl(&a, now);
    int64_t id = pg_begin(c, NULL, 0);
    if (id < 0) return id;
    /* Rows another claimer has locked are skipped, never waited for. */
    id = pg_do(c,
               "UPDATE jobs SET state = 'cancelled', finished_at = " PG_NOW ", lease_owner = NULL, "
               "lease_expires = NULL, updated_at = " PG_NOW " WHERE id IN (SELECT id FROM jobs WHERE "
               "state = 'running' AND lease_expires < $1::float8 AND cancel_requested = 1 FOR UPDATE SKIP LOCKED)",
               &a, NULL, NULL, 0);
    if (id == DB_OK) {
        pgargs b = {.n = 0};
        a_dbl(&b, now);
        a_i64(&b, DB_JOB_MAX_ATTEMPTS);
        id = pg_do(c,
                   "UPDATE jobs SET state = 'failed', error = 'lease expired after ' || attempts || ' attempts', "
                   "finished_at = " PG_NOW ", lease_owner = NULL, lease_expires = NULL, updated_at = " PG_NOW
                   " WHERE id IN (SELECT id FROM jobs WHERE state = 'running' AND lease_expires < $1::float8 "
                   "AND attempts >= $2::integer FOR UPDATE SKIP LOCKED)",
                   &b, NULL, NULL, 0);
    }
    if (id == DB_OK) {
        pgargs t = {.n = 0};
        a_dbl(&t, now);
        a_text(&t, owner);
        a_dbl(&t, now + lease_s);
        id = pg_one(c,
                    "UPDATE jobs SET state = 'running', lease_owner = $2, claimed_by = $2, lease_expires = $3::float8, "
                    "attempts = attempts + 1, started_at = coalesce(started_at, " PG_NOW "), updated_at = " PG_NOW
                    " WHERE id = (SELECT id FROM jobs WHERE state = 'queued' OR (state = 'running' AND "
                    "lease_expires < $1::float8) ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED) RETURNING id",
                    &t, NULL, 0);
        if (id == DB_ENOTFOUND) id = 0;
    }
    if (id > 0 && out) {
        int rc = dbpg_job_get(c, id, out);
        if (rc < 0) id = rc;
    }
    id = pg_end(c, id, NULL, 0);
    if (id <= 0 && out) job_clear(out);
    return id;
}

int dbpg_job_heartbeat(db_conn *c, int64_t id, const char *owner, double lease_s, int *cancel)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    a_text(&a, owner);
    a_dbl(&a, db_now() + lease_s);
    int status;
    PGresult *r = pg_run(c,
                         "UPDATE jobs SET lease_expires = $3::float8, updated_at = " PG_NOW
                         " WHERE id = $1 AND state = 'running' AND lease_owner = $2 RETURNING cancel_requested",
                         &a, &status, NULL, 0);
    if (!r) return status;
    int rows = PQntuples(r);
    if (rows > 0 && cancel) *cancel = g_i64(r, 0, 0) != 0;
    PQclear(r);
    return rows > 0 ? DB_OK : lease_lost(c, id);
}

static int update_leased(db_conn *c, const char *sql, const pgargs *a, int64_t id)
{
    int changed = 0, rc = pg_do(c, sql, a, &changed, NULL, 0);
    if (rc == DB_OK && changed == 0) rc = lease_lost(c, id);
    return rc;
}

int dbpg_job_progress(db_conn *c, int64_t id, const char *owner, double progress, int64_t iteration,
                      int64_t evaluations, double best_error, const char *progress_json, const void *checkpoint,
                      size_t checkpoint_len)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    a_text(&a, owner);
    a_dbl(&a, isfinite(progress) ? progress : 0);
    a_i64(&a, iteration);
    a_i64(&a, evaluations);
    a_dbl(&a, best_error);
    a_text(&a, progress_json);
    if (checkpoint)
        a_blob(&a, checkpoint, checkpoint_len);
    else
        a_text(&a, NULL);
    return update_leased(c,
                         "UPDATE jobs SET progress = $3::float8, iteration = $4::bigint, evaluations = $5::bigint, "
                         "best_error = $6::float8, progress_json = coalesce($7, progress_json), "
                         "checkpoint = coalesce($8::bytea, checkpoint), updated_at = " PG_NOW
                         " WHERE id = $1 AND state = 'running' AND lease_owner = $2",
                         &a, id);
}

#define PG_JOB_FINISH                                                                            \
    "UPDATE jobs SET state = $3::text, result_json = $4, error = $5, "                           \
    "model_id = coalesce($6::bigint, model_id), dataset_id = coalesce($7::bigint, dataset_id), " \
    "progress = CASE WHEN $3::text = 'succeeded' THEN 1.0 ELSE progress END, "                   \
    "finished_at = " PG_NOW ", lease_owner = NULL, lease_expires = NULL, updated_at = " PG_NOW   \
    " WHERE id = $1 AND state = 'running' AND lease_owner = $2"

static void finish_args(pgargs *a, int64_t id, const char *owner, const char *state, const char *result_json,
                        const char *error, int64_t model_id, int64_t dataset_id)
{
    a_i64(a, id);
    a_text(a, owner);
    a_text(a, state);
    a_text(a, result_json);
    a_text(a, error);
    a_id(a, model_id);
    a_id(a, dataset_id);
}

int dbpg_job_finish_ids(db_conn *c, int64_t id, const char *owner, const char *state, const char *result_json,
                        const char *error, int64_t model_id, int64_t dataset_id)
{
    pgargs a = {.n = 0};
    finish_args(&a, id, owner, state, result_json, error, model_id, dataset_id);
    return update_leased(c, PG_JOB_FINISH, &a, id);
}

int dbpg_job_release(db_conn *c, int64_t id, const char *owner)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    a_text(&a, owner);
    return update_leased(c,
                         "UPDATE jobs SET lease_expires = 0, updated_at = " PG_NOW
                         " WHERE id = $1 AND state = 'running' AND lease_owner = $2",
                         &a, id);
}

int64_t dbpg_job_succeed_with_model(db_conn *c, int64_t id, const char *owner, const db_model_row *m,
                                    const db_point_row *pts, size_t npts, const char *result_json, char *err, size_t n)
{
    int64_t mid = pg_begin(c, err, n);
    if (mid < 0) return mid;
    mid = model_with_points(c, m, pts, npts, err, n);
    if (mid > 0) {
        pgargs a = {.n = 0};
        finish_args(&a, id, owner, "succeeded", result_json, NULL, mid, m->dataset_id);
        int rc = update_leased(c, PG_JOB_FINISH, &a, id);
        if (rc < 0) mid = rc;
    }
    return pg_end(c, mid, err, n);
}

int dbpg_job_cancel(db_conn *c, int64_t id)
{
    pgargs a = {.n = 0};
    a_i64(&a, id);
    int rc = pg_begin(c, NULL, 0), status;
    if (rc < 0) return rc;
    PGresult *r = pg_run(c, "SELECT state FROM jobs WHERE id = $1 FOR UPDATE", &a, &status, NULL, 0);
    if (!r) return (int)pg_end(c, status, NULL, 0);
    const char *sql = NULL;
    if (PQntuples(r) == 0) {
        status = DB_ENOTFOUND;
    } else if (strcmp(PQgetvalue(r, 0, 0), "queued") == 0) {
        sql = "UPDATE jobs SET state = 'cancelled', finished_at = " PG_NOW ", updated_at = " PG_NOW " WHERE id = $1";
    } else if (strcmp(PQgetvalue(r, 0, 0), "running") == 0) {
        sql = "UPDATE jobs SET cancel_requested = 1, updated_at = " PG_NOW " WHERE id = $1";
    } else {
        status = DB_ECONFLICT;
    }
    PQclear(r);
    if (sql) status = pg_do(c, sql, &a, NULL, NULL, 0);
    /* a campaign's children and the parent itself (no-ops for other jobs) */
    if (status == DB_OK || status == DB_ECONFLICT) {
        static const char *const kids[] = {
            "UPDATE jobs SET state = 'cancelled', finished_at = " PG_NOW ", updated_at = " PG_NOW
            " WHERE parent_id = $1 AND state = 'queued'",
            "UPDATE jobs SET cancel_requested = 1, updated_at = " PG_NOW " WHERE parent_id = $1 AND state = 'running'",
            "UPDATE jobs SET state = 'cancelled', error = 'cancelled by request', finished_at = " PG_NOW
            ", lease_owner = NULL, lease_expires = NULL, updated_at = " PG_NOW
            " WHERE id = $1 AND state = 'running' AND lease_owner = '" DB_CAMPAIGN_OWNER "'"};
        int rc2 = DB_OK;
        for (size_t i = 0; i < sizeof kids / sizeof *kids && rc2 == DB_OK; i++)
            rc2 = pg_do(c, kids[i], &a, NULL, NULL, 0);
        /* committed also for a finished job (DB_ECONFLICT): a failed campaign's children left */
        rc2 = (int)pg_end(c, rc2, NULL, 0);
        return rc2 < 0 ? rc2 : status;
    }
    return (int)pg_end(c, status, NULL, 0);
}

int64_t dbpg_job_create_campaign(db_conn *c, const char *kind, const char *request_json, const char *key,
                                 const char *body_hash, const char *const *child_requests, int nchildren, int *existing,
                                 char *err, size_t n)
{
    int64_t id = pg_begin(c, err, n);
    if (id < 0) return id;
    pgargs a = {.n = 0};
    a_text(&a, kind);
    a_text(&a, request_json);
    a_text(&a, key);
    a_text(&a, body_hash);
    a_text(&a, DB_CAMPAIGN_OWNER);
    a_dbl(&a, DB_CAMPAIGN_LEASE);
    /* the parent starts running under the campaign's owner: no worker claims it */
    id = pg_one(c,
                "INSERT INTO jobs(kind, state, request_json, idempotency_key, body_hash, lease_owner, lease_expires, "
                "started_at) VALUES ($1, 'running', $2, $3, $4, $5, $6::float8, " PG_NOW
                ") ON CONFLICT (idempotency_key) DO NOTHING RETURNING id",
                &a, err, n);
    if (id == DB_ENOTFOUND) { /* the key is taken: the racing creator's campaign (committed) */
        pg_end(c, DB_OK, NULL, 0);
        return job_by_key(c, key, body_hash, existing, err, n);
    }
    for (int i = 0; i < nchildren && id > 0; i++) {
        pgargs b = {.n = 0};
        a_text(&b, kind);
        a_text(&b, child_requests[i]);
        a_i64(&b, id);
        int rc = pg_do(c, "INSERT INTO jobs(kind, state, request_json, parent_id) VALUES ($1, 'queued', $2, $3)", &b,
                       NULL, err, n);
        if (rc < 0) id = rc;
    }
    return pg_end(c, id, err, n);
}

/* Each job row of a query (without its result) to cb until it returns non-zero. */
static int jobs_each(db_conn *c, const char *sql, pgargs *a, int (*cb)(const db_job_row *row, void *ud), void *ud)
{
    int status, oom = 0;
    PGresult *r = pg_run(c, sql, a, &status, NULL, 0);
    if (!r) return status;
    for (int i = 0; i < PQntuples(r); i++) {
        db_job_row j;
        job_read(r, i, &j, 0, &oom);
        if (cb(&j, ud)) break;
    }
    PQclear(r);
    return DB_OK;
}

int dbpg_job_children(db_conn *c, int64_t parent_id, int (*cb)(const db_job_row *row, void *ud), void *ud)
{
    pgargs a = {.n = 0};
    a_i64(&a, parent_id);
    return jobs_each(c, "SELECT " PG_JOB_COLS_A "NULL" PG_JOB_COLS_B " FROM jobs WHERE parent_id = $1 ORDER BY id", &a,
                     cb, ud);
}

int dbpg_job_list(db_conn *c, const char *state, int limit, int offset, int (*cb)(const db_job_row *row, void *ud),
                  void *ud)
{
    pgargs a = {.n = 0};
    a_page(&a, limit, offset);
    if (state) a_text(&a, state);
    return jobs_each(c,
                     state ? "SELECT " PG_JOB_COLS_A "NULL" PG_JOB_COLS_B
                             " FROM jobs WHERE state = $3 ORDER BY id DESC LIMIT $1 OFFSET $2"
                           : "SELECT " PG_JOB_COLS_A "NULL" PG_JOB_COLS_B
                             " FROM jobs ORDER BY id DESC LIMIT $1 OFFSET $2",
                     &a, cb, ud);
}

int dbpg_job_count(db_conn *c, const char *state)
{
    pgargs a = {.n = 0};
    if (state) a_text(&a, state);
    int64_t v =
        pg_one(c, state ? "SELECT count(*) FROM jobs WHERE state = $1" : "SELECT count(*) FROM jobs", &a, NULL, 0);
    return (int)v;
}
