#!/bin/sh
# test_replicas_pg.sh — two frame-server replicas (--role all) on one real
# PostgreSQL store (a throwaway server, tests/support/pg.sh):
#   1. the same Idempotency-Key sent to both replicas at once gives one job;
#   2. SSE: GET /jobs/{id}/events on the replica that does not run the job
#      streams its progress to the end;
#   3. kill -9 of the replica running a job: after the lease (--job-lease 3)
#      the other replica claims it (attempts 2; the job had a checkpoint in
#      the store) and runs it to succeeded; one model for that job (nothing
#      run twice to completion). Prints the takeover time.
# Run from the repository root after make programs.
set -u
if [ -z "${FRAME_TEST_DB:-}" ]; then exec sh tests/support/pg.sh sh "$0"; fi
BUILD=${FRAME_BUILD:-build}
SERVER=$BUILD/frame-server
fail=0
pass() { echo "  ok: $*"; }
bad() { echo "  FAIL: $*"; fail=1; }
for t in curl jq psql; do command -v $t >/dev/null 2>&1 || { echo "FAIL: needs $t"; exit 1; }; done
[ -x "$SERVER" ] || { echo "FAIL: $SERVER not built (make programs)"; exit 1; }
W=$(mktemp -d /tmp/frame-replicas-XXXXXX)
R1_PID= R2_PID=
cleanup() {
  for p in $R1_PID $R2_PID; do kill "$p" 2>/dev/null; done
  for p in $R1_PID $R2_PID; do
    i=0
    while kill -0 "$p" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
    kill -9 "$p" 2>/dev/null
  done
  rm -rf "$W"
}
trap cleanup EXIT
sql() { psql "$FRAME_TEST_DB" -qAt -c "$1"; }
now() { date +%s.%N; }

start() { # name: a replica on a free port; sets NAME_PID, NAME_URL
  "$SERVER" --port 0 --db "$FRAME_TEST_DB" --seed 0 --web "" --quiet 1 --job-lease 3 --workers 1 \
    --compute-threads 1 >"$W/$1.out" 2>"$W/$1.log" &
  eval "$1_PID=$!"
  port= i=0
  while [ $i -lt 300 ] && [ -z "$port" ]; do
    port=$(sed -n 's/^listening on http:\/\/[0-9.]*:\([0-9]*\).*/\1/p' "$W/$1.out" 2>/dev/null | head -1)
    [ -n "$port" ] && break
    sleep 0.1; i=$((i + 1))
  done
  [ -n "$port" ] || { echo "FAIL: $1 did not start"; cat "$W/$1.log"; exit 1; }
  eval "$1_URL=http://127.0.0.1:$port"
}
start R1
start R2
echo "  replicas: R1 $R1_URL (pid $R1_PID), R2 $R2_URL (pid $R2_PID) on $FRAME_TEST_DB"
ds=$(curl -s "$R1_URL/datasets" -H 'Content-Type: application/json' --data-binary @examples/dataset.json | jq -r .id)
[ "$ds" -gt 0 ] 2>/dev/null || { echo "FAIL: no dataset"; exit 1; }

echo "check: one Idempotency-Key on both replicas at once -> one job"
small="{\"dataset_id\":$ds,\"seed\":3,\"search\":[\"gamma0\"],\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false}}"
pids=
for r in 1 2 1 2; do
  url=$R1_URL; [ $r = 2 ] && url=$R2_URL
  curl -s "$url/identify" -H 'Idempotency-Key: twin-replicas-1' -d "$small" >>"$W/idem" &
  pids="$pids $!"
done
for p in $pids; do wait "$p"; done # not a bare wait: the replicas are children too
ids=$(jq -r .job_id "$W/idem" | sort -u | tr '\n' ' ')
rows=$(sql "SELECT count(*) FROM jobs WHERE idempotency_key = 'twin-replicas-1'")
[ "$(echo $ids | wc -w)" = 1 ] && [ "$rows" = 1 ] && pass "4 concurrent submissions (2 per replica): job $ids, 1 row" ||
  bad "job ids '$ids', $rows rows for the key"

