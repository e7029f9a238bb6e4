/* test_indicial.c — Leishman-Beddoes indicial response against the Wagner
 * function (exponential approximation) and its analytic Duhamel integrals. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <complex.h>
#include <math.h>

#include "engine/indicial.h"

#define A1 0.165
#define B1 0.0455
#define A2 0.335
#define B2 0.3

static double wagner(double s) { return 1.0 - A1 * exp(-B1 * s) - A2 * exp(-B2 * s); }

static void test_wagner(void **state)
{
    (void)state;
    assert_true(fabs(indicial_wagner(0.0) - 0.5) < 1e-15);
    assert_true(fabs(indicial_wagner(1e4) - 1.0) < 1e-15);
    assert_true(fabs(indicial_wagner(3.7) - wagner(3.7)) < 1e-15);
}

/* Step of 1 rad at sample j0 (zero before): alpha_e follows phi(s) with s
 * measured from the step; the mid-point rule lags by ds/2, so the error is
 * first order and halves with ds. */
static double step_error(double ds)
{
    enum { N = 4000 };
    static double a[N], ae[N], d[N];
    int j0 = 10;
    for (int j = 0; j < N; j++) {
        a[j] = j >= j0 ? 1.0 : 0.0;
        d[j] = ds;
    }
    assert_int_equal(indicial_response(N, a, 1, d, 1.0, 0, ae), 0);
    double err = 0.0;
    for (int j = 0; j < j0; j++) assert_true(ae[j] == 0.0);
    for (int j = j0; j < N; j++) {
        double s = (j - j0) * ds;
        double e = fabs(ae[j] - wagner(s));
        err = e > err ? e : err;
    }
    /* and the final value: the full response */
    assert_true(fabs(ae[N - 1] - wagner((N - 1 - j0) * ds)) < 1e-4);
    return err;
}

static void test_step(void **state)
{
    (void)state;
    double e1 = step_error(0.1), e2 = step_error(0.05);
    /* max slope of phi is A1 b1 + A2 b2 = 0.108; lag ds/2 -> error <= 0.108 ds/2 */
    assert_true(e1 < 0.108 * 0.05 + 1e-6);
    assert_true(e2 < 0.108 * 0.025 + 1e-6);
    assert_true(fabs(e1 / e2 - 2.0) < 0.1);
}

/* Ramp alpha = k s: Duhamel gives alpha_e = k [s - A1/b1 (1 - e^-b1 s) - A2/b2 (1 - e^-b2 s)]. */
static void test_ramp(void **state)
{
    (void)state;
    enum { N = 3001 };
    static double a[N], ae[N], d[N];
    const double ds = 0.1, k = 0.002;
    for (int j = 0; j < N; j++) {
        a[j] = k * j * ds;
        d[j] = ds;
    }
    assert_int_equal(indicial_response(N, a, 1, d, 1.0, 0, ae), 0);
    for (int j = 1; j < N; j += 100) {
        double s = j * ds;
        double want = k * (s - A1 / B1 * (1.0 - exp(-B1 * s)) - A2 / B2 * (1.0 - exp(-B2 * s)));
        if (!(fabs(ae[j] - want) < 2e-4 * k * (1.0 + s * 0.0) + 1e-6 * fabs(want)))
            fail_msg("s %g: %g vs %g", s, ae[j], want);
    }
}

/* Periodic: alpha = cos(k s) over exactly one period. The steady-periodic
 * response is alpha (1 - A1 ik/(b1+ik) - A2 ik/(b2+ik)) from the first
 * sample on (no start transient) even at low reduced frequency, where a
 * response started from rest would still carry e^-b1 s after a period. */
static void test_periodic(void **state)
{
    (void)state;
    enum { N = 720 };
    static double a[N], ae[N], d[N];
    const double ks[] = {0.01, 0.08, 0.5};
    for (int q = 0; q < 3; q++) {
        double k = ks[q], per = 2.0 * M_PI / k, ds = per / N;
        for (int j = 0; j < N; j++) {
            a[j] = cos(k * j * ds);
            d[j] = ds;
        }
        assert_int_equal(indicial_response(N, a, 1, d, 1.0, 1, ae), 0);
        double complex ik = I * k;
        double complex h = 1.0 - A1 * ik / (B1 + ik) - A2 * ik / (B2 + ik);
        for (int j = 0; j < N; j += 37) {
            double want = creal(h * cexp(ik * j * ds));
            if (!(fabs(ae[j] - want) < 3e-4 + 0.5 * ds * k * 0.11)) fail_msg("k %g j %d: %g vs %g", k, j, ae[j], want);
        }
        /* strided, in place */
        static double b[2 * N];
        for (int j = 0; j < N; j++) b[2 * j] = a[j];
        assert_int_equal(indicial_response(N, b, 2, d, 1.0, 1, b), 0);
        for (int j = 0; j < N; j++) assert_true(fabs(b[2 * j] - ae[j]) < 1e-15);
    }
}

/* beta2 stretches reduced time: the response with beta2 and steps ds equals
 * the incompressible one with steps beta2 ds. */
static void test_compressible_scaling(void **state)
{
    (void)state;
    enum { N = 300 };
    double a[N], d1[N], d2[N], e1[N], e2[N];
    for (int j = 0; j < N; j++) {
        a[j] = sin(0.05 * j) + (j > 100 ? 0.3 : 0.0);
        d1[j] = 0.2;
        d2[j] = 0.2 * 0.64;
    }
    assert_int_equal(indicial_response(N, a, 1, d1, 0.64, 1, e1), 0);
    assert_int_equal(indicial_response(N, a, 1, d2, 1.0, 1, e2), 0);
    for (int j = 0; j < N; j++) assert_true(fabs(e1[j] - e2[j]) < 1e-14);
}

static void test_errors(void **state)
{
    (void)state;
    double a[4] = {0}, d[4] = {0.1, -0.1, 0.1, 0.1}, e[4];
    assert_true(indicial_response(4, a, 1, d, 1.0, 1, e) < 0);
    d[1] = 0.1;
    assert_true(indicial_response(0, a, 1, d, 1.0, 1, e) < 0);
    assert_true(indicial_response(4, a, 1, d, 0.0, 1, e) < 0);
    /* zero reduced-time steps: frozen states, no blow-up */
    double z[4] = {0, 0, 0, 0}, al[4] = {0.1, 0.2, 0.3, 0.4};
    assert_int_equal(indicial_response(4, al, 1, z, 1.0, 1, e), 0);
    for (int j = 0; j < 4; j++) assert_true(isfinite(e[j]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_wagner),
        cmocka_unit_test(test_step),
        cmocka_unit_test(test_ramp),
        cmocka_unit_test(test_periodic),
        cmocka_unit_test(test_compressible_scaling),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
