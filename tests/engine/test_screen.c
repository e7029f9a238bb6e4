/* test_screen.c — the screening of missing effects (engine/ident/screen.h)
 * and its pieces: the Halton points, the SPD solve, the golden-section
 * search, Gauss-Newton, and the score of a synthetic model whose missing
 * effect is known. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <gsl/gsl_errno.h>
#include <errno.h>
#include <malloc.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/ident/screen.h"

/* An injected failing allocator (as SQLite's tests): when armed, the
 * fail_at-th allocation from then on returns NULL; live counts the bytes in
 * use, so a failure path that leaks shows. Not under AddressSanitizer, which
 * owns malloc itself. */
#ifndef __SANITIZE_ADDRESS__
#define FAILING_ALLOC 1
extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t n);
extern void *__libc_memalign(size_t align, size_t n);
extern void __libc_free(void *p);
static long fail_at = -1, nalloc;
static long long live;
static int alloc_fails(void) { return fail_at >= 0 && nalloc++ == fail_at; }
static void *counted(void *p)
{
    if (p) live += (long long)malloc_usable_size(p);
    return p;
}
void *malloc(size_t n) { return alloc_fails() ? NULL : counted(__libc_malloc(n)); }
void *calloc(size_t n, size_t size) { return alloc_fails() ? NULL : counted(__libc_calloc(n, size)); }
void *realloc(void *p, size_t n)
{
    if (alloc_fails()) return NULL;
    if (p) live -= (long long)malloc_usable_size(p);
    void *q = __libc_realloc(p, n);
    if (!q && p && n) live += (long long)malloc_usable_size(p); /* p is kept */
    return n ? counted(q) : q;
}
/* FFTW allocates through these and aborts when its planner's allocations
 * fail (alloc.c: "assertion failed"), so they are counted, never failed */
void *memalign(size_t align, size_t n) { return counted(__libc_memalign(align, n)); }
void *aligned_alloc(size_t align, size_t n) { return memalign(align, n); }
int posix_memalign(void **out, size_t align, size_t n)
{
    void *p = memalign(align, n);
    if (!p) return ENOMEM;
    *out = p;
    return 0;
}
void free(void *p)
{
    if (p) live -= (long long)malloc_usable_size(p);
    __libc_free(p);
}
#endif

/* ---------------------------------------------------------------- Halton */

/* Radical inverses: base 2 1/2 1/4 3/4 1/8 5/8 3/8 7/8; base 3 1/3 2/3 1/9
 * 4/9 7/9 2/9 5/9; base 5 1/5 2/5 3/5 4/5 1/25 ... (van der Corput). */
static void test_halton(void **state)
{
    (void)state;
    const double b2[7] = {1. / 2, 1. / 4, 3. / 4, 1. / 8, 5. / 8, 3. / 8, 7. / 8};
    const double b3[7] = {1. / 3, 2. / 3, 1. / 9, 4. / 9, 7. / 9, 2. / 9, 5. / 9};
    const double b5[7] = {1. / 5, 2. / 5, 3. / 5, 4. / 5, 1. / 25, 6. / 25, 11. / 25};
    double u[7 * 3];
    assert_int_equal(screen_halton(7, 3, u), ENGINE_OK);
    for (int t = 0; t < 7; t++) {
        assert_true(fabs(u[t * 3 + 0] - b2[t]) < 1e-15);
        assert_true(fabs(u[t * 3 + 1] - b3[t]) < 1e-15);
        assert_true(fabs(u[t * 3 + 2] - b5[t]) < 1e-15);
    }
    /* every point of the screening's table in [0, 1), and each coordinate's
     * first p - 1 values the multiples 1/p .. (p-1)/p of its prime p */
    enum { N = 95, D = SCREEN_MAX_PARAMS };
    static const int primes[D] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47};
    double *v = malloc(sizeof(double) * N * D);
    assert_non_null(v);
    assert_int_equal(screen_halton(N, D, v), ENGINE_OK);
    for (int i = 0; i < N * D; i++) assert_true(v[i] >= 0 && v[i] < 1);
    for (int j = 0; j < D; j++)
        for (int t = 1; t < primes[j] && t <= N; t++)
            assert_true(fabs(v[(t - 1) * D + j] - (double)t / primes[j]) < 1e-15);
    free(v);
    assert_int_equal(screen_halton(3, 0, u), ENGINE_EINVAL);
    assert_int_equal(screen_halton(-1, 2, u), ENGINE_EINVAL);
    assert_int_equal(screen_halton(0, 2, NULL), ENGINE_OK);
}

