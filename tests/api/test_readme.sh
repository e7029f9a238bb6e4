#!/bin/sh
# test_readme.sh — README.md's commands, run as printed (issue 19: the
# walk-through must run): every `curl` and `build/frame` command of its ```sh
# blocks (and the shell assignments that read an id, VAR=$(curl ... | jq ...)),
# in the file's order, against a throwaway frame-server started with its
# defaults in a folder laid out like the repository (tests/support/server.sh:
# a new store var/frame.db seeded with the demo models, as `make run`), with
# localhost:8080 / 127.0.0.1:8080 pointed at its port. Each must answer what
# the README says:
#  - the status: a trailing comment that starts with a status ("# 202, ..."),
#    a printed "# HTTP/1.1 NNN" line, or the "status" of a printed problem
#    document; otherwise 2xx (curl's exit status 0 for the other commands);
#  - a printed answer (comment lines right below the command starting with
#    "# {", "# HTTP/1.1 ..., {" and continued by "#  "): every member with a
#    scalar value must be in the answer with that value;
#  - the fields the trailing comment names, for the commands listed in
#    key_check below;
#  - the offline and the --url `build/frame timehistory` print the same bytes.
# Commands that follow a job (events, wait) are bounded (curl --max-time 20,
# timeout 150 s); the walk-through's identification is the README's quick one
# (8 generations, no refinement), so the whole takes one to two minutes.
# Under the sanitizers (make test-asan: FRAME_BUILD build/debug) every
# computation runs some 6 times slower, so the bounds, which stop a runaway
# and measure nothing, are 4 times longer there: the HART II diagnose with
# confirmation, 18 s in the release build, took more than 120 s under ASan.
# The make commands of the first block are not run (make test is what runs
# this). Needs curl and jq.
set -u
case "${FRAME_BUILD:-build}" in *debug*) slow=4 ;; *) slow=1 ;; esac
. "$(dirname "$0")/../support/server.sh"
fs_need curl jq awk
fs_start
trap fs_stop EXIT INT TERM
mkdir "$W/cmd"

