/* test_diagnose_levels.c — diagnose on level maps (issue 14). An engine-made
 * truth at the OLS baseline gives BVISPL / LFSPL / OASPL on a 5 x 5
 * microphone grid on a plane 2.3 m below the hub, with deterministic
 * Gaussian noise of sigma 0.3 dB (declared as sigma_db). The stored model is
 * the truth's own parameter vector without the hidden effect, its searched
 * parameters gamma0 and rr (they re-adjust: the screening projects them out).
 * - hidden ground reflection (a rigid floor 3.5 m below the hub, 1.2 m
 *   under the microphones): diagnose ranks ground_reflection first, beyond
 *   the noise, and its confirmation re-fit brings the chi-squared per
 *   residual (1 at the noise by construction of sigma_db) to within 1.5,
 *   from a model error many times the noise;
 * - no hidden effect (the model is the truth): no candidate is significant
 *   and the residual is reported at the noise floor (chi2 - nu below
 *   6 sqrt(2 nu): for unit-variance noise a false alarm rarer than 1e-8);
 * - mixed: two pressure time histories beside the levels, hidden ground:
 *   the answer carries the measurement block and ground_reflection leads the
 *   combined ranking.
 * - kind_weights: levels and blade section loads (C_n M^2 at 0.87 R, some
 *   72 azimuths, noise 0.002 declared as sigma_cn_m2), hidden ground. A floor changes
 *   what the microphones hear, never the blade's loading, so the floor is
 *   visible in the levels only: weighted 1 each, ground_reflection leads and
 *   is significant; with kind_weights levels:0 (the query's, as in an
 *   /identify request) the levels leave the residual: the residuals are the
 *   loads alone (those of weight 1 less the 3 x 25 levels), the model's chi2 sits at their noise floor and no
 *   candidate, ground_reflection above all, is significant. */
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
#include "api/validate.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "server/pool.h"
#include "tests/support/store.h"

static api_ctx ctx;
static pool *compute;
static char dir[64];

#define NG         5
#define NOBS       (NG * NG)
#define MIC_Z      (-2.3)
#define SIGMA      0.3
#define NTH        2     /* time-history observers of the mixed dataset */
#define LOAD_SIGMA 0.002 /* C_n M^2 */

static int setup(void **state)
{
    (void)state;
    int rc = ts_store_open(&ctx, dir, 0);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[128];
    compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err);
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = cores > 0 ? (int)cores : 1;
    return rc;
}

static int teardown(void **state)
{
    (void)state;
    pool_free(compute);
    return ts_store_close(&ctx, dir);
}

