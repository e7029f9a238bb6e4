#!/bin/sh
# test_campaign_pg.sh — identification campaigns (api/campaign.h) across
# frame-server replicas on one real PostgreSQL store (tests/support/pg.sh).
# The dataset: examples/dataset.json's condition copied to 6 conditions with
# distinct advance ratios; a cheap swarm (1 searched parameter), one worker
# and one compute thread per replica, so one replica uses one core.
#   1. one replica (R1): a campaign of 6 conditions -> one parent, 6 children,
#      all run by R1, one model of 6 points written once; wall time T1;
#   2. R2 joins (and R3, --role api, no workers): the same campaign again ->
#      both R1 and R2 ran children (jobs.claimed_by), one model of 6 points
#      in the dataset's condition order; wall time T2; SSE of the parent from
#      R3 (which runs nothing) streams progress events to event end;
#   3. LISTEN/NOTIFY: a job whose progress the test writes into the store
#      (20 steps in 2 s): R3's event stream sends >= 15 progress events and
#      the end within 0.6 s (its fallback poll is 1 s: polling alone gives
#      at most about 3);
#   4. kill -9 of the replica running a child (with a checkpoint) mid-campaign:
#      after the lease (--job-lease 3) the other replica takes that child up
#      (attempts 2) and the campaign ends succeeded; every child succeeded
#      exactly once, one model of 6 points. Prints T1, T2, T1/T2 and the
#      takeover time (figures only: no pass/fail on speed).
# Run from the repository root after make programs.
set -u
if [ -z "${FRAME_TEST_DB:-}" ]; then exec sh tests/support/pg.sh sh "$0"; fi
BUILD=${FRAME_BUILD:-build}
SERVER=$BUILD/frame-server
fail=0
pass() { echo "  ok: $*"; }
bad() { echo "  FAIL: $*"; fail=1; }
for t in curl jq psql bc; do command -v $t >/dev/null 2>&1 || { echo "FAIL: needs $t"; exit 1; }; done
[ -x "$SERVER" ] || { echo "FAIL: $SERVER not built (make programs)"; exit 1; }
W=$(mktemp -d /tmp/frame-campaign-XXXXXX)
R1_PID= R2_PID= R3_PID=
cleanup() {
  for p in $R1_PID $R2_PID $R3_PID; do kill "$p" 2>/dev/null; done
  for p in $R1_PID $R2_PID $R3_PID; do
    i=0
    while kill -0 "$p" 2>/dev/null && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
    kill -9 "$p" 2>/dev/null
  done
  rm -rf "$W"
}
trap cleanup EXIT
sql() { psql "$FRAME_TEST_DB" -qAt -c "$1"; }
now() { date +%s.%N; }

start() { # name [role] [uri]: a replica on a free port; sets NAME_PID, NAME_URL
  "$SERVER" --port 0 --db "${3:-$FRAME_TEST_DB}" --seed 0 --web "" --quiet 1 --job-lease 3 --workers 1 \
    --compute-threads 1 --role "${2:-all}" >"$W/$1.out" 2>"$W/$1.log" &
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
wait_end() { # job [url]: until the job is final; prints its state
  i=0
  while [ $i -lt 1200 ]; do
    st=$(sql "SELECT state FROM jobs WHERE id = $1")
    case $st in queued|running) sleep 0.1 ;; *) break ;; esac
    i=$((i + 1))
  done
  echo "$st"
}
check_model() { # job label: one model with the 6 conditions in order, written once
  n=$(sql "SELECT count(*) FROM models m JOIN jobs j ON j.model_id = m.id WHERE j.id = $1")
  pts=$(sql "SELECT string_agg(p.label, ',' ORDER BY p.id) FROM model_points p JOIN jobs j ON j.model_id = p.model_id WHERE j.id = $1")
  [ "$n" = 1 ] && [ "$pts" = "c0,c1,c2,c3,c4,c5" ] && pass "$2: one model, points $pts" || bad "$2: $n models, points '$pts'"
  kids=$(sql "SELECT count(*) FROM jobs WHERE parent_id = $1 AND state = 'succeeded' AND model_id IS NULL")
  [ "$kids" = 6 ] && pass "$2: 6 children succeeded, none wrote a model of its own" || bad "$2: $kids children succeeded without a model"
}
campaign() { # url seed iterations: submits a campaign; prints the parent's id
  curl -s "$1/identify" -d "{\"dataset_id\":$ds,\"seed\":$2,\"search\":[\"gamma0\"],\"campaign\":true,\
\"swarm\":{\"particles\":6,\"iterations\":$3,\"refine\":false}}" | jq -r .job_id
}

