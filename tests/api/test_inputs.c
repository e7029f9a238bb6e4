/* test_inputs.c — an effect's known per-condition inputs (issue 15,
 * effects_input) through the service: condition.inputs validated with the
 * field named, passed to the engine by /timehistory, kept by datasets and
 * the store, carried by /identify into the model's points, and interpolated
 * in by /predict's estimators; GET /effects lists them.
 *
 * No built-in effect declares inputs, so the test registers one, "probe",
 * before any workspace exists: one input "probe.gain" in [0, 4], default 1,
 * and an add_loads hook adding, on every blade, the lift
 *     dL/dr = gain * 0.5 * 2 pi C_T r / b      [rho (Omega R)^2 R, r in R]
 * (half the nominal mean thrust per blade, triangular like the core loading
 * model, times the gain). The loading noise is linear in the section loads
 * (FW-H, Farassat 1A), so the probe's pressure contribution is linear in the
 * gain: gain 0 gives the pressure with the effect off, gain 2 twice the
 * contribution of gain 1, and no gain given the one of the default 1. */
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

#include "api/identify.h"
#include "engine/effects.h"
#include "tests/support/store.h"

static const effects_input probe_inputs[] = {
    {"probe.gain", "", "scale of the probe's added lift (test effect)", 1.0, 0.0, 4.0},
};

static int probe_add_loads(void *state, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    double gain = c->inputs[c->input0], scale = gain * 0.5 * 2.0 * M_PI * c->ct / l->blades;
    size_t per = (size_t)l->nazimuth * (size_t)l->nsections;
    for (int b = 0; b < l->blades; b++)
        for (int i = 0; i < l->nazimuth; i++)
            for (int m = 0; m < l->nsections; m++)
                l->dlift[(size_t)b * per + (size_t)i * l->nsections + m] += scale * l->r[m];
    return 0;
}

static const effects_hooks probe_hooks = {NULL, NULL, probe_add_loads};

static const effects_effect probe_effect = {
    "probe",
    "test effect: extra lift on every blade scaled by the known input probe.gain",
    "louder loading noise, in proportion to probe.gain",
    "bvi",
    0,
    EFFECTS_BVI,
    NULL,
    0,
    &probe_hooks,
    probe_inputs,
    1};

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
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
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static json_t *post(const char *path, const char *body, long *status)
{
    json_error_t e;
    json_t *b = json_loads(body, 0, &e);
    if (!b) fail_msg("bad test JSON: %s: %s", e.text, body);
    json_t *r = call("POST", path, b, status);
    json_decref(b);
    return r;
}

static json_t *get(const char *fmt, long a)
{
    char path[256];
    snprintf(path, sizeof path, fmt, a);
    long st;
    json_t *j = call("GET", path, NULL, &st);
    if (st != 200) fail_msg("GET %s: %ld", path, st);
    return j;
}

#define ROTOR                                                                         \
    "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039," \
    "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}"
#define COND_BASE "\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135"
#define OBSERVERS                                                                      \
    "[{\"label\":\"adv\",\"azimuth_deg\":120,\"elevation_deg\":35,\"radius_m\":3.25}," \
    "{\"label\":\"ret\",\"azimuth_deg\":240,\"elevation_deg\":35,\"radius_m\":3.25}]"

/* /timehistory of the probe (on or off) with inputs (a JSON object or NULL). */
static json_t *timehistory(int probe_on, const char *inputs)
{
    char body[2048];
    snprintf(body, sizeof body,
             "{\"rotor\":" ROTOR ",\"condition\":{" COND_BASE "%s%s},\"effects\":{\"probe\":%s},"
             "\"observers\":" OBSERVERS ",\"samples\":128}",
             inputs ? ",\"inputs\":" : "", inputs ? inputs : "", probe_on ? "true" : "false");
    long st;
    json_t *r = post("/timehistory", body, &st);
    if (st != 200) fail_msg("/timehistory %ld: %s", st, r ? json_dumps(r, 0) : "");
    return r;
}

static double sample(const json_t *th, int o, size_t i)
{
    return json_number_value(
        json_array_get(json_object_get(json_array_get(json_object_get(th, "observers"), (size_t)o), "pressure_pa"), i));
}

static size_t nsamples(const json_t *th)
{
    return json_array_size(json_object_get(json_array_get(json_object_get(th, "observers"), 0), "pressure_pa"));
}

