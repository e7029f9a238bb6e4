/* test_pso.c — particle swarm optimiser (seed §3.2.2, eq. 3.3). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/ident/pso.h"

typedef double (*objective)(const double *x, int d);

static double rosenbrock(const double *x, int d)
{
    double s = 0;
    for (int k = 0; k + 1 < d; k++) s += 100 * pow(x[k + 1] - x[k] * x[k], 2) + pow(1 - x[k], 2);
    return s;
}

/* Sphere shifted off the Sobol lattice: minimum 0 at x_k = 0.3719 + 0.1 k. */
static double sphere(const double *x, int d)
{
    double s = 0;
    for (int k = 0; k < d; k++) s += pow(x[k] - (0.3719 + 0.1 * k), 2);
    return s;
}

static double rastrigin(const double *x, int d)
{
    double s = 10.0 * d;
    for (int k = 0; k < d; k++) s += x[k] * x[k] - 10 * cos(2 * M_PI * x[k]);
    return s;
}

/* Linear slope: the minimum sits in the corner lo of the box. */
static double slope(const double *x, int d)
{
    double s = 0;
    for (int k = 0; k < d; k++) s += (k + 1) * x[k];
    return s;
}

static void eval(const pso_workspace *ws, objective f, double *e)
{
    const double *x = pso_positions(ws);
    int d = pso_dim(ws), np = pso_particles(ws);
    for (int i = 0; i < np; i++) e[i] = f(x + (size_t)i * d, d);
}

/* Run until converged or gens generations; returns the generation count. */
static int run(pso_workspace *ws, objective f, int gens)
{
    double *e = malloc((size_t)pso_particles(ws) * sizeof *e);
    assert_non_null(e);
    int g = 0;
    while (g < gens && pso_converged(ws) == PSO_RUNNING) {
        eval(ws, f, e);
        g = pso_tell(ws, e);
        assert_true(g > 0);
    }
    free(e);
    return g;
}

static pso_workspace *make(int dim, int np, double lo, double hi, unsigned long seed, const pso_options *o)
{
    double l[64], h[64];
    char err[128] = "";
    for (int k = 0; k < dim; k++) {
        l[k] = lo;
        h[k] = hi;
    }
    pso_workspace *ws = pso_alloc(dim, np, l, h, seed, o, err, sizeof err);
    if (!ws) fail_msg("pso_alloc: %s", err);
    return ws;
}

static void expect_min(pso_workspace *ws, objective f, int gens, double ftol, const double *xstar, double xtol)
{
    int g = run(ws, f, gens);
    double e;
    const double *b = pso_best(ws, &e);
    if (!(e <= ftol)) fail_msg("best error %.3g after %d generations, want <= %g", e, g, ftol);
    for (int k = 0; k < pso_dim(ws); k++)
        if (!(fabs(b[k] - xstar[k]) <= xtol)) fail_msg("x[%d] = %.9g, want %.9g +- %g", k, b[k], xstar[k], xtol);
    assert_true(fabs(f(b, pso_dim(ws)) - e) <= 1e-15 * (1 + e)); /* best point has the best error */
}