static double gauss(uint64_t *s)
{
    double u[2];
    for (int k = 0; k < 2; k++) {
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        u[k] = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

static const engine_condition COND = {
    .mu = 0.164, .mach_hover = 0.620, .ct = 0.0054, .lambda = 0.0135, .density_kg_m3 = 1.225, .sound_speed_m_s = 340.3};
static const engine_rotor ROTOR = {
    .blades = 2, .radius_m = 0.957, .chord_m = 0.1039, .thickness_ratio = 0.0971, .twist_deg = -10, .root_cutout = 0.2};

static void truth_params(double *p, unsigned char *eff)
{
    effects_defaults(p, eff);
    p[effects_param_index("gamma0")] = 1.3;
    p[effects_param_index("rr")] = 0.9;
    p[effects_param_index("T1s")] = -0.05;
    p[effects_param_index("D0")] = 0.1;
}

static json_t *call(const char *method, const char *path, json_t *body, long *status)
{
    char p[512], *q;
    snprintf(p, sizeof p, "%s", path);
    q = strchr(p, '?');
    if (q) *q++ = 0;
    api_request req = {.method = method, .path = p, .query = q, .body = body, .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    *status = res.status;
    json_t *j = res.json ? json_incref(res.json) : NULL;
    api_response_clear(&res);
    return j;
}

/* The dataset of the truth (ground: a floor at that height below the hub, 0: none), with NTH time histories when
 * mixed; its id. */
static long long make_dataset_l(double ground, int mixed, int loads, uint64_t seed)
{
    seed = seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull; /* a small seed would start xorshift on outliers */
    engine_observer obs[NOBS + NTH];
    for (int i = 0; i < NOBS; i++) obs[i] = (engine_observer){-2.0 + (i % NG), -2.0 + (i / NG), MIC_Z};
    obs[NOBS] = (engine_observer){-1.5, 1.5, -1.2}, obs[NOBS + 1] = (engine_observer){-1.5, -1.5, -1.2};
    double p[256];
    unsigned char eff[64];
    truth_params(p, eff);
    if (ground > 0) {
        eff[effects_find("ground_reflection")] = 1;
        p[effects_param_index("ground_reflection.height_m")] = ground;
    }
    engine_options opt = {.samples = 256};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&ROTOR, obs, NOBS + NTH, &opt, err, sizeof err);
    assert_non_null(ws);
    engine_result r;
    assert_int_equal(engine_evaluate(ws, &COND, p, eff, &r, err, sizeof err), 0);
    json_t *ob = json_array();
    for (int i = 0; i < NOBS; i++) {
        char label[16];
        snprintf(label, sizeof label, "m%02d", i);
        json_array_append_new(ob, json_pack("{s:s,s:f,s:f,s:f,s:{s:f,s:f,s:f,s:f}}", "label", label, "x_m", obs[i].x_m,
                                            "y_m", obs[i].y_m, "z_m", MIC_Z, "levels", "bvispl_db",
                                            r.metrics[i].bvispl_db + SIGMA * gauss(&seed), "lfspl_db",
                                            r.metrics[i].lfspl_db + SIGMA * gauss(&seed), "oaspl_db",
                                            r.metrics[i].oaspl_db + SIGMA * gauss(&seed), "sigma_db", SIGMA));
    }
    if (mixed) {
        double period = 2 * M_PI * ROTOR.radius_m / (COND.mach_hover * COND.sound_speed_m_s), rms = 0;
        for (int k = 0; k < 256; k++) rms += pow(r.pressure_pa[(size_t)NOBS * 256 + k], 2) / 256;
        double noise = 0.02 * sqrt(rms);
        for (int o = NOBS; o < NOBS + NTH; o++) {
            json_t *pa = json_array();
            for (int k = 0; k < 256; k++)
                json_array_append_new(pa, json_real(r.pressure_pa[(size_t)o * 256 + k] + noise * gauss(&seed)));
            json_array_append_new(ob,
                                  json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:f}", "label", o == NOBS ? "th_adv" : "th_ret",
                                            "x_m", obs[o].x_m, "y_m", obs[o].y_m, "z_m", obs[o].z_m, "sample_rate_hz",
                                            256 / period, "pressure_pa", pa, "noise_pa", noise));
        }
    }
    json_t *cj = json_pack("{s:s,s:{s:f,s:f,s:f,s:f},s:s,s:o}", "label", "baseline", "condition", "mu", COND.mu,
                           "mach_hover", COND.mach_hover, "ct", COND.ct, "lambda", COND.lambda, "phase_reference",
                           "once_per_rev", "observers", ob);
    if (loads) { /* C_n M^2 of blade 1 at 0.87 R (interpolated between the engine's stations), 72 azimuths */
        int nsec, nazi;
        const double *rr, *cn;
        assert_int_equal(engine_section_loads(ws, &nsec, &nazi, &rr, &cn, err, sizeof err), 0);
        int i = 0;
        while (i + 2 < nsec && rr[i + 1] < 0.87) i++;
        double t = (0.87 - rr[i]) / (rr[i + 1] - rr[i]);
        json_t *az = json_array(), *c = json_array();
        int step = nazi / 72 > 0 ? nazi / 72 : 1;
        for (int j = 0; j < nazi; j += step) {
            json_array_append_new(az, json_real(360.0 * j / nazi));
            double v = (1 - t) * cn[(size_t)j * nsec + i] + t * cn[(size_t)j * nsec + i + 1];
            json_array_append_new(c, json_real(v + LOAD_SIGMA * gauss(&seed)));
        }
        json_object_set_new(
            cj, "section_loads",
            json_pack("{s:f,s:o,s:o,s:f}", "r_over_R", 0.87, "azimuth_deg", az, "cn_m2", c, "sigma_cn_m2", LOAD_SIGMA));
    }
    engine_workspace_free(ws);
    json_t *ds = json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:[o]}", "name", "OLS levels, hidden effect",
                           "source", "synthetic", "rotor", "name", "OLS 1/7", "blades", 2, "radius_m", 0.957, "chord_m",
                           0.1039, "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2, "conditions", cj);
    long st;
    json_t *res = call("POST", "/datasets", ds, &st);
    json_decref(ds);
    if (st != 201) fail_msg("POST /datasets %ld: %s", st, json_dumps(res, 0));
    long long id = json_integer_value(json_object_get(res, "id"));
    json_decref(res);
    return id;
}

