/*
 * test_hooks.c — the geometry and source hook stages of effects.h (issue 15):
 * each exercised by a test effect registered with effects_register, checked
 * against an independent expectation (linearity in the circulation, a
 * cancelling counter-rotating vortex, the reported wake geometry and
 * translation invariance, an equivalent model core, the propagation delay of
 * a displaced source, coherent doubling by a copied source, error messages),
 * and the two catalogue effects written on them: blade_motion (coning moves
 * the sections by r sin beta0 and the release points by rr sin beta0) and
 * control_inputs (a 2/rev pitch input gives the thin-aerofoil 2/rev load at
 * the input's phase).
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

/* ---- test effects: what each hook does is set here before an evaluation */
static double g_mul = 1.0, g_extra = 0.0, g_extra_r = 0.0, g_extra_core = 0.0, g_wdz = 0.0, g_rc = 0.0, g_bdz = 0.0;
static int g_src, g_fail_stage = -1, g_calls[5];
static int e_circ, e_wake, e_core, e_blade, e_src, e_fail, e_growth;

static int h_circ(void *s, const effects_context *c, effects_circulation *q, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    g_calls[1]++;
    for (int j = 0; j < q->nazimuth; j++) q->mul[j] *= g_mul;
    if (g_extra != 0.0 && q->nextra < EFFECTS_MAX_EXTRA_VORTICES)
        q->extra[q->nextra++] = (effects_vortex){g_extra, g_extra_r, g_extra_core};
    return 0;
}
static int h_wake(void *s, const effects_context *c, effects_wake *w, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    g_calls[2]++;
    for (int k = 0; k < w->nages * w->nazimuth; k++) w->dz[k] += g_wdz;
    return 0;
}
static int h_core(void *s, const effects_context *c, effects_core *q, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    g_calls[3]++;
    for (int k = 0; k < q->nsegments; k++) q->rc[k] = g_rc;
    return 0;
}
static int h_blade(void *s, const effects_context *c, effects_blade *b, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    g_calls[0]++;
    for (int k = 0; k < b->nazimuth * b->nsections; k++) b->dz[k] += g_bdz;
    return 0;
}
static int h_src(void *s, const effects_context *c, effects_source *q, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    g_calls[4]++;
    if (!g_src) return 0;
    /* a copy of the main rotor: same strips, frame, speed and phase, no loads */
    q->active = 1;
    q->blades = q->main_blades;
    q->nsections = q->main_nsections;
    for (int k = 0; k < q->nsections; k++) {
        q->r[k] = q->main_r[k];
        q->dr[k] = q->main_dr[k];
        q->area[k] = q->main_area[k];
    }
    q->e1[0] = 1.0;
    q->e2[1] = 1.0;
    q->rate = 1.0;
    return 0;
}
static int fail_if(int stage, char *err, size_t n)
{
    if (g_fail_stage != stage) return 0;
    snprintf(err, n, "test hook failure at stage %d", stage);
    return ENGINE_EINVAL;
}
static int f_blade(void *s, const effects_context *c, effects_blade *b, char *err, size_t n)
{
    (void)s, (void)c, (void)b;
    return fail_if(0, err, n);
}
static int f_circ(void *s, const effects_context *c, effects_circulation *q, char *err, size_t n)
{
    (void)s, (void)c, (void)q;
    return fail_if(1, err, n);
}
static int f_wake(void *s, const effects_context *c, effects_wake *w, char *err, size_t n)
{
    (void)s, (void)c, (void)w;
    return fail_if(2, err, n);
}
static int f_core(void *s, const effects_context *c, effects_core *q, char *err, size_t n)
{
    (void)s, (void)c, (void)q;
    return fail_if(3, err, n);
}
static int f_src(void *s, const effects_context *c, effects_source *q, char *err, size_t n)
{
    (void)s, (void)c, (void)q;
    return fail_if(4, err, n);
}

