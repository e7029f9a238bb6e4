# server.sh — sourced by the shell tests that talk to a real frame-server the
# way a user does (tests/api/test_readme.sh, test_openapi_examples.sh): a
# throwaway folder laid out like the repository (build, examples, tests, api,
# web linked; an empty var/), and frame-server started in it with its
# defaults — the store var/frame.db, created and seeded with the demo models,
# as `make run` does — on a free port (--port 0, read from its first line).
# Sets REPO, BUILD, W (the folder), PORT, SERVER_PID; fs_stop ends it all.

REPO=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${FRAME_BUILD:-build}
case $BUILD in /*) ;; *) BUILD=$REPO/$BUILD ;; esac

fs_need() {
  for t in "$@"; do
    command -v "$t" >/dev/null 2>&1 || { echo "FAIL: needs $t (tools/packages.deb)"; exit 1; }
  done
  for p in frame-server frame; do
    [ -x "$BUILD/$p" ] || { echo "FAIL: needs $BUILD/$p (make programs)"; exit 1; }
  done
}

fs_start() {
  W=$(mktemp -d /tmp/frame-shelltest-XXXXXX)
  ln -s "$BUILD" "$W/build"
  for d in examples tests api web; do ln -s "$REPO/$d" "$W/$d"; done
  mkdir "$W/var"
  # the defaults, not whatever the caller's environment sets
  for v in $(env | sed -n 's/^\(FRAME_[A-Z_]*\)=.*/\1/p'); do
    case $v in FRAME_BUILD) ;; *) unset "$v" ;; esac
  done
  (cd "$W" && exec build/frame-server --port 0 >"$W/server.out" 2>"$W/server.log") &
  SERVER_PID=$!
  PORT=
  i=0
  while [ $i -lt 300 ] && [ -z "$PORT" ]; do
    PORT=$(sed -n 's/^listening on http:\/\/[0-9.]*:\([0-9]*\).*/\1/p' "$W/server.out" 2>/dev/null | head -1)
    [ -n "$PORT" ] && break
    kill -0 "$SERVER_PID" 2>/dev/null || break
    sleep 0.1
    i=$((i + 1))
  done
  if [ -z "$PORT" ]; then
    echo "FAIL: frame-server did not start"
    cat "$W/server.log"
    fs_stop
    exit 1
  fi
  echo "   frame-server on port $PORT in $W"
}

fs_stop() {
  if [ -n "${SERVER_PID:-}" ]; then
    kill "$SERVER_PID" 2>/dev/null
    i=0
    while kill -0 "$SERVER_PID" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
    kill -9 "$SERVER_PID" 2>/dev/null
    SERVER_PID=
  fi
  [ -n "${W:-}" ] && [ -d "$W" ] && rm -rf "$W"
}
