/* test_combine.c — POST /models/combine (seed §5.3.1) on the seeded demo
 * models: the OLS wind-tunnel model (Table 5.6) carried to the Bell 206B3
 * (Table 5.5) at their shared conditions. Anchors: the least-squares bias
 * factor computed by hand from the two tables, and the seed's own figure —
 * "a linear least-squares fit would suggest all [core size] values be
 * adjusted by dividing all values by a common factor of 31". */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

static int post(const char *path, const char *body, api_response *res)
{
    api_request req = {
        .method = "POST", .path = path, .raw_body = body, .raw_len = strlen(body), .content_type = "application/json"};
    memset(res, 0, sizeof *res);
    return api_dispatch(&ctx, &req, res);
}

static void test_bias_factors(void **state)
{
    (void)state;
    /* Tables 5.5 (Bell) and 5.6 (OLS), -3, -6, -7.5, -9 deg */
    const double bell_r0[] = {2.64e-4, 1.98e-4, 1.32e-4, 1.30e-4}, ols_r0[] = {8.00e-3, 6.63e-3, 5.50e-3, 4.59e-3};
    const double bell_D[] = {0.748, 0.715, 0.728, 0.679}, ols_D[] = {0.849, 0.835, 0.838, 0.728};
    double n1 = 0, d1 = 0, n2 = 0, d2 = 0;
    for (int k = 0; k < 4; k++) {
        n1 += ols_r0[k] * bell_r0[k];
        d1 += ols_r0[k] * ols_r0[k];
        n2 += ols_D[k] * bell_D[k];
        d2 += ols_D[k] * ols_D[k];
    }
    api_response r;
    post("/models/combine",
         "{\"base_model_id\":2,\"target_model_id\":1,\"params\":[\"r0\",\"D\"],\"name\":\"Bell 206B3 from OLS\"}", &r);
    assert_int_equal(r.status, 201);
    json_t *f = json_object_get(r.json, "factors");
    double fr0 = json_number_value(json_object_get(f, "r0")), fD = json_number_value(json_object_get(f, "D"));
    printf("  core size factor %.5f (1/%.1f; the seed: 1/31), contraction factor %.4f (the seed: 0.82 over its ANN "
           "model)\n",
           fr0, 1 / fr0, fD);
    assert_float_equal(fr0, n1 / d1, 1e-9);
    assert_float_equal(fD, n2 / d2, 1e-9);
    assert_true(fabs(1 / fr0 - 31) < 4);
    long long mid = json_integer_value(json_object_get(r.json, "model_id"));
    api_response_clear(&r);
    /* the combined model: a new version of the OLS model, on the Bell's rotor, with the factors applied */
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", mid);
    api_request g = {.method = "GET", .path = path};
    api_dispatch(&ctx, &g, &r);
    assert_int_equal(r.status, 200);
    assert_int_equal(json_integer_value(json_object_get(r.json, "parent_model_id")), 2);
    assert_float_equal(json_number_value(json_object_get(json_object_get(r.json, "rotor"), "radius_m")), 16.7 * 0.3048,
                       1e-9);
    json_t *p0 = json_object_get(json_array_get(json_object_get(r.json, "points"), 0), "params");
    assert_float_equal(json_number_value(json_object_get(p0, "r0")), ols_r0[0] * fr0, 1e-12);
    assert_float_equal(json_number_value(json_object_get(p0, "A")), 0.847, 1e-12); /* unbiased parameters unchanged */
    api_response_clear(&r);
    snprintf(path, sizeof path, "/models/%lld/history", mid);
    g.path = path;
    api_dispatch(&ctx, &g, &r);
    assert_int_equal(json_array_size(json_object_get(r.json, "versions")), 2);
    api_response_clear(&r);
}

static void test_refusals(void **state)
{
    (void)state;
    const char *cases[][2] = {
        {"{\"base_model_id\":2,\"target_model_id\":99,\"params\":[\"r0\"]}", "target_model_id"},
        {"{\"base_model_id\":2,\"target_model_id\":1,\"params\":[]}", "params"},
        {"{\"base_model_id\":2,\"target_model_id\":1,\"params\":[\"size\"]}", "params[0]"},
        {"{\"base_model_id\":2,\"target_model_id\":1,\"params\":[\"r0\"],\"estimator\":\"magic\"}", "estimator"},
        {"{\"target_model_id\":1,\"params\":[\"r0\"]}", "base_model_id"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        api_response r;
        post("/models/combine", cases[k][0], &r);
        assert_true(r.status == 422 || r.status == 404);
        assert_string_equal(json_string_value(json_object_get(r.json, "field")), cases[k][1]);
        api_response_clear(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bias_factors),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests_name("api_combine", tests, setup, teardown);
}