/* ------------------------------------------------------------- SPD solve */

static void test_spd_solve(void **state)
{
    (void)state;
    /* A = L L^T with a known lower-triangular L, x known, b = A x */
    enum { N = 5 };
    const double L[N][N] = {
        {2, 0, 0, 0, 0}, {-1, 3, 0, 0, 0}, {0.5, 0.25, 1.5, 0, 0}, {1, -2, 0.5, 4, 0}, {0.1, 0.2, -0.3, 0.4, 0.5}};
    const double x[N] = {1, -2, 3, 0.5, -0.25};
    double A[N * N], b[N] = {0};
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) {
            double s = 0;
            for (int k = 0; k < N; k++) s += L[i][k] * L[j][k];
            A[i * N + j] = s;
        }
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) b[i] += A[i * N + j] * x[j];
    assert_int_equal(screen_spd_solve(A, b, N), ENGINE_OK);
    for (int i = 0; i < N; i++) assert_true(fabs(b[i] - x[i]) < 1e-12);
    /* Hilbert matrix H_ij = 1 / (i + j + 1), n = 5 (condition number
     * 4.8e5): H x = H 1 gives x = 1 to about cond * eps */
    double H[N * N], h[N] = {0};
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) H[i * N + j] = 1.0 / (i + j + 1), h[i] += 1.0 / (i + j + 1);
    assert_int_equal(screen_spd_solve(H, h, N), ENGINE_OK);
    for (int i = 0; i < N; i++) assert_true(fabs(h[i] - 1) < 1e-9);
    /* 1 x 1 */
    double a1 = 4, b1 = 2;
    assert_int_equal(screen_spd_solve(&a1, &b1, 1), ENGINE_OK);
    assert_true(fabs(b1 - 0.5) < 1e-15);
    /* not positive definite: indefinite, zero pivot, not finite */
    double I2[4] = {1, 2, 2, 1}, c2[2] = {1, 1};
    assert_int_equal(screen_spd_solve(I2, c2, 2), ENGINE_EINVAL);
    double Z2[4] = {0, 0, 0, 1}, z2[2] = {1, 1};
    assert_int_equal(screen_spd_solve(Z2, z2, 2), ENGINE_EINVAL);
    double N2[4] = {1, NAN, NAN, 1}, n2[2] = {1, 1};
    assert_int_equal(screen_spd_solve(N2, n2, 2), ENGINE_EINVAL);
}

/* --------------------------------------------------------- golden section */

static int calls;
static double parabola(void *ctx, double u)
{
    calls++;
    double c = *(const double *)ctx;
    return -(u - c) * (u - c);
}

/* The bracket of a unimodal function shrinks by the golden ratio per step,
 * so after n steps the best point is within 0.618^n (b - a) of the
 * maximum; every step evaluates two points. */
