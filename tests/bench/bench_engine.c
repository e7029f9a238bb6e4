/*
 * bench_engine.c — engine throughput on the OLS baseline.
 *
 * OLS 1/7 rotor (R 0.957 m, c 0.1039 m, t/c 0.0971, b 2, twist -10 deg,
 * root cut-out 0.2), mu 0.164, M_H 0.620, C_T 0.0054, lambda 0.0135, sea
 * level; 9 observers at 3.25 m ahead of and toward the advancing side
 * (azimuth 120/150/180, elevation 0/30/45 below), 1024 samples, every effect
 * on (a notional tail rotor is added so tail_rotor has geometry).
 *
 * Reports (median of runs; single-core figures as thread CPU time, which
 * other load on the machine does not inflate, with the wall time beside):
 * a cold evaluation (new condition: geometry, thickness, tail rotor
 * computed), the loading basis at that condition, a warm evaluation (same
 * condition, new dependent parameters A..gamma1s and loading harmonics: what
 * an identification pays per trial), one identification trial as
 * api/identify_run.c makes it (evaluate with the loading harmonics zeroed,
 * then the cached basis), each stage alone, the wake-induced loads alone
 * (bvi_section_loads), and the wall time of a 5 x 5 deg BVISPL hemisphere
 * down to 90 deg below the plane (1368 directions) as api/compute.c runs it


 * Timings are reported only, never asserted.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "engine/bvi.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "server/pool.h"
#include "tests/support/ols_rotor.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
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
    engine_rotor r = ols_blade();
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

typedef struct {
    double cpu, wall;
} tm;

static void die(const char *what, const char *err)
{
    fprintf(stderr, "%s: %s\n", what, err);
    exit(1);
}

/* One evaluation; cold = a fresh condition (mu nudged). */
static tm time_eval(engine_workspace *ws, const double *p, const unsigned char *fx, int cold, int *serial)
{
    engine_condition c = cond0;
    if (cold) c.mu += 1e-9 * ++*serial;
    engine_result res;
    char err[256];
    double w0 = now(), c0 = cpu_now();
    if (engine_evaluate(ws, &c, p, fx, &res, err, sizeof err)) die("evaluate", err);
    return (tm){cpu_now() - c0, now() - w0};
}

static tm med(tm *v, int n)
{
    double a[64], b[64];
    for (int k = 0; k < n; k++) {
        a[k] = v[k].cpu;
        b[k] = v[k].wall;
    }
    return (tm){median(a, n), median(b, n)};
}

/* New dependent parameters for trial k (same condition). */
static void trial_params(double *p, const double *p0, int k)
{
    memcpy(p, p0, sizeof(double) * (size_t)effects_param_count());
    double f = 0.001 * (k + 1);
    p[EFFECTS_P_A] += f;
    p[EFFECTS_P_B] -= f;
    p[EFFECTS_P_C] += 0.5 * f;
    p[EFFECTS_P_D] -= 0.5 * f;
    p[EFFECTS_P_RR] -= 0.1 * f;
    p[EFFECTS_P_R0] += 0.01 * f;
    p[EFFECTS_P_CV] += 1e-3 * f;
    p[EFFECTS_P_GAMMA0] += f;
    p[EFFECTS_P_GAMMA1C] += f;
    p[EFFECTS_P_GAMMA1S] -= f;
    p[EFFECTS_P_TNS(1)] += 10 * f;
    p[EFFECTS_P_TNC(2)] -= 5 * f;
    p[EFFECTS_P_DNC(1)] += 2 * f;
}

enum { HEMI_CHUNK = 64, HEMI_MAX_SLOTS = 64 };

typedef struct {
    const engine_observer *obs;
    int n;
    double *levels;
    const double *p;
    const unsigned char *fx;
    engine_workspace *ws[HEMI_MAX_SLOTS]; /* per participant, reused over its chunks */
    double cpu[HEMI_MAX_SLOTS];           /* per participant */
} hemi_job;

/* As api/compute.c hemi_chunk: a workspace per participant (allocated at its
 * first chunk, the chunk's observers swapped in after), one evaluation per
 * chunk of 64 (a task of the pool). */
