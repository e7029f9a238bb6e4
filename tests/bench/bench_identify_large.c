/*
 * bench_identify_large.c — identification of a flight-test-sized dataset
 * (issue 14, "Speed"): 3 conditions x 41 observers x 1024 samples, made by
 * the engine at known parameters (the OLS baseline of test_identify_accuracy
 * at three advance ratios) plus Gaussian noise of 1 % of each record's peak
 * to peak, identified per_condition with the job's defaults on the compute
 * pool (2 participants on this machine), in-process on a temporary store.
 * Prints the wall time, the evaluations, and per condition the fit's
 * per-observer BVISPL and OASPL errors (max, rms, how many beyond 0.5 dB)
 * with the parameters against the truth. Target: <= 300 s on 2 cores.
 * Never fails on speed (COMMON.md); exits 1 only if the job fails.
 *
 * FRAME_BENCH_PROBE=N: a bounded "before" probe — N swarm generations per
 * condition, no refinement — printing the evaluation rate, from which the
 * full run's time is projected (evaluations of a default run / rate).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
#include "api/identify.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "server/pool.h"
#include "tests/support/store.h"

#define NOBS    41
#define SAMPLES 1024
#define NCOND   3

static const struct {
    const char *name;
    double value;
} truth[] = {{"rr", 0.95},      {"D", 0.80},  {"A", 0.86},    {"C", 1.02},       {"gamma0", 1.05},
             {"gamma1s", 0.30}, {"T0", 1.00}, {"T1c", 0.02},  {"T1s", -0.05},    {"D0", 0.08},
             {"r0", 0.006},     {"B", -1.1},  {"Cv", 6.5e-5}, {"gamma1c", -0.02}};
#define NTRUTH (sizeof truth / sizeof truth[0])

static const double mus[NCOND] = {0.150, 0.164, 0.180}, lambdas[NCOND] = {0.0125, 0.0135, 0.0150};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the process (every thread): on a shared machine the wall
 * time depends on the other load, CPU / 2 is the 2-core time it would take alone. */
static double cpu_s(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return (double)u.ru_utime.tv_sec + 1e-6 * (double)u.ru_utime.tv_usec + (double)u.ru_stime.tv_sec +
           1e-6 * (double)u.ru_stime.tv_usec;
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

/* A processed flyover's virtual observers: azimuth every 9 deg round the
 * rotor, from in-plane to 45 deg below, 3.25 m from the hub. */
static void observer_dir(int i, double *az_deg, double *el_deg)
{
    *az_deg = 9.0 * i;
    *el_deg = 15.0 * (i % 4);
}

static long long make_dataset(api_ctx *ctx)
{
    engine_rotor rotor = {.blades = 2,
                          .radius_m = 0.957,
                          .chord_m = 0.1039,
                          .thickness_ratio = 0.0971,
                          .twist_deg = -10,
                          .root_cutout = 0.2};
    engine_observer obs[NOBS];
    for (int i = 0; i < NOBS; i++) {
        double a, e;
        observer_dir(i, &a, &e);
        double az = a * M_PI / 180, el = e * M_PI / 180, r = 3.25;
        obs[i] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
    }
    double p[1024];
    unsigned char eff[64];
    static double truth_p[512];
    effects_defaults(truth_p, eff);
    for (size_t k = 0; k < NTRUTH; k++) truth_p[effects_param_index(truth[k].name)] = truth[k].value;
    engine_options opt = {.samples = SAMPLES};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&rotor, obs, NOBS, &opt, err, sizeof err);
    if (!ws) return fprintf(stderr, "engine: %s\n", err), -1;
    json_t *conds = json_array();
    uint64_t seed = 0x2385u;
    for (int c = 0; c < NCOND; c++) {
        engine_condition cond = {.mu = mus[c],
                                 .mach_hover = 0.620,
                                 .ct = 0.0054,
                                 .lambda = lambdas[c],
                                 .density_kg_m3 = 1.225,
                                 .sound_speed_m_s = 340.294};
        engine_result r;
        if (engine_evaluate(ws, &cond, truth_p, eff, &r, err, sizeof err))
            return fprintf(stderr, "engine: %s\n", err), -1;
        json_t *jobs = json_array();
        for (int i = 0; i < NOBS; i++) {
            double lo = 1e300, hi = -1e300;
            memcpy(p, r.pressure_pa + (size_t)i * SAMPLES, sizeof p);
            for (int k = 0; k < SAMPLES; k++) lo = fmin(lo, p[k]), hi = fmax(hi, p[k]);
            double sigma = 0.01 * (hi - lo);
            json_t *a = json_array();
            for (int k = 0; k < SAMPLES; k++) json_array_append_new(a, json_real(p[k] + sigma * gauss(&seed)));
            double az, el;
            observer_dir(i, &az, &el);
            char label[16];
            snprintf(label, sizeof label, "m%02d", i);
            json_array_append_new(jobs, json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:f}", "label", label, "azimuth_deg", az,
                                                  "elevation_deg", el, "radius_m", 3.25, "sample_rate_hz",
                                                  r.sample_rate_hz, "pressure_pa", a, "noise_pa", sigma));
        }
        char label[32];
        snprintf(label, sizeof label, "mu=%.3f", mus[c]);
        json_array_append_new(conds, json_pack("{s:s,s:{s:f,s:f,s:f,s:f},s:s,s:o}", "label", label, "condition", "mu",
                                               mus[c], "mach_hover", 0.620, "ct", 0.0054, "lambda", lambdas[c],
                                               "phase_reference", "once_per_rev", "observers", jobs));
    }
    engine_workspace_free(ws);
    json_t *ds =
        json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:o}", "name", "flight-test-sized, synthetic", "source",
                  "synthetic", "rotor", "name", "OLS 1/7", "blades", 2, "radius_m", 0.957, "chord_m", 0.1039,
                  "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2, "conditions", conds);
    long long id = ts_post_dataset(ctx, ds);
    json_decref(ds);
    return id;
}

