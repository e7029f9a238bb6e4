/*
 * test_fidelity.c — the engine-fidelity fixes of issue 16, each against an
 * expectation that does not come from the implementation.
 *
 * - Mean thrust (item 1): with every effect on (bvi and its sub-effects,
 *   compressibility, tail rotor, ground image) the blades' total normal load,
 *   integrated over the span (Gauss-Legendre weights of the strips, computed
 *   here with GSL) and averaged over the revolution, is T0 C_T rho A
 *   (Omega R)^2 (CONTRACT.md) within 0.5 %, at mu 0.164 and 0.08, for T0 = 1
 *   and 1.2: the wake-induced loads carry no steady part of their own.
 * - In-plane force radiation (item 2): a constant in-plane force per span
 *   handed to the engine by an effect hook (the path of the bvi in-plane
 *   force) radiates exactly as the same force given as the lower-harmonic
 *   drag D0 of eq. 2.22 (the loading path that test_gutin / test_anopp2
 *   validate). In hover a steady in-plane force radiates nothing on the
 *   rotor axis in the far field (Gutin: J_mb(0) = 0 for every harmonic),
 *   while it is heard in the plane.
 * - The bvi in-plane force's sign and size (item 2): the wake-induced lift
 *   is perpendicular to the local flow, tilted back (opposing the motion) by
 *   the inflow angle lambda / U_T: in phase with the lift, of relative size
 *   lambda / r at the tip within the mu sin psi variation of U_T. (The steady
 *   lift's induced tilt, -L0 w / U_T, is built but off by default:
 *   BVI_INDUCED_DRAG in bvi_effect.c.)
 * - Spanwise resolution (item 3): at the corners of the r0 / Cv bounds,
 *   growth on and off, BVISPL with options.span_refinement 1 (20 strips)
 *   within 0.3 dB of a 4x refined reference (80 strips, refinement 4).
 * - Level ground plane (item 6, option): an observer on the ground hears
 *   +6.02 dB with the reflection at alpha_tpp -6 deg.
 * - Kuessner (item 4): the gust function's known values and the step
 *   response of the recursion with its constants.
 * Figures printed: the thrust ratios, the radiation mismatch, the in-plane /
 * axis levels, the correlation and ratio.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <gsl/gsl_integration.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/bvi.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/indicial.h"
#include "tests/support/ols_rotor.h"

static engine_rotor ols(void)
{
    engine_rotor r = ols_blade();
    r.cd0 = 0.008;
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 5.0, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    return r;
}

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

/* ---- a probe effect: a constant in-plane force per span, d times the
 * nominal triangular weight (n0_span), on every blade */
static int probe_index = -1;
static const effects_param probe_params[] = {
    {"inplane_probe.d", "", "in-plane force over the nominal thrust weight", 0.0, -1.0, 1.0, 0},
};
static int probe_add(void *state, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    double d = c->params[c->param0];
    for (int k = 0; k < l->blades; k++)
        for (int i = 0; i < l->nazimuth; i++)
            for (int m = 0; m < l->nsections; m++)
                l->ddrag[((size_t)k * l->nazimuth + i) * l->nsections + m] += d * l->n0_span[m];
    return 0;
}
static const effects_hooks probe_hooks = {NULL, NULL, probe_add};
static const effects_effect probe_effect = {
    "inplane_probe", "test: constant in-plane force", "none", "bvi", 0, EFFECTS_BVI, probe_params, 1, &probe_hooks};