static long long make_dataset(double ground, int mixed, uint64_t seed)
{
    return make_dataset_l(ground, mixed, 0, seed);
}

/* A model of the truth's parameters without any hidden effect, searched gamma0 and rr. */
static long long make_model_r(long long ds, double ground, const char *report)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    double p[256];
    unsigned char eff[64];
    truth_params(p, eff);
    if (ground > 0) p[effects_param_index("ground_reflection.height_m")] = ground;
    json_t *pj = api_params_json(p);
    char *ptext = json_dumps(pj, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(pj);
    db_point_row pt = {.mu = COND.mu,
                       .mach_hover = COND.mach_hover,
                       .ct = COND.ct,
                       .lambda = COND.lambda,
                       .label = "baseline",
                       .params_json = ptext,
                       .fit_json = "{}"};
    db_model_row m = {.rotor_id = db_dataset_rotor(c, ds),
                      .dataset_id = ds,
                      .name = "truth without the hidden effect",
                      .mode = "per_condition",
                      .effects_json = ground > 0 ? "{\"ground_reflection\":true}" : "{}",
                      .report_json = (char *)report};
    int64_t id = db_model_put_points(c, &m, &pt, 1, err, sizeof err);
    free(ptext);
    if (id <= 0) fail_msg("model: %s", err);
    return id;
}

static long long make_model_g(long long ds, double ground)
{
    return make_model_r(ds, ground, "{\"searched\":[\"gamma0\",\"rr\"],\"p\":2}");
}

static long long make_model(long long ds) { return make_model_g(ds, 0); }

static json_t *diagnose_q(long long model, long long ds, const char *extra, long *st)
{
    char path[256];
    snprintf(path, sizeof path, "/models/%lld/diagnose?dataset=%lld&confirm=1&confirm_iterations=40%s", model, ds,
             extra);
    double t0 = api_now_s();
    json_t *d = call("GET", path, NULL, st);
    printf("  diagnose took %.1f s\n", api_now_s() - t0);
    if (*st != 200) fail_msg("diagnose %ld: %s", *st, json_dumps(d, 0));
    return d;
}

static json_t *diagnose(long long model, long long ds, long *st) { return diagnose_q(model, ds, "", st); }

static double getn(json_t *j, const char *k) { return json_number_value(json_object_get(j, k)); }

static void print_cands(json_t *cands, int n)
{
    for (size_t i = 0; i < json_array_size(cands) && (int)i < n; i++) {
        json_t *c = json_array_get(cands, i);
        printf("  #%zu %-18s score %9.2f dof %lld share %.3f%s\n", i + 1,
               json_string_value(json_object_get(c, "effect")), getn(c, "score"),
               (long long)json_integer_value(json_object_get(c, "dof")), getn(c, "explained_share"),
               json_is_true(json_object_get(c, "significant")) ? " significant" : "");
    }
}