static void test_golden(void **state)
{
    (void)state;
    double c = 0.3, u = -1, f = -INFINITY;
    calls = 0;
    assert_int_equal(screen_golden_max(parabola, &c, 0, 1, 10, &u, &f), 1);
    assert_int_equal(calls, 20);
    assert_true(fabs(u - c) <= pow(0.5 * (sqrt(5.0) - 1), 10));
    assert_true(fabs(f + (u - c) * (u - c)) < 1e-15);
    u = -1, f = -INFINITY;
    screen_golden_max(parabola, &c, 0, 1, 40, &u, &f);
    assert_true(fabs(u - c) < 1e-8);
    /* a maximum at the bracket's end is approached too */
    c = 1.0, u = -1, f = -INFINITY;
    screen_golden_max(parabola, &c, 0, 1, 30, &u, &f);
    assert_true(fabs(u - 1) < 1e-5);
    /* nothing better than the incoming best: untouched */
    c = 0.3, u = 0.77, f = 1.0;
    assert_int_equal(screen_golden_max(parabola, &c, 0, 1, 10, &u, &f), 0);
    assert_true(u == 0.77 && f == 1.0);
}

/* ----------------------------------------------------------- Gauss-Newton */

/* d(x) = x0 exp(-x1 t_i) + the nuisance offset, t_i = 3 i / rows; exact data
 * at x* = (2, 1.3): the minimum is x* with zero residual. */
enum { GN_ROWS = 60 };
typedef struct {
    double t[GN_ROWS], r[GN_ROWS], Q[GN_ROWS];
    int nq;
} gn_data;

static int decay(void *ctx, const double *x, double *d)
{
    gn_data *g = ctx;
    for (int i = 0; i < GN_ROWS; i++) d[i] = x[0] * exp(-x[1] * g->t[i]);
    return 0;
}

static double decay_error(void *ctx, const double *x)
{
    gn_data *g = ctx;
    double d[GN_ROWS], e = 0, c = 0;
    decay(ctx, x, d);
    for (int i = 0; i < GN_ROWS; i++) d[i] = g->r[i] - d[i];
    for (int i = 0; g->nq && i < GN_ROWS; i++) c += g->Q[i] * d[i];
    for (int i = 0; i < GN_ROWS; i++) e += (d[i] - c * g->Q[i]) * (d[i] - c * g->Q[i]);
    return e;
}

static void gn_setup(gn_data *g, double offset)
{
    for (int i = 0; i < GN_ROWS; i++) {
        g->t[i] = 3.0 * i / GN_ROWS;
        g->r[i] = 2.0 * exp(-1.3 * g->t[i]) + offset;
        g->Q[i] = 1.0 / sqrt((double)GN_ROWS);
    }
    g->nq = offset != 0;
}

static void test_gauss_newton(void **state)
{
    (void)state;
    static double D[3 * GN_ROWS], scratch[3 * GN_ROWS];
    const double lo[2] = {0.1, 0.1}, hi[2] = {5, 5}, xs[2] = {2, 1.3};
    gn_data g;
    gn_setup(&g, 0);
    screen_gn_problem p = {.n = 2,
                           .lo = lo,
                           .hi = hi,
                           .rel_step = 0.02,
                           .abs_step = 1e-9,
                           .r = g.r,
                           .rows = GN_ROWS,
                           .change = decay,
                           .error = decay_error,
                           .ctx = &g,
                           .D = D,
                           .scratch = scratch};
    /* one step at a time from (2.2, 1.15): the distance to x* squares
     * (quadratic convergence of Gauss-Newton on a zero-residual problem)
     * down to the level of the finite-difference Jacobian */
    double x[2] = {2.2, 1.15}, dist[8];
    dist[0] = hypot(x[0] - xs[0], x[1] - xs[1]);
    int k = 0;
    while (k < 7 && dist[k] > 1e-9) {
        if (screen_gauss_newton(&p, x, 1, NULL) != 1) break;
        k++;
        dist[k] = hypot(x[0] - xs[0], x[1] - xs[1]);
    }
    assert_true(k >= 3);
    assert_true(dist[k] < 1e-7);
    for (int i = 0; i < k; i++) assert_true(dist[i + 1] <= 5 * dist[i] * dist[i] + 1e-8);
    /* several steps in one call, with an offset in the data that the
     * nuisance (a constant column) absorbs, and the default steps of the
     * screening (2 % relative, 1 % of the range: linear convergence) */
    gn_setup(&g, 0.75);
    p.Q = g.Q;
    p.nq = 1;
    p.abs_step = 0.01;
    double y[2] = {1.8, 1.4}, e;
    int kept = screen_gauss_newton(&p, y, 10, &e);
    assert_true(kept >= 3);
    assert_true(fabs(y[0] - 2) < 1e-3 && fabs(y[1] - 1.3) < 1e-3);
    assert_true(e < 1e-6);
    /* bounds: the step is clamped to [lo, hi] */
    const double hi2[2] = {5, 1.2};
    p.hi = hi2;
    double z[2] = {1.8, 1.0};
    screen_gauss_newton(&p, z, 10, NULL);
    assert_true(z[1] <= 1.2);
    /* no parameters: nothing to do */
    p.n = 0;
    assert_int_equal(screen_gauss_newton(&p, z, 4, NULL), 0);
}

