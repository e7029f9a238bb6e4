#!/bin/sh
# Campaign wall time on PostgreSQL replicas (issue 18): a 6-condition campaign
# on one frame-server replica and on two (1 worker, 1 compute thread each) on
# a throwaway PostgreSQL, and the lease takeover after kill -9; the figures
# tests/server/test_campaign_pg.sh prints. Usage: sh tests/bench/bench_campaign_pg.sh BUILD
FRAME_BUILD=${1:-build} sh tests/server/test_campaign_pg.sh 2>&1 |
  sed -n 's/^  \(campaign of 6 conditions.*\)/  \1/p; s/^  \(lease takeover.*\)/  \1/p; s/^\(FAIL.*\)/  \1/p'