static void mean_thrust(double mu, double t0)
{
    engine_rotor r = ols();
    engine_observer obs[2] = {dir(3.25, 150, 30), dir(3.25, 0, 90)};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 2, NULL, err, sizeof err);
    assert_non_null(ws);
    engine_condition c = {mu, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *e = calloc((size_t)ne, 1);
    effects_defaults(p, e);
    for (int k = 0; k < EFFECTS_NBUILTIN; k++) e[k] = 1;
    p[EFFECTS_P_T0] = t0;
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    int ns, na;
    const double *rr, *cn;
    assert_int_equal(engine_section_loads(ws, &ns, &na, &rr, &cn, err, sizeof err), 0);
    /* strip widths: Gauss-Legendre weights on [root cut-out, 1] */
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc((size_t)ns);
    double sum = 0.0, chord = r.chord_m / r.radius_m;
    for (int s = 0; s < ns; s++) {
        double xi, wi;
        gsl_integration_glfixed_point(r.root_cutout, 1.0, (size_t)s, &xi, &wi, t);
        int q = 0; /* the engine's strips are increasing in r; match by radius */
        while (q < ns - 1 && fabs(rr[q] - xi) > 1e-9) q++;
        assert_true(fabs(rr[q] - xi) < 1e-9);
        double mean = 0.0;
        for (int j = 0; j < na; j++) mean += cn[(size_t)j * ns + q];
        mean /= na;
        /* C_n M^2 = 2 M_H^2 l / c -> l in rho (Omega R)^2 R */
        sum += wi * mean * chord / (2.0 * 0.620 * 0.620);
    }
    gsl_integration_glfixed_table_free(t);
    double thrust = r.blades * sum, expect = t0 * M_PI * c.ct; /* C_T rho A (Omega R)^2 in rho (Omega R)^2 R^2 */
    printf("    mu %.3f T0 %.1f: mean thrust / (T0 C_T rho A (Omega R)^2) = %.5f\n", mu, t0, thrust / expect);
    assert_true(fabs(thrust / expect - 1.0) < 0.005);
    free(p);
    free(e);
    engine_workspace_free(ws);
}

static void test_mean_thrust(void **state)
{
    (void)state;
    mean_thrust(0.164, 1.0);
    mean_thrust(0.08, 1.0);
    mean_thrust(0.164, 1.2);
}

static double rms(const double *p, int n)
{
    double s = 0.0;
    for (int k = 0; k < n; k++) s += p[k] * p[k];
    return sqrt(s / n);
}

/* A constant in-plane force through the hooks = the same force as D0. */
static void test_inplane_radiation(void **state)
{
    (void)state;
    assert_true(probe_index >= 0);
    engine_rotor r = ols_blade();
    enum { NO = 4 };
    engine_observer obs[NO] = {dir(3.25, 180, 0), dir(3.25, 90, 20), dir(3.25, 0, 60), dir(5.0, 270, 10)};
    char err[256];
    engine_options o = {0};
    o.thickness_model = ENGINE_THICKNESS_COMPACT;
    engine_workspace *ws = engine_workspace_alloc(&r, obs, NO, &o, err, sizeof err);
    assert_non_null(ws);
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *e = calloc((size_t)ne, 1);
    double *ref = calloc((size_t)NO * 1024, sizeof *ref);
    engine_condition c = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
    /* reference: D0 = 0.08 through the loading model, no thrust */
    effects_defaults(p, e);
    memset(e, 0, (size_t)ne);
    e[EFFECTS_LOADING] = 1;
    for (int k = 0; k < 2 * (1 + 2 * EFFECTS_HARMONICS); k++) p[EFFECTS_P_T0 + k] = 0.0;
    p[EFFECTS_P_D0] = 0.08;
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    memcpy(ref, res.component_pa[ENGINE_COMP_LOADING], sizeof(double) * NO * res.samples);
    /* the same force from the probe hook, bvi on with zero vortex strength */
    p[EFFECTS_P_D0] = 0.0;
    p[EFFECTS_P_GAMMA0] = p[EFFECTS_P_GAMMA1C] = p[EFFECTS_P_GAMMA1S] = 0.0;
    e[EFFECTS_LOADING] = 0;
    e[EFFECTS_BVI] = 1;
    e[probe_index] = 1;
    p[effects_param_first(probe_index)] = 0.08;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    const double *bv = res.component_pa[ENGINE_COMP_BVI];
    for (int i = 0; i < NO; i++) {
        double d = 0.0, m = rms(ref + (size_t)i * res.samples, res.samples);
        for (int k = 0; k < res.samples; k++) {
            double x = fabs(bv[(size_t)i * res.samples + k] - ref[(size_t)i * res.samples + k]);
            d = x > d ? x : d;
        }
        printf("    observer %d: in-plane force rms %.4g Pa, hook path - D0 path max %.3g Pa\n", i, m, d);
        assert_true(m > 0.0);
        assert_true(d < 1e-6 * m + 1e-12);
    }
    free(ref);
    free(p);
    free(e);
    engine_workspace_free(ws);
}

