/* test_wake.c — Beddoes prescribed wake, eqs. 2.23-2.31, computed independently. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "engine/wake.h"

static void near_abs(double got, double want, double tol)
{
    if (!(fabs(got - want) <= tol)) fail_msg("got %.12g, want %.12g (tol %g)", got, want, tol);
}

/* OLS baseline: mu 0.164, C_T 0.0054, alpha from eq. 2.19 with lambda = 0.0135. */
static const wake_params ols = {.mu = 0.164,
                                .ct = 0.0054,
                                .alpha_tpp = 0.0177293472616732,
                                .A = 0.85,
                                .B = -1.2,
                                .C = 1.0,
                                .D = 0.8,
                                .rr = 0.95,
                                .contraction = 1};

/* Eq. 2.25 by bisection, written out here: g(L) = L - C_T/(2 sqrt((L-muz)^2+mux^2)). */
static double li0_bisect(double mux, double muz, double ct)
{
    double lo = 1e-9, hi = 1.0;
    for (int k = 0; k < 200; k++) {
        double m = 0.5 * (lo + hi);
        double g = m - ct / (2.0 * sqrt((m - muz) * (m - muz) + mux * mux));
        if (g < 0.0)
            lo = m;
        else
            hi = m;
    }
    return 0.5 * (lo + hi);
}

static void test_inflow_skew(void **state)
{
    (void)state;
    wake_model w;
    assert_int_equal(wake_init(&w, &ols, NULL, 0), 0);
    double mux = 0.164 * cos(0.0177293472616732), muz = 0.164 * sin(0.0177293472616732);
    near_abs(w.mux, mux, 1e-16);
    near_abs(w.muz, muz, 1e-16);
    double li = li0_bisect(mux, muz, 0.0054);
    near_abs(w.lambda_i0, li, 1e-14);
    /* total down-flow lambda_i0 - mu_z is within 1% of the governing lambda (eq. 2.19 uses tan) */
    assert_true(fabs((w.lambda_i0 - w.muz) - 0.0135) < 1.5e-4);
    near_abs(w.chi, atan(mux / (li - muz)), 1e-14);
    assert_true(w.chi > 1.48 && w.chi < 1.49); /* about 85 deg: nearly flat wake */
    near_abs(w.lambda1, 0.145 + 27.0 * 0.0054, 1e-15);
    /* hover: lambda_i0 = sqrt(C_T/2), chi = 0 */
    wake_params h = ols;
    h.mu = 0.0;
    assert_int_equal(wake_init(&w, &h, NULL, 0), 0);
    near_abs(w.lambda_i0, sqrt(0.0027), 1e-14);
    near_abs(w.chi, 0.0, 0.0);
}

/* Positions at sample points: eqs. 2.29-2.31 written out independently. */
static void test_positions(void **state)
{
    (void)state;
    wake_model w;
    assert_int_equal(wake_init(&w, &ols, NULL, 0), 0);
    const double pv[] = {0.0, 1.1, 2.7, 4.4, -0.6};
    const double ph[] = {0.0, 0.35, 3.1, 7.9, 19.0};
    for (int a = 0; a < 5; a++) {
        for (int b = 0; b < 5; b++) {
            double psi = pv[a], phi = ph[b];
            double rv = 0.95 * (0.8 + 0.2 * exp(-(0.145 + 27.0 * 0.0054) * phi));
            double xs = rv * cos(psi) + w.mux * phi;
            double ys = rv * sin(psi);
            double cube = pow(fabs(rv * sin(psi)), 3.0);
            double zs = w.muz * phi - w.lambda_i0 *
                                          (0.85 * w.chi * (cos(psi) + w.mux * phi / (2.0 * rv) - cube) +
                                           2.0 * -1.2 * w.mux * sin(psi) + 1.0) *
                                          phi;
            double x, y, z;
            wake_position(&w, psi, phi, &x, &y, &z);
            near_abs(x, xs, 1e-14);
            near_abs(y, ys, 1e-14);
            near_abs(z, zs, 1e-14);
            near_abs(wake_vortex_radius(&w, phi), rv, 1e-15);
        }
    }
    /* the element leaves the blade tip at the roll-up radius, in the plane */
    double x, y, z;
    wake_position(&w, 0.7, 0.0, &x, &y, &z);
    near_abs(x, 0.95 * cos(0.7), 1e-15);
    near_abs(y, 0.95 * sin(0.7), 1e-15);
    near_abs(z, 0.0, 0.0);
    /* contraction tends to D rr; off: rr */
    near_abs(wake_vortex_radius(&w, 1e3), 0.8 * 0.95, 1e-12);
    wake_params p = ols;
    p.contraction = 0;
    assert_int_equal(wake_init(&w, &p, NULL, 0), 0);
    near_abs(wake_vortex_radius(&w, 5.0), 0.95, 0.0);
}

