/* test_solver.c — identification's trial (engine/ident/solver.h) on a
 * synthetic rotor whose truth is known: the measurement is the engine's own
 * output at known loading harmonics, so the solved harmonics must be those,
 * the error must vanish, scale with added noise as the RMS of the noise, and
 * a circular shift of an unknown-phase record must be undone. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"
#include "engine/ident/solver.h"

#define NOBS 12
#define NS   128

static engine_rotor rotor(void)
{
    engine_rotor r = ols_blade();
    r.cd0 = 0.008;
    return r;
}

static const engine_condition cond = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

/* Observers spread over azimuth and elevation (3 radii), so that every
 * loading harmonic is seen: the least-squares basis has full rank. */
static void observers(engine_observer *o)
{
    for (int i = 0; i < NOBS; i++) {
        double az = 2 * M_PI * i / NOBS, el = (i % 3 - 1) * 35.0 * M_PI / 180, r = 2.5 + 0.5 * (i % 4);
        o[i] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
    }
}

/* Deterministic standard normal noise (splitmix64 + Box-Muller). */
static double gauss(uint64_t *s)
{
    uint64_t z;
    double u[2];
    for (int i = 0; i < 2; i++) {
        z = (*s += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        u[i] = ((double)((z ^ (z >> 31)) >> 11) + 0.5) * 0x1.0p-53;
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

typedef struct {
    engine_rotor r;
    engine_observer xyz[NOBS];
    double *truth, *meas, w[NOBS];
    unsigned char *fx;
    int np;
} fixture;

/* Thickness and loading only (fast); the truth has non-trivial harmonics. */
static void setup(fixture *F)
{
    F->r = rotor();
    observers(F->xyz);
    F->np = effects_param_count();
    F->truth = calloc((size_t)F->np, sizeof(double));
    F->fx = calloc((size_t)effects_count(), 1);
    F->meas = malloc(sizeof(double) * NOBS * NS);
    assert_non_null(F->truth);
    assert_non_null(F->fx);
    assert_non_null(F->meas);
    effects_defaults(F->truth, F->fx);
    memset(F->fx, 0, (size_t)effects_count());
    F->fx[EFFECTS_THICKNESS] = F->fx[EFFECTS_LOADING] = 1;
    F->truth[EFFECTS_P_T0] = 1.05;
    F->truth[EFFECTS_P_TNC(1)] = 0.06;
    F->truth[EFFECTS_P_TNS(1)] = -0.04;
    F->truth[EFFECTS_P_TNC(2)] = 0.02;
    F->truth[EFFECTS_P_TNS(3)] = -0.015;
    F->truth[EFFECTS_P_D0] = 0.07;
    F->truth[EFFECTS_P_DNC(1)] = 0.01;
    F->truth[EFFECTS_P_DNS(2)] = -0.008;
    for (int o = 0; o < NOBS; o++) F->w[o] = 1.0;
    engine_options opt = {0};
    opt.samples = NS;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&F->r, F->xyz, NOBS, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    engine_result res;
    if (engine_evaluate(ws, &cond, F->truth, F->fx, &res, err, sizeof err)) fail_msg("%s", err);
    memcpy(F->meas, res.pressure_pa, sizeof(double) * NOBS * NS);
    engine_workspace_free(ws);
}

static void teardown(fixture *F)
{
    free(F->truth);
    free(F->fx);
    free(F->meas);
}

static ident_solver *solver(fixture *F, const double *meas, int unknown_phase, double p)
{
    ident_condition c = {&cond, NOBS, NS, unknown_phase, F->xyz, meas, F->w};
    char err[256];
    int st = 1;
    ident_solver *s = ident_solver_alloc(&F->r, &c, 1, p, F->fx, &st, err, sizeof err);
    if (!s) fail_msg("solver: %s", err);
    assert_int_equal(st, ENGINE_OK);
    assert_int_equal(s->nharm, EFFECTS_NCORE - EFFECTS_P_T0);
    assert_int_equal((int)s->rows, NOBS * NS);
    return s;
}

static double peak(const double *x, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) m = fmax(m, fabs(x[i]));
    return m;
}

/* The measurement is the engine at the truth: starting from zero harmonics,
 * one solve returns the truth's harmonics and the error is 0 (for p = 2 by
 * one SVD, for p = 1.5 by IRLS). */
static void solves_truth(void **state)
{
    (void)state;
    fixture F;
    setup(&F);
    const double ptp = peak(F.meas, NOBS * NS);
    assert_true(ptp > 1.0); /* a real signal, Pa */
    double ps[] = {2.0, 1.5};
    for (int k = 0; k < 2; k++) {
        ident_solver *s = solver(&F, F.meas, 0, ps[k]);
        double *start = malloc(sizeof(double) * (size_t)F.np), *solved = malloc(sizeof(double) * (size_t)F.np);
        assert_non_null(start);
        assert_non_null(solved);
        memcpy(start, F.truth, sizeof(double) * (size_t)F.np);
        for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) start[j] = 0.0;
        double e = ident_solver_error(s, start, F.fx, 1, 1, solved);
        assert_true(isfinite(e));
        for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++)
            if (!(fabs(solved[j] - F.truth[j]) < 1e-7))
                fail_msg("p %g: harmonic %s solved %.10g, truth %.10g", ps[k], effects_param_get(j)->name, solved[j],
                         F.truth[j]);
        assert_true(e < 1e-7 * ptp * NOBS);
        for (int o = 0; o < NOBS; o++) assert_true(s->norms[o] < 1e-7 * ptp);
        /* solve = 0 at the truth: the model is the measurement */
        double e0 = ident_solver_error(s, F.truth, F.fx, 0, 0, NULL);
        assert_true(e0 < 1e-9 * ptp * NOBS);
        assert_int_equal(s->evaluations, 2);
        free(start);
        free(solved);
        ident_solver_free(s);
    }
    teardown(&F);
}

