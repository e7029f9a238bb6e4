/*
 * test_chordwise.c — the chordwise distribution of the wake-induced (bvi)
 * dipole (options.bvi_chordwise, engine/bvi_chord.h; issue 16, item 5),
 * each against an expectation that does not come from the implementation.
 *
 * - The rule: its weights and first moment are the integrals of the flat-
 *   plate load shape sqrt((1 - x)/(1 + x)) over [-1, 1] (pi, -pi/2: total
 *   lift, centre of pressure at the quarter chord) by GSL's QAWS, and its sum
 *   of exp(i kappa x) is pi (J0(kappa) - i J1(kappa)) (gsl_sf_bessel_J0/J1).
 * - Frozen gust (the velocity at each chord point): hover, one strip, a
 *   load cos(n psi) handed to the engine by an effect hook, an observer on
 *   the rotor axis (every chord point at the same distance, no Doppler): the
 *   point xi ahead of the quarter chord sees the load n xi / r earlier, so
 *   the distributed / compact amplitude of harmonic n is
 *   |J0(kappa) - i J1(kappa)|, kappa = n c / (2 r), to 1 %.
 * - Radiation from the chord positions: hover, one strip at 0.9 R, a steady
 *   normal load through the hook, a far observer 10 deg below the plane: a
 *   chord point xi ahead is a Gutin source at azimuth +atan(xi / r) and
 *   radius sqrt(r^2 + xi^2), so harmonic n (a multiple of b) of the
 *   distributed load is sum_k w_k exp(i n delta_k) J_n(n M r'_k sin th) over
 *   J_n(n M r sin th) of the compact (Gutin 1936), to 1 %; the phase-only
 *   value |J0 - i J1| at kappa = n c / (2 r) is printed beside it.
 * - The compact limit: one chordwise point is the compact path (to
 *   rounding); at the OLS baseline with 8 points the harmonics 1..10 of the
 *   bvi component stay within a stated figure of the compact ones, and the
 *   section loads (the lift the blade carries) are unchanged bit for bit.
 * - Convergence: at the OLS baseline, 8 -> 16 points changes BVISPL by less
 *   than 0.05 dB in every direction tried.
 * Figures printed: the ratios and their expectations; the OLS baseline's
 * BVISPL and the level of blade-passage harmonics 30..40 (compact, 4, 8, 16
 * points) in-plane, 30 deg and 60 deg below, and the warm evaluation time.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <complex.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_sf_bessel.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "engine/bvi_chord.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

/* ---- a probe effect: a normal load per span amp cos(n psi) on every blade at its own azimuth */
static int probe_index = -1;
static const effects_param probe_params[] = {
    {"chord_probe.amp", "", "normal load per span (rho (Omega R)^2 R)", 0.0, -1.0, 1.0, 0},
    {"chord_probe.n", "", "harmonic of the load (0: steady)", 0.0, 0.0, 200.0, 0},
};
static int probe_add(void *state, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    const double amp = c->params[c->param0], h = c->params[c->param0 + 1];
    for (int k = 0; k < l->blades; k++)
        for (int i = 0; i < l->nazimuth; i++)
            for (int m = 0; m < l->nsections; m++)
                l->dlift[((size_t)k * l->nazimuth + i) * l->nsections + m] +=
                    amp * cos(h * 2.0 * M_PI * i / l->nazimuth);
    return 0;
}
static const effects_hooks probe_hooks = {NULL, NULL, probe_add};
static const effects_effect probe_effect = {
    "chord_probe", "test: a normal load cos(n psi)", "none", "bvi", 0, EFFECTS_BVI, probe_params, 2, &probe_hooks};

/* ---- the rule against the flat-plate load shape */
static double shape_f(double x, void *p)
{
    int moment = *(int *)p;
    return moment ? x : 1.0;
}