start R1
jq '.name = "campaign-6" | .conditions = [range(6) as $i | .conditions[0] | .label = "c\($i)" |
    .condition.mu = (0.10 + 0.02 * $i)]' examples/dataset.json >"$W/ds6.json"
ds=$(curl -s "$R1_URL/datasets" -H 'Content-Type: application/json' --data-binary @"$W/ds6.json" | jq -r .id)
[ "$ds" -gt 0 ] 2>/dev/null || { echo "FAIL: no dataset"; exit 1; }

echo "check: a campaign of 6 conditions on one replica"
models0=$(sql "SELECT count(*) FROM models")
t0=$(now)
p1=$(campaign "$R1_URL" 3 20)
[ "$p1" -gt 0 ] 2>/dev/null || { echo "FAIL: no campaign job"; exit 1; }
st=$(wait_end "$p1")
T1=$(echo "$(now) - $t0" | bc)
[ "$st" = succeeded ] && pass "campaign $p1 succeeded on R1 alone" || bad "campaign $p1 ended $st"
check_model "$p1" "one replica"
[ "$(sql "SELECT count(*) FROM models") " = "$((models0 + 1)) " ] && pass "one model more in the store" || bad "models $models0 -> $(sql "SELECT count(*) FROM models")"
by=$(sql "SELECT count(DISTINCT claimed_by) FROM jobs WHERE parent_id = $p1")
[ "$by" = 1 ] && pass "every child claimed by R1's worker" || bad "$by claimants on one replica"

start R2
start R3 api "$FRAME_TEST_DB&password=s3cret-pw" # trust authentication: the password is only carried
echo "check: /health shows the back-end and host/dbname, not the user or the password"
h=$(curl -s "$R3_URL/health" | jq -c .database)
case $h in
  *s3cret*|*user=*|*frame-pg-*) bad "/health database: $h" ;;
  *'"backend":"postgresql"'*'"path":"local/frame"'*) pass "/health database: $h" ;;
  *) bad "/health database: $h" ;;
esac
echo "  replicas: R1 $R1_URL (pid $R1_PID), R2 $R2_URL (pid $R2_PID), R3 (api only) $R3_URL"
echo "check: the same campaign on two replicas, SSE from the api-only replica"
t0=$(now)
p2=$(campaign "$R3_URL" 4 20)
[ "$p2" -gt 0 ] 2>/dev/null || { echo "FAIL: no campaign job on R3"; exit 1; }
curl -sN --max-time 60 "$R3_URL/jobs/$p2/events" >"$W/sse" 2>/dev/null &
SSE_PID=$!
st=$(wait_end "$p2")
T2=$(echo "$(now) - $t0" | bc)
[ "$st" = succeeded ] && pass "campaign $p2 succeeded" || bad "campaign $p2 ended $st"
check_model "$p2" "two replicas"
r1=$(sql "SELECT count(*) FROM jobs WHERE parent_id = $p2 AND claimed_by LIKE '%:$R1_PID:%'")
r2=$(sql "SELECT count(*) FROM jobs WHERE parent_id = $p2 AND claimed_by LIKE '%:$R2_PID:%'")
[ "$r1" -ge 1 ] && [ "$r2" -ge 1 ] && [ $((r1 + r2)) = 6 ] && pass "children run by R1: $r1, by R2: $r2" ||
  bad "children run by R1: $r1, by R2: $r2"
view=$(curl -s "$R3_URL/jobs/$p2" | jq -c '.campaign | {children, succeeded, n: (.claimed_by | length)}')
[ "$view" = '{"children":6,"succeeded":6,"n":2}' ] && pass "GET /jobs/$p2 on R3: $view" || bad "GET /jobs/$p2: $view"
wait $SSE_PID 2>/dev/null
nprog=$(grep -c '^event: progress' "$W/sse")
grep -q '^event: end' "$W/sse" && [ "$nprog" -ge 2 ] &&
  pass "SSE from R3 (no workers): $nprog progress events, then end ($(grep '^data:' "$W/sse" | tail -1 | cut -c7- | jq -r .state))" ||
  bad "SSE stream: $nprog progress events, end: $(grep -c '^event: end' "$W/sse")"

