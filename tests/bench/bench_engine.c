/*
 * bench_engine.c — engine throughput on the OLS baseline.
 *
 * OLS 1/7 rotor (R 0.957 m, c 0.1039 m, t/c 0.0971, b 2, twist -10 deg,
 * root cut-out 0.2), mu 0.164, M_H 0.620, C_T 0.0054, lambda 0.0135, sea
 * level; 9 observers at 3.25 m ahead of and toward the advancing side
 * (azimuth 120/150/180, elevation 0/30/45 below), 1024 samples, every effect
 * on (a notional tail rotor is added so tail_rotor has geometry).
 *
 * Reports (median of runs): a cold evaluation (new condition: thickness and
 * the loading basis are computed), a warm one (same condition, new
 * dependent parameters: what an identification pays per evaluation), each
 * stage alone, and the wall time of a 5 x 5 deg BVISPL hemisphere (1368
 * observers, one workspace per thread, all cores).
 */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "engine/effects.h"
#include "engine/engine.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp);
    return v[n / 2];
}

static engine_rotor ols(void)
{
    engine_rotor r = {0};
    r.blades = 2;
    r.radius_m = 0.957;
    r.chord_m = 0.1039;
    r.thickness_ratio = 0.0971;
    r.twist_deg = -10.0;
    r.root_cutout = 0.2;
    r.cd0 = 0.008;
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 5.2, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    return r;
}

static const engine_condition cond0 = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static engine_observer dir_obs(double r, double az_deg, double el_deg)
{
    double az = az_deg * M_PI / 180.0, el = el_deg * M_PI / 180.0;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

/* Time one evaluation with the given switches; cold = fresh condition. */
static double time_eval(engine_workspace *ws, const double *p, const unsigned char *fx, int cold, int *serial)
{
    engine_condition c = cond0;
    if (cold) c.mu += 1e-9 * ++*serial;
    engine_result res;
    char err[256];
    double t0 = now();
    if (engine_evaluate(ws, &c, p, fx, &res, err, sizeof err)) {
        fprintf(stderr, "evaluate: %s\n", err);
        exit(1);
    }
    return now() - t0;
}

typedef struct {
    const engine_observer *obs;
    int n;
    double *levels;
    const double *p;
    const unsigned char *fx;
} hemi_job;

static void *hemi_worker(void *arg)
{
    hemi_job *j = arg;
    engine_rotor r = ols();
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, j->obs, j->n, NULL, err, sizeof err);
    if (!ws) {
        fprintf(stderr, "alloc: %s\n", err);
        exit(1);
    }
    engine_result res;
    if (engine_evaluate(ws, &cond0, j->p, j->fx, &res, err, sizeof err)) {
        fprintf(stderr, "evaluate: %s\n", err);
        exit(1);
    }
    for (int i = 0; i < j->n; i++) j->levels[i] = res.metrics[i].bvispl_db;
    engine_workspace_free(ws);
    return NULL;
}

static double hemisphere(int threads, const double *p, const unsigned char *fx, double *lmin, double *lmax)
{
    enum { NAZ = 72, NEL = 19, NOBS = NAZ * NEL };
    static engine_observer obs[NOBS];
    static double lev[NOBS];
    for (int e = 0; e < NEL; e++)
        for (int a = 0; a < NAZ; a++) obs[e * NAZ + a] = dir_obs(3.25, 5.0 * a, 5.0 * e);
    pthread_t th[64];
    hemi_job jobs[64];
    double t0 = now();
    int per = (NOBS + threads - 1) / threads;
    for (int k = 0; k < threads; k++) {
        int lo = k * per, hi = lo + per > NOBS ? NOBS : lo + per;
        jobs[k] = (hemi_job){obs + lo, hi - lo, lev + lo, p, fx};
        pthread_create(&th[k], NULL, hemi_worker, &jobs[k]);
    }
    for (int k = 0; k < threads; k++) pthread_join(th[k], NULL);
    double t = now() - t0;
    *lmin = 1e9;
    *lmax = -1e9;
    for (int i = 0; i < NOBS; i++) {
        *lmin = fmin(*lmin, lev[i]);
        *lmax = fmax(*lmax, lev[i]);
    }
    return t;
}

