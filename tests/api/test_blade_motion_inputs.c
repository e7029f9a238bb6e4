/* test_blade_motion_inputs.c — blade_motion driven by MEASURED blade motion
 * (issue 15): the HART II baseline's tip flap (tests/data/hart2/
 * bl-blade-motion.json, % R relative to the 2.5 deg precone line, 23
 * azimuths) given as condition inputs blade_motion.measured = 1 and
 * blade_motion.z0 .. z5s (% R).
 *
 * - The inputs are the test's own least-squares fit of harmonics 0..5 to the
 *   23 measured points (GSL). The blade hook's tip displacement above the
 *   precone line then equals that series exactly (the conversion to the
 *   hinge model is exact at the tip whatever the hinge offset), the blade
 *   outboard of the hinge is straight, inboard it stays on the precone line,
 *   and the identified coning / flap harmonics are ignored; at the measured
 *   azimuths it reproduces the measured points within 0.05 % R = 1 mm. Why
 *   1 mm: the series has 11 coefficients for 23 points, and what it leaves
 *   is the data's content above 5/rev and its scatter (the anchor's own
 *   3-harmonic torsion fit leaves 0.097 deg rms); the HART II stereo-pattern
 *   blade-deflection measurement is of millimetre accuracy, so a model that
 *   reproduces the tip within 1 mm reproduces the measurement. The fit's rms
 *   and worst residual are printed.
 * - The tip path's 1/rev tilt from these inputs is the one the anchor's
 *   README derives from the same data (longitudinal -0.095 deg, lateral
 *   0.44 deg lower on the advancing side), within 0.01 deg (its rounding).
 * - The engine: on the HART rotor every tip-vortex node moves, against the
 *   blade on its precone line, by the release point's displacement,
 *   (rr - e) / (1 - e) w(psi_v) (e the hinge offset, rr the roll-up radius,
 *   psi_v the release azimuth = -age for blade 1 at psi = 0): raising the
 *   tip by w at the release azimuth raises the vortex by (rr - e)/(1 - e) w.
 *   So the BVI miss distance of blade 1 at psi (section r) to a vortex
 *   released at psi_v changes by ((r - e) w(psi) - (rr - e) w(psi_v)) / (1 - e):
 *   printed at the advancing-side encounter.
 * - /timehistory on the HART rotor at the measured advancing-side BVISPL
 *   maximum: the measured motion changes the bvi pressure (printed, dB), and
 *   with measured = 1 the identified harmonics change nothing (override).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "tests/support/store.h"

#define D2R (M_PI / 180.0)
#define NH  5            /* harmonics 1..5 */
#define NC  (1 + 2 * NH) /* z0, z1c, z1s, ... z5s */
#define E   0.2          /* hinge offset (R): HART's equivalent flap hinge 0.2125 R, at the parameter's bound */
#define BP  2.5          /* HART precone, deg */

static api_ctx ctx;
static char dir[64];
static double zc[NC];          /* fitted harmonics, % R */
static double azi[32], zm[32]; /* measured points (unique), deg and % R */
static int nm;