static void hidden_ground(void **state)
{
    (void)state;
    long long ds = make_dataset(3.5, 0, 0x1234u), model = make_model(ds);
    long st;
    json_t *d = diagnose(model, ds, &st);
    json_t *cands = json_object_get(d, "candidates"), *c0 = json_array_get(cands, 0), *c1 = json_array_get(cands, 1);
    double n = getn(d, "residuals");
    print_cands(cands, 4);
    printf("  model chi2 %.1f over %.0f residuals (%.2f per residual; noise 1)\n", getn(d, "error"), n,
           getn(d, "error") / n);
    printf("  residual: %s\n", json_string_value(json_object_get(d, "residual_text")));
    printf("  first: %s\n", json_string_value(json_object_get(json_object_get(c0, "evidence"), "summary")));
    printf("  confirmed chi2 %.1f (%.2f per degree of freedom), height %.2f m (truth 3.5)\n",
           getn(c0, "confirmed_chi2"), getn(c0, "confirmed_reduced_chi2"),
           getn(json_object_get(json_object_get(c0, "evidence"), "suggested_params"), "ground_reflection.height_m"));
    assert_string_equal(json_string_value(json_object_get(c0, "effect")), "ground_reflection");
    assert_true(json_is_true(json_object_get(c0, "significant")));
    assert_true(getn(c0, "score") > 2 * getn(c1, "score"));
    assert_true(getn(d, "error") / n > 4); /* the model without the floor is far from the noise */
    assert_true(getn(c0, "confirmed_reduced_chi2") < 1.5);
    assert_true(json_is_true(json_object_get(c0, "confirmed")));
    double hgt =
        getn(json_object_get(json_object_get(c0, "evidence"), "suggested_params"), "ground_reflection.height_m");
    assert_true(fabs(hgt - 3.5) < 0.35); /* the floor's depth is what the re-fit finds */
    json_decref(d);
    /* the noise floor's scale: the truth with its floor sits at one per residual */
    d = diagnose(make_model_g(ds, 3.5), ds, &st);
    printf("  the truth with its floor: chi2 %.1f over %.0f residuals\n", getn(d, "error"), getn(d, "residuals"));
    assert_true(getn(d, "error") / getn(d, "residuals") < 1.5);
    json_decref(d);
}

static void no_hidden_effect(void **state)
{
    (void)state;
    long long ds = make_dataset(0, 0, 0x777u), model = make_model(ds);
    long st;
    json_t *d = diagnose(model, ds, &st);
    json_t *cands = json_object_get(d, "candidates"), *u = json_object_get(d, "unexplained");
    print_cands(cands, 3);
    printf("  model chi2 %.1f over %.0f residuals (noise alone: %.0f +- %.0f)\n", getn(d, "error"),
           getn(d, "residuals"), getn(d, "residuals"), sqrt(2 * getn(d, "residuals")));
    printf("  residual chi2 %.1f over %.0f dof, threshold %.1f: %s\n", getn(u, "chi2"), getn(u, "degrees_of_freedom"),
           getn(u, "threshold_chi2"), json_string_value(json_object_get(u, "summary")));
    for (size_t i = 0; i < json_array_size(cands); i++)
        assert_false(json_is_true(json_object_get(json_array_get(cands, i), "significant")));
    assert_true(json_is_false(json_object_get(u, "beyond_noise")));
    json_decref(d);
}

static void mixed_dataset(void **state)
{
    (void)state;
    long long ds = make_dataset(3.5, 1, 0x99u), model = make_model(ds);
    long st;
    json_t *d = diagnose(model, ds, &st);
    json_t *cands = json_object_get(d, "candidates"), *c0 = json_array_get(cands, 0);
    json_t *mx = json_object_get(d, "measurements");
    assert_non_null(mx);
    for (size_t i = 0; i < json_array_size(cands) && i < 3; i++) {
        json_t *c = json_array_get(cands, i);
        printf("  #%zu %-18s pressure score %.1f, levels score %.1f, combined %.1f\n", i + 1,
               json_string_value(json_object_get(c, "effect")), getn(c, "score"),
               getn(json_object_get(c, "measurements"), "score"), getn(c, "combined_score"));
    }
    assert_string_equal(json_string_value(json_object_get(c0, "effect")), "ground_reflection");
    assert_string_equal(
        json_string_value(json_object_get(json_array_get(json_object_get(mx, "candidates"), 0), "effect")),
        "ground_reflection");
    json_decref(d);
}

