/*
 * test_engine.c — the evaluation pipeline's caches and the accessors.
 *
 * - Caches: an evaluation on a workspace that has already seen the
 *   condition (geometry cache, loading basis, tail rotor cache) equals a
 *   fresh workspace's first evaluation of the same parameters, for new wake,
 *   loading and tail-rotor parameters and with the ground image.
 * - engine_section_loads: the steady loading's C_n M^2 integrates to the
 *   thrust C_T rho A (Omega R)^2; the bvi part is linear in gamma0 (the
 *   wake-induced chain is linear in the vortex strength).
 * - The wake-induced loads' azimuth resolution (bvi_effect.c computes them
 *   at half the engine's steps and resamples): the bvi component at the
 *   default 1024 steps (512 for the wake loads) against 2048 (1024).
 * - engine_tip_vortex: the vortex starts at the blade tip at age 0, at
 *   radius rr R, in the rotor plane, with core radius r0 R; ages increase.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"

static engine_rotor ols(void)
{
    engine_rotor r = ols_blade();
    r.cd0 = 0.008;
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 5.2, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    return r;
}

static const engine_condition base = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

enum { NOBS = 4, NS = 512 };

static engine_workspace *make_ws(void)
{
    engine_rotor r = ols();
    engine_observer obs[NOBS] = {dir(3.25, 150, 45), dir(3.25, 120, 0), dir(3.25, 180, 30), dir(5.0, 60, 20)};
    engine_options o = {0};
    o.samples = NS;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, NOBS, &o, err, sizeof err);
    if (!ws) fail_msg("alloc: %s", err);
    return ws;
}

static double max_rel_diff(const engine_result *a, const engine_result *b)
{
    double worst = 0.0;
    for (int i = 0; i < NOBS; i++) {
        const double *p = a->pressure_pa + (size_t)i * NS, *q = b->pressure_pa + (size_t)i * NS;
        double lo = p[0], hi = p[0], d = 0.0;
        for (int k = 0; k < NS; k++) {
            lo = fmin(lo, p[k]);
            hi = fmax(hi, p[k]);
            d = fmax(d, fabs(p[k] - q[k]));
        }
        worst = fmax(worst, d / (hi - lo));
    }
    return worst;
}

/* Warm evaluations (caches filled at the condition) equal cold ones. */
static void caches_equal_fresh(void **state)
{
    (void)state;
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    for (int e = 0; e < ne; e++) fx[e] = 1;
    const int it = effects_param_index("tail_rotor.thrust_ratio");
    char err[256];
    engine_workspace *warm = make_ws();
    engine_result rw, rc;
    double worst = 0.0;
    for (int trial = 0; trial < 4; trial++) {
        /* new dependent parameters at the same condition */
        p[EFFECTS_P_A] = 0.85 + 0.05 * trial;
        p[EFFECTS_P_C] = 0.1 * trial;
        p[EFFECTS_P_GAMMA0] = 0.8 + 0.1 * trial;
        p[EFFECTS_P_TNS(1)] = 0.02 * trial;
        p[EFFECTS_P_DNC(2)] = -0.01 * trial;
        p[it] = 0.05 + 0.02 * (trial / 2); /* tail thrust changes every other trial */
        assert_int_equal(engine_evaluate(warm, &base, p, fx, &rw, err, sizeof err), 0);
        engine_workspace *cold = make_ws();
        assert_int_equal(engine_evaluate(cold, &base, p, fx, &rc, err, sizeof err), 0);
        double d = max_rel_diff(&rw, &rc);
        worst = fmax(worst, d);
        assert_true(d < 1e-9);
        for (int c = 0; c < ENGINE_NCOMP; c++)
            assert_true((rw.component_pa[c] == NULL) == (rc.component_pa[c] == NULL));
        engine_workspace_free(cold);
    }
    printf("   warm (cached geometry, basis, tail) vs fresh workspace: max |dp| / p2p %.2e\n", worst);
    engine_workspace_free(warm);
    free(p);
    free(fx);
}

/* Steady loading: sum over blades, strips and the azimuth mean of
 * C_n M^2 (1/2 rho a0^2 c) dr = C_T rho pi R^2 (Omega R)^2 T0. */
/* engine_loading_basis: repeated calls return the same basis, also across
 * evaluations that switch the ground image on and off in between. */
