/*
 * test_fwh.c — retarded time, F1A kernels and resampling.
 *
 * - Eq. A.10 (closed-form emission time of a source moving at constant
 *   velocity past an observer at rest in the medium) against the Newton
 *   solver, and the engine's wind-tunnel delay fwh_delay against A.10 for an
 *   observer moving with the source.
 * - The compact F1A thickness and loading kernels against a numerical time
 *   derivative of the Formulation-1 forms
 *   4 pi p_T / (rho V) = d2/dt2 [1/(r (1-M_r))],
 *   4 pi p_L = (1/c) d/dt [l_r / (r (1-M_r))] + l_r / (r^2 (1-M_r)).
 * - The resampling stencil: exact on cubics, 4th-order convergent.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/fwh.h"

/* eq. A.10: source along x1 at speed U, observer at rest at x, time t. */
static double a10(double t, const double x[3], double U, double a0)
{
    double M = U / a0, b = 1.0 - M * M, s = x[0] - U * t;
    return t - M * s / (a0 * b) - sqrt(s * s + b * (x[1] * x[1] + x[2] * x[2])) / (a0 * b);
}

static void retarded_time_a10(void **state)
{
    (void)state;
    const double a0 = 340.3, ts[3] = {-0.37, 0.0, 1.91};
    const double xs[4][3] = {{120.0, 3.0, -2.0}, {-40.0, 17.5, 6.0}, {0.3, -0.2, 0.1}, {5.0, 80.0, -60.0}};
    const double Ms[3] = {0.0, 0.35, 0.82};
    double worst = 0.0;
    for (int im = 0; im < 3; im++)
        for (int ix = 0; ix < 4; ix++)
            for (int it = 0; it < 3; it++) {
                double U = Ms[im] * a0, v[3] = {U, 0, 0}, w[3] = {0, 0, 0}, y0[3] = {0, 0, 0};
                double ref = a10(ts[it], xs[ix], U, a0);
                double tau = fwh_emission_time_linear(ts[it], xs[ix], w, y0, v, a0);
                worst = fmax(worst, fabs(tau - ref));
                assert_true(fabs(tau - ref) < 1e-12 * (1.0 + fabs(ref)) * 10);
            }
    printf("   Newton vs eq. A.10: max |dtau| %.2e s\n", worst);
}

/* Observer moving with the source (wind tunnel): the delay depends on the
 * relative position only; A.10 applied at the reception point must agree. */
static void wind_tunnel_delay(void **state)
{
    (void)state;
    const double c = 1.0 / 0.62;
    const double ds[3][3] = {{3.1, 0.4, -1.2}, {-2.0, 2.5, 0.0}, {0.05, -0.02, 0.3}};
    double worst = 0.0;
    for (int k = 0; k < 3; k++) {
        /* medium at rest, source and observer at velocity V along x1 */
        double U = 0.164, u[3] = {-U, 0, 0};
        double g = fwh_delay(ds[k], u, c);
        double t = 0.77, X[3] = {ds[k][0] + U * t, ds[k][1], ds[k][2]}; /* observer at reception */
        double tau = a10(t, X, U, c);
        worst = fmax(worst, fabs((t - tau) - g));
        assert_true(fabs((t - tau) - g) < 1e-13 * (1 + g));
        /* and a general 3-D velocity against Newton */
        double V[3] = {0.11, -0.07, 0.05}, um[3] = {-V[0], -V[1], -V[2]}, y0[3] = {0, 0, 0};
        double gn = fwh_delay(ds[k], um, c);
        double tn = fwh_emission_time_linear(t, ds[k], V, y0, V, c);
        worst = fmax(worst, fabs((t - tn) - gn));
        assert_true(fabs((t - tn) - gn) < 1e-12 * (1 + gn));
    }
    double z[3] = {0, 0, 0}, d[3] = {3.0, 4.0, 12.0};
    assert_true(fabs(fwh_delay(d, z, 2.0) - 6.5) < 1e-14);
    printf("   wind-tunnel delay vs A.10 / Newton: max error %.2e\n", worst);
}

/* Kernels against numerical derivatives of Formulation 1 (medium at rest). */
static void kernels_vs_formulation1(void **state)
{
    (void)state;
    const int n = 4096;
    static double cs[4096], sn[4096], t[4096], q[4096], k1n[4096], k2n[4096], k1p[4096], k2p[4096], k1r[4096];
    for (int i = 0; i < n; i++) {
        cs[i] = cos(2 * M_PI * i / n);
        sn[i] = sin(2 * M_PI * i / n);
    }
    fwh_frame f = {{0.1, -0.05, 0.02}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.0};
    fwh_medium m = {{0, 0, 0}, 1.0 / 0.55};
    const double x[3] = {-2.7, 1.9, -1.4}, rho = 0.83, xi = 0.02, zeta = 0.01;
    fwh_kernel_out o = {t, q, k1n, k2n, k1p, k2p, k1r};
    fwh_kernel(&f, &m, x, rho, xi, zeta, cs, sn, n, 0.0, &o);
    /* Formulation 1 quantities on the same grid */
    static double F[4096], G[4096], Rr[4096];
    const double c = m.c;
    for (int i = 0; i < n; i++) {
        double p1 = rho * cs[i] - xi * sn[i], p2 = rho * sn[i] + xi * cs[i];
        double y[3] = {f.h[0] + p1, f.h[1] + p2, f.h[2] + zeta}, v[3] = {-p2, p1, 0};
        double R[3] = {x[0] - y[0], x[1] - y[1], x[2] - y[2]}, r = sqrt(R[0] * R[0] + R[1] * R[1] + R[2] * R[2]);
        double Mr = (v[0] * R[0] + v[1] * R[1] + v[2] * R[2]) / (r * c);
        F[i] = 1.0 / (r * (1 - Mr));
        Rr[i] = r;
        /* unit force on the fluid along e3: l_r = R3 / r */
        G[i] = (R[2] / r) / (r * (1 - Mr));
    }
    double worst_q = 0, worst_l = 0, scale_q = 0, scale_l = 0;
    for (int i = 2; i < n - 2; i++) {
        /* d/dt = (d tau/dt) d/dtau with dt/dtau from the reception times */
        double Fd_p = (F[i + 1] - F[i]) / (t[i + 1] - t[i]), Fd_m = (F[i] - F[i - 1]) / (t[i] - t[i - 1]);
        double Ftt = (Fd_p - Fd_m) / (0.5 * (t[i + 1] - t[i - 1]));
        double Gt = (G[i + 1] - G[i - 1]) / (t[i + 1] - t[i - 1]);
        double pq = Ftt / (4 * M_PI);
        double pl = (Gt / c + G[i] / Rr[i]) / (4 * M_PI);
        /* engine: p = dl/dtau . K1 + l . K2 with l = e3 constant: p = k2n */
        worst_q = fmax(worst_q, fabs(q[i] - pq));
        worst_l = fmax(worst_l, fabs(k2n[i] - pl));
        scale_q = fmax(scale_q, fabs(pq));
        scale_l = fmax(scale_l, fabs(pl));
    }
    printf("   thickness kernel vs d2/dt2: rel. error %.2e; loading kernel vs F1: rel. error %.2e\n", worst_q / scale_q,
           worst_l / scale_l);
    assert_true(worst_q / scale_q < 1e-4);
    assert_true(worst_l / scale_l < 1e-5);
}