static json_t *cand_of(json_t *cands, const char *effect)
{
    for (size_t i = 0; i < json_array_size(cands); i++)
        if (!strcmp(json_string_value(json_object_get(json_array_get(cands, i), "effect")), effect))
            return json_array_get(cands, i);
    return NULL;
}

static void kind_weights(void **state)
{
    (void)state;
    long long ds = make_dataset_l(3.5, 0, 1, 0x4242u), model = make_model(ds);
    long st;
    json_t *d = diagnose(model, ds, &st);
    json_t *cands = json_object_get(d, "candidates"), *c0 = json_array_get(cands, 0);
    double n_all = getn(d, "residuals");
    printf("  weights 1 each: chi2 %.1f over %.0f residuals\n", getn(d, "error"), n_all);
    print_cands(cands, 3);
    assert_string_equal(json_string_value(json_object_get(c0, "effect")), "ground_reflection");
    assert_true(json_is_true(json_object_get(c0, "significant")));
    json_decref(d);
    /* a weight that is not a number, and a kind that does not exist, are refused naming the field */
    char path[160];
    snprintf(path, sizeof path, "/models/%lld/diagnose?dataset=%lld&kind_weights=levels:x", model, ds);
    json_t *e = call("GET", path, NULL, &st);
    assert_int_equal(st, 422);
    assert_string_equal(json_string_value(json_object_get(e, "field")), "kind_weights.levels");
    json_decref(e);
    snprintf(path, sizeof path, "/models/%lld/diagnose?dataset=%lld&kind_weights=noise:1", model, ds);
    e = call("GET", path, NULL, &st);
    assert_true(st == 400 || st == 422);
    json_decref(e);
    d = diagnose_q(model, ds, "&kind_weights=levels:0", &st);
    cands = json_object_get(d, "candidates");
    json_t *g = cand_of(cands, "ground_reflection");
    double n = getn(d, "residuals");
    printf("  kind_weights levels:0: chi2 %.1f over %.0f residuals (noise alone %.0f +- %.0f)\n", getn(d, "error"), n,
           n, sqrt(2 * n));
    print_cands(cands, 3);
    assert_int_equal((int)n, (int)n_all - 3 * NOBS); /* the loads alone: the 25 observers' 3 levels each gone */
    assert_true(fabs(getn(d, "error") - n) < 6 * sqrt(2 * n)); /* the model's loads are the truth's */
    for (size_t i = 0; i < json_array_size(cands); i++)
        assert_false(json_is_true(json_object_get(json_array_get(cands, i), "significant")));
    assert_non_null(g);
    printf("  ground_reflection: score %.3g on the loads\n", getn(g, "score"));
    assert_true(getn(g, "score") < getn(g, "dof") + 6 * sqrt(2 * getn(g, "dof")) + 1);
    assert_true(getn(json_object_get(d, "kind_weights"), "levels") == 0);
    json_decref(d);
    /* no kind_weights in the query: those the model was identified with (its report's) */
    long long m0 = make_model_r(
        ds, 0, "{\"searched\":[\"gamma0\",\"rr\"],\"p\":2,\"kind_weights\":{\"levels\":0,\"section_loads\":1}}");
    d = diagnose(m0, ds, &st);
    printf("  a model identified with levels weighted 0: %.0f residuals, first %s\n", getn(d, "residuals"),
           json_string_value(json_object_get(json_array_get(json_object_get(d, "candidates"), 0), "effect")));
    assert_int_equal((int)getn(d, "residuals"), (int)n_all - 3 * NOBS);
    assert_false(
        json_is_true(json_object_get(cand_of(json_object_get(d, "candidates"), "ground_reflection"), "significant")));
    json_decref(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hidden_ground),
        cmocka_unit_test(no_hidden_effect),
        cmocka_unit_test(mixed_dataset),
        cmocka_unit_test(kind_weights),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