static void report(api_ctx *ctx, long long model)
{
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", model);
    api_request req = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(ctx, &req, &res);
    size_t ci;
    json_t *pt;
    int beyond_all = 0;
    json_array_foreach(json_object_get(res.json, "points"), ci, pt)
    {
        json_t *fit = json_object_get(pt, "fit"), *params = json_object_get(pt, "params");
        double mb = 0, mo = 0, sb = 0, so = 0, floor_sum = 0;
        int n = 0, beyond = 0;
        size_t i;
        json_t *o;
        printf("  %s: per-observer dBVISPL / dOASPL (dB):\n   ", json_string_value(json_object_get(pt, "label")));
        json_array_foreach(json_object_get(fit, "observers"), i, o)
        {
            double db = json_number_value(json_object_get(o, "d_bvispl_db")),
                   da = json_number_value(json_object_get(o, "d_oaspl_db"));
            printf(" %+.2f/%+.2f%s", db, da, i % 8 == 7 ? "\n   " : "");
            mb = fmax(mb, fabs(db)), mo = fmax(mo, fabs(da));
            sb += db * db, so += da * da, n++;
            beyond += fabs(db) > 0.5 || fabs(da) > 0.5;
            floor_sum += json_number_value(json_object_get(o, "noise_pa"));
        }
        printf("\n    BVISPL max %.2f rms %.2f dB; OASPL max %.2f rms %.2f dB; %d of %d observers beyond 0.5 dB\n", mb,
               sqrt(sb / (n ? n : 1)), mo, sqrt(so / (n ? n : 1)), beyond, n);
        printf("    error %.3f Pa; the noise alone %.3f Pa\n   ", json_number_value(json_object_get(fit, "error")),
               floor_sum);
        for (size_t k = 0; k < NTRUTH; k++)
            printf(" %s %.4g (%.4g)%s", truth[k].name, json_number_value(json_object_get(params, truth[k].name)),
                   truth[k].value, k % 5 == 4 ? "\n   " : "");
        printf("\n");
        beyond_all += beyond;
    }
    printf("  observers beyond 0.5 dB over the %d conditions: %d\n", NCOND, beyond_all);
    api_response_clear(&res);
}

int main(void)
{
    api_ctx ctx;
    char dir[64];
    memset(&ctx, 0, sizeof ctx);
    if (ts_store_open(&ctx, dir, 0)) return fprintf(stderr, "store\n"), 1;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[256];
    pool *compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err);
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = cores > 0 ? (int)cores : 1;
    int rc = 1;
    long long ds = make_dataset(&ctx);
    const char *probe = getenv("FRAME_BENCH_PROBE");
    if (ds > 0) {
        char body[256];
        if (probe)
            snprintf(body, sizeof body,
                     "{\"dataset_id\":%lld,\"seed\":7,\"mode\":\"per_condition\",\"swarm\":{\"iterations\":%d,"
                     "\"refine\":false}}",
                     ds, atoi(probe) > 0 ? atoi(probe) : 2);
        else
            snprintf(body, sizeof body, "{\"dataset_id\":%lld,\"seed\":7,\"mode\":\"per_condition\"}", ds);
        db_conn *c = db_conn_get(ctx.store, err, sizeof err);
        int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
        db_job_row row = {0};
        if (c && id > 0 && db_job_claim(c, "bench:1:0", 3600, &row) == id) {
            atomic_int stop = 0;
            api_job_env env = {.owner = "bench:1:0", .stop = &stop, .lease_s = 3600};
            double t0 = now(), u0 = cpu_s();
            api_identify_run(&ctx, c, &row, &env);
            double t = now() - t0, u = cpu_s() - u0;
            db_job_clear(&row);
            db_job_get(c, id, &row);
            printf("  %d conditions x %d observers x %d samples, per_condition, %ld cores: %lld evaluations in %.0f s "
                   "(%.1f evaluations/s), %.0f CPU s (%.1f evaluations per CPU s)%s\n",
                   NCOND, NOBS, SAMPLES, cores, (long long)row.evaluations, t, (double)row.evaluations / t, u,
                   (double)row.evaluations / u,
                   probe ? " [probe: bounded swarm, no refinement]" : "  (target <= 300 s)");
            if (!strcmp(row.state, "succeeded")) {
                rc = 0;
                if (!probe) report(&ctx, row.model_id);
            } else {
                fprintf(stderr, "job %s: %s\n", row.state, row.error ? row.error : "");
            }
            db_job_clear(&row);
        }
    }
    pool_free(compute);
    ts_store_close(&ctx, dir);
    return rc;
}
