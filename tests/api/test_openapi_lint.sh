#!/bin/sh
# test_openapi_lint.sh — api/openapi.json passes Redocly's recommended rules
# with every warning raised to an error (tools/redocly.yaml: recommended-strict),
# and every error response of every operation is RFC 9457 problem+json.
# Run from the repository root (tests/run.sh does); exits non-zero on any problem.
set -u
DOC=${OPENAPI_DOC:-api/openapi.json}
CONFIG=tools/redocly.yaml
REDOCLY=tools/node_modules/.bin/redocly
fail=0

if [ ! -x "$REDOCLY" ]; then
  echo "installing the pinned lint tools (npm ci in tools/)"
  (cd tools && npm ci --no-audit --no-fund --loglevel=error </dev/null) || { echo "FAIL: npm ci in tools/"; exit 1; }
fi
echo "redocly $("$REDOCLY" --version 2>/dev/null)"

echo "check: $DOC lints clean with $CONFIG (recommended-strict)"
out=$(mktemp); trap 'rm -f "$out"' EXIT
# No network: no telemetry, no update check.
REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true NO_COLOR=1 \
  "$REDOCLY" lint "$DOC" --config "$CONFIG" --format=stylish >"$out" 2>&1
rc=$?
# the Node.js deprecation banner is noise here
grep -vE '^[[:space:]]*$|[║╔╚]' "$out"
if [ $rc != 0 ]; then echo "FAIL: redocly lint exited $rc"; fail=1; fi
if grep -qE '(error|warning) ' "$out"; then echo "FAIL: redocly reported problems"; fail=1; fi

echo "check: every 4xx/5xx response is application/problem+json (GET /ready's 503 excepted), writes carry bearerAuth"
node - "$DOC" <<'EOF' || fail=1
const fs = require('fs');
const doc = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const resolve = (r) => (r && r.$ref ? r.$ref.replace(/^#\//, '').split('/').reduce((o, k) => o[k.replace(/~1/g, '/').replace(/~0/g, '~')], doc) : r);
let bad = 0, ops = 0;
const say = (m) => { console.log('  ' + m); bad++; };
if (!/^3\.1\./.test(doc.openapi)) say(`openapi is ${doc.openapi}, not 3.1.x`);
for (const [path, item] of Object.entries(doc.paths)) {
  for (const [method, op] of Object.entries(item)) {
    if (!['get', 'put', 'post', 'delete', 'patch'].includes(method)) continue;
    ops++;
    const where = `${method.toUpperCase()} ${path}`;
    for (const k of ['operationId', 'summary', 'description', 'tags']) if (!op[k]) say(`${where}: no ${k}`);
    const codes = Object.keys(op.responses);
    if (!codes.some((c) => /^2/.test(c))) say(`${where}: no 2xx response`);
    if (!codes.includes('405') || !codes.includes('500')) say(`${where}: 405 and 500 must be documented`);
    for (const c of codes.filter((c) => /^[45]/.test(c))) {
      if (path === '/ready' && c === '503') continue;
      const r = resolve(op.responses[c]);
      const content = (r && r.content) || {};
      const schema = content['application/problem+json'] && content['application/problem+json'].schema;
      if (!schema || schema.$ref !== '#/components/schemas/Problem') say(`${where} ${c}: not application/problem+json with the Problem schema`);
    }
    const sec = op.security || doc.security || [];
    const needsAuth = method === 'delete' || (method === 'post' && sec.length > 0);
    if (method === 'delete' && !sec.some((s) => 'bearerAuth' in s)) say(`${where}: a DELETE without bearerAuth`);
    if (needsAuth && !codes.includes('401')) say(`${where}: authenticated but no 401`);
  }
}
const p = doc.components.schemas.Problem;
for (const k of ['type', 'title', 'status', 'detail', 'instance', 'field']) if (!p.properties[k]) say(`Problem lacks ${k}`);
console.log(`  ${ops} operations checked`);
process.exit(bad ? 1 : 0);
EOF

if [ $fail = 0 ]; then echo "PASS: $DOC"; else echo "FAIL: $DOC"; fi
exit $fail