static void basis_repeat(void **state)
{
    (void)state;
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1), *fg = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    memcpy(fg, fx, (size_t)ne);
    fg[EFFECTS_GROUND_REFLECTION] = 1;
    char err[256];
    engine_workspace *ws = make_ws(), *ref = make_ws();
    const double *b0, *b1, *b2;
    int nb;
    engine_result res;
    assert_int_equal(engine_loading_basis(ref, &base, p, fx, &b0, &nb, err, sizeof err), 0);
    assert_int_equal(engine_evaluate(ws, &base, p, fx, &res, err, sizeof err), 0);
    assert_int_equal(engine_loading_basis(ws, &base, p, fx, &b1, &nb, err, sizeof err), 0);
    const size_t m = (size_t)nb * NOBS * NS;
    double *keep = malloc(sizeof(double) * m);
    memcpy(keep, b1, sizeof(double) * m);
    for (int k = 0; k < 3; k++)
        assert_int_equal(engine_evaluate(ws, &base, p, k == 1 ? fg : fx, &res, err, sizeof err), 0);
    assert_int_equal(engine_loading_basis(ws, &base, p, fx, &b2, &nb, err, sizeof err), 0);
    double d = 0.0, big = 0.0;
    for (size_t k = 0; k < m; k++) {
        d = fmax(d, fabs(b2[k] - keep[k]));
        d = fmax(d, fabs(b2[k] - b0[k]));
        big = fmax(big, fabs(keep[k]));
    }
    assert_true(big > 0.0 && d <= 1e-12 * big);
    free(keep);
    engine_workspace_free(ws);
    engine_workspace_free(ref);
    free(p);
    free(fx);
    free(fg);
}

static void section_loads_thrust(void **state)
{
    (void)state;
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    memset(fx, 0, (size_t)ne);
    fx[EFFECTS_LOADING] = 1;
    for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) p[j] = 0.0;
    p[EFFECTS_P_T0] = 1.0;
    p[EFFECTS_P_TNC(1)] = 0.3; /* a first harmonic averages out over the revolution */
    char err[256];
    engine_workspace *ws = make_ws();
    int nsec, nazi;
    const double *r, *cn;
    assert_true(engine_section_loads(ws, &nsec, &nazi, &r, &cn, err, sizeof err) < 0); /* before any evaluation */
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &base, p, fx, &res, err, sizeof err), 0);
    assert_int_equal(engine_section_loads(ws, &nsec, &nazi, &r, &cn, err, sizeof err), 0);
    assert_true(nsec > 4 && nazi >= NS);
    for (int i = 1; i < nsec; i++) assert_true(r[i] > r[i - 1]);
    assert_true(r[0] > 0.2 && r[nsec - 1] < 1.0);
    const engine_rotor ro = ols();
    const double R = ro.radius_m, a0 = base.sound_speed_m_s, omr = base.mach_hover * a0;
    /* strip widths: Gauss-Legendre on [root, 1] reproduce the linear load's
     * integral; recover them from the triangular distribution instead:
     * the thrust is b * mean_psi sum_s N'_s dr_s. Use the trapezoid over the
     * (smooth, linear in r) load on [root, 1] extended to the ends. */
    double T = 0.0;
    for (int j = 0; j < nazi; j++) {
        /* N' is linear in r (triangular weight): integrate the line through
         * the strips exactly over [root_cutout, 1] */
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (int i = 0; i < nsec; i++) {
            double y = cn[(size_t)j * nsec + i] * 0.5 * base.density_kg_m3 * a0 * a0 * ro.chord_m;
            sx += r[i];
            sy += y;
            sxx += r[i] * r[i];
            sxy += r[i] * y;
        }
        double slope = (nsec * sxy - sx * sy) / (nsec * sxx - sx * sx), icpt = (sy - slope * sx) / nsec;
        double a = ro.root_cutout;
        T += ro.blades * R * (icpt * (1.0 - a) + 0.5 * slope * (1.0 - a * a)) / nazi;
    }
    double ref = base.ct * base.density_kg_m3 * M_PI * R * R * omr * omr;
    printf("   thrust from C_n M^2: %.6f N, C_T rho A (Omega R)^2 = %.6f N\n", T, ref);
    assert_true(fabs(T - ref) < 1e-6 * ref);
    /* the triangular load vanishes at the hub: N'(r) proportional to r */
    {
        double y0 = cn[0], y1 = cn[nsec - 1];
        assert_true(fabs(y1 / y0 - r[nsec - 1] / r[0]) < 1e-9 * (r[nsec - 1] / r[0]));
    }
    /* C_n M^2 of the OLS baseline's steady loading, order of magnitude:
     * thrust per blade ~ 2 pi C_T / b ... peaks well below 1 */
    double peak = 0.0;
    for (int k = 0; k < nsec * nazi; k++) peak = fmax(peak, fabs(cn[k]));
    assert_true(peak > 0.01 && peak < 1.0);
    /* bvi on, loading off: linear in gamma0 */
    memset(fx, 0, (size_t)ne);
    fx[EFFECTS_BVI] = 1;
    fx[EFFECTS_WAKE_CONTRACTION] = fx[EFFECTS_CORE_GROWTH] = 1;
    p[EFFECTS_P_GAMMA0] = 1.0;
    assert_int_equal(engine_evaluate(ws, &base, p, fx, &res, err, sizeof err), 0);
    assert_int_equal(engine_section_loads(ws, &nsec, &nazi, &r, &cn, err, sizeof err), 0);
    double *c1 = malloc(sizeof(double) * (size_t)nsec * nazi);
    memcpy(c1, cn, sizeof(double) * (size_t)nsec * nazi);
    p[EFFECTS_P_GAMMA0] = 2.0;
    assert_int_equal(engine_evaluate(ws, &base, p, fx, &res, err, sizeof err), 0);
    assert_int_equal(engine_section_loads(ws, &nsec, &nazi, &r, &cn, err, sizeof err), 0);
    double big = 0.0, dev = 0.0;
    for (int k = 0; k < nsec * nazi; k++) {
        big = fmax(big, fabs(c1[k]));
        dev = fmax(dev, fabs(cn[k] - 2.0 * c1[k]));
    }
    printf("   bvi C_n M^2: peak %.4f, linearity in gamma0 %.1e\n", big, dev / big);
    assert_true(big > 1e-4);
    assert_true(dev < 1e-9 * big);
    free(c1);
    engine_workspace_free(ws);
    free(p);
    free(fx);
}