/* ------------------------------------------------------ the whole screen */

/* A synthetic model: one set, two records of N samples each; the loading
 * harmonics are T1c, T1s (cos and sin of rotor harmonic 1, solved by least
 * squares); the test effect "screen_pulse" adds a periodic Gaussian pulse
 * at `position` (fraction of the revolution). The measurement holds
 * harmonics and a pulse of amplitude a at the true position. */
static const effects_param pulse_params[] = {
    {"screen_pulse.position", "", "where the pulse sits in the revolution", 0.5, 0.2, 0.8, 0},
};
static const effects_effect pulse_effect = {
    "screen_pulse", "a test effect: a pulse", "a pulse", "", 0, -1, pulse_params, 1, NULL,
};
static int pulse_e;

enum { SN = 64, SOBS = 2, SROWS = SN * SOBS };
typedef struct {
    double meas[SROWS], model[SROWS], basis[2 * SROWS];
    int evals;
} synth;

static double pulse(double pos, int i)
{
    double t = (double)i / SN - pos;
    t -= round(t); /* periodic */
    return exp(-(t / 0.04) * (t / 0.04));
}

static double synth_eval(void *ctx, int s, const double *params, const unsigned char *effects, int solve,
                         double *solved, screen_view *v)
{
    synth *m = ctx;
    (void)s;
    m->evals++;
    int kp = effects_param_index("screen_pulse.position");
    double rest[SROWS];
    for (int o = 0; o < SOBS; o++)
        for (int i = 0; i < SN; i++) rest[o * SN + i] = effects[pulse_e] ? (o + 1) * pulse(params[kp], i) : 0;
    double c = params[EFFECTS_P_TNC(1)], d = params[EFFECTS_P_TNS(1)];
    if (solve) { /* cos and sin are orthogonal over whole periods, norms rows / 2 */
        c = d = 0;
        for (int i = 0; i < SROWS; i++) {
            c += (m->meas[i] - rest[i]) * m->basis[i] / (SROWS / 2.0);
            d += (m->meas[i] - rest[i]) * m->basis[SROWS + i] / (SROWS / 2.0);
        }
    }
    if (solved) {
        if (solved != params) memcpy(solved, params, sizeof(double) * (size_t)effects_param_count());
        solved[EFFECTS_P_TNC(1)] = c, solved[EFFECTS_P_TNS(1)] = d;
    }
    double e = 0;
    for (int i = 0; i < SROWS; i++) {
        m->model[i] = rest[i] + c * m->basis[i] + d * m->basis[SROWS + i];
        e += (m->meas[i] - m->model[i]) * (m->meas[i] - m->model[i]);
    }
    if (v) *v = (screen_view){.model = m->model, .meas = m->meas, .basis = m->basis, .nbasis = 2};
    return e;
}

typedef struct {
    screen_result R;
    const screen_candidate *k; /* the pulse's */
    double rr;                 /* ||r||^2 with the harmonics removed, computed here */
} synth_run;

static synth m;
static double params[512];
static unsigned char on[64];
static const int nobs[1] = {SOBS}, samples[1] = {SN};
static screen_set set;