/* Hover, far field: a steady in-plane force is silent on the axis. */
static void test_inplane_axis(void **state)
{
    (void)state;
    engine_rotor r = ols_blade();
    engine_observer obs[2] = {dir(100.0, 0, 90), dir(100.0, 180, 0)};
    char err[256];
    engine_options o = {0};
    o.thickness_model = ENGINE_THICKNESS_COMPACT;
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 2, &o, err, sizeof err);
    assert_non_null(ws);
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *e = calloc((size_t)ne, 1);
    effects_defaults(p, e);
    memset(e, 0, (size_t)ne);
    e[EFFECTS_BVI] = 1;
    e[probe_index] = 1;
    p[EFFECTS_P_GAMMA0] = 0.0;
    p[effects_param_first(probe_index)] = 0.08;
    engine_condition c = {0.0, 0.620, 0.0054, 0.05, 1.225, 340.3, 0, 0.0};
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    double ax = rms(res.component_pa[ENGINE_COMP_BVI], res.samples);
    double ip = rms(res.component_pa[ENGINE_COMP_BVI] + res.samples, res.samples);
    printf("    hover, 100 m: in-plane force on the axis %.3g Pa rms, in the plane %.3g Pa rms\n", ax, ip);
    assert_true(ip > 0.0);
    assert_true(ax < 1e-6 * ip);
    free(p);
    free(e);
    engine_workspace_free(ws);
}

/* The bvi hooks' in-plane force at the OLS baseline: sign and size. */
static void test_inplane_sign(void **state)
{
    (void)state;
    enum { B = 2, NS = 20, NA = 1024 };
    double r[NS], c[NS], n0s[NS], n0a[NA];
    for (int i = 0; i < NS; i++) {
        r[i] = 0.2 + 0.8 * (i + 0.5) / NS;
        c[i] = 0.1039 / 0.957;
        n0s[i] = M_PI * 0.0054 / B * 2.0 * r[i] / (1.0 - 0.04) * 1.0; /* triangular, sum w dr ~ 1 */
    }
    for (int j = 0; j < NA; j++) n0a[j] = 1.0;
    double *dl = calloc((size_t)B * NA * NS, sizeof *dl), *dd = calloc((size_t)B * NA * NS, sizeof *dd);
    void *st = NULL;
    char err[256];
    extern const effects_hooks effects_bvi_hooks;
    assert_int_equal(effects_bvi_hooks.alloc(&st, B, NS, r, c, NA, 4, err, sizeof err), 0);
    double *p = calloc((size_t)effects_param_count(), sizeof *p);
    unsigned char *e = calloc((size_t)effects_count(), 1);
    effects_defaults(p, e);
    effects_context ctx = {0.164, 0.620, 0.0054, 0.0135, 0.0, p, e, 0};
    ctx.alpha_tpp_rad = -0.0154; /* eq. 2.19 at the baseline, about -0.9 deg */
    effects_loads l = {B, NA, NS, r, c, dl, dd, n0s, n0a};
    assert_int_equal(effects_bvi_hooks.add_loads(st, &ctx, &l, err, sizeof err), 0);
    /* the upwash at the outer strip (bvi_last_velocity, time layout at its
     * own steps; blade 0 at time j is at azimuth j * NA / nb) */
    const double *w = bvi_last_velocity(bvi_effect_workspace(st));
    assert_non_null(w);
    int nb = NA / 2, s = NS - 2;
    double sw = 0, sw2 = 0, sd = 0, sd2 = 0, swd = 0, sl2 = 0;
    for (int j = 0; j < nb; j++) {
        double wj = w[(size_t)j * NS + s], dj = dd[(size_t)(2 * j) * NS + s], lj = dl[(size_t)(2 * j) * NS + s];
        sw += wj;
        sw2 += wj * wj;
        sd += dj;
        sd2 += dj * dj;
        swd += wj * dj;
        sl2 += lj * lj;
    }
    (void)sw;
    (void)sw2;
    (void)swd;
    (void)sd;
    double sld = 0.0;
    for (int j = 0; j < nb; j++) sld += dd[(size_t)(2 * j) * NS + s] * dl[(size_t)(2 * j) * NS + s];
    double corr = sld / sqrt(sd2 * sl2), ratio = sqrt(sd2 / sl2), tilt = 0.0135 / r[s];
    printf("    r = %.3f: corr(in-plane force, wake-induced lift) = %.3f, rms in-plane / rms lift = %.4f "
           "(inflow angle lambda / r = %.4f)\n",
           r[s], corr, ratio, tilt);
    /* the lift tilted back by the inflow angle lambda / U_T, U_T = r + mu sin psi */
    assert_true(corr > 0.95);
    assert_true(ratio > 0.8 * tilt && ratio < 1.25 * tilt);
    effects_bvi_hooks.free(st);
    free(dl);
    free(dd);
    free(p);
    free(e);
}

