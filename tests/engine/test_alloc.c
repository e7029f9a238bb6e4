/*
 * test_alloc.c — allocation-failure tests of the engine, as SQLite tests
 * them (tests/support/alloc_inject.h; linked with --wrap=malloc,... by the
 * Makefile): each operation is run with the k-th allocation failing, for
 * k = 1, 2, ... until a run completes with no failure injected. Every
 * failing run must report out of memory (ENGINE_ENOMEM, or NULL with an
 * "out of memory" message for an allocating constructor), never crash,
 * never succeed with different figures than the run without injection, and
 * leave no block allocated (the wrappers count; LeakSanitizer checks too
 * under `make test-asan`).
 *
 * Cases: a workspace with every effect (thickness, loading, bvi, tail rotor,
 * ground reflection) and its evaluations, the loading basis; the estimators
 * (linear, rbf, neural: fit with leave-one-out and the automatic
 * extrapolation choice, then evaluate); the conventional interpolation;
 * trim (which allocates nothing). The expectations are the engine's own
 * figures without injection: the property tested is that an allocation
 * failure is either reported or has no effect.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"
#include "engine/estim/conventional.h"
#include "engine/estim/estimate.h"
#include "engine/trim.h"
#include "tests/support/alloc_inject.h"

#define KMAX 100000 /* a bound on the loop, far above any case's count */

typedef struct {
    long points;   /* injection points: allocations of the run without failure */
    long reported; /* failing runs that reported out of memory */
    long absorbed; /* failing runs that succeeded with the reference figures (the failure was recovered) */
} tally;

static void report(const char *name, const tally *t)
{
    printf("   %-34s %4ld injection points: %ld reported out of memory, %ld absorbed\n", name, t->points, t->reported,
           t->absorbed);
}

/* ---- workspace and evaluations ---------------------------------------- */

static engine_rotor rotor(void)
{
    engine_rotor r = ols_blade();
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 5.5, 1.15, 0.0, 0.05, {0, 1, 0}};
    return r;
}

static const engine_condition cond = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
static const engine_observer obs[2] = {{1.6, 0.8, -2.7}, {-2.0, 1.5, -1.0}};

enum { NS = 64, NOBS = 2 };

static engine_options options(void)
{
    engine_options o = {0};
    o.samples = NS;
    o.azimuth_steps = 128;
    o.spanwise = 6;
    o.chordwise = 2;
    o.thickness_steps = 64;
    o.wake_revolutions = 1;
    return o;
}

typedef struct {
    double p1[NOBS * NS], p2[NOBS * NS], basis[EFFECTS_NCORE * NOBS * NS];
    int nbasis;
} engine_out;

static double params[EFFECTS_MAX_PARAMS];
static unsigned char fx[EFFECTS_MAX_PARAMS];

static void setup_params(void)
{
    effects_defaults(params, fx);
    for (int e = 0; e < effects_count(); e++) fx[e] = 1;
    params[EFFECTS_P_GROUND_HEIGHT] = 2.3;
    params[EFFECTS_P_TAIL_THRUST] = 0.1;
    params[EFFECTS_P_TNC(1)] = 0.03;
}

/* Allocate, evaluate twice (the second through the cached basis), the
 * loading basis; ENGINE_OK or the first failure's status. */
