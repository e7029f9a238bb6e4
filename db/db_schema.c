/*
 * db_schema.c — schema migrations through PRAGMA user_version.
 *
 * migrations[v - 1] takes the schema from version v - 1 to v and ends by
 * setting user_version = v itself (a pragma takes no bound value, so the
 * number is part of the constant text). Each runs in its own BEGIN IMMEDIATE
 * transaction; the version is read again inside it, so two processes opening
 * the same new file never apply a migration twice. Never edit a released
 * migration: append a new one and raise DB_SCHEMA_VERSION.
 */
#include "db/db_int.h"

#define NOW DB_NOW

static const char *const migrations[] = {
    /* 1: rotors, datasets, models and their points (+ R*Tree), jobs. */
    "CREATE TABLE rotors ("
    "  id INTEGER PRIMARY KEY,"
    "  name TEXT NOT NULL,"
    "  rotor_json TEXT NOT NULL CHECK (json_valid(rotor_json)),"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "));"
    "CREATE TABLE datasets ("
    "  id INTEGER PRIMARY KEY,"
    "  name TEXT NOT NULL,"
    "  source TEXT,"
    "  rotor_id INTEGER NOT NULL REFERENCES rotors(id),"
    "  dataset_json TEXT NOT NULL CHECK (json_valid(dataset_json)),"
    "  nconditions INTEGER NOT NULL DEFAULT 0 CHECK (nconditions >= 0),"
    "  nobservers INTEGER NOT NULL DEFAULT 0 CHECK (nobservers >= 0),"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "));"
    "CREATE INDEX datasets_rotor ON datasets(rotor_id);"
    "CREATE TABLE models ("
    "  id INTEGER PRIMARY KEY,"
    "  name TEXT NOT NULL,"
    "  rotor_id INTEGER NOT NULL REFERENCES rotors(id),"
    "  dataset_id INTEGER REFERENCES datasets(id),"
    "  parent_id INTEGER REFERENCES models(id),"
    "  mode TEXT NOT NULL,"
    "  effects_json TEXT CHECK (effects_json IS NULL OR json_valid(effects_json)),"
    "  report_json TEXT CHECK (report_json IS NULL OR json_valid(report_json)),"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "));"
    "CREATE INDEX models_rotor ON models(rotor_id);"
    "CREATE INDEX models_dataset ON models(dataset_id);"
    "CREATE INDEX models_parent ON models(parent_id);"
    "CREATE TABLE model_points ("
    "  id INTEGER PRIMARY KEY,"
    "  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,"
    "  label TEXT,"
    "  mu REAL NOT NULL, mach_hover REAL NOT NULL, ct REAL NOT NULL, lambda REAL NOT NULL,"
    "  params_json TEXT CHECK (params_json IS NULL OR json_valid(params_json)),"
    "  fit_json TEXT CHECK (fit_json IS NULL OR json_valid(fit_json)));"
    /* Covers the per-model count and extent that db_point_nearest reads. */
    "CREATE INDEX model_points_model ON model_points(model_id, mu, mach_hover, ct, lambda);"
    "CREATE VIRTUAL TABLE model_points_rtree USING rtree("
    "  id, mu_lo, mu_hi, mh_lo, mh_hi, ct_lo, ct_hi, lam_lo, lam_hi, +model_id);"
    /* The R*Tree follows model_points through triggers, so every insert,
     * update and (cascading) delete keeps both in the same transaction. */
    "CREATE TRIGGER model_points_ai AFTER INSERT ON model_points BEGIN"
    "  INSERT INTO model_points_rtree VALUES (new.id, new.mu, new.mu, new.mach_hover,"
    "    new.mach_hover, new.ct, new.ct, new.lambda, new.lambda, new.model_id);"
    " END;"
    "CREATE TRIGGER model_points_ad AFTER DELETE ON model_points BEGIN"
    "  DELETE FROM model_points_rtree WHERE id = old.id;"
    " END;"
    "CREATE TRIGGER model_points_au AFTER UPDATE OF id, model_id, mu, mach_hover, ct, lambda"
    "  ON model_points BEGIN"
    "  DELETE FROM model_points_rtree WHERE id = old.id;"
    "  INSERT INTO model_points_rtree VALUES (new.id, new.mu, new.mu, new.mach_hover,"
    "    new.mach_hover, new.ct, new.ct, new.lambda, new.lambda, new.model_id);"
    " END;"
    "CREATE TABLE jobs ("
    "  id INTEGER PRIMARY KEY,"
    "  kind TEXT NOT NULL,"
    "  state TEXT NOT NULL DEFAULT 'queued'"
    "    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),"
    "  request_json TEXT CHECK (request_json IS NULL OR json_valid(request_json)),"
    "  progress REAL NOT NULL DEFAULT 0,"
    "  iteration INTEGER NOT NULL DEFAULT 0,"
    "  evaluations INTEGER NOT NULL DEFAULT 0,"
    "  best_error REAL,"
    "  progress_json TEXT,"
    "  checkpoint BLOB,"
    "  result_json TEXT,"
    "  error TEXT,"
    "  model_id INTEGER REFERENCES models(id),"
    "  dataset_id INTEGER REFERENCES datasets(id),"
    "  idempotency_key TEXT UNIQUE,"
    "  body_hash TEXT,"
    "  lease_owner TEXT,"
    "  lease_expires REAL,"
    "  attempts INTEGER NOT NULL DEFAULT 0,"
    "  cancel_requested INTEGER NOT NULL DEFAULT 0,"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "),"
    "  started_at TEXT,"
    "  finished_at TEXT,"
    "  updated_at TEXT NOT NULL DEFAULT (" NOW "));"
    "CREATE INDEX jobs_state ON jobs(state, id);"
    "PRAGMA user_version = 1;",
    /* 2: measured hemispheres imported from AAM netCDF spheres and NORAH2
     * .hem files (issue 9): governing parameters when known (all four or
     * none), the file's metadata and its ART-grid band levels as JSON. */
    "CREATE TABLE hemispheres ("
    "  id INTEGER PRIMARY KEY,"
    "  name TEXT NOT NULL,"
    "  format TEXT NOT NULL CHECK (format IN ('aam-netcdf', 'norah2-hem')),"
    "  mu REAL, mach_hover REAL, ct REAL, lambda REAL,"
    "  radius_m REAL NOT NULL CHECK (radius_m > 0),"
    "  nphi INTEGER NOT NULL CHECK (nphi > 0),"
    "  ntheta INTEGER NOT NULL CHECK (ntheta > 0),"
    "  nfreq INTEGER NOT NULL CHECK (nfreq > 0),"
    "  condition_json TEXT CHECK (condition_json IS NULL OR json_valid(condition_json)),"
    "  meta_json TEXT NOT NULL CHECK (json_valid(meta_json)),"
    "  levels_json TEXT NOT NULL CHECK (json_valid(levels_json)),"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "),"
    "  CHECK ((mu IS NULL) = (mach_hover IS NULL) AND (mu IS NULL) = (ct IS NULL)"
    "         AND (mu IS NULL) = (lambda IS NULL)));"
    "CREATE INDEX hemispheres_condition ON hemispheres(mu, mach_hover, ct, lambda);"
    "PRAGMA user_version = 2;",
    /* 3: the fits of /predict's estimators (issue 17). models.version counts
     * the changes of a model's points (every insert, update or delete of one
     * raises it, in the same transaction), and a stored fit belongs to one
     * version: the triggers drop a model's fits when its points change. */
    "ALTER TABLE models ADD COLUMN version INTEGER NOT NULL DEFAULT 1;"
    "CREATE TABLE model_fits ("
    "  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,"
    "  estimator TEXT NOT NULL,"
    "  extrapolation TEXT NOT NULL,"
    "  version INTEGER NOT NULL,"
    "  fit_json TEXT NOT NULL CHECK (json_valid(fit_json)),"
    "  created_at TEXT NOT NULL DEFAULT (" NOW "),"
    "  PRIMARY KEY (model_id, estimator, extrapolation));"
    "CREATE TRIGGER model_points_version_ai AFTER INSERT ON model_points BEGIN"
    "  UPDATE models SET version = version + 1 WHERE id = new.model_id;"
    "  DELETE FROM model_fits WHERE model_id = new.model_id;"
    " END;"
    "CREATE TRIGGER model_points_version_ad AFTER DELETE ON model_points BEGIN"
    "  UPDATE models SET version = version + 1 WHERE id = old.model_id;"
    "  DELETE FROM model_fits WHERE model_id = old.model_id;"
    " END;"
    "CREATE TRIGGER model_points_version_au AFTER UPDATE ON model_points BEGIN"
    "  UPDATE models SET version = version + 1 WHERE id IN (old.model_id, new.model_id);"
    "  DELETE FROM model_fits WHERE model_id IN (old.model_id, new.model_id);"
    " END;"
    "PRAGMA user_version = 3;",
    /* 4: campaigns (issue 18): a child job names its parent; claimed_by keeps
     * the last claimant after the lease is cleared (who ran what). */
    "ALTER TABLE jobs ADD COLUMN parent_id INTEGER REFERENCES jobs(id);"
    "ALTER TABLE jobs ADD COLUMN claimed_by TEXT;"
    "CREATE INDEX jobs_parent ON jobs(parent_id, id);"
    "PRAGMA user_version = 4;",
    /* 5: the known inputs of a point's condition (issue 15, effects_input): a JSON object
     * {"effect.input": value} of the inputs the condition gave, NULL for none. */
    "ALTER TABLE model_points ADD COLUMN inputs_json TEXT CHECK (inputs_json IS NULL OR json_valid(inputs_json));"
    "PRAGMA user_version = 5;",
};