/* core_growth written as a user writes it: eq. 2.36, r_c = sqrt(r0^2 + 4 Cv age), on the core stage */
static int h_growth(void *s, const effects_context *c, effects_core *q, char *err, size_t n)
{
    (void)s, (void)err, (void)n;
    const double r0 = c->params[EFFECTS_P_R0], cv = c->params[EFFECTS_P_CV];
    for (int k = 0; k < q->nsegments; k++) q->rc[k] = sqrt(r0 * r0 + 4.0 * cv * (q->age[k] > 0.0 ? q->age[k] : 0.0));
    return 0;
}
static const effects_hooks hk_growth = {.core = h_growth};

static const effects_hooks hk_circ = {.circulation = h_circ}, hk_wake = {.wake = h_wake}, hk_core = {.core = h_core},
                           hk_blade = {.blade = h_blade}, hk_src = {.source = h_src},
                           hk_fail = {.blade = f_blade,
                                      .circulation = f_circ,
                                      .wake = f_wake,
                                      .core = f_core,
                                      .source = f_src};
#define FX(nm, hk)                                              \
    {                                                           \
        nm, "test", "test", "bvi", 0, -1, NULL, 0, &hk, NULL, 0 \
    }
static const effects_effect fx_circ = FX("t_circ", hk_circ), fx_wake = FX("t_wake", hk_wake),
                            fx_core = FX("t_core", hk_core), fx_blade = FX("t_blade", hk_blade),
                            fx_src = FX("t_src", hk_src), fx_fail = FX("t_fail", hk_fail),
                            fx_growth = FX("t_growth", hk_growth);

/* ---- setup */

static const engine_condition base = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0, {0}, {0}};

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

static double P[EFFECTS_MAX_PARAMS];
static unsigned char F[EFFECTS_MAX_PARAMS];

/* Defaults with only bvi (and its default sub-effects) radiating. */
static void bvi_only(void)
{
    effects_defaults(P, F);
    F[EFFECTS_THICKNESS] = F[EFFECTS_LOADING] = 0;
    g_mul = 1.0;
    g_extra = g_wdz = g_rc = g_bdz = 0.0;
    g_src = 0;
    g_fail_stage = -1;
}

static engine_workspace *ws_bvi(engine_observer *o, int nobs)
{
    engine_rotor r = ols_blade();
    engine_options opt = {0};
    opt.samples = 512;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, o, nobs, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    return ws;
}

/* The component c of observer set into out[nobs * N]; returns N. */
static int eval_comp(engine_workspace *ws, const engine_condition *c, int comp, double *out)
{
    engine_result res;
    char err[256];
    if (engine_evaluate(ws, c, P, F, &res, err, sizeof err)) fail_msg("%s", err);
    const double *p = comp < 0 ? res.pressure_pa : res.component_pa[comp];
    assert_non_null(p);
    memcpy(out, p, sizeof(double) * res.nobs * res.samples);
    return res.samples;
}

static double maxabs(const double *a, int n)
{
    double m = 0.0;
    for (int k = 0; k < n; k++) m = fabs(a[k]) > m ? fabs(a[k]) : m;
    return m;
}

static double maxdiff(const double *a, const double *b, double k, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++) m = fabs(a[i] - k * b[i]) > m ? fabs(a[i] - k * b[i]) : m;
    return m;
}

#define NOBS 3
static double b0[NOBS * 512], b1[NOBS * 512], b2[NOBS * 512];

/* Circulation hook: the BVI pressure is linear in Gamma at fixed geometry
 * (bvi.h), so a multiplier of 2 doubles the bvi component; a counter-rotating
 * extra vortex of the same strength, radius and core cancels it. */