/* Eq. 2.29 is the integral (eq. 2.23) of the prescribed inflow along the
 * element's path x(phi') = r_v cos psi_v + mu_x phi', y = r_v sin psi_v:
 * z = mu_z phi - int_0^phi lambda_i(x(phi'), y) dphi'. Simpson's rule here. */
static void test_integral_form(void **state)
{
    (void)state;
    wake_params p = ols;
    p.contraction = 0; /* eq. 2.29 integrates at constant r_v */
    p.alpha_tpp = 0.05;
    wake_model w;
    assert_int_equal(wake_init(&w, &p, NULL, 0), 0);
    const double pv[] = {0.3, 1.9, 3.6, 5.2};
    for (int a = 0; a < 4; a++) {
        double psi = pv[a], phi = 5.5, rv = 0.95;
        int n = 200;
        double h = phi / n, sum = 0.0;
        for (int k = 0; k <= n; k++) {
            double t = k * h;
            double li = wake_inflow(&w, rv * cos(psi) + w.mux * t, rv * sin(psi), rv);
            sum += li * ((k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0));
        }
        double zint = w.muz * phi - sum * h / 3.0;
        double x, y, z;
        wake_position(&w, psi, phi, &x, &y, &z);
        near_abs(z, zint, 1e-13);
    }
}

/* Hover: no skew, z independent of psi_v (the wake is axisymmetric). */
static void test_hover_symmetry(void **state)
{
    (void)state;
    wake_params p = ols;
    p.mu = 0.0;
    wake_model w;
    assert_int_equal(wake_init(&w, &p, NULL, 0), 0);
    double x0, y0, z0;
    wake_position(&w, 0.0, 4.0, &x0, &y0, &z0);
    near_abs(z0, -sqrt(0.0027) * 4.0, 1e-14);
    for (int k = 1; k < 12; k++) {
        double x, y, z;
        wake_position(&w, 0.5 * k, 4.0, &x, &y, &z);
        near_abs(z, z0, 1e-15);
        near_abs(hypot(x, y), hypot(x0, y0), 1e-15);
    }
}

/* Descent tilts the wake up: at the same age the element is higher when
 * alpha is larger (mu_z phi grows). */
static void test_descent_raises_wake(void **state)
{
    (void)state;
    wake_params p = ols;
    wake_model w1, w2;
    assert_int_equal(wake_init(&w1, &p, NULL, 0), 0);
    p.alpha_tpp = 0.06;
    assert_int_equal(wake_init(&w2, &p, NULL, 0), 0);
    double x, y, z1, z2;
    wake_position(&w1, 2.0, 3.0, &x, &y, &z1);
    wake_position(&w2, 2.0, 3.0, &x, &y, &z2);
    assert_true(z2 > z1);
}

static void test_errors(void **state)
{
    (void)state;
    wake_model w;
    char err[128];
    wake_params p = ols;
    p.rr = 0.0;
    assert_true(wake_init(&w, &p, err, sizeof err) < 0);
    assert_non_null(strstr(err, "rr"));
    p = ols;
    p.ct = -1.0;
    assert_true(wake_init(&w, &p, err, sizeof err) < 0);
    assert_non_null(strstr(err, "ct"));
    p = ols;
    p.mu = NAN;
    assert_true(wake_init(&w, &p, err, sizeof err) < 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_inflow_skew),         cmocka_unit_test(test_positions),
        cmocka_unit_test(test_integral_form),       cmocka_unit_test(test_hover_symmetry),
        cmocka_unit_test(test_descent_raises_wake), cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