static void test_defaults(void **state)
{
    (void)state;
    pso_options o;
    pso_options_default(&o);
    assert_true(o.inertia == 0.6 && o.c1 == 1.7 && o.c2 == 1.7); /* Trelea set 2 */
    assert_int_equal(pso_default_particles(2), 200);
    assert_int_equal(pso_default_particles(20), 200);
    assert_int_equal(pso_default_particles(33), 330);
    pso_workspace *ws = make(3, 0, -1, 1, 7, NULL);
    assert_int_equal(pso_particles(ws), 200);
    double e;
    pso_best(ws, &e);
    assert_true(isinf(e) && e > 0);
    assert_int_equal(pso_generation(ws), 0);
    pso_free(ws);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    char err[128];
    double lo[2] = {0, 1}, hi[2] = {1, 1}, hi2[2] = {1, NAN}, hi3[2] = {1, 2};
    err[0] = 0;
    assert_null(pso_alloc(2, 10, lo, hi, 1, NULL, err, sizeof err));
    assert_non_null(strstr(err, "dimension 1"));
    assert_null(pso_alloc(2, 10, lo, hi2, 1, NULL, err, sizeof err));
    assert_null(pso_alloc(0, 10, lo, hi3, 1, NULL, err, sizeof err));
    assert_null(pso_alloc(PSO_MAX_DIM + 1, 10, lo, hi3, 1, NULL, err, sizeof err));
    assert_null(pso_alloc(2, 10, NULL, hi3, 1, NULL, err, sizeof err));
    pso_options o;
    pso_options_default(&o);
    o.inertia = 1.2;
    assert_null(pso_alloc(2, 10, lo, hi3, 1, &o, err, sizeof err));
    assert_non_null(strstr(err, "inertia"));
    pso_options_default(&o);
    o.vmax_frac = 0;
    assert_null(pso_alloc(2, 10, lo, hi3, 1, &o, err, sizeof err));
    assert_int_equal(pso_tell(NULL, lo), -1);
    pso_workspace *ws = pso_alloc(2, 10, lo, hi3, 1, NULL, err, sizeof err);
    assert_non_null(ws);
    assert_int_equal(pso_tell(ws, NULL), -1);
    assert_null(pso_personal_best(ws, 10, NULL));
    /* NaN errors count as +inf: no best yet; then a finite error is taken */
    double e[10], be;
    for (int i = 0; i < 10; i++) e[i] = NAN;
    assert_int_equal(pso_tell(ws, e), 1);
    pso_best(ws, &be);
    assert_true(isinf(be));
    assert_int_equal(pso_stall(ws), 1);
    const double *x = pso_positions(ws);
    double x3[2] = {x[6], x[7]};
    e[3] = 2.385;
    assert_int_equal(pso_tell(ws, e), 2);
    const double *b = pso_best(ws, &be);
    assert_true(be == 2.385 && b[0] == x3[0] && b[1] == x3[1]);
    assert_int_equal(pso_stall(ws), 0);
    pso_free(ws);
    pso_free(NULL);
}

/* Rosenbrock dim 2 on [-2.3, 2.7]^2: f < 1e-12, x = (1, 1) +- 1e-5 within 400 generations. */
static void test_rosenbrock2(void **state)
{
    (void)state;
    const double xs[2] = {1, 1};
    pso_options o;
    pso_options_default(&o);
    o.stall_generations = 0;
    pso_workspace *ws = make(2, 0, -2.3, 2.7, 2385, &o);
    expect_min(ws, rosenbrock, 400, 1e-12, xs, 1e-5);
    pso_free(ws);
}

/* Rosenbrock dim 4 on [-2.3, 2.7]^4: f < 2e-5, x = 1 +- 2e-2 within 1500
 * generations (gbest PSO creeps along the curved valley: ~1e-6 typical). */
static void test_rosenbrock4(void **state)
{
    (void)state;
    const double xs[4] = {1, 1, 1, 1};
    pso_options o;
    pso_options_default(&o);
    o.stall_generations = 0;
    pso_workspace *ws = make(4, 0, -2.3, 2.7, 41, &o);
    expect_min(ws, rosenbrock, 1500, 2e-5, xs, 2e-2);
    pso_free(ws);
}

/* Sphere dim 10 on [-5.12, 5.12]^10: f < 1e-11, x +- 1e-5 within 600 generations. */
static void test_sphere10(void **state)
{
    (void)state;
    double xs[10];
    for (int k = 0; k < 10; k++) xs[k] = 0.3719 + 0.1 * k;
    pso_options o;
    pso_options_default(&o);
    o.stall_generations = 0;
    pso_workspace *ws = make(10, 0, -5.12, 5.12, 10, &o);
    expect_min(ws, sphere, 600, 1e-11, xs, 1e-5);
    pso_free(ws);
}

