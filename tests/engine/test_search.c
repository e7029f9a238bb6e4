/* test_search.c — multistart refinement and the Pareto front
 * (engine/ident/search.h) on functions whose minima are known. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/engine.h"
#include "engine/ident/search.h"

/* Four basins on [0, 1]^2: f = min_i S |x - c_i|^2 + v_i has its local
 * minima exactly at c_i with values v_i; the global one is c_2 (v = 0). The
 * walls are steep (S = 50), so a simplex started in one basin stays in it. */
static const double C[4][2] = {{0.2, 0.2}, {0.8, 0.3}, {0.5, 0.8}, {0.15, 0.85}};
static const double V[4] = {0.5, 0.1, 0.0, 0.3};

static double basins(const double *x, void *ud)
{
    int *calls = ud;
    __atomic_add_fetch(calls, 1, __ATOMIC_RELAXED);
    double f = INFINITY;
    for (int i = 0; i < 4; i++) {
        double dx = x[0] - C[i][0], dy = x[1] - C[i][1];
        f = fmin(f, 50.0 * (dx * dx + dy * dy) + V[i]);
    }
    return f;
}

static const double lo[2] = {0, 0}, hi[2] = {1, 1};

/* The incumbent sits in the worst basin; the candidates (a swarm's personal
 * bests) lie in every basin, several near the incumbent. The starts are the
 * incumbent, then the best candidates more than 5 % of the range away from
 * every start already taken; the runs find every basin's minimum and the
 * best is the global one. */
static void multistart_finds_global(void **state)
{
    (void)state;
    char err[128];
    search_multistart *ms = search_multistart_alloc(2, lo, hi, 16, 6, 0.05, err, sizeof err);
    assert_non_null(ms);
    double x0[2] = {0.21, 0.19};
    const double cand[][3] = {
        {0.22, 0.20, 0.5005}, /* within 5 % of x0: not a new start */
        {0.50, 0.78, 0.0004}, /* basin 2, the best candidate: start 1 */
        {0.52, 0.80, 0.0004}, /* same basin, equal error, offered later: not distinct from start 1 */
        {0.79, 0.31, 0.1002}, /* basin 1: start 2 */
        {0.16, 0.84, 0.3002}, /* basin 3: start 3 */
        {0.70, 0.60, 0.2000}, /* between basins: distinct, start 3 by error (0.2 < 0.3002) */
    };
    int n = (int)(sizeof cand / sizeof cand[0]);
    for (int i = 0; i < n; i++) assert_int_equal(search_multistart_offer(ms, cand[i], cand[i][2]), ENGINE_OK);
    int ns = search_multistart_set(ms, x0);
    assert_int_equal(ns, 5);
    assert_int_equal(search_multistart_starts(ms), 5);
    const double want[5][2] = {{0.21, 0.19}, {0.50, 0.78}, {0.79, 0.31}, {0.70, 0.60}, {0.16, 0.84}};
    for (int i = 0; i < ns; i++) {
        const double *s = search_multistart_start(ms, i);
        assert_true(s[0] == want[i][0] && s[1] == want[i][1]);
        assert_true(search_multistart_value(ms, i) == 1e300);
    }
    int calls = 0;
    for (int i = 0; i < ns; i++) assert_int_equal(search_multistart_run(ms, i, basins, &calls, 4000, 1e-9), ENGINE_OK);
    assert_true(calls > ns);
    /* each start converges to its basin's minimum */
    const int basin_of[5] = {0, 2, 1, -1, 3};
    for (int i = 0; i < ns; i++) {
        if (basin_of[i] < 0) continue;
        const double *s = search_multistart_start(ms, i);
        int b = basin_of[i];
        if (!(fabs(s[0] - C[b][0]) < 1e-4 && fabs(s[1] - C[b][1]) < 1e-4))
            fail_msg("start %d ended at (%g, %g), want (%g, %g)", i, s[0], s[1], C[b][0], C[b][1]);
        assert_true(fabs(search_multistart_value(ms, i) - V[b]) < 1e-8);
    }
    double x[2] = {x0[0], x0[1]}, fx = basins(x0, &calls);
    assert_int_equal(search_multistart_best(ms, x, &fx), 1);
    assert_true(fabs(x[0] - C[2][0]) < 1e-4 && fabs(x[1] - C[2][1]) < 1e-4);
    assert_true(fx < 1e-8);
    /* an incumbent at least as good is kept */
    double y[2] = {0.5, 0.8}, fy = -1.0;
    assert_int_equal(search_multistart_best(ms, y, &fy), 0);
    assert_true(y[0] == 0.5 && fy == -1.0);
    /* max_starts caps the starts; reset forgets the candidates */
    search_multistart_free(ms);
    ms = search_multistart_alloc(2, lo, hi, 2, 2, 0.05, err, sizeof err);
    assert_non_null(ms);
    assert_int_equal(search_multistart_offer(ms, cand[1], cand[1][2]), ENGINE_OK);
    assert_int_equal(search_multistart_offer(ms, cand[3], cand[3][2]), ENGINE_OK);
    assert_int_equal(search_multistart_offer(ms, cand[4], cand[4][2]), ENGINE_ELIMIT);
    assert_int_equal(search_multistart_set(ms, x0), 2);
    search_multistart_reset(ms);
    assert_int_equal(search_multistart_set(ms, x0), 1);
    assert_int_equal(search_multistart_run(ms, 1, basins, &calls, 10, 1e-6), ENGINE_EINVAL);
    search_multistart_free(ms);
    double bad[2] = {1, 0};
    assert_null(search_multistart_alloc(2, lo, bad, 4, 2, 0.05, err, sizeof err));
    assert_null(search_multistart_alloc(0, lo, hi, 4, 2, 0.05, err, sizeof err));
}