static double series(double psi_rad)
{
    double w = zc[0];
    for (int h = 1; h <= NH; h++) w += zc[2 * h - 1] * cos(h * psi_rad) + zc[2 * h] * sin(h * psi_rad);
    return w;
}

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    json_error_t je;
    json_t *d = json_load_file("tests/data/hart2/bl-blade-motion.json", 0, &je);
    if (!d) return fprintf(stderr, "bl-blade-motion.json: %s\n", je.text), -1;
    json_t *f = json_object_get(d, "tip_elastic_flap");
    json_t *a = json_object_get(f, "azimuth_deg"), *z = json_object_get(f, "z_tip_percent_R");
    /* the first and last points repeat psi = 349 and 19 deg (the file's note): drop them */
    nm = 0;
    for (size_t i = 1; i + 1 < json_array_size(a) && nm < 32; i++, nm++) {
        azi[nm] = json_number_value(json_array_get(a, i));
        zm[nm] = json_number_value(json_array_get(z, i));
    }
    json_decref(d);
    if (nm != 23) return fprintf(stderr, "expected 23 measured azimuths, got %d\n", nm), -1;
    gsl_matrix *X = gsl_matrix_alloc(nm, NC), *cov = gsl_matrix_alloc(NC, NC);
    gsl_vector *y = gsl_vector_alloc(nm), *c = gsl_vector_alloc(NC);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(nm, NC);
    if (!X || !cov || !y || !c || !w) return -1;
    for (int i = 0; i < nm; i++) {
        gsl_matrix_set(X, i, 0, 1.0);
        for (int h = 1; h <= NH; h++) {
            gsl_matrix_set(X, i, 2 * h - 1, cos(h * azi[i] * D2R));
            gsl_matrix_set(X, i, 2 * h, sin(h * azi[i] * D2R));
        }
        gsl_vector_set(y, i, zm[i]);
    }
    double chisq;
    int rc = gsl_multifit_linear(X, y, c, cov, &chisq, w);
    for (int k = 0; k < NC; k++) zc[k] = gsl_vector_get(c, k);
    gsl_multifit_linear_free(w);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    if (rc) return -1;
    printf("  measured tip flap, %% R: z0 %.4f", zc[0]);
    for (int h = 1; h <= NH; h++) printf(", z%dc %.4f z%ds %.4f", h, zc[2 * h - 1], h, zc[2 * h]);
    printf("\n");
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* the inputs object of the fitted motion ("measured": m) */
static void inputs_json(char *buf, size_t n, int m, double scale)
{
    static const char *const nm_[NC] = {"z0", "z1c", "z1s", "z2c", "z2s", "z3c", "z3s", "z4c", "z4s", "z5c", "z5s"};
    size_t k = (size_t)snprintf(buf, n, "{\"blade_motion.measured\":%d", m);
    for (int i = 0; i < NC && k < n; i++)
        k += (size_t)snprintf(buf + k, n - k, ",\"blade_motion.%s\":%.6f", nm_[i], scale * zc[i]);
    if (k < n) snprintf(buf + k, n - k, "}");
}

static void set_inputs(double *in, int measured, double scale)
{
    const int i0 = effects_input_first(EFFECTS_BLADE_MOTION);
    assert_true(i0 >= 0);
    assert_int_equal(effects_input_index("blade_motion.measured"), i0);
    assert_int_equal(effects_input_index("blade_motion.z5s"), i0 + NC);
    in[i0] = measured;
    for (int k = 0; k < NC; k++) in[i0 + 1 + k] = scale * zc[k];
}

