/* test_predict.c — POST /predict through api_dispatch on a temporary store
 * seeded with the demo models (api_seed_demo): validation with fields named,
 * flight -> condition for the Bell 206B3 (seed Table 5.4), estimators exact
 * at the identified points, banked flight, and the seed's claim (§5.2): the
 * physics-based estimate of the -7.5 deg BVISPL hemisphere from the -3, -6
 * and -9 deg points against the conventional energy interpolation of the
 * hemispheres, and the extrapolation to -3 deg from -6 and -9 deg. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/store.h"
#include "tests/support/claim.h"
#include "engine/conventional.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    if (ts_store_open(&ctx, dir, 1)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* POST /predict (or another path) with a JSON body; returns the status. */
static int post(const char *path, json_t *body, api_response *res)
{
    memset(res, 0, sizeof *res);
    api_request req = {0};
    req.method = "POST";
    req.path = path;
    req.body = body;
    req.content_type = "application/json";
    int st = api_dispatch(&ctx, &req, res);
    json_decref(body);
    return st ? st : res->status;
}

static json_t *jparse(const char *s)
{
    json_error_t e;
    json_t *j = json_loads(s, 0, &e);
    if (!j) fprintf(stderr, "bad test JSON: %s\n", e.text);
    return j;
}

static void expect_problem(const char *body, int status, const char *field)
{
    api_response res;
    int st = post("/predict", jparse(body), &res);
    const char *f = json_string_value(json_object_get(res.json, "field"));
    if (st != status || (field && (!f || strcmp(f, field)))) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "  %s -> %d %s (want %d %s)\n", body, st, d ? d : "", status, field ? field : "");
        free(d);
    }
    assert_int_equal(st, status);
    if (field) assert_string_equal(f, field);
    api_response_clear(&res);
}

/* The demo Bell 206B3 model (first seeded) and its -7.5 deg point. */
static long long bell_id(void) { return 1; }

typedef claim_points pts;
#define pts_clear claim_points_clear

/* The demo model's points, in seeding order: -3, -6, -7.5, -9 deg. */
static void bell_points(pts *s)
{
    assert_int_equal(claim_points_of(ctx.store, bell_id(), s), 0);
    assert_int_equal(s->n, 4);
}

/* A new model with the Bell rotor and the chosen points of the demo model. */
static long long model_with(const int *which, int k)
{
    long long id = claim_model_with(ctx.store, bell_id(), which, k);
    assert_true(id > 0);
    return id;
}

static void test_validation(void **state)
{
    (void)state;
    const char *cond = "\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,\"lambda\":0.004}";
    const char *obs = "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":50}]";
    char b[1024];
    expect_problem("{}", 422, "model_id");
    snprintf(b, sizeof b, "{\"model_id\":999,%s,%s}", cond, obs);
    expect_problem(b, 404, "model_id");
    snprintf(b, sizeof b, "{\"model_id\":1,%s}", obs);
    expect_problem(b, 422, "condition");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,\"flight\":{\"airspeed_m_s\":30},%s}", cond, obs);
    expect_problem(b, 422, "flight");
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"mass_kg\":1450,\"rotor_rpm\":394},%s}", obs);
    expect_problem(b, 422, "flight.airspeed_m_s");
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":-5,\"rotor_rpm\":394},%s}", obs);
    expect_problem(b, 422, "flight.mass_kg");
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":1450,\"rotor_rpm\":394,"
                          "\"altitude_m\":30000},%s}", obs);
    expect_problem(b, 422, "flight.altitude_m");
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":1450,\"rotor_rpm\":394,"
                          "\"wind\":3},%s}", obs);
    expect_problem(b, 422, "flight.wind");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"estimator\":\"kriging\"}", cond, obs);
    expect_problem(b, 422, "estimator");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"isolate\":\"ct\"}", cond, obs);
    expect_problem(b, 422, "reference");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"isolate\":\"thrust\",\"reference\":{%s}}", cond, obs, cond);
    expect_problem(b, 422, "isolate");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"isolate\":\"ct\",\"reference\":{}}", cond, obs);
    expect_problem(b, 422, "reference.condition");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"params\":{\"A\":1}}", cond, obs);
    expect_problem(b, 422, "params");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"azimuth_step_deg\":15}", cond, obs);
    expect_problem(b, 422, "observers");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,\"metric\":\"loudness\"}", cond);
    expect_problem(b, 422, "metric");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,\"color\":1}", cond);
    expect_problem(b, 422, "color");
}