static void hemi_chunk(void *arg, int k, int slot)
{
    hemi_job *j = arg;
    engine_rotor r = ols();
    char err[256];
    double c0 = cpu_now();
    int first = k * HEMI_CHUNK, n = j->n - first < HEMI_CHUNK ? j->n - first : HEMI_CHUNK;
    if (!j->ws[slot] && !(j->ws[slot] = engine_workspace_alloc(&r, j->obs, j->n < HEMI_CHUNK ? j->n : HEMI_CHUNK, NULL,
                                                               err, sizeof err)))
        die("alloc", err);
    engine_workspace *ws = j->ws[slot];
    if (engine_workspace_observers(ws, j->obs + first, n, err, sizeof err)) die("observers", err);
    engine_result res;
    if (engine_evaluate(ws, &cond0, j->p, j->fx, &res, err, sizeof err)) die("evaluate", err);
    for (int i = 0; i < n; i++) j->levels[first + i] = res.metrics[i].bvispl_db;
    j->cpu[slot] += cpu_now() - c0;
}

/* On the service's compute pool (server/pool.h), as /hemisphere runs: threads - 1 pool threads and the caller. */
static double hemisphere(int threads, const double *p, const unsigned char *fx, double *lmin, double *lmax, double *cpu)
{
    enum { NAZ = 72, NEL = 19, NOBS = NAZ * NEL };
    static engine_observer obs[NOBS];
    static double lev[NOBS];
    for (int e = 0; e < NEL; e++)
        for (int a = 0; a < NAZ; a++) obs[e * NAZ + a] = dir_obs(3.25, 5.0 * a, 5.0 * e);
    if (threads > HEMI_MAX_SLOTS) threads = HEMI_MAX_SLOTS;
    char err[128];
    pool *pl = pool_create(threads - 1, err, sizeof err);
    if (!pl) die("pool", err);
    static hemi_job job;
    job = (hemi_job){.obs = obs, .n = NOBS, .levels = lev, .p = p, .fx = fx};
    double t0 = now();
    pool_run(pl, (NOBS + HEMI_CHUNK - 1) / HEMI_CHUNK, threads, hemi_chunk, &job);
    for (int k = 0; k < threads; k++) engine_workspace_free(job.ws[k]);
    double t = now() - t0;
    pool_free(pl);
    *cpu = 0.0;
    for (int k = 0; k < threads; k++) *cpu += job.cpu[k];
    *lmin = 1e9;
    *lmax = -1e9;
    for (int i = 0; i < NOBS; i++) {
        *lmin = fmin(*lmin, lev[i]);
        *lmax = fmax(*lmax, lev[i]);
    }
    return t;
}

static void machine(char *buf, size_t n)
{
    snprintf(buf, n, "unknown CPU");
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f) return;
    char line[512];
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "model name", 10)) {
            char *c = strchr(line, ':');
            if (c) {
                c += 1 + (c[1] == ' ');
                c[strcspn(c, "\n")] = 0;
                snprintf(buf, n, "%s", c);
            }
            break;
        }
    fclose(f);
}

static void line(const char *name, tm t, const char *note)
{
    printf("  %-44s %8.2f ms cpu  (%7.2f ms wall)%s\n", name, 1e3 * t.cpu, 1e3 * t.wall, note ? note : "");
}