/* The blade hook against the series, the rigid-blade geometry and the measured points. */
static void test_hook_reproduces_measured_tip(void **state)
{
    (void)state;
    double P[EFFECTS_MAX_PARAMS], in[EFFECTS_MAX_INPUTS];
    unsigned char F[64];
    effects_defaults(P, F);
    effects_inputs_resolve(NULL, NULL, in);
    const int p0 = effects_param_first(EFFECTS_BLADE_MOTION);
    P[p0] = E;
    P[p0 + 1] = BP;
    /* identified coning and harmonics that the measured motion must override */
    P[p0 + 2] = 4.0;
    P[p0 + 3] = 1.5;
    P[p0 + 6] = -0.7;
    set_inputs(in, 1, 1.0);
    effects_context c = {0.1508, 0.6387, 0.004574, 0.00408, 4.205 * D2R,
                         P,      F,      p0,       in,      effects_input_first(EFFECTS_BLADE_MOTION)};
    enum { NA = 3600, NS = 4 };
    double r[NS] = {0.1, 0.6, 0.87, 1.0}, ch[NS] = {0.06, 0.06, 0.06, 0.06};
    static double dp[4 * NA * NS], dz[NA * NS], sl[NA * NS];
    effects_blade b = {4, NA, NS, r, ch, c.mu, dp, dz, sl};
    char err[256] = "";
    const effects_hooks *hk = effects_get(EFFECTS_BLADE_MOTION)->hooks;
    assert_int_equal(hk->blade(NULL, &c, &b, err, sizeof err), 0);
    const double sp = sin(BP * D2R);
    double worst_series = 0.0, worst_line = 0.0;
    for (int i = 0; i < NA; i++) {
        const double *z = dz + (size_t)i * NS;
        /* tip above the precone line (% R) is the series */
        worst_series = fmax(worst_series, fabs(100.0 * (z[3] - sp) - series(2.0 * M_PI * i / NA)));
        /* inboard of the hinge: on the precone line */
        assert_true(fabs(z[0] - r[0] * sp) < 1e-15);
        /* outboard: one straight rigid blade from the hinge point (e, e sin bp) through the tip */
        const double hz = E * sp;
        for (int s = 1; s < 3; s++)
            worst_line = fmax(worst_line, fabs(z[s] - (hz + (r[s] - E) / (1.0 - E) * (z[3] - hz))));
        assert_true(fabs(sl[(size_t)i * NS + 3] - (z[3] - hz) / (1.0 - E)) < 1e-12);
    }
    printf("  hook tip - series: %.2g %% R; off the straight blade: %.2g R\n", worst_series, worst_line);
    assert_true(worst_series < 1e-9);
    assert_true(worst_line < 1e-12);
    /* at the measured azimuths (nearest 0.1 deg grid point: < 0.05 deg, under 1e-4 % R here) */
    double ss = 0.0, worst = 0.0;
    for (int k = 0; k < nm; k++) {
        int i = (int)lround(fmod(azi[k] + 360.0, 360.0) * NA / 360.0) % NA;
        double d = 100.0 * (dz[(size_t)i * NS + 3] - sp) - zm[k];
        ss += d * d;
        worst = fmax(worst, fabs(d));
    }
    printf("  hook tip vs the 23 measured points: rms %.4f, worst %.4f %% R (%.2f mm at R = 2 m)\n", sqrt(ss / nm),
           worst, worst * 20.0);
    assert_true(worst < 0.05);
    /* the tip path's 1/rev tilt, as the anchor's README states it from the 1/rev tip flap: the tip's 1/rev
     * Fourier coefficients of the hook's output (in R over the tip radius R: rad): longitudinal -a1c
     * (-0.095 deg: the tip is higher aft, psi = 0), lateral -a1s (0.44 deg lower on the advancing side) */
    double a1c = 0.0, a1s = 0.0;
    for (int i = 0; i < NA; i++) {
        a1c += 2.0 / NA * dz[(size_t)i * NS + 3] * cos(2.0 * M_PI * i / NA);
        a1s += 2.0 / NA * dz[(size_t)i * NS + 3] * sin(2.0 * M_PI * i / NA);
    }
    double lon = -atan(a1c) / D2R, lat = -atan(a1s) / D2R;
    printf("  tip path tilt: longitudinal %.3f deg (README -0.095), lateral %.3f deg lower advancing (README 0.44)\n",
           lon, lat);
    assert_true(fabs(lon - -0.095) < 0.01);
    assert_true(fabs(lat - 0.44) < 0.01);
    /* measured = 0: the identified coning and harmonics are back */
    in[effects_input_first(EFFECTS_BLADE_MOTION)] = 0.0;
    memset(dz, 0, sizeof dz);
    memset(sl, 0, sizeof sl);
    assert_int_equal(hk->blade(NULL, &c, &b, err, sizeof err), 0);
    const double beta = (4.0 + 1.5) * D2R; /* at psi = 0: beta0 + beta1c */
    assert_true(fabs(dz[3] - (E * sp + (1.0 - E) * sin(BP * D2R + beta))) < 1e-12);
}

static engine_condition hart_condition(const double *in)
{
    engine_condition c = {0};
    c.mu = 0.150751;
    c.mach_hover = 0.638689;
    c.ct = 0.0045737;
    c.lambda = 0.0040804;
    c.has_alpha_tpp = 1;
    c.alpha_tpp_deg = 4.205;
    c.density_kg_m3 = 1.2055;
    c.sound_speed_m_s = 341.7;
    for (int i = 0; i < effects_input_count(); i++) {
        c.inputs[i] = in[i];
        c.input_given[i] = 1;
    }
    return c;
}