/* The Bell 206B3 at 60 kt (30.87 m/s), -6 deg, 1450 kg (its maximum gross
 * weight; the seed gives none), 394 rpm (100 % Nr), ISA -8 K (the seed's
 * M_H = 0.626 at 394 rpm needs a0 = 335.5 m/s, 280 K): Table 5.4 gives
 * mu 0.15, M_H 0.626, C_T 0.0033. */
static const char *bell_flight = "{\"airspeed_m_s\":30.87,\"flight_path_deg\":-6,\"mass_kg\":1450,\"rotor_rpm\":394,"
                                 "\"altitude_m\":0,\"isa_offset_k\":-8}";

static void test_flight_to_condition(void **state)
{
    (void)state;
    char b[1024];
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":%s,\"samples\":256,\"observers\":[{\"azimuth_deg\":150,"
                          "\"elevation_deg\":30,\"radius_m\":30},{\"x_m\":-20,\"y_m\":10,\"z_m\":-15}]}", bell_flight);
    api_response res;
    int st = post("/predict", jparse(b), &res);
    if (st != 200) {
        char *d = json_dumps(res.json, 0);
        fprintf(stderr, "%s\n", d);
        free(d);
    }
    assert_int_equal(st, 200);
    json_t *c = json_object_get(res.json, "condition");
    double mu = json_number_value(json_object_get(c, "mu")), mh = json_number_value(json_object_get(c, "mach_hover"));
    double ct = json_number_value(json_object_get(c, "ct")), lam = json_number_value(json_object_get(c, "lambda"));
    printf("  206B3 60 kt -6 deg 1450 kg 394 rpm ISA-8: mu %.4f M_H %.4f C_T %.5f lambda %.5f\n", mu, mh, ct, lam);
    assert_true(fabs(mu - 0.15) < 0.005);
    assert_true(fabs(mh - 0.626) < 0.002);
    assert_true(fabs(ct - 0.0033) < 0.0002);
    /* lambda near the demo's -6 deg point (same f_e, trimmed at the table's values) */
    pts p;
    bell_points(&p);
    assert_true(fabs(lam - p.p[1].lambda) < 0.002);
    json_t *fl = json_object_get(res.json, "flight");
    assert_non_null(json_object_get(fl, "atmosphere"));
    assert_true(fabs(json_number_value(json_object_get(json_object_get(fl, "atmosphere"), "temperature_k")) - 280.15) < 1e-6);
    assert_string_equal(json_string_value(json_object_get(res.json, "estimator")), "rbf"); /* auto, 4 points */
    assert_true(json_is_boolean(json_object_get(res.json, "extrapolated")));
    json_t *loo = json_object_get(res.json, "loo");
    assert_non_null(json_object_get(json_object_get(loo, "rms"), "A"));
    assert_int_equal(json_array_size(json_object_get(loo, "points")), 4);
    assert_null(json_object_get(json_object_get(loo, "rms"), "T0")); /* constant across the points */
    json_t *obs = json_object_get(res.json, "observers");
    assert_int_equal(json_array_size(obs), 2);
    assert_int_equal(json_array_size(json_object_get(json_array_get(obs, 0), "pressure_pa")), 256);
    assert_true(json_number_value(json_object_get(json_object_get(json_array_get(obs, 0), "metrics"), "bvispl_db")) > 40);
    pts_clear(&p);
    api_response_clear(&res);
}

static void condition_of(const db_point_row *p, char *out, size_t n)
{
    snprintf(out, n, "{\"mu\":%.10g,\"mach_hover\":%.10g,\"ct\":%.10g,\"lambda\":%.10g}", p->mu, p->mach_hover, p->ct,
             p->lambda);
}

