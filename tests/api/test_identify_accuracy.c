/* test_identify_accuracy.c — identification recovers a known truth (issue 4):
 * engine-made signals at the OLS baseline (seed Tables 5.1-5.2) at 9
 * observers ahead of and toward the advancing side, in-plane to 45° below
 * (as §5.1), known dependent parameters, Gaussian noise of 1 % of each
 * record's peak-to-peak. The identified model must reproduce every observer
 * within 0.5 dB BVISPL and 0.5 dB OASPL, recover the loading harmonics and the
 * most sensitive wake parameters within the tolerances below, and reach the
 * noise floor. Then again with phase_reference "unknown" (each record shifted
 * by an unknown time). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/store.h"
#include "api/identify.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "server/pool.h"

static api_ctx ctx;
static pool *compute; /* the job's generations run on a compute pool, as in the server */
static char dir[64];

#define NOBS    9
#define SAMPLES 256
static const double obs_dir[NOBS][2] = {{180, 0},  {150, 0},  {120, 0},  {180, 15}, {150, 15},
                                        {120, 30}, {180, 30}, {150, 45}, {120, 45}};
static const struct {
    const char *name;
    double value, tol, tol_unknown;
} truth[] = {
    /* value, and the tolerance (absolute) the identification is held to with a
     * once-per-rev phase reference and with an unknown one (-1: not held). With
     * an unknown phase every record's delay is free, and the delays trade off
     * against the azimuthal phase of the lower-harmonic loading (T1c, T1s) and
     * against the mean loading's share of the in-plane pulse (T0): those are
     * held only with a once-per-rev reference. The initial core radius r0 is
     * masked by core growth (4 Cv phi >> r0^2 at BVI wake ages), B and gamma1c
     * move the signal less than the noise here: not held either way. */
    {"rr", 0.95, 0.01, 0.01},     {"D", 0.80, 0.03, 0.03},       {"A", 0.86, 0.06, 0.06},  {"C", 1.02, 0.10, 0.10},
    {"gamma0", 1.05, 0.15, 0.20}, {"gamma1s", 0.30, 0.10, 0.15}, {"T0", 1.00, 0.03, 0.15}, {"T1c", 0.02, 0.04, -1},
    {"T1s", -0.05, 0.04, -1},     {"D0", 0.08, 0.02, 0.03},      {"r0", 0.006, -1, -1},    {"B", -1.1, -1, -1},
    {"Cv", 6.5e-5, -1, -1},       {"gamma1c", -0.02, -1, -1},
};
#define NTRUTH (sizeof truth / sizeof truth[0])

static int setup(void **state)
{
    (void)state;
    int rc = ts_store_open(&ctx, dir, 0);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[128];
    compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err); /* NULL: serial */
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

/* Deterministic standard normal (xorshift + Box-Muller). */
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

/* Circular delay by a whole number of samples. */
static void rotate(double *x, int n, int by)
{
    double tmp[SAMPLES];
    for (int i = 0; i < n; i++) tmp[(i + by + n) % n] = x[i];
    memcpy(x, tmp, sizeof(double) * (size_t)n);
}

static long long make_dataset(int unknown_phase, double *truth_p)
{
    engine_rotor rotor = {.blades = 2,
                          .radius_m = 0.957,
                          .chord_m = 0.1039,
                          .thickness_ratio = 0.0971,
                          .twist_deg = -10,
                          .root_cutout = 0.2};
    engine_condition cond = {.mu = 0.164,
                             .mach_hover = 0.620,
                             .ct = 0.0054,
                             .lambda = 0.0135,
                             .density_kg_m3 = 1.225,
                             .sound_speed_m_s = 340.294};
    engine_observer obs[NOBS];
    for (int i = 0; i < NOBS; i++) {
        double az = obs_dir[i][0] * M_PI / 180, el = obs_dir[i][1] * M_PI / 180, r = 3.25;
        obs[i] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
    }
    unsigned char eff[64];
    effects_defaults(truth_p, eff);
    for (size_t k = 0; k < NTRUTH; k++) truth_p[effects_param_index(truth[k].name)] = truth[k].value;
    engine_options opt = {.samples = SAMPLES};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&rotor, obs, NOBS, &opt, err, sizeof err);
    assert_non_null(ws);
    engine_result r;
    assert_int_equal(engine_evaluate(ws, &cond, truth_p, eff, &r, err, sizeof err), 0);
    json_t *jobs = json_array();
    uint64_t seed = 0x2385u + (uint64_t)unknown_phase;
    for (int i = 0; i < NOBS; i++) {
        double p[SAMPLES], lo = 1e300, hi = -1e300;
        memcpy(p, r.pressure_pa + (size_t)i * SAMPLES, sizeof p);
        for (int k = 0; k < SAMPLES; k++) lo = fmin(lo, p[k]), hi = fmax(hi, p[k]);
        double sigma = 0.01 * (hi - lo);
        for (int k = 0; k < SAMPLES; k++) p[k] += sigma * gauss(&seed);
        if (unknown_phase) rotate(p, SAMPLES, 7 + 11 * i); /* an unknown delay per record */
        json_t *a = json_array();
        for (int k = 0; k < SAMPLES; k++) json_array_append_new(a, json_real(p[k]));
        char label[16];
        snprintf(label, sizeof label, "m%d", i + 2);
        json_array_append_new(jobs, json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:f}", "label", label, "azimuth_deg",
                                              obs_dir[i][0], "elevation_deg", obs_dir[i][1], "radius_m", 3.25,
                                              "sample_rate_hz", r.sample_rate_hz, "pressure_pa", a, "noise_pa", sigma));
    }
    engine_workspace_free(ws);
    json_t *ds =
        json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:[{s:s,s:{s:f,s:f,s:f,s:f},s:s,s:o}]}", "name",
                  "OLS baseline, synthetic truth", "source", "synthetic", "rotor", "name", "OLS 1/7", "blades", 2,
                  "radius_m", 0.957, "chord_m", 0.1039, "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout",
                  0.2, "conditions", "label", "baseline", "condition", "mu", 0.164, "mach_hover", 0.620, "ct", 0.0054,
                  "lambda", 0.0135, "phase_reference", unknown_phase ? "unknown" : "once_per_rev", "observers", jobs);
    long long id = ts_post_dataset(&ctx, ds);
    json_decref(ds);
    assert_true(id > 0);
    return id;
}

