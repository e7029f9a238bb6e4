#!/bin/sh
# test_dockerfile.sh — docker/Dockerfile lints clean (dockerfile-utils, pinned in
# tools/package.json; warnings count as failures) and builds the way CI does;
# docker/compose.yaml parses and wires the service to it. The image itself is
# not built (no Docker engine needed). Run from the repository root.
set -u
DF=${DOCKERFILE:-docker/Dockerfile}
COMPOSE=${COMPOSE_FILE:-docker/compose.yaml}
LINT=tools/node_modules/.bin/dockerfile-utils
fail=0
pass() { echo "  ok: $*"; }
bad() { echo "  FAIL: $*"; fail=1; }

[ -f "$DF" ] || { echo "FAIL: $DF missing"; exit 1; }
[ -f "$COMPOSE" ] || { echo "FAIL: $COMPOSE missing"; exit 1; }
if [ ! -x "$LINT" ] || [ ! -d tools/node_modules/yaml ]; then
  echo "installing the pinned lint tools (npm ci in tools/)"
  (cd tools && npm ci --no-audit --no-fund --loglevel=error </dev/null) || { echo "FAIL: npm ci in tools/"; exit 1; }
fi

echo "check: $DF lints clean ($("$LINT" --version))"
json=$("$LINT" lint --json "$DF" 2>&1)
rc=$?
printf '%s\n' "$json" | node -e '
let s = ""; process.stdin.on("data", (d) => (s += d)).on("end", () => {
  let list;
  try { list = JSON.parse(s); } catch (e) { console.log("  unparsable linter output: " + s); process.exit(1); }
  for (const p of list) console.log(`  line ${p.instructionLine + 1}: ${p.severity}: ${p.message}`);
  console.log(`  ${list.length} problem(s)`);
  process.exit(list.length ? 1 : 0);
});' || bad "dockerfile-utils reported problems"
[ $rc = 0 ] || bad "dockerfile-utils exited $rc"

# Instructions with their continuation lines joined, comments dropped.
flat=$(mktemp); trap 'rm -f "$flat"' EXIT
sed -e 's/[[:space:]]*#.*$//' -e '/^[[:space:]]*$/d' "$DF" | awk '
  { line = line $0 } /\\$/ { sub(/\\$/, "", line); next } { print line; line = "" }' >"$flat"
stages=$(grep -c '^FROM ' "$flat")
build=$(awk '/^FROM /{n++} n==1' "$flat")
final=$(awk -v last="$stages" '/^FROM /{n++} n==last' "$flat")
has() { printf '%s\n' "$1" | grep -qE -- "$2"; }

echo "check: stages"
[ "$stages" -ge 2 ] && pass "$stages stages" || bad "not multi-stage ($stages FROM)"
has "$build" '^FROM debian:bookworm-slim( AS [a-z]+)?$' && pass "build stage FROM debian:bookworm-slim" || bad "build stage is not FROM debian:bookworm-slim"
has "$final" '^FROM debian:bookworm-slim$' && pass "runtime stage FROM debian:bookworm-slim" || bad "runtime stage is not FROM debian:bookworm-slim"

echo "check: the build stage builds as CI does (.ci/run: make test)"
has "$build" '^RUN .*make all' && pass "make all" || bad "no 'make all' in the build stage"
has "$build" '^RUN .*make test' && pass "make test (RUN_TESTS=1)" || bad "no 'make test' in the build stage"
grep -q 'make test' .ci/run 2>/dev/null && pass ".ci/run runs make test" || bad ".ci/run does not run make test"
deb=$(sed -n '/^[a-z0-9]/p' tools/packages.deb | tr -s ' \n' '\n\n' | grep .)
missing=""
# the build stage installs tools/packages.deb itself, the list install-deps.sh reads
{ has "$build" '^COPY tools/packages.deb ' && has "$build" "apt-get install .*packages.deb" &&
  grep -q 'packages.deb' tools/install-deps.sh; } || missing=" (not from tools/packages.deb)"
has "$build" '^COPY --from=node:(2[0-9])[.-][^ ]* /usr/local/bin/node ' && pass "Node.js >= 20 for the npm tools (bookworm's nodejs is 18; redocly 2.x needs >= 20.19)" || bad "the build stage has no Node.js >= 20 (COPY --from=node:20-…)"
[ -z "$missing" ] && pass "installs every package of tools/install-deps.sh ($(echo $deb | wc -w))" || bad "build stage lacks:$missing"

echo "check: runtime stage"
for p in libmicrohttpd12 libjansson4 libsqlite3-0 libpq5 libcurl4 libgsl27 libfftw3-double3 libqhull-r8.0 ca-certificates curl; do
  has "$final" "[[:space:]]$p([[:space:]]|\$)" || bad "runtime lacks $p"
done
has "$final" 'apt-get install -y --no-install-recommends' && pass "runtime libraries, --no-install-recommends" || bad "runtime apt-get install without --no-install-recommends"
has "$final" 'rm -rf /var/lib/apt/lists' && pass "apt lists removed" || bad "apt lists left in the image"
has "$final" '^RUN .*apt-get install[^&]*-dev([[:space:]]|$)' && bad "runtime stage installs -dev packages"
for f in 'build/frame-server' 'build/frame( |$)' '/web /app/web$' 'api/openapi.json'; do
  has "$final" "^COPY --from=.*$f" || bad "runtime does not copy $f from the build stage"