_Static_assert(sizeof migrations / sizeof *migrations == DB_SCHEMA_VERSION, "one migration per schema version");

static int apply(db_conn *c, int version, int *applied, char *err, size_t n)
{
    int rc = db_tx_begin(c, err, n);
    if (rc < 0) return rc;
    int now = db_schema_version(c); /* another process may have been first */
    if (now < 0) return (int)db_tx_end(c, now, err, n);
    if (now < version) {
        rc = sqlite3_exec(c->db, migrations[version - 1], NULL, NULL, NULL);
        if (rc != SQLITE_OK) {
            int code = db_fail(c, rc, err, n);
            return (int)db_tx_end(c, code, NULL, 0);
        }
        ++*applied;
    }
    return (int)db_tx_end(c, DB_OK, err, n);
}

int db_migrate(db_conn *c, int *applied, char *err, size_t n)
{
    *applied = 0;
    DB_PG(c, dbpg_migrate(c, applied, err, n));
    int v = db_schema_version(c);
    if (v < 0) return db_errf(err, n, "cannot read the schema version"), v;
    if (v > DB_SCHEMA_VERSION)
        return db_errf(err, n, "schema version %d is newer than this program's %d", v, DB_SCHEMA_VERSION), DB_EINVAL;
    for (int next = v + 1; next <= DB_SCHEMA_VERSION; next++) {
        int rc = apply(c, next, applied, err, n);
        if (rc < 0) return rc;
    }
    return DB_OK;
}

int db_schema_version(db_conn *c)
{
    if (!c) return DB_EINVAL;
    DB_PG(c, dbpg_schema_version(c));
    sqlite3_stmt *st = db_stmt(c, DB_STMT_USER_VERSION, NULL, 0);
    if (!st) return DB_EIO;
    int rc = sqlite3_step(st);
    int v = rc == SQLITE_ROW ? sqlite3_column_int(st, 0) : db_fail(c, rc, NULL, 0);
    db_stmt_done(c, DB_STMT_USER_VERSION, st);
    return v;
}
