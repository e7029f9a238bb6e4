#!/bin/sh
# Browser tests of the UI (issue 7): starts frame-server on a free port with a fresh
# database, drives Debian's chromium headless with playwright-core (web/node_modules) through
# tests/web/ui.test.mjs, tests/web/ui19.test.mjs (the defects of issue 19) and then
# tests/web/ui17.test.mjs (the footprint view of issue 17) and tests/web/ui14.test.mjs (levels, loads
# and vortices of issue 14), saves
# screenshots in tests/artifacts/, stops the server.
# Run from the repository root (tests/run.sh does); FRAME_BUILD names the build folder.
set -u
BUILD=${FRAME_BUILD:-build}
CHROMIUM=${FRAME_CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$CHROMIUM" ]; then
  echo "FAIL: $CHROMIUM is missing — the browser tests need Debian's chromium (apt-get install -y chromium; tools/install-deps.sh installs it)"
  exit 1
fi
if [ ! -f web/node_modules/playwright-core/package.json ]; then
  echo "FAIL: web/node_modules/playwright-core is missing — run 'cd web && npm ci' (tools/install-deps.sh does)"
  exit 1
fi
if [ ! -x "$BUILD/frame-server" ]; then
  echo "FAIL: $BUILD/frame-server is not built (make all)"
  exit 1
fi
command -v node >/dev/null 2>&1 || { echo "FAIL: node is missing"; exit 1; }

tmp=$(mktemp -d)
out="$tmp/server.out"
"$BUILD/frame-server" --port 0 --db "$tmp/frame.db" --web web --quiet 1 >"$out" 2>"$tmp/server.err" &
pid=$!
cleanup() {
  kill -TERM "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT INT TERM

url=""
i=0
while [ $i -lt 100 ]; do
  url=$(sed -n 's/^listening on \(http:[^ ]*\).*/\1/p' "$out" | head -1)
  [ -n "$url" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
  i=$((i + 1))
done
if [ -z "$url" ]; then
  echo "FAIL: frame-server did not start"
  cat "$out" "$tmp/server.err"
  exit 1
fi

mkdir -p tests/artifacts
FRAME_CHROMIUM="$CHROMIUM" timeout 300 node tests/web/ui.test.mjs "$url"
rc=$?
FRAME_CHROMIUM="$CHROMIUM" timeout 300 node tests/web/ui19.test.mjs "$url"
rc19=$?
[ $rc = 0 ] && rc=$rc19
FRAME_CHROMIUM="$CHROMIUM" timeout 300 node tests/web/ui17.test.mjs "$url"
rc17=$?
[ $rc = 0 ] && rc=$rc17
FRAME_CHROMIUM="$CHROMIUM" timeout 400 node tests/web/ui14.test.mjs "$url"
rc14=$?
[ $rc = 0 ] && rc=$rc14
[ $rc = 0 ] || { echo "server stderr:"; tail -20 "$tmp/server.err"; }
exit $rc