static void expect_problem(const char *path, const char *body, const char *field, const char *in_detail)
{
    long st;
    json_t *r = post(path, body, &st);
    const char *f = json_string_value(json_object_get(r, "field"));
    const char *d = json_string_value(json_object_get(r, "detail"));
    printf("  %s -> %ld %s: %s\n", path, st, f ? f : "-", d ? d : "-");
    assert_int_equal(st, 422);
    assert_non_null(f);
    assert_string_equal(f, field);
    if (in_detail) assert_non_null(strstr(d, in_detail));
    json_decref(r);
}

static void test_effects_lists_the_input(void **state)
{
    (void)state;
    json_t *r = get("/effects", 0);
    json_t *list = json_object_get(r, "effects"), *probe = NULL, *e;
    size_t i;
    json_array_foreach(list, i, e)
    {
        const char *name = json_string_value(json_object_get(e, "name"));
        if (!strcmp(name, "probe")) probe = e;
        /* every effect lists exactly the inputs it declares (control_inputs: theta_n, phi_n, n = 2..6) */
        const effects_effect *d = effects_get(effects_find(name));
        assert_non_null(d);
        json_t *listed = json_object_get(e, "inputs");
        assert_int_equal(json_array_size(listed), d->ninputs);
        if (!strcmp(name, "control_inputs")) assert_int_equal(d->ninputs, 10); /* amplitude and phase, n = 2..6 */
        for (int k = 0; k < d->ninputs; k++)
            assert_string_equal(json_string_value(json_object_get(json_array_get(listed, k), "name")),
                                d->inputs[k].name);
    }
    assert_non_null(probe);
    json_t *in = json_object_get(probe, "inputs");
    assert_int_equal(json_array_size(in), 1);
    json_t *g = json_array_get(in, 0);
    assert_string_equal(json_string_value(json_object_get(g, "name")), "probe.gain");
    assert_string_equal(json_string_value(json_object_get(g, "unit")), "");
    assert_true(json_number_value(json_object_get(g, "default")) == 1.0);
    assert_true(json_number_value(json_object_get(g, "min")) == 0.0);
    assert_true(json_number_value(json_object_get(g, "max")) == 4.0);
    assert_non_null(json_string_value(json_object_get(g, "description")));
    json_decref(r);
}

static void test_validation_names_the_field(void **state)
{
    (void)state;
    const char *fmt = "{\"rotor\":" ROTOR ",\"condition\":{" COND_BASE ",\"inputs\":%s},\"observers\":" OBSERVERS "}";
    char b[2048];
    snprintf(b, sizeof b, fmt, "{\"nope.x\":1}");
    expect_problem("/timehistory", b, "condition.inputs.nope.x", "probe.gain"); /* lists the known inputs */
    snprintf(b, sizeof b, fmt, "{\"probe.gain\":5}");
    expect_problem("/timehistory", b, "condition.inputs.probe.gain", "[0, 4]");
    snprintf(b, sizeof b, fmt, "{\"probe.gain\":-0.5}");
    expect_problem("/timehistory", b, "condition.inputs.probe.gain", "[0, 4]");
    snprintf(b, sizeof b, fmt, "{\"probe.gain\":\"2\"}");
    expect_problem("/timehistory", b, "condition.inputs.probe.gain", "number");
    snprintf(b, sizeof b, fmt, "[1]");
    expect_problem("/timehistory", b, "condition.inputs", "object");
    /* a dataset names the condition it is in */
    snprintf(b, sizeof b,
             "{\"name\":\"bad inputs\",\"source\":\"simulation\",\"rotor\":" ROTOR ",\"conditions\":["
             "{\"label\":\"c1\",\"condition\":{" COND_BASE ",\"inputs\":{\"probe.gain\":9}},\"observers\":[{"
             "\"label\":\"a\",\"azimuth_deg\":0,\"elevation_deg\":30,\"radius_m\":3,\"sample_rate_hz\":1000,"
             "\"pressure_pa\":[0,1,0,-1]}]}]}");
    expect_problem("/datasets", b, "conditions[0].condition.inputs.probe.gain", "[0, 4]");
}

