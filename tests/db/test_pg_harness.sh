#!/bin/sh
# test_pg_harness.sh — tests/support/pg.sh starts a real PostgreSQL server that
# psql can reach through the URI it prints (create a table, insert, read back),
# and once pg.sh returns nothing of it is left: no postmaster with its data
# folder, no folder. Run from the repository root.
set -u
fail=0
pass() { echo "  ok: $*"; }
bad() { echo "  FAIL: $*"; fail=1; }
command -v psql >/dev/null 2>&1 || { echo "FAIL: no psql (apt-get install postgresql)"; exit 1; }

out=$(mktemp)
trap 'rm -f "$out"' EXIT
# shellcheck disable=SC2016
sh tests/support/pg.sh sh -c '
  psql "$FRAME_TEST_DB" -v ON_ERROR_STOP=1 -qAt \
    -c "CREATE TABLE t (id bigint PRIMARY KEY, x double precision)" \
    -c "INSERT INTO t VALUES (1, 0.1), (2, 0.2)" \
    -c "SELECT count(*), sum(x) FROM t" \
    -c "SELECT current_user, current_database()" || exit 1
  echo "dir=$PG_DIR"
  ls "$PG_DIR"/data/postmaster.pid >/dev/null && echo "pid-present"' >"$out" 2>&1
rc=$?
sed 's/^/  | /' "$out"
[ $rc = 0 ] && pass "pg.sh ran the command (exit 0)" || bad "pg.sh exited $rc"
head -1 "$out" | grep -q '^postgresql:///frame?host=/.*&port=[0-9]*&user=frame$' && pass "prints the URI" ||
  bad "no URI on the first line"
# 0.1 + 0.2 in double precision is 0.30000000000000004; PostgreSQL prints the shortest exact form
grep -qx '2|0.30000000000000004' "$out" && pass "table created, 2 rows, sum exact in float8" || bad "rows not read back"
grep -qx 'frame|frame' "$out" && pass "superuser role and database are 'frame'" || bad "role/database"
grep -qx 'pid-present' "$out" && pass "the server ran from the temp folder" || bad "no postmaster.pid while running"
dir=$(sed -n 's/^dir=//p' "$out")
if [ -n "$dir" ]; then
  [ ! -e "$dir" ] && pass "folder $dir removed" || bad "folder $dir left behind"
  if pgrep -f -- "-D $dir/data" >/dev/null 2>&1; then bad "a postgres of $dir is still running"; else pass "no server left running"; fi
else
  bad "no folder reported"
fi
# a failing command's status comes back, and the server is stopped as well
sh tests/support/pg.sh sh -c 'echo "dir=$PG_DIR"; exit 3' >"$out" 2>&1
rc=$?
dir=$(sed -n 's/^dir=//p' "$out")
[ $rc = 3 ] && pass "exit status of the command (3) returned" || bad "exit status $rc, expected 3"
[ -n "$dir" ] && [ ! -e "$dir" ] && pass "removed after a failing command too" || bad "left $dir after a failure"

[ $fail = 0 ] && echo "PASS: tests/support/pg.sh" || echo "FAIL: tests/support/pg.sh"
exit $fail
