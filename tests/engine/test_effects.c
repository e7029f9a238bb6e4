/*
 * test_effects.c — the registry, validation messages, the linear loading
 * basis, the bvi hook, the tail rotor and the ground reflection.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"

static engine_rotor ols(void)
{
    engine_rotor r = ols_blade();
    return r;
}

static const engine_condition base = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

static void registry(void **state)
{
    (void)state;
    const char *names[] = {"thickness",     "loading",         "bvi",        "wake_contraction", "core_growth",
                           "unsteady_aero", "compressibility", "tail_rotor", "ground_reflection"};
    for (int i = 0; i < 9; i++) {
        int k = effects_find(names[i]);
        assert_true(k >= 0);
        const effects_effect *e = effects_get(k);
        assert_string_equal(e->name, names[i]);
        assert_true(e->description && *e->description && e->signature && *e->signature && e->components);
    }
    assert_int_equal(effects_find("nonsense"), -1);
    /* tail_rotor 3 + ground_reflection 1, then the issue-15 catalogue effects blade_motion and control_inputs */
    assert_int_equal(effects_param_count(),
                     EFFECTS_NCORE + 4 + EFFECTS_BLADE_MOTION_NPARAMS + EFFECTS_CONTROL_INPUTS_NPARAMS);
    const char *core[] = {"A", "B", "C", "D", "rr", "r0", "Cv", "gamma0", "gamma1c", "gamma1s", "T0", "T1c", "T1s"};
    for (int i = 0; i < 13; i++) {
        assert_int_equal(effects_param_index(core[i]), i);
        assert_int_equal(effects_param_owner(i), -1);
    }
    assert_int_equal(effects_param_index("T5s"), EFFECTS_P_TNS(5));
    assert_int_equal(effects_param_index("D0"), EFFECTS_P_D0);
    assert_int_equal(effects_param_index("D5s"), EFFECTS_NCORE - 1);
    int it = effects_param_index("tail_rotor.thrust_ratio"), ig = effects_param_index("ground_reflection.height_m");
    assert_int_equal(effects_param_owner(it), EFFECTS_TAIL_ROTOR);
    assert_int_equal(effects_param_owner(ig), EFFECTS_GROUND_REFLECTION);
    assert_string_equal(effects_param_get(ig)->unit, "m");
    double p[64];
    unsigned char fx[16];
    effects_defaults(p, fx);
    assert_true(p[EFFECTS_P_A] == 0.85 && p[EFFECTS_P_B] == -1.2 && p[EFFECTS_P_T0] == 1.0 && p[EFFECTS_P_D0] == 0.08);
    for (int i = 0; i < effects_param_count(); i++) {
        const effects_param *q = effects_param_get(i);
        assert_true(q->lo <= q->def && q->def <= q->hi);
        assert_int_equal(q->linear, i >= EFFECTS_P_T0 && i < EFFECTS_NCORE);
    }
    assert_true(fx[EFFECTS_THICKNESS] && fx[EFFECTS_LOADING] && !fx[EFFECTS_TAIL_ROTOR]);
}

static void expect_error(int rc, const char *err, const char *field)
{
    assert_true(rc < 0);
    if (!strstr(err, field)) fail_msg("'%s' does not name %s", err, field);
}

