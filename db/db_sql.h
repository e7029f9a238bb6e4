/*
 * db_sql.h — every SQL statement of the store except the schema migrations
 * (db_schema.c), as one X-macro table: X(NAME, "sql"). db_int.h turns it into
 * an enum (DB_STMT_NAME) that indexes each connection's statement cache, and
 * db.c into the matching array of SQL text. Values are always bound (?N).
 */
#ifndef FRAME_DB_SQL_H
#define FRAME_DB_SQL_H

#define DB_NOW "strftime('%Y-%m-%dT%H:%M:%fZ','now')"

#define DB_MODEL_COLS "id, name, rotor_id, dataset_id, parent_id, mode, effects_json, report_json, created_at"
#define DB_MODEL_COLS_M                                                             \
    "m.id, m.name, m.rotor_id, m.dataset_id, m.parent_id, m.mode, m.effects_json, " \
    "m.report_json, m.created_at"
#define DB_POINT_COLS "id, model_id, label, mu, mach_hover, ct, lambda, params_json, fit_json, inputs_json"
#define DB_POINT_COLS_P \
    "p.id, p.model_id, p.label, p.mu, p.mach_hover, p.ct, p.lambda, p.params_json, p.fit_json, p.inputs_json"
/* The job columns read into a db_job_row, in db_jobs.c's job_read() order;
 * the list variant leaves the checkpoint out (NULL in its place). */
#define DB_JOB_COLS_A "id, kind, state, request_json, progress, iteration, evaluations, best_error, progress_json, "
#define DB_JOB_COLS_B                                                                           \
    ", result_json, error, model_id, dataset_id, idempotency_key, lease_owner, lease_expires, " \
    "attempts, cancel_requested, created_at, started_at, finished_at, parent_id, claimed_by"
#define DB_JOB_COLS      DB_JOB_COLS_A "checkpoint" DB_JOB_COLS_B
#define DB_JOB_COLS_LIST DB_JOB_COLS_A "NULL" DB_JOB_COLS_B

/* The hemisphere columns in db_hemispheres.c's hemi_read() order (levels_json last). */
#define DB_HEMI_COLS                                                                \
    "id, name, format, mu, mach_hover, ct, lambda, radius_m, nphi, ntheta, nfreq, " \
    "condition_json, meta_json, created_at"

/* The R*Tree box test shared by the nearest and range queries: ?2..?9 are
 * lo/hi of mu, mach_hover, ct, lambda. Stored boxes are float32, rounded
 * outwards, so the box may admit a few points just outside; callers filter
 * on the exact REAL columns. */
#define DB_RTREE_BOX                                                           \
    "r.mu_hi >= ?2 AND r.mu_lo <= ?3 AND r.mh_hi >= ?4 AND r.mh_lo <= ?5 AND " \
    "r.ct_hi >= ?6 AND r.ct_lo <= ?7 AND r.lam_hi >= ?8 AND r.lam_lo <= ?9"