/* BVISPL of the OLS baseline at four observers with the given core and the
 * given discretisation. */
static void bvispl_at(double r0, double cv, int growth, int spanwise, int refine, double *out)
{
    engine_rotor r = ols_blade();
    r.cd0 = 0.008;
    engine_observer obs[4] = {dir(3.25, 150, 30), dir(3.25, 0, 90), dir(3.25, 120, 45), dir(3.25, 180, 0)};
    engine_options o = {0};
    o.spanwise = spanwise;
    o.span_refinement = refine;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, 4, &o, err, sizeof err);
    assert_non_null(ws);
    double *p = calloc((size_t)effects_param_count(), sizeof *p);
    unsigned char *e = calloc((size_t)effects_count(), 1);
    effects_defaults(p, e);
    p[EFFECTS_P_R0] = r0;
    p[EFFECTS_P_CV] = cv;
    e[EFFECTS_CORE_GROWTH] = (unsigned char)growth;
    engine_condition c = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
    engine_result res;
    assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
    for (int i = 0; i < 4; i++) out[i] = res.metrics[i].bvispl_db;
    free(p);
    free(e);
    engine_workspace_free(ws);
}

/* Spanwise resolution (item 3): at every corner of the identification
 * bounds of r0 and Cv (core growth on and off) the refined discretisation
 * (span_refinement 1, off by default) is within 0.3 dB BVISPL of a reference with 4x the strips and 4x the fine
 * points near the vortices. */
static void test_span_resolution(void **state)
{
    (void)state;
    const effects_param *pr = effects_param_get(EFFECTS_P_R0), *pc = effects_param_get(EFFECTS_P_CV);
    const double corners[6][3] = {{pr->lo, pc->lo, 1}, {pr->lo, pc->hi, 1}, {pr->hi, pc->lo, 1},
                                  {pr->hi, pc->hi, 1}, {pr->lo, pc->lo, 0}, {pr->hi, pc->lo, 0}};
    double worst = 0.0;
    for (int k = 0; k < 6; k++) {
        double a[4], b[4];
        bvispl_at(corners[k][0], corners[k][1], (int)corners[k][2], 0, 1, a);
        bvispl_at(corners[k][0], corners[k][1], (int)corners[k][2], 80, 4, b);
        printf("    r0 %.0e Cv %.0e growth %d: BVISPL - reference", corners[k][0], corners[k][1], (int)corners[k][2]);
        for (int i = 0; i < 4; i++) {
            printf(" %+.2f", a[i] - b[i]);
            worst = fabs(a[i] - b[i]) > worst ? fabs(a[i] - b[i]) : worst;
        }
        printf(" dB\n");
    }
    printf("    worst %.2f dB\n", worst);
    assert_true(worst < 0.3);
}

/* Kuessner option (item 4): psi(0) = 0, psi -> 1, psi(s) = 1 - 0.5 e^-0.13s
 * - 0.5 e^-s (Leishman's approximation, written out here), and the
 * recursion's step response follows it (Wagner's starts at 0.5). */
static void test_kussner(void **state)
{
    (void)state;
    assert_true(fabs(indicial_kussner(0.0)) < 1e-12);
    assert_true(fabs(indicial_kussner(200.0) - 1.0) < 1e-9);
    enum { N = 4001 };
    static double a[N], d[N], e[N], w[N];
    const double h = 0.01;
    for (int j = 0; j < N; j++) {
        a[j] = j == 0 ? 0.0 : 1.0; /* a unit step after sample 0 */
        d[j] = h;
    }
    assert_int_equal(indicial_response_model(INDICIAL_KUSSNER, N, a, 1, d, 1.0, 0, e), 0);
    assert_int_equal(indicial_response_model(INDICIAL_WAGNER, N, a, 1, d, 1.0, 0, w), 0);
    double worst = 0.0;
    for (int j = 1; j < N; j++) {
        double s = (j - 1) * h, ref = 1.0 - 0.5 * exp(-0.13 * s) - 0.5 * exp(-s);
        double x = fabs(e[j] - ref);
        worst = x > worst ? x : worst;
    }
    printf("    Kuessner step response: start %.4f (Wagner %.4f), at s = 20 %.4f (formula %.4f), worst |error| %.2g\n",
           e[1], w[1], e[2001], 1.0 - 0.5 * exp(-0.13 * 20.0) - 0.5 * exp(-20.0), worst);
    assert_true(e[1] < 0.01);
    assert_true(fabs(w[1] - 0.5) < 0.01);
    assert_true(worst < 0.01);
    assert_true(indicial_response_model(7, N, a, 1, d, 1.0, 0, e) < 0);
}