static void validation(void **state)
{
    (void)state;
    char err[256];
    engine_rotor r = ols();
    assert_int_equal(engine_rotor_validate(&r, err, sizeof err), 0);
    r.radius_m = -1;
    expect_error(engine_rotor_validate(&r, err, sizeof err), err, "rotor.radius_m must be positive");
    r = ols();
    r.blades = 13;
    expect_error(engine_rotor_validate(&r, err, sizeof err), err, "rotor.blades");
    r = ols();
    r.root_cutout = 1.0;
    expect_error(engine_rotor_validate(&r, err, sizeof err), err, "rotor.root_cutout");
    r = ols();
    r.thickness_ratio = NAN;
    expect_error(engine_rotor_validate(&r, err, sizeof err), err, "rotor.thickness_ratio");
    engine_condition c = base;
    assert_int_equal(engine_condition_validate(&c, err, sizeof err), 0);
    c.mu = 1.2;
    expect_error(engine_condition_validate(&c, err, sizeof err), err, "condition.mu");
    c = base;
    c.ct = 0.06;
    expect_error(engine_condition_validate(&c, err, sizeof err), err, "condition.ct");
    c = base;
    c.mach_hover = 0.0;
    expect_error(engine_condition_validate(&c, err, sizeof err), err, "condition.mach_hover");
    c = base;
    c.lambda = 0.7;
    expect_error(engine_condition_validate(&c, err, sizeof err), err, "condition.lambda");
    c = base;
    c.density_kg_m3 = 0;
    expect_error(engine_condition_validate(&c, err, sizeof err), err, "condition.density_kg_m3");
    /* eq. 2.19 for the baseline: alpha = atan((C_T / (2 sqrt(l^2 + mu^2)) - l) / mu) = 1.016 deg */
    double ti = 0.0054 / (2 * sqrt(0.0135 * 0.0135 + 0.164 * 0.164));
    assert_true(fabs(engine_alpha_tpp_deg(&base) - atan((ti - 0.0135) / 0.164) * 180 / M_PI) < 1e-12);
    assert_true(engine_alpha_tpp_deg(&base) > 0.9 && engine_alpha_tpp_deg(&base) < 1.1);
}

/* p = p_rest + sum_j P_j basis_j, with ground reflection and bvi on. */
static void loading_basis_linear(void **state)
{
    (void)state;
    engine_rotor r = ols();
    engine_observer o[3] = {dir(3.25, 150, 30), dir(3.25, 120, 45), dir(4.0, 200, 10)};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, o, 3, NULL, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[64], p0[64];
    unsigned char fx[16];
    effects_defaults(p, fx);
    fx[EFFECTS_GROUND_REFLECTION] = 1;
    p[effects_param_index("ground_reflection.height_m")] = 2.3;
    for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) p[j] = 0.05 * sin(3.0 * j + 1.0);
    p[EFFECTS_P_T0] = 1.07;
    memcpy(p0, p, sizeof p);
    for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) p0[j] = 0.0;
    engine_result res;
    static double full[3 * 1024], rest[3 * 1024];
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    memcpy(full, res.pressure_pa, sizeof full);
    if (engine_evaluate(ws, &base, p0, fx, &res, err, sizeof err)) fail_msg("%s", err);
    memcpy(rest, res.pressure_pa, sizeof rest);
    const double *basis;
    int nb;
    if (engine_loading_basis(ws, &base, p, fx, &basis, &nb, err, sizeof err)) fail_msg("%s", err);
    assert_int_equal(nb, EFFECTS_NCORE - EFFECTS_P_T0);
    double e = 0, scale = 0;
    for (int k = 0; k < 3 * 1024; k++) {
        double s = rest[k];
        for (int j = 0; j < nb; j++) s += p[EFFECTS_P_T0 + j] * basis[(size_t)j * 3 * 1024 + k];
        e = fmax(e, fabs(s - full[k]));
        scale = fmax(scale, fabs(full[k]));
    }
    printf("   linear loading basis: max |p - (p_rest + sum P basis)| = %.2e of max |p|\n", e / scale);
    assert_true(e / scale < 1e-10);
    engine_workspace_free(ws);
}

static double energy_at(const double *p, int n, int step, double *total)
{
    double amp[513], on = 0, all = 0;
    engine_harmonics(p, n, amp, NULL);
    for (int h = 1; h <= n / 2; h++) {
        all += amp[h] * amp[h];
        if (h % step == 0) on += amp[h] * amp[h];
    }
    *total = all;
    return on;
}