static void circulation_hook(void **state)
{
    (void)state;
    engine_observer o[NOBS] = {dir(3.25, 150, 30), dir(3.25, 120, 45), dir(4.0, 200, 10)};
    engine_workspace *ws = ws_bvi(o, NOBS);
    bvi_only();
    F[EFFECTS_CORE_GROWTH] = 0; /* the extra vortex's core is constant: the same as the tip vortex's */
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, b0) * NOBS;
    F[e_circ] = 1;
    g_mul = 2.0;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    double m0 = maxabs(b0, N), d = maxdiff(b1, b0, 2.0, N);
    printf("circulation x2: bvi peak %.4g Pa -> %.4g Pa, |p2 - 2 p1| max %.3g Pa\n", m0, maxabs(b1, N), d);
    assert_true(m0 > 0.1);
    assert_true(d < 1e-9 * m0);
    g_mul = 1.0;
    g_extra = -1.0;
    g_extra_r = P[EFFECTS_P_RR];
    g_extra_core = P[EFFECTS_P_R0];
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    printf("counter-rotating copy of the tip vortex: bvi peak %.3g Pa (alone %.4g Pa)\n", maxabs(b1, N), m0);
    assert_true(maxabs(b1, N) < 1e-9 * m0);
    /* a same-sense extra vortex at the same place doubles it, like the multiplier */
    g_extra = 1.0;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    assert_true(maxdiff(b1, b0, 2.0, N) < 1e-9 * m0);
    engine_workspace_free(ws);
}

/* Wake hook: a displacement of one core radius moves every reported node of
 * the tip vortex by exactly that (the blades unmoved: the miss distance
 * changes by it), changes the bvi pressure, and a rigid translation of the
 * blade and its release points by the same amount restores it (only the
 * relative position matters). */
static void wake_hook(void **state)
{
    (void)state;
    engine_observer o[NOBS] = {dir(3.25, 150, 30), dir(3.25, 120, 45), dir(4.0, 200, 10)};
    engine_workspace *ws = ws_bvi(o, NOBS);
    bvi_only();
    const double R = ols_blade().radius_m, h = P[EFFECTS_P_R0];
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, b0) * NOBS;
    enum { M = 4000 };
    static double x0[M], y0[M], z0[M], c0[M], a0[M], x1[M], y1[M], z1[M], c1[M], a1[M];
    int np = 0;
    char err[256];
    if (engine_tip_vortex(ws, &base, P, F, 0, M, x0, y0, z0, c0, a0, &np, err, sizeof err)) fail_msg("%s", err);
    F[e_wake] = 1;
    g_wdz = h;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    if (engine_tip_vortex(ws, &base, P, F, 0, M, x1, y1, z1, c1, a1, &np, err, sizeof err)) fail_msg("%s", err);
    double worst = 0.0;
    for (int k = 0; k < np && k < M; k++) {
        worst = fmax(worst, fabs(z1[k] - z0[k] - h * R));
        assert_true(x1[k] == x0[k] && y1[k] == y0[k]);
    }
    double m0 = maxabs(b0, N), d = maxdiff(b1, b0, 1.0, N);
    printf("wake dz = r0 = %.4f R: reported node z moved by r0 R within %.2g m; bvi changed by %.3g Pa of %.4g Pa\n", h,
           worst, d, m0);
    assert_true(worst < 1e-12 * R);
    assert_true(d > 0.01 * m0);
    /* blade hook: sections and release points up by h, the wake hook's h on
     * top: the wake-induced section loads are those of the wake hook alone
     * (only the relative position matters; the radiated pressure differs, the
     * sources having moved) */
    int ns, na;
    const double *rr, *cn;
    static double cn1[1024 * 64];
    assert_int_equal(engine_section_loads(ws, &ns, &na, &rr, &cn, err, sizeof err), 0);
    memcpy(cn1, cn, sizeof(double) * ns * na);
    F[e_blade] = 1;
    g_bdz = h;
    g_wdz = h;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b2);
    assert_int_equal(engine_section_loads(ws, &ns, &na, &rr, &cn, err, sizeof err), 0);
    double d2 = maxdiff(cn, cn1, 1.0, ns * na), l1 = maxabs(cn1, ns * na);
    printf("blade and release points translated by r0 as well: section loads differ by %.3g of %.4g C_n M^2 "
           "(translation invariance)\n",
           d2, l1);
    assert_true(d2 < 1e-9 * l1);
    engine_workspace_free(ws);
}

