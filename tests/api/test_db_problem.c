/* test_db_problem.c — a store's status as a problem (api/db_problem.h): a
 * feature the back-end does not support is 501 Not Implemented with an
 * application/problem+json body (not a 500), busy 503, missing 404,
 * conflict 409, invalid 422, an I/O failure 500. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <jansson.h>
#include <string.h>

#include "api/db_problem.h"
#include "db/db.h"

static void test_status(void **state)
{
    (void)state;
    static const struct {
        int rc, status;
    } cases[] = {{DB_ENOTSUP, 501},   {DB_EBUSY, 503},  {DB_ENOTFOUND, 404},
                 {DB_ECONFLICT, 409}, {DB_EINVAL, 422}, {DB_EIO, 500}};
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        api_response res = {0};
        assert_int_equal(api_db_problem(&res, cases[i].rc, NULL, "cannot do it", "detail"), cases[i].status);
        assert_int_equal(res.status, cases[i].status);
        assert_int_equal(json_integer_value(json_object_get(res.json, "status")), cases[i].status);
        assert_string_equal(api_response_content_type(&res), "application/problem+json");
        assert_non_null(strstr(json_string_value(json_object_get(res.json, "detail")), db_strerror(cases[i].rc)));
        api_response_clear(&res);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_status)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
