/* test_conventional.c — energy interpolation of hemisphere levels (RNM-style
 * baseline, seed §5.2) against hand computations. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "engine/estim/conventional.h"

/* Midway between 80 dB and 90 dB on an energy basis: 10 log10((1e8 + 1e9)/2). */
static void test_energy_midpoint(void **state)
{
    (void)state;
    const double s[2] = {-9.0, -6.0}, l[2 * 3] = {80, 70.5, 100, 90, 70.5, 94};
    double out[3];
    int ex = -1;
    assert_int_equal(conventional_interpolate(s, l, 2, 3, -7.5, out, &ex, NULL, 0), 0);
    assert_int_equal(ex, 0);
    assert_true(fabs(out[0] - 10 * log10(0.5e8 + 0.5e9)) < 1e-9); /* 87.404 dB, not 85 */
    assert_true(fabs(out[1] - 70.5) < 1e-9);
    assert_true(fabs(out[2] - 10 * log10(0.5e10 + 0.5 * pow(10, 9.4))) < 1e-9);
    /* at the measured conditions: the measured levels */
    assert_int_equal(conventional_interpolate(s, l, 2, 3, -6.0, out, &ex, NULL, 0), 0);
    assert_true(fabs(out[0] - 90) < 1e-9 && fabs(out[2] - 94) < 1e-9);
}

/* Three unsorted conditions: the bracketing pair is used; a quarter of the way. */
static void test_bracketing_unsorted(void **state)
{
    (void)state;
    const double s[3] = {-3.0, -9.0, -6.0}, l[3] = {77.0, 83.0, 91.0};
    double out;
    int ex;
    assert_int_equal(conventional_interpolate(s, l, 3, 1, -3.75, &out, &ex, NULL, 0), 0);
    assert_int_equal(ex, 0);
    double p2 = pow(10, 9.1) + 0.75 * (pow(10, 7.7) - pow(10, 9.1));
    assert_true(fabs(out - 10 * log10(p2)) < 1e-9);
}

/* Extrapolation: the end pair's energy line, floored at 1e-3 of the quieter end. */
static void test_extrapolation(void **state)
{
    (void)state;
    const double s[2] = {-6.0, -9.0}, l[2 * 2] = {90, 90, 95, 80};
    double out[2];
    int ex = 0;
    assert_int_equal(conventional_interpolate(s, l, 2, 2, -3.0, out, &ex, NULL, 0), 0);
    assert_int_equal(ex, 1);
    /* direction 0: 1e9 + (1e9 - 10^9.5) < 0 -> floor 1e-3 * 1e9 = 60 dB */
    assert_true(fabs(out[0] - 60.0) < 1e-9);
    /* direction 1: 2 * 1e9 - 1e8 */
    assert_true(fabs(out[1] - 10 * log10(1.9e9)) < 1e-9);
}

static void test_duplicates_and_errors(void **state)
{
    (void)state;
    const double s[3] = {1.0, 1.0, 2.0}, l[3] = {80, 90, 70};
    double out;
    assert_int_equal(conventional_interpolate(s, l, 3, 1, 1.0, &out, NULL, NULL, 0), 0);
    assert_true(fabs(out - 10 * log10(0.5e8 + 0.5e9)) < 1e-9);
    char err[128] = "";
    const double bad[1] = {NAN};
    assert_true(conventional_interpolate(bad, l, 1, 1, 1.0, &out, NULL, err, sizeof err) < 0);
    assert_true(err[0] != 0);
    assert_true(conventional_interpolate(s, l, 0, 1, 1.0, &out, NULL, err, sizeof err) < 0);
    assert_int_equal(conventional_interpolate(s, l, 1, 1, 5.0, &out, NULL, err, sizeof err), 0);
    assert_true(out == 80.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_energy_midpoint),
        cmocka_unit_test(test_bracketing_unsorted),
        cmocka_unit_test(test_extrapolation),
        cmocka_unit_test(test_duplicates_and_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
