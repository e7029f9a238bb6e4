#!/bin/sh
# Engine benchmark (make bench): OLS baseline throughput, stage times and the
# BVISPL hemisphere wall time. Usage: sh tests/bench/run.sh BUILD [RUNS]
BUILD=${1:-build}
exec "$BUILD/tests/bench/bench_engine" "${2:-7}"