/* Noise n added to the measurement: the solved model absorbs only its
 * projection on the 22 harmonic directions, so the residual is (I - P) n,
 * linear in n. Hence the error doubles exactly when the noise doubles, and
 * each observer's norm is the noise RMS sigma within the loss of 22 of 1536
 * degrees of freedom and the sampling scatter of 128 samples. Eq. 3.2 with
 * weights w: the error is sum_o w_o norm_o. */
static void error_scales_with_noise(void **state)
{
    (void)state;
    fixture F;
    setup(&F);
    const double sigma = 0.05;
    double *noisy = malloc(sizeof(double) * NOBS * NS), *noise = malloc(sizeof(double) * NOBS * NS);
    assert_non_null(noisy);
    assert_non_null(noise);
    uint64_t seed = 42;
    for (int i = 0; i < NOBS * NS; i++) noise[i] = gauss(&seed);
    for (int o = 0; o < NOBS; o++) { /* the records are mean-removed, as the job loads them */
        double m = 0;
        for (int i = 0; i < NS; i++) m += noise[o * NS + i];
        for (int i = 0; i < NS; i++) noise[o * NS + i] -= m / NS;
    }
    double e[2];
    for (int k = 0; k < 2; k++) {
        for (int i = 0; i < NOBS * NS; i++) noisy[i] = F.meas[i] + (k + 1) * sigma * noise[i];
        ident_solver *s = solver(&F, noisy, 0, 2.0);
        e[k] = ident_solver_error(s, F.truth, F.fx, 1, 1, NULL);
        double sum = 0;
        for (int o = 0; o < NOBS; o++) {
            double r = s->norms[o] / ((k + 1) * sigma);
            if (!(r > 0.8 && r < 1.2)) fail_msg("observer %d: norm / sigma = %g", o, r);
            sum += s->norms[o];
        }
        assert_true(fabs(e[k] - sum) <= 1e-12 * sum);
        double ratio = e[k] / (NOBS * (k + 1) * sigma);
        if (!(ratio > 0.9 && ratio < 1.05)) fail_msg("error / (nobs sigma) = %g", ratio);
        ident_solver_free(s);
    }
    if (!(fabs(e[1] / e[0] - 2.0) < 1e-8)) fail_msg("error ratio %.12g, want 2", e[1] / e[0]);
    /* weights: doubling observer 0's weight adds its norm once more */
    for (int i = 0; i < NOBS * NS; i++) noisy[i] = F.meas[i] + sigma * noise[i];
    ident_solver *s = solver(&F, noisy, 0, 2.0);
    double e1 = ident_solver_error(s, F.truth, F.fx, 0, 0, NULL);
    double n0 = s->norms[0];
    F.w[0] = 2.0; /* read at the next call */
    double e2 = ident_solver_error(s, F.truth, F.fx, 0, 0, NULL);
    assert_true(fabs(e2 - e1 - n0) < 1e-12 * e2);
    ident_solver_free(s);
    free(noisy);
    free(noise);
    teardown(&F);
}

