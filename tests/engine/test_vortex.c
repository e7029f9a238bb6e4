/* test_vortex.c — Vatistas core, core growth, strength, Biot-Savart segments. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>

#include "engine/vortex.h"

static void near_rel(double got, double want, double rel)
{
    if (!(fabs(got - want) <= rel * fabs(want))) fail_msg("got %.12g, want %.12g (rel tol %g)", got, want, rel);
}

/* n = 1 is the Scully vortex v = Gamma r / (2 pi (rc^2 + r^2)). */
static void test_scully(void **state)
{
    (void)state;
    const double g = 0.016965, rc = 0.0123;
    const double rs[] = {0.0004, 0.0123, 0.031, 0.77};
    for (int k = 0; k < 4; k++) {
        double r = rs[k];
        near_rel(vortex_vatistas(g, r, rc, 1.0), g * r / (2.0 * M_PI * (rc * rc + r * r)), 1e-14);
    }
}

/* Large n tends to the Rankine vortex: solid body inside, potential outside. */
static void test_rankine(void **state)
{
    (void)state;
    const double g = 0.02, rc = 0.01;
    near_rel(vortex_vatistas(g, 0.9 * rc, rc, 200.0), g * 0.9 * rc / (2.0 * M_PI * rc * rc), 1e-6);
    near_rel(vortex_vatistas(g, 0.5 * rc, rc, 200.0), g * 0.5 / (2.0 * M_PI * rc), 1e-12);
    near_rel(vortex_vatistas(g, 1.1 * rc, rc, 200.0), g / (2.0 * M_PI * 1.1 * rc), 1e-6);
    near_rel(vortex_vatistas(g, 3.0 * rc, rc, 200.0), g / (2.0 * M_PI * 3.0 * rc), 1e-12);
    /* n = 2: peak Gamma / (2 sqrt(2) pi rc) at r = rc (Bagai-Leishman) */
    double vp = vortex_vatistas(g, rc, rc, 2.0);
    near_rel(vp, g / (2.0 * M_SQRT2 * M_PI * rc), 1e-14);
    assert_true(vp > vortex_vatistas(g, 0.98 * rc, rc, 2.0));
    assert_true(vp > vortex_vatistas(g, 1.02 * rc, rc, 2.0));
}

/* eq. 2.36 by hand: r0 = 0.005, Cv = 6.5e-5, phi = 2 pi:
 * rc = sqrt(2.5e-5 + 4 * 6.5e-5 * 6.283185) = sqrt(1.658628e-3) = 0.0407263 */
static void test_core_growth(void **state)
{
    (void)state;
    near_rel(vortex_core_radius(0.005, 6.5e-5, 2.0 * M_PI, 1), 0.04072626, 1e-6);
    near_rel(vortex_core_radius(0.005, 6.5e-5, 2.0 * M_PI, 0), 0.005, 0.0);
    near_rel(vortex_core_radius(0.0, 6.5e-5, 1.0, 1), sqrt(4.0 * 6.5e-5), 1e-14); /* Lamb-Oseen 2.35 */
    near_rel(vortex_core_radius(0.0, 0.0, 1.0, 0), VORTEX_RC_MIN, 0.0);
}

/* eq. 2.38: Gamma0 = 2 pi 0.0054 / 2 = 0.01696460; eq. 2.37 at psi_v = 60 deg
 * with gamma0 = 1.02, gamma1c = -0.03, gamma1s = 0.52:
 * 0.0169646 * (1.02 + 0.52 * 0.8660254 - 0.03 * 0.5) = 0.0246894 */
static void test_strength(void **state)
{
    (void)state;
    double g0 = vortex_nominal_strength(0.0054, 2);
    near_rel(g0, 0.016964600329384882, 1e-14);
    near_rel(vortex_strength(g0, 1.02, -0.03, 0.52, M_PI / 3.0),
             0.016964600329384882 * (1.02 + 0.52 * 0.8660254037844386 - 0.015), 1e-14);
}

/* A long straight segment tends to the 2-D vortex Gamma / (2 pi h); inside
 * the core, to eq. 2.34 with n = 2 at the perpendicular distance. */
static void test_long_segment(void **state)
{
    (void)state;
    const double g = 0.017, rc = 0.004;
    const double a[3] = {-500.0, 0.2, 0.1}, b[3] = {500.0, 0.2, 0.1};
    double v[3];
    const double hs[] = {0.3, 0.05, rc, 0.3 * rc};
    for (int k = 0; k < 4; k++) {
        double h = hs[k], p[3] = {0.37, 0.2 + h, 0.1};
        vortex_segment_velocity(a, b, g, rc, p, v);
        double want = vortex_vatistas(g, h, rc, 2.0); /* x-directed vortex: +z at +y */
        near_rel(v[2], want, 1e-5);
        assert_true(fabs(v[0]) < 1e-15 && fabs(v[1]) < 1e-12 * fabs(want));
        if (h > 10.0 * rc) near_rel(v[2], g / (2.0 * M_PI * h), 2e-4);
    }
}

/* Finite segment, point far outside the core: the inviscid law
 * v = Gamma / (4 pi h) (cos t1 - cos t2) (t the angles from the segment). */