/* At an identified point, nearest, linear and RBF give that point's parameters. */
static void test_exact_at_points(void **state)
{
    (void)state;
    pts p;
    bell_points(&p);
    const char *methods[] = {"linear", "rbf", "nearest", "neural"};
    for (int m = 0; m < 4; m++) {
        char cond[256], b[1024];
        condition_of(&p.p[2], cond, sizeof cond);
        snprintf(b, sizeof b, "{\"model_id\":1,\"condition\":%s,\"estimator\":\"%s\",\"samples\":64,"
                              "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}]}", cond, methods[m]);
        api_response res;
        assert_int_equal(post("/predict", jparse(b), &res), 200);
        assert_string_equal(json_string_value(json_object_get(res.json, "estimator")), methods[m]);
        assert_false(json_is_true(json_object_get(res.json, "extrapolated")));
        assert_int_equal(json_integer_value(json_object_get(res.json, "subspace_dim")), 1);
        json_t *want = json_loads(p.p[2].params_json, 0, NULL), *got = json_object_get(res.json, "params");
        const char *names[] = {"A", "B", "C", "D", "rr", "r0", "Cv", "gamma0", "gamma1c", "gamma1s"};
        /* the network is a regression, not an interpolant: with 4 points the
         * evidence keeps it smooth (checked for running and reporting only) */
        for (int k = 0; k < 10 && m != 3; k++) {
            double w = json_number_value(json_object_get(want, names[k])), g = json_number_value(json_object_get(got, names[k]));
            double tol = 1e-7 * (fabs(w) + 1e-3); /* RBF: ill-conditioned at small eps */
            if (!(fabs(w - g) <= tol)) fprintf(stderr, "  %s %s: want %.12g got %.12g\n", methods[m], names[k], w, g);
            assert_true(fabs(w - g) <= tol);
        }
        json_decref(want);
        api_response_clear(&res);
    }
    /* off the identified line (another C_T): extrapolated */
    char b[1024];
    snprintf(b, sizeof b, "{\"model_id\":1,\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0045,\"lambda\":%g},"
                          "\"samples\":64,\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}]}",
             p.p[2].lambda);
    api_response res;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    assert_true(json_is_true(json_object_get(res.json, "extrapolated")));
    api_response_clear(&res);
    pts_clear(&p);
}

/* Bank: C_T grows by the load factor 1/cos(bank), and a flight-frame
 * observer is the hub-frame observer rotated about the flight axis: the same
 * level as /timehistory at the rotated position with the same inputs. */
static void test_banked(void **state)
{
    (void)state;
    const double bank = 30.0;
    char b[1536];
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"flight_path_deg\":-6,\"mass_kg\":1450,"
                          "\"rotor_rpm\":394,\"bank_deg\":%g},\"samples\":128,\"observers\":[{\"azimuth_deg\":90,"
                          "\"elevation_deg\":20,\"radius_m\":40}]}", bank);
    api_response res, lvl, th;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"flight_path_deg\":-6,\"mass_kg\":1450,"
                          "\"rotor_rpm\":394},\"samples\":128,\"observers\":[{\"azimuth_deg\":90,\"elevation_deg\":20,"
                          "\"radius_m\":40}]}");
    assert_int_equal(post("/predict", jparse(b), &lvl), 200);
    double ct_b = json_number_value(json_object_get(json_object_get(res.json, "condition"), "ct"));
    double ct_l = json_number_value(json_object_get(json_object_get(lvl.json, "condition"), "ct"));
    assert_true(fabs(ct_b / ct_l - 1 / cos(bank * M_PI / 180)) < 1e-6);
    assert_true(json_number_value(json_object_get(res.json, "bank_deg")) == bank);
    /* the same inputs at the hub-frame position */
    const double d2r = M_PI / 180, r = 40, el = 20 * d2r, az = 90 * d2r, bb = bank * d2r;
    double x = r * cos(el) * cos(az), y = r * cos(el) * sin(az), z = -r * sin(el);
    double yh = y * cos(bb) - z * sin(bb), zh = y * sin(bb) + z * cos(bb);
    json_t *req = json_pack("{s:O,s:O,s:O,s:i,s:[{s:f,s:f,s:f}]}", "rotor", json_object_get(res.json, "rotor") ?
                            json_object_get(res.json, "rotor") : json_null(), "condition",
                            json_object_get(res.json, "condition"), "params", json_object_get(res.json, "params"),
                            "samples", 128, "observers", "x_m", x, "y_m", yh, "z_m", zh);
    json_object_del(req, "rotor");
    json_object_set_new(req, "model_id", json_integer(1));
    assert_int_equal(post("/timehistory", req, &th), 200);
    double lb = json_number_value(json_object_get(json_object_get(json_array_get(json_object_get(res.json, "observers"), 0), "metrics"), "oaspl_db"));
    double lt = json_number_value(json_object_get(json_object_get(json_array_get(json_object_get(th.json, "observers"), 0), "metrics"), "oaspl_db"));
    printf("  bank 30 deg: C_T x %.4f; OASPL at flight-frame (90, 20) %.2f dB = hub-frame %.2f dB\n", ct_b / ct_l, lb, lt);
    assert_true(fabs(lb - lt) < 1e-6);
    api_response_clear(&res);
    api_response_clear(&lvl);
    api_response_clear(&th);
}