/* The probe's contribution p(gain) - p(off) is linear in the gain (module comment). */
static void test_timehistory_follows_the_input(void **state)
{
    (void)state;
    json_t *off = timehistory(0, NULL), *g0 = timehistory(1, "{\"probe.gain\":0}");
    json_t *g1 = timehistory(1, "{\"probe.gain\":1}"), *g2 = timehistory(1, "{\"probe.gain\":2.0}");
    json_t *gd = timehistory(1, NULL); /* no input given: the default 1 */
    assert_true(json_number_value(json_object_get(json_object_get(json_object_get(g2, "condition"), "inputs"),
                                                  "probe.gain")) == 2.0); /* the answer says which it used */
    assert_null(json_object_get(json_object_get(gd, "condition"), "inputs"));
    size_t n = nsamples(off);
    assert_true(n >= 64);
    double d0 = 0, c1 = 0, lin = 0, dd = 0;
    for (int o = 0; o < 2; o++)
        for (size_t i = 0; i < n; i++) {
            double p0 = sample(off, o, i);
            d0 = fmax(d0, fabs(sample(g0, o, i) - p0));
            c1 = fmax(c1, fabs(sample(g1, o, i) - p0));
            lin = fmax(lin, fabs((sample(g2, o, i) - p0) - 2 * (sample(g1, o, i) - p0)));
            dd = fmax(dd, fabs(sample(gd, o, i) - sample(g1, o, i)));
        }
    printf("  max |p(gain 0) - p(off)| = %.3g Pa; probe at gain 1: %.4g Pa; |c(2) - 2 c(1)| = %.3g Pa; "
           "|p(default) - p(gain 1)| = %.3g Pa\n",
           d0, c1, lin, dd);
    assert_true(c1 > 0.05); /* the input visibly changes the pressure */
    assert_true(d0 <= 1e-9 * c1);
    assert_true(lin <= 1e-6 * c1);
    assert_true(dd <= 1e-12 * c1);
    json_decref(off), json_decref(g0), json_decref(g1), json_decref(g2), json_decref(gd);
}

/* /hemisphere passes the input too: OASPL at gain 0 is the effect-off hemisphere's, and doubling the
 * probe's added lift changes the levels (how much depends on the direction: where thickness noise
 * dominates, in the plane, little). */
static json_t *hemisphere(int probe_on, const char *inputs)
{
    char body[2048];
    snprintf(body, sizeof body,
             "{\"rotor\":" ROTOR ",\"condition\":{" COND_BASE "%s%s},\"effects\":{\"probe\":%s},"
             "\"radius_m\":10,\"azimuth_step_deg\":45,\"elevation_step_deg\":30,\"metric\":\"oaspl\","
             "\"samples\":128}",
             inputs ? ",\"inputs\":" : "", inputs ? inputs : "", probe_on ? "true" : "false");
    long st;
    json_t *r = post("/hemisphere", body, &st);
    if (st != 200) fail_msg("/hemisphere %ld: %s", st, r ? json_dumps(r, 0) : "");
    return r;
}

static void test_hemisphere_follows_the_input(void **state)
{
    (void)state;
    json_t *off = hemisphere(0, NULL), *g0 = hemisphere(1, "{\"probe.gain\":0}");
    json_t *g1 = hemisphere(1, "{\"probe.gain\":1}"), *g2 = hemisphere(1, "{\"probe.gain\":2}");
    json_t *lo = json_object_get(off, "levels_db"), *l0 = json_object_get(g0, "levels_db");
    json_t *l1 = json_object_get(g1, "levels_db"), *l2 = json_object_get(g2, "levels_db");
    size_t nel = json_array_size(lo), n = 0;
    assert_true(nel > 0);
    double d0 = 0, rise = 0;
    for (size_t i = 0; i < nel; i++)
        for (size_t j = 0; j < json_array_size(json_array_get(lo, i)); j++, n++) {
#define LV(a) json_number_value(json_array_get(json_array_get(a, i), j))
            d0 = fmax(d0, fabs(LV(l0) - LV(lo)));
            rise = fmax(rise, fabs(LV(l2) - LV(l1)));
#undef LV
        }
    printf("  /hemisphere, %zu directions: max |L(gain 0) - L(off)| = %.3g dB; max |L(gain 2) - L(gain 1)| = %.3g dB\n",
           n, d0, rise);
    assert_true(d0 <= 1e-9);
    assert_true(rise > 0.5);
    json_decref(off), json_decref(g0), json_decref(g1), json_decref(g2);
}

static long dataset_id, model_pc, model_shared;
static const double GAINS[2] = {0.5, 2.5};