# ---- the commands of the ```sh blocks, one file each ----
awk -v dir="$W/cmd" '
# whether s ends inside quotes (a comment, from a blank and # outside quotes
# to the end of its line, does not count: a quote in it is prose)
function quotes_open(s,   i, c, sq, dq, cm) {
  sq = 0; dq = 0; cm = 0
  for (i = 1; i <= length(s); i++) {
    c = substr(s, i, 1)
    if (c == "\n") cm = 0
    else if (cm) continue
    else if (c == "\047" && !dq) sq = !sq
    else if (c == "\"" && !sq) dq = !dq
    else if (c == "#" && !sq && !dq && (i == 1 || substr(s, i - 1, 1) ~ /[ \t]/)) cm = 1
  }
  return sq || dq
}
# the trailing comment of the command text s (after a blank, outside quotes)
function note_of(s,   i, c, sq, dq, p) {
  sq = 0; dq = 0
  for (i = 1; i <= length(s); i++) {
    c = substr(s, i, 1)
    if (c == "\047" && !dq) sq = !sq
    else if (c == "\"" && !sq) dq = !dq
    else if (c == "#" && !sq && !dq && (i == 1 || substr(s, i - 1, 1) ~ /[ \t]/)) return substr(s, i + 1)
  }
  return ""
}
function finish() {
  n++
  f = sprintf("%s/%03d", dir, n)
  printf "%s\n", cmd > f; close(f)
  printf "%s\n", note_of(cmd) > (f ".note"); close(f ".note")
  printf "" > (f ".ans"); close(f ".ans")
  incmd = 0; last = f; answering = 1
}
/^```/ { if (insh) { insh = 0; answering = 0 } else if ($0 ~ /^```sh/) insh = 1; next }
!insh { next }
incmd {
  cmd = cmd "\n" $0
  if (!quotes_open(cmd) && $0 !~ /\\$/) finish()
  next
}
answering && ($0 ~ /^# (\{|HTTP\/)/ || ($0 ~ /^#  / && got_answer)) {
  printf "%s\n", substr($0, 3) >> (last ".ans"); close(last ".ans"); got_answer = 1; next
}
{ answering = 0; got_answer = 0 }
/^(curl |build\/frame |[A-Z_]+=\$\(curl )/ {
  cmd = $0
  if (quotes_open(cmd) || $0 ~ /\\$/) incmd = 1; else finish()
}
' "$REPO/README.md"

total=$(ls "$W/cmd" | grep -c '^[0-9]*$')
[ "$total" -ge 30 ] || { echo "FAIL: only $total commands found in README.md"; exit 1; }
pass=0
fail=0

ok() { pass=$((pass + 1)); echo "   ok   $1"; }
bad() {
  fail=$((fail + 1))
  echo "   FAIL $1"
  echo "        $(printf '%s' "$2" | head -c 400)"
}

# The fields a command's trailing comment names: a jq test of the body (or a
# shell test of the file), by the command as printed.
key_check() { # $1 command as printed, $2 body file; 0 when it holds
  b=$2
  case "$1" in
    *"localhost:8080/health "*) jq -e '.status == "ok" and .database.schema_version > 0 and .workers > 0' "$b" ;;
    *"localhost:8080/effects "*) jq -e '(.effects | length) > 0' "$b" ;;
    *"localhost:8080/models "*) jq -e '(.models | map(.id)) as $i | ($i | index(1)) != null and ($i | index(2)) != null' "$b" ;;
    *"localhost:8080/models/1 "*) jq -e '.id == 1 and (.points | length) == 4 and .rotor != null' "$b" ;;
    *'"rotor": {"name": "OLS 1/7 scale"'*) jq -e '(.observers | length) == 2 and (.observers[0].pressure_pa | length) == 1024' "$b" ;;
    *'/timehistory'*'"model_id": 1'*) jq -e '.model_id == 1 and .point_id > 0 and (.observers | length) == 1' "$b" ;;
    *'"format": "csv"'*) [ "$(wc -l <"$b")" -ge 10 ] && ! grep -q '^{' "$b" ;;
    *"/datasets -H"*) jq -e '.observers == 9' "$b" ;;
    *"localhost:8080/jobs/1 "*) jq -e '.id == 1 and (.state | type) == "string" and .progress >= 0' "$b" ;;
    *"/jobs/1/events"*) grep -q '^data:' "$b" ;;
    *'models/$MODEL '*) jq -e --argjson m "$MODEL" '.id == $m and .dataset_id == 1 and (.points | length) >= 1' "$b" ;;
    *'models/$MODEL/history'*) jq -e --argjson m "$MODEL" '.model_id == $m and (.versions | length) >= 1' "$b" ;;
    *"localhost:8080/jobs "*) jq -e '(.jobs | length) >= 3' "$b" ;;
    *'"estimator": "rbf"'*) jq -e '.estimator == "rbf" and .flight.atmosphere != null and .loo.db != null' "$b" ;;
    *'"isolate": "ct"'*) jq -e '.isolate == "ct" and .reference != null' "$b" ;;
    *"/models/combine"*) jq -e '.model_id > 2 and (.factors | has("r0") and has("D"))' "$b" ;;
    *'/compare?dataset=1'*) jq -e '.dataset_id == 1 and (.error | type) == "number"' "$b" ;;
    *'/diagnose?dataset=1'*) jq -e '(.candidates | length) > 0' "$b" ;;
    *"-o sphere-"*) f=$(printf '%s' "$1" | sed -n 's/.*-o \(sphere-[a-z]*\.nc\).*/\1/p')
      [ -s "$W/$f" ] && head -c 4 "$W/$f" | grep -q 'CDF\|HDF' ;;
    *"name=run-A"*) jq -e '.id == 1' "$b" ;;
    *"name=run-B"*) jq -e '.id == 2' "$b" ;;
    *'"method": "conventional"'*) jq -e '.method == "conventional" and .metric == "oaspl" and .extrapolated == false
      and (.hemispheres | length) == 2' "$b" ;;
    *"localhost:8080/metrics "*) grep -q '^frame_requests_total' "$b" ;;
    *) true ;;
  esac
}

