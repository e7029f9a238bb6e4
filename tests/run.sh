#!/bin/sh
# Runs every test binary under BUILD/tests (cmocka groups) and every
# tests/*/test_*.sh script (one test each), or those whose path contains the
# filter (and none of the space-separated words of FRAME_SKIP); prints each
# group's output and ends with "N passed, N failed".
#
# Groups that only compute run FRAME_TEST_JOBS at a time (default: the
# number of cores), the heaviest first; groups that start servers, browsers
# or PostgreSQL, or assert how fast something answers, run afterwards one at
# a time, alone on the machine (SERIAL below), so no timing they assert is
# measured against another group's load. A group's output is printed whole
# when it ends.
BUILD=${1:-build}; FILTER=${2:-}
export FRAME_BUILD="$BUILD" CMOCKA_MESSAGE_OUTPUT=STDOUT
SERIAL="tests/server/ tests/web/ tests/docker/ tests/db/ .sh test_job_life test_job_progress"
# the longest compute groups, started first so that none is left running alone at the end
HEAVY="test_identify_accuracy test_alloc test_diagnose test_anopp2 test_identify_levels test_footprint"

# one group: runs it, prints its output under the lock, records the counts
run_one() {
  t=$1; res=$2
  out=$(mktemp); start=$(date +%s)
  case "$t" in
    *.sh) timeout 900 sh "$t" >"$out" 2>&1; rc=$?
          if [ $rc = 0 ]; then p=1 f=0; else p=0 f=1; fi ;;
    *)    timeout 900 "$t" >"$out" 2>&1; rc=$?
          p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$out" | tail -1)
          f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$out" | tail -1)
          p=${p:-0}; f=${f:-0}
          if [ $rc != 0 ] && [ "$f" = 0 ]; then f=1; echo "   (exit status $rc)" >>"$out"; fi ;;
  esac
  echo "   ($(( $(date +%s) - start )) s)" >>"$out"
  {
    flock 9
    echo "== $t"; cat "$out"
    echo "$p $f $t" >>"$res"
  } 9>>"$res.lock"
  rm -f "$out"
}

if [ "${3:-}" = "--one" ]; then run_one "$4" "$5"; exit 0; fi

res=$(mktemp); trap 'rm -f "$res" "$res.lock" "$res.par" "$res.ser"' EXIT
: >"$res.par"; : >"$res.ser"
for t in $(find "$BUILD/tests" -type f -perm -u+x -name 'test_*' 2>/dev/null | sort) $(ls tests/*/test_*.sh 2>/dev/null); do
  case "$t" in *"$FILTER"*) ;; *) continue ;; esac
  skip=0
  for x in ${FRAME_SKIP:-}; do case "$t" in *"$x"*) skip=1 ;; esac; done
  [ $skip = 1 ] && { echo "== $t (skipped: FRAME_SKIP)"; continue; }
  serial=0
  for x in $SERIAL; do case "$t" in *"$x"*) serial=1 ;; esac; done
  if [ $serial = 1 ]; then echo "$t" >>"$res.ser"; continue; fi
  heavy=9
  i=0; for x in $HEAVY; do i=$((i + 1)); case "$t" in */"$x") heavy=$i ;; esac; done
  echo "$heavy $t" >>"$res.par"
done
jobs=${FRAME_TEST_JOBS:-$(nproc 2>/dev/null || echo 1)}
sort -n "$res.par" | cut -d' ' -f2 | xargs -r -P "$jobs" -I{} sh "$0" "$BUILD" "$FILTER" --one {} "$res"
while read -r t; do run_one "$t" "$res"; done <"$res.ser"
pass=$(awk '{s += $1} END {print s + 0}' "$res")
fail=$(awk '{s += $2} END {print s + 0}' "$res")
failed_groups=$(awk '$2 != 0 {printf " %s", $3}' "$res")
[ -n "$failed_groups" ] && echo "failed:$failed_groups"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ] && [ "$pass" -gt 0 ]