/* Item 6: the level ground plane (options.ground_level = 1): an observer on
 * the ground (a horizontal plane height h below the hub, the free stream
 * horizontal: normal (-sin a, 0, cos a) in the hub frame) hears its image
 * coincide with the direct sound, +20 log10 2 dB, at a tip-path-plane angle
 * of -6 deg; the tip-path-plane-parallel default does not put it there. */
static void test_ground_level(void **state)
{
    (void)state;
    engine_rotor r = ols_blade();
    const double h = 2.1, a = -6.0 * M_PI / 180.0, nx = -sin(a), nz = cos(a);
    /* points with n . p = -h: (x, y, z) with z = (-h - nx x) / nz */
    engine_observer o[2] = {{-3.0, 1.2, (-h - nx * -3.0) / nz}, {2.5, -4.0, (-h - nx * 2.5) / nz}};
    double gain[2][2];
    for (int lvl = 0; lvl < 2; lvl++) {
        engine_options opt = {0};
        opt.ground_level = lvl;
        char err[256];
        engine_workspace *ws = engine_workspace_alloc(&r, o, 2, &opt, err, sizeof err);
        assert_non_null(ws);
        double *p = calloc((size_t)effects_param_count(), sizeof *p);
        unsigned char *e = calloc((size_t)effects_count(), 1);
        effects_defaults(p, e);
        p[EFFECTS_P_GROUND_HEIGHT] = h; /* m, as the observers */
        engine_condition c = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 1, -6.0};
        engine_result res;
        double l0[2];
        assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
        for (int i = 0; i < 2; i++) l0[i] = res.metrics[i].oaspl_db;
        e[EFFECTS_GROUND_REFLECTION] = 1;
        assert_int_equal(engine_evaluate(ws, &c, p, e, &res, err, sizeof err), 0);
        for (int i = 0; i < 2; i++) gain[lvl][i] = res.metrics[i].oaspl_db - l0[i];
        free(p);
        free(e);
        engine_workspace_free(ws);
    }
    printf("    observers on the level ground, alpha_tpp -6 deg: reflection gain %.4f %.4f dB (level plane), %.4f %.4f "
           "dB (tip-path-plane parallel)\n",
           gain[1][0], gain[1][1], gain[0][0], gain[0][1]);
    for (int i = 0; i < 2; i++) {
        assert_true(fabs(gain[1][i] - 20.0 * log10(2.0)) < 1e-6);
        assert_true(fabs(gain[0][i] - 20.0 * log10(2.0)) > 1e-3);
    }
}

/* Item 7: every built-in parameter says why its bounds are where they are;
 * a registered effect's parameter has no reason given. */
static void test_bound_reasons(void **state)
{
    (void)state;
    for (int i = 0; i < EFFECTS_NBUILTIN_PARAMS; i++) {
        const char *why = effects_param_bound_reason(i);
        if (!why || strlen(why) < 20) fail_msg("parameter %s has no bound reason", effects_param_get(i)->name);
    }
    assert_null(effects_param_bound_reason(effects_param_first(probe_index)));
    assert_null(effects_param_bound_reason(-1));
}

int main(void)
{
    probe_index = effects_register(&probe_effect);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mean_thrust),   cmocka_unit_test(test_inplane_radiation),
        cmocka_unit_test(test_inplane_axis),  cmocka_unit_test(test_inplane_sign),
        cmocka_unit_test(test_kussner),       cmocka_unit_test(test_span_resolution),
        cmocka_unit_test(test_bound_reasons), cmocka_unit_test(test_ground_level),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