int main(int argc, char **argv)
{
    int runs = argc > 1 ? atoi(argv[1]) : 7;
    if (runs < 1) runs = 1;
    if (runs > 64) runs = 64;
    engine_rotor r = ols();
    engine_observer obs[9];
    const double az[3] = {120, 150, 180}, el[3] = {0, 30, 45};
    for (int i = 0; i < 9; i++) obs[i] = dir_obs(3.25, az[i % 3], el[i / 3]);
    char err[256], cpu[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 9, NULL, err, sizeof err);
    if (!ws) die("alloc", err);
    int np = effects_param_count(), ne = effects_count(), serial = 0;
    double *p0 = calloc((size_t)np, sizeof *p0), *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1), *one = calloc((size_t)ne, 1);
    effects_defaults(p0, fx);
    for (int e = 0; e < ne; e++) fx[e] = 1;
    memcpy(p, p0, sizeof(double) * (size_t)np);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    double load[3] = {0, 0, 0};
    if (getloadavg(load, 3) < 0) load[0] = -1;
    machine(cpu, sizeof cpu);
    printf("FRAME engine benchmark: OLS baseline, 9 observers, 1024 samples, all effects on, median of %d runs\n",
           runs);
    printf("  machine: %s, %ld cores online, load average %.2f at start\n", cpu, ncpu, load[0]);
    tm t[64];
    /* cold: a new condition each run, then its loading basis */
    tm tb[64];
    for (int k = 0; k < runs; k++) {
        t[k] = time_eval(ws, p, fx, 1, &serial);
        engine_condition c = cond0;
        c.mu += 1e-9 * serial;
        const double *basis;
        int nb;
        double w0 = now(), c0 = cpu_now();
        if (engine_loading_basis(ws, &c, p, fx, &basis, &nb, err, sizeof err)) die("basis", err);
        tb[k] = (tm){cpu_now() - c0, now() - w0};
    }
    tm cold = med(t, runs), basis = med(tb, runs);
    /* warm: same condition, new dependent parameters each run */
    time_eval(ws, p, fx, 0, &serial);
    time_eval(ws, p, fx, 0, &serial); /* the caches of cond0: geometry, basis, thickness, tail */
    for (int k = 0; k < runs; k++) {
        trial_params(p, p0, k);
        t[k] = time_eval(ws, p, fx, 0, &serial);
    }
    tm warm = med(t, runs);
    /* an identification trial: evaluate with the loading harmonics zeroed, then the cached basis */
    for (int k = 0; k < runs; k++) {
        trial_params(p, p0, k);
        for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) p[j] = 0.0;
        double w0 = now(), c0 = cpu_now();
        engine_result res;
        const double *b;
        int nb;
        if (engine_evaluate(ws, &cond0, p, fx, &res, err, sizeof err) ||
            engine_loading_basis(ws, &cond0, p, fx, &b, &nb, err, sizeof err))
            die("identification trial", err);
        t[k] = (tm){cpu_now() - c0, now() - w0};
    }
    tm ident = med(t, runs);
    /* warm with new tail-rotor parameters (its cache misses) */
    const int it = effects_param_index("tail_rotor.thrust_ratio");
    for (int k = 0; k < runs; k++) {
        trial_params(p, p0, k);
        p[it] += 0.001 * (k + 1);
        t[k] = time_eval(ws, p, fx, 0, &serial);
    }
    tm warm_tail = med(t, runs);
    char note[128];
    line("full evaluation, cold (new condition)", cold, NULL);
    line("loading basis at a new condition (once)", basis, NULL);
    snprintf(note, sizeof note, "   -> %.0f evaluations/s on one core", 1.0 / warm.cpu);
    line("full evaluation, warm (new parameters)", warm, note);
    snprintf(note, sizeof note, "   -> %.0f trials/s on one core", 1.0 / ident.cpu);
    line("identification trial (evaluate + basis)", ident, note);
    line("warm, new tail-rotor parameters too", warm_tail, NULL);
    static const struct {
        const char *name;
        int effect;
    } stages[] = {{"thickness (chordwise)", EFFECTS_THICKNESS},
                  {"loading", EFFECTS_LOADING},
                  {"bvi (wake loads + radiation)", EFFECTS_BVI},
                  {"tail_rotor", EFFECTS_TAIL_ROTOR}};
    for (size_t s = 0; s < sizeof stages / sizeof stages[0]; s++) {
        memset(one, 0, (size_t)ne);
        one[stages[s].effect] = 1;
        if (stages[s].effect == EFFECTS_BVI)
            one[EFFECTS_WAKE_CONTRACTION] = one[EFFECTS_CORE_GROWTH] = one[EFFECTS_UNSTEADY_AERO] =
                one[EFFECTS_COMPRESSIBILITY] = 1;
        memcpy(p, p0, sizeof(double) * (size_t)np);
        for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, one, 1, &serial);
        tm c = med(t, runs);
        time_eval(ws, p, one, 0, &serial);
        time_eval(ws, p, one, 0, &serial);
        for (int k = 0; k < runs; k++) {
            trial_params(p, p0, k);
            t[k] = time_eval(ws, p, one, 0, &serial);
        }
        tm w = med(t, runs);
        printf("  stage %-38s cold %7.2f ms  warm %7.2f ms cpu\n", stages[s].name, 1e3 * c.cpu, 1e3 * w.cpu);
    }
    memset(one, 0, (size_t)ne);
    one[EFFECTS_THICKNESS] = one[EFFECTS_LOADING] = one[EFFECTS_GROUND_REFLECTION] = 1;
    memcpy(p, p0, sizeof(double) * (size_t)np);
    for (int k = 0; k < runs; k++) t[k] = time_eval(ws, p, one, 1, &serial);
    printf("  stage %-38s cold %7.2f ms cpu (thickness + loading + their images)\n", "ground_reflection",
           1e3 * med(t, runs).cpu);
    /* the wake-induced loads alone, at the bvi effect's discretisation (half
     * the engine's azimuth steps, engine/effects/bvi_effect.c) and at full */