/* Core hook: a constant core radius from the hook gives exactly the model's
 * result with r0 set to it and core growth off. */
static void core_hook(void **state)
{
    (void)state;
    engine_observer o[NOBS] = {dir(3.25, 150, 30), dir(3.25, 120, 45), dir(4.0, 200, 10)};
    engine_workspace *ws = ws_bvi(o, NOBS);
    bvi_only();
    const double rc = 0.031;
    P[EFFECTS_P_R0] = rc;
    F[EFFECTS_CORE_GROWTH] = 0;
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, b0) * NOBS;
    bvi_only(); /* growth on, default r0: the hook overrides both */
    F[e_core] = 1;
    g_rc = rc;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    double m0 = maxabs(b0, N), d = maxdiff(b1, b0, 1.0, N);
    printf("core hook rc = %.3f R vs model r0 = %.3f R, growth off: |dp| %.3g Pa of %.4g Pa\n", rc, rc, d, m0);
    assert_true(d < 1e-9 * m0);
    /* and it is not the default model's result */
    F[e_core] = 0;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b2);
    assert_true(maxdiff(b2, b1, 1.0, N) > 1e-3 * m0);
    engine_workspace_free(ws);
}

/* The built-in core_growth is a switch inside the wake model (engine/effects.c says why it is not a hook);
 * its physics on the wake-induced loads is exactly a core hook: eq. 2.36 written as a user would, with the
 * switch off, gives the bvi pressure of the switch on (the segment cores at their mid ages are the same
 * numbers), and differs from the switch off alone. */
static void core_growth_as_a_hook(void **state)
{
    (void)state;
    engine_observer o[NOBS] = {dir(3.25, 150, 30), dir(3.25, 120, 45), dir(4.0, 200, 10)};
    engine_workspace *ws = ws_bvi(o, NOBS);
    bvi_only();
    P[EFFECTS_P_CV] = 4.0 * P[EFFECTS_P_CV]; /* a growth that shows */
    F[EFFECTS_CORE_GROWTH] = 1;
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, b0) * NOBS;
    F[EFFECTS_CORE_GROWTH] = 0;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b2);
    F[e_growth] = 1;
    eval_comp(ws, &base, ENGINE_COMP_BVI, b1);
    double m0 = maxabs(b0, N), d = maxdiff(b1, b0, 1.0, N), off = maxdiff(b2, b0, 1.0, N);
    printf("core_growth as a user core hook vs the built-in switch: |dp| %.3g Pa of %.4g Pa (switch off: %.3g Pa)\n", d,
           m0, off);
    assert_true(d <= 1e-12 * m0);
    assert_true(off > 1e-2 * m0);
    engine_workspace_free(ws);
}

/* Phase (rad) of harmonic h of p[N] (of cos(h Omega t + phase)). */
static double harmonic_phase(const double *p, int N, int h)
{
    double a = 0.0, b = 0.0;
    for (int k = 0; k < N; k++) {
        a += p[k] * cos(2.0 * M_PI * h * k / N);
        b += p[k] * sin(2.0 * M_PI * h * k / N);
    }
    return atan2(-b, a);
}

/* Blade hook, radiation: the blades translated up by dz reach an observer at
 * elevation el below the plane (far field, hover) dz sin(el) / c later:
 * the blade-passage harmonic of the thickness noise lags by b Omega dz
 * sin(el) / c. Both thickness models. */