static long make_dataset(void)
{
    json_t *conds = json_array();
    for (int c = 0; c < 2; c++) {
        char in[64];
        snprintf(in, sizeof in, "{\"probe.gain\":%g}", GAINS[c]);
        json_t *th = timehistory(1, in);
        json_t *obs = json_deep_copy(json_object_get(th, "observers"));
        size_t i;
        json_t *o;
        json_array_foreach(obs, i, o)
        {
            json_object_set(o, "sample_rate_hz", json_object_get(th, "sample_rate_hz"));
            json_object_set_new(o, "noise_pa", json_real(0.01));
            json_t *keep = json_pack("{s:O,s:O,s:O,s:O,s:O,s:O,s:O}", "label", json_object_get(o, "label"),
                                     "azimuth_deg", json_object_get(o, "azimuth_deg"), "elevation_deg",
                                     json_object_get(o, "elevation_deg"), "radius_m", json_object_get(o, "radius_m"),
                                     "sample_rate_hz", json_object_get(o, "sample_rate_hz"), "pressure_pa",
                                     json_object_get(o, "pressure_pa"), "noise_pa", json_object_get(o, "noise_pa"));
            json_array_set_new(obs, i, keep);
        }
        char label[16];
        snprintf(label, sizeof label, "g%d", c);
        json_t *cond = json_pack("{s:f,s:f,s:f,s:f,s:{s:f}}", "mu", 0.164, "mach_hover", 0.62, "ct", 0.0054, "lambda",
                                 0.0135, "inputs", "probe.gain", GAINS[c]);
        json_array_append_new(conds, json_pack("{s:s,s:o,s:s,s:o}", "label", label, "condition", cond,
                                               "phase_reference", "once_per_rev", "observers", obs));
        json_decref(th);
    }
    json_t *ds = json_pack("{s:s,s:s,s:o,s:o}", "name", "probe gains", "source", "simulation", "rotor",
                           json_loads(ROTOR, 0, NULL), "conditions", conds);
    long st;
    json_t *r = call("POST", "/datasets", ds, &st);
    json_decref(ds);
    if (st != 201) fail_msg("/datasets %ld %s", st, json_dumps(r, 0));
    long id = (long)json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    return id;
}

static long identify(long ds, const char *mode)
{
    char b[512];
    snprintf(b, sizeof b,
             "{\"dataset_id\":%ld,\"mode\":\"%s\",\"effects\":{\"probe\":true},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":8,\"iterations\":4,\"stall_generations\":4},\"seed\":3}",
             ds, mode);
    long st;
    json_t *r = post("/identify", b, &st);
    if (st != 202) fail_msg("/identify %ld %s", st, json_dumps(r, 0));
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
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    long mid = (long)row.model_id;
    db_job_clear(&row);
    return mid;
}

static double point_gain(const json_t *model, size_t k)
{
    json_t *p = json_array_get(json_object_get(model, "points"), k);
    json_t *g = json_object_get(json_object_get(json_object_get(p, "condition"), "inputs"), "probe.gain");
    return json_is_number(g) ? json_number_value(g) : NAN;
}

static void check_dataset_and_models(void)
{
    json_t *d = get("/datasets/%ld", dataset_id);
    for (int c = 0; c < 2; c++) {
        json_t *cj = json_object_get(json_array_get(json_object_get(d, "conditions"), (size_t)c), "condition");
        assert_true(json_number_value(json_object_get(json_object_get(cj, "inputs"), "probe.gain")) == GAINS[c]);
    }
    json_decref(d);
    long models[2] = {model_pc, model_shared};
    for (int m = 0; m < 2; m++) {
        json_t *mj = get("/models/%ld", models[m]);
        assert_int_equal(json_array_size(json_object_get(mj, "points")), 2);
        for (size_t k = 0; k < 2; k++) assert_true(point_gain(mj, k) == GAINS[k]);
        json_decref(mj);
    }
}

