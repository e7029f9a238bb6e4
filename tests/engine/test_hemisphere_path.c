/*
 * test_hemisphere_path.c — the hemisphere's evaluation path (api/compute.c:
 * one workspace per compute-pool participant, the directions swapped in by
 * chunks of 64 with engine_workspace_observers, the effect hooks' outputs
 * reused over the chunks) gives every direction the levels of the verified
 * per-observer evaluation (a fresh workspace for that one observer, trim,
 * wake and wake-induced loads computed for it): BVISPL, OASPL and LFSPL
 * within 0.05 dB at a spread of directions, in the plane of the rotor,
 * straight below and between, ahead, behind and on both sides.
 *
 * OLS baseline (mu 0.164, M_H 0.62, C_T 0.0054, lambda 0.0135), every effect
 * on (a notional tail rotor added, as tests/bench/bench_engine.c), observers
 * at 3.25 m on a 15 x 15 deg grid down to 90 deg below (24 x 7 = 168
 * directions: three chunks, the last one partial).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/ols_rotor.h"

enum { NAZ = 24, NEL = 7, NDIR = NAZ * NEL, CHUNK = 64 };

static engine_rotor ols(void)
{
    engine_rotor r = ols_blade();
    r.cd0 = 0.008;
    r.tail = (engine_tail_rotor){1, 2, 0.18, 0.03, 0.12, 0.2, 5.2, 1.15, 0.0, 0.05, {0.0, 1.0, 0.0}};
    return r;
}

static const engine_condition cond0 = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};

static engine_observer dir_obs(double r, double az_deg, double el_deg)
{
    double az = az_deg * M_PI / 180.0, el = el_deg * M_PI / 180.0;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

static void hemisphere_matches_per_observer(void **state)
{
    (void)state;
    static engine_observer obs[NDIR];
    static engine_metrics hemi[NDIR];
    for (int e = 0; e < NEL; e++)
        for (int a = 0; a < NAZ; a++) obs[e * NAZ + a] = dir_obs(3.25, 15.0 * a, 15.0 * e);
    const int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *fx = calloc((size_t)ne, 1);
    assert_non_null(p);
    assert_non_null(fx);
    effects_defaults(p, fx);
    for (int e = 0; e < ne; e++) fx[e] = 1;
    engine_rotor r = ols();
    char err[256];
    /* the hemisphere path: one workspace, chunks swapped in */
    engine_workspace *ws = engine_workspace_alloc(&r, obs, CHUNK, NULL, err, sizeof err);
    assert_non_null(ws);
    for (int first = 0; first < NDIR; first += CHUNK) {
        int n = NDIR - first < CHUNK ? NDIR - first : CHUNK;
        assert_int_equal(engine_workspace_observers(ws, obs + first, n, err, sizeof err), 0);
        engine_result res;
        assert_int_equal(engine_evaluate(ws, &cond0, p, fx, &res, err, sizeof err), 0);
        assert_int_equal(res.nobs, n);
        memcpy(hemi + first, res.metrics, sizeof(engine_metrics) * (size_t)n);
    }
    /* a count beyond the allocation is refused */
    assert_int_equal(engine_workspace_observers(ws, obs, CHUNK + 1, err, sizeof err), ENGINE_EINVAL);
    engine_workspace_free(ws);
    /* the per-observer path at a spread of directions: (azimuth, elevation below) in deg */
    static const double pick[][2] = {{0, 0},    {90, 0},   {180, 0},  {270, 0},  {150, 0},  {0, 90},
                                     {135, 30}, {210, 45}, {60, 15},  {300, 60}, {165, 75}, {120, 30},
                                     {180, 45}, {345, 15}, {240, 75}, {30, 60},  {195, 15}};
    double worst[3] = {0, 0, 0};
    for (size_t k = 0; k < sizeof pick / sizeof pick[0]; k++) {
        const int a = (int)lround(pick[k][0] / 15.0), e = (int)lround(pick[k][1] / 15.0), d = e * NAZ + a;
        engine_workspace *one = engine_workspace_alloc(&r, obs + d, 1, NULL, err, sizeof err);
        assert_non_null(one);
        engine_result res;
        assert_int_equal(engine_evaluate(one, &cond0, p, fx, &res, err, sizeof err), 0);
        const engine_metrics *m = &res.metrics[0], *h = &hemi[d];
        double dv[3] = {h->bvispl_db - m->bvispl_db, h->oaspl_db - m->oaspl_db, h->lfspl_db - m->lfspl_db};
        printf("az %5.1f el %4.1f below: BVISPL %.3f dB (per observer %.3f), OASPL %.3f (%.3f), LFSPL %.3f (%.3f)\n",
               pick[k][0], pick[k][1], h->bvispl_db, m->bvispl_db, h->oaspl_db, m->oaspl_db, h->lfspl_db, m->lfspl_db);
        for (int i = 0; i < 3; i++) {
            assert_true(isfinite(dv[i]));
            worst[i] = fmax(worst[i], fabs(dv[i]));
        }
        engine_workspace_free(one);
    }
    printf("hemisphere path vs per-observer evaluation, worst |difference|: BVISPL %.2e dB, OASPL %.2e dB, "
           "LFSPL %.2e dB\n",
           worst[0], worst[1], worst[2]);
    for (int i = 0; i < 3; i++) assert_true(worst[i] <= 0.05);
    free(p);
    free(fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(hemisphere_matches_per_observer)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
