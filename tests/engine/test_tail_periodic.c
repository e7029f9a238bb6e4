/*
 * test_tail_periodic.c — the tail rotor's record over one main-rotor
 * revolution when the tail's blade passages per main revolution
 * (speed_ratio x blades) are not a whole number (issue 16, item 6).
 *
 * The true tail signal then is not periodic over the main revolution, and
 * the DFT of one revolution smears its tones into every line and metric.
 * The engine evaluates the tail over its own revolution and places each of
 * its harmonics at the nearest main-rotor harmonic (error <= half a line).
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

#define NS 1024

static const engine_condition base = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static engine_workspace *tail_ws(double ratio)
{
    engine_rotor r = ols_blade();
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, ratio, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    const double az = 20 * M_PI / 180, el = 10 * M_PI / 180; /* aft, toward the tail rotor */
    engine_observer o = {3.25 * cos(el) * cos(az), 3.25 * cos(el) * sin(az), -3.25 * sin(el)};
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, &o, 1, NULL, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    return ws;
}

/* The tail component alone (every other effect off), tail phase in deg. */
static const double *tail_eval(engine_workspace *ws, double phase_deg)
{
    double p[EFFECTS_MAX_PARAMS];
    unsigned char fx[EFFECTS_MAX_PARAMS];
    effects_defaults(p, fx);
    memset(fx, 0, sizeof fx);
    fx[EFFECTS_TAIL_ROTOR] = 1;
    p[EFFECTS_P_TAIL_PHASE] = phase_deg;
    engine_result res;
    char err[256];
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    assert_int_equal(res.samples, NS);
    assert_non_null(res.component_pa[ENGINE_COMP_TAIL_ROTOR]);
    return res.component_pa[ENGINE_COMP_TAIL_ROTOR];
}

/* Share of the record's energy off the lines nearest the tail's blade-passage
 * harmonics k bpf (k >= 1), bpf in lines per main revolution. */
static double off_line_share(const double *p, double bpf)
{
    static double a[NS / 2 + 1];
    assert_int_equal(engine_harmonics(p, NS, a, NULL), 0);
    double on = 0.0, all = 0.0;
    for (int h = 1; h <= NS / 2; h++) {
        double e = a[h] * a[h];
        all += e;
        double k = nearbyint(h / bpf);
        if (k >= 1 && fabs(k * bpf - h) <= 0.5) on += e;
    }
    return (all - on) / all;
}

static double mean_square(const double *p, int n)
{
    double m = 0.0, s = 0.0;
    for (int k = 0; k < n; k++) m += p[k];
    m /= n;
    for (int k = 0; k < n; k++) s += (p[k] - m) * (p[k] - m);
    return s / n;
}

/* (1) a non-integer number of tail blade passages per revolution: the energy
 * sits at the tail's blade-passage harmonics, nothing between them. */
static void no_leakage(void **state)
{
    (void)state;
    const double ratios[] = {5.2, 4.37};
    for (int i = 0; i < 2; i++) {
        engine_workspace *ws = tail_ws(ratios[i]);
        double share = off_line_share(tail_eval(ws, 0.0), 2.0 * ratios[i]);
        printf("   speed ratio %.2f (%.2f tail blade passages / rev): %.3g of the energy between the tail's "
               "blade-passage harmonics\n",
               ratios[i], 2.0 * ratios[i], share);
        assert_true(share < 1e-6);
        engine_workspace_free(ws);
    }
}

/* (2) the tail component's level equals the mean square of the true signal
 * over a long record: p(t) of the tail depends on t only through its blade
 * angle ratio t + phase (steady loads, steady medium), so sample 0 of an
 * evaluation at phase + ratio t is the signal at time t. 1500 such samples
 * 13 / 1024 of a revolution apart span 19 main revolutions (166 tail blade
 * passages at 4.37), incommensurate with the tail. */
static void level_of_long_record(void **state)
{
    (void)state;
    const double ratio = 4.37;
    engine_workspace *ws = tail_ws(ratio);
    static double rec[NS], lng[1500];
    memcpy(rec, tail_eval(ws, 0.0), sizeof rec);
    for (int j = 0; j < 1500; j++) {
        double t = 2.0 * M_PI * 13.0 * j / NS;
        lng[j] = tail_eval(ws, fmod(ratio * t, 2.0 * M_PI) * 180.0 / M_PI)[0];
    }
    double l_eng = 10.0 * log10(mean_square(rec, NS)), l_long = 10.0 * log10(mean_square(lng, 1500));
    printf("   tail level (dB re 1 Pa^2): engine %.3f, long record %.3f (difference %.3f dB)\n", l_eng, l_long,
           l_eng - l_long);
    assert_true(fabs(l_eng - l_long) < 0.1);
    engine_workspace_free(ws);
}

/* (3) an integer number of blade passages keeps the one-revolution record of
 * the true signal (unchanged path); the placed record of a ratio 1e-8 away
 * (placement path) is the same signal, so the two paths join continuously. */
