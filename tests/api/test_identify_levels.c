/* test_identify_levels.c — identification from measurements without time
 * histories (issue 14): an engine-made truth at the OLS baseline (known
 * wake strength gamma0 and roll-up radius rr, 1/rev thrust T1s and drag D0
 * off their defaults) gives BVISPL / LFSPL / OASPL at 8 microphones on a
 * plane 2.3 m below the hub, with deterministic noise of sigma 0.2 dB.
 * - levels only: the fit must reproduce every microphone's true (noise-free)
 *   BVISPL within 0.5 dB; the job says how it came by the harmonics
 *   (searched: no time history) and which parameters the levels determine;
 * - levels + blade 1's C_n M^2 at 0.87 R + tip-vortex centres of the truth's
 *   wake: the same, and the extra kinds determine at least as many
 *   parameters (printed: which).
 * - a parameter the model does not use (Cv with core_growth off) is reported
 *   undetermined, the wake strength gamma0 determined.
 * Small swarm (the test asserts the fit, not the speed). */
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
#include "api/identify.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "server/pool.h"
#include "tests/support/store.h"

static api_ctx ctx;
static pool *compute;
static char dir[64];

#define NOBS 8
static const double mic[NOBS][2] = {{-1.5, 1.2},   {-0.75, 1.6}, {0.0, 1.8},  {-1.5, -1.2},
                                    {-0.75, -1.6}, {0.0, -1.8},  {-2.0, 0.0}, {0.8, 1.0}};
#define MIC_Z (-2.3)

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
static double true_bvispl[NOBS];

/* The truth's dataset: levels (noisy), and with extras its section loads and vortex centres. */
static long long make_dataset(int extras)
{
    engine_rotor rotor = {.blades = 2,
                          .radius_m = 0.957,
                          .chord_m = 0.1039,
                          .thickness_ratio = 0.0971,
                          .twist_deg = -10,
                          .root_cutout = 0.2};
    engine_observer obs[NOBS];
    for (int i = 0; i < NOBS; i++) obs[i] = (engine_observer){mic[i][0], mic[i][1], MIC_Z};
    double p[256];
    unsigned char eff[64];
    effects_defaults(p, eff);
    p[effects_param_index("gamma0")] = 1.3;
    p[effects_param_index("rr")] = 0.9;
    p[effects_param_index("T1s")] = -0.05; /* T0 stays 1: the condition gives C_T */
    p[effects_param_index("D0")] = 0.1;
    engine_options opt = {.samples = 256};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&rotor, obs, NOBS, &opt, err, sizeof err);
    assert_non_null(ws);
    engine_result r;
    assert_int_equal(engine_evaluate(ws, &COND, p, eff, &r, err, sizeof err), 0);
    uint64_t seed = 0x51u;
    json_t *ob = json_array();
    for (int i = 0; i < NOBS; i++) {
        true_bvispl[i] = r.metrics[i].bvispl_db;
        char label[16];
        snprintf(label, sizeof label, "p%d", i);
        json_array_append_new(ob, json_pack("{s:s,s:f,s:f,s:f,s:{s:f,s:f,s:f,s:f}}", "label", label, "x_m", mic[i][0],
                                            "y_m", mic[i][1], "z_m", MIC_Z, "levels", "bvispl_db",
                                            r.metrics[i].bvispl_db + 0.2 * gauss(&seed), "lfspl_db",
                                            r.metrics[i].lfspl_db + 0.2 * gauss(&seed), "oaspl_db",
                                            r.metrics[i].oaspl_db + 0.2 * gauss(&seed), "sigma_db", 0.2));
    }
    json_t *cj = json_pack("{s:s,s:{s:f,s:f,s:f,s:f},s:o}", "label", "baseline", "condition", "mu", COND.mu,
                           "mach_hover", COND.mach_hover, "ct", COND.ct, "lambda", COND.lambda, "observers", ob);
    if (extras) {
        int nsec, nazi;
        const double *rr, *cn;
        assert_int_equal(engine_section_loads(ws, &nsec, &nazi, &rr, &cn, err, sizeof err), 0);
        int i = 0;
        while (i + 2 < nsec && rr[i + 1] < 0.87) i++;
        double t = (0.87 - rr[i]) / (rr[i + 1] - rr[i]);
        json_t *az = json_array(), *c = json_array();
        for (int j = 0; j<nazi; j += nazi / 72> 0 ? nazi / 72 : 1) {
            json_array_append_new(az, json_real(360.0 * j / nazi));
            double v = (1 - t) * cn[(size_t)j * nsec + i] + t * cn[(size_t)j * nsec + i + 1];
            json_array_append_new(c, json_real(v));
        }
        json_object_set_new(cj, "section_loads",
                            json_pack("{s:f,s:o,s:o}", "r_over_R", 0.87, "azimuth_deg", az, "cn_m2", c));
        double vx[400], vy[400], vz[400], vc[400], va[400];
        int got = 0;
        assert_int_equal(
            engine_tip_vortex_at(ws, &COND, p, eff, 20.0, 0, 400, vx, vy, vz, vc, va, &got, err, sizeof err), 0);
        json_t *vs = json_array();
        for (int k = 0; k < got; k++)
            if (va[k] > 30 && va[k] < 400 && k % 4 == 0)
                json_array_append_new(
                    vs, json_pack("{s:f,s:f,s:f,s:f}", "psi_ref_deg", 20.0, "x_m", vx[k], "y_m", vy[k], "z_m", vz[k]));
        assert_true(json_array_size(vs) >= 3);
        json_object_set_new(cj, "vortices", vs);
    }
    engine_workspace_free(ws);
    json_t *ds = json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:[o]}", "name", "OLS levels, synthetic truth",
                           "source", "synthetic", "rotor", "name", "OLS 1/7", "blades", 2, "radius_m", 0.957, "chord_m",
                           0.1039, "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2, "conditions", cj);
    long long id = ts_post_dataset(&ctx, ds);
    json_decref(ds);
    assert_true(id > 0);
    return id;
}

