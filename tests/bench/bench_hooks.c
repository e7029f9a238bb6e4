/*
 * bench_hooks.c — what the effect hook stages of issue 15 cost when no user
 * effect is loaded (the criterion: <= 5 % of a warm evaluation).
 *
 * OLS baseline as bench_engine.c (mu 0.164, M_H 0.620, C_T 0.0054, 9
 * observers at 3.25 m, 1024 samples), warm evaluations: the same condition,
 * new dependent parameters A .. gamma1s each run (the wake-induced loads are
 * recomputed: what an identification pays per trial). Three effect sets:
 *   default   the catalogue's default_on set;
 *   builtin9  the nine built-in effects of the tree before issue 15's hooks
 *             (thickness .. ground_reflection) all on;
 *   +catalog  builtin9 plus blade_motion and control_inputs on at their
 *             defaults (zero motion, zero inputs: the blade stage runs and
 *             changes nothing). Only where those effects exist.
 * Built from the same source against the tree before the hooks (310f7b1,
 * i.e. cdd360f with its build fixed) and after, it prints the same lines, so
 * the two can be compared. Median thread CPU time of RUNS evaluations (arg 1,
 * default 21), wall time beside. Reported only, never asserted.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"

static double now(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static const engine_condition cond0 = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static void run(engine_workspace *ws, const char *name, const unsigned char *fx, int runs)
{
    int np = effects_param_count();
    double *p0 = calloc((size_t)np, sizeof *p0), *p = calloc((size_t)np, sizeof *p);
    double cpu[256], wall[256];
    effects_defaults(p0, NULL);
    engine_result res;
    char err[256];
    for (int k = -2; k < runs; k++) { /* two warm-ups: the condition's caches */
        memcpy(p, p0, sizeof(double) * (size_t)np);
        double f = 0.001 * (k + 3);
        p[EFFECTS_P_A] += f;
        p[EFFECTS_P_C] += 0.5 * f;
        p[EFFECTS_P_R0] += 0.01 * f;
        p[EFFECTS_P_GAMMA0] += f;
        p[EFFECTS_P_GAMMA1C] += f;
        double w0 = now(CLOCK_MONOTONIC), c0 = now(CLOCK_THREAD_CPUTIME_ID);
        if (engine_evaluate(ws, &cond0, p, fx, &res, err, sizeof err)) {
            fprintf(stderr, "%s: %s\n", name, err);
            exit(1);
        }
        if (k >= 0) {
            cpu[k] = now(CLOCK_THREAD_CPUTIME_ID) - c0;
            wall[k] = now(CLOCK_MONOTONIC) - w0;
        }
    }
    qsort(cpu, (size_t)runs, sizeof *cpu, cmp);
    qsort(wall, (size_t)runs, sizeof *wall, cmp);
    printf("  warm evaluation, %-9s %8.3f ms cpu (%8.3f ms wall), median of %d\n", name, 1e3 * cpu[runs / 2],
           1e3 * wall[runs / 2], runs);
    free(p0);
    free(p);
}

int main(int argc, char **argv)
{
    int runs = argc > 1 ? atoi(argv[1]) : 21;
    runs = runs < 1 ? 1 : (runs > 256 ? 256 : runs);
    engine_rotor r = ols_blade();
    engine_observer obs[9];
    const double az[3] = {120, 150, 180}, el[3] = {0, 30, 45};
    for (int i = 0; i < 9; i++) {
        double a = az[i % 3] * M_PI / 180.0, e = el[i / 3] * M_PI / 180.0;
        obs[i] = (engine_observer){3.25 * cos(e) * cos(a), 3.25 * cos(e) * sin(a), -3.25 * sin(e)};
    }
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 9, NULL, err, sizeof err);
    if (!ws) {
        fprintf(stderr, "alloc: %s\n", err);
        return 1;
    }
    int ne = effects_count();
    unsigned char *fx = calloc((size_t)ne, 1);
    printf("FRAME hook-stage overhead: OLS baseline, 9 observers, 1024 samples, %d effects in the registry\n", ne);
    effects_defaults(NULL, fx);
    run(ws, "default", fx, runs);
    for (int e = 0; e < ne && e < 9; e++) fx[e] = 1;
    fx[EFFECTS_TAIL_ROTOR] = 0; /* no tail geometry on this rotor */
    run(ws, "builtin9", fx, runs);
    int bm = effects_find("blade_motion"), ci = effects_find("control_inputs");
    if (bm >= 0 && ci >= 0) {
        fx[bm] = fx[ci] = 1;
        run(ws, "+catalog", fx, runs);
    } else {
        printf("  warm evaluation, +catalog  (no blade_motion / control_inputs in this tree)\n");
    }
    engine_workspace_free(ws);
    free(fx);
    return 0;
}