#define DB_STMTS(X)                                                                                        \
    X(BEGIN, "BEGIN IMMEDIATE")                                                                            \
    X(COMMIT, "COMMIT")                                                                                    \
    X(ROLLBACK, "ROLLBACK")                                                                                \
    X(USER_VERSION, "PRAGMA user_version")                                                                 \
    X(BACKUP, "VACUUM INTO ?1")                                                                            \
    X(ROTOR_PUT, "INSERT INTO rotors(name, rotor_json) VALUES (?1, ?2)")                                   \
    X(ROTOR_GET, "SELECT name, rotor_json FROM rotors WHERE id = ?1")                                      \
    X(DATASET_PUT, "INSERT INTO datasets(name, source, rotor_id, dataset_json, nconditions, "              \
                   "nobservers) VALUES (?1, ?2, ?3, ?4, ?5, ?6)")                                          \
    X(DATASET_GET, "SELECT dataset_json FROM datasets WHERE id = ?1")                                      \
    X(DATASET_LIST, "SELECT id, rotor_id, name, source, created_at, nconditions, nobservers "              \
                    "FROM datasets ORDER BY id DESC LIMIT ?1 OFFSET ?2")                                   \
    X(MODEL_PUT, "INSERT INTO models(name, rotor_id, dataset_id, parent_id, mode, effects_json, "          \
                 "report_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)")                                       \
    X(MODEL_GET, "SELECT " DB_MODEL_COLS " FROM models WHERE id = ?1")                                     \
    X(MODEL_LIST, "SELECT " DB_MODEL_COLS " FROM models ORDER BY id DESC LIMIT ?1 OFFSET ?2")              \
    /* Depth cap: parents are inserted before children, so a cycle cannot                      \
     * form through this module, but the cap keeps a damaged file finite. */           \
    X(MODEL_LINEAGE, "WITH RECURSIVE lin(id, depth) AS (SELECT ?1, 0 UNION ALL "                           \
                     "SELECT m.parent_id, lin.depth + 1 FROM models m JOIN lin ON m.id = lin.id "          \
                     "WHERE m.parent_id IS NOT NULL AND lin.depth < 100000) "                              \
                     "SELECT " DB_MODEL_COLS_M " FROM lin JOIN models m ON m.id = lin.id "                 \
                     "ORDER BY lin.depth")                                                                 \
    X(POINT_PUT, "INSERT INTO model_points(model_id, label, mu, mach_hover, ct, lambda, "                  \
                 "params_json, fit_json, inputs_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)")        \
    X(POINT_GET, "SELECT " DB_POINT_COLS " FROM model_points WHERE id = ?1")                               \
    X(POINT_LIST, "SELECT " DB_POINT_COLS " FROM model_points WHERE model_id = ?1 ORDER BY id")            \
    X(POINT_STATS, "SELECT count(*), min(mu), max(mu), min(mach_hover), max(mach_hover), "                 \
                   "min(ct), max(ct), min(lambda), max(lambda) FROM model_points "                         \
                   "WHERE model_id = ?1")                                                                  \
    X(POINT_COORDS, "SELECT id, mu, mach_hover, ct, lambda FROM model_points "                             \
                    "WHERE model_id = ?1")                                                                 \
    /* CROSS JOIN keeps the R*Tree as the outer loop. */                                                   \
    X(POINT_BOX, "SELECT p.id, p.mu, p.mach_hover, p.ct, p.lambda FROM model_points_rtree r "              \
                 "CROSS JOIN model_points p ON p.id = r.id WHERE " DB_RTREE_BOX " AND r.model_id = ?1")    \
    X(POINT_RANGE, "SELECT " DB_POINT_COLS_P " FROM model_points_rtree r CROSS JOIN "                      \
                   "model_points p ON p.id = r.id WHERE " DB_RTREE_BOX " AND r.model_id = ?1 "             \
                   "AND p.mu BETWEEN ?2 AND ?3 AND p.mach_hover BETWEEN ?4 AND ?5 "                        \
                   "AND p.ct BETWEEN ?6 AND ?7 AND p.lambda BETWEEN ?8 AND ?9 ORDER BY p.id")              \
    X(MODEL_EXISTS, "SELECT 1 FROM models WHERE id = ?1")                                                  \
    X(MODEL_VERSION, "SELECT version, created_at FROM models WHERE id = ?1")                               \
    X(FIT_GET, "SELECT fit_json FROM model_fits WHERE model_id = ?1 AND estimator = ?2 "                   \
               "AND extrapolation = ?3 AND version = ?4")                                                  \
    X(FIT_DELETE, "DELETE FROM model_fits WHERE model_id = ?1")                                            \
    /* Only for the version the model still has: an older fit is never stored. */                          \
    X(FIT_PUT, "INSERT OR REPLACE INTO model_fits(model_id, estimator, extrapolation, version, "           \
               "fit_json) SELECT ?1, ?2, ?3, ?4, ?5 WHERE EXISTS "                                         \
               "(SELECT 1 FROM models WHERE id = ?1 AND version = ?4)")                                    \
    X(JOB_INSERT, "INSERT INTO jobs(kind, state, request_json, idempotency_key, body_hash) "               \
                  "VALUES (?1, 'queued', ?2, ?3, ?4) "                                                     \
                  "ON CONFLICT(idempotency_key) DO NOTHING RETURNING id")                                  \
    X(JOB_BY_KEY, "SELECT id, body_hash FROM jobs WHERE idempotency_key = ?1")                             \
    /* A cancel was asked and the worker died: nothing left to run. */                                     \
    X(JOB_REAP_CANCELLED, "UPDATE jobs SET state = 'cancelled', finished_at = " DB_NOW ", "                \
                          "lease_owner = NULL, lease_expires = NULL, updated_at = " DB_NOW                 \
                          " WHERE state = 'running' AND lease_expires < ?1 "                               \
                          "AND cancel_requested = 1")                                                      \
    /* A job whose workers keep dying is failed, not retried forever. */                                   \
    X(JOB_REAP_EXHAUSTED, "UPDATE jobs SET state = 'failed', error = 'lease expired after ' || "           \
                          "attempts || ' attempts', finished_at = " DB_NOW ", lease_owner = "              \
                          "NULL, lease_expires = NULL, updated_at = " DB_NOW                               \
                          " WHERE state = 'running' AND lease_expires < ?1 AND attempts >= ?2")            \
    X(JOB_NEXT, "SELECT id FROM jobs WHERE state = 'queued' OR (state = 'running' AND "                    \
                "lease_expires < ?1) ORDER BY id LIMIT 1")                                                 \
    X(JOB_TAKE, "UPDATE jobs SET state = 'running', lease_owner = ?2, lease_expires = ?3, "                \
                "claimed_by = ?2, "                                                                        \
                "attempts = attempts + 1, started_at = coalesce(started_at, " DB_NOW "), "                 \
                "updated_at = " DB_NOW " WHERE id = ?1")                                                   \
    X(JOB_HEARTBEAT, "UPDATE jobs SET lease_expires = ?3, updated_at = " DB_NOW                            \
                     " WHERE id = ?1 AND state = 'running' AND lease_owner = ?2 "                          \
                     "RETURNING cancel_requested")                                                         \
    X(JOB_PROGRESS, "UPDATE jobs SET progress = ?3, iteration = ?4, evaluations = ?5, "                    \
                    "best_error = ?6, progress_json = coalesce(?7, progress_json), "                       \
                    "checkpoint = coalesce(?8, checkpoint), updated_at = " DB_NOW                          \
                    " WHERE id = ?1 AND state = 'running' AND lease_owner = ?2")                           \
    /* Live figures between two progress writes (the monitor's, during a long phase): never backwards. */  \
    X(JOB_LIVE, "UPDATE jobs SET progress = max(progress, ?3), evaluations = max(evaluations, ?4), "       \
                "progress_json = CASE WHEN ?5 IS NULL THEN progress_json ELSE "                            \
                "json_set(coalesce(progress_json, '{}'), '$.eta_s', ?5) END, updated_at = " DB_NOW         \
                " WHERE id = ?1 AND state = 'running' AND lease_owner = ?2")                               \
    X(JOB_FINISH, "UPDATE jobs SET state = ?3, result_json = ?4, error = ?5, "                             \
                  "model_id = coalesce(?6, model_id), dataset_id = coalesce(?7, dataset_id), "             \
                  "progress = CASE WHEN ?3 = 'succeeded' THEN 1.0 ELSE progress END, "                     \
                  "finished_at = " DB_NOW ", lease_owner = NULL, lease_expires = NULL, "                   \
                  "updated_at = " DB_NOW " WHERE id = ?1 AND state = 'running' "                           \
                  "AND lease_owner = ?2")                                                                  \
    X(DATASET_ROTOR, "SELECT rotor_id FROM datasets WHERE id = ?1")                                        \
    X(JOB_RELEASE, "UPDATE jobs SET lease_expires = 0, updated_at = " DB_NOW                               \
                   " WHERE id = ?1 AND state = 'running' AND lease_owner = ?2")                            \
    X(JOB_STATE, "SELECT state FROM jobs WHERE id = ?1")                                                   \
    X(JOB_CANCEL_QUEUED, "UPDATE jobs SET state = 'cancelled', finished_at = " DB_NOW ", "                 \
                         "updated_at = " DB_NOW " WHERE id = ?1 AND state = 'queued'")                     \
    X(JOB_CANCEL_RUNNING,                                                                                  \
      "UPDATE jobs SET cancel_requested = 1, updated_at = " DB_NOW " WHERE id = ?1 AND state = 'running'") \
    X(JOB_GET, "SELECT " DB_JOB_COLS " FROM jobs WHERE id = ?1")                                           \
    X(JOB_LIST_ALL, "SELECT " DB_JOB_COLS_LIST " FROM jobs ORDER BY id DESC LIMIT ?1 OFFSET ?2")           \
    X(JOB_LIST_STATE, "SELECT " DB_JOB_COLS_LIST " FROM jobs WHERE state = ?3 "                            \
                      "ORDER BY id DESC LIMIT ?1 OFFSET ?2")                                               \
    /* Campaigns: the parent runs under DB_CAMPAIGN_OWNER with a lease that never lapses. */               \
    X(JOB_INSERT_CHILD, "INSERT INTO jobs(kind, state, request_json, parent_id) "                          \
                        "VALUES (?1, 'queued', ?2, ?3) RETURNING id")                                      \
    X(JOB_PARENT_START, "UPDATE jobs SET state = 'running', lease_owner = ?2, lease_expires = ?3, "        \
                        "started_at = " DB_NOW ", updated_at = " DB_NOW " WHERE id = ?1")                  \
    X(JOB_CHILDREN, "SELECT " DB_JOB_COLS_LIST " FROM jobs WHERE parent_id = ?1 ORDER BY id")              \
    X(JOB_CANCEL_CHILDREN_QUEUED, "UPDATE jobs SET state = 'cancelled', finished_at = " DB_NOW ", "        \
                                  "updated_at = " DB_NOW " WHERE parent_id = ?1 AND state = 'queued'")     \
    X(JOB_CANCEL_CHILDREN_RUNNING, "UPDATE jobs SET cancel_requested = 1, "                                \
                                   "updated_at = " DB_NOW " WHERE parent_id = ?1 AND state = 'running'")   \
    X(JOB_CANCEL_PARENT, "UPDATE jobs SET state = 'cancelled', error = 'cancelled by request', "           \
                         "finished_at = " DB_NOW ", lease_owner = NULL, lease_expires = NULL, "            \
                         "updated_at = " DB_NOW " WHERE id = ?1 AND state = 'running' "                    \
                         "AND lease_owner = ?2")                                                           \
    X(JOB_COUNT_ALL, "SELECT count(*) FROM jobs")                                                          \
    X(JOB_COUNT_STATE, "SELECT count(*) FROM jobs WHERE state = ?1")                                       \
    X(HEMI_PUT, "INSERT INTO hemispheres(name, format, mu, mach_hover, ct, lambda, radius_m, "             \
                "nphi, ntheta, nfreq, condition_json, meta_json, levels_json) VALUES (?1, ?2, ?3, "        \
                "?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)")                                             \
    X(HEMI_GET, "SELECT " DB_HEMI_COLS ", levels_json FROM hemispheres WHERE id = ?1")                     \
    X(HEMI_LIST, "SELECT " DB_HEMI_COLS ", NULL FROM hemispheres ORDER BY id DESC "                        \
                 "LIMIT ?1 OFFSET ?2")

#endif