static int engine_run(engine_out *out, char *err, size_t n, int *null_ws)
{
    engine_options o = options();
    engine_rotor r = rotor();
    *null_ws = 0;
    engine_workspace *ws = engine_workspace_alloc(&r, obs, NOBS, &o, err, n);
    if (!ws) {
        *null_ws = 1;
        return engine_error_is_enomem(err) ? ENGINE_ENOMEM : ENGINE_EINVAL;
    }
    engine_result res;
    int rc = engine_evaluate(ws, &cond, params, fx, &res, err, n);
    if (!rc) {
        memcpy(out->p1, res.pressure_pa, sizeof out->p1);
        params[EFFECTS_P_TNS(2)] = 0.02;
        rc = engine_evaluate(ws, &cond, params, fx, &res, err, n);
        params[EFFECTS_P_TNS(2)] = 0.0;
    }
    if (!rc) {
        memcpy(out->p2, res.pressure_pa, sizeof out->p2);
        const double *b;
        rc = engine_loading_basis(ws, &cond, params, fx, &b, &out->nbasis, err, n);
        if (!rc) memcpy(out->basis, b, sizeof(double) * (size_t)out->nbasis * NOBS * NS);
    }
    engine_workspace_free(ws);
    return rc;
}

static void workspace_evaluate(void **state)
{
    (void)state;
    setup_params();
    static engine_out ref, got;
    char err[256] = "";
    int null_ws;
    long live0 = ai_live();
    ai_arm(0);
    if (engine_run(&ref, err, sizeof err, &null_ws)) fail_msg("reference run: %s", err);
    assert_int_equal(ai_live(), live0);
    tally t = {0};
    for (long k = 1; k < KMAX; k++) {
        memset(&got, 0, sizeof got);
        err[0] = '\0';
        ai_arm(k);
        int rc = engine_run(&got, err, sizeof err, &null_ws);
        ai_disarm();
        if (ai_live() != live0) {
            ai_print_site(stdout);
            fail_msg("k = %ld: %ld blocks leaked", k, ai_live() - live0);
        }
        if (!ai_fired()) {
            assert_int_equal(rc, ENGINE_OK);
            t.points = k - 1;
            break;
        }
        if (rc == ENGINE_OK) {
            /* an injected failure must not change a figure */
            size_t nb = sizeof(double) * (size_t)ref.nbasis * NOBS * NS;
            if (memcmp(got.p1, ref.p1, sizeof ref.p1) || memcmp(got.p2, ref.p2, sizeof ref.p2) ||
                got.nbasis != ref.nbasis || memcmp(got.basis, ref.basis, nb)) {
                ai_print_site(stdout);
                fail_msg("k = %ld: success with figures that differ from the reference", k);
            }
            t.absorbed++;
            continue;
        }
        if (rc != ENGINE_ENOMEM || !engine_error_is_enomem(err)) {
            ai_print_site(stdout);
            fail_msg("k = %ld: status %d (%s), message '%s', not out of memory", k, rc, engine_status_text(rc), err);
        }
        t.reported++;
    }
    report("workspace + evaluate + basis", &t);
    assert_true(t.points > 50); /* the workspace's arrays, the effect state, the metrics */
    assert_int_equal(t.reported + t.absorbed, t.points);
}

/* ---- estimators -------------------------------------------------------- */

/* 9 points of a smooth function of two governing parameters, 2 outputs. */
enum { NP = 9, DIM = 2, NOUT = 2 };
static double ex[NP * DIM], ey[NP * NOUT];

static void estimator_points(void)
{
    for (int i = 0; i < NP; i++) {
        double a = (i % 3) * 0.5 + 0.05 * (i / 3), b = (i / 3) * 0.4 + 0.03 * (i % 3);
        ex[2 * i] = a;
        ex[2 * i + 1] = b;
        ey[2 * i] = 1.0 + a - 0.5 * b + 0.2 * a * b;
        ey[2 * i + 1] = sin(a) + b * b;
    }
}

typedef struct {
    double y[NOUT * 2], loo[NP * NOUT];
    int has_loo, extrap[2];
} est_out;