/* Runs the identification of dataset ds (extra: more request members, or
 * NULL for the test's search and swarm); the model's first point (owned). */
static json_t *identify_with(long long ds, const char *extra, int *determined)
{
    char err[256], body[512];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    snprintf(body, sizeof body, "{\"dataset_id\":%lld,\"seed\":3,%s}", ds,
             extra ? extra : "\"search\":[\"gamma0\",\"rr\"],\"swarm\":{\"particles\":16,\"iterations\":25}");
    int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "lv:1:0", 600, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "lv:1:0", .stop = &stop, .lease_s = 600};
    int rc = api_identify_run(&ctx, c, &row, &env);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    assert_int_equal(rc, 0);
    json_t *result = json_loads(row.result_json ? row.result_json : "{}", 0, NULL);
    assert_non_null(json_object_get(result, "identifiability"));
    json_decref(result);
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", (long long)row.model_id);
    db_job_clear(&row);
    api_request req = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    json_t *pt = json_deep_copy(json_array_get(json_object_get(res.json, "points"), 0));
    /* the kind weights it was fitted with are the model's (diagnose weighs its residuals by them): 1 each here */
    json_t *kw = json_object_get(json_object_get(res.json, "report"), "kind_weights");
    assert_non_null(kw);
    assert_true(json_number_value(json_object_get(kw, "levels")) == 1);
    api_response_clear(&res);
    json_t *idf = json_object_get(json_object_get(pt, "fit"), "identifiability");
    assert_non_null(idf);
    const char *k;
    json_t *v;
    *determined = 0;
    printf("  determined:");
    json_object_foreach(idf, k, v) if (json_is_true(json_object_get(v, "determined")))
    {
        printf(" %s", k);
        (*determined)++;
    }
    printf("\n  not determined:");
    json_object_foreach(idf, k, v) if (!json_is_true(json_object_get(v, "determined"))) printf(" %s", k);
    printf("\n  params:");
    const char *names[] = {"gamma0", "rr", "T0", "T1c", "T1s", "D0"};
    for (int i = 0; i < 6; i++)
        printf(" %s %.3f", names[i], json_number_value(json_object_get(json_object_get(pt, "params"), names[i])));
    printf(" (truth gamma0 1.3 rr 0.9 T0 1 T1c 0 T1s -0.05 D0 0.1)\n");
    return pt;
}

static json_t *identify(long long ds, int *determined) { return identify_with(ds, NULL, determined); }

static void check_levels(json_t *pt)
{
    json_t *fit = json_object_get(pt, "fit");
    json_t *h = json_object_get(fit, "harmonics");
    assert_string_equal(json_string_value(json_object_get(h, "mode")), "searched");
    json_t *lo = json_object_get(json_object_get(json_object_get(fit, "kinds"), "levels"), "observers");
    assert_int_equal(json_array_size(lo), NOBS);
    double worst = 0;
    for (int i = 0; i < NOBS; i++) {
        double m = json_number_value(json_object_get(json_array_get(lo, (size_t)i), "bvispl_db"));
        double d = m - true_bvispl[i];
        printf("  p%d BVISPL truth %.2f model %.2f (%+.2f dB)\n", i, true_bvispl[i], m, d);
        if (fabs(d) > worst) worst = fabs(d);
    }
    printf("  worst BVISPL miss %.2f dB (held to 0.5)\n", worst);
    assert_true(worst <= 0.5);
}

static int det_levels = -1;

static void levels_only(void **state)
{
    (void)state;
    long long ds = make_dataset(0);
    json_t *pt = identify(ds, &det_levels);
    check_levels(pt);
    json_decref(pt);
}

static void levels_loads_vortices(void **state)
{
    (void)state;
    long long ds = make_dataset(1);
    int det = 0;
    json_t *pt = identify(ds, &det);
    check_levels(pt);
    json_t *k = json_object_get(json_object_get(pt, "fit"), "kinds");
    assert_non_null(json_object_get(k, "section_loads"));
    assert_non_null(json_object_get(k, "vortices"));
    printf("  determined: levels only %d, with loads and vortices %d\n", det_levels, det);
    assert_true(det >= det_levels);
    json_decref(pt);
}

/* A parameter the model does not use is flat in the objective: reported
 * undetermined (core_growth off: the core radius ignores Cv, eq. 2.36),
 * while the wake strength the levels depend on is determined. */
static void unused_parameter_undetermined(void **state)
{
    (void)state;
    long long ds = make_dataset(0);
    int det = 0;
    json_t *pt = identify_with(ds,
                               "\"effects\":{\"core_growth\":false},\"search\":[\"gamma0\",\"Cv\"],"
                               "\"swarm\":{\"particles\":8,\"iterations\":6,\"refine\":false}",
                               &det);
    json_t *idf = json_object_get(json_object_get(pt, "fit"), "identifiability");
    json_t *cv = json_object_get(idf, "Cv"), *g0 = json_object_get(idf, "gamma0");
    printf("  Cv: %s\n  gamma0: %s\n", json_string_value(json_object_get(cv, "reason")),
           json_string_value(json_object_get(g0, "reason")));
    assert_true(json_is_false(json_object_get(cv, "determined")));
    assert_true(json_is_true(json_object_get(g0, "determined")));
    json_decref(pt);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(levels_only),
        cmocka_unit_test(levels_loads_vortices),
        cmocka_unit_test(unused_parameter_undetermined),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