# a job long enough to be killed in the middle: many short generations
long="{\"dataset_id\":$ds,\"seed\":11,\"search\":[\"gamma0\"],\"swarm\":{\"particles\":6,\"iterations\":60,\"refine\":false}}"
job=$(curl -s "$R1_URL/identify" -d "$long" | jq -r .job_id)
[ "$job" -gt 0 ] 2>/dev/null || { echo "FAIL: no long job"; exit 1; }
owner=
i=0
while [ $i -lt 200 ]; do # until it runs and has a checkpoint
  owner=$(sql "SELECT lease_owner FROM jobs WHERE id = $job AND state = 'running' AND checkpoint IS NOT NULL AND iteration >= 2")
  [ -n "$owner" ] && break
  sleep 0.1; i=$((i + 1))
done
[ -n "$owner" ] || { echo "FAIL: job $job never ran with a checkpoint"; sql "SELECT state, iteration, error FROM jobs WHERE id = $job"; exit 1; }
opid=$(echo "$owner" | cut -d: -f2)
if [ "$opid" = "$R1_PID" ]; then victim=R1 vpid=$R1_PID other=$R2_URL; else victim=R2 vpid=$R2_PID other=$R1_URL; fi
[ "$opid" = "$R1_PID" ] || [ "$opid" = "$R2_PID" ] || bad "owner $owner is neither replica"
echo "check: SSE on the replica that does not run job $job"
curl -sN --max-time 120 "$other/jobs/$job/events" >"$W/sse" 2>/dev/null &
SSE_PID=$!

echo "check: kill -9 of $victim (pid $vpid), which runs job $job ($owner)"
it0=$(sql "SELECT iteration FROM jobs WHERE id = $job")
kill -9 "$vpid"
t0=$(now)
eval "${victim}_PID="
new=
while [ "$(echo "$(now) - $t0 < 60" | bc)" = 1 ]; do
  new=$(sql "SELECT lease_owner || ' ' || attempts FROM jobs WHERE id = $job AND state = 'running' AND lease_owner <> '$owner'")
  [ -n "$new" ] && break
  st=$(sql "SELECT state FROM jobs WHERE id = $job")
  [ "$st" = running ] || break
  sleep 0.05
done
t1=$(now)
takeover=$(echo "$t1 - $t0" | bc)
if [ -n "$new" ]; then
  pass "taken over by ${new% *} after $(printf '%.2f' "$takeover") s (lease 3 s, worker poll 2 s), attempts ${new#* }"
  [ "${new#* }" = 2 ] || bad "attempts ${new#* }, expected 2"
else
  bad "no other replica took job $job up ($(sql "SELECT state, lease_owner FROM jobs WHERE id = $job"))"
fi
i=0
while [ $i -lt 1200 ]; do
  st=$(sql "SELECT state FROM jobs WHERE id = $job")
  case $st in queued|running) sleep 0.1 ;; *) break ;; esac
  i=$((i + 1))
done
[ "$st" = succeeded ] && pass "job $job succeeded on the survivor (iteration $it0 when killed)" || bad "job $job ended $st"
models=$(sql "SELECT count(*) FROM jobs j JOIN models m ON m.id = j.model_id WHERE j.id = $job")
[ "$models" = 1 ] && pass "one model for job $job" || bad "$models models for job $job"
wait $SSE_PID 2>/dev/null
nev=$(grep -c '^data:' "$W/sse")
grep -q '^event: end' "$W/sse" && [ "$nev" -ge 2 ] &&
  pass "SSE from the other replica: $nev events, through the takeover, to event end" ||
  bad "SSE stream: $nev data lines, end: $(grep -c '^event: end' "$W/sse")"

[ $fail = 0 ] && echo "PASS: two replicas on PostgreSQL" || { echo "FAIL: two replicas on PostgreSQL"; tail -3 "$W"/*.log; }
exit $fail