/* Rastrigin dim 4 on [-5.12, 5.12]^4 (many local minima, nearest ones at
 * f ~ 1): the global minimum 0 at the origin, f < 1e-9, within 800
 * generations, for each of three seeds. */
static void test_rastrigin4(void **state)
{
    (void)state;
    const double xs[4] = {0, 0, 0, 0};
    pso_options o;
    pso_options_default(&o);
    o.stall_generations = 0;
    for (unsigned long seed = 1; seed <= 3; seed++) {
        pso_workspace *ws = make(4, 0, -5.12, 5.12, seed, &o);
        expect_min(ws, rastrigin, 800, 1e-9, xs, 1e-5);
        pso_free(ws);
    }
}

/* Convergence test: stall, generation cap, target. */
static void test_converged(void **state)
{
    (void)state;
    pso_options o;
    pso_options_default(&o);
    o.stall_generations = 20;
    o.ftol = 1e-3;
    pso_workspace *ws = make(2, 50, -1, 1, 3, &o);
    int g = run(ws, sphere, 100000);
    assert_int_equal(pso_converged(ws), PSO_STALLED);
    assert_true(g < 1000);
    assert_int_equal(pso_stall(ws), 20);
    assert_int_equal(pso_evaluations(ws), 50L * g);
    pso_free(ws);
    pso_options_default(&o);
    o.max_generations = 7;
    ws = make(2, 50, -1, 1, 3, &o);
    assert_int_equal(run(ws, sphere, 100000), 7);
    assert_int_equal(pso_converged(ws), PSO_MAX_GENERATIONS);
    pso_free(ws);
    pso_options_default(&o);
    o.target_error = 1e-4;
    ws = make(2, 50, -1, 1, 3, &o);
    run(ws, sphere, 100000);
    double e;
    pso_best(ws, &e);
    assert_int_equal(pso_converged(ws), PSO_TARGET_REACHED);
    assert_true(e <= 1e-4);
    pso_free(ws);
}

static int same_state(const pso_workspace *a, const pso_workspace *b)
{
    size_t n = (size_t)pso_particles(a) * pso_dim(a) * sizeof(double);
    double ea, eb;
    const double *ba = pso_best(a, &ea), *bb = pso_best(b, &eb);
    return memcmp(pso_positions(a), pso_positions(b), n) == 0 && ea == eb &&
           memcmp(ba, bb, (size_t)pso_dim(a) * sizeof(double)) == 0;
}

/* Same seed: identical trajectories generation by generation; another seed differs. */
static void test_determinism(void **state)
{
    (void)state;
    pso_workspace *a = make(3, 40, -2.3, 2.7, 99, NULL), *b = make(3, 40, -2.3, 2.7, 99, NULL);
    pso_workspace *c = make(3, 40, -2.3, 2.7, 100, NULL);
    assert_false(memcmp(pso_positions(a), pso_positions(c), 40 * 3 * sizeof(double)) == 0);
    double e[40];
    for (int g = 0; g < 60; g++) {
        assert_true(same_state(a, b));
        eval(a, rastrigin, e);
        pso_tell(a, e);
        eval(b, rastrigin, e);
        pso_tell(b, e);
        eval(c, rastrigin, e);
        pso_tell(c, e);
    }
    assert_false(memcmp(pso_positions(a), pso_positions(c), 40 * 3 * sizeof(double)) == 0);
    pso_free(a);
    pso_free(b);
    pso_free(c);
}

