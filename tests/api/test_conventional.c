/* test_conventional.c — /hemisphere with method "conventional" between stored
 * measured hemispheres: two model hemispheres exported as AAM netCDF at two
 * inflow ratios, imported through POST /hemispheres, then interpolated. The
 * energy basis is checked directly: halfway between the two conditions every
 * direction's p² is the mean of the ends' p²; at an end it is that end. */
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

static api_ctx ctx;
static char dir[64];
static long long hemi[2];
static const double lam[2] = {0.008, 0.020};

static const char *rotor =
    "{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971,"
    "\"twist_deg\":-10,\"root_cutout\":0.2}";

static int dispatch(const char *method, const char *path, const char *ctype, const char *body, size_t len,
                    api_response *res)
{
    char p[256];
    snprintf(p, sizeof p, "%s", path);
    char *q = strchr(p, '?');
    if (q) *q++ = 0;
    api_request req = {
        .method = method, .path = p, .query = q, .raw_body = body, .raw_len = len, .content_type = ctype};
    memset(res, 0, sizeof *res);
    return api_dispatch(&ctx, &req, res);
}

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 2;
    for (int k = 0; k < 2 && ctx.store; k++) {
        char body[1024];
        snprintf(body, sizeof body,
                 "{\"rotor\":%s,\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":%g},"
                 "\"samples\":128,\"format\":\"aam-netcdf\"}",
                 rotor, lam[k]);
        api_response r;
        dispatch("POST", "/hemisphere", "application/json", body, strlen(body), &r);
        if (r.status != 200 || !r.text) {
            char *j = r.json ? json_dumps(r.json, 0) : NULL;
            fprintf(stderr, "export %d: %d %s\n", k, r.status, j ? j : "");
            free(j);
            return -1;
        }
        api_response imp;
        dispatch("POST", "/hemispheres?name=model", "application/x-netcdf", r.text, r.text_len, &imp);
        hemi[k] = imp.status == 201 ? json_integer_value(json_object_get(imp.json, "id")) : 0;
        if (!hemi[k]) {
            char *j = imp.json ? json_dumps(imp.json, 0) : NULL;
            fprintf(stderr, "import %d: %d %s\n", k, imp.status, j ? j : "");
            free(j);
        }
        api_response_clear(&r);
        api_response_clear(&imp);
    }
    return ctx.store && hemi[0] && hemi[1] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

static json_t *conventional(double lambda, int *status)
{
    char body[512];
    snprintf(body, sizeof body,
             "{\"method\":\"conventional\",\"hemispheres\":[%lld,%lld],\"parameter\":\"lambda\",\"metric\":\"oaspl\","
             "\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":%g},\"radius_m\":30.48,"
             "\"azimuth_step_deg\":30,\"elevation_step_deg\":30}",
             hemi[0], hemi[1], lambda);
    api_response r;
    dispatch("POST", "/hemisphere", "application/json", body, strlen(body), &r);
    *status = r.status;
    json_t *j = json_incref(r.json);
    api_response_clear(&r);
    return j;
}

static void test_energy_basis(void **state)
{
    (void)state;
    int st;
    json_t *a = conventional(lam[0], &st), *b = conventional(lam[1], &st),
           *mid = conventional(0.5 * (lam[0] + lam[1]), &st);
    assert_int_equal(st, 200);
    assert_string_equal(json_string_value(json_object_get(mid, "method")), "conventional");
    assert_false(json_is_true(json_object_get(mid, "extrapolated")));
    json_t *la = json_object_get(a, "levels_db"), *lb = json_object_get(b, "levels_db"),
           *lm = json_object_get(mid, "levels_db");
    int checked = 0, differ = 0;
    for (size_t i = 0; i < json_array_size(lm); i++)
        for (size_t j = 0; j < json_array_size(json_array_get(lm, i)); j++) {
            json_t *va = json_array_get(json_array_get(la, i), j), *vb = json_array_get(json_array_get(lb, i), j),
                   *vm = json_array_get(json_array_get(lm, i), j);
            if (!json_is_number(va) || !json_is_number(vb) || !json_is_number(vm)) continue;
            double ea = pow(10, json_number_value(va) / 10), eb = pow(10, json_number_value(vb) / 10);
            double want = 10 * log10(0.5 * (ea + eb));
            assert_float_equal(json_number_value(vm), want, 1e-6);
            differ += fabs(json_number_value(va) - json_number_value(vb)) > 0.5;
            checked++;
        }
    printf("  %d directions checked, %d differ by more than 0.5 dB between the two measured conditions\n", checked,
           differ);
    assert_true(checked >= 20);
    assert_true(differ >= 5); /* the two conditions are distinct: the test means something */
    json_decref(a);
    json_decref(b);
    json_decref(mid);
    /* beyond the measured range: flagged */
    json_t *x = conventional(0.03, &st);
    assert_int_equal(st, 200);
    assert_true(json_is_true(json_object_get(x, "extrapolated")));
    json_decref(x);
}

static void test_refusals(void **state)
{
    (void)state;
    const char *cases[][2] = {
        {"{\"method\":\"conventional\",\"hemispheres\":[1],\"condition\":{\"mu\":0.1,\"mach_hover\":0.6,\"ct\":0.005,"
         "\"lambda\":0.01}}",
         "hemispheres"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,999],\"condition\":{\"mu\":0.1,\"mach_hover\":0.6,\"ct\":0."
         "005,\"lambda\":0.01}}",
         "hemispheres[1]"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,2],\"metric\":\"bvispl\",\"condition\":{\"mu\":0.1,\"mach_"
         "hover\":0.6,\"ct\":0.005,\"lambda\":0.01}}",
         "metric"},
        {"{\"method\":\"conventional\",\"hemispheres\":[1,2],\"parameter\":\"speed\",\"condition\":{\"mu\":0.1,\"mach_"
         "hover\":0.6,\"ct\":0.005,\"lambda\":0.01}}",
         "parameter"},
        {"{\"method\":\"guess\"}", "method"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        api_response r;
        dispatch("POST", "/hemisphere", "application/json", cases[k][0], strlen(cases[k][0]), &r);
        assert_true(r.status == 422 || r.status == 404);
        assert_string_equal(json_string_value(json_object_get(r.json, "field")), cases[k][1]);
        api_response_clear(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_energy_basis),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests_name("api_conventional", tests, setup, teardown);
}
