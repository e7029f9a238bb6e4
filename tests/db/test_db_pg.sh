#!/bin/sh
# test_db_pg.sh — the db suite (test_store, test_jobs; test_nearest_pg, PostgreSQL against SQLite) a second time, against a
# real PostgreSQL server started for the run by tests/support/pg.sh
# (FRAME_TEST_DB=postgresql://...): the two back-ends pass the same tests,
# except where a test says it checks a SQLite-only feature (pragmas, backup
# by VACUUM INTO), which the PostgreSQL store must refuse with DB_ENOTSUP.
# Run from the repository root after `make tests` (FRAME_BUILD, default build).
set -u
B=${FRAME_BUILD:-build}
for t in test_store test_jobs test_nearest_pg; do
  [ -x "$B/tests/db/$t" ] || { echo "FAIL: $B/tests/db/$t not built (make tests)"; exit 1; }
done
export CMOCKA_MESSAGE_OUTPUT=STDOUT
# shellcheck disable=SC2016
sh tests/support/pg.sh sh -c '
  rc=0
  for t in test_store test_jobs test_nearest_pg; do
    echo "== $t against $FRAME_TEST_DB"
    "$0/tests/db/$t" || rc=1
  done
  exit $rc' "$B"
rc=$?
[ $rc = 0 ] && echo "PASS: the db suite against PostgreSQL" || echo "FAIL: the db suite against PostgreSQL (exit $rc)"
exit $rc