/* Save at generation 37, keep going; a loaded copy follows bit for bit. */
static void test_checkpoint(void **state)
{
    (void)state;
    pso_workspace *a = make(4, 30, -5.12, 5.12, 5, NULL);
    double e[30];
    for (int g = 0; g < 37; g++) {
        eval(a, rastrigin, e);
        pso_tell(a, e);
    }
    size_t n = pso_state_size(a);
    unsigned char *buf = malloc(n);
    assert_non_null(buf);
    assert_int_equal(pso_save(a, buf, n - 1), -1);
    assert_int_equal(pso_save(a, buf, n), 0);
    char err[128];
    pso_workspace *b = pso_load(buf, n, err, sizeof err);
    if (!b) fail_msg("pso_load: %s", err);
    assert_int_equal(pso_generation(b), 37);
    assert_int_equal(pso_evaluations(b), pso_evaluations(a));
    assert_int_equal(pso_resets(b), pso_resets(a));
    for (int g = 0; g < 80; g++) {
        assert_true(same_state(a, b));
        assert_int_equal(pso_stall(a), pso_stall(b));
        assert_int_equal(pso_converged(a), pso_converged(b));
        eval(a, rastrigin, e);
        assert_int_equal(pso_tell(a, e), pso_tell(b, e));
    }
    assert_int_equal(pso_resets(b), pso_resets(a));
    /* corrupted, truncated, foreign */
    assert_null(pso_load(buf, n - 8, err, sizeof err));
    buf[n / 2] ^= 1;
    assert_null(pso_load(buf, n, err, sizeof err));
    assert_non_null(strstr(err, "checksum"));
    memcpy(buf, "NOTAPSO!", 8);
    assert_null(pso_load(buf, n, err, sizeof err));
    assert_null(pso_load(NULL, n, err, sizeof err));
    free(buf);
    pso_free(a);
    pso_free(b);
}

/* Every position of every generation lies in the (asymmetric) box, while the
 * swarm is driven against the walls by a slope whose minimum is the corner. */
static void test_bounds(void **state)
{
    (void)state;
    const double lo[3] = {-0.5, 2.385, -7.0}, hi[3] = {0.25, 2.4, 3.0};
    char err[128];
    pso_options o;
    pso_options_default(&o);
    o.vmax_frac = 2.0; /* let velocities overshoot the box */
    o.stall_generations = 0;
    pso_workspace *ws = pso_alloc(3, 25, lo, hi, 8, &o, err, sizeof err);
    assert_non_null(ws);
    double e[25];
    for (int g = 0; g < 300; g++) {
        const double *x = pso_positions(ws);
        for (int i = 0; i < 25; i++)
            for (int k = 0; k < 3; k++)
                if (!(x[i * 3 + k] >= lo[k] && x[i * 3 + k] <= hi[k]))
                    fail_msg("generation %d particle %d x[%d] = %.17g outside [%g, %g]", g, i, k, x[i * 3 + k], lo[k],
                             hi[k]);
        eval(ws, slope, e);
        pso_tell(ws, e);
    }
    double be;
    const double *b = pso_best(ws, &be);
    for (int k = 0; k < 3; k++) assert_true(fabs(b[k] - lo[k]) <= 1e-3 * (hi[k] - lo[k]));
    pso_free(ws);
}

/* §3.2.2 reset: one particle whose error never improves is pulled back onto
 * its personal best (= global best) by Trelea's damped dynamics; its speed
 * decays below the threshold, so it must restart elsewhere, keeping its
 * personal best. With the threshold 0 it never restarts. */
