/* test_bvi.c — wake-induced section loads: an independent brute-force sum of
 * the Biot-Savart law over the Beddoes wake, linearity, symmetry, and the
 * physical trends (miss distance, compressibility, unsteady lag). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/bvi.h"
#include "engine/trim.h"
#include "engine/vortex.h"
#include "engine/wake.h"

enum { NS = 24, NSMAX = 64 };

/* OLS baseline (Table 5.2; dependent parameters of the order of Table 5.6). */
static const bvi_input ols = {.mu = 0.164,
                              .mach_hover = 0.620,
                              .ct = 0.0054,
                              .lambda = 0.0135,
                              .alpha_tpp = 0.0177293472616732, /* eq. 2.19 inverse */
                              .A = 0.85,
                              .B = -1.2,
                              .C = 1.0,
                              .D = 0.8,
                              .rr = 0.95,
                              .r0 = 0.005,
                              .Cv = 6.5e-5,
                              .gamma0 = 1.0,
                              .wake_contraction = 1,
                              .core_growth = 1};

static void sections(int ns, double *r, double *c)
{
    for (int i = 0; i < ns; i++) {
        r[i] = 0.2 + 0.8 * (i + 0.5) / ns;
        c[i] = 0.1039 / 0.957;
    }
}

static bvi_workspace *make(int blades, int ns, int nazi, int revs)
{
    double r[NSMAX], c[NSMAX];
    char err[160] = "";
    sections(ns, r, c);
    bvi_workspace *ws = bvi_alloc(blades, ns, r, c, nazi, revs, err, sizeof err);
    if (!ws) fail_msg("bvi_alloc: %s", err);
    return ws;
}

static double *run(bvi_workspace *ws, const bvi_input *in, int blades, int ns, int nazi)
{
    double *dL = malloc(sizeof(double) * (size_t)blades * nazi * ns);
    char err[160] = "";
    assert_non_null(dL);
    if (bvi_section_loads(ws, in, dL, err, sizeof err) != 0) fail_msg("bvi_section_loads: %s", err);
    return dL;
}

/* largest peak-to-peak over the sections of blade 0 */
static double ptp(const double *dL, int ns, int nazi)
{
    double best = 0.0;
    for (int i = 0; i < ns; i++) {
        double lo = 1e300, hi = -1e300;
        for (int j = 0; j < nazi; j++) {
            double v = dL[(size_t)j * ns + i];
            lo = v < lo ? v : lo;
            hi = v > hi ? v : hi;
        }
        best = hi - lo > best ? hi - lo : best;
    }
    return best;
}

/* Node ages (in azimuth steps) as bvi.h documents them: step q for the first
 * revolution of age, 2q in the second, 4q beyond, last node at revs. */
static int ages_rule(int q, int nazi, int revs, int coarsen, int *ages)
{
    int k = 0, a = 0;
    while (a < revs * nazi) {
        ages[k++] = a;
        a += q * (!coarsen ? 1 : a < nazi ? 1 : a < 2 * nazi ? 2 : 4);
    }
    ages[k++] = revs * nazi;
    return k;
}

/* Independent sum at blade kb, time j, section radius r: wake nodes from
 * wake_position at the ages above, node strengths from eq. 2.37, segment
 * strength the mean of its nodes, core at mid-age, own-blade segments
 * younger than the near wake (30 deg) left out. */
static double brute_w(const bvi_input *in, int blades, int nazi, int revs, int q, int coarsen, int kb, int j, double r)
{
    wake_params wp = bvi_wake_params(in);
    wake_model w;
    assert_int_equal(wake_init(&w, &wp, NULL, 0), 0);
    double psi = 2.0 * M_PI * j / nazi + 2.0 * M_PI * kb / blades;
    double p[3] = {r * cos(psi), r * sin(psi), 0.0};
    static int ages[4096];
    int nodes = ages_rule(q, nazi, revs, coarsen, ages);
    double dpsi = 2.0 * M_PI / nazi, near = 30.0 * M_PI / 180.0 - 1e-9;
    double g0 = vortex_nominal_strength(in->ct, blades), sum = 0.0;
    for (int m = 0; m < blades; m++) {
        double psib = 2.0 * M_PI * j / nazi + 2.0 * M_PI * m / blades;
        for (int k = 0; k + 1 < nodes; k++) {
            double fa = ages[k] * dpsi, fb = ages[k + 1] * dpsi;
            if (m == kb && fa < near) continue;
            double a[3], b[3], v[3];
            double pa = psib - fa, pb = psib - fb;
            wake_position(&w, pa, fa, a, a + 1, a + 2);
            wake_position(&w, pb, fb, b, b + 1, b + 2);
            double g = 0.5 * (vortex_strength(g0, in->gamma0, in->gamma1c, in->gamma1s, pa) +
                              vortex_strength(g0, in->gamma0, in->gamma1c, in->gamma1s, pb));
            double rc = vortex_core_radius(in->r0, in->Cv, 0.5 * (fa + fb), in->core_growth);
            vortex_segment_velocity(a, b, g, rc, p, v);
            sum += v[2];
        }
    }
    return sum;
}

