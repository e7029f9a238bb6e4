#!/bin/sh
# Runs every test binary under BUILD/tests (cmocka groups) and every
# tests/*/test_*.sh script (one test each), or those whose path contains the
# filter (and none of the space-separated words of FRAME_SKIP); prints each
# group's output and ends with "N passed, N failed".
BUILD=${1:-build}; FILTER=${2:-}
pass=0; fail=0; failed_groups=""
out=$(mktemp); trap 'rm -f "$out"' EXIT
export FRAME_BUILD="$BUILD" CMOCKA_MESSAGE_OUTPUT=STDOUT
for t in $(find "$BUILD/tests" -type f -perm -u+x -name 'test_*' 2>/dev/null | sort) $(ls tests/*/test_*.sh 2>/dev/null); do
  case "$t" in *"$FILTER"*) ;; *) continue ;; esac
  skip=0
  for x in ${FRAME_SKIP:-}; do case "$t" in *"$x"*) skip=1 ;; esac; done
  [ $skip = 1 ] && { echo "== $t (skipped: FRAME_SKIP)"; continue; }
  echo "== $t"
  start=$(date +%s)
  case "$t" in
    *.sh) timeout 900 sh "$t" >"$out" 2>&1; rc=$?; cat "$out"
          if [ $rc = 0 ]; then pass=$((pass+1)); else fail=$((fail+1)); failed_groups="$failed_groups $t"; fi ;;
    *)    timeout 900 "$t" >"$out" 2>&1; rc=$?; cat "$out"
          p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$out" | tail -1)
          f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$out" | tail -1)
          p=${p:-0}; f=${f:-0}
          if [ $rc != 0 ] && [ "$f" = 0 ]; then f=1; echo "   (exit status $rc)"; fi
          pass=$((pass+p)); fail=$((fail+f))
          [ "$f" != 0 ] && failed_groups="$failed_groups $t" ;;
  esac
  echo "   ($(( $(date +%s) - start )) s)"
done
[ -n "$failed_groups" ] && echo "failed:$failed_groups"
echo "$pass passed, $fail failed"
[ $fail = 0 ] && [ $pass -gt 0 ]
