/*
 * pg_fixture.h — the db tests run twice: against SQLite (a file in a mkdtemp
 * folder) and, when FRAME_TEST_DB holds a postgresql:// URI (set by
 * tests/db/test_db_pg.sh through tests/support/pg.sh), against that
 * PostgreSQL database, whose public schema each test starts from empty.
 * These helpers reach the server with libpq directly, as the SQLite variants
 * of a few tests open the file with sqlite3 directly.
 */
#ifndef FRAME_TESTS_DB_PG_FIXTURE_H
#define FRAME_TESTS_DB_PG_FIXTURE_H

#include <libpq-fe.h>
#include <stdio.h>
#include <stdlib.h>

/* The PostgreSQL URI under test, or NULL for SQLite. */
static inline const char *test_pg_uri(void)
{
    const char *u = getenv("FRAME_TEST_DB");
    return u && *u ? u : NULL;
}

/* Runs sql; with out, the first column of the first row as a number. 0 or -1. */
static inline int test_pg_exec(const char *sql, long *out)
{
    PGconn *c = PQconnectdb(test_pg_uri());
    int rc = -1;
    if (PQstatus(c) == CONNECTION_OK) {
        PGresult *r = PQexec(c, sql);
        ExecStatusType st = PQresultStatus(r);
        if (st == PGRES_COMMAND_OK || (st == PGRES_TUPLES_OK && (!out || PQntuples(r) > 0))) rc = 0;
        if (rc == 0 && out) *out = strtol(PQgetvalue(r, 0, 0), NULL, 10);
        if (rc < 0) fprintf(stderr, "pg: %s", PQerrorMessage(c));
        PQclear(r);
    } else {
        fprintf(stderr, "pg: %s", PQerrorMessage(c));
    }
    PQfinish(c);
    return rc;
}

/* An empty database: every table, function and extension of the last test gone. */
static inline int test_pg_reset(void)
{
    return test_pg_exec("SET client_min_messages = warning; DROP SCHEMA IF EXISTS public CASCADE; "
                        "CREATE SCHEMA public",
                        NULL);
}

#endif