static void test_dataset_identify_store(void **state)
{
    (void)state;
    dataset_id = make_dataset();
    model_pc = identify(dataset_id, "per_condition");
    model_shared = identify(dataset_id, "shared");
    check_dataset_and_models();
    /* the store reopened: the dataset's and the points' inputs are read back from the file */
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/frame.db", dir);
    db_store_close(ctx.store);
    ctx.store = db_store_open(path, err, sizeof err);
    assert_non_null(ctx.store);
    check_dataset_and_models();
    /* The engine saw each condition's own gain: the loading harmonics, solved by least squares, come out at
     * the truth's (the defaults) at both points. Had the default gain 1 been used instead, T0 would absorb
     * the missing or surplus probe lift, -0.5 and +1.5 times the probe's share, and differ between them. */
    const double t0_def = effects_param_get(EFFECTS_P_T0)->def;
    long models[2] = {model_pc, model_shared};
    for (int m = 0; m < 2; m++) {
        json_t *mj = get("/models/%ld", models[m]);
        for (size_t k = 0; k < 2; k++) {
            json_t *p = json_object_get(json_array_get(json_object_get(mj, "points"), k), "params");
            double t0 = json_number_value(json_object_get(p, "T0"));
            printf("  model %ld (%s): point %zu (gain %g) T0 %.6f (truth %.6f), gamma0 %.4f\n", models[m],
                   m ? "shared" : "per_condition", k, point_gain(mj, k), t0, t0_def,
                   json_number_value(json_object_get(p, "gamma0")));
            assert_true(fabs(t0 - t0_def) <= 0.02 * fabs(t0_def));
        }
        json_decref(mj);
    }
}

/* A model of two points identical except the input (the first gives none:
 * the default 1 applies), with different parameters. */
static long two_point_model(double *ya, double *yb)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    db_model_row m = {0};
    assert_int_equal(db_model_get(c, model_pc, &m), DB_OK);
    const effects_param *g = effects_param_get(effects_param_index("gamma0"));
    const effects_param *t = effects_param_get(effects_param_index("T1c"));
    ya[0] = g->lo + 0.3 * (g->hi - g->lo), yb[0] = g->lo + 0.6 * (g->hi - g->lo);
    ya[1] = t->lo + 0.2 * (t->hi - t->lo), yb[1] = t->lo + 0.7 * (t->hi - t->lo);
    char pa[128], pb[128];
    snprintf(pa, sizeof pa, "{\"gamma0\":%.17g,\"T1c\":%.17g}", ya[0], ya[1]);
    snprintf(pb, sizeof pb, "{\"gamma0\":%.17g,\"T1c\":%.17g}", yb[0], yb[1]);
    db_point_row pts[2] = {
        {.mu = 0.164, .mach_hover = 0.62, .ct = 0.0054, .lambda = 0.0135, .label = "a", .params_json = pa},
        {.mu = 0.164,
         .mach_hover = 0.62,
         .ct = 0.0054,
         .lambda = 0.0135,
         .label = "b",
         .params_json = pb,
         .inputs_json = "{\"probe.gain\":3}"}};
    db_model_row nm = m;
    nm.id = 0;
    nm.name = "two points differing in probe.gain (test)";
    long long id = db_model_put_points(c, &nm, pts, 2, err, sizeof err);
    db_model_clear(&m);
    assert_true(id > 0);
    return (long)id;
}

static void predict_at(long model, const char *estimator, const char *inputs, double *gamma0, double *t1c)
{
    char b[2048];
    snprintf(b, sizeof b,
             "{\"model_id\":%ld,\"estimator\":\"%s\",\"condition\":{" COND_BASE "%s%s},\"observers\":" OBSERVERS
             ",\"samples\":128}",
             model, estimator, inputs ? ",\"inputs\":" : "", inputs ? inputs : "");
    long st;
    json_t *r = post("/predict", b, &st);
    if (st != 200) fail_msg("/predict %ld %s", st, r ? json_dumps(r, 0) : "");
    json_t *p = json_object_get(r, "params");
    *gamma0 = json_number_value(json_object_get(p, "gamma0"));
    *t1c = json_number_value(json_object_get(p, "T1c"));
    assert_int_equal(json_array_size(json_object_get(r, "clamped")), 0);
    json_t *fi = json_object_get(r, "input_features");
    assert_int_equal(json_array_size(fi), 1);
    assert_string_equal(json_string_value(json_array_get(fi, 0)), "probe.gain");
    json_decref(r);
}

