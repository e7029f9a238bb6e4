#!/bin/sh
# test_roles.sh — --role api|worker on one store: an api replica accepts a job
# and runs none (the job stays queued past several worker poll periods), a
# worker replica on the same store serves only /health and /ready (404
# elsewhere) and runs the job to success, after which the api replica serves
# the model the worker made. An unknown role is refused (exit 2). The store is
# a SQLite file in a temp folder, or FRAME_TEST_DB (postgresql://..., see
# tests/server/test_roles_pg.sh). Run from the repository root.
set -u
BUILD=${FRAME_BUILD:-build}
SERVER=$BUILD/frame-server
fail=0
pass() { echo "  ok: $*"; }
bad() { echo "  FAIL: $*"; fail=1; }
for t in curl jq; do command -v $t >/dev/null 2>&1 || { echo "FAIL: needs $t"; exit 1; }; done
[ -x "$SERVER" ] || { echo "FAIL: $SERVER not built (make programs)"; exit 1; }

W=$(mktemp -d /tmp/frame-roles-XXXXXX)
DB=${FRAME_TEST_DB:-$W/frame.db}
API_PID= WORKER_PID=
cleanup() {
  for p in $API_PID $WORKER_PID; do kill "$p" 2>/dev/null; done
  for p in $API_PID $WORKER_PID; do
    i=0
    while kill -0 "$p" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
    kill -9 "$p" 2>/dev/null
  done
  rm -rf "$W"
}
trap cleanup EXIT

# start NAME ARGS...: frame-server on a free port; sets PORT and NAME_PID
start() {
  name=$1; shift
  "$SERVER" --port 0 --db "$DB" --seed 0 --web "" --quiet 1 --job-lease 5 "$@" >"$W/$name.out" 2>"$W/$name.log" &
  eval "${name}_PID=$!"
  PORT= i=0
  while [ $i -lt 300 ] && [ -z "$PORT" ]; do
    PORT=$(sed -n 's/^listening on http:\/\/[0-9.]*:\([0-9]*\).*/\1/p' "$W/$name.out" 2>/dev/null | head -1)
    [ -n "$PORT" ] && break
    sleep 0.1; i=$((i + 1))
  done
  [ -n "$PORT" ] || { echo "FAIL: $name did not start"; cat "$W/$name.log"; exit 1; }
}
code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }

echo "check: an unknown role is refused"
"$SERVER" --role both --db "$W/x.db" >"$W/bad.out" 2>&1
rc=$?
[ $rc = 2 ] && grep -q 'expected all, api or worker' "$W/bad.out" && pass "--role both: exit 2, says why" ||
  bad "--role both: exit $rc ($(cat "$W/bad.out"))"

echo "check: the api replica accepts a job and runs none ($DB)"
start API --role api --workers 2
A=http://127.0.0.1:$PORT
ds=$(curl -s "$A/datasets" -H 'Content-Type: application/json' --data-binary @examples/dataset.json | jq -r .id)
[ "$ds" -gt 0 ] 2>/dev/null && pass "POST /datasets on the api replica: dataset $ds" || bad "no dataset ($ds)"
body="{\"dataset_id\":$ds,\"seed\":5,\"search\":[\"gamma0\"],\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false}}"
job=$(curl -s "$A/identify" -d "$body" | jq -r .job_id)
[ "$job" -gt 0 ] 2>/dev/null && pass "POST /identify: job $job accepted" || bad "no job ($job)"
sleep 5 # a worker polls every 2 s: two and a half periods
state=$(curl -s "$A/jobs/$job" | jq -r .state)
[ "$state" = queued ] && pass "after 5 s the job is still queued (no worker in the api replica)" ||
  bad "job state $state after 5 s on an api-only replica"
[ "$(code "$A/health")" = 200 ] && pass "api replica: /health 200" || bad "api replica /health"

echo "check: a worker replica on the same store"
start WORKER --role worker --workers 1
Wk=http://127.0.0.1:$PORT
[ "$(code "$Wk/health")" = 200 ] && pass "worker: /health 200" || bad "worker /health $(code "$Wk/health")"
[ "$(code "$Wk/ready")" = 200 ] && pass "worker: /ready 200" || bad "worker /ready $(code "$Wk/ready")"
c=$(code "$Wk/jobs/$job")
[ "$c" = 404 ] && pass "worker: GET /jobs/$job 404 (serves only /health, /ready)" || bad "worker /jobs: $c"
c=$(code "$Wk/identify" -d "$body")
[ "$c" = 404 ] && pass "worker: POST /identify 404" || bad "worker POST /identify: $c"
c=$(code "$Wk/")
[ "$c" = 404 ] && pass "worker: no web UI (404 at /)" || bad "worker /: $c"

t0=$(date +%s)
state=queued
while [ $(( $(date +%s) - t0 )) -lt 180 ]; do
  state=$(curl -s "$A/jobs/$job" | jq -r .state)
  case $state in queued|running) sleep 0.5 ;; *) break ;; esac
done
[ "$state" = succeeded ] && pass "the worker ran job $job to succeeded in $(( $(date +%s) - t0 )) s (seen on the api replica)" ||
  bad "job $job ended $state"
model=$(curl -s "$A/jobs/$job" | jq -r .model_id)
[ "$(code "$A/models/$model")" = 200 ] && pass "the api replica serves model $model the worker stored" ||
  bad "model $model not served by the api replica"

[ $fail = 0 ] && echo "PASS: --role api|worker" || { echo "FAIL: --role api|worker"; tail -5 "$W"/*.log; }
exit $fail
