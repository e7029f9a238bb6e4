/*
 * test_thickness.c — thickness noise: convergence, scaling, symmetry.
 *
 * Discretisation (engine defaults: 10 Gauss-Legendre strips, 3 thickness-
 * weighted Gauss nodes per strip, 256 source steps / observer samples then
 * Fourier resampling) against a refined reference (24 strips, 8 nodes, 1024
 * steps): error below 1e-4 of peak-to-peak on the OLS rotor at M_AT 0.72.
 * Observed convergence (this test prints it): exponential in the number of
 * chordwise nodes (error ratio > 20 per added node) and of strips; the
 * resampling is 4th order (test_fwh.c).
 * Physics: thickness noise is linear in t/c (monopole strength ~ section
 * area), grows steeply with tip Mach number (hover in plane: exponent above
 * 3 between M_H 0.5 and 0.6, steeper toward 0.7), and in hover the signal is the same at every azimuth up to
 * a time shift (axisymmetry). Chordwise and compact models approach each
 * other at low Mach number (compact limit) and differ at high Mach.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"

#define N 1024

typedef struct {
    int ns, nc, nth, model;
    double tc, mh, mu, az, el, robs;
} th_case;

static double run(const th_case *c, double *out)
{
    engine_rotor r = {0};
    r.blades = 2;
    r.radius_m = 0.957;
    r.chord_m = 0.1039;
    r.thickness_ratio = c->tc;
    r.twist_deg = -10;
    r.root_cutout = 0.2;
    double az = c->az * M_PI / 180, el = c->el * M_PI / 180;
    engine_observer o = {c->robs * cos(el) * cos(az), c->robs * cos(el) * sin(az), -c->robs * sin(el)};
    engine_options opt = {0};
    opt.samples = N;
    opt.spanwise = c->ns;
    opt.chordwise = c->nc;
    opt.thickness_steps = c->nth;
    opt.thickness_model = c->model;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, &o, 1, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[256];
    unsigned char fx[64];
    effects_defaults(p, fx);
    memset(fx, 0, sizeof fx);
    fx[EFFECTS_THICKNESS] = 1;
    engine_condition cond = {c->mu, c->mh, 0.0054, 0.0135, 1.225, 340.3, 0, 0};
    engine_result res;
    if (engine_evaluate(ws, &cond, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    memcpy(out, res.component_pa[ENGINE_COMP_THICKNESS], sizeof(double) * N);
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < N; k++) lo = fmin(lo, out[k]), hi = fmax(hi, out[k]);
    engine_workspace_free(ws);
    return hi - lo;
}

static double maxdiff(const double *a, const double *b)
{
    double e = 0;
    for (int k = 0; k < N; k++) e = fmax(e, fabs(a[k] - b[k]));
    return e;
}

static void convergence(void **state)
{
    (void)state;
    static double ref[N], a[N];
    th_case c = {24, 8, 1024, ENGINE_THICKNESS_CHORDWISE, 0.0971, 0.62, 0.164, 120, 0, 3.25};
    double pp = run(&c, ref);
    double prev = 0;
    printf("   chordwise nodes:");
    for (int nc = 1; nc <= 4; nc++) {
        th_case d = c;
        d.nc = nc;
        run(&d, a);
        double e = maxdiff(a, ref) / pp;
        printf(" %d: %.2e", nc, e);
        if (nc > 1) assert_true(e < prev / 20.0); /* exponential */
        prev = e;
    }
    printf("\n   strips:");
    for (int ns = 4; ns <= 8; ns += 2) {
        th_case d = c;
        d.ns = ns;
        run(&d, a);
        double e = maxdiff(a, ref) / pp;
        printf(" %d: %.2e", ns, e);
        if (ns > 4) assert_true(e < prev / 20.0);
        prev = e;
    }
    th_case d = {0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.0971, 0.62, 0.164, 120, 0, 3.25};
    run(&d, a);
    double e = maxdiff(a, ref) / pp;
    printf("\n   engine defaults: %.2e of peak-to-peak %.3f Pa\n", e, pp);
    assert_true(e < 1e-4);
}

static void linear_in_thickness_ratio(void **state)
{
    (void)state;
    static double a[N], b[N];
    th_case c = {0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.06, 0.62, 0.164, 150, 20, 4.1};
    run(&c, a);
    c.tc = 0.15;
    run(&c, b);
    for (int k = 0; k < N; k++) a[k] *= 0.15 / 0.06;
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < N; k++) lo = fmin(lo, b[k]), hi = fmax(hi, b[k]);
    double e = maxdiff(a, b) / (hi - lo);
    printf("   p(t/c = 0.15) vs 2.5 p(t/c = 0.06): %.2e of peak-to-peak\n", e);
    assert_true(e < 1e-9);
}

static void steep_in_mach(void **state)
{
    (void)state;
    static double a[N];
    double pp[3], m[3] = {0.5, 0.6, 0.7};
    for (int i = 0; i < 3; i++) {
        th_case c = {0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.0971, m[i], 0.0, 180, 0, 3.25};
        pp[i] = run(&c, a);
    }
    double e1 = log(pp[1] / pp[0]) / log(m[1] / m[0]), e2 = log(pp[2] / pp[1]) / log(m[2] / m[1]);
    printf("   hover in-plane peak-to-peak %.3f %.3f %.3f Pa at M_H 0.5 0.6 0.7: exponents %.2f %.2f\n", pp[0], pp[1],
           pp[2], e1, e2);
    assert_true(e1 > 3.0);
    assert_true(e2 > e1); /* steepening toward transonic */
}

/* Hover: observers at different azimuths see the same signal shifted. */
static void hover_axisymmetric(void **state)
{
    (void)state;
    static double a[N], b[N];
    th_case c = {0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.0971, 0.62, 0.0, 0, 25, 3.7};
    double pp = run(&c, a);
    c.az = 90; /* a quarter turn: 256 samples later for CCW rotation */
    run(&c, b);
    double e = 0;
    for (int k = 0; k < N; k++) e = fmax(e, fabs(b[(k + N / 4) % N] - a[k]));
    printf("   hover, azimuth 0 vs 90 shifted by T/4: %.2e of peak-to-peak\n", e / pp);
    assert_true(e / pp < 1e-9);
}

static void compact_limit(void **state)
{
    (void)state;
    static double a[N], b[N];
    th_case c = {0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.0971, 0.15, 0.0, 180, 10, 30.0};
    double pp = run(&c, a);
    c.model = ENGINE_THICKNESS_COMPACT;
    run(&c, b);
    double lo = maxdiff(a, b) / pp;
    c = (th_case){0, 0, 0, ENGINE_THICKNESS_CHORDWISE, 0.0971, 0.65, 0.2, 180, 0, 30.0};
    pp = run(&c, a);
    c.model = ENGINE_THICKNESS_COMPACT;
    run(&c, b);
    double hi = maxdiff(a, b) / pp;
    printf("   chordwise vs compact: %.2e at M_H 0.15 hover, %.2e at M_AT 0.78\n", lo, hi);
    /* the compact source sits at the quarter chord, the section's volume
     * centroid at 0.42 c: a difference that vanishes with Mach number */
    assert_true(lo < 0.05);
    assert_true(hi > 3.0 * lo);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(convergence),   cmocka_unit_test(linear_in_thickness_ratio),
        cmocka_unit_test(steep_in_mach), cmocka_unit_test(hover_axisymmetric),
        cmocka_unit_test(compact_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