static void blade_hook_moves_source(void **state)
{
    (void)state;
    engine_rotor r = ols_blade();
    const double R = r.radius_m, el = 40.0, D = 60.0 * R, dz = 0.04;
    engine_observer o[1] = {dir(D, 200, el)};
    engine_condition c = base;
    c.mu = 0.0;
    c.lambda = 0.06;
    for (int model = 0; model < 2; model++) {
        engine_options opt = {0};
        opt.samples = 512;
        opt.thickness_model = model ? ENGINE_THICKNESS_COMPACT : ENGINE_THICKNESS_CHORDWISE;
        char err[256];
        engine_workspace *ws = engine_workspace_alloc(&r, o, 1, &opt, err, sizeof err);
        if (!ws) fail_msg("%s", err);
        bvi_only();
        F[EFFECTS_THICKNESS] = 1;
        F[EFFECTS_BVI] = 0;
        int N = eval_comp(ws, &c, ENGINE_COMP_THICKNESS, b0);
        F[e_blade] = 1;
        g_bdz = dz;
        eval_comp(ws, &c, ENGINE_COMP_THICKNESS, b1);
        eval_comp(ws, &c, ENGINE_COMP_THICKNESS, b2); /* warm (cached geometry): the same */
        assert_true(maxdiff(b2, b1, 1.0, N) <= 1e-12 * maxabs(b1, N));
        const int b = r.blades;
        double dphi = harmonic_phase(b0, N, b) - harmonic_phase(b1, N, b);
        dphi -= 2.0 * M_PI * round(dphi / (2.0 * M_PI));
        double want = b * dz * sin(el * M_PI / 180.0) * c.mach_hover; /* b Omega dt, dt = dz R sin(el) / a0 */
        printf("%s thickness: blade-passage phase lag %.5f rad, expected b dz sin(el) M_H = %.5f rad\n",
               model ? "compact" : "chordwise", dphi, want);
        assert_true(fabs(dphi - want) < 0.03 * want);
        engine_workspace_free(ws);
    }
}

/* Source hook: an extra source that is a copy of the rotor (coherent) doubles
 * the pressure. */
static void source_hook(void **state)
{
    (void)state;
    engine_rotor r = ols_blade();
    engine_observer o[2] = {dir(3.25, 150, 30), dir(10.0, 60, 5)};
    engine_options opt = {0};
    opt.samples = 512;
    opt.thickness_model = ENGINE_THICKNESS_COMPACT;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, o, 2, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    bvi_only();
    F[EFFECTS_THICKNESS] = 1;
    F[EFFECTS_BVI] = 0;
    int N = eval_comp(ws, &base, -1, b0) * 2;
    F[e_src] = 1;
    g_src = 1;
    eval_comp(ws, &base, -1, b1);
    double m0 = maxabs(b0, N), d = maxdiff(b1, b0, 2.0, N);
    printf("source hook, a copy of the rotor: total %.4g Pa -> %.4g Pa, |p - 2 p0| %.3g Pa\n", m0, maxabs(b1, N), d);
    assert_true(m0 > 1.0);
    assert_true(d < 1e-9 * m0);
    engine_workspace_free(ws);
}

/* A hook returning an error fails the evaluation with its status and message,
 * at every stage. */
static void hook_errors(void **state)
{
    (void)state;
    engine_observer o[1] = {dir(3.25, 150, 30)};
    engine_workspace *ws = ws_bvi(o, 1);
    bvi_only();
    F[e_fail] = 1;
    engine_result res;
    for (int st = 0; st < 5; st++) {
        char err[256] = "";
        g_fail_stage = st;
        int rc = engine_evaluate(ws, &base, P, F, &res, err, sizeof err);
        char want[64];
        snprintf(want, sizeof want, "test hook failure at stage %d", st);
        printf("stage %d: rc %d, \"%s\"\n", st, rc, err);
        assert_int_equal(rc, ENGINE_EINVAL);
        assert_non_null(strstr(err, want));
    }
    g_fail_stage = -1;
    char err[256];
    assert_int_equal(engine_evaluate(ws, &base, P, F, &res, err, sizeof err), 0);
    engine_workspace_free(ws);
}

/* blade_motion: coning beta0 moves every section by r sin beta0 (the hook's
 * output, against the analytic r sin beta0) and every tip-vortex node by
 * rr sin beta0 (the release point at the roll-up radius, reported). */