static screen_problem synth_problem(double amp, double pos, double sigma, synth_run *out)
{
    memset(&m, 0, sizeof m);
    for (int o = 0; o < SOBS; o++)
        for (int i = 0; i < SN; i++) {
            int r = o * SN + i;
            m.basis[r] = cos(2 * M_PI * i / SN);
            m.basis[SROWS + r] = sin(2 * M_PI * i / SN);
            m.meas[r] = 0.7 * m.basis[r] - 0.2 * m.basis[SROWS + r] + amp * (o + 1) * pulse(pos, i);
        }
    /* the residual the screen must see: meas with its harmonic-1 part removed */
    double c = 0, d = 0;
    for (int i = 0; i < SROWS; i++) c += m.meas[i] * m.basis[i], d += m.meas[i] * m.basis[SROWS + i];
    out->rr = 0;
    for (int i = 0; i < SROWS; i++) {
        double r = m.meas[i] - (c * m.basis[i] + d * m.basis[SROWS + i]) / (SROWS / 2.0);
        out->rr += r * r;
    }
    int np = effects_param_count(), ne = effects_count();
    assert_true(np <= 512 && ne <= 64);
    effects_defaults(params, on);
    memset(on, 0, (size_t)ne); /* every effect is a candidate; only the pulse changes this model */
    set = (screen_set){.rows = SROWS, .ncond = 1, .nobs = nobs, .samples = samples, .params = params};
    return (screen_problem){.nsets = 1,
                            .sets = &set,
                            .blades = 2,
                            .effects = on,
                            .has_tail = 0,
                            .noise2 = SROWS * sigma * sigma,
                            .has_noise = sigma > 0,
                            .model = {.ctx = &m, .eval = synth_eval, .refit = NULL}};
}

static void run_synth(double amp, double pos, double sigma, synth_run *out)
{
    screen_problem P = synth_problem(amp, pos, sigma, out);
    char err[128] = "";
    assert_int_equal(screen_run(&P, NULL, &out->R, err, sizeof err), ENGINE_OK);
    out->k = NULL;
    for (int i = 0; i < out->R.ncand; i++)
        if (out->R.cand[i].effect == pulse_e) out->k = &out->R.cand[i];
    assert_non_null(out->k);
}

static void test_screen_score(void **state)
{
    (void)state;
    const double sigma = 0.01, sigma2 = sigma * sigma;
    /* the measurement is the model: nothing to explain, score 0 (to
     * rounding: the residual left by the harmonics' solve is ~1e-16) */
    synth_run z;
    run_synth(0, 0.41, sigma, &z);
    assert_true(z.R.residual_energy < 1e-26);
    assert_true(z.k->applicable);
    assert_true(z.k->explained <= z.R.residual_energy && z.k->score < 1e-18);
    assert_false(z.k->significant);
    screen_result_free(&z.R);
    /* a pulse of amplitude a at 0.41: the screen finds its position, it
     * explains the whole residual (share 1), the score is ||r||^2 / sigma^2,
     * the amplitude it fits is 1 (the switched-on change is the truth), and
     * it is the first, significant candidate; the confirmation (Gauss-Newton
     * with the harmonics solved) brings the error to 0 */
    synth_run a, b;
    run_synth(1.0, 0.41, sigma, &a);
    assert_true(fabs(a.R.residual_energy - a.rr) < 1e-9 * a.rr);
    assert_ptr_equal(a.k, &a.R.cand[0]);
    assert_true(fabs(a.k->best[0] - 0.41) < 2e-3);
    assert_true(fabs(a.k->share - 1) < 1e-6);
    assert_true(fabs(a.k->score - a.rr / sigma2) < 1e-6 * a.rr / sigma2);
    assert_true(fabs(a.k->amplitude[0] - 1) < 1e-2);
    assert_true(a.k->significant);
    assert_true(isfinite(a.k->confirmed) && a.k->confirmed < 1e-6 * a.rr);
    assert_true(fabs(a.k->confirmed_params[0] - 0.41) < 1e-4);
    double proj = 0;
    for (size_t i = 0; i < a.R.rows; i++) proj += a.k->proj[i] * a.k->proj[i];
    assert_true(fabs(proj - a.rr) < 1e-6 * a.rr);
    /* twice the missing effect: four times the score */
    run_synth(2.0, 0.41, sigma, &b);
    assert_true(fabs(b.k->score / a.k->score - 4) < 1e-5);
    /* the other candidates change nothing in this model: they explain 0 */
    for (int i = 1; i < a.R.ncand; i++) assert_true(a.R.cand[i].explained == 0);
    screen_result_free(&a.R);
    screen_result_free(&b.R);
}