/* bvi component: default azimuth steps (wake loads at 512) vs twice as many. */
static void bvi_resolution(void **state)
{
    (void)state;
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    memset(fx, 0, (size_t)ne);
    fx[EFFECTS_BVI] = fx[EFFECTS_WAKE_CONTRACTION] = fx[EFFECTS_CORE_GROWTH] = fx[EFFECTS_UNSTEADY_AERO] =
        fx[EFFECTS_COMPRESSIBILITY] = 1;
    engine_rotor r = ols();
    engine_observer obs[NOBS] = {dir(3.25, 150, 45), dir(3.25, 120, 0), dir(3.25, 180, 30), dir(5.0, 60, 20)};
    char err[256];
    engine_result res[2];
    engine_workspace *ws[2];
    const int steps[2] = {0, 2048};
    for (int k = 0; k < 2; k++) {
        engine_options o = {0};
        o.samples = 1024;
        o.azimuth_steps = steps[k];
        ws[k] = engine_workspace_alloc(&r, obs, NOBS, &o, err, sizeof err);
        assert_non_null(ws[k]);
        assert_int_equal(engine_evaluate(ws[k], &base, p, fx, &res[k], err, sizeof err), 0);
    }
    double worst = 0.0, wdb = 0.0;
    for (int i = 0; i < NOBS; i++) {
        const double *a = res[0].component_pa[ENGINE_COMP_BVI] + (size_t)i * 1024;
        const double *b = res[1].component_pa[ENGINE_COMP_BVI] + (size_t)i * 1024;
        double lo = a[0], hi = a[0], d = 0.0;
        for (int k = 0; k < 1024; k++) {
            lo = fmin(lo, b[k]);
            hi = fmax(hi, b[k]);
            d = fmax(d, fabs(a[k] - b[k]));
        }
        worst = fmax(worst, d / (hi - lo));
        wdb = fmax(wdb, fabs(res[0].metrics[i].bvispl_db - res[1].metrics[i].bvispl_db));
    }
    printf("   bvi at 1024 steps (wake loads 512) vs 2048 (1024): max |dp| / p2p %.4f, BVISPL %.4f dB\n", worst, wdb);
    assert_true(worst < 0.02);
    assert_true(wdb < 0.05);
    for (int k = 0; k < 2; k++) engine_workspace_free(ws[k]);
    free(p);
    free(fx);
}