static void check_brute(int blades, int nazi, int coarsen, const bvi_input *in)
{
    const int ns = 9, revs = 3, q = 3;
    bvi_workspace *ws = make(blades, ns, nazi, revs);
    int ages[4096];
    assert_int_equal(bvi_set_wake_step(ws, 360.0 / nazi * q, NULL, 0), 0);
    assert_int_equal(bvi_set_wake_coarsening(ws, coarsen, NULL, 0), 0);
    assert_int_equal(bvi_wake_nodes(ws), ages_rule(q, nazi, revs, coarsen, ages));
    double *dL = run(ws, in, blades, ns, nazi);
    const double *w = bvi_last_velocity(ws);
    assert_non_null(w);
    double r[NSMAX], c[NSMAX];
    sections(ns, r, c);
    const int js[] = {0, 7, nazi / 4 + 1, nazi / 2 + 3, nazi - 1};
    for (int kb = 0; kb < blades; kb++)
        for (int a = 0; a < 5; a++)
            for (int i = 0; i < ns; i += 4) {
                int j = js[a];
                double want = brute_w(in, blades, nazi, revs, q, coarsen, kb, j, r[i]);
                double got = w[((size_t)kb * nazi + j) * ns + i];
                if (!(fabs(got - want) <= 1e-11))
                    fail_msg("b %d blade %d j %d i %d: %.15g vs %.15g", blades, kb, j, i, got, want);
                /* quasi-steady lift: 1/2 U_T^2 c 2 pi (w / U_T) */
                double psi = 2.0 * M_PI * j / nazi + 2.0 * M_PI * kb / blades;
                double ut = r[i] + in->mu * sin(psi);
                double lift = 0.5 * ut * ut * c[i] * 2.0 * M_PI * want / fabs(ut);
                assert_true(fabs(dL[((size_t)kb * nazi + j) * ns + i] - lift) <= 1e-11);
            }
    free(dL);
    bvi_free(ws);
}

/* The velocity equals the brute-force sum: the fast path (nazi a multiple of
 * b: blades by symmetry) and the general one (b = 3, nazi = 100). */
static void test_brute_force(void **state)
{
    (void)state;
    bvi_input in = ols;
    in.gamma1s = 0.4;
    in.gamma1c = -0.05;
    check_brute(2, 72, 1, &in);
    check_brute(3, 100, 1, &in);
    check_brute(2, 72, 0, &in);
    in.core_growth = 0;
    in.wake_contraction = 0;
    check_brute(2, 60, 1, &in);
}

/* dL is linear in the vortex strength (gamma0, gamma1s superpose). */
static void test_linear(void **state)
{
    (void)state;
    const int nazi = 180;
    bvi_workspace *ws = make(2, NS, nazi, 3);
    bvi_input in = ols;
    in.unsteady_aero = in.compressibility = 1;
    double *d1 = run(ws, &in, 2, NS, nazi);
    in.gamma0 = 1.7;
    double *d2 = run(ws, &in, 2, NS, nazi);
    in.gamma0 = 0.0;
    in.gamma1s = 0.45;
    double *d3 = run(ws, &in, 2, NS, nazi);
    in.gamma0 = 1.0;
    double *d4 = run(ws, &in, 2, NS, nazi);
    double scale = ptp(d1, NS, nazi);
    assert_true(scale > 0.01);
    for (int k = 0; k < 2 * nazi * NS; k++) {
        assert_true(fabs(d2[k] - 1.7 * d1[k]) <= 1e-12 * scale);
        assert_true(fabs(d4[k] - d1[k] - d3[k]) <= 1e-12 * scale);
    }
    free(d1), free(d2), free(d3), free(d4);
    bvi_free(ws);
}