static void test_reset(void **state)
{
    (void)state;
    pso_options o;
    pso_options_default(&o);
    o.reset_speed = 1e-3;
    pso_workspace *ws = make(2, 1, -1, 1, 11, &o);
    double p0[2], e = 1.0, pe;
    memcpy(p0, pso_positions(ws), sizeof p0);
    int fired = -1;
    for (int g = 0; g < 2000 && fired < 0; g++) {
        long before = pso_resets(ws);
        pso_tell(ws, &e);
        if (pso_resets(ws) > before) fired = g;
    }
    assert_true(fired > 0);
    const double *pb = pso_personal_best(ws, 0, &pe);
    assert_true(pb[0] == p0[0] && pb[1] == p0[1] && pe == 1.0);
    /* the particle jumped: not sitting on its personal best any more */
    const double *x = pso_positions(ws);
    assert_true(hypot(x[0] - p0[0], x[1] - p0[1]) > 1e-3);
    /* and it keeps firing */
    for (int g = 0; g < 2000; g++) pso_tell(ws, &e);
    assert_true(pso_resets(ws) >= 2);
    pso_free(ws);

    o.reset_speed = 0;
    ws = make(2, 1, -1, 1, 11, &o);
    for (int g = 0; g < 2000; g++) pso_tell(ws, &e);
    assert_int_equal(pso_resets(ws), 0);
    pso_free(ws);
}

/* The first 2^8 initial points of dim 2 on [0,1]^2 put exactly one point in
 * every elementary dyadic cell of area 2^-8 (all shapes 2^-a x 2^-(8-a)),
 * for two seeds (the digital shift keeps the net). */
static void test_sobol_spread(void **state)
{
    (void)state;
    for (unsigned long seed = 0; seed < 2; seed++) {
        pso_workspace *ws = make(2, 256, 0, 1, seed, NULL);
        const double *x = pso_positions(ws);
        for (int a = 0; a <= 8; a++) {
            int count[256] = {0};
            for (int i = 0; i < 256; i++) {
                int cx = (int)floor(x[2 * i] * (1 << a)), cy = (int)floor(x[2 * i + 1] * (1 << (8 - a)));
                assert_true(cx >= 0 && cx < (1 << a) && cy >= 0 && cy < (1 << (8 - a)));
                count[cx * (1 << (8 - a)) + cy]++;
            }
            for (int c = 0; c < 256; c++)
                if (count[c] != 1)
                    fail_msg("seed %lu, cells 2^-%d x 2^-%d: cell %d holds %d points", seed, a, 8 - a, c, count[c]);
        }
        pso_free(ws);
    }
    /* seeds shift the net */
    pso_workspace *a = make(2, 16, 0, 1, 0, NULL), *b = make(2, 16, 0, 1, 1, NULL);
    assert_false(memcmp(pso_positions(a), pso_positions(b), 32 * sizeof(double)) == 0);
    pso_free(a);
    pso_free(b);
}

/* dim > 40: Halton start; points inside, distinct, and the swarm still descends. */
static void test_high_dim(void **state)
{
    (void)state;
    pso_workspace *ws = make(50, 0, -5.12, 5.12, 4, NULL);
    assert_int_equal(pso_particles(ws), 500);
    const double *x = pso_positions(ws);
    for (int i = 0; i < 500 * 50; i++) assert_true(x[i] >= -5.12 && x[i] <= 5.12);
    for (int i = 1; i < 500; i++) assert_false(memcmp(x, x + i * 50, 50 * sizeof(double)) == 0);
    double *e = malloc(500 * sizeof *e);
    assert_non_null(e);
    eval(ws, sphere, e);
    double e0 = e[0];
    for (int i = 1; i < 500; i++) e0 = fmin(e0, e[i]);
    run(ws, sphere, 200);
    double eb;
    pso_best(ws, &eb);
    assert_true(eb < 0.01 * e0);
    free(e);
    pso_free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),    cmocka_unit_test(test_bad_arguments), cmocka_unit_test(test_rosenbrock2),
        cmocka_unit_test(test_rosenbrock4), cmocka_unit_test(test_sphere10),      cmocka_unit_test(test_rastrigin4),
        cmocka_unit_test(test_converged),   cmocka_unit_test(test_determinism),   cmocka_unit_test(test_checkpoint),
        cmocka_unit_test(test_bounds),      cmocka_unit_test(test_reset),         cmocka_unit_test(test_sobol_spread),
        cmocka_unit_test(test_high_dim),
    };
    return cmocka_run_group_tests_name("pso", tests, NULL, NULL);
}