static int estimator_run(estimate_method m, est_out *out, char *err, size_t n)
{
    estimate_options o;
    estimate_options_default(&o);
    o.loo = 1;
    o.extrap = ESTIMATE_EXTRAP_AUTO;
    o.nn_restarts = 1;
    o.nn_epochs = 15;
    o.nn_hidden1 = o.nn_hidden2 = 3;
    estimate_model *em = estimate_fit(m, ex, ey, NP, DIM, NOUT, &o, err, n);
    if (!em) return engine_error_is_enomem(err) ? ENGINE_ENOMEM : ENGINE_EINVAL;
    const double q[2][DIM] = {{0.4, 0.5}, {1.5, 1.1}}; /* inside, outside */
    int rc = 0;
    for (int j = 0; j < 2 && !rc; j++) rc = estimate_eval(em, q[j], out->y + NOUT * j, &out->extrap[j], err, n);
    const double *l = estimate_loo(em);
    out->has_loo = l != NULL;
    if (l) memcpy(out->loo, l, sizeof out->loo);
    estimate_free(em);
    return rc;
}

/* Bitwise equality, NaN equal to NaN. */
static int same(const double *a, const double *b, int n)
{
    for (int i = 0; i < n; i++)
        if (!(a[i] == b[i] || (isnan(a[i]) && isnan(b[i])))) return 0;
    return 1;
}

static void estimator_case(estimate_method m, const char *name)
{
    estimator_points();
    est_out ref, got;
    char err[256] = "";
    long live0 = ai_live();
    ai_arm(0);
    memset(&ref, 0, sizeof ref);
    if (estimator_run(m, &ref, err, sizeof err)) fail_msg("%s reference: %s", name, err);
    assert_int_equal(ai_live(), live0);
    tally t = {0};
    for (long k = 1; k < KMAX; k++) {
        memset(&got, 0, sizeof got);
        err[0] = '\0';
        ai_arm(k);
        int rc = estimator_run(m, &got, err, sizeof err);
        ai_disarm();
        if (ai_live() != live0) {
            ai_print_site(stdout);
            fail_msg("%s, k = %ld: %ld blocks leaked", name, k, ai_live() - live0);
        }
        if (!ai_fired()) {
            assert_int_equal(rc, 0);
            t.points = k - 1;
            break;
        }
        if (rc == 0) {
            if (!same(got.y, ref.y, NOUT * 2) || got.has_loo != ref.has_loo ||
                (ref.has_loo && !same(got.loo, ref.loo, NP * NOUT)) || got.extrap[0] != ref.extrap[0] ||
                got.extrap[1] != ref.extrap[1]) {
                ai_print_site(stdout);
                fail_msg("%s, k = %ld: success with figures that differ from the reference", name, k);
            }
            t.absorbed++;
            continue;
        }
        if (rc != ENGINE_ENOMEM || !engine_error_is_enomem(err)) {
            ai_print_site(stdout);
            fail_msg("%s, k = %ld: status %d, message '%s', not out of memory", name, k, rc, err);
        }
        t.reported++;
    }
    char label[64];
    snprintf(label, sizeof label, "estimate %s (fit, loo, auto, eval)", name);
    report(label, &t);
    assert_true(t.points > 5);
    assert_int_equal(t.reported + t.absorbed, t.points);
}

static void estimate_linear(void **state)
{
    (void)state;
    estimator_case(ESTIMATE_LINEAR, "linear");
}

static void estimate_rbf(void **state)
{
    (void)state;
    estimator_case(ESTIMATE_RBF, "rbf");
}

static void estimate_neural(void **state)
{
    (void)state;
    estimator_case(ESTIMATE_NEURAL, "neural");
}

/* ---- conventional interpolation, trim ---------------------------------- */

