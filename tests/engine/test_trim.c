/* test_trim.c — trim (eqs. 2.16-2.21) against hand computations. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "engine/trim.h"

static void near_abs(double got, double want, double tol)
{
    if (!(fabs(got - want) <= tol)) fail_msg("got %.12g, want %.12g (tol %g)", got, want, tol);
}

/* Hover: lambda = sqrt(C_T / 2) = sqrt(0.0027) = 0.0519615242 (momentum theory). */
static void test_hover(void **state)
{
    (void)state;
    double l;
    assert_int_equal(trim_inflow_ratio(0.0, 0.0054, 0.0, NAN, &l, NULL, 0), 0);
    near_abs(l, sqrt(0.0027), 1e-14);
    /* alpha is irrelevant in hover */
    assert_int_equal(trim_inflow_ratio(0.0, 0.0054, 0.3, NAN, &l, NULL, 0), 0);
    near_abs(l, 0.05196152422706632, 1e-14);
}

/* OLS baseline (Table 5.2): mu = 0.164, C_T = 0.0054, lambda = 0.0135.
 * Hand computation of the inverse of eq. 2.19:
 *   lambda_i = C_T / (2 sqrt(0.0135^2 + 0.164^2)) = 0.0054 / 0.329110 = 0.01640792
 *   tan(alpha) = (0.01640792 - 0.0135) / 0.164 = 0.01773121
 *   alpha = 0.01772935 rad = 1.0158 deg (disk tilted aft: descent). */
static void test_ols_inverse(void **state)
{
    (void)state;
    double a, l;
    assert_int_equal(trim_alpha_from_inflow(0.0135, 0.164, 0.0054, &a, NULL, 0), 0);
    near_abs(a, 0.0177293472616732, 1e-12);
    assert_int_equal(trim_inflow_ratio(0.164, 0.0054, a, NAN, &l, NULL, 0), 0);
    near_abs(l, 0.0135, 1e-13);
}

/* Newton from bad starts lands on the same root. */
static void test_bad_starts(void **state)
{
    (void)state;
    const double guesses[] = {NAN, -10.0, -0.05, 0.0, 1e-9, 0.3, 5.0, INFINITY};
    double ref;
    assert_int_equal(trim_inflow_ratio(0.164, 0.0054, 0.0177293472616732, NAN, &ref, NULL, 0), 0);
    for (size_t k = 0; k < sizeof guesses / sizeof guesses[0]; k++) {
        double l;
        assert_int_equal(trim_inflow_ratio(0.164, 0.0054, 0.0177293472616732, guesses[k], &l, NULL, 0), 0);
        near_abs(l, 0.0135, 1e-13);
        /* and in hover, and at high speed with the disk tilted forward */
        assert_int_equal(trim_inflow_ratio(0.0, 0.0054, 0.0, guesses[k], &l, NULL, 0), 0);
        near_abs(l, sqrt(0.0027), 1e-14);
        assert_int_equal(trim_inflow_ratio(0.35, 0.007, -0.12, guesses[k], &l, NULL, 0), 0);
        /* residual of eq. 2.19 */
        near_abs(l, -0.35 * tan(-0.12) + 0.007 / (2.0 * sqrt(l * l + 0.35 * 0.35)), 1e-15);
    }
}

/* Continuity through hover: lambda(mu) for mu -> 0 tends to sqrt(C_T/2), and
 * the solution is smooth (second differences small) across tiny mu. */
static void test_hover_continuity(void **state)
{
    (void)state;
    double prev = 0.0, prev2 = 0.0;
    for (int k = 0; k <= 40; k++) {
        double mu = 0.0025 * k, l;
        assert_int_equal(trim_inflow_ratio(mu, 0.0054, 0.02, NAN, &l, NULL, 0), 0);
        near_abs(l, -mu * tan(0.02) + 0.0054 / (2.0 * sqrt(l * l + mu * mu)), 1e-15);
        if (k == 0) near_abs(l, sqrt(0.0027), 1e-14);
        if (k >= 2) assert_true(fabs(l - 2.0 * prev + prev2) < 2e-4); /* no jump */
        prev2 = prev;
        prev = l;
    }
    double l1, l2;
    assert_int_equal(trim_inflow_ratio(1e-9, 0.0054, 0.02, NAN, &l1, NULL, 0), 0);
    assert_int_equal(trim_inflow_ratio(0.0, 0.0054, 0.02, NAN, &l2, NULL, 0), 0);
    near_abs(l1, l2, 1e-9);
}