static void integer_ratio(void **state)
{
    (void)state;
    static double a[NS];
    engine_workspace *w5 = tail_ws(5.0), *wn = tail_ws(5.0 * (1.0 + 1e-8));
    memcpy(a, tail_eval(w5, 30.0), sizeof a);
    const double *b = tail_eval(wn, 30.0);
    double d = 0.0, s = 0.0;
    for (int k = 0; k < NS; k++) {
        d += (a[k] - b[k]) * (a[k] - b[k]);
        s += a[k] * a[k];
    }
    double share = off_line_share(a, 10.0);
    printf("   ratio 5: %.3g of the energy off the 10/rev lines; ratio 5(1 + 1e-8) placed: rms difference %.3g of "
           "the rms\n",
           share, sqrt(d / s));
    assert_true(share < 1e-6);
    assert_true(sqrt(d / s) < 1e-6);
    engine_workspace_free(w5);
    engine_workspace_free(wn);
}

/* (5) tones at different frequencies do not interfere over a long time: with
 * every default effect and the tail at 4.37 (no tail line truly on a main
 * rotor line below harmonic 437), the total's OASPL and dBA are the power sums
 * of the main rotor's (tail off) and the tail component's own. */
static void total_is_power_sum(void **state)
{
    (void)state;
    engine_workspace *ws = tail_ws(4.37);
    double p[EFFECTS_MAX_PARAMS];
    unsigned char fx[EFFECTS_MAX_PARAMS];
    effects_defaults(p, fx);
    fx[EFFECTS_TAIL_ROTOR] = 0;
    engine_result res;
    char err[256];
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    const engine_metrics m0 = res.metrics[0];
    fx[EFFECTS_TAIL_ROTOR] = 1;
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    engine_metrics mt;
    assert_int_equal(engine_metrics_compute_blades(res.component_pa[ENGINE_COMP_TAIL_ROTOR], NS, res.period_s, 2, &mt),
                     0);
    double oa = 10.0 * log10(pow(10.0, m0.oaspl_db / 10) + pow(10.0, mt.oaspl_db / 10));
    double da = 10.0 * log10(pow(10.0, m0.dba / 10) + pow(10.0, mt.dba / 10));
    printf("   OASPL main %.3f + tail %.3f: power sum %.3f, engine %.3f; dBA %.3f + %.3f: %.3f, engine %.3f\n",
           m0.oaspl_db, mt.oaspl_db, oa, res.metrics[0].oaspl_db, m0.dba, mt.dba, da, res.metrics[0].dba);
    assert_true(fabs(res.metrics[0].oaspl_db - oa) < 0.005);
    assert_true(fabs(res.metrics[0].dba - da) < 0.005);
    engine_workspace_free(ws);
}

/* (4) the source stage's rotor (radiated into the same component) is
 * treated as the tail: a small 2-bladed rotor at 2.185 times the main speed
 * (4.37 blade passages per main revolution) with a steady thrust. */
static int g_src_rate_on;
static int h_src(void *s, const effects_context *c, effects_source *q, char *err, size_t n)
{
    (void)s, (void)c, (void)err, (void)n;
    if (!g_src_rate_on) return 0;
    q->active = 1;
    q->blades = 2;
    q->nsections = q->main_nsections;
    for (int k = 0; k < q->nsections; k++) {
        q->r[k] = 0.3 * q->main_r[k];
        q->dr[k] = 0.3 * q->main_dr[k];
        q->area[k] = 0.09 * q->main_area[k];
        q->normal[k] = 1e-4;
    }
    q->hub[0] = -1.2;
    q->e1[0] = 1.0;
    q->e2[1] = 1.0;
    q->rate = 2.185;
    return 0;
}
static const effects_hooks hk_src = {.source = h_src};
static const effects_effect fx_src = {"t_src", "test", "test", "tail_rotor", 0, -1, NULL, 0, &hk_src, NULL, 0};
static int e_src = -1;

static void source_rotor(void **state)
{
    (void)state;
    engine_workspace *ws = tail_ws(5.0);
    double p[EFFECTS_MAX_PARAMS];
    unsigned char fx[EFFECTS_MAX_PARAMS];
    effects_defaults(p, fx);
    memset(fx, 0, sizeof fx);
    fx[e_src] = 1;
    g_src_rate_on = 1;
    engine_result res;
    char err[256];
    if (engine_evaluate(ws, &base, p, fx, &res, err, sizeof err)) fail_msg("%s", err);
    g_src_rate_on = 0;
    const double *c = res.component_pa[ENGINE_COMP_TAIL_ROTOR];
    assert_non_null(c);
    double share = off_line_share(c, 4.37);
    printf("   source-stage rotor, 4.37 blade passages / rev: %.3g of the energy between its blade-passage "
           "harmonics (rms %.3g Pa)\n",
           share, sqrt(mean_square(c, NS)));
    assert_true(mean_square(c, NS) > 1e-6);
    assert_true(share < 1e-6);
    engine_workspace_free(ws);
}

int main(void)
{
    e_src = effects_register(&fx_src);
    if (e_src < 0) {
        fprintf(stderr, "effects_register failed\n");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(no_leakage),   cmocka_unit_test(level_of_long_record), cmocka_unit_test(integer_ratio),
        cmocka_unit_test(source_rotor), cmocka_unit_test(total_is_power_sum),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
