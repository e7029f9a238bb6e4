/* test_diagnose.c — compare and diagnose on data with a hidden effect
 * (issue 6). Each scenario makes measurements with the engine and an
 * effect the model lacks (plus Gaussian noise of known sigma), identifies a
 * model without it (the identification job, in-process on a store),
 * then asserts that (1) compare puts the failure in the right bands and
 * directions, (2) diagnose ranks the hidden effect first, well clear of the
 * second, (3) re-identification with it (parent_model_id + effects) makes the
 * error fall by at least half and to within 1.5 x the noise floor, and that
 * GET /models/{id}/history shows the fall. A perturbation in no catalogue
 * entry (one blade carrying more thrust than the other) must come out
 * unexplained, in the non-blade-passage harmonics; registered through the
 * effect interface (tests/support/dissimilar_effect.c, effects_register)
 * it is then found and the error falls. */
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

#include "api/identify.h"
#include "tests/support/store.h"
#include "engine/effects.h"
#include "tests/support/dissimilar_effect.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* One request through the route table, as the CLI and the server make it. */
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

/* ---- scenarios ---- */

#define OLS_ROTOR                                                                     \
    "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2"
#define TAIL_BLOCK                                                                               \
    ",\"tail_rotor\":{\"blades\":2,\"radius_m\":0.18,\"chord_m\":0.03,\"thickness_ratio\":0.12," \
    "\"root_cutout\":0.2,\"speed_ratio\":5.5,\"x_m\":1.15,\"y_m\":0.0,\"z_m\":0.05,\"axis\":\"+y\"}"

/* observers at 3.25 m: in-plane ahead, advancing, retreating; below
 * advancing, below retreating, below aft */
static const double OBS[6][2] = {{180, 0}, {90, 5}, {270, 5}, {120, 35}, {240, 35}, {20, 30}};
static const char *const OLAB[6] = {"ahead0", "adv5", "ret5", "adv35", "ret35", "aft30"};

typedef struct {
    const char *name;
    const char *rotor; /* JSON */
    int ncond;
    double cond[6][4];         /* mu, mach_hover, ct, lambda */
    const char *truth_effects; /* JSON object over the defaults */
    const char *truth_params;
    const char *fit_effects; /* the model's effects (the hidden one off) */
    const char *hidden;      /* the effect to find (NULL: none in the catalogue) */
    const char *search;      /* JSON array: searched parameters of the baseline fit */
    const char *search_with; /* ... and of the re-identification with the effect */
    const char *mode;
    double noise_pa;
    int samples;
} scenario;