/* The engine's tip vortex: every node moves by the release point's displacement. */
static void test_wake_moves_with_measured_release(void **state)
{
    (void)state;
    engine_rotor bl = {0};
    bl.blades = 4;
    bl.radius_m = 2.0;
    bl.chord_m = 0.12121;
    bl.thickness_ratio = 0.12;
    bl.twist_deg = -7.949;
    bl.root_cutout = 0.22;
    bl.cd0 = 0.008;
    engine_options opt = {0};
    opt.samples = 256;
    engine_observer o = {0};
    o.x_m = 0.0;
    o.y_m = 1.8;
    o.z_m = -2.3;
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&bl, &o, 1, &opt, err, sizeof err);
    if (!ws) fail_msg("%s", err);
    double P[EFFECTS_MAX_PARAMS], in[EFFECTS_MAX_INPUTS];
    unsigned char F[64];
    effects_defaults(P, F);
    effects_inputs_resolve(NULL, NULL, in);
    const int p0 = effects_param_first(EFFECTS_BLADE_MOTION);
    F[EFFECTS_BLADE_MOTION] = 1;
    P[p0] = E;
    P[p0 + 1] = BP;
    enum { M = 8000 };
    static double x[M], y[M], z0[M], z1[M], cr[M], age[M];
    int np0 = 0, np1 = 0;
    set_inputs(in, 1, 0.0); /* measured, all zero: the blade on its precone line */
    engine_condition c = hart_condition(in);
    if (engine_tip_vortex(ws, &c, P, F, 0, M, x, y, z0, cr, age, &np0, err, sizeof err)) fail_msg("%s", err);
    set_inputs(in, 1, 1.0);
    c = hart_condition(in);
    if (engine_tip_vortex(ws, &c, P, F, 0, M, x, y, z1, cr, age, &np1, err, sizeof err)) fail_msg("%s", err);
    assert_int_equal(np0, np1);
    const double rr = P[EFFECTS_P_RR], R = bl.radius_m;
    double worst = 0.0, big = 0.0;
    for (int k = 0; k < np1 && k < M; k++) {
        const double want = (rr - E) / (1.0 - E) * series(-age[k] * D2R) / 100.0 * R;
        worst = fmax(worst, fabs(z1[k] - z0[k] - want));
        big = fmax(big, fabs(want));
    }
    printf("  wake nodes (%d): moved by (rr - e)/(1 - e) w(psi_v) R (up to %.2f mm) within %.3g mm\n", np1, 1e3 * big,
           1e3 * worst);
    /* the nodes' release azimuths -age are on the engine's azimuth grid, where the hook gave w exactly */
    assert_true(big > 0.01);
    assert_true(worst < 1e-9 * big);
    /* the miss distance at the advancing-side BVI: blade 1 at psi = 50 deg, r = 0.87, and the vortex of the
     * blade ahead released a quarter turn plus the node's age earlier: the blade moves by (r - e)/(1 - e) w(psi),
     * the vortex by (rr - e)/(1 - e) w(psi_v) */
    const double psi = 50.0, psiv = 50.0 - 90.0 - 30.0; /* a 30 deg old vortex of the previous blade */
    double dh = ((0.87 - E) * series(psi * D2R) - (rr - E) * series(psiv * D2R)) / (1.0 - E) / 100.0 * R;
    printf("  advancing-side BVI (psi %.0f, vortex from psi_v %.0f): miss distance changes by %+.2f mm\n", psi, psiv,
           1e3 * dh);
    engine_workspace_free(ws);
}

