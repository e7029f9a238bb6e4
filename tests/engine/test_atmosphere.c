/* test_atmosphere.c — ISO 2533 standard atmosphere against its tables. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "engine/atmosphere.h"

static void near_rel(double got, double want, double rel)
{
    if (fabs(got - want) > rel * fabs(want)) fail_msg("got %.9g, want %.9g (rel tol %g)", got, want, rel);
}

/* Sea level, ISO 2533 Table 1: 288.15 K, 101325 Pa, 1.2250 kg/m^3, 340.29 m/s. */
static void test_sea_level(void **state)
{
    (void)state;
    atmosphere_state s;
    assert_int_equal(atmosphere_isa(0.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 288.15, 1e-12);
    near_rel(s.pressure_pa, 101325.0, 1e-12);
    near_rel(s.density_kg_m3, 1.2250, 5e-5);
    near_rel(s.sound_speed_m_s, 340.29, 2e-5);
}

/* 7500 ft = 2286 m and 15000 ft = 4572 m (geopotential). Reference values from
 * the standard's formulas, evaluated by hand (python, double precision):
 *   T = 288.15 - 0.0065 h;  p = 101325 (T/288.15)^5.25588;
 *   rho = p / (287.05287 T);  a = sqrt(1.4 * 287.05287 * T)
 *   2286 m: T = 273.291 K, p = 76712.6 Pa, rho = 0.977866, a = 331.404
 *   4572 m: T = 258.432 K, p = 57181.9 Pa, rho = 0.770816, a = 322.269
 * (ICAO tables at 7500 ft / 15000 ft: 22.65 / 16.89 inHg = 767.0 / 572.0 hPa,
 * sound speed 1087.3 / 1057.3 ft/s = 331.4 / 322.3 m/s, agreeing to the
 * table's four figures.) */
static void test_approach_altitudes(void **state)
{
    (void)state;
    atmosphere_state s;
    assert_int_equal(atmosphere_isa(2286.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 273.291, 1e-9);
    near_rel(s.pressure_pa, 76712.6, 2e-6);
    near_rel(s.density_kg_m3, 0.977866, 2e-6);
    near_rel(s.sound_speed_m_s, 331.404, 2e-6);
    near_rel(s.pressure_pa, 76700.0, 1e-3); /* ICAO table, 767.0 hPa */
    assert_int_equal(atmosphere_isa(4572.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 258.432, 1e-9);
    near_rel(s.pressure_pa, 57181.9, 2e-6);
    near_rel(s.density_kg_m3, 0.770816, 2e-6);
    near_rel(s.sound_speed_m_s, 322.269, 2e-6);
    near_rel(s.pressure_pa, 57200.0, 1e-3); /* ICAO table, 572.0 hPa */
}

/* US Standard Atmosphere 1976 (= ISO 2533 below 32 km), geopotential table:
 * 11 km: 216.65 K, 22632 Pa, 0.36392 kg/m^3; 20 km: 5474.9 Pa, 0.088035 kg/m^3;
 * 5 km: 255.65 K, 54020 Pa (rounded), 0.73612 kg/m^3, 320.53 m/s. */
static void test_tables(void **state)
{
    (void)state;
    atmosphere_state s;
    assert_int_equal(atmosphere_isa(5000.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 255.65, 1e-12);
    near_rel(s.pressure_pa, 54020.0, 1e-4);
    near_rel(s.density_kg_m3, 0.73612, 2e-5);
    near_rel(s.sound_speed_m_s, 320.53, 2e-5);
    assert_int_equal(atmosphere_isa(11000.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 216.65, 1e-12);
    near_rel(s.pressure_pa, 22632.0, 5e-5);
    near_rel(s.density_kg_m3, 0.36392, 3e-5);
    assert_int_equal(atmosphere_isa(20000.0, 0.0, &s, NULL, 0), 0);
    near_rel(s.temperature_k, 216.65, 1e-12);
    near_rel(s.pressure_pa, 5474.9, 5e-5);
    near_rel(s.density_kg_m3, 0.088035, 5e-5);
    /* continuity across the tropopause */
    atmosphere_state a, b;
    assert_int_equal(atmosphere_isa(11000.0 - 1e-6, 0.0, &a, NULL, 0), 0);
    assert_int_equal(atmosphere_isa(11000.0 + 1e-6, 0.0, &b, NULL, 0), 0);
    near_rel(a.pressure_pa, b.pressure_pa, 1e-9);
}

/* ISA + 15 K at 2286 m: same pressure, T + 15, rho scaled by T/(T+15). */
static void test_offset(void **state)
{
    (void)state;
    atmosphere_state s0, s1;
    assert_int_equal(atmosphere_isa(2286.0, 0.0, &s0, NULL, 0), 0);
    assert_int_equal(atmosphere_isa(2286.0, 15.0, &s1, NULL, 0), 0);
    near_rel(s1.pressure_pa, s0.pressure_pa, 1e-14);
    near_rel(s1.temperature_k, 288.291, 1e-9);
    near_rel(s1.density_kg_m3, s0.density_kg_m3 * 273.291 / 288.291, 1e-12);
    near_rel(s1.sound_speed_m_s, sqrt(1.4 * 287.05287 * 288.291), 1e-12);
}

static void test_errors(void **state)
{
    (void)state;
    atmosphere_state s;
    char err[128] = "";
    assert_true(atmosphere_isa(25000.0, 0.0, &s, err, sizeof err) < 0);
    assert_non_null(strstr(err, "altitude_m"));
    assert_true(atmosphere_isa(NAN, 0.0, &s, err, sizeof err) < 0);
    assert_true(atmosphere_isa(0.0, 150.0, &s, err, sizeof err) < 0);
    assert_non_null(strstr(err, "isa_offset_k"));
    assert_true(atmosphere_isa(0.0, 0.0, NULL, NULL, 0) < 0);
    /* geometric -> geopotential: 4572 m geometric is 4568.7 m geopotential */
    near_rel(atmosphere_geopotential(4572.0), 6356766.0 * 4572.0 / (6356766.0 + 4572.0), 1e-15);
    assert_true(fabs(atmosphere_geopotential(4572.0) - 4568.71) < 0.01);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sea_level), cmocka_unit_test(test_approach_altitudes),
        cmocka_unit_test(test_tables),    cmocka_unit_test(test_offset),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
