/* bench_predict.c — the seed's §5.2 claim at full resolution (5 x 5 deg
 * BVISPL hemispheres, 512 samples): physics-based estimates (POST /predict)
 * of the -7.5 deg hemisphere from the -3, -6, -9 deg points and of the -3 deg
 * hemisphere from -6 and -9 deg, against the conventional energy
 * interpolation of the hemispheres (engine/conventional.h). tests/api/
 * test_predict.c asserts the same at 15 x 15 deg; this prints the table.
 * Usage: build/tests/bench/bench_predict */
#include <assert.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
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

int main(void)
{
    if (setup()) {
        fprintf(stderr, "bench_predict: no store\n");
        return 1;
    }
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    claim_result r;
    if (claim_seed_run(&ctx, 5, 512, &r)) return 1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("  wall time %.1f s (%d compute threads)\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec),
           ctx.compute_threads);
    return teardown() ? 1 : 0;
}
