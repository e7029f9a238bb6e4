/* test_track.c — the tracking spline against analytic trajectories. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "engine/flight/track.h"

static void near_abs(double got, double want, double tol)
{
    if (!(fabs(got - want) <= tol)) fail_msg("got %.12g, want %.12g (abs tol %g)", got, want, tol);
}

/* Straight, constant-speed flight: the natural cubic spline is exact. */
static void test_straight_line_exact(void **state)
{
    (void)state;
    enum { N = 23 };
    double t[N], x[N], y[N], z[N];
    const double v[3] = {41.37, -12.85, -2.113}, x0[3] = {-812.4, 265.0, 151.7};
    for (int i = 0; i < N; i++) {
        t[i] = 3.1 + 0.5 * i;
        x[i] = x0[0] + v[0] * (t[i] - 3.1);
        y[i] = x0[1] + v[1] * (t[i] - 3.1);
        z[i] = x0[2] + v[2] * (t[i] - 3.1);
    }
    char err[128];
    track *tr = track_alloc(N, t, x, y, z, NULL, NULL, NULL, 0.75, err, sizeof err);
    assert_non_null(tr);
    near_abs(track_t_first(tr), 3.85, 1e-12);
    near_abs(track_t_last(tr), 3.85 + 11.0, 1e-12);
    for (double tt = 3.85; tt <= 14.85; tt += 0.3137) {
        track_point s;
        assert_int_equal(track_state(tr, tt, &s), 0);
        for (int c = 0; c < 3; c++) {
            near_abs(s.pos_m[c], x0[c] + v[c] * (tt - 3.85), 1e-9);
            near_abs(s.vel_m_s[c], v[c], 1e-9);
        }
        assert_int_equal(s.has_heading, 0);
        assert_int_equal(s.has_attitude, 0);
    }
    track_point s;
    assert_int_equal(track_state(tr, 3.84, &s), -1);
    assert_int_equal(track_state(tr, 14.86, &s), -1);
    track_free(tr);
}

/* A level turn of radius 600 m at 35 m/s, tracked at 2 Hz: position within
 * the cubic spline's O(h^4) error, velocity within O(h^3). */
static void test_turn_accuracy(void **state)
{
    (void)state;
    enum { N = 61 };
    const double R = 600.0, V = 35.0, w = V / R;
    double t[N], x[N], y[N], z[N];
    for (int i = 0; i < N; i++) {
        t[i] = 0.5 * i;
        x[i] = R * cos(w * t[i]);
        y[i] = R * sin(w * t[i]);
        z[i] = 120.0;
    }
    char err[128];
    track *tr = track_alloc(N, t, x, y, z, NULL, NULL, NULL, 0.0, err, sizeof err);
    assert_non_null(tr);
    double emax = 0, evmax = 0;
    for (double tt = 5.0; tt <= 25.0; tt += 0.0371) { /* 10 knots from the natural ends */
        double p[3], v[3];
        assert_int_equal(track_position(tr, tt, p, v), 0);
        emax = fmax(emax, hypot(p[0] - R * cos(w * tt), p[1] - R * sin(w * tt)));
        evmax = fmax(evmax, hypot(v[0] + V * sin(w * tt), v[1] - V * cos(w * tt)));
    }
    /* bound: (5/384) h^4 max|x''''| = 5/384 * 0.0625 * R w^4 ~ 1.1e-5 m */
    if (emax > 2e-5 || evmax > 2e-4) fail_msg("turn: position error %.3g m, velocity error %.3g m/s", emax, evmax);
    track_free(tr);
}

/* Heading is unwrapped across north; attitude channels interpolate. */
static void test_heading_attitude(void **state)
{
    (void)state;
    double t[4] = {0, 1, 2, 3}, x[4] = {0, 1, 2, 3}, y[4] = {0}, z[4] = {100, 100, 100, 100};
    double h[4] = {350, 356, 2, 8}, pitch[4] = {-5, -5, -5, -5}, roll[4] = {1, 2, 3, 4};
    char err[128];
    track *tr = track_alloc(4, t, x, y, z, h, pitch, roll, -0.5, err, sizeof err);
    assert_non_null(tr);
    track_point s;
    assert_int_equal(track_state(tr, 1.0, &s), 0); /* tracking time 1.5 */
    assert_int_equal(s.has_heading, 1);
    near_abs(s.heading_deg, 359.0, 1e-9);
    assert_int_equal(track_state(tr, 1.2, &s), 0); /* tracking time 1.7: 0.2 deg past north */
    near_abs(s.heading_deg, 0.2, 1e-9);
    near_abs(s.pitch_deg, -5.0, 1e-12);
    near_abs(s.roll_deg, 2.7, 1e-9);
    track_free(tr);
    /* two points: linear */
    tr = track_alloc(2, t, x, y, z, NULL, NULL, NULL, 0, err, sizeof err);
    assert_non_null(tr);
    double p[3], v[3];
    assert_int_equal(track_position(tr, 0.25, p, v), 0);
    near_abs(p[0], 0.25, 1e-12);
    near_abs(v[0], 1.0, 1e-12);
    track_free(tr);
}

static void test_errors(void **state)
{
    (void)state;
    double t[3] = {0, 1, 1}, x[3] = {0}, y[3] = {0}, z[3] = {0}, r[3] = {0};
    char err[128] = "";
    assert_null(track_alloc(3, t, x, y, z, NULL, NULL, NULL, 0, err, sizeof err));
    assert_non_null(strstr(err, "time_s[2]"));
    assert_null(track_alloc(1, t, x, y, z, NULL, NULL, NULL, 0, err, sizeof err));
    assert_non_null(strstr(err, "2 to"));
    t[2] = 2;
    x[1] = NAN;
    assert_null(track_alloc(3, t, x, y, z, NULL, NULL, NULL, 0, err, sizeof err));
    assert_non_null(strstr(err, "point 1"));
    x[1] = 0;
    assert_null(track_alloc(3, t, x, y, z, NULL, r, NULL, 0, err, sizeof err));
    assert_null(track_alloc(3, t, NULL, y, z, NULL, NULL, NULL, 0, err, sizeof err));
    track_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_straight_line_exact),
        cmocka_unit_test(test_turn_accuracy),
        cmocka_unit_test(test_heading_attitude),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