/* Bad problems are refused with ENGINE_EINVAL and a message. */
static void test_screen_refuses(void **state)
{
    (void)state;
    screen_result R;
    char err[128] = "";
    screen_problem P = {0};
    assert_int_equal(screen_run(&P, NULL, &R, err, sizeof err), ENGINE_EINVAL);
    assert_true(err[0]);
    const int nobs2[1] = {2}, samples2[1] = {16};
    const screen_set bad = {.rows = 31, .ncond = 1, .nobs = nobs2, .samples = samples2, .params = params};
    P = (screen_problem){
        .nsets = 1, .sets = &bad, .blades = 2, .effects = on, .model = {.ctx = &m, .eval = synth_eval}};
    assert_int_equal(screen_run(&P, NULL, &R, err, sizeof err), ENGINE_EINVAL); /* rows != 2 x 16 */
    screen_result_free(&R);
}

/* Every allocation of a screening, failed in turn: ENGINE_ENOMEM each time
 * (never a crash, never a result with missing parts), and the run after
 * succeeds as before. */
static void test_screen_out_of_memory(void **state)
{
    (void)state;
#ifdef FAILING_ALLOC
    synth_run s;
    screen_problem P = synth_problem(1.0, 0.41, 0.01, &s);
    screen_result R;
    char err[128];
    fail_at = 1L << 40, nalloc = 0; /* count */
    assert_int_equal(screen_run(&P, NULL, &R, err, sizeof err), ENGINE_OK);
    long total = nalloc;
    fail_at = -1;
    double explained = R.cand[0].explained;
    screen_result_free(&R);
    if (total == 0) skip(); /* the allocator is not ours (valgrind replaces it) */
    assert_true(total > 10);
    /* the bytes in use after all the failed runs are those before: nothing
     * leaked on the way out (counted over the loop, as FFTW's planner may
     * move a cached block from one run to the next) */
    long long live0 = live;
    for (long i = 0; i < total; i++) {
        fail_at = i, nalloc = 0;
        int rc = screen_run(&P, NULL, &R, err, sizeof err);
        fail_at = -1;
        if (rc != ENGINE_ENOMEM) fail_msg("allocation %ld of %ld failed: status %d (%s)", i, total, rc, err);
        assert_null(R.cand);
        assert_null(R.resid);
        screen_result_free(&R);
    }
    if (live != live0) fail_msg("%lld bytes leaked by the failed runs", live - live0);
    assert_int_equal(screen_run(&P, NULL, &R, err, sizeof err), ENGINE_OK);
    assert_true(R.cand[0].explained == explained);
    screen_result_free(&R);
#else
    skip();
#endif
}

int main(void)
{
    gsl_set_error_handler_off(); /* as the server's main: GSL reports, never aborts */
    pulse_e = effects_register(&pulse_effect);
    if (pulse_e < 0) return 1;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_halton),
        cmocka_unit_test(test_spd_solve),
        cmocka_unit_test(test_golden),
        cmocka_unit_test(test_gauss_newton),
        cmocka_unit_test(test_screen_score),
        cmocka_unit_test(test_screen_refuses),
        cmocka_unit_test(test_screen_out_of_memory),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
