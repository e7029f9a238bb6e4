/* test_hart2_fidelity.c — issue 16 items 3 and 4 on the HART II baseline
 * (tests/data/hart2, measured in the DNW): the registry defaults evaluated
 * with each choice of the two engine options, against the measurement.
 * - gust_response (item 4): Wagner (the seed's eqs. 2.39-2.41, 0) against
 *   Kuessner (the gust response of a convecting vortex, 1): the C_n M^2 error
 *   at 0.87 R (rms, and the BVI band: harmonics >= 10/rev), and the BVISPL
 *   error over the 221-microphone plane. "Let the measurement say which fits
 *   better": printed, not asserted. Asserted, from indicial theory: Kuessner's
 *   lift builds up from zero (psi(0) = 0, Wagner's phi(0) = 1/2), so a
 *   vortex passage of a given time scale loads the blade less: the BVI-band
 *   C_n M^2 peak-to-peak and the map's mean BVISPL are lower with it.
 * - span_refinement (item 3): off against on (strips clustered where the
 *   vortices pass): printed. Asserted: at the registry's default cores
 *   (~0.03 R at the interaction ages) the 20 strips are converged (issue 16:
 *   20 -> 40 strips <= 0.5 dB BVISPL), so turning the refinement on moves the
 *   map's mean BVISPL by less than 0.5 dB.
 * Every figure printed here goes into the closing note. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "engine/effects.h"
#include "tests/support/hart2_fig.h"

static json_t *ds;
static double p0[256];
static unsigned char eff[64];

static int setup(void **state)
{
    (void)state;
    ds = hart_fig_dataset();
    effects_defaults(p0, eff);
    return ds ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    json_decref(ds);
    return 0;
}

static void run(const engine_options *o, const char *what, hart_fig *F)
{
    char err[256];
    int rc = hart_fig_run(ds, o, p0, eff, F, err, sizeof err);
    if (rc) printf("%s: %s\n", what, err);
    assert_int_equal(rc, 0);
    hart_fig_print(what, F);
    assert_true(isfinite(F->rms) && isfinite(F->cn_rms) && isfinite(F->cn_bvi_err) && isfinite(F->corr));
}

static void gust_response(void **state)
{
    (void)state;
    hart_fig W, K;
    engine_options ow = {.gust_response = 0}, ok = {.gust_response = 1};
    run(&ow, "registry defaults, gust_response 0 (Wagner, the seed's):", &W);
    run(&ok, "registry defaults, gust_response 1 (Kuessner):", &K);
    printf("  Kuessner - Wagner: BVISPL rms %+.2f dB, mean %+.2f dB, advancing hot spot %+.2f dB, retreating %+.2f "
           "dB; C_n M^2 rms error %+.4f, BVI-band error %+.4f, BVI-band peak-to-peak %+.1f %%\n",
           K.rms - W.rms, K.mean - W.mean, K.hot_model_at_meas[0] - W.hot_model_at_meas[0],
           K.hot_model_at_meas[1] - W.hot_model_at_meas[1], K.cn_rms - W.cn_rms, K.cn_bvi_err - W.cn_bvi_err,
           100 * (K.cn_bvi_pp[0] / W.cn_bvi_pp[0] - 1));
    printf("  the measurement prefers: C_n M^2 %s, C_n M^2 BVI band %s, BVISPL map %s\n",
           K.cn_rms < W.cn_rms ? "Kuessner" : "Wagner", K.cn_bvi_err < W.cn_bvi_err ? "Kuessner" : "Wagner",
           K.rms < W.rms ? "Kuessner" : "Wagner");
    assert_true(K.cn_bvi_pp[0] < W.cn_bvi_pp[0]);
    assert_true(K.mean < W.mean);
}

static void span_refinement(void **state)
{
    (void)state;
    hart_fig A, B;
    engine_options oa = {.span_refinement = -1}, ob = {.span_refinement = 1};
    run(&oa, "registry defaults, span_refinement off (strip radii):", &A);
    run(&ob, "registry defaults, span_refinement 1 (clustered where the vortices pass):", &B);
    printf("  on - off: BVISPL rms %+.2f dB, mean %+.2f dB, correlation %+.3f, advancing hot spot %+.2f dB, "
           "retreating %+.2f dB; C_n M^2 rms error %+.4f, BVI-band peak-to-peak %+.1f %%\n",
           B.rms - A.rms, B.mean - A.mean, B.corr - A.corr, B.hot_model_at_meas[0] - A.hot_model_at_meas[0],
           B.hot_model_at_meas[1] - A.hot_model_at_meas[1], B.cn_rms - A.cn_rms,
           100 * (B.cn_bvi_pp[0] / A.cn_bvi_pp[0] - 1));
    assert_true(fabs(B.mean - A.mean) < 0.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(gust_response), cmocka_unit_test(span_refinement)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