static void blade_motion_coning(void **state)
{
    (void)state;
    const double beta0 = 3.0, sb = sin(beta0 * M_PI / 180.0);
    bvi_only();
    P[EFFECTS_P_BLADE_MOTION + 2] = beta0;
    effects_context ctx = {base.mu, base.mach_hover, base.ct, base.lambda, 0.0, P, F, EFFECTS_P_BLADE_MOTION, NULL, 0};
    enum { NA = 8, NS = 5 };
    double r[NS] = {0.2, 0.4, 0.6, 0.8, 1.0}, ch[NS] = {0.05, 0.05, 0.05, 0.05, 0.05};
    double dp[4 * NA * NS] = {0}, dz[NA * NS] = {0}, sl[NA * NS] = {0};
    effects_blade b = {4, NA, NS, r, ch, base.mu, dp, dz, sl};
    char err[256];
    assert_int_equal(effects_get(EFFECTS_BLADE_MOTION)->hooks->blade(NULL, &ctx, &b, err, sizeof err), 0);
    for (int i = 0; i < NA; i++)
        for (int s = 0; s < NS; s++) {
            assert_true(fabs(dz[i * NS + s] - r[s] * sb) < 1e-15);
            assert_true(fabs(sl[i * NS + s] - sb) < 1e-15);
        }
    /* through the engine: the reported wake moves by rr sin beta0 */
    engine_observer o[1] = {dir(3.25, 150, 30)};
    engine_workspace *ws = ws_bvi(o, 1);
    const double R = ols_blade().radius_m;
    enum { M = 4000 };
    static double x0[M], y0[M], z0[M], c0[M], a0[M], z1[M];
    int np = 0;
    P[EFFECTS_P_BLADE_MOTION + 2] = 0.0;
    if (engine_tip_vortex(ws, &base, P, F, 1, M, x0, y0, z0, c0, a0, &np, err, sizeof err)) fail_msg("%s", err);
    F[EFFECTS_BLADE_MOTION] = 1;
    if (engine_tip_vortex(ws, &base, P, F, 1, M, x0, y0, z1, c0, a0, &np, err, sizeof err)) fail_msg("%s", err);
    for (int k = 0; k < np && k < M; k++) assert_true(z1[k] == z0[k]); /* on with beta0 = 0: nothing moves */
    P[EFFECTS_P_BLADE_MOTION + 2] = beta0;
    if (engine_tip_vortex(ws, &base, P, F, 1, M, x0, y0, z1, c0, a0, &np, err, sizeof err)) fail_msg("%s", err);
    double worst = 0.0, want = P[EFFECTS_P_RR] * sb * R;
    for (int k = 0; k < np && k < M; k++) worst = fmax(worst, fabs(z1[k] - z0[k] - want));
    printf("blade_motion coning %.1f deg: wake nodes moved by rr R sin(beta0) = %.4f m within %.2g m\n", beta0, want,
           worst);
    assert_true(worst < 1e-12 * R);
    /* and the bvi pressure changes (the sections move by r sin beta0, the wake by rr sin beta0) */
    double q0[512], q1[512];
    F[EFFECTS_BLADE_MOTION] = 0;
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, q0);
    F[EFFECTS_BLADE_MOTION] = 1;
    eval_comp(ws, &base, ENGINE_COMP_BVI, q1);
    assert_true(maxdiff(q1, q0, 1.0, N) > 1e-3 * maxabs(q0, N));
    engine_workspace_free(ws);
}

/* control_inputs: theta2 cos(2 psi - phi2) of pitch gives, by thin-aerofoil
 * theory dL = pi c U |U| dtheta with U = r + mu sin psi > 0, the 2/rev load
 * pi c (r^2 + mu^2 / 2) theta2 at phase phi2, i.e. C_n M^2 = 2 M_H^2 dL / c of
 * amplitude 2 pi M_H^2 (r^2 + mu^2 / 2) theta2 (the wake-induced loads carry
 * no harmonics 0..5, bvi_effect.c), and moves the released circulation (the
 * bvi pressure changes). */
