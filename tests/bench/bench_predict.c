/* bench_predict.c — the seed's §5.2 claim at full resolution (5 x 5 deg
 * BVISPL hemispheres, 512 samples): physics-based estimates (POST /predict)
 * of the -7.5 deg hemisphere from the -3, -6, -9 deg points and of the -3 deg
 * hemisphere from -6 and -9 deg, against the conventional energy
 * interpolation of the hemispheres (engine/conventional.h). tests/api/
 * test_predict.c asserts the same at 15 x 15 deg; this prints the table.
 *
 * First the speed of a planner's /predict (issue 17): one observer, 32
 * samples, the demo Bell 206B3 (4 points, auto = rbf), each request at a
 * condition not asked before: the cold first request (the fit: estimator,
 * leave-one-out refits, the dB report's engine evaluations), the warm ones
 * (median of PREDICT_RUNS, the fit from memory), and the first request after
 * the memory is cleared (the fit rebuilt from the store), and requests that
 * each fit again, as every request did before. Target: warm <= 20 ms.
 * Usage: build/tests/bench/bench_predict [speed]   ("speed": that part only) */
#include <assert.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
#include "api/predict.h"
#include "tests/support/claim.h"

static api_ctx ctx;
static char dir[64];

static int setup(void)
{
    gsl_set_error_handler_off();
    snprintf(dir, sizeof dir, "/tmp/frame-bench-predict-XXXXXX");
    if (!mkdtemp(dir)) return -1;
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/frame.db", dir);
    ctx.store = db_store_open(path, err, sizeof err);
    ctx.db_ready = ctx.store != NULL;
    ctx.compute_threads = 2;
    ctx.workers = 1;
    ctx.openapi_path = "api/openapi.json";
    return ctx.store && api_seed_demo(&ctx, err, sizeof err) >= 0 ? 0 : -1;
}

static int teardown(void)
{
    db_store_close(ctx.store);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* One single-observer request (/predict, or /timehistory with the model's
 * nearest point: the same evaluation without estimation) at lambda; its
 * wall time in ms (negative on failure). */
static double request_ms(const char *path, double lambda)
{
    char b[512];
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,\"lambda\":%.9f},"
             "\"samples\":32,\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}]}",
             lambda);
    json_t *body = json_loads(b, 0, NULL);
    api_request req = {.method = "POST", .path = path, .body = body, .content_type = "application/json"};
    api_response res;
    memset(&res, 0, sizeof res);
    double t0 = now_s();
    int st = api_dispatch(&ctx, &req, &res);
    size_t len;
    char *text = api_response_body(&res, &len); /* serialised, as the server sends it */
    double ms = 1e3 * (now_s() - t0);
    st = st ? st : res.status;
    free(text);
    api_response_clear(&res);
    json_decref(body);
    return st == 200 ? ms : -1;
}

static double predict_ms(double lambda) { return request_ms("/predict", lambda); }

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define PREDICT_RUNS 21
static int predict_speed(void)
{
    double lam = 0.004, warm[PREDICT_RUNS];
    long f0 = api_predict_fits();
    double cold = predict_ms(lam);
    for (int i = 0; i < PREDICT_RUNS; i++) warm[i] = predict_ms(lam += 1e-4);
    long fits = api_predict_fits() - f0;
    api_predict_cache_clear();
    long l0 = api_predict_store_loads();
    double stored = predict_ms(lam += 1e-4);
    long loads = api_predict_store_loads() - l0;
    /* as before issue 17: every request fits (and reports) again */
    double refit[5];
    for (int i = 0; i < 5; i++) {
        api_predict_forget(&ctx, 1);
        refit[i] = predict_ms(lam += 1e-4);
    }
    double th[PREDICT_RUNS];
    for (int i = 0; i < PREDICT_RUNS; i++) th[i] = request_ms("/timehistory", lam += 1e-4);
    qsort(warm, PREDICT_RUNS, sizeof *warm, cmp_double);
    qsort(refit, 5, sizeof *refit, cmp_double);
    qsort(th, PREDICT_RUNS, sizeof *th, cmp_double);
    if (cold < 0 || warm[0] < 0 || stored < 0 || refit[0] < 0 || th[0] < 0) return -1;
    printf("== /predict, one observer, 32 samples, a new condition each request (demo Bell 206B3, rbf)\n");
    printf("  cold (fit and its reports computed)  %8.2f ms\n", cold);
    printf("  warm (fit from memory)               %8.2f ms median of %d (min %.2f, max %.2f); target <= 20 ms\n",
           warm[PREDICT_RUNS / 2], PREDICT_RUNS, warm[0], warm[PREDICT_RUNS - 1]);
    printf("  first after a restart (fit from the store) %8.2f ms\n", stored);
    printf("  fits computed %ld, rebuilt from the store %ld\n", fits, loads);
    printf("  every request fitting again (the code before issue 17) %8.2f ms median of 5\n", refit[2]);
    printf("  the same evaluation by /timehistory (no estimation: the floor) %8.2f ms median of %d\n",
           th[PREDICT_RUNS / 2], PREDICT_RUNS);
    FILE *la = fopen("/proc/loadavg", "r");
    double load = 0;
    if (la && fscanf(la, "%lf", &load) == 1)
        printf("  load average %.1f on %ld cores\n", load, sysconf(_SC_NPROCESSORS_ONLN));
    if (la) fclose(la);
    return 0;
}

int main(int argc, char **argv)
{
    if (setup()) {
        fprintf(stderr, "bench_predict: no store\n");
        return 1;
    }
    if (predict_speed()) return 1;
    if (argc > 1 && strcmp(argv[1], "speed") == 0) return teardown() ? 1 : 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    claim_result r;
    if (claim_seed_run(&ctx, 5, 512, &r)) return 1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("  wall time %.1f s (%d compute threads)\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec),
           ctx.compute_threads);
    return teardown() ? 1 : 0;
}