cd "$W" || exit 1
export PATH
for f in $(ls "$W/cmd" | grep '^[0-9]*$'); do
  printed=$(cat "$W/cmd/$f")
  note=$(cat "$W/cmd/$f.note")
  cmd=$(printf '%s\n' "$printed" | sed "s/localhost:8080/localhost:$PORT/g; s/127\.0\.0\.1:8080/127.0.0.1:$PORT/g")
  label=$(printf '%s' "$printed" | head -1 | cut -c1-110)
  out="$W/cmd/$f.out"
  want=
  case "$note" in " "[1-5][0-9][0-9]*) want=$(printf '%s' "$note" | sed 's/^ \([0-9]*\).*/\1/') ;; esac
  ans=$(cat "$W/cmd/$f.ans")
  http=$(printf '%s' "$ans" | sed -n 's/^HTTP\/1\.1 \([0-9]*\).*/\1/p' | head -1)
  [ -n "$http" ] && want=$http
  json=
  [ -n "$ans" ] && json=$(printf '%s\n' "$ans" | tr '\n' ' ' | sed 's/^[^{]*//')
  if [ -n "$json" ]; then
    printf '%s' "$json" | jq -e . >/dev/null 2>&1 || { bad "$label" "the printed answer is not JSON: $json"; continue; }
    st=$(printf '%s' "$json" | jq -r 'if type == "object" and (.status | type) == "number" then .status else empty end')
    [ -n "$st" ] && want=$st
  fi
  case "$cmd" in
    [A-Z_]*=\$\(*) # VAR=$(curl ... | jq ...): the id the rest uses
      var=${cmd%%=*}
      eval "$cmd" 2>"$out.err"
      val=$(eval "printf '%s' \"\$$var\"")
      case "$val" in
        '' | null | *[!0-9]*) bad "$label" "$var is '$val'" ;;
        *) export "${var?}"; ok "$label ($var=$val)" ;;
      esac
      continue ;;
    curl\ *)
      mt=$((120 * slow))
      case "$cmd" in *"/events"*) mt=20 ;; esac
      timeout $((150 * slow)) sh -c "curl -w '\n@@%{http_code}' --max-time $mt ${cmd#curl }" >"$out" 2>"$out.err"
      rc=$?
      code=$(tail -1 "$out" | sed -n 's/^@@//p')
      sed -i '$d' "$out"
      case "$cmd" in *" -si "* | *" -i "*) sed -i '1,/^\r*$/d' "$out" ;; esac
      case "$cmd" in *"/events"*) [ $rc = 28 ] && rc=0 ;; esac # the stream outlives the bound
      if [ $rc != 0 ]; then bad "$label" "curl exit $rc: $(cat "$out.err")"; continue; fi
      if [ -n "$want" ]; then
        [ "$code" = "$want" ] || { bad "$label" "status $code, README says $want: $(head -c 300 "$out")"; continue; }
      else
        case "$code" in 2??) ;; *) bad "$label" "status $code: $(head -c 300 "$out")"; continue ;; esac
      fi ;;
    *)
      timeout $((150 * slow)) sh -c "$cmd" >"$out" 2>"$out.err" </dev/null
      rc=$?
      [ $rc = 0 ] || { bad "$label" "exit $rc: $(tail -c 300 "$out.err") $(head -c 200 "$out")"; continue; }
      case "$cmd" in *"timehistory < examples/timehistory.json"*) cp "$out" "$W/th.$(printf '%s' "$cmd" | grep -c -- --url)" ;; esac ;;
  esac
  if [ -n "$json" ]; then
    jq -e --argjson e "$json" '. as $g | [$e | to_entries[] | select(.value | type != "object" and type != "array")
      | $g[.key] == .value] | all' "$out" >/dev/null 2>&1 ||
      { bad "$label" "answer $(head -c 300 "$out") is not the printed $json"; continue; }
  fi
  key_check "$printed" "$out" >/dev/null 2>&1 || { bad "$label" "not the fields it names: $(head -c 300 "$out")"; continue; }
  ok "$label"
done

if [ -s "$W/th.0" ] && [ -s "$W/th.1" ] && cmp -s "$W/th.0" "$W/th.1"; then
  ok "build/frame timehistory: the same bytes offline and from the server"
else
  bad "build/frame timehistory" "offline and --url differ (or are empty)"
fi
echo "   $pass passed, $fail failed of $total README commands (+1 comparison)"
[ $fail = 0 ]