int main(int argc, char **argv)
{
    int runs = argc > 1 ? atoi(argv[1]) : 7;
    if (runs < 1) runs = 1;
    engine_rotor r = ols();
    engine_observer obs[9];
    const double az[3] = {120, 150, 180}, el[3] = {0, 30, 45};
    for (int i = 0; i < 9; i++) obs[i] = dir_obs(3.25, az[i % 3], el[i / 3]);
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 9, NULL, err, sizeof err);
    if (!ws) {
        fprintf(stderr, "alloc: %s\n", err);
        return 1;
    }
    int np = effects_param_count(), ne = effects_count(), serial = 0;
    double *p = calloc((size_t)np, sizeof *p), t[64];
    unsigned char *fx = calloc((size_t)ne, 1), *one = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    for (int e = 0; e < ne; e++) fx[e] = 1;
    printf("FRAME engine benchmark: OLS baseline, 9 observers, 1024 samples, all effects on, %d runs\n", runs);
    for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, fx, 1, &serial);
    double cold = median(t, runs);
    time_eval(ws, p, fx, 0, &serial); /* fill the caches of cond0 */
    for (int k = 0; k < runs; k++) {
        p[EFFECTS_P_TNS(1)] = 0.01 * k; /* new dependent parameters, same condition */
        p[EFFECTS_P_A] = 0.85 + 0.001 * k;
        t[k] = time_eval(ws, p, fx, 0, &serial);
    }
    double warm = median(t, runs);
    printf("  full evaluation, cold (new condition)   %8.2f ms\n", 1e3 * cold);
    printf("  full evaluation, warm (new parameters)  %8.2f ms   -> %.0f evaluations/s on one core\n", 1e3 * warm,
           1.0 / warm);
    static const struct { const char *name; int effect; } stages[] = {
        {"thickness (chordwise)", EFFECTS_THICKNESS}, {"loading (cold: 22-term basis)", EFFECTS_LOADING},
        {"bvi", EFFECTS_BVI}, {"tail_rotor", EFFECTS_TAIL_ROTOR}};
    for (size_t s = 0; s < sizeof stages / sizeof stages[0]; s++) {
        memset(one, 0, (size_t)ne);
        one[stages[s].effect] = 1;
        for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, one, 1, &serial);
        double c = median(t, runs);
        time_eval(ws, p, one, 0, &serial);
        for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, one, 0, &serial);
        printf("  stage %-32s cold %8.2f ms  warm %8.2f ms\n", stages[s].name, 1e3 * c, 1e3 * median(t, runs));
    }
    memset(one, 0, (size_t)ne);
    one[EFFECTS_THICKNESS] = one[EFFECTS_LOADING] = one[EFFECTS_GROUND_REFLECTION] = 1;
    for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, one, 1, &serial);
    printf("  stage %-32s cold %8.2f ms (thickness + loading + their images)\n", "ground_reflection", 1e3 * median(t, runs));
    engine_workspace_free(ws);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    int threads = ncpu > 0 && ncpu < 64 ? (int)ncpu : 1;
    double lmin, lmax, th[5];
    int hr = runs < 3 ? runs : 3;
    for (int k = 0; k < hr; k++) th[k] = hemisphere(threads, p, fx, &lmin, &lmax);
    printf("  BVISPL hemisphere 5x5 deg (72 x 19 = 1368 observers at 3.25 m), %d threads: %.3f s "
           "(BVISPL %.1f..%.1f dB)\n", threads, median(th, hr), lmin, lmax);
    th[0] = hemisphere(1, p, fx, &lmin, &lmax);
    printf("  same hemisphere on 1 thread: %.3f s\n", th[0]);
    free(p);
    free(fx);
    free(one);
    return 0;
}