/* Partial outputs (some arrays NULL, e.g. no reception times) give the same
 * values as the full call, with a moving medium and a tilted fast frame. */
static void kernel_partial_outputs(void **state)
{
    (void)state;
    enum { n = 700 };
    static double cs[n], sn[n], o[7][n], p[7][n];
    for (int i = 0; i < n; i++) {
        cs[i] = cos(2 * M_PI * i / n);
        sn[i] = sin(2 * M_PI * i / n);
    }
    const double a = 0.3;
    fwh_frame f = {{0.4, 0.1, -0.2}, {cos(a), 0, -sin(a)}, {0, 1, 0}, {sin(a), 0, cos(a)}, 3.7};
    fwh_medium m = {{0.15, 0.0, 0.02}, 1.0 / 0.6};
    const double x[3] = {2.1, -1.3, -0.9};
    fwh_kernel_out full = {o[0], o[1], o[2], o[3], o[4], o[5], o[6]};
    fwh_kernel(&f, &m, x, 0.21, 0.01, 0.003, cs, sn, n, 0.25, &full);
    const fwh_kernel_out parts[3] = {{NULL, p[1], NULL, NULL, NULL, NULL, NULL},
                                     {NULL, NULL, p[2], p[3], p[4], p[5], p[6]},
                                     {p[0], NULL, p[2], NULL, p[4], NULL, p[6]}};
    for (int c = 0; c < 3; c++) {
        for (int k = 0; k < 7; k++) memset(p[k], 0, sizeof p[k]);
        fwh_kernel(&f, &m, x, 0.21, 0.01, 0.003, cs, sn, n, 0.25, &parts[c]);
        double *const want[7] = {parts[c].t,   parts[c].q,   parts[c].k1n, parts[c].k2n,
                                 parts[c].k1p, parts[c].k2p, parts[c].k1r};
        for (int k = 0; k < 7; k++)
            if (want[k])
                for (int i = 0; i < n; i++) assert_true(fabs(p[k][i] - o[k][i]) <= 1e-12 * (1.0 + fabs(o[k][i])));
    }
}

static double fsig(double u) { return sin(u) + 0.3 * cos(3 * u + 0.4) + 0.1 * sin(7 * u); }

/* Non-uniform periodic nodes t_i = phi_i + 0.3 sin(phi_i) + 5 (monotone). */
static double resample_error(int n)
{
    static double t[8192], s[8192 + 3], out[700];
    static int idx[700];
    static double w[4 * 700];
    for (int i = 0; i < n; i++) {
        double ph = 2 * M_PI * i / n;
        t[i] = ph + 0.3 * sin(ph) + 5.0;
        s[i] = fsig(ph);
    }
    fwh_pad(s, n);
    const int nq = 700;
    memset(out, 0, sizeof out);
    fwh_stencil(t, n, 2 * M_PI, 0.0, 2 * M_PI / nq, nq, idx, w);
    fwh_apply(idx, w, nq, s, out);
    double err = 0;
    for (int k = 0; k < nq; k++) {
        /* invert t = phi + 0.3 sin phi + 5 (mod 2 pi) by Newton */
        double q = 2 * M_PI * k / nq, ph = q - 5.0;
        for (int it = 0; it < 50; it++) ph -= (ph + 0.3 * sin(ph) + 5.0 - q) / (1 + 0.3 * cos(ph));
        err = fmax(err, fabs(out[k] - fsig(ph)));
    }
    return err;
}

static void resampling_order(void **state)
{
    (void)state;
    double e1 = resample_error(256), e2 = resample_error(512), e3 = resample_error(1024);
    double o1 = log2(e1 / e2), o2 = log2(e2 / e3);
    printf("   resampling errors %.2e %.2e %.2e: observed order %.2f %.2f\n", e1, e2, e3, o1, o2);
    assert_true(o2 > 3.5);
    assert_true(e3 < 1e-7);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(retarded_time_a10),       cmocka_unit_test(wind_tunnel_delay),
        cmocka_unit_test(kernels_vs_formulation1), cmocka_unit_test(kernel_partial_outputs),
        cmocka_unit_test(resampling_order),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
