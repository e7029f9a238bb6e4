#!/bin/sh
# The baseline identification of issue 4: synthetic truth at the OLS baseline
# (9 observers, 256 samples, 1 % noise), default swarm (200 particles, 60
# generations) and the parallel Nelder-Mead refinement, on all cores.
# Wall time of each run and the median of three (tests/api/test_identify_accuracy).
BUILD=${1:-build}
runs=""
for i in 1 2 3; do
  t=$(FRAME_IDENTIFY_BENCH=1 "$BUILD/tests/api/test_identify_accuracy" 2>&1 | sed -n 's/.*evaluations in \([0-9]*\) s.*/\1/p')
  echo "  run $i: ${t:-?} s"
  runs="$runs $t"
done
echo "$runs" | tr ' ' '\n' | grep . | sort -n | sed -n 2p | sed 's/^/  baseline identification, median of 3: /; s/$/ s/'