/* Dimensional flight, a Bell 206-class helicopter at 60 kt, -6 deg:
 * R = 5.08 m, 394 rpm, 1450 kg, rho 1.225, a 340.3, f_e = 0.87 m^2, cd0 = 0.
 *   Omega R = 394 * 2 pi / 60 * 5.08 = 209.5987 m/s; mu = 30.9/209.5987 = 0.147425
 *   M_H = 209.5987 / 340.3 = 0.615923
 *   C_T = 1450 * 9.80665 / (1.225 * 81.0732 * 209.5987^2) = 0.00325910
 *   D_f/W = 0.87 * 0.147425^2 / (2 * 81.0732 * 0.00325910) = 0.0357811
 *   alpha = -0.0357811 + 0.1047198 = 0.0689387 rad
 *   lambda (eq. 2.19 by bisection) = 0.000873882 */
static void test_flight(void **state)
{
    (void)state;
    trim_flight f = {.airspeed_m_s = 30.9,
                     .flight_path_rad = -6.0 * M_PI / 180.0,
                     .mass_kg = 1450.0,
                     .rotor_rpm = 394.0,
                     .density_kg_m3 = 1.225,
                     .sound_speed_m_s = 340.3,
                     .radius_m = 5.08,
                     .flat_plate_area_m2 = 0.87,
                     .solidity = 0.048,
                     .cd0 = 0.0,
                     .accel_m_s2 = 0.0,
                     .bank_rad = 0.0};
    trim_result r;
    assert_int_equal(trim_from_flight(&f, &r, NULL, 0), 0);
    near_abs(r.mu, 0.1474245895581228, 1e-13);
    near_abs(r.mach_hover, 0.6159232567355316, 1e-13);
    near_abs(r.ct, 0.003259103762811409, 1e-15);
    near_abs(r.drag_to_weight, 0.03578109497126949, 1e-13);
    near_abs(r.alpha_tpp, 0.06893866014839028, 1e-13);
    near_abs(r.lambda, 0.0008738815766597658, 1e-12);
    /* 30 deg bank: n = 1.1547, C_T = 0.00376329, alpha = -D_f/T - gamma/n = 0.0597026,
     * lambda = 0.00394676 (same hand computation with the raised thrust) */
    f.bank_rad = 30.0 * M_PI / 180.0;
    assert_int_equal(trim_from_flight(&f, &r, NULL, 0), 0);
    near_abs(r.load_factor, 2.0 / sqrt(3.0), 1e-14);
    near_abs(r.ct, 0.003763288869552178, 1e-15);
    near_abs(r.alpha_tpp, 0.059702630991367904, 1e-13);
    near_abs(r.lambda, 0.003946757133705428, 1e-12);
}

/* Q-SAM: a forward acceleration of 0.05 g at -6 deg gives the same alpha and
 * lambda as steady flight at -6 deg + 0.05 rad. */
static void test_qsam(void **state)
{
    (void)state;
    trim_flight f = {.airspeed_m_s = 30.9,
                     .flight_path_rad = -0.1047,
                     .mass_kg = 1450.0,
                     .rotor_rpm = 394.0,
                     .density_kg_m3 = 1.225,
                     .sound_speed_m_s = 340.3,
                     .radius_m = 5.08,
                     .flat_plate_area_m2 = 0.87,
                     .solidity = 0.048,
                     .cd0 = 0.008,
                     .accel_m_s2 = 0.05 * TRIM_G0};
    trim_result a, b;
    assert_int_equal(trim_from_flight(&f, &a, NULL, 0), 0);
    f.flight_path_rad = trim_qsam_flight_path(-0.1047, 0.05);
    f.accel_m_s2 = 0.0;
    assert_int_equal(trim_from_flight(&f, &b, NULL, 0), 0);
    near_abs(a.alpha_tpp, b.alpha_tpp, 1e-15);
    near_abs(a.lambda, b.lambda, 1e-15);
    near_abs(a.alpha_tpp - b.alpha_tpp, 0.0, 0.0);
    /* acceleration tilts the disk forward: alpha lower than at a = 0 */
    f.flight_path_rad = -0.1047;
    assert_int_equal(trim_from_flight(&f, &b, NULL, 0), 0);
    near_abs(b.alpha_tpp - a.alpha_tpp, 0.05, 1e-14);
}