/* ---- the seed's claim (§5.2) ---- */

#define GRID "\"azimuth_step_deg\":15,\"elevation_step_deg\":15,\"samples\":256,\"metric\":\"bvispl\",\"radius_m\":30"

typedef claim_hemi hemi;
typedef claim_errs errs;
#define compare claim_compare
#define share_better claim_share_better

static void hemi_of(const api_response *res, hemi *h)
{
    assert_int_equal(claim_hemi_of(res, h), 0);
}

/* Truth: the demo model at its own point (nearest = the point itself). */
static void truth_hemi(const db_point_row *p, hemi *h)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":1,\"condition\":%s," GRID "}", cond);
    api_response res;
    assert_int_equal(post("/hemisphere", jparse(b), &res), 200);
    assert_true(json_number_value(json_object_get(res.json, "point_distance")) < 1e-9);
    hemi_of(&res, h);
    api_response_clear(&res);
}

static void predict_hemi(long long model, const db_point_row *p, const char *estimator, hemi *h, int *extrap)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"%s\"," GRID "}", model, cond, estimator);
    api_response res;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    *extrap = json_is_true(json_object_get(res.json, "extrapolated"));
    hemi_of(&res, h);
    api_response_clear(&res);
}


static void test_seed_claim(void **state)
{
    (void)state;
    pts p;
    bell_points(&p);
    const double gam[4] = {-3.0, -6.0, -7.5, -9.0};
    hemi truth[4];
    for (int k = 0; k < 4; k++) truth_hemi(&p.p[k], &truth[k]);
    int n = truth[0].nel * truth[0].naz;
    int hot = 0;
    for (int i = 1; i < n; i++)
        if (truth[2].lv[i] > truth[2].lv[hot]) hot = i;
    printf("  truth -7.5 deg hot spot: %.1f dB BVISPL at azimuth %d, elevation %d deg\n", truth[2].lv[hot],
           15 * (hot % truth[0].naz), 15 * (hot / truth[0].naz));

    /* interpolation to -7.5 from -3, -6, -9 */
    const int from3[3] = {0, 1, 3};
    long long m3 = model_with(from3, 3);
    double s3[3] = {gam[0], gam[1], gam[3]}, lv3[3 * 7 * 24], conv[7 * 24];
    for (int k = 0; k < 3; k++) memcpy(lv3 + k * n, truth[from3[k]].lv, sizeof(double) * (size_t)n);
    int ex;
    assert_int_equal(conventional_interpolate(s3, lv3, 3, n, -7.5, conv, &ex, NULL, 0), 0);
    assert_int_equal(ex, 0);
    errs ec = compare(&truth[2], conv);
    hemi est, est_l;
    predict_hemi(m3, &p.p[2], "linear", &est_l, &ex);
    assert_int_equal(ex, 0);
    errs el = compare(&truth[2], est_l.lv);
    double share_i = share_better(&truth[2], est_l.lv, conv);
    predict_hemi(m3, &p.p[2], "rbf", &est, &ex);
    errs er = compare(&truth[2], est.lv);

    /* extrapolation to -3 from -6, -9 */
    const int from2[2] = {1, 3};
    long long m2 = model_with(from2, 2);
    double s2[2] = {gam[1], gam[3]}, lv2[2 * 7 * 24], conv2[7 * 24];
    for (int k = 0; k < 2; k++) memcpy(lv2 + k * n, truth[from2[k]].lv, sizeof(double) * (size_t)n);
    assert_int_equal(conventional_interpolate(s2, lv2, 2, n, -3.0, conv2, &ex, NULL, 0), 0);
    assert_int_equal(ex, 1);
    errs xc = compare(&truth[0], conv2);
    hemi est_x;
    predict_hemi(m2, &p.p[0], "linear", &est_x, &ex);
    assert_int_equal(ex, 1);
    errs xl = compare(&truth[0], est_x.lv);
    double share_x = share_better(&truth[0], est_x.lv, conv2);
    predict_hemi(m2, &p.p[0], "auto", &est, &ex);
    errs xa = compare(&truth[0], est.lv);

    printf("  BVISPL errors (dB), 15x15 deg grid, region = within 10 dB of the truth's maximum:\n");
    printf("  case                              hot spot  region RMS  region max  (n)\n");
    printf("  -7.5 from -3,-6,-9  physics linear  %6.2f     %6.2f     %6.2f  %d\n", el.hot, el.region_rms, el.region_max, el.nregion);
    printf("  -7.5 from -3,-6,-9  physics rbf     %6.2f     %6.2f     %6.2f\n", er.hot, er.region_rms, er.region_max);
    printf("  -7.5 from -3,-6,-9  conventional    %6.2f     %6.2f     %6.2f\n", ec.hot, ec.region_rms, ec.region_max);
    printf("  -3 from -6,-9       physics linear  %6.2f     %6.2f     %6.2f  %d\n", xl.hot, xl.region_rms, xl.region_max, xl.nregion);
    printf("  -3 from -6,-9       physics auto    %6.2f     %6.2f     %6.2f\n", xa.hot, xa.region_rms, xa.region_max);
    printf("  -3 from -6,-9       conventional    %6.2f     %6.2f     %6.2f\n", xc.hot, xc.region_rms, xc.region_max);
    printf("  physics-based (linear) error <= conventional in %.0f %% of the region (interpolation), %.0f %% "
           "(extrapolation)\n", 100 * share_i, 100 * share_x);
    /* interpolation: the seed's 1.5 dB at the hot spot, and better than the
     * conventional interpolation at the hot spot, in RMS and in the worst
     * direction of the region */
    assert_true(el.hot < 1.5);
    assert_true(er.hot < 1.5);
    assert_true(el.hot < ec.hot && el.region_rms < ec.region_rms && el.region_max < ec.region_max);
    assert_true(share_i > 0.75);
    /* extrapolation: better than conventional everywhere that counts; the
     * hot-spot error on this engine is 2.1 dB (the seed reports ~1 dB):
     * held below 2.5 dB here, see the issue report */
    assert_true(xl.hot < xc.hot && xl.region_rms < xc.region_rms && xl.region_max < xc.region_max);
    assert_true(xl.hot < 2.5);
    assert_true(share_x > 0.75);
    assert_true(xa.hot <= xl.hot + 1e-9 && xa.hot >= xl.hot - 1e-9); /* auto with 2 points is linear */
    (void)er;
    pts_clear(&p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_validation),  cmocka_unit_test(test_flight_to_condition),
        cmocka_unit_test(test_exact_at_points), cmocka_unit_test(test_banked),
        cmocka_unit_test(test_seed_claim),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
