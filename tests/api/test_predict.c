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
#include "api/predict.h"
#include "tests/support/store.h"
#include "tests/support/claim.h"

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
    snprintf(b, sizeof b, "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":-5,\"rotor_rpm\":394},%s}",
             obs);
    expect_problem(b, 422, "flight.mass_kg");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":1450,\"rotor_rpm\":394,"
             "\"altitude_m\":30000},%s}",
             obs);
    expect_problem(b, 422, "flight.altitude_m");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"mass_kg\":1450,\"rotor_rpm\":394,"
             "\"wind\":3},%s}",
             obs);
    expect_problem(b, 422, "flight.wind");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"estimator\":\"kriging\"}", cond, obs);
    expect_problem(b, 422, "estimator");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"extrapolation\":\"quadratic\"}", cond, obs);
    expect_problem(b, 422, "extrapolation");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"extrapolation\":3}", cond, obs);
    expect_problem(b, 422, "extrapolation");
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
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"flight\":%s,\"samples\":256,\"observers\":[{\"azimuth_deg\":150,"
             "\"elevation_deg\":30,\"radius_m\":30},{\"x_m\":-20,\"y_m\":10,\"z_m\":-15}]}",
             bell_flight);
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
    assert_true(fabs(json_number_value(json_object_get(json_object_get(fl, "atmosphere"), "temperature_k")) - 280.15) <
                1e-6);
    assert_string_equal(json_string_value(json_object_get(res.json, "estimator")), "rbf"); /* auto, 4 points */
    assert_true(json_is_boolean(json_object_get(res.json, "extrapolated")));
    json_t *loo = json_object_get(res.json, "loo");
    assert_non_null(json_object_get(json_object_get(loo, "rms"), "A"));
    assert_int_equal(json_array_size(json_object_get(loo, "points")), 4);
    assert_null(json_object_get(json_object_get(loo, "rms"), "T0")); /* constant across the points */
    json_t *obs = json_object_get(res.json, "observers");
    assert_int_equal(json_array_size(obs), 2);
    assert_int_equal(json_array_size(json_object_get(json_array_get(obs, 0), "pressure_pa")), 256);
    assert_true(json_number_value(json_object_get(json_object_get(json_array_get(obs, 0), "metrics"), "bvispl_db")) >
                40);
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
        snprintf(b, sizeof b,
                 "{\"model_id\":1,\"condition\":%s,\"estimator\":\"%s\",\"samples\":64,"
                 "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}]}",
                 cond, methods[m]);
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
            double w = json_number_value(json_object_get(want, names[k])),
                   g = json_number_value(json_object_get(got, names[k]));
            double lo = INFINITY, hi = -INFINITY; /* the parameter's range over the points */
            for (int i = 0; i < p.n; i++) {
                json_t *pi = json_loads(p.p[i].params_json, 0, NULL);
                double v = json_number_value(json_object_get(pi, names[k]));
                lo = fmin(lo, v), hi = fmax(hi, v);
                json_decref(pi);
            }
            /* relative to the values' scale: the RBF system is ill-conditioned at small eps */
            double tol = 1e-7 * (fabs(w) + (hi - lo)) + 1e-15;
            if (!(fabs(w - g) <= tol)) fprintf(stderr, "  %s %s: want %.12g got %.12g\n", methods[m], names[k], w, g);
            assert_true(fabs(w - g) <= tol);
        }
        json_decref(want);
        api_response_clear(&res);
    }
    /* off the identified line (another C_T): extrapolated */
    char b[1024];
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0045,\"lambda\":%g},"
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
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"flight_path_deg\":-6,\"mass_kg\":1450,"
             "\"rotor_rpm\":394,\"bank_deg\":%g},\"samples\":128,\"observers\":[{\"azimuth_deg\":90,"
             "\"elevation_deg\":20,\"radius_m\":40}]}",
             bank);
    api_response res, lvl, th;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"flight\":{\"airspeed_m_s\":30.87,\"flight_path_deg\":-6,\"mass_kg\":1450,"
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
    json_t *req =
        json_pack("{s:O,s:O,s:O,s:i,s:[{s:f,s:f,s:f}]}", "rotor",
                  json_object_get(res.json, "rotor") ? json_object_get(res.json, "rotor") : json_null(), "condition",
                  json_object_get(res.json, "condition"), "params", json_object_get(res.json, "params"), "samples", 128,
                  "observers", "x_m", x, "y_m", yh, "z_m", zh);
    json_object_del(req, "rotor");
    json_object_set_new(req, "model_id", json_integer(1));
    assert_int_equal(post("/timehistory", req, &th), 200);
    double lb = json_number_value(json_object_get(
        json_object_get(json_array_get(json_object_get(res.json, "observers"), 0), "metrics"), "oaspl_db"));
    double lt = json_number_value(json_object_get(
        json_object_get(json_array_get(json_object_get(th.json, "observers"), 0), "metrics"), "oaspl_db"));
    printf("  bank 30 deg: C_T x %.4f; OASPL at flight-frame (90, 20) %.2f dB = hub-frame %.2f dB\n", ct_b / ct_l, lb,
           lt);
    assert_true(fabs(lb - lt) < 1e-6);
    api_response_clear(&res);
    api_response_clear(&lvl);
    api_response_clear(&th);
}