static void test_rule(void **state)
{
    (void)state;
    /* QAWS: weight (x + 1)^alpha (1 - x)^beta = sqrt((1 - x)/(1 + x)) */
    gsl_integration_qaws_table *t = gsl_integration_qaws_table_alloc(-0.5, 0.5, 0, 0);
    gsl_integration_workspace *w = gsl_integration_workspace_alloc(200);
    double tot, mom, e1;
    int m0 = 0, m1 = 1;
    gsl_function f0 = {shape_f, &m0}, f1 = {shape_f, &m1};
    gsl_integration_qaws(&f0, -1.0, 1.0, t, 0.0, 1e-12, 200, w, &tot, &e1);
    gsl_integration_qaws(&f1, -1.0, 1.0, t, 0.0, 1e-12, 200, w, &mom, &e1);
    printf("    shape: integral %.12f (pi %.12f), centre of pressure x = %.12f (quarter chord -0.5)\n", tot, M_PI,
           mom / tot);
    assert_true(fabs(tot - M_PI) < 1e-9 && fabs(mom / tot + 0.5) < 1e-9);
    double x[BVI_CHORD_MAX], wk[BVI_CHORD_MAX];
    assert_int_not_equal(bvi_chord_rule(0, x, wk), 0);
    assert_int_not_equal(bvi_chord_rule(BVI_CHORD_MAX + 1, x, wk), 0);
    for (int n = 1; n <= BVI_CHORD_MAX; n++) {
        assert_int_equal(bvi_chord_rule(n, x, wk), 0);
        double s = 0.0, sx = 0.0;
        for (int k = 0; k < n; k++) {
            assert_true(x[k] > -1.0 && x[k] < 1.0 && wk[k] > 0.0);
            s += wk[k];
            sx += wk[k] * x[k];
        }
        assert_true(fabs(s * M_PI - tot) < 1e-9);     /* the strip's lift */
        assert_true(fabs(sx / s - mom / tot) < 1e-9); /* at the quarter chord */
    }
    /* one point is the quarter chord: the compact model */
    bvi_chord_rule(1, x, wk);
    assert_true(fabs(x[0] + 0.5) < 1e-15 && fabs(bvi_chord_xi(x[0], 0.1)) < 1e-15);
    assert_true(fabs(bvi_chord_xi(-1.0, 0.1) - 0.025) < 1e-15 && fabs(bvi_chord_xi(1.0, 0.1) + 0.075) < 1e-15);
    /* the chordwise phase: pi (J0 - i J1), by the 8- and 16-point rules */
    for (int n = 8; n <= 16; n += 8) {
        bvi_chord_rule(n, x, wk);
        for (double kap = 0.5; kap <= 4.01; kap += 0.5) {
            double complex s = 0.0;
            for (int k = 0; k < n; k++) s += wk[k] * cexp(I * kap * x[k]);
            double complex ex = gsl_sf_bessel_J0(kap) - I * gsl_sf_bessel_J1(kap);
            if (n == 8 && fmod(kap, 1.0) == 0.0)
                printf("    kappa %.1f: sum w e^{i kappa x} = %.6f %+.6fi, J0 - i J1 = %.6f %+.6fi (%d points)\n", kap,
                       creal(s), cimag(s), creal(ex), cimag(ex), n);
            assert_true(cabs(s - ex) < 1e-6);
        }
    }
    gsl_integration_qaws_table_free(t);
    gsl_integration_workspace_free(w);
}

/* ---- engine cases with the probe: one strip, bvi on with zero vortex strength */
typedef struct {
    engine_workspace *ws;
    double *p;
    unsigned char *e;
} probe_case;

static void probe_open(probe_case *pc, double root, const engine_observer *obs, int nobs, int nc)
{
    engine_rotor r = ols_blade();
    r.root_cutout = root;
    engine_options o = {0};
    o.thickness_model = ENGINE_THICKNESS_COMPACT;
    o.spanwise = 1;
    o.bvi_chordwise = nc;
    char err[256];
    pc->ws = engine_workspace_alloc(&r, obs, nobs, &o, err, sizeof err);
    if (!pc->ws) fail_msg("%s", err);
    int np = effects_param_count(), ne = effects_count();
    pc->p = calloc((size_t)np, sizeof *pc->p);
    pc->e = calloc((size_t)ne, 1);
    effects_defaults(pc->p, pc->e);
    memset(pc->e, 0, (size_t)ne);
    pc->e[EFFECTS_BVI] = 1;
    pc->e[probe_index] = 1;
    pc->p[EFFECTS_P_GAMMA0] = pc->p[EFFECTS_P_GAMMA1C] = pc->p[EFFECTS_P_GAMMA1S] = 0.0;
}

