/*
 * bench_footprint.c — POST /footprint's computation (issue 17) on the
 * service's compute pool (server/pool.h, 2 participants), in-process on a
 * temporary store seeded with the demo models (Bell 206B3, model 1):
 *  1. a 60 s level flyover at 0.5 s steps (121 emission times) over a
 *     2 km x 2 km grid at 50 m (1681 receivers), soft ground, SEL, LAmax,
 *     LASmax: target <= 5 s;
 *  2. a descending, decelerating approach (-2.2 deg, 40 -> 31 m/s in 1 m/s
 *     steps every 6 s: 10 distinct conditions) on the same grid: target <= 10 s.
 * Prints the wall time, the source evaluations and the targets; never fails on
 * speed (COMMON.md: speed figures are not pass/fail).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/api.h"
#include "api/footprint.h"
#include "server/pool.h"
#include "tests/support/store.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* CPU seconds of the process (all threads): on a shared machine the wall time says more about the neighbours */
static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static const char *grid =
    "\"grid\":{\"x_min_m\":-1000,\"x_max_m\":1000,\"y_min_m\":-1000,\"y_max_m\":1000,\"step_m\":50},"
    "\"metrics\":[\"sel_dba\",\"lamax_dba\",\"lasmax_dba\"],\"ground\":{\"type\":\"soft\"}";

static void run(api_ctx *ctx, const char *name, const char *body, double target)
{
    json_error_t je;
    json_t *b = json_loads(body, 0, &je);
    if (!b) {
        fprintf(stderr, "bad JSON: %s\n", je.text);
        exit(1);
    }
    api_response res = {0};
    json_t *doc = NULL;
    double t0 = now(), c0 = cpu();
    int rc = api_footprint_compute(ctx, b, &doc, &res);
    double dt = now() - t0, dc = cpu() - c0;
    if (rc) {
        char *d = json_dumps(res.json, 0);
        fprintf(stderr, "%s failed: %d %s\n", name, rc, d ? d : "");
        exit(1);
    }
    json_t *g = json_object_get(doc, "grid");
    size_t n = json_array_size(json_object_get(g, "x_m")) * json_array_size(json_object_get(g, "y_m"));
    printf("%-46s %zu receivers x %lld emission times, %lld source evaluation(s): %.2f s wall, %.2f CPU-s (sources "
           "%.2f s, propagation %.2f s wall; target <= %.0f s wall) %s\n",
           name, n, (long long)json_integer_value(json_object_get(doc, "emission_times")),
           (long long)json_integer_value(json_object_get(doc, "source_evaluations")), dt, dc,
           json_number_value(json_object_get(doc, "sources_s")),
           json_number_value(json_object_get(doc, "propagation_s")), target, dt <= target ? "ok" : "SLOW");
    json_decref(doc);
    json_decref(b);
    api_response_clear(&res);
}

int main(void)
{
    api_ctx ctx;
    char dir[64], err[256];
    if (ts_store_open(&ctx, dir, 1)) return 1;
    pool *pl = pool_create(1, err, sizeof err); /* one pool thread and the caller: 2 cores */
    if (!pl) {
        fprintf(stderr, "pool: %s\n", err);
        return 1;
    }
    ctx.parallel = pool_parallel, ctx.pool = pl, ctx.pool_slots = 2, ctx.compute_threads = 2;
    char body[8192];
    snprintf(body, sizeof body,
             "{\"model_id\":1,\"trajectory\":{\"time_s\":[0,60],\"x_m\":[-927,927],\"y_m\":[0,0],\"z_m\":[150,150],"
             "\"airspeed_m_s\":30.9,\"flight_path_deg\":0,\"mass_kg\":1450,\"rotor_rpm\":394},%s,"
             "\"options\":{\"history\":false}}",
             grid);
    run(&ctx, "level flyover 60 s, 150 m, 60 kt", body, 5);
    /* the approach: airspeed piecewise constant in 6 s windows (points 1 ms either side of each change) */
    char t[2048] = "", x[2048] = "", z[2048] = "", v[2048] = "";
    size_t lt = 0, lx = 0, lz = 0, lv = 0;
    for (int w = 0; w < 10; w++)
        for (int e = 0; e < 2; e++) {
            double tt = w * 6.0 + (e ? 5.999 : 0.0);
            if (w == 9 && e) tt = 60;
            const char *sep = lt ? "," : "";
            lt += (size_t)snprintf(t + lt, sizeof t - lt, "%s%.3f", sep, tt);
            lx += (size_t)snprintf(x + lx, sizeof x - lx, "%s%.2f", sep, -1000 + 2000 * tt / 60);
            lz += (size_t)snprintf(z + lz, sizeof z - lz, "%s%.2f", sep, 240 - 80 * tt / 60);
            lv += (size_t)snprintf(v + lv, sizeof v - lv, "%s%.1f", sep, 40.0 - w);
        }
    snprintf(body, sizeof body,
             "{\"model_id\":1,\"trajectory\":{\"time_s\":[%s],\"x_m\":[%s],\"y_m\":[%s],\"z_m\":[%s],"
             "\"airspeed_m_s\":[%s],\"flight_path_deg\":-2.2,\"mass_kg\":1450,\"rotor_rpm\":394},%s,"
             "\"options\":{\"history\":false}}",
             t, x, "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0", z, v, grid);
    run(&ctx, "descending approach, 10 distinct conditions", body, 10);
    pool_free(pl);
    ts_store_close(&ctx, dir);
    return 0;
}