static void control_inputs_2rev(void **state)
{
    (void)state;
    engine_observer o[1] = {dir(3.25, 150, 30)};
    engine_workspace *ws = ws_bvi(o, 1);
    bvi_only();
    F[EFFECTS_LOADING] = 1;
    char err[256];
    engine_result res;
    int ns, na;
    const double *rr, *cn;
    static double cn0[1024 * 64];
    double q0[512], q1[512];
    int N = eval_comp(ws, &base, ENGINE_COMP_BVI, q0);
    assert_int_equal(engine_section_loads(ws, &ns, &na, &rr, &cn, err, sizeof err), 0);
    memcpy(cn0, cn, sizeof(double) * ns * na);
    F[EFFECTS_CONTROL_INPUTS] = 1;
    engine_condition c = base;
    const double th = 1.0, phi = 30.0;
    int it = effects_input_index("control_inputs.theta2_deg"), ip = effects_input_index("control_inputs.phi2_deg");
    assert_true(it >= 0 && ip >= 0);
    c.inputs[it] = th;
    c.inputs[ip] = phi;
    c.input_given[it] = c.input_given[ip] = 1;
    if (engine_evaluate(ws, &c, P, F, &res, err, sizeof err)) fail_msg("%s", err);
    memcpy(q1, res.component_pa[ENGINE_COMP_BVI], sizeof(double) * N);
    assert_int_equal(engine_section_loads(ws, &ns, &na, &rr, &cn, err, sizeof err), 0);
    const double M2 = base.mach_hover * base.mach_hover, mu = base.mu;
    double worst = 0.0;
    for (int s = 0; s < ns; s++) {
        double a = 0.0, b = 0.0, a1 = 0.0, b1v = 0.0;
        for (int i = 0; i < na; i++) {
            double d = cn[(size_t)i * ns + s] - cn0[(size_t)i * ns + s], psi = 2.0 * M_PI * i / na;
            a += 2.0 * d * cos(2 * psi) / na;
            b += 2.0 * d * sin(2 * psi) / na;
            a1 += 2.0 * d * cos(psi) / na;
            b1v += 2.0 * d * sin(psi) / na;
        }
        double amp = hypot(a, b), ph = atan2(b, a) * 180.0 / M_PI; /* d = amp cos(2 psi - ph) */
        double want = 2.0 * M_PI * M2 * (rr[s] * rr[s] + 0.5 * mu * mu) * th * M_PI / 180.0;
        if (s == ns / 2 || s == ns - 1)
            printf("r = %.3f R: 2/rev C_n M^2 %.6f at %.3f deg, expected %.6f at %.1f deg (1/rev %.2g)\n", rr[s], amp,
                   ph, want, phi, hypot(a1, b1v));
        worst = fmax(worst, fabs(amp - want) / want);
        assert_true(fabs(ph - phi) < 1e-6);
    }
    assert_true(worst < 1e-9);
    double m0 = maxabs(q0, N), d = maxdiff(q1, q0, 1.0, N);
    printf("released circulation: bvi pressure changed by %.3g Pa of %.4g Pa\n", d, m0);
    assert_true(d > 1e-3 * m0);
    engine_workspace_free(ws);
}

int main(void)
{
    e_circ = effects_register(&fx_circ);
    e_wake = effects_register(&fx_wake);
    e_core = effects_register(&fx_core);
    e_blade = effects_register(&fx_blade);
    e_src = effects_register(&fx_src);
    e_fail = effects_register(&fx_fail);
    e_growth = effects_register(&fx_growth);
    if (e_circ < 0 || e_wake < 0 || e_core < 0 || e_blade < 0 || e_src < 0 || e_fail < 0 || e_growth < 0) {
        fprintf(stderr, "effects_register failed\n");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(circulation_hook),
        cmocka_unit_test(wake_hook),
        cmocka_unit_test(core_hook),
        cmocka_unit_test(blade_hook_moves_source),
        cmocka_unit_test(source_hook),
        cmocka_unit_test(hook_errors),
        cmocka_unit_test(blade_motion_coning),
        cmocka_unit_test(control_inputs_2rev),
        cmocka_unit_test(core_growth_as_a_hook),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