static json_t *post(const char *path, const char *body, long *status)
{
    json_error_t e;
    json_t *b = json_loads(body, 0, &e);
    if (!b) fail_msg("bad test JSON: %s: %s", e.text, body);
    api_request req = {.method = "POST", .path = path, .body = b, .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    *status = res.status;
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    json_decref(b);
    return j;
}

/* bvi pressure and BVISPL of /timehistory on the HART rotor at the advancing-side maximum */
static void timehistory(const char *inputs, const char *params, double *bvi, size_t nb, double *bvispl)
{
    json_error_t je;
    json_t *d = json_load_file("tests/data/hart2/bl-dataset.json", 0, &je);
    if (!d) fail_msg("bl-dataset.json: %s", je.text);
    char *rotor = json_dumps(json_object_get(d, "rotor"), JSON_COMPACT);
    json_t *cond = json_deep_copy(json_object_get(json_array_get(json_object_get(d, "conditions"), 0), "condition"));
    json_decref(d);
    json_error_t e2;
    json_object_set_new(cond, "inputs", json_loads(inputs, 0, &e2));
    char *cs = json_dumps(cond, JSON_COMPACT);
    json_decref(cond);
    /* traverse x = 0.5 m, y = 1.81 m, 2.215 m below the hub, tilted by a = 5.205 deg (README of the anchor) */
    const double a = 5.205 * D2R, xt = 0.5, dd = 2.215;
    static char body[8192];
    snprintf(body, sizeof body,
             "{\"rotor\":%s,\"condition\":%s,\"effects\":{\"bvi\":true,\"blade_motion\":true},\"params\":%s,"
             "\"observers\":[{\"label\":\"adv max\",\"x_m\":%.4f,\"y_m\":1.81,\"z_m\":%.4f}],\"samples\":1024}",
             rotor, cs, params, xt * cos(a) + dd * sin(a), xt * sin(a) - dd * cos(a));
    free(rotor);
    free(cs);
    long st;
    json_t *r = post("/timehistory", body, &st);
    if (st != 200) fail_msg("/timehistory %ld: %s", st, r ? json_dumps(r, 0) : "");
    json_t *ob = json_array_get(json_object_get(r, "observers"), 0);
    json_t *b = json_object_get(json_object_get(ob, "components"), "bvi");
    assert_int_equal(json_array_size(b), nb);
    for (size_t i = 0; i < nb; i++) bvi[i] = json_number_value(json_array_get(b, i));
    *bvispl = json_number_value(json_object_get(json_object_get(ob, "metrics"), "bvispl_db"));
    json_decref(r);
}

static void test_timehistory_measured_motion(void **state)
{
    (void)state;
    enum { N = 1024 };
    static double b0[N], b1[N], b2[N];
    double s0, s1, s2;
    char in0[1024], in1[1024];
    inputs_json(in0, sizeof in0, 1, 0.0);
    inputs_json(in1, sizeof in1, 1, 1.0);
    const char *pp = "{\"blade_motion.hinge_offset\":0.2,\"blade_motion.precone_deg\":2.5}";
    const char *pp_beta = "{\"blade_motion.hinge_offset\":0.2,\"blade_motion.precone_deg\":2.5,"
                          "\"blade_motion.beta0_deg\":3,\"blade_motion.beta1s_deg\":-1}";
    timehistory(in0, pp, b0, N, &s0);      /* the blade on its precone line */
    timehistory(in1, pp, b1, N, &s1);      /* the measured motion */
    timehistory(in1, pp_beta, b2, N, &s2); /* the measured motion, identified harmonics given too */
    double d = 0.0, n0 = 0.0, d12 = 0.0;
    for (int i = 0; i < N; i++) {
        d += (b1[i] - b0[i]) * (b1[i] - b0[i]);
        n0 += b0[i] * b0[i];
        d12 = fmax(d12, fabs(b2[i] - b1[i]));
    }
    printf("  /timehistory HART advancing max: BVISPL %.2f dB on the precone line, %.2f dB with the measured "
           "motion; bvi pressure change %.1f %% rms\n",
           s0, s1, 100.0 * sqrt(d / n0));
    assert_true(sqrt(d / n0) > 0.01); /* a millimetre-scale change of a near-zero miss distance is heard */
    assert_true(d12 == 0.0);          /* measured = 1: the identified beta harmonics are not read */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hook_reproduces_measured_tip),
        cmocka_unit_test(test_wake_moves_with_measured_release),
        cmocka_unit_test(test_timehistory_measured_motion),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