/* ---- Pareto ---- */

typedef struct {
    double t;
    const double *a, *b;
} two_quadratics;

static double sq(const double *x, const double *c)
{
    return (x[0] - c[0]) * (x[0] - c[0]) + (x[1] - c[1]) * (x[1] - c[1]);
}

static double weighted(const double *x, void *ud)
{
    const two_quadratics *q = ud;
    return q->t * sq(x, q->a) + (1 - q->t) * sq(x, q->b);
}

/* f_a = |x - a|^2, f_b = |x - b|^2: the minimiser of t f_a + (1 - t) f_b is
 * t a + (1 - t) b, with f_a = (1 - t)^2 |a - b|^2 and f_b = t^2 |a - b|^2:
 * the front is the segment from b (t = 0) to a (t = 1), f_a falling and f_b
 * rising with t, no point dominated. */
static void pareto_segment(void **state)
{
    (void)state;
    const double a[2] = {0.8, 0.2}, b[2] = {0.3, 0.7}, d2 = 0.5 * 0.5 + 0.5 * 0.5;
    char err[128];
    search_pareto *sp = search_pareto_alloc(11, 2, lo, hi, err, sizeof err);
    assert_non_null(sp);
    int n = search_pareto_points(sp);
    assert_int_equal(n, 11);
    double prev_a = INFINITY, prev_b = -INFINITY;
    for (int k = 0; k < n; k++) {
        double t = search_pareto_t(sp, k);
        assert_true(fabs(t - k / 10.0) < 1e-15);
        two_quadratics q = {t, a, b};
        double x[2] = {0.5, 0.5}; /* warm start */
        assert_true(search_pareto_minimise(sp, k, x, weighted, &q, 4000, 1e-10) >= 0);
        for (int i = 0; i < 2; i++)
            if (!(fabs(x[i] - (t * a[i] + (1 - t) * b[i])) < 1e-5)) fail_msg("t %g: x[%d] = %.8g", t, i, x[i]);
        double ea = sq(x, a), eb = sq(x, b);
        assert_true(fabs(ea - (1 - t) * (1 - t) * d2) < 1e-6);
        assert_true(fabs(eb - t * t * d2) < 1e-6);
        assert_true(ea < prev_a && eb > prev_b); /* monotone trade-off */
        prev_a = ea;
        prev_b = eb;
        assert_int_equal(search_pareto_tell(sp, k, ea, eb), ENGINE_OK);
    }
    unsigned char keep[11];
    assert_int_equal(search_pareto_front(sp, keep), 11);
    for (int k = 0; k < 11; k++) assert_int_equal(keep[k], 1);
    search_pareto_free(sp);
}

/* Dominance by hand: (1, 3), (2, 2), (2.5, 2.5) dominated by (2, 2), a tie
 * (2, 2) dominates nobody and is not dominated, (0.5, 4) kept; an untold
 * point is not on the front. */
static void pareto_dominance(void **state)
{
    (void)state;
    char err[128];
    search_pareto *sp = search_pareto_alloc(6, 0, NULL, NULL, err, sizeof err);
    assert_non_null(sp);
    const double e[5][2] = {{1, 3}, {2, 2}, {2.5, 2.5}, {2, 2}, {0.5, 4}};
    for (int k = 0; k < 5; k++) search_pareto_tell(sp, k, e[k][0], e[k][1]);
    unsigned char keep[6];
    assert_int_equal(search_pareto_front(sp, keep), 4);
    const unsigned char want[6] = {1, 1, 0, 1, 1, 0};
    assert_memory_equal(keep, want, 6);
    double x[1] = {0.25};
    assert_int_equal(search_pareto_minimise(sp, 0, x, weighted, NULL, 10, 1e-6), 0); /* nothing to search */
    assert_true(x[0] == 0.25);
    assert_int_equal(search_pareto_tell(sp, 6, 0, 0), ENGINE_EINVAL);
    search_pareto_free(sp);
    assert_null(search_pareto_alloc(1, 0, NULL, NULL, err, sizeof err));
}

/* Group weights and errors by hand. */
static void pareto_groups(void **state)
{
    (void)state;
    const unsigned char g[5] = {1, 2, 0, 1, 2};
    const double w0[5] = {1, 2, 3, 4, 5}, norms[5] = {0.5, 1.0, 10.0, 0.25, 2.0};
    double w[5];
    search_pareto_weights(0.3, g, w0, 5, w);
    const double ww[5] = {0.3, 0.7, 3, 0.3, 0.7};
    for (int i = 0; i < 5; i++) assert_true(fabs(w[i] - ww[i]) < 1e-15);
    double ea, eb;
    search_pareto_group_errors(norms, w0, g, 5, &ea, &eb);
    assert_true(ea == 0.5 * 1 + 0.25 * 4); /* 1.5 */
    assert_true(eb == 1.0 * 2 + 2.0 * 5);  /* 12 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(multistart_finds_global),
        cmocka_unit_test(pareto_segment),
        cmocka_unit_test(pareto_dominance),
        cmocka_unit_test(pareto_groups),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