static unsigned long long rng = 88172645463325252ull;
static double gauss(void)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        u[i] = ((rng >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

static json_t *merged(const char *a) { return a ? json_loads(a, 0, NULL) : json_object(); }

/* The dataset: engine signals with the truth's effects, plus noise. */
static long make_dataset(const scenario *s)
{
    json_t *conds = json_array();
    for (int c = 0; c < s->ncond; c++) {
        json_t *cond = json_pack("{s:f,s:f,s:f,s:f}", "mu", s->cond[c][0], "mach_hover", s->cond[c][1], "ct",
                                 s->cond[c][2], "lambda", s->cond[c][3]);
        json_t *obs = json_array();
        for (int o = 0; o < 6; o++)
            json_array_append_new(obs, json_pack("{s:s,s:f,s:f,s:f}", "label", OLAB[o], "azimuth_deg", OBS[o][0],
                                                 "elevation_deg", OBS[o][1], "radius_m", 3.25));
        json_t *rq = json_pack("{s:o,s:O,s:o,s:o,s:o,s:i}", "rotor", json_loads(s->rotor, 0, NULL), "condition", cond,
                               "effects", merged(s->truth_effects), "params", merged(s->truth_params), "observers", obs,
                               "samples", s->samples);
        long st;
        json_t *th = call("POST", "/timehistory", rq, &st);
        json_decref(rq);
        if (st != 200) fail_msg("%s: /timehistory %ld %s", s->name, st, json_dumps(th, 0));
        json_t *dobs = json_array();
        for (int o = 0; o < 6; o++) {
            json_t *p = json_object_get(json_array_get(json_object_get(th, "observers"), (size_t)o), "pressure_pa");
            json_t *pn = json_array();
            for (size_t i = 0; i < json_array_size(p); i++)
                json_array_append_new(pn, json_real(json_number_value(json_array_get(p, i)) + s->noise_pa * gauss()));
            json_array_append_new(dobs, json_pack("{s:s,s:f,s:f,s:f,s:O,s:o,s:f}", "label", OLAB[o], "azimuth_deg",
                                                  OBS[o][0], "elevation_deg", OBS[o][1], "radius_m", 3.25,
                                                  "sample_rate_hz", json_object_get(th, "sample_rate_hz"),
                                                  "pressure_pa", pn, "noise_pa", s->noise_pa));
        }
        char label[32];
        snprintf(label, sizeof label, "c%d", c + 1);
        json_array_append_new(conds, json_pack("{s:s,s:o,s:s,s:o}", "label", label, "condition", cond,
                                               "phase_reference", "once_per_rev", "observers", dobs));
        json_decref(th);
    }
    json_t *ds = json_pack("{s:s,s:s,s:o,s:o}", "name", s->name, "source", "simulation", "rotor",
                           json_loads(s->rotor, 0, NULL), "conditions", conds);
    long st;
    json_t *r = call("POST", "/datasets", ds, &st);
    json_decref(ds);
    if (st != 201) fail_msg("%s: /datasets %ld %s", s->name, st, json_dumps(r, 0));
    long id = (long)json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    return id;
}

/* POST /identify, then run the job here; returns the model id. */
static long identify(long dataset, const scenario *s, const char *effects, const char *search, long parent)
{
    json_t *b = json_pack("{s:i,s:s,s:o,s:o,s:{s:i,s:i,s:i},s:i}", "dataset_id", (int)dataset, "mode", s->mode,
                          "effects", merged(effects), "search", json_loads(search, 0, NULL), "swarm", "particles", 16,
                          "iterations", 12, "stall_generations", 6, "seed", 3);
    if (parent) json_object_set_new(b, "parent_model_id", json_integer(parent));
    long st;
    json_t *r = call("POST", "/identify", b, &st);
    json_decref(b);
    if (st != 202) fail_msg("%s: /identify %ld %s", s->name, st, json_dumps(r, 0));
    json_decref(r);
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    db_job_row row = {0};
    int64_t jid = db_job_claim(c, "test:1:0", 60, &row);
    assert_true(jid > 0);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:0", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_identify_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, jid, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("%s: job %s: %s", s->name, row.state, row.error ? row.error : "");
    long mid = (long)row.model_id;
    db_job_clear(&row);
    return mid;
}

static json_t *get(const char *fmt, long a, long b)
{
    char path[256];
    snprintf(path, sizeof path, fmt, a, b);
    long st;
    json_t *j = call("GET", path, NULL, &st);
    if (st != 200) fail_msg("GET %s: %ld %s", path, st, j ? json_dumps(j, 0) : "");
    return j;
}

static double share_of(const json_t *bands, const char *band)
{
    return json_number_value(json_object_get(json_object_get(bands, band), "share"));
}

static const char *worst_dir(const json_t *cmp, const char *axis)
{
    return json_string_value(json_object_get(
        json_object_get(json_object_get(json_object_get(json_object_get(cmp, "summary"), "directions"), "worst"), axis),
        "worst"));
}

static void print_compare(const scenario *s, const json_t *cmp)
{
    const json_t *sum = json_object_get(cmp, "summary");
    printf("  [%s] compare: error %.4g (noise floor %.4g); %s\n", s->name,
           json_number_value(json_object_get(cmp, "error")), json_number_value(json_object_get(cmp, "noise_floor")),
           json_string_value(json_object_get(sum, "text")));
}

static void test_compare_shapes(void **state)
{
    (void)state;
    scenario s = {"compare shapes",
                  OLS_ROTOR "}",
                  2,
                  {{0.164, 0.62, 0.0054, 0.0135}, {0.164, 0.62, 0.0054, 0.0095}},
                  NULL,
                  "{\"gamma0\":1.1}",
                  "{\"unsteady_aero\":false}",
                  "unsteady_aero",
                  "[\"gamma0\"]",
                  NULL,
                  "per_condition",
                  0.05,
                  128};
    long ds = make_dataset(&s);
    long mid = identify(ds, &s, s.fit_effects, s.search, 0);
    json_t *cmp = get("/models/%ld/compare?dataset=%ld", mid, ds);
    print_compare(&s, cmp);
    json_t *conds = json_object_get(cmp, "conditions");
    assert_int_equal(json_array_size(conds), 2);
    json_t *o = json_array_get(json_object_get(json_array_get(conds, 0), "observers"), 0);
    assert_int_equal(json_array_size(json_object_get(o, "measured_pa")), 128);
    assert_int_equal(json_array_size(json_object_get(o, "residual_pa")), 128);
    assert_non_null(json_object_get(json_object_get(o, "delta"), "bvispl_db"));
    assert_non_null(json_object_get(json_object_get(o, "residual_bands"), "non_blade_passage"));
    double r0 = json_number_value(json_array_get(json_object_get(o, "residual_pa"), 5));
    double m0 = json_number_value(json_array_get(json_object_get(o, "measured_pa"), 5));
    double d0 = json_number_value(json_array_get(json_object_get(o, "modelled_pa"), 5));
    assert_true(fabs(r0 - (m0 - d0)) < 1e-9);
    /* the error is the identification's own */
    json_t *model = get("/models/%ld", mid, 0);
    double fit_err = json_number_value(json_object_get(json_object_get(model, "report"), "error"));
    assert_true(fabs(fit_err - json_number_value(json_object_get(cmp, "error"))) < 1e-6 * (1 + fit_err));
    json_t *trends = json_object_get(json_object_get(cmp, "summary"), "trends");
    assert_true(json_array_size(trends) > 0);
    assert_string_equal(json_string_value(json_object_get(json_array_get(trends, 0), "parameter")), "lambda");
    json_decref(model);
    json_decref(cmp);
    long st;
    json_t *e = call("GET", "/models/999/compare?dataset=1", NULL, &st);
    assert_int_equal(st, 404);
    json_decref(e);
    char path[128];
    snprintf(path, sizeof path, "/models/%ld/compare", mid);
    e = call("GET", path, NULL, &st);
    assert_int_equal(st, 400);
    json_decref(e);
}

/* ---- the loop on one scenario ---- */

typedef struct {
    long ds, m1, m2;
    double e1, e2, floor, top_share, second_share;
    const char *top;
    json_t *cmp, *dx, *dx2;
} loop_result;

static double model_error(long mid)
{
    json_t *m = get("/models/%ld", mid, 0);
    double e = json_number_value(json_object_get(json_object_get(m, "report"), "error"));
    json_decref(m);
    return e;
}

static void print_diagnosis(const char *name, const json_t *dx)
{
    json_t *c = json_object_get(dx, "candidates");
    printf("  [%s] diagnose: error %.4g, noise floor %.4g\n", name, json_number_value(json_object_get(dx, "error")),
           json_number_value(json_object_get(dx, "noise_floor")));
    for (size_t i = 0; i < json_array_size(c) && i < 3; i++) {
        json_t *k = json_array_get(c, i);
        printf("    %zu. %-18s share %.3f  score %.4g  reduction %.3f  confirmed %s%.4g\n", i + 1,
               json_string_value(json_object_get(k, "effect")),
               json_number_value(json_object_get(k, "explained_share")), json_number_value(json_object_get(k, "score")),
               json_number_value(json_object_get(k, "expected_error_reduction")),
               json_object_get(k, "confirmed_error") ? "" : "-",
               json_number_value(json_object_get(k, "confirmed_error")));
    }
    if (json_array_size(c))
        printf("    evidence: %s\n",
               json_string_value(json_object_get(json_object_get(json_array_get(c, 0), "evidence"), "summary")));
    printf("    unexplained: %s\n", json_string_value(json_object_get(json_object_get(dx, "unexplained"), "summary")));
}

static json_t *diagnose(long mid, long ds, const char *name)
{
    json_t *dx = get("/models/%ld/diagnose?dataset=%ld", mid, ds);
    print_diagnosis(name, dx);
    return dx;
}

static double cand_share(const json_t *dx, size_t i)
{
    return json_number_value(json_object_get(json_array_get(json_object_get(dx, "candidates"), i), "explained_share"));
}

/* Baseline fit, compare, diagnose; then (hidden != NULL) the fix: POST
 * /identify with parent_model_id, the effect on, its suggested parameters. */
static loop_result run_loop(const scenario *s, long ds)
{
    loop_result L = {0};
    L.ds = ds ? ds : make_dataset(s);
    L.m1 = identify(L.ds, s, s->fit_effects, s->search, 0);
    L.e1 = model_error(L.m1);
    L.cmp = get("/models/%ld/compare?dataset=%ld", L.m1, L.ds);
    print_compare(s, L.cmp);
    L.floor = json_number_value(json_object_get(L.cmp, "noise_floor"));
    L.dx = diagnose(L.m1, L.ds, s->name);
    json_t *top = json_array_get(json_object_get(L.dx, "candidates"), 0);
    L.top = json_string_value(json_object_get(top, "effect"));
    L.top_share = cand_share(L.dx, 0);
    L.second_share = cand_share(L.dx, 1);
    if (!s->hidden) return L;
    json_t *eff = merged(s->fit_effects);
    json_object_set_new(eff, s->hidden, json_true());
    json_t *params = json_deep_copy(json_object_get(json_object_get(top, "evidence"), "suggested_params"));
    json_t *b = json_pack("{s:i,s:s,s:o,s:o,s:o,s:{s:i,s:i,s:i},s:i,s:i}", "dataset_id", (int)L.ds, "mode", s->mode,
                          "effects", eff, "params", params ? params : json_object(), "search",
                          json_loads(s->search_with, 0, NULL), "swarm", "particles", 16, "iterations", 12,
                          "stall_generations", 6, "seed", 3, "parent_model_id", (int)L.m1);
    long st;
    json_t *r = call("POST", "/identify", b, &st);
    json_decref(b);
    if (st != 202) fail_msg("%s: re-identify %ld %s", s->name, st, json_dumps(r, 0));
    json_decref(r);
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    db_job_row row = {0};
    int64_t jid = db_job_claim(c, "test:1:0", 60, &row);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:0", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_identify_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, jid, &row), 0);
    assert_string_equal(row.state, "succeeded");
    L.m2 = (long)row.model_id;
    db_job_clear(&row);
    L.e2 = model_error(L.m2);
    printf("  [%s] re-identified with %s: error %.4g -> %.4g (noise floor %.4g, ratio %.2f)\n", s->name, s->hidden,
           L.e1, L.e2, L.floor, L.e2 / L.floor);
    /* the history lists both versions with the error falling */
    json_t *h = get("/models/%ld/history", L.m2, 0);
    json_t *v = json_object_get(h, "versions");
    assert_int_equal(json_array_size(v), 2);
    double hv0 = json_number_value(json_object_get(json_array_get(v, 0), "error"));
    double hv1 = json_number_value(json_object_get(json_array_get(v, 1), "error"));
    assert_true(fabs(hv0 - L.e2) < 1e-9 * (1 + L.e2) && fabs(hv1 - L.e1) < 1e-9 * (1 + L.e1));
    assert_true(json_is_true(json_object_get(json_object_get(json_array_get(v, 0), "effects"), s->hidden)));
    json_decref(h);
    return L;
}

static void loop_free(loop_result *L)
{
    json_decref(L->cmp);
    json_decref(L->dx);
    json_decref(L->dx2);
}

/* The three assertions for a catalogued hidden effect. */
static void assert_found_and_fixed(const scenario *s, const loop_result *L)
{
    if (strcmp(L->top, s->hidden)) fail_msg("%s: diagnose ranks %s first, not %s", s->name, L->top, s->hidden);
    assert_true(L->top_share > 0.3);
    if (!(L->top_share > 2.5 * L->second_share))
        fail_msg("%s: top share %.3f not well clear of the second %.3f", s->name, L->top_share, L->second_share);
    if (!(L->e2 <= 0.5 * L->e1)) fail_msg("%s: error %.4g -> %.4g: not halved", s->name, L->e1, L->e2);
    if (!(L->e2 <= 1.5 * L->floor))
        fail_msg("%s: error %.4g above 1.5 x the noise floor %.4g", s->name, L->e2, L->floor);
}

static void test_hidden_compressibility(void **state)
{
    (void)state;
    scenario s = {"compressibility",
                  OLS_ROTOR "}",
                  4,
                  {{0.164, 0.55, 0.0054, 0.0135},
                   {0.164, 0.60, 0.0054, 0.0135},
                   {0.164, 0.65, 0.0054, 0.0135},
                   {0.164, 0.70, 0.0054, 0.0135}},
                  "{\"compressibility\":true}",
                  "{\"gamma0\":1.1}",
                  "{}",
                  "compressibility",
                  "[\"gamma0\"]",
                  "[\"gamma0\"]",
                  "shared",
                  0.05,
                  256};
    loop_result L = run_loop(&s, 0);
    const json_t *bands = json_object_get(json_object_get(L.cmp, "summary"), "bands");
    assert_true(share_of(bands, "bvi") > 0.5);
    assert_string_equal(worst_dir(L.cmp, "side"), "advancing");
    assert_found_and_fixed(&s, &L);
    loop_free(&L);
}

static void test_hidden_tail_rotor(void **state)
{
    (void)state;
    scenario s = {"tail_rotor",
                  OLS_ROTOR TAIL_BLOCK "}",
                  1,
                  {{0.164, 0.62, 0.0054, 0.0135}},
                  "{\"tail_rotor\":true}",
                  "{\"gamma0\":1.1,\"tail_rotor.thrust_ratio\":0.12,\"tail_rotor.phase_deg\":40}",
                  "{}",
                  "tail_rotor",
                  "[\"gamma0\"]",
                  "[\"gamma0\",\"tail_rotor.thrust_ratio\"]",
                  "per_condition",
                  0.05,
                  256};
    loop_result L = run_loop(&s, 0);
    const json_t *bands = json_object_get(json_object_get(L.cmp, "summary"), "bands");
    assert_true(share_of(bands, "non_blade_passage") > 0.4);
    /* the tail rotor's blade-passage frequency: 5.5 x 2 = rotor harmonic 11 */
    json_t *h = json_object_get(json_object_get(json_array_get(json_object_get(L.dx, "candidates"), 0), "evidence"),
                                "harmonics");
    int has11 = 0;
    for (size_t i = 0; i < json_array_size(h); i++) has11 |= json_integer_value(json_array_get(h, i)) == 11;
    assert_true(has11);
    assert_found_and_fixed(&s, &L);
    loop_free(&L);
}

static void test_hidden_unsteady_aero(void **state)
{
    (void)state;
    scenario s = {"unsteady_aero",
                  OLS_ROTOR "}",
                  1,
                  {{0.164, 0.62, 0.0054, 0.0135}},
                  "{\"unsteady_aero\":true}",
                  "{\"gamma0\":1.1}",
                  "{\"unsteady_aero\":false}",
                  "unsteady_aero",
                  "[\"gamma0\"]",
                  "[\"gamma0\"]",
                  "per_condition",
                  0.05,
                  256};
    loop_result L = run_loop(&s, 0);
    const json_t *bands = json_object_get(json_object_get(L.cmp, "summary"), "bands");
    assert_true(share_of(bands, "bvi") + share_of(bands, "high") > 0.5);
    assert_string_equal(worst_dir(L.cmp, "plane"), "below");
    assert_found_and_fixed(&s, &L);
    loop_free(&L);
}

static void test_hidden_ground_reflection(void **state)
{
    (void)state;
    scenario s = {"ground_reflection",
                  OLS_ROTOR "}",
                  1,
                  {{0.164, 0.62, 0.0054, 0.0135}},
                  "{\"ground_reflection\":true}",
                  "{\"gamma0\":1.1,\"ground_reflection.height_m\":6.0}",
                  "{}",
                  "ground_reflection",
                  "[\"gamma0\"]",
                  "[\"gamma0\"]",
                  "per_condition",
                  0.05,
                  256};
    loop_result L = run_loop(&s, 0);
    assert_string_equal(worst_dir(L.cmp, "plane"), "below");
    assert_found_and_fixed(&s, &L);
    loop_free(&L);
}

/* A perturbation in no catalogue entry: blade 1 carries 20 % more thrust
 * (made here as the loading noise of a one-bladed rotor with that thrust,
 * added to the two-bladed rotor's signal, so no effect of the registry is
 * involved). Diagnose must say that nothing explains it and that it sits at
 * the non-blade-passage harmonics; registered through the effect interface,
 * the new effect is found and the error falls. */
static void test_unexplained_then_new_effect(void **state)
{
    (void)state;
    scenario s = {"dissimilar blade",
                  OLS_ROTOR "}",
                  1,
                  {{0.164, 0.62, 0.0054, 0.0135}},
                  NULL,
                  "{\"gamma0\":1.1}",
                  "{}",
                  NULL,
                  "[\"gamma0\"]",
                  "[\"gamma0\"]",
                  "per_condition",
                  0.05,
                  256};
    /* the extra thrust of blade 1 alone: 0.2 T / b on a one-bladed rotor is T0 = 0.1 of its nominal thrust */
    long st;
    json_t *obs = json_array();
    for (int o = 0; o < 6; o++)
        json_array_append_new(
            obs, json_pack("{s:f,s:f,s:f}", "azimuth_deg", OBS[o][0], "elevation_deg", OBS[o][1], "radius_m", 3.25));
    json_t *rq = json_pack("{s:o,s:{s:f,s:f,s:f,s:f},s:{s:b,s:b,s:b},s:{s:f,s:f},s:o,s:i}", "rotor",
                           json_loads(OLS_ROTOR ",\"blades\":1}", 0, NULL), "condition", "mu", 0.164, "mach_hover",
                           0.62, "ct", 0.0054, "lambda", 0.0135, "effects", "thickness", 0, "bvi", 0, "loading", 1,
                           "params", "T0", 0.1, "D0", 0.0, "observers", obs, "samples", 256);
    json_t *extra = call("POST", "/timehistory", rq, &st);
    json_decref(rq);
    assert_int_equal(st, 200);
    long ds = make_dataset(&s);
    /* add the perturbation to the stored dataset: a new dataset with it */
    json_t *d = get("/datasets/%ld", ds, 0);
    json_object_del(d, "id");
    json_t *dobs = json_object_get(json_array_get(json_object_get(d, "conditions"), 0), "observers");
    for (int o = 0; o < 6; o++) {
        json_t *p = json_object_get(json_array_get(dobs, (size_t)o), "pressure_pa");
        json_t *x = json_object_get(json_array_get(json_object_get(extra, "observers"), (size_t)o), "pressure_pa");
        for (size_t i = 0; i < json_array_size(p); i++)
            json_array_set_new(
                p, i, json_real(json_number_value(json_array_get(p, i)) + json_number_value(json_array_get(x, i))));
    }
    json_t *r = call("POST", "/datasets", d, &st);
    assert_int_equal(st, 201);
    long ds2 = (long)json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    json_decref(d);
    json_decref(extra);
    loop_result L = run_loop(&s, ds2);
    /* (1) compare: the failure is at the non-blade-passage harmonics */
    const json_t *bands = json_object_get(json_object_get(L.cmp, "summary"), "bands");
    assert_true(share_of(bands, "non_blade_passage") > 0.5);
    /* (2) diagnose: nothing in the catalogue explains it; the unexplained part is located */
    json_t *u = json_object_get(L.dx, "unexplained");
    assert_true(json_is_true(json_object_get(u, "beyond_noise")));
    assert_string_equal(json_string_value(json_object_get(u, "band")), "non_blade_passage");
    assert_true(json_number_value(json_object_get(u, "share")) > 0.8);
    json_t *c = json_object_get(L.dx, "candidates");
    for (size_t i = 0; i < json_array_size(c); i++)
        assert_false(json_is_true(json_object_get(json_array_get(c, i), "significant")));
    /* the new effect through the interface: register, diagnose again, re-identify */
    assert_true(effects_register(&dissimilar_blade_effect) >= 0);
    scenario s2 = s;
    s2.hidden = "dissimilar_blade";
    s2.search_with = "[\"gamma0\",\"dissimilar_blade.thrust_offset\"]";
    loop_result L2 = run_loop(&s2, ds2);
    assert_found_and_fixed(&s2, &L2);
    /* the suggested offset is the truth's 20 % */
    json_t *sp = json_object_get(json_object_get(json_array_get(json_object_get(L2.dx, "candidates"), 0), "evidence"),
                                 "suggested_params");
    double off = json_number_value(json_object_get(sp, "dissimilar_blade.thrust_offset"));
    printf("  [dissimilar blade] suggested thrust_offset %.4f (truth 0.2)\n", off);
    assert_true(fabs(off - 0.2) < 0.03);
    loop_free(&L);
    loop_free(&L2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_compare_shapes),           cmocka_unit_test(test_hidden_compressibility),
        cmocka_unit_test(test_hidden_tail_rotor),        cmocka_unit_test(test_hidden_unsteady_aero),
        cmocka_unit_test(test_hidden_ground_reflection), cmocka_unit_test(test_unexplained_then_new_effect),
    };
    if (getenv("TEST_FILTER")) cmocka_set_test_filter(getenv("TEST_FILTER"));
    return cmocka_run_group_tests(tests, setup, teardown);
}