/* Hover, gamma1 = 0, B = 0: the loads are the same at every azimuth and on
 * every blade (axisymmetric wake), also with the unsteady response. */
static void test_hover_symmetry(void **state)
{
    (void)state;
    const int nazi = 120;
    bvi_workspace *ws = make(2, NS, nazi, 4);
    bvi_input in = ols;
    in.mu = 0.0;
    in.B = 0.0;
    in.alpha_tpp = 0.0;
    for (int u = 0; u < 2; u++) {
        in.unsteady_aero = u;
        in.compressibility = u;
        double *d = run(ws, &in, 2, NS, nazi);
        double mag = 0.0;
        for (int i = 0; i < NS; i++) mag = fabs(d[i]) > mag ? fabs(d[i]) : mag;
        assert_true(mag > 1e-3); /* the wake's downwash is there */
        for (int k = 0; k < 2 * nazi; k++)
            for (int i = 0; i < NS; i++) assert_true(fabs(d[(size_t)k * NS + i] - d[i]) <= 1e-12 * mag);
        /* and it is a downwash (negative lift) inside the wake */
        assert_true(d[NS / 2] < 0.0);
        free(d);
    }
    bvi_free(ws);
}

/* The closer the wake to the disk, the stronger the interactions. With the
 * wake below the disk: peak-to-peak rises as lambda falls (alpha from the
 * inverse of eq. 2.19) and as the mean-inflow factor C falls. */
static void test_miss_distance(void **state)
{
    (void)state;
    const int nazi = 360;
    bvi_workspace *ws = make(2, NS, nazi, 4);
    bvi_input in = ols;
    const double lams[] = {0.03, 0.025, 0.02, 0.015, 0.0125};
    double prev = 0.0;
    for (int k = 0; k < 5; k++) {
        assert_int_equal(trim_alpha_from_inflow(lams[k], in.mu, in.ct, &in.alpha_tpp, NULL, 0), 0);
        double *d = run(ws, &in, 2, NS, nazi);
        double p = ptp(d, NS, nazi);
        print_message("lambda %.4f: ptp %.5f\n", lams[k], p);
        assert_true(p > 1.05 * prev);
        prev = p;
        free(d);
    }
    in = ols;
    const double cs[] = {2.0, 1.6, 1.2, 0.8};
    prev = 0.0;
    for (int k = 0; k < 4; k++) {
        in.C = cs[k];
        double *d = run(ws, &in, 2, NS, nazi);
        double p = ptp(d, NS, nazi);
        print_message("C %.1f: ptp %.5f\n", cs[k], p);
        assert_true(p > 1.05 * prev);
        prev = p;
        free(d);
    }
    bvi_free(ws);
}

/* Compressibility: without it M_H does not enter; with it the loads grow,
 * and grow more at higher advancing-tip Mach number M_AT = M_H (1 + mu). */
static void test_compressibility(void **state)
{
    (void)state;
    const int nazi = 180;
    bvi_workspace *ws = make(2, NS, nazi, 3);
    bvi_input in = ols;
    double *d0 = run(ws, &in, 2, NS, nazi);
    in.mach_hover = 0.5;
    double *d1 = run(ws, &in, 2, NS, nazi);
    for (int k = 0; k < 2 * nazi * NS; k++) assert_true(d0[k] == d1[k]);
    double p0 = ptp(d0, NS, nazi), prev = 1.0;
    const double mh[] = {0.45, 0.55, 0.62, 0.70};
    in.compressibility = 1;
    for (int k = 0; k < 4; k++) {
        in.mach_hover = mh[k];
        double *d = run(ws, &in, 2, NS, nazi);
        double ratio = ptp(d, NS, nazi) / p0, mat = mh[k] * (1.0 + in.mu);
        print_message("M_AT %.3f: ptp ratio %.4f\n", mat, ratio);
        assert_true(ratio > prev);
        assert_true(ratio < 1.0 / sqrt(1.0 - mat * mat)); /* PG bound at the advancing tip */
        prev = ratio;
        free(d);
    }
    free(d0), free(d1);
    bvi_free(ws);
}