static void probe_close(probe_case *pc)
{
    engine_workspace_free(pc->ws);
    free(pc->p);
    free(pc->e);
}

/* Complex amplitude of harmonic h of observer i's bvi component. */
static double complex probe_harmonic(probe_case *pc, double amp, int n, int h, int i)
{
    engine_condition c = {0.0, 0.620, 0.0054, 0.052, 1.225, 340.3, 0, 0.0};
    pc->p[effects_param_first(probe_index)] = amp;
    pc->p[effects_param_first(probe_index) + 1] = n;
    engine_result res;
    char err[256];
    if (engine_evaluate(pc->ws, &c, pc->p, pc->e, &res, err, sizeof err)) fail_msg("%s", err);
    double a[1024 / 2 + 1], ph[1024 / 2 + 1];
    assert_int_equal(res.samples, 1024);
    assert_int_equal(engine_harmonics(res.component_pa[ENGINE_COMP_BVI] + (size_t)i * res.samples, res.samples, a, ph),
                     0);
    return a[h] * cexp(I * ph[h]);
}

static void test_frozen_gust(void **state)
{
    (void)state;
    const double root = 0.2, r = 0.5 * (root + 1.0), c = 0.1039 / 0.957;
    engine_observer obs[1] = {dir(3.25, 0, 90)};
    probe_case cp, cd;
    probe_open(&cp, root, obs, 1, 0);
    probe_open(&cd, root, obs, 1, 8);
    for (int n = 10; n <= 30; n += 10) {
        double ac = cabs(probe_harmonic(&cp, 0.01, n, n, 0)), ad = cabs(probe_harmonic(&cd, 0.01, n, n, 0));
        double kap = n * c / (2.0 * r), ex = cabs(gsl_sf_bessel_J0(kap) - I * gsl_sf_bessel_J1(kap));
        printf("    axis, load cos(%d psi), r %.2f: distributed / compact %.4f, |J0 - i J1|(%.3f) = %.4f\n", n, r,
               ad / ac, kap, ex);
        assert_true(ac > 0.0);
        assert_true(fabs(ad / ac / ex - 1.0) < 0.01);
    }
    probe_close(&cp);
    probe_close(&cd);
}

static void test_radiation_positions(void **state)
{
    (void)state;
    const double root = 0.8, r = 0.5 * (root + 1.0), c = 0.1039 / 0.957, mh = 0.620, el = 10.0;
    const double sth = cos(el * M_PI / 180.0);
    engine_observer obs[1] = {dir(60.0, 30, el)};
    probe_case cp, cd;
    probe_open(&cp, root, obs, 1, 0);
    probe_open(&cd, root, obs, 1, 8);
    double x[BVI_CHORD_MAX], w[BVI_CHORD_MAX];
    bvi_chord_rule(8, x, w);
    for (int n = 10; n <= 30; n += 10) {
        double complex hc = probe_harmonic(&cp, 0.01, 0, n, 0), hd = probe_harmonic(&cd, 0.01, 0, n, 0);
        double complex s = 0.0;
        for (int k = 0; k < 8; k++) {
            double xi = -0.5 * c * (x[k] + 0.5), rk = hypot(r, xi), dk = atan2(xi, r);
            s += w[k] * cexp(I * n * dk) * gsl_sf_bessel_Jn(n, n * mh * rk * sth);
        }
        double ex = cabs(s) / fabs(gsl_sf_bessel_Jn(n, n * mh * r * sth));
        double kap = n * c / (2.0 * r), ph = cabs(gsl_sf_bessel_J0(kap) - I * gsl_sf_bessel_J1(kap));
        printf("    %g deg below, steady load, r %.2f, harmonic %d: distributed / compact %.4f, Gutin %.4f "
               "(phase only |J0 - i J1|(%.3f) = %.4f)\n",
               el, r, n, cabs(hd) / cabs(hc), ex, kap, ph);
        assert_true(cabs(hc) > 0.0);
        assert_true(fabs(cabs(hd) / cabs(hc) / ex - 1.0) < 0.01);
    }
    probe_close(&cp);
    probe_close(&cd);
}