static void tail_rotor_harmonics(void **state)
{
    (void)state;
    engine_rotor r = ols();
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 6.0, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    engine_observer o = dir(3.25, 20, 10); /* aft, toward the tail rotor */
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, &o, 1, NULL, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[64];
    unsigned char fx[16];
    effects_defaults(p, fx);
    fx[EFFECTS_BVI] = 0; /* main-rotor lower harmonics only: the tail's tones stand out */
    engine_result res;
    static double off[1024];
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    assert_null(res.component_pa[ENGINE_COMP_TAIL_ROTOR]);
    memcpy(off, res.pressure_pa, sizeof off);
    fx[EFFECTS_TAIL_ROTOR] = 1;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    const double *tail = res.component_pa[ENGINE_COMP_TAIL_ROTOR];
    assert_non_null(tail);
    double all, on = energy_at(tail, 1024, 12, &all); /* 2 blades x speed ratio 6 */
    double t_off, t_on, e_off = energy_at(off, 1024, 12, &t_off), e_on = energy_at(res.pressure_pa, 1024, 12, &t_on);
    double a_off[513], a_on[513];
    engine_harmonics(off, 1024, a_off, NULL);
    engine_harmonics(res.pressure_pa, 1024, a_on, NULL);
    printf("   tail rotor: %.6f of its energy at multiples of 12/rev; harmonic 24 %.3g -> %.3g Pa, "
           "harmonics 12k %.3g -> %.3g Pa^2\n",
           on / all, a_off[24], a_on[24], e_off, e_on);
    assert_true(on / all > 0.999);
    assert_true(a_on[24] > 2.0 * a_off[24]);
    assert_true(e_on > e_off);
    /* without geometry the effect is refused */
    engine_rotor r2 = ols();
    engine_workspace *w2 = engine_workspace_alloc(&r2, &o, 1, NULL, err, sizeof err);
    expect_error(engine_evaluate(w2, &base, p, fx, &res, err, sizeof err), err, "tail_rotor");
    engine_workspace_free(w2);
    engine_workspace_free(ws);
}

static void ground_reflection_on_plane(void **state)
{
    (void)state;
    engine_rotor r = ols();
    const double h = 2.1;
    /* observers on the plane z = -h, and one well above it */
    engine_observer o[3] = {{-3.0, 1.2, -h}, {1.0, -4.0, -h}, {-2.0, 0.5, 0.3}};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, o, 3, NULL, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[64];
    unsigned char fx[16];
    effects_defaults(p, fx);
    p[effects_param_index("ground_reflection.height_m")] = h;
    engine_result res;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    double l0[3];
    for (int i = 0; i < 3; i++) l0[i] = res.metrics[i].oaspl_db;
    fx[EFFECTS_GROUND_REFLECTION] = 1;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    for (int i = 0; i < 2; i++) {
        double d = res.metrics[i].oaspl_db - l0[i];
        printf("   observer on the plane: OASPL +%.4f dB with the reflection\n", d);
        assert_true(fabs(d - 20 * log10(2.0)) < 1e-6);
    }
    double d = res.metrics[2].oaspl_db - l0[2];
    printf("   observer 2.4 m above the plane: %+.3f dB\n", d);
    assert_true(d < 5.0);
    engine_workspace_free(ws);
}

/* The bvi component: nonzero with the hook, impulsive (energy at BP harmonics
 * 6..40), zero without it; mean removed from every component. */
static void bvi_component(void **state)
{
    (void)state;
    engine_rotor r = ols();
    engine_observer o = dir(3.25, 150, 45);
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, &o, 1, NULL, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double p[64];
    unsigned char fx[16];
    effects_defaults(p, fx);
    engine_result res;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    const double *b = res.component_pa[ENGINE_COMP_BVI];
    assert_non_null(b);
    engine_metrics m;
    engine_metrics_compute_blades(b, 1024, res.period_s, 2, &m);
    printf("   bvi component: peak-to-peak %.3f Pa, BVISPL %.1f dB, LFSPL %.1f dB; total BVISPL %.1f dB\n",
           m.peak_to_peak_pa, m.bvispl_db, m.lfspl_db, res.metrics[0].bvispl_db);
    assert_true(m.peak_to_peak_pa > 0.0);
    for (int c = 0; c < ENGINE_NCOMP; c++) {
        const double *q = res.component_pa[c];
        if (!q) continue;
        double s = 0;
        for (int k = 0; k < 1024; k++) s += q[k];
        assert_true(fabs(s / 1024) < 1e-12 * (1 + m.peak_to_peak_pa));
    }
    fx[EFFECTS_BVI] = 0;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    assert_null(res.component_pa[ENGINE_COMP_BVI]);
    engine_workspace_free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(registry),
        cmocka_unit_test(validation),
        cmocka_unit_test(loading_basis_linear),
        cmocka_unit_test(tail_rotor_harmonics),
        cmocka_unit_test(ground_reflection_on_plane),
        cmocka_unit_test(bvi_component),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