#ifndef BENCH_BASELINE
    {
        int nsec, nazi;
        const double *rs, *cn;
        if (engine_section_loads(ws, &nsec, &nazi, &rs, &cn, err, sizeof err)) die("section loads", err);
        double chord[256];
        for (int i = 0; i < nsec; i++) chord[i] = r.chord_m / r.radius_m;
        double alpha = engine_alpha_tpp_deg(&cond0) * M_PI / 180.0;
        for (int half = 1; half >= 0; half--) {
            int na = half ? nazi / 2 : nazi;
            bvi_workspace *bw = bvi_alloc(r.blades, nsec, rs, chord, na, 0, err, sizeof err);
            double *dL = malloc(sizeof(double) * (size_t)r.blades * na * nsec);
            if (!bw || !dL) die("bvi", err);
            for (int k = 0; k < runs; k++) {
                trial_params(p, p0, k);
                bvi_input in = {cond0.mu,
                                cond0.mach_hover,
                                cond0.ct,
                                cond0.lambda,
                                alpha,
                                p[EFFECTS_P_A],
                                p[EFFECTS_P_B],
                                p[EFFECTS_P_C],
                                p[EFFECTS_P_D],
                                p[EFFECTS_P_RR],
                                p[EFFECTS_P_R0],
                                p[EFFECTS_P_CV],
                                p[EFFECTS_P_GAMMA0],
                                p[EFFECTS_P_GAMMA1C],
                                p[EFFECTS_P_GAMMA1S],
                                1,
                                1,
                                1,
                                1};
                double w0 = now(), c0 = cpu_now();
                if (bvi_section_loads(bw, &in, dL, err, sizeof err)) die("bvi loads", err);
                t[k] = (tm){cpu_now() - c0, now() - w0};
            }
            printf("  %s wake-induced loads, %d strips x %d azimuths x %d nodes x %d blades: %6.2f ms cpu\n",
                   half ? "of which" : "for reference, full-resolution", nsec, na, bvi_wake_nodes(bw), r.blades,
                   1e3 * med(t, runs).cpu);
            bvi_free(bw);
            free(dL);
        }
    }
#endif
    engine_workspace_free(ws);
    int threads = ncpu > 0 && ncpu < 64 ? (int)ncpu : 1;
    double lmin, lmax, th[5], tc[5], hc;
    int hr = runs < 3 ? runs : 3;
    for (int k = 0; k < hr; k++) th[k] = hemisphere(threads, p0, fx, &lmin, &lmax, &tc[k]);
    printf("  BVISPL hemisphere 5x5 deg to 90 deg below (72 x 19 = 1368 directions at 3.25 m, chunks of 64),\n"
           "    %d threads: %.3f s wall, %.3f s cpu in all (BVISPL %.1f..%.1f dB)\n",
           threads, median(th, hr), median(tc, hr), lmin, lmax);
    th[0] = hemisphere(1, p0, fx, &lmin, &lmax, &hc);
    printf("    1 thread: %.3f s wall, %.3f s cpu\n", th[0], hc);
    free(p0);
    free(p);
    free(fx);
    free(one);
    return 0;
}