/* Hub force (eq. 2.18), OLS: sigma = 2*0.1039/(pi*0.957) = 0.0691168,
 * cd0 = 0.008, mu = 0.164, C_T = 0.0054:
 * H/W = 0.0691168*0.008/8 * (1 + 4.6*0.164^2) / (0.164*0.0054) = 0.0877011.
 * Below mu = 0.05 it fades to zero continuously. */
static void test_hub_force(void **state)
{
    (void)state;
    near_abs(trim_hub_force_to_weight(0.164, 0.0054, 0.06911681750155874, 0.008), 0.08770106227389295, 1e-13);
    assert_true(trim_hub_force_to_weight(0.164, 0.0054, 0.069, 0.0) == 0.0);
    assert_true(trim_hub_force_to_weight(0.0, 0.0054, 0.069, 0.008) == 0.0);
    double below = trim_hub_force_to_weight(0.05 - 1e-12, 0.0054, 0.069, 0.008);
    double above = trim_hub_force_to_weight(0.05 + 1e-12, 0.0054, 0.069, 0.008);
    near_abs(below, above, 1e-9);
    /* the hub force tilts the disk forward by H/W */
    near_abs(trim_alpha_tpp(0.164, 0.0054, 0.0, 0.06911681750155874, 0.008, 0.0, 0.0, 1.0), -0.08770106227389295,
             1e-13);
}

static void test_errors(void **state)
{
    (void)state;
    char err[128];
    double l, a;
    assert_true(trim_inflow_ratio(-0.1, 0.0054, 0.0, NAN, &l, err, sizeof err) < 0);
    assert_non_null(strstr(err, "mu"));
    assert_true(trim_inflow_ratio(0.1, 0.0, 0.0, NAN, &l, err, sizeof err) < 0);
    assert_non_null(strstr(err, "ct"));
    assert_true(trim_inflow_ratio(0.1, 0.005, 2.0, NAN, &l, err, sizeof err) < 0);
    assert_true(trim_alpha_from_inflow(0.0, 0.0, 0.005, &a, err, sizeof err) < 0);
    /* hover inverse: alpha irrelevant -> 0 at the hover inflow, +-pi/2 off it */
    assert_int_equal(trim_alpha_from_inflow(sqrt(0.0027), 0.0, 0.0054, &a, NULL, 0), 0);
    near_abs(a, 0.0, 0.0);
    assert_int_equal(trim_alpha_from_inflow(0.01, 0.0, 0.0054, &a, NULL, 0), 0);
    near_abs(a, M_PI_2, 0.0);
    trim_flight f = {.airspeed_m_s = 30.0,
                     .mass_kg = -1.0,
                     .rotor_rpm = 394.0,
                     .density_kg_m3 = 1.2,
                     .sound_speed_m_s = 340.0,
                     .radius_m = 5.0};
    trim_result r;
    assert_true(trim_from_flight(&f, &r, err, sizeof err) < 0);
    assert_non_null(strstr(err, "mass_kg"));
}

/* Descent with several momentum roots: the largest root is returned and it
 * satisfies eq. 2.19. */
static void test_descent_branch(void **state)
{
    (void)state;
    double l;
    assert_int_equal(trim_momentum_inflow(0.02, 0.2, 0.006, NAN, &l, NULL, 0), 0);
    near_abs(l + 0.2 - 0.006 / (2.0 * sqrt(l * l + 0.0004)), 0.0, 1e-14);
    /* no larger root: f > 0 on a fine grid above l */
    for (double x = l + 1e-6; x < 1.0; x += 1e-3) assert_true(x + 0.2 - 0.006 / (2.0 * sqrt(x * x + 0.0004)) > 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hover),          cmocka_unit_test(test_ols_inverse),
        cmocka_unit_test(test_bad_starts),     cmocka_unit_test(test_hover_continuity),
        cmocka_unit_test(test_flight),         cmocka_unit_test(test_qsam),
        cmocka_unit_test(test_hub_force),      cmocka_unit_test(test_errors),
        cmocka_unit_test(test_descent_branch),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