done
has "$final" '^COPY --from=.*build/frame-server' && pass "copies frame-server, frame, web/, api/openapi.json"
user=$(printf '%s\n' "$final" | sed -n 's/^USER[[:space:]]\{1,\}//p' | tail -1)
case "$user" in
  ''|root|0|root:*|0:*) bad "runtime does not run as a non-root USER (got '${user}')" ;;
  *) pass "USER $user" ;;
esac
has "$final" '^VOLUME (\[ *"/data" *\]|/data)$' && pass "VOLUME /data" || bad "no VOLUME /data"
has "$final" '^EXPOSE 8080(/tcp)?$' && pass "EXPOSE 8080" || bad "no EXPOSE 8080"
has "$final" '^HEALTHCHECK .*CMD .*curl -fsS http://127\.0\.0\.1:8080/health' && pass "HEALTHCHECK curl /health" || bad "no HEALTHCHECK on /health"
has "$final" '^CMD \["/app/frame-server"\]$' && pass 'CMD ["/app/frame-server"]' || bad 'no CMD ["/app/frame-server"]'
for e in 'FRAME_DB=/data/frame.db' 'FRAME_HOST=0.0.0.0' 'FRAME_WEB=/app/web' 'FRAME_OPENAPI=/app/api/openapi.json'; do
  has "$final" "^ENV .*$e" || bad "runtime lacks ENV $e"
done
has "$final" '^ENV .*FRAME_DB=/data/frame.db' && pass "ENV FRAME_DB, FRAME_HOST, FRAME_WEB, FRAME_OPENAPI"

echo "check: $COMPOSE"
node - "$COMPOSE" "$DF" <<'EOF' || fail=1
const fs = require('fs'), path = require('path');
const YAML = require(path.resolve('tools/node_modules/yaml'));
const [file, dockerfile] = process.argv.slice(2);
let doc, bad = 0;
const ok = (m) => console.log('  ok: ' + m);
const no = (m) => { console.log('  FAIL: ' + m); bad++; };
try { doc = YAML.parse(fs.readFileSync(file, 'utf8'), { strict: true, uniqueKeys: true, merge: true }); ok('parses as YAML'); }
catch (e) { no('does not parse: ' + e.message); process.exit(1); }
// the default `docker compose up` starts one service; the profiles' services
// (replicas on PostgreSQL) are checked by tests/docker/test_k8s.sh
const services = Object.entries((doc && doc.services) || {}).filter(([, s]) => !s.profiles);
if (services.length !== 1) no(`expected one service outside profiles, found ${services.length}`);
for (const [name, s] of services) {
  const b = s.build || {};
  const ctx = path.resolve(path.dirname(file), typeof b === 'string' ? b : b.context || '.');
  const df = path.resolve(ctx, (typeof b === 'object' && b.dockerfile) || 'Dockerfile');
  df === path.resolve(dockerfile) ? ok(`${name}: builds ${path.relative('.', df)} with context ${path.relative('.', ctx) || '.'}`) : no(`${name}: builds ${df}, not ${dockerfile}`);
  fs.existsSync(path.join(ctx, 'Makefile')) ? ok(`${name}: the build context is the repository root`) : no(`${name}: build context ${ctx} has no Makefile`);
  const ports = (s.ports || []).map(String);
  ports.some((p) => /^(\d+\.\d+\.\d+\.\d+:)?8080:8080(\/tcp)?$/.test(p)) ? ok(`${name}: port 8080:8080`) : no(`${name}: no port 8080:8080 (${ports})`);
  const vols = (s.volumes || []).map((v) => (typeof v === 'string' ? v : `${v.source}:${v.target}`));
  const data = vols.find((v) => /:\/data(:[a-z]+)?$/.test(v));
  const named = data && data.split(':')[0];
  if (!data) no(`${name}: no volume at /data`);
  else if (!doc.volumes || !(named in doc.volumes)) no(`${name}: volume ${named} is not a declared named volume`);
  else ok(`${name}: named volume ${named}:/data`);
  s.restart === 'unless-stopped' ? ok(`${name}: restart unless-stopped`) : no(`${name}: restart is ${s.restart}`);
  const env = Array.isArray(s.environment)
    ? Object.fromEntries(s.environment.map((e) => [e.split('=')[0], e.split('=').slice(1).join('=')]))
    : s.environment || {};
  const want = { FRAME_DB: '/data/frame.db', FRAME_HOST: '0.0.0.0' };
  for (const [k, v] of Object.entries(want)) if (String(env[k]) !== v) no(`${name}: ${k} is ${env[k]}, expected ${v}`);
  'FRAME_API_KEY' in env ? ok(`${name}: environment (FRAME_API_KEY optional)`) : no(`${name}: FRAME_API_KEY is not passed through`);
}
process.exit(bad ? 1 : 0);
EOF

if [ $fail = 0 ]; then echo "PASS: $DF, $COMPOSE"; else echo "FAIL: $DF, $COMPOSE"; fi
exit $fail
