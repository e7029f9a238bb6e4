/* db_problem.c — DB_E* codes as problems (api/db_problem.h). */
#include "api/db_problem.h"
#include "db/db.h"

api_problem_kind api_db_problem_kind(int rc)
{
    switch (rc) {
    case DB_ENOTSUP: return API_P_NOT_IMPLEMENTED;
    case DB_EBUSY: return API_P_UNAVAILABLE;
    case DB_ENOTFOUND: return API_P_NOT_FOUND;
    case DB_ECONFLICT: return API_P_CONFLICT;
    case DB_EINVAL: return API_P_VALIDATION;
    default: return API_P_INTERNAL;
    }
}

int api_db_problem(api_response *res, int rc, const char *field, const char *what, const char *err)
{
    return api_problem(res, api_db_problem_kind(rc), field, "%s: %s%s%s", what ? what : "the store", db_strerror(rc),
                       err && *err ? ": " : "", err && *err ? err : "");
}