static void test_predict_interpolates_in_the_input(void **state)
{
    (void)state;
    double ya[2], yb[2], g, t;
    long m = two_point_model(ya, yb);
    /* at a point's input: that point's parameters (both estimators are exact at the data) */
    predict_at(m, "linear", "{\"probe.gain\":3}", &g, &t);
    assert_true(fabs(g - yb[0]) <= 1e-12 * fabs(yb[0]) && fabs(t - yb[1]) <= 1e-12 * fabs(yb[1]) + 1e-15);
    predict_at(m, "linear", NULL, &g, &t); /* no input: the default 1, point a's */
    assert_true(fabs(g - ya[0]) <= 1e-12 * fabs(ya[0]) && fabs(t - ya[1]) <= 1e-12 * fabs(ya[1]) + 1e-15);
    /* the midpoint of the input: the linear estimator's midpoint exactly, RBF close to it */
    predict_at(m, "linear", "{\"probe.gain\":2}", &g, &t);
    double mg = 0.5 * (ya[0] + yb[0]), mt = 0.5 * (ya[1] + yb[1]);
    printf("  linear at gain 2: gamma0 %.12g (midpoint %.12g), T1c %.12g (midpoint %.12g)\n", g, mg, t, mt);
    assert_true(fabs(g - mg) <= 1e-12 * fabs(mg) && fabs(t - mt) <= 1e-12 * fabs(mt) + 1e-15);
    predict_at(m, "rbf", "{\"probe.gain\":2}", &g, &t);
    printf("  rbf at gain 2: gamma0 %.12g, T1c %.12g\n", g, t);
    assert_true(fabs(g - mg) <= 1e-3 * fabs(yb[0] - ya[0]) && fabs(t - mt) <= 1e-3 * fabs(yb[1] - ya[1]));
    predict_at(m, "rbf", "{\"probe.gain\":3}", &g, &t);
    assert_true(fabs(g - yb[0]) <= 1e-9 * fabs(yb[0]));
    /* a quarter of the way: the linear estimator is linear in the input */
    predict_at(m, "linear", "{\"probe.gain\":1.5}", &g, &t);
    assert_true(fabs(g - (0.75 * ya[0] + 0.25 * yb[0])) <= 1e-12 * fabs(g));
}

/* /predict's flight form carries known inputs like the condition form (flight.inputs): to the
 * estimator (probe.gain is a feature of the two-point model's points) and to the engine (a 3/rev pitch input of
 * control_inputs). The flight request with inputs must answer exactly as the condition request at the
 * condition the flight trims to (the response's own condition, alpha_TPP and ambient included) with the
 * same inputs, and differently from the flight request without them. Refusals name flight.inputs.NAME. */
#define FLIGHT_BASE "\"airspeed_m_s\":34.6,\"mass_kg\":86,\"rotor_rpm\":2105"
#define CI_INPUTS   "{\"control_inputs.theta3_deg\":2,\"control_inputs.phi3_deg\":30,\"probe.gain\":2.5}"

static json_t *predict_body(long model, const char *form, const char *rest)
{
    char b[4096];
    snprintf(b, sizeof b,
             "{\"model_id\":%ld,\"estimator\":\"linear\",%s,\"effects\":{\"control_inputs\":true},"
             "\"observers\":" OBSERVERS ",\"samples\":128%s}",
             model, form, rest ? rest : "");
    long st;
    json_t *r = post("/predict", b, &st);
    if (st != 200) fail_msg("/predict %ld %s", st, r ? json_dumps(r, 0) : "");
    return r;
}

static double max_abs_diff(const json_t *a, const json_t *b, double *amax)
{
    double d = 0, m = 0;
    size_t n = nsamples(a);
    assert_int_equal(n, nsamples(b));
    for (int o = 0; o < 2; o++)
        for (size_t i = 0; i < n; i++) {
            d = fmax(d, fabs(sample(a, o, i) - sample(b, o, i)));
            m = fmax(m, fabs(sample(a, o, i)));
        }
    *amax = m;
    return d;
}

