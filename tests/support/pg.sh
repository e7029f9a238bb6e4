#!/bin/sh
# pg.sh — a throwaway PostgreSQL server for the tests (Debian `postgresql`).
#
#   sh tests/support/pg.sh [command [args...]]
#
# initdb in a new mktemp folder, a free port, the unix socket in that folder
# (no TCP unless PG_TCP=1: then 127.0.0.1 on the same port), `pg_ctl -w
# start`; prints the connection URI on stdout, then runs the command with
# FRAME_TEST_DB (and PG_URI, PG_DIR) set to it and exits with its status.
# Without a command it waits until stdin is closed (or a signal). Either way a
# trap stops the server (pg_ctl -m immediate) and removes the folder, so
# nothing is left running. As root the server runs as `nobody` (initdb
# refuses root); the superuser role is always `frame`, database `frame`,
# local trust authentication (the socket folder is mode 0700).
set -eu

bindir=${PG_BINDIR:-}
if [ -z "$bindir" ]; then
  for d in /usr/lib/postgresql/*/bin; do [ -x "$d/initdb" ] && bindir=$d; done
fi
[ -n "$bindir" ] && [ -x "$bindir/initdb" ] || { echo "pg.sh: no initdb (apt-get install postgresql)" >&2; exit 77; }

dir=$(mktemp -d "${TMPDIR:-/tmp}/frame-pg-XXXXXX")
if [ "$(id -u)" = 0 ]; then
  owner=${PG_USER:-nobody}
  chown "$owner" "$dir"
  as() { runuser -u "$owner" -- "$@"; }
else
  as() { "$@"; }
fi
chmod 700 "$dir"

stop() {
  rc=$?
  trap - EXIT INT TERM HUP
  if [ -f "$dir/data/postmaster.pid" ]; then
    pid=$(head -1 "$dir/data/postmaster.pid")
    as "$bindir/pg_ctl" -D "$dir/data" -m immediate -w stop >/dev/null 2>&1 || true
    # whatever interrupted pg_ctl, the postmaster (and so its children) must not outlive the run
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
  fi
  rm -rf "$dir"
  exit $rc
}
trap stop EXIT
trap 'exit 130' INT TERM HUP

# A free port: bound once by the kernel's choice, then released for the server.
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
as "$bindir/initdb" -D "$dir/data" -U frame --auth=trust -E UTF8 --locale=C.UTF-8 >"$dir/initdb.log" 2>&1 ||
  { cat "$dir/initdb.log" >&2; exit 1; }
listen=''
[ "${PG_TCP:-0}" = 1 ] && listen=127.0.0.1
cat >>"$dir/data/postgresql.conf" <<EOF
listen_addresses = '$listen'
port = $port
unix_socket_directories = '$dir'
unix_socket_permissions = 0700
fsync = off
full_page_writes = off
max_connections = 100
EOF
as "$bindir/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 start >/dev/null ||
  { cat "$dir/server.log" >&2; exit 1; }
as "$bindir/createdb" -h "$dir" -p "$port" -U frame frame

PG_URI="postgresql:///frame?host=$dir&port=$port&user=frame"
FRAME_TEST_DB=$PG_URI
PG_DIR=$dir
export PG_URI FRAME_TEST_DB PG_DIR
echo "$PG_URI"
if [ $# -gt 0 ]; then
  set +e
  "$@"
  exit $?
fi
cat >/dev/null
