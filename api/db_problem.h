/* db_problem.h — a store's status code as an RFC 9457 problem: what the
 * back-end does not support is 501 (DB_ENOTSUP: e.g. a SQLite-only feature on
 * the PostgreSQL store), a busy store 503, a missing row 404, a conflict 409,
 * invalid data 422, everything else 500. */
#ifndef FRAME_API_DB_PROBLEM_H
#define FRAME_API_DB_PROBLEM_H

#include "api/api.h"

/* The problem kind of a DB_E* code (rc < 0). */
api_problem_kind api_db_problem_kind(int rc);
/* api_problem with that kind; detail "<what>: <db_strerror(rc)>[: err]". Returns res->status. */
int api_db_problem(api_response *res, int rc, const char *field, const char *what, const char *err);

#endif