/* ---- the OLS baseline */
enum { NDIR = 5 };
static const double dirs[NDIR][2] = {{150, 0}, {90, 0}, {150, 30}, {30, 30}, {180, 60}}; /* az, el below */

typedef struct {
    double bvispl[NDIR], hi[NDIR]; /* BVISPL of the bvi component; level of bpf harmonics 30..40 */
    double complex low[NDIR][11];  /* bvi component rotor harmonics 0..10 */
    double ms;                     /* warm evaluation, ms */
    int nsec, nazi;
    double *cn;
} ols_out;

static void ols_run(int nc, double chord_scale, ols_out *out)
{
    engine_rotor r = ols_blade();
    r.chord_m *= chord_scale;
    r.cd0 = 0.008;
    engine_observer obs[NDIR];
    for (int d = 0; d < NDIR; d++) obs[d] = dir(3.25, dirs[d][0], dirs[d][1]);
    engine_options o = {0};
    o.bvi_chordwise = nc;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, NDIR, &o, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *e = calloc((size_t)ne, 1);
    effects_defaults(p, e);
    e[EFFECTS_BVI] = 1;
    engine_condition c = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0); /* the basis is built at the 2nd */
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    out->ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6;
    const int N = res.samples;
    double *a = calloc((size_t)N / 2 + 1, sizeof *a), *ph = calloc((size_t)N / 2 + 1, sizeof *ph);
    for (int d = 0; d < NDIR; d++) {
        const double *bv = res.component_pa[ENGINE_COMP_BVI] + (size_t)d * N;
        engine_metrics m;
        assert_int_equal(engine_metrics_compute_blades(bv, N, res.period_s, r.blades, &m), 0);
        out->bvispl[d] = m.bvispl_db;
        assert_int_equal(engine_harmonics(bv, N, a, ph), 0);
        double e2 = 0.0;
        for (int h = 30; h <= 40; h++) e2 += 0.5 * a[h * r.blades] * a[h * r.blades];
        out->hi[d] = 10.0 * log10(e2 / (2e-5 * 2e-5));
        for (int h = 0; h <= 10; h++) out->low[d][h] = a[h] * cexp(I * ph[h]);
    }
    const double *rr, *cn;
    assert_int_equal(engine_section_loads(ws, &out->nsec, &out->nazi, &rr, &cn, err, sizeof err), 0);
    out->cn = malloc(sizeof(double) * out->nsec * out->nazi);
    memcpy(out->cn, cn, sizeof(double) * out->nsec * out->nazi);
    free(a);
    free(ph);
    free(p);
    free(e);
    engine_workspace_free(ws);
}

/* rms over the rotor harmonics b, 2b, .. <= 10 of |a - b| / |b| */
static double low_dev(const ols_out *a, const ols_out *b, int d)
{
    double num = 0.0, den = 0.0;
    for (int h = 2; h <= 10; h += 2) {
        num += pow(cabs(a->low[d][h] - b->low[d][h]), 2);
        den += pow(cabs(b->low[d][h]), 2);
    }
    return sqrt(num / den);
}