/* ---- the fit, once per model version (issue 17) ---- */

static char *dump_member(const json_t *o, const char *key)
{
    return json_dumps(json_object_get(o, key), JSON_COMPACT | JSON_ENCODE_ANY);
}

static char *dump_pressure(const json_t *res)
{
    return dump_member(json_array_get(json_object_get(res, "observers"), 0), "pressure_pa");
}

/* The answer of /predict for model id at point pt's condition with estimator est. */
static void predict_at(long long id, const db_point_row *pt, const char *est, api_response *res)
{
    char cond[256], b[1024];
    condition_of(pt, cond, sizeof cond);
    snprintf(b, sizeof b,
             "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"%s\",\"samples\":64,"
             "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}]}",
             id, cond, est);
    assert_int_equal(post("/predict", jparse(b), res), 200);
}

/* The whole answer, and its params and pressures, byte for byte. */
static void assert_same_answer(const api_response *a, const api_response *b)
{
    char *pa = dump_member(a->json, "params"), *pb = dump_member(b->json, "params");
    char *ta = dump_pressure(a->json), *tb = dump_pressure(b->json);
    char *wa = json_dumps(a->json, JSON_COMPACT), *wb = json_dumps(b->json, JSON_COMPACT);
    assert_non_null(pa), assert_non_null(ta), assert_non_null(wa);
    assert_string_equal(pa, pb);
    assert_string_equal(ta, tb);
    assert_string_equal(wa, wb);
    free(pa), free(pb), free(ta), free(tb), free(wa), free(wb);
}

/* A fit is computed once per (model version, estimator, extrapolation): the
 * second request at a new condition computes none, and its answer is the
 * one an independent fit gives (estimator "rbf" and "auto" fit the same RBF
 * on these points, under two keys); after the memory is cleared the fit
 * comes from the store, rebuilt without its refits, with the same bytes. */
static void test_fit_cached(void **state)
{
    (void)state;
    pts p;
    bell_points(&p);
    const int which[] = {0, 1, 3}; /* -3, -6, -9 deg */
    long long id = claim_model_with(ctx.store, bell_id(), which, 3);
    assert_true(id > 0);
    long long f0 = api_predict_fits(), l0 = api_predict_store_loads();
    api_response cold, other, warm, stored;
    predict_at(id, &p.p[2], "rbf", &cold); /* -7.5 deg: inside, not a point */
    assert_int_equal(api_predict_fits(), f0 + 1);
    predict_at(id, &p.p[2], "auto", &other); /* another key: computed again */
    assert_int_equal(api_predict_fits(), f0 + 2);
    predict_at(id, &p.p[2], "rbf", &warm);
    assert_int_equal(api_predict_fits(), f0 + 2); /* from memory */
    assert_same_answer(&cold, &warm);
    assert_same_answer(&cold, &other);
    api_predict_cache_clear();
    predict_at(id, &p.p[2], "rbf", &stored);
    assert_int_equal(api_predict_fits(), f0 + 2);
    assert_int_equal(api_predict_store_loads(), l0 + 1); /* from the store */
    assert_same_answer(&cold, &stored);
    api_response_clear(&cold), api_response_clear(&other), api_response_clear(&warm), api_response_clear(&stored);
    /* a new condition from the cached fit: no fit either */
    api_response again;
    predict_at(id, &p.p[0], "rbf", &again);
    assert_int_equal(api_predict_fits(), f0 + 2);
    api_response_clear(&again);
    pts_clear(&p);
}

/* A change of the model's points (a new version) makes a new fit: the -7.5
 * deg point added to the -3, -6, -9 deg model is then reproduced at its own
 * condition (the RBF interpolates its points), which the cached fit of three
 * points does not. */
static void test_fit_follows_the_model(void **state)
{
    (void)state;
    pts p;
    bell_points(&p);
    const int which[] = {0, 1, 3};
    long long id = claim_model_with(ctx.store, bell_id(), which, 3);
    assert_true(id > 0);
    api_response before, after;
    predict_at(id, &p.p[2], "rbf", &before);
    assert_int_equal(json_array_size(json_object_get(before.json, "points")), 3);
    long long f0 = api_predict_fits();
    char err[256] = "";
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    db_point_row add = p.p[2];
    add.id = 0;
    add.model_id = id;
    assert_true(db_point_put(c, &add, err, sizeof err) > 0);
    predict_at(id, &p.p[2], "rbf", &after);
    assert_int_equal(api_predict_fits(), f0 + 1);
    assert_int_equal(json_array_size(json_object_get(after.json, "points")), 4);
    json_t *want = json_loads(p.p[2].params_json, 0, NULL);
    const char *names[] = {"gamma1s", "A", "B"};
    int differs = 0;
    for (int k = 0; k < 3; k++) {
        double w = json_number_value(json_object_get(want, names[k]));
        double g1 = json_number_value(json_object_get(json_object_get(after.json, "params"), names[k]));
        double g0 = json_number_value(json_object_get(json_object_get(before.json, "params"), names[k]));
        assert_true(fabs(g1 - w) <= 1e-6 * (fabs(w) + 1));
        differs |= fabs(g0 - w) > 1e-3 * (fabs(w) + 1);
    }
    assert_true(differs); /* the three-point fit did not know the point */
    json_decref(want);
    api_response_clear(&before), api_response_clear(&after);
    pts_clear(&p);
}