/* The unsteady (Wagner) response lowers the sharp advancing-side pulse and
 * delays its peak (0.5 deg steps, section r = 0.917). */
static void test_unsteady(void **state)
{
    (void)state;
    const int nazi = 720, i = 21;
    bvi_workspace *ws = make(2, NS, nazi, 4);
    bvi_input in = ols;
    double peak[2];
    int at[2];
    for (int u = 0; u < 2; u++) {
        in.unsteady_aero = u;
        double *d = run(ws, &in, 2, NS, nazi);
        peak[u] = -1e300;
        for (int j = nazi * 30 / 360; j < nazi * 110 / 360; j++)
            if (d[(size_t)j * NS + i] > peak[u]) {
                peak[u] = d[(size_t)j * NS + i];
                at[u] = j;
            }
        free(d);
    }
    print_message("peak %.5f at %.1f deg (quasi-steady), %.5f at %.1f deg (indicial)\n", peak[0], at[0] * 0.5, peak[1],
                  at[1] * 0.5);
    assert_true(peak[1] < 0.8 * peak[0]);
    assert_true(at[1] > at[0]);
    assert_true(at[1] - at[0] <= 10); /* a lag of a few degrees, not a different event */
    bvi_free(ws);
}

/* Reversed flow (mu = 0.45; U_T = r + mu sin psi < 0 inboard on the
 * retreating side): finite, bounded loads, vanishing where U_T = 0. */
static void test_reversed_flow(void **state)
{
    (void)state;
    const int ns = 5, nazi = 360;
    double r[5] = {0.05, 0.1, 0.3, 0.45, 0.9}, c[5] = {0.1, 0.1, 0.1, 0.1, 0.1};
    bvi_workspace *ws = bvi_alloc(2, ns, r, c, nazi, 3, NULL, 0);
    assert_non_null(ws);
    bvi_input in = ols;
    in.mu = 0.45;
    in.alpha_tpp = -0.1;
    double dL[2 * 360 * 5];
    for (int u = 0; u < 2; u++) {
        in.unsteady_aero = u;
        in.compressibility = u;
        assert_int_equal(bvi_section_loads(ws, &in, dL, NULL, 0), 0);
        for (int k = 0; k < 2 * nazi * ns; k++) assert_true(isfinite(dL[k]) && fabs(dL[k]) < 0.1);
        /* r = 0.45 at psi = 270 deg: U_T = 0, so no lift */
        assert_true(fabs(dL[270 * ns + 3]) < 1e-3 * ptp(dL, ns, nazi) + 1e-12);
    }
    bvi_free(ws);
}

/* The default wake (5 deg, coarsened with age) against a uniform 1 deg reference. */
static void test_step_accuracy(void **state)
{
    (void)state;
    const int nazi = 360;
    bvi_workspace *ws = make(2, NS, nazi, 4);
    double *d5 = run(ws, &ols, 2, NS, nazi);
    assert_int_equal(bvi_set_wake_step(ws, 1.0, NULL, 0), 0);
    assert_int_equal(bvi_set_wake_coarsening(ws, 0, NULL, 0), 0);
    double *d1 = run(ws, &ols, 2, NS, nazi);
    double p1 = ptp(d1, NS, nazi), p5 = ptp(d5, NS, nazi), dmax = 0.0;
    for (int k = 0; k < nazi * NS; k++) dmax = fabs(d5[k] - d1[k]) > dmax ? fabs(d5[k] - d1[k]) : dmax;
    print_message("ptp 5 deg %.5f, 1 deg %.5f; max difference %.2f%% of ptp\n", p5, p1, 100.0 * dmax / p1);
    assert_true(fabs(p5 - p1) < 0.02 * p1);
    assert_true(dmax < 0.05 * p1);
    free(d5), free(d1);
    bvi_free(ws);
}