static void test_ols(void **state)
{
    (void)state;
    enum { NR = 5 };
    const int ncs[NR] = {0, 1, 4, 8, 16};
    ols_out o[NR];
    for (int k = 0; k < NR; k++) ols_run(ncs[k], 1.0, &o[k]);
    printf("    OLS baseline, bvi component at 3.25 m: BVISPL dB / level of bpf harmonics 30..40 dB\n");
    printf("    %-22s", "direction (az, below)");
    for (int k = 0; k < NR; k++) printf("   nc %2d       ", ncs[k]);
    printf("\n");
    for (int d = 0; d < NDIR; d++) {
        printf("    %5.0f %5.0f deg        ", dirs[d][0], dirs[d][1]);
        for (int k = 0; k < NR; k++) printf("  %6.2f / %6.2f", o[k].bvispl[d], o[k].hi[d]);
        printf("\n");
    }
    printf("    warm evaluation (5 observers; informative, the machine is shared), ms:");
    for (int k = 0; k < NR; k++) printf("  nc %d %.2f", ncs[k], o[k].ms);
    printf("\n");
    for (int d = 0; d < NDIR; d++) {
        /* one point: the compact path, to rounding */
        assert_true(fabs(o[1].bvispl[d] - o[0].bvispl[d]) < 1e-6);
        assert_true(low_dev(&o[1], &o[0], d) < 1e-6);
        /* convergence 8 -> 16 */
        printf("    az %.0f below %.0f: BVISPL 4 -> 8 points %+.4f dB, 8 -> 16 %+.4f dB\n", dirs[d][0], dirs[d][1],
               o[3].bvispl[d] - o[2].bvispl[d], o[4].bvispl[d] - o[3].bvispl[d]);
        assert_true(fabs(o[4].bvispl[d] - o[3].bvispl[d]) < 0.05);
    }
    /* the loads the blades carry are not touched (the option redistributes them over the chord) */
    for (int k = 1; k < NR; k++) {
        assert_int_equal(o[k].nsec, o[0].nsec);
        assert_memory_equal(o[k].cn, o[0].cn, sizeof(double) * o[0].nsec * o[0].nazi);
    }
    for (int k = 0; k < NR; k++) free(o[k].cn);
}

/* The compact limit: the node weights have their centroid at the quarter
 * chord, so the distributed source differs from the compact one at second
 * order in (harmonic x chord): the low harmonics' deviation falls as c^2
 * (ratio 4 per halving of the chord) and is small once the chord is. */
static void test_compact_limit(void **state)
{
    (void)state;
    enum { NS = 3 };
    const double sc[NS] = {1.0, 0.5, 0.25};
    double dev[NS][NDIR];
    for (int k = 0; k < NS; k++) {
        ols_out a, b;
        ols_run(0, sc[k], &a);
        ols_run(8, sc[k], &b);
        for (int d = 0; d < NDIR; d++) dev[k][d] = low_dev(&b, &a, d);
        free(a.cn);
        free(b.cn);
    }
    for (int d = 0; d < NDIR; d++) {
        printf("    az %.0f below %.0f: rotor harmonics 2..10, |8 points - compact| / |compact| (rms): chord x1 %.4f, "
               "x1/2 %.4f, x1/4 %.4f (ratios %.2f, %.2f; c^2: 4)\n",
               dirs[d][0], dirs[d][1], dev[0][d], dev[1][d], dev[2][d], dev[0][d] / dev[1][d], dev[1][d] / dev[2][d]);
        assert_true(dev[2][d] < 0.02);
        assert_true(dev[1][d] / dev[2][d] > 3.0 && dev[1][d] / dev[2][d] < 5.0);
    }
}

static void test_validation(void **state)
{
    (void)state;
    engine_rotor r = ols_blade();
    engine_observer obs[1] = {dir(3.25, 0, 30)};
    engine_options o = {0};
    char err[256];
    o.bvi_chordwise = BVI_CHORD_MAX + 1;
    assert_null(engine_workspace_alloc(&r, obs, 1, &o, err, sizeof err));
    assert_non_null(strstr(err, "bvi_chordwise"));
    o.bvi_chordwise = -1;
    assert_null(engine_workspace_alloc(&r, obs, 1, &o, err, sizeof err));
}

int main(void)
{
    probe_index = effects_register(&probe_effect);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rule), cmocka_unit_test(test_frozen_gust),   cmocka_unit_test(test_radiation_positions),
        cmocka_unit_test(test_ols),  cmocka_unit_test(test_compact_limit), cmocka_unit_test(test_validation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