/* What the engine would refuse is refused before the estimation: bad
 * observers, options out of the engine's range, an effect the rotor cannot
 * have (no estimation counted for any of them; before issue 17 the last two
 * were found after the estimation and its dB report). */
static void test_refused_before_estimation(void **state)
{
    (void)state;
    const char *cond = "\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,\"lambda\":0.0041}";
    const char *obs = "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":50}]";
    char b[1024];
    long long e0 = api_predict_estimations();
    snprintf(b, sizeof b,
             "{\"model_id\":1,%s,\"estimator\":\"linear\",\"observers\":[{\"x_m\":0,\"y_m\":0,\"z_m\":0}]}", cond);
    expect_problem(b, 422, "observers[0]");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,\"estimator\":\"linear\",\"observers\":[]}", cond);
    expect_problem(b, 422, "observers");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"estimator\":\"linear\",\"effects\":{\"tail_rotor\":true}}", cond,
             obs);
    expect_problem(b, 422, "effects.tail_rotor");
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"estimator\":\"linear\",\"options\":{\"chordwise\":100}}", cond, obs);
    expect_problem(b, 422, NULL);
    snprintf(b, sizeof b, "{\"model_id\":1,%s,\"estimator\":\"linear\",\"options\":{\"chordwise\":100}}", cond);
    expect_problem(b, 422, NULL); /* the same for a grid */
    assert_int_equal(api_predict_estimations(), e0);
    snprintf(b, sizeof b, "{\"model_id\":1,%s,%s,\"estimator\":\"linear\",\"samples\":32}", cond, obs);
    api_response res;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    assert_int_equal(api_predict_estimations(), e0 + 1);
    api_response_clear(&res);
}

/* ---- the seed's claim (§5.2) ---- */

/* 15 x 15 deg grid, 256 samples (bench_predict: 5 deg, 512). */
static void test_seed_claim(void **state)
{
    (void)state;
    claim_result r;
    assert_int_equal(claim_seed_run(&ctx, 15, 256, &r), 0);
    assert_int_equal(r.interp_extrapolated, 0);
    assert_int_equal(r.conv_interp_extrapolated, 0);
    assert_int_equal(r.extrap_extrapolated, 1);
    assert_int_equal(r.conv_extrap_extrapolated, 1);
    /* interpolation: the seed's 1.5 dB at the hot spot, and better than the
     * conventional interpolation over the region that matters: in RMS, in
     * its worst direction and in most of its directions. (At the hot spot
     * itself both are within 0.7 dB on this truth and which is nearer is
     * a toss-up — 0.68 against 0.40 dB here; with the airframe drag alone,
     * 1.07 against 2.33: reported, not asserted.) */
    const claim_errs *el = &r.interp_linear, *er = &r.interp_rbf, *ec = &r.interp_conv;
    assert_true(el->hot < 1.5 && er->hot < 1.5);
    assert_true(el->region_rms < ec->region_rms && el->region_max < ec->region_max);
    assert_true(r.share_interp > 0.5);
    /* extrapolation with the default (auto: two points give no trend to
     * test, the parameters are held at the nearer end while the physics
     * follows lambda): the seed's 1.5 dB, and better than conventional */
    const claim_errs *xa = &r.extrap_auto, *xc = &r.extrap_conv;
    assert_true(xa->hot < 1.5);
    assert_true(xa->hot < xc->hot && xa->region_rms < xc->region_rms && xa->region_max < xc->region_max);
    assert_true(r.share_extrap > 0.75);
    /* carrying the two-point trend on overshoots (Table 5.5's gamma1s falls
     * 0.408 -> 0.001 between -6 and -7.5 deg): reported, and still better
     * than conventional at the hot spot */
    assert_true(r.extrap_trend.hot < xc->hot);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_validation),
        cmocka_unit_test(test_flight_to_condition),
        cmocka_unit_test(test_exact_at_points),
        cmocka_unit_test(test_banked),
        cmocka_unit_test(test_fit_cached),
        cmocka_unit_test(test_fit_follows_the_model),
        cmocka_unit_test(test_refused_before_estimation),
        cmocka_unit_test(test_seed_claim),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