static void test_finite_segment(void **state)
{
    (void)state;
    const double a[3] = {0.1, -0.2, 0.0}, b[3] = {0.7, 0.3, 0.05}, p[3] = {0.2, 0.4, -0.3};
    const double g = 0.0123, rc = 0.002;
    double v[3];
    vortex_segment_velocity(a, b, g, rc, p, v);
    double e[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double L = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    for (int i = 0; i < 3; i++) e[i] /= L;
    double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    double t = ap[0] * e[0] + ap[1] * e[1] + ap[2] * e[2];
    double foot[3] = {a[0] + t * e[0], a[1] + t * e[1], a[2] + t * e[2]};
    double hv[3] = {p[0] - foot[0], p[1] - foot[1], p[2] - foot[2]};
    double h = sqrt(hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2]);
    double c1 = t / sqrt(t * t + h * h), c2 = (t - L) / sqrt((t - L) * (t - L) + h * h);
    double mag = g / (4.0 * M_PI * h) * (c1 - c2);
    double dir[3] = {e[1] * hv[2] - e[2] * hv[1], e[2] * hv[0] - e[0] * hv[2], e[0] * hv[1] - e[1] * hv[0]};
    for (int i = 0; i < 3; i++) near_rel(v[i], mag * dir[i] / h, 1e-9);
    /* semi-infinite: half the 2-D value at the end's perpendicular plane */
    const double a2[3] = {0.0, 0.0, 0.0}, b2[3] = {1e5, 0.0, 0.0}, p2[3] = {0.0, 0.25, 0.0};
    vortex_segment_velocity(a2, b2, g, rc, p2, v);
    near_rel(v[2], 0.5 * g / (2.0 * M_PI * 0.25), 1e-6);
}

/* The SIMD chain kernel equals the sum of the scalar segment law; and a
 * clockwise ring (seen from above) of radius 0.9 induces Gamma/(2 a)
 * downward at its centre (polygon of 720 sides, error ~ (pi/720)^2). */
static void test_chain_kernel(void **state)
{
    (void)state;
    enum { NN = 23, NP = 19 }; /* 19 = vectors of 8, 4, 2 and a scalar tail */
    double x[NN], y[NN], z[NN], g4[NN], rc4[NN], px[NP], wz[NP] = {0}, l[NP];
    for (int k = 0; k < NN; k++) {
        double t = 0.21 * k;
        x[k] = 0.9 * cos(t) + 0.05 * t;
        y[k] = 0.9 * sin(-t);
        z[k] = -0.01 * t + 0.003;
        g4[k] = (0.017 + 0.002 * sin(t)) / (4.0 * M_PI);
        rc4[k] = pow(0.004 + 0.001 * t, 4.0);
    }
    for (int i = 0; i < NP; i++) px[i] = 0.2 + 0.045 * i;
    px[5] = x[3]; /* a point on the chain's projection */
    vortex_chain_wz_xaxis(NN, x, y, z, g4, rc4, NP, px, wz, l);
    /* every instruction set the CPU has gives the same sums */
    int nisa = 0;
    for (int isa = VORTEX_ISA_BASE; isa <= VORTEX_ISA_AVX512; isa++) {
        double wi[NP] = {0};
        if (vortex_chain_isa(isa, NN, x, y, z, g4, rc4, NP, px, wi, l) != 0) continue;
        nisa++;
        for (int i = 0; i < NP; i++) near_rel(wi[i], wz[i], 1e-12);
    }
    assert_true(nisa >= 1);
    print_message("chain kernel checked on %d instruction sets\n", nisa);
    for (int i = 0; i < NP; i++) {
        double sum = 0.0, p[3] = {px[i], 0.0, 0.0}, v[3];
        for (int k = 0; k + 1 < NN; k++) {
            double a[3] = {x[k], y[k], z[k]}, b[3] = {x[k + 1], y[k + 1], z[k + 1]};
            vortex_segment_velocity(a, b, 4.0 * M_PI * g4[k], pow(rc4[k], 0.25), p, v);
            sum += v[2];
        }
        near_rel(wz[i], sum, 1e-11);
    }
    enum { NR = 721 };
    static double rx[NR], ry[NR], rz[NR], rg[NR], rr4[NR];
    for (int k = 0; k < NR; k++) {
        double t = -2.0 * M_PI * k / (NR - 1); /* clockwise */
        rx[k] = 0.9 * cos(t);
        ry[k] = 0.9 * sin(t);
        rz[k] = 0.0;
        rg[k] = 0.02 / (4.0 * M_PI);
        rr4[k] = 1e-8;
    }
    double pc[4] = {0.0, 0.0, 0.0, 0.0}, wc[4] = {0}, lc[4];
    vortex_chain_wz_xaxis(NR, rx, ry, rz, rg, rr4, 4, pc, wc, lc);
    near_rel(wc[0], -0.02 / (2.0 * 0.9), 1e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scully),       cmocka_unit_test(test_rankine),      cmocka_unit_test(test_core_growth),
        cmocka_unit_test(test_strength),     cmocka_unit_test(test_long_segment), cmocka_unit_test(test_finite_segment),
        cmocka_unit_test(test_chain_kernel),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