/* Unknown phase: every record delayed circularly by a different whole number
 * of samples; the alignment finds each delay (the record r[k] = m[k - d] is
 * moved by -d), the aligned records are the undelayed ones and the error
 * vanishes again. */
static void shift_undone(void **state)
{
    (void)state;
    fixture F;
    setup(&F);
    double *rec = malloc(sizeof(double) * NOBS * NS);
    assert_non_null(rec);
    for (int o = 0; o < NOBS; o++) {
        int d = 3 + 2 * o;
        for (int k = 0; k < NS; k++) rec[o * NS + k] = F.meas[o * NS + ((k - d) % NS + NS) % NS];
    }
    const double ptp = peak(F.meas, NOBS * NS);
    ident_solver *known = solver(&F, rec, 0, 2.0);
    double ek = ident_solver_error(known, F.truth, F.fx, 1, 1, NULL);
    assert_true(ek > 0.1 * ptp); /* misaligned: a large error when the phase is taken as known */
    ident_solver *s = solver(&F, rec, 1, 2.0);
    double *solved = malloc(sizeof(double) * (size_t)F.np);
    assert_non_null(solved);
    double e = ident_solver_error(s, F.truth, F.fx, 1, 1, solved);
    if (!(e < 1e-6 * ptp * NOBS)) fail_msg("aligned error %g", e);
    /* b identical blades radiate only blade-passage harmonics: the signal
     * repeats every NS / b samples, so the delay is found modulo NS / b */
    const int per = NS / 2;
    for (int o = 0; o < NOBS; o++) {
        int d = 3 + 2 * o;
        double r = fmod(s->shifts[o] + d + 10.0 * per, per);
        if (!(fmin(r, per - r) < 1e-6)) fail_msg("observer %d: shift %g, want %d modulo %d", o, s->shifts[o], -d, per);
    }
    for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) assert_true(fabs(solved[j] - F.truth[j]) < 1e-6);
    for (int i = 0; i < NOBS * NS; i++) assert_true(fabs(s->meas[i] - F.meas[i]) < 1e-9 * ptp);
    free(solved);
    free(rec);
    ident_solver_free(known);
    ident_solver_free(s);
    teardown(&F);
}

/* Bad arguments are refused with EINVAL; with the loading effect off nothing
 * is solved (nharm 0) and the thickness-only model misses the loading noise. */
static void bad_input(void **state)
{
    (void)state;
    fixture F;
    setup(&F);
    ident_condition c = {&cond, NOBS, NS, 0, F.xyz, F.meas, F.w};
    char err[256] = "";
    int st = 0;
    assert_null(ident_solver_alloc(&F.r, &c, 0, 2.0, F.fx, &st, err, sizeof err));
    assert_int_equal(st, ENGINE_EINVAL);
    assert_true(err[0] != 0);
    assert_null(ident_solver_alloc(&F.r, &c, 1, 0.5, F.fx, &st, err, sizeof err));
    assert_int_equal(st, ENGINE_EINVAL);
    c.nobs = 0;
    assert_null(ident_solver_alloc(&F.r, &c, 1, 2.0, F.fx, &st, err, sizeof err));
    /* loading off: nothing is solved, the model is taken as given */
    c.nobs = NOBS;
    unsigned char *off = malloc((size_t)effects_count());
    assert_non_null(off);
    memcpy(off, F.fx, (size_t)effects_count());
    off[EFFECTS_LOADING] = 0;
    ident_solver *s = ident_solver_alloc(&F.r, &c, 1, 2.0, off, &st, err, sizeof err);
    assert_non_null(s);
    assert_int_equal(s->nharm, 0);
    assert_true(ident_solver_error(s, F.truth, off, 1, 1, NULL) > 0.1);
    ident_solver_free(s);
    free(off);
    teardown(&F);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(solves_truth),
        cmocka_unit_test(error_scales_with_noise),
        cmocka_unit_test(shift_undone),
        cmocka_unit_test(bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
