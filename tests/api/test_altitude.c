/* test_altitude.c — the seed's altitude study (§5.3.2, Appendix B) through
 * POST /predict on the demo Bell 206B3 model: the -7.5 deg descent at
 * constant indicated airspeed (taken as equivalent airspeed) of Table 5.4's
 * sea-level condition, at sea level, 7500 ft (2286 m) and 15000 ft (4572 m)
 * ISA.
 *
 * Anchors (seed): with altitude at constant indicated airspeed C_T, mu, M_H
 * and lambda all increase (Figure 5.32; Appendix B: C_T as density falls,
 * mu as true airspeed rises, M_H as the speed of sound falls, lambda as the
 * induced inflow rises at about constant alpha_TPP). In isolation: C_T up
 * raises BVI (Figs. B.1-B.2), lambda up with the wake below the rotor lowers
 * it (B.5-B.6), M_H up raises the noise (B.7-B.8); the advance ratio changes
 * levels and directivity (B.3-B.4, no sign given: reported). All together
 * BVI levels increase with altitude (Figs. 5.33-5.34). The lambda anchor
 * needs the -7.5 deg wake below the rotor, as Appendix B says it is: the
 * demo's lumped drag area (api/seed.c) puts it there (lambda = +0.011). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/store.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    if (ts_store_open(&ctx, dir, 1)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

static const double alt_m[3] = {0.0, 2286.0, 4572.0};

/* The flight whose sea-level ISA condition is Table 5.4's (mu 0.15, M_H
 * 0.626, C_T 0.0033) for the seeded rotor (R = 16.7 ft): rotor speed from
 * M_H, mass from C_T, indicated (equivalent) airspeed from mu (cos alpha_TPP
 * ~ 1 neglected: mu within 0.5 %). 399.6 rpm and 1522 kg: the seed gives no
 * mass or rpm. */
static void flight_of(double h, char *out, size_t n)
{
    const double R = 16.7 * 0.3048, a0 = 340.294, rho0 = 1.225, g0 = 9.80665;
    double tip = 0.626 * a0, rpm = tip / R * 60 / (2 * M_PI);
    double mass = 0.0033 * rho0 * M_PI * R * R * tip * tip / g0, v = 0.15 * tip;
    snprintf(out, n,
             "{\"indicated_airspeed_m_s\":%.6f,\"flight_path_deg\":-7.5,\"mass_kg\":%.6f,"
             "\"rotor_rpm\":%.6f,\"altitude_m\":%g}",
             v, mass, rpm, h);
}

typedef struct {
    double g[4]; /* mu, mach_hover, ct, lambda used */
    double max_db, adv_db, ret_db, hot_az_deg, hot_el_deg;
    int extrapolated, n;
    double lv[7 * 24];
} outcome;

/* A BVISPL hemisphere (15 x 15 deg, 256 samples, r = 30 m): its maximum and
 * the energy-mean levels of the advancing (azimuth 0..180) and retreating
 * (180..360) halves. */
static void run(const char *body_fmt, double h, const char *isolate, outcome *o)
{
    char fl[256], ref[256], b[1024];
    flight_of(h, fl, sizeof fl);
    flight_of(0, ref, sizeof ref);
    if (isolate)
        snprintf(b, sizeof b, body_fmt, fl, isolate, ref);
    else
        snprintf(b, sizeof b, body_fmt, fl);
    api_response res = {0};
    api_request req = {0};
    o->n = 0;
    req.method = "POST";
    req.path = "/predict";
    json_error_t e;
    req.body = json_loads(b, 0, &e);
    assert_non_null(req.body);
    api_dispatch(&ctx, &req, &res);
    json_decref(req.body);
    if (res.status != 200) {
        char *d = json_dumps(res.json, 0);
        fprintf(stderr, "%s\n", d);
        free(d);
    }
    assert_int_equal(res.status, 200);
    json_t *c = json_object_get(res.json, "condition");
    const char *names[4] = {"mu", "mach_hover", "ct", "lambda"};
    for (int k = 0; k < 4; k++) o->g[k] = json_number_value(json_object_get(c, names[k]));
    o->extrapolated = json_is_true(json_object_get(res.json, "extrapolated"));
    json_t *rows = json_object_get(res.json, "levels_db"), *az = json_object_get(res.json, "azimuth_deg");
    json_t *el = json_object_get(res.json, "elevation_deg");
    double mx = -INFINITY, ea = 0, er = 0;
    int na = 0, nr = 0;
    for (size_t i = 0; i < json_array_size(rows); i++)
        for (size_t j = 0; j < json_array_size(az); j++) {
            double l = json_number_value(json_array_get(json_array_get(rows, i), j));
            double a = json_number_value(json_array_get(az, j));
            if (l > mx) {
                mx = l;
                o->hot_az_deg = json_number_value(json_array_get(az, j));
                o->hot_el_deg = json_number_value(json_array_get(el, i));
            }
            if (o->n < 7 * 24) o->lv[o->n++] = l;
            if (a > 0 && a < 180) ea += pow(10, l / 10), na++;
            if (a > 180 && a < 360) er += pow(10, l / 10), nr++;
        }
    o->max_db = mx;
    o->adv_db = 10 * log10(ea / na);
    o->ret_db = 10 * log10(er / nr);
    api_response_clear(&res);
}