/* Tip-vortex geometry for display equals the wake model. */
static void test_tip_vortex(void **state)
{
    (void)state;
    bvi_workspace *ws = make(2, NS, 360, 4);
    int nodes = bvi_wake_nodes(ws);
    assert_int_equal(nodes, 72 + 36 + 2 * 18 + 1); /* 5, 10, 20 deg segments */
    double *buf = malloc(sizeof(double) * 5 * 2 * nodes);
    double *x = buf, *y = x + 2 * nodes, *z = y + 2 * nodes, *rc = z + 2 * nodes, *age = rc + 2 * nodes;
    assert_int_equal(bvi_tip_vortex(ws, &ols, 0.4, x, y, z, rc, age, NULL, 0), 0);
    wake_params wp = {.mu = ols.mu,
                      .ct = ols.ct,
                      .alpha_tpp = ols.alpha_tpp,
                      .A = ols.A,
                      .B = ols.B,
                      .C = ols.C,
                      .D = ols.D,
                      .rr = ols.rr,
                      .contraction = 1};
    wake_model w;
    assert_int_equal(wake_init(&w, &wp, NULL, 0), 0);
    for (int k = 0; k < 2; k++)
        for (int m = 0; m < nodes; m += 7) {
            double deg = m <= 72 ? 5.0 * m : m <= 108 ? 360.0 + 10.0 * (m - 72) : 720.0 + 20.0 * (m - 108);
            double phi = deg * M_PI / 180.0, px, py, pz;
            wake_position(&w, 0.4 + M_PI * k - phi, phi, &px, &py, &pz);
            size_t o = (size_t)k * nodes + m;
            assert_true(fabs(x[o] - px) < 1e-14 && fabs(y[o] - py) < 1e-14 && fabs(z[o] - pz) < 1e-14);
            assert_true(fabs(age[o] - phi) < 1e-14);
            assert_true(fabs(rc[o] - sqrt(0.005 * 0.005 + 4.0 * 6.5e-5 * phi)) < 1e-15);
        }
    /* blade 0's vortex starts at its tip */
    assert_true(fabs(x[0] - 0.95 * cos(0.4)) < 1e-15 && fabs(z[0]) < 1e-15);
    free(buf);
    bvi_free(ws);
}

static void test_errors(void **state)
{
    (void)state;
    char err[160];
    double r[2] = {0.5, 0.9}, c[2] = {0.1, 0.1}, bad[2] = {0.5, 2.0};
    assert_null(bvi_alloc(0, 2, r, c, 360, 4, err, sizeof err));
    assert_non_null(strstr(err, "blades"));
    assert_null(bvi_alloc(2, 0, r, c, 360, 4, err, sizeof err));
    assert_null(bvi_alloc(2, 2, bad, c, 360, 4, err, sizeof err));
    assert_non_null(strstr(err, "radius"));
    assert_null(bvi_alloc(2, 2, r, bad, 360, 4, err, sizeof err));
    assert_non_null(strstr(err, "chord"));
    assert_null(bvi_alloc(2, 2, r, c, 4, 4, err, sizeof err));
    assert_null(bvi_alloc(2, 2, r, c, 360, 99, err, sizeof err));
    bvi_workspace *ws = bvi_alloc(2, 2, r, c, 36, 0, err, sizeof err);
    assert_non_null(ws);
    assert_null(bvi_last_velocity(ws));
    assert_true(bvi_set_wake_step(ws, 0.0, err, sizeof err) < 0);
    assert_true(bvi_set_near_wake(ws, -1.0, err, sizeof err) < 0);
    double dL[2 * 36 * 2];
    bvi_input in = ols;
    in.rr = 0.0;
    assert_true(bvi_section_loads(ws, &in, dL, err, sizeof err) < 0);
    assert_non_null(strstr(err, "rr"));
    in = ols;
    in.mach_hover = 0.0;
    assert_true(bvi_section_loads(ws, &in, dL, err, sizeof err) < 0);
    assert_non_null(strstr(err, "mach_hover"));
    in = ols;
    in.gamma0 = NAN;
    assert_true(bvi_section_loads(ws, &in, dL, err, sizeof err) < 0);
    assert_true(bvi_section_loads(ws, &ols, NULL, err, sizeof err) < 0);
    assert_null(bvi_last_velocity(ws));
    assert_int_equal(bvi_section_loads(ws, &ols, dL, err, sizeof err), 0);
    assert_non_null(bvi_last_velocity(ws));
    bvi_free(ws);
    bvi_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_brute_force),     cmocka_unit_test(test_linear),
        cmocka_unit_test(test_hover_symmetry),  cmocka_unit_test(test_miss_distance),
        cmocka_unit_test(test_compressibility), cmocka_unit_test(test_unsteady),
        cmocka_unit_test(test_reversed_flow),   cmocka_unit_test(test_step_accuracy),
        cmocka_unit_test(test_tip_vortex),      cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