static void identify_and_check(int unknown_phase)
{
    double truth_p[512];
    long long ds = make_dataset(unknown_phase, truth_p);
    char err[256], body[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    snprintf(body, sizeof body, "{\"dataset_id\":%lld,\"seed\":7}", ds);
    int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "acc:1:0", 600, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "acc:1:0", .stop = &stop, .lease_s = 600};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    assert_int_equal(api_identify_run(&ctx, c, &row, &env), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    printf("  %s phase: %lld evaluations in %.0f s\n", unknown_phase ? "unknown" : "once-per-rev",
           (long long)row.evaluations, (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    long long model = row.model_id;
    db_job_clear(&row);
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", model);
    api_request req = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    json_t *pt = json_array_get(json_object_get(res.json, "points"), 0);
    json_t *fit = json_object_get(pt, "fit"), *params = json_object_get(pt, "params");
    size_t i;
    json_t *o;
    int bad = 0;
    double floor_sum = 0; /* the truth's own error: the sum of the noise RMS values */
    json_array_foreach(json_object_get(fit, "observers"), i, o)
    {
        floor_sum += json_number_value(json_object_get(o, "noise_pa"));
        double db = json_number_value(json_object_get(o, "d_bvispl_db")),
               da = json_number_value(json_object_get(o, "d_oaspl_db"));
        printf("    %s (%3.0f, %2.0f): dBVISPL %+.2f dB, dOASPL %+.2f dB, correlation %.4f\n",
               json_string_value(json_object_get(o, "label")), json_number_value(json_object_get(o, "azimuth_deg")),
               json_number_value(json_object_get(o, "elevation_deg")), db, da,
               json_number_value(json_object_get(o, "correlation")));
        bad += fabs(db) > 0.5 || fabs(da) > 0.5;
    }
    for (size_t k = 0; k < NTRUTH; k++) {
        double got = json_number_value(json_object_get(params, truth[k].name));
        double tol = unknown_phase ? truth[k].tol_unknown : truth[k].tol;
        int ok = tol < 0 || fabs(got - truth[k].value) <= tol;
        printf("    %-8s truth %9.5g identified %9.5g", truth[k].name, truth[k].value, got);
        if (tol < 0)
            printf("  (not held here)\n");
        else
            printf("  (within %g%s)\n", tol, ok ? "" : ": NO");
        bad += !ok;
    }
    double e = json_number_value(json_object_get(fit, "error"));
    printf("    error %.3f Pa (sum of the 9 RMS residuals); the noise alone: %.3f Pa\n", e, floor_sum);
    assert_true(e < 1.05 * floor_sum); /* at the noise floor */
    api_response_clear(&res);
    assert_int_equal(bad, 0);
}

static void test_once_per_rev(void **state)
{
    (void)state;
    identify_and_check(0);
}

static void test_unknown_phase(void **state)
{
    (void)state;
    identify_and_check(1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_once_per_rev),
        cmocka_unit_test(test_unknown_phase),
    };
    /* make bench runs the once-per-rev case alone, several times, for its timing */
    if (getenv("FRAME_IDENTIFY_BENCH")) cmocka_set_test_filter("test_once_per_rev");
    return cmocka_run_group_tests_name("identify_accuracy", tests, setup, teardown);
}