static void tip_vortex_geometry(void **state)
{
    (void)state;
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1);
    effects_defaults(p, fx);
    fx[EFFECTS_WAKE_CONTRACTION] = fx[EFFECTS_CORE_GROWTH] = 1;
    char err[256];
    engine_workspace *ws = make_ws();
    int npts = -1;
    assert_int_equal(engine_tip_vortex(ws, &base, p, fx, 0, 0, NULL, NULL, NULL, NULL, NULL, &npts, err, sizeof err),
                     0);
    assert_true(npts > 10);
    double *a = malloc(sizeof(double) * 5 * (size_t)npts), *x = a, *y = a + npts, *z = y + npts, *rc = z + npts,
           *age = rc + npts;
    const double R = ols().radius_m, rr = p[EFFECTS_P_RR] * R, r0 = p[EFFECTS_P_R0] * R;
    for (int b = 0; b < 2; b++) {
        int got = 0;
        assert_int_equal(engine_tip_vortex(ws, &base, p, fx, b, npts, x, y, z, rc, age, &got, err, sizeof err), 0);
        assert_int_equal(got, npts);
        /* blade b is at psi = pi b when blade 1 is at 0 */
        double psi = M_PI * b;
        assert_true(fabs(age[0]) < 1e-12);
        assert_true(fabs(x[0] - rr * cos(psi)) < 1e-9 && fabs(y[0] - rr * sin(psi)) < 1e-9 && fabs(z[0]) < 1e-12);
        assert_true(fabs(sqrt(x[0] * x[0] + y[0] * y[0]) - rr) < 1e-9);
        assert_true(fabs(rc[0] - r0) < 1e-12);
        for (int k = 1; k < npts; k++) {
            assert_true(age[k] > age[k - 1]);
            assert_true(rc[k] >= rc[k - 1]); /* core growth */
        }
        /* the wake convects aft (+x) and below the disk at large age */
        assert_true(x[npts - 1] > x[0] && z[npts - 1] < 0.0);
        printf(
            "   blade %d tip vortex: %d nodes, start (%.4f, %.4f, %.4f) m, end age %.0f deg at (%.3f, %.3f, %.3f) m\n",
            b + 1, npts, x[0], y[0], z[0], age[npts - 1], x[npts - 1], y[npts - 1], z[npts - 1]);
    }
    int got = 0;
    assert_int_equal(engine_tip_vortex(ws, &base, p, fx, 0, 3, x, y, z, rc, age, &got, err, sizeof err), 0);
    assert_int_equal(got, npts);
    assert_true(engine_tip_vortex(ws, &base, p, fx, 2, npts, x, y, z, rc, age, &got, err, sizeof err) < 0);
    assert_true(strstr(err, "blade") != NULL);
    engine_condition c = base;
    c.ct = 0.0;
    assert_true(engine_tip_vortex(ws, &c, p, fx, 0, npts, x, y, z, rc, age, &got, err, sizeof err) < 0);
    free(a);
    engine_workspace_free(ws);
    free(p);
    free(fx);
}

/* The workspace's harmonics: a cosine of amplitude a at harmonic k (phase
 * phi) is found at k with a and phi and nowhere else, and a real result row
 * gives what the allocating engine_harmonics gives. */
static void workspace_harmonics(void **state)
{
    (void)state;
    engine_workspace *ws = make_ws();
    assert_non_null(ws);
    double p[NS], amp[NS / 2 + 1], ph[NS / 2 + 1], amp2[NS / 2 + 1];
    for (int i = 0; i < NS; i++) p[i] = 0.7 + 2.5 * cos(2 * M_PI * 7 * i / NS + 0.3);
    assert_int_equal(engine_workspace_harmonics(ws, p, amp, ph), 0);
    assert_true(fabs(amp[7] - 2.5) < 1e-12);
    assert_true(fabs(ph[7] - 0.3) < 1e-12);
    for (int k = 1; k <= NS / 2; k++)
        if (k != 7) assert_true(amp[k] < 1e-12);
    engine_result r;
    char err[256];
    double *params = calloc((size_t)effects_param_count(), sizeof(double));
    unsigned char *eff = calloc((size_t)effects_count(), 1);
    effects_defaults(params, eff);
    assert_int_equal(engine_evaluate(ws, &base, params, eff, &r, err, sizeof err), 0);
    assert_int_equal(engine_workspace_harmonics(ws, r.pressure_pa + NS, amp, NULL), 0);
    assert_int_equal(engine_harmonics(r.pressure_pa + NS, NS, amp2, NULL), 0);
    for (int k = 0; k <= NS / 2; k++) assert_true(fabs(amp[k] - amp2[k]) <= 1e-12 * (1 + amp2[k]));
    assert_int_equal(engine_workspace_harmonics(NULL, p, amp, NULL), ENGINE_EINVAL);
    free(params);
    free(eff);
    engine_workspace_free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(caches_equal_fresh),   cmocka_unit_test(basis_repeat),
        cmocka_unit_test(section_loads_thrust), cmocka_unit_test(bvi_resolution),
        cmocka_unit_test(tip_vortex_geometry),  cmocka_unit_test(workspace_harmonics),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