static void test_predict_flight_carries_the_inputs(void **state)
{
    (void)state;
    double ya[2], yb[2];
    long m = two_point_model(ya, yb); /* probe.gain 1 (default) and 3 */
    json_t *fl = predict_body(m, "\"flight\":{" FLIGHT_BASE ",\"inputs\":" CI_INPUTS "}", NULL);
    json_t *fl0 = predict_body(m, "\"flight\":{" FLIGHT_BASE "}", NULL);
    json_t *cond = json_deep_copy(json_object_get(fl, "condition"));
    assert_non_null(cond);
    json_t *in = json_object_get(cond, "inputs"); /* the response says which inputs it used */
    assert_non_null(in);
    assert_true(json_number_value(json_object_get(in, "control_inputs.theta3_deg")) == 2.0);
    assert_true(json_number_value(json_object_get(in, "probe.gain")) == 2.5);
    char *cs = json_dumps(cond, JSON_COMPACT | JSON_REAL_PRECISION(17)), form[2048];
    snprintf(form, sizeof form, "\"condition\":%s", cs);
    free(cs);
    json_decref(cond);
    json_t *co = predict_body(m, form, NULL);
    double amax, same = max_abs_diff(fl, co, &amax), amax0, off = max_abs_diff(fl, fl0, &amax0);
    double g = json_number_value(json_object_get(json_object_get(fl, "params"), "gamma0"));
    double gc = json_number_value(json_object_get(json_object_get(co, "params"), "gamma0"));
    double g0 = json_number_value(json_object_get(json_object_get(fl0, "params"), "gamma0"));
    printf("  flight+inputs vs condition+inputs: max |dp| %.3g Pa of %.4g Pa; gamma0 %.12g vs %.12g\n", same, amax, g,
           gc);
    printf("  flight+inputs vs flight without:   max |dp| %.3g Pa; gamma0 %.12g vs %.12g\n", off, g, g0);
    assert_true(same <= 1e-12 * amax);
    assert_true(fabs(g - gc) <= 1e-12 * fabs(g));
    /* the linear estimator at probe.gain 2.5, three quarters of the way from point a (1) to b (3); without
     * the inputs the default 1, point a's own gamma0 (and no 3/rev pitch) */
    assert_true(fabs(g - (0.25 * ya[0] + 0.75 * yb[0])) <= 1e-12 * fabs(g));
    assert_true(fabs(g0 - ya[0]) <= 1e-12 * fabs(ya[0]));
    assert_true(off > 1e-3 * amax);
    /* only the control input (the estimate unchanged: the engine sees the input too) */
    json_t *flc = predict_body(
        m, "\"flight\":{" FLIGHT_BASE ",\"inputs\":{\"control_inputs.theta3_deg\":2,\"control_inputs.phi3_deg\":30}}",
        NULL);
    double a1, dci = max_abs_diff(flc, fl0, &a1);
    printf("  flight with only the 3/rev input vs without: max |dp| %.3g Pa\n", dci);
    assert_true(fabs(json_number_value(json_object_get(json_object_get(flc, "params"), "gamma0")) - g0) <=
                1e-12 * fabs(g0));
    assert_true(dci > 1e-3 * a1);
    json_decref(flc);
    /* isolate: the condition used is the reference's, inputs included (the target's are not used) */
    json_t *iso = predict_body(m, "\"flight\":{" FLIGHT_BASE "},\"isolate\":\"mu\"",
                               ",\"reference\":{\"flight\":{" FLIGHT_BASE ",\"inputs\":" CI_INPUTS "}}");
    double ai, di = max_abs_diff(iso, fl, &ai);
    printf("  isolate mu, reference flight with the inputs, vs that flight: max |dp| %.3g Pa\n", di);
    assert_true(di <= 1e-12 * ai); /* same mu: the isolated condition is the reference's */
    assert_true(json_number_value(json_object_get(json_object_get(json_object_get(iso, "condition"), "inputs"),
                                                  "control_inputs.theta3_deg")) == 2.0);
    json_decref(iso);
    json_decref(fl), json_decref(fl0), json_decref(co);
    char b[2048];
    snprintf(b, sizeof b,
             "{\"model_id\":%ld,\"flight\":{" FLIGHT_BASE ",\"inputs\":{\"nope.x\":1}},\"observers\":" OBSERVERS "}",
             m);
    expect_problem("/predict", b, "flight.inputs.nope.x", "probe.gain");
    snprintf(b, sizeof b,
             "{\"model_id\":%ld,\"flight\":{" FLIGHT_BASE
             ",\"inputs\":{\"control_inputs.theta3_deg\":9}},\"observers\":" OBSERVERS "}",
             m);
    expect_problem("/predict", b, "flight.inputs.control_inputs.theta3_deg", "(given 9)");
    snprintf(b, sizeof b, "{\"model_id\":%ld,\"flight\":{" FLIGHT_BASE ",\"inputs\":[1]},\"observers\":" OBSERVERS "}",
             m);
    expect_problem("/predict", b, "flight.inputs", "object");
    /* isolate's reference flight too */
    snprintf(b, sizeof b,
             "{\"model_id\":%ld,\"flight\":{" FLIGHT_BASE "},\"isolate\":\"mu\",\"reference\":{\"flight\":{" FLIGHT_BASE
             ",\"inputs\":{\"nope.y\":1}}},\"observers\":" OBSERVERS "}",
             m);
    expect_problem("/predict", b, "reference.flight.inputs.nope.y", NULL);
}