static void conventional(void **state)
{
    (void)state;
    const double s[3] = {0.01, 0.02, 0.03}, lv[3 * 2] = {80, 85, 82, 88, 84, 90};
    double ref[2], got[2];
    char err[128] = "";
    int ex0, ex1;
    ai_arm(0);
    assert_int_equal(conventional_interpolate(s, lv, 3, 2, 0.025, ref, &ex0, err, sizeof err), 0);
    tally t = {0};
    for (long k = 1; k < KMAX; k++) {
        ai_arm(k);
        int rc = conventional_interpolate(s, lv, 3, 2, 0.025, got, &ex1, err, sizeof err);
        ai_disarm();
        if (!ai_fired()) {
            assert_int_equal(rc, 0);
            assert_true(same(got, ref, 2) && ex1 == ex0);
            t.points = k - 1;
            break;
        }
        assert_int_equal(rc, ENGINE_ENOMEM);
        t.reported++;
    }
    report("conventional interpolation", &t);
    assert_int_equal(t.points, 3);
    assert_int_equal(t.reported, 3);
}

static void trim_allocates_nothing(void **state)
{
    (void)state;
    trim_flight f = {.airspeed_m_s = 30.0,
                     .flight_path_rad = -0.1,
                     .mass_kg = 1450,
                     .rotor_rpm = 394,
                     .density_kg_m3 = 1.225,
                     .sound_speed_m_s = 340.3,
                     .radius_m = 5.08,
                     .flat_plate_area_m2 = 1.0,
                     .solidity = 0.048,
                     .cd0 = 0.008};
    trim_result r;
    char err[128];
    ai_arm(1);
    int rc = trim_from_flight(&f, &r, err, sizeof err);
    ai_disarm();
    assert_int_equal(rc, 0);
    assert_false(ai_fired());
    assert_int_equal(ai_allocations(), 0);
    report("trim", &(tally){0});
}

/* ---- registry ---------------------------------------------------------- */

/* The compile-time parameter indices name the parameters the registry
 * lists there, and registration is refused while a workspace exists. */
static void registry_constants_and_guard(void **state)
{
    (void)state;
    assert_string_equal(effects_param_get(EFFECTS_P_TAIL_THRUST)->name, "tail_rotor.thrust_ratio");
    assert_string_equal(effects_param_get(EFFECTS_P_TAIL_DRAG)->name, "tail_rotor.drag_ratio");
    assert_string_equal(effects_param_get(EFFECTS_P_TAIL_PHASE)->name, "tail_rotor.phase_deg");
    assert_string_equal(effects_param_get(EFFECTS_P_GROUND_HEIGHT)->name, "ground_reflection.height_m");
    assert_int_equal(effects_param_first(EFFECTS_TAIL_ROTOR), EFFECTS_P_TAIL_THRUST);
    assert_int_equal(effects_param_first(EFFECTS_GROUND_REFLECTION), EFFECTS_P_GROUND_HEIGHT);
    static const effects_param xp[] = {{"alloc_test.x", "", "a test parameter", 0.0, -1.0, 1.0, 0}};
    static const effects_effect xe = {"alloc_test", "a test effect", "none", "bvi", 0, -1, xp, 1, NULL};
    engine_rotor r = rotor();
    engine_options o = options();
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&r, obs, NOBS, &o, err, sizeof err);
    assert_non_null(ws);
    int before = effects_count();
    assert_int_equal(effects_register(&xe), ENGINE_ESTATE);
    assert_int_equal(effects_count(), before);
    engine_workspace_free(ws);
    assert_int_equal(effects_register(NULL), ENGINE_EINVAL);
    int k = effects_register(&xe);
    assert_int_equal(k, before);
    assert_int_equal(effects_register(&xe), ENGINE_EINVAL); /* duplicate name */
    assert_int_equal(effects_param_first(k), EFFECTS_NBUILTIN_PARAMS);
    assert_int_equal(effects_param_index("alloc_test.x"), EFFECTS_NBUILTIN_PARAMS);
}

int main(void)
{
    ai_init();
    gsl_set_error_handler_off();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(workspace_evaluate),
        cmocka_unit_test(estimate_linear),
        cmocka_unit_test(estimate_rbf),
        cmocka_unit_test(estimate_neural),
        cmocka_unit_test(conventional),
        cmocka_unit_test(trim_allocates_nothing),
        cmocka_unit_test(registry_constants_and_guard),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