#define GRID "\"azimuth_step_deg\":15,\"elevation_step_deg\":15,\"samples\":256,\"metric\":\"bvispl\",\"radius_m\":30"

static void test_altitude(void **state)
{
    (void)state;
    outcome all[3];
    for (int a = 0; a < 3; a++) run("{\"model_id\":1,\"flight\":%s," GRID "}", alt_m[a], NULL, &all[a]);
    printf(
        "  altitude   mu      M_H     C_T      lambda    max BVISPL (az, el)  adv-side  ret-side (dB, energy means)\n");
    for (int a = 0; a < 3; a++)
        printf("  %5.0f ft  %.4f  %.4f  %.5f  %.5f   %6.2f (%3.0f, %2.0f)    %6.2f    %6.2f%s\n", alt_m[a] / 0.3048,
               all[a].g[0], all[a].g[1], all[a].g[2], all[a].g[3], all[a].max_db, all[a].hot_az_deg, all[a].hot_el_deg,
               all[a].adv_db, all[a].ret_db, all[a].extrapolated ? "  (extrapolated)" : "");
    /* Figure 5.32: mu, M_H and C_T grow with altitude; so does the induced
     * inflow C_T / (2 sqrt(lambda^2 + mu^2)), and with it |lambda| */
    for (int a = 1; a < 3; a++) {
        for (int k = 0; k < 3; k++) assert_true(all[a].g[k] > all[a - 1].g[k]);
        double li1 = all[a].g[2] / (2 * hypot(all[a].g[3], all[a].g[0]));
        double li0 = all[a - 1].g[2] / (2 * hypot(all[a - 1].g[3], all[a - 1].g[0]));
        assert_true(li1 > li0);
        assert_true(fabs(all[a].g[3]) > fabs(all[a - 1].g[3]));
    }

    /* Figs. 5.33-5.34: BVI levels increase with altitude, although every
     * dimensional flight parameter is the same; and the change is not an
     * offset (directions change by more than the 1.5 dB flight-test
     * repeatability of §5.2, and by different amounts). The seed's shift of
     * the hot spot from the retreating towards the advancing side is
     * reported, not asserted (printed above). */
    for (int a = 1; a < 3; a++) assert_true(all[a].max_db > all[a - 1].max_db);
    double dmax = 0, dmin = INFINITY;
    for (int i = 0; i < all[0].n; i++) {
        double d = all[2].lv[i] - all[0].lv[i];
        dmax = fmax(dmax, fabs(d)), dmin = fmin(dmin, fabs(d));
    }
    printf("  BVISPL change over the hemisphere, sea level -> 15000 ft: %.2f to %.2f dB (abs)\n", dmin, dmax);
    assert_true(dmax > 1.5);
    assert_true(dmax - dmin > 1.5);

    /* Appendix B: each governing parameter alone, at the 7500 and 15000 ft values */
    const char *iso[4] = {"mu", "mach_hover", "ct", "lambda"};
    outcome one[4][3];
    for (int k = 0; k < 4; k++) {
        one[k][0] = all[0];
        for (int a = 1; a < 3; a++)
            run("{\"model_id\":1,\"flight\":%s,\"isolate\":\"%s\",\"reference\":{\"flight\":%s}," GRID "}", alt_m[a],
                iso[k], &one[k][a]);
    }
    printf("  isolated      max BVISPL: sea level  7500 ft  15000 ft   (change at 15000 ft; its direction az, el)\n");
    for (int k = 0; k < 4; k++)
        printf("  %-10s              %6.2f   %6.2f   %6.2f    %+5.2f dB (%3.0f, %2.0f)\n", iso[k], one[k][0].max_db,
               one[k][1].max_db, one[k][2].max_db, one[k][2].max_db - one[k][0].max_db, one[k][2].hot_az_deg,
               one[k][2].hot_el_deg);
    for (int k = 0; k < 4; k++)
        for (int a = 1; a < 3; a++) /* only the named parameter moved */
            for (int j = 0; j < 4; j++) assert_true(fabs(one[k][a].g[j] - (j == k ? all[a].g[j] : all[0].g[j])) < 1e-9);
    /* signs the seed gives */
    for (int a = 1; a < 3; a++) {
        assert_true(one[2][a].max_db > one[2][a - 1].max_db); /* C_T up: BVI up (B.1, B.2) */
        assert_true(one[3][a].max_db < one[3][a - 1].max_db); /* lambda up, wake below: BVI down (B.5, B.6) */
        assert_true(one[1][a].max_db > one[1][a - 1].max_db); /* M_H up: noise up (B.7, B.8) */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_altitude)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
