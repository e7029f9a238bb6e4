#!/bin/sh
# test_roles_pg.sh — tests/server/test_roles.sh with the two replicas on a real
# PostgreSQL store (a throwaway server from tests/support/pg.sh): frame-server
# --db postgresql://... end to end (migrations, datasets, the job queue
# shared by two processes, the model written by the worker). Run from the
# repository root.
exec sh tests/support/pg.sh sh tests/server/test_roles.sh