echo "check: LISTEN/NOTIFY: SSE on R3 follows changes written to the store, faster than its 1 s fallback poll"
# a job nobody runs (its lease never lapses): the test writes its progress itself, 20 steps 0.1 s apart
nj=$(sql "INSERT INTO jobs(kind, state, request_json, lease_owner, lease_expires, started_at) VALUES ('process', 'running', '{}', 'test:0:0', 1e15, 'now') RETURNING id")
curl -sN --max-time 30 "$R3_URL/jobs/$nj/events" 2>/dev/null | while IFS= read -r line; do echo "$(now) $line"; done >"$W/sse-n" &
SSEN_PID=$!
sleep 0.5
k=1
while [ $k -le 20 ]; do sql "UPDATE jobs SET iteration = $k, progress = $k / 21.0 WHERE id = $nj"; sleep 0.1; k=$((k + 1)); done
tend=$(now)
sql "UPDATE jobs SET state = 'succeeded', progress = 1, lease_owner = NULL, lease_expires = NULL, finished_at = 'now' WHERE id = $nj"
wait $SSEN_PID 2>/dev/null
nn=$(grep -c ' event: progress' "$W/sse-n")
te=$(grep ' event: end' "$W/sse-n" | head -1 | cut -d' ' -f1)
lat=$(echo "${te:-0} - $tend" | bc)
[ "$nn" -ge 15 ] && [ -n "$te" ] && [ "$(echo "$lat < 0.6" | bc)" = 1 ] &&
  pass "$nn progress events for 20 writes in 2 s; the end event $(printf '%.3f' "$lat") s after the last write" ||
  bad "$nn progress events for 20 writes, end after ${lat} s (polling alone: at most ~3, end within 1 s)"

echo "check: kill -9 of a replica mid-campaign"
p3=$(campaign "$R1_URL" 5 16)
owner= i=0
while [ $i -lt 300 ]; do # a child running with a checkpoint, and at least one child still queued
  owner=$(sql "SELECT lease_owner || ' ' || id FROM jobs WHERE parent_id = $p3 AND state = 'running' AND checkpoint IS NOT NULL AND iteration >= 2 ORDER BY id LIMIT 1")
  [ -n "$owner" ] && break
  sleep 0.05; i=$((i + 1))
done
[ -n "$owner" ] || { echo "FAIL: no child of $p3 ran with a checkpoint"; exit 1; }
child=${owner#* } owner=${owner% *}
opid=$(echo "$owner" | cut -d: -f2)
if [ "$opid" = "$R1_PID" ]; then victim=R1 vpid=$R1_PID; else victim=R2 vpid=$R2_PID; fi
kill -9 "$vpid"
t0=$(now)
eval "${victim}_PID="
new=
while [ "$(echo "$(now) - $t0 < 30" | bc)" = 1 ]; do
  new=$(sql "SELECT lease_owner || ' ' || attempts FROM jobs WHERE id = $child AND lease_owner <> '$owner' AND state = 'running'")
  [ -n "$new" ] && break
  [ "$(sql "SELECT state FROM jobs WHERE id = $child")" = running ] || break
  sleep 0.05
done
takeover=$(echo "$(now) - $t0" | bc)
[ -n "$new" ] && [ "${new#* }" = 2 ] &&
  pass "child $child of $victim taken up by ${new% *} after $(printf '%.2f' "$takeover") s (lease 3 s), attempts 2" ||
  bad "child $child not taken up: '$new' ($(sql "SELECT state, lease_owner, attempts FROM jobs WHERE id = $child"))"
st=$(wait_end "$p3")
[ "$st" = succeeded ] && pass "campaign $p3 succeeded on the survivor" || bad "campaign $p3 ended $st ($(sql "SELECT error FROM jobs WHERE id = $p3"))"
check_model "$p3" "after the kill"
once=$(sql "SELECT count(*) FROM jobs WHERE parent_id = $p3 AND state = 'succeeded' AND finished_at IS NOT NULL")
att=$(sql "SELECT attempts FROM jobs WHERE id = $child")
[ "$once" = 6 ] && [ "$att" = 2 ] && pass "6 children ended once each; the killed one took 2 claims" || bad "$once children ended, attempts $att"

ratio=$(echo "scale=2; $T1 / $T2" | bc)
printf '  campaign of 6 conditions: one replica %.1f s, two replicas %.1f s, ratio %s\n' "$T1" "$T2" "$ratio"
echo "  (each replica: 1 worker, 1 compute thread; the machine's 2 cores are shared by both replicas"
echo "   and PostgreSQL, so a ratio near 2 is the two replicas working in parallel, not more cores)"
printf '  lease takeover after kill -9: %.2f s (lease 3 s, idle workers poll every 2 s)\n' "$takeover"
[ $fail = 0 ] && echo "PASS: campaigns across replicas on PostgreSQL" || { echo "FAIL: campaigns across replicas"; tail -3 "$W"/*.log; }
exit $fail