/* /timehistory with model_id takes the identified point nearest the condition in its known inputs too
 * (api_point_nearest): the two-point model's points share their governing parameters and differ only in
 * probe.gain (a: the default 1, b: 3), so the input alone decides, at the nearer point in its range. */
static void test_timehistory_nearest_point_sees_the_input(void **state)
{
    (void)state;
    double ya[2], yb[2];
    long m = two_point_model(ya, yb);
    const struct {
        const char *inputs;
        int want_b;
    } cases[] = {{NULL, 0},
                 {"{\"probe.gain\":1}", 0},
                 {"{\"probe.gain\":1.9}", 0},
                 {"{\"probe.gain\":2.1}", 1},
                 {"{\"probe.gain\":3}", 1},
                 {"{\"probe.gain\":4}", 1}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char b[2048];
        snprintf(b, sizeof b,
                 "{\"model_id\":%ld,\"condition\":{" COND_BASE "%s%s},\"observers\":" OBSERVERS ",\"samples\":64}", m,
                 cases[i].inputs ? ",\"inputs\":" : "", cases[i].inputs ? cases[i].inputs : "");
        long st;
        json_t *r = post("/timehistory", b, &st);
        if (st != 200) fail_msg("/timehistory %ld %s", st, r ? json_dumps(r, 0) : "");
        double g = json_number_value(json_object_get(json_object_get(r, "params"), "gamma0"));
        double d = json_number_value(json_object_get(r, "point_distance"));
        /* the distance is the input's, in its range [0, 4]: |gain - point's gain| / 4 */
        double gain = cases[i].inputs ? atof(strchr(cases[i].inputs, ':') + 1) : 1.0;
        double want_d = fabs(gain - (cases[i].want_b ? 3.0 : 1.0)) / 4.0;
        printf("  gain %s -> gamma0 %.6g (a %.6g, b %.6g), point_distance %.6g (expected %.6g)\n",
               cases[i].inputs ? cases[i].inputs : "(none)", g, ya[0], yb[0], d, want_d);
        assert_true(g == (cases[i].want_b ? yb[0] : ya[0]));
        assert_true(fabs(d - want_d) <= 1e-12);
        json_decref(r);
    }
}

/* /models/combine of the two-point model with itself: the base's estimator sees the input, so it is exact
 * at the target's points (a fit in the governing parameters alone would merge the two coincident points
 * and leave a residual of half their difference); the combined points keep their inputs. */
static void test_combine_keeps_the_input(void **state)
{
    (void)state;
    double ya[2], yb[2];
    long m = two_point_model(ya, yb);
    char b[256];
    snprintf(b, sizeof b,
             "{\"base_model_id\":%ld,\"target_model_id\":%ld,\"params\":[\"gamma0\"],\"estimator\":\"linear\"}", m, m);
    long st;
    json_t *r = post("/models/combine", b, &st);
    if (st != 201) fail_msg("/models/combine %ld %s", st, r ? json_dumps(r, 0) : "");
    json_t *fit = json_array_get(json_object_get(r, "fits"), 0);
    double res = json_number_value(json_object_get(fit, "relative_rms_residual"));
    printf("  combine with itself: gamma0 factor %.15g, relative rms residual %.3g\n",
           json_number_value(json_object_get(fit, "factor")), res);
    assert_true(res <= 1e-12);
    json_t *cm = get("/models/%ld", (long)json_integer_value(json_object_get(r, "model_id")));
    assert_true(isnan(point_gain(cm, 0)) && point_gain(cm, 1) == 3.0); /* a gave none: it still gives none */
    json_decref(cm);
    json_decref(r);
}

int main(void)
{
    /* before any workspace exists (effects.h) */
    if (effects_register(&probe_effect) < 0) {
        fprintf(stderr, "cannot register the probe effect\n");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_effects_lists_the_input),
        cmocka_unit_test(test_validation_names_the_field),
        cmocka_unit_test(test_timehistory_follows_the_input),
        cmocka_unit_test(test_hemisphere_follows_the_input),
        cmocka_unit_test(test_dataset_identify_store),
        cmocka_unit_test(test_predict_interpolates_in_the_input),
        cmocka_unit_test(test_combine_keeps_the_input),
        cmocka_unit_test(test_predict_flight_carries_the_inputs),
        cmocka_unit_test(test_timehistory_nearest_point_sees_the_input),
        /* one per line (clang-format) */
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
