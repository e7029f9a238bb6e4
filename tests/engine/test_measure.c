/*
 * test_measure.c — residuals of measured levels, section loads and
 * tip-vortex centres against a model evaluation (engine/ident/measure.h).
 *
 * Expectations are independent of the implementation:
 * - levels: the model's own metrics as the measurement give zero residuals;
 *   a +1 dB measured offset with sigma 0.5 dB gives the normalised residual
 *   -2 (model - measured) and the objective of the documented formula; a
 *   pure tone of amplitude a gives 20 lg(a / sqrt 2 / 20 uPa) in its IEC
 *   band (bands.h: 440 Hz in the 400 Hz band 355-447 Hz), two tones in one
 *   band their energy sum, every other band the floor;
 * - section loads: the engine's own C_n M^2 at a strip and its grid
 *   azimuths gives zero residuals and equal harmonics; with the loading
 *   model's mean thrust alone the load is linear in r (triangular), so the
 *   value between strips is the line through the strips; between grid
 *   azimuths (and across 360 deg) the mean of the neighbours; r/R outside
 *   the strips is refused naming r_over_R; a0 + a3 cos(3 psi + phi) gives
 *   back (a0, a3, phi) to 1e-12 on uniform and non-uniform grids;
 * - vortices: a centre on a node of blade k's vortex is at distance 0 from
 *   blade k at the node's age; moved off the curve perpendicularly by
 *   0.05 R it is 0.05 R away with the miss the negative displacement; above
 *   a planar wake (hover, C = 0) by 0.05 R: dz = -0.05 R; the periodicity of
 *   the forward-flight wake (blade k at psi_ref + 360/b is blade k + 1 at
 *   psi_ref, not a rotation) and the axisymmetry of the hover wake (the
 *   picture at psi_ref is the psi = 0 one rotated by psi_ref);
 * - the residual calls allocate nothing (linked with --wrap=malloc, ... and
 *   tests/support/alloc_inject.h counts), and the workspace allocation
 *   reports every injected failure as out of memory and leaks nothing.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/ident/measure.h"
#include "engine/signal/bands.h"
#include "tests/support/alloc_inject.h"
#include "tests/support/ols_rotor.h"

static const engine_condition base = {0.164, 0.620, 0.0054, 0.0135, 1.225, 340.3, 0, 0.0};
static const engine_condition hover = {0.0, 0.620, 0.0054, 0.052, 1.225, 340.3, 0, 0.0};

enum { NOBS = 3, NS = 512 };

static engine_observer dir(double r, double az, double el)
{
    az *= M_PI / 180;
    el *= M_PI / 180;
    return (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
}

static engine_workspace *make_ws(const engine_rotor *r)
{
    engine_observer obs[NOBS] = {dir(3.25, 150, 45), dir(3.25, 60, 30), dir(5.0, 180, 20)};
    engine_options o = {0};
    o.samples = NS;
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(r, obs, NOBS, &o, err, sizeof err);
    if (!ws) fail_msg("alloc: %s", err);
    return ws;
}

static measure_workspace *make_mws(engine_workspace *ews, const engine_rotor *r, int nobs, int nload, int nvort)
{
    char err[256];
    measure_sizes sz = {nobs, nload, nvort};
    measure_workspace *w = measure_workspace_alloc(ews, r, &sz, err, sizeof err);
    if (!w) fail_msg("measure alloc: %s", err);
    return w;
}

static void defaults(double **p, unsigned char **fx)
{
    *p = calloc((size_t)effects_param_count(), sizeof **p);
    *fx = calloc((size_t)effects_count(), 1);
    assert_non_null(*p);
    assert_non_null(*fx);
    effects_defaults(*p, *fx);
}

/* ---------------------------------------------------------------- levels */

static void levels_self_and_offset(void **state)
{
    (void)state;
    engine_rotor ro = ols_blade();
    engine_workspace *ews = make_ws(&ro);
    measure_workspace *w = make_mws(ews, &ro, NOBS, 1, 0);
    char err[256];
    engine_result r;
    assert_int_equal(engine_evaluate(ews, &base, NULL, NULL, &r, err, sizeof err), 0);
    measure_level lv[NOBS];
    memset(lv, 0, sizeof lv);
    for (int i = 0; i < NOBS; i++) {
        const engine_metrics *m = &r.metrics[i];
        double v[MEASURE_NMETRICS] = {m->oaspl_db, m->bvispl_db, m->lfspl_db, m->dba};
        for (int s = 0; s < MEASURE_NMETRICS; s++) lv[i].has[s] = 1, lv[i].db[s] = v[s];
    }
    /* observer 2 also measures its bands: the model's own, from the public
     * (allocating) harmonics of its pressure row */
    double amp[NS / 2 + 1], ms[BANDS_N];
    assert_int_equal(engine_harmonics(r.pressure_pa + 2 * NS, NS, amp, NULL), 0);
    assert_int_equal(bands_from_harmonics(amp, NS / 2 + 1, 1 / r.period_s, 1, ms, NULL), 0);
    int nb = 0;
    for (int k = 0; k < BANDS_N; k++)
        if (bands_level_db(ms[k]) > BANDS_FLOOR_DB && k % 2 == 0) { /* every other band, the others null */
            lv[2].has[MEASURE_BAND0 + k] = 1;
            lv[2].db[MEASURE_BAND0 + k] = bands_level_db(ms[k]);
            nb++;
        }
    assert_true(nb > 5);
    measure_levels set = {NOBS, lv, NULL};
    measure_levels_result out;
    assert_int_equal(measure_levels_residual(w, ews, &r, &set, &out, err, sizeof err), 0);
    assert_int_equal(out.count, NOBS * MEASURE_NMETRICS + nb);
    printf("   levels against the model's own: mean square of the normalised residuals %.3g\n", out.mean_sq);
    assert_true(out.mean_sq < 1e-18);
    for (int i = 0; i < NOBS; i++)
        for (int s = 0; s < MEASURE_NSLOTS; s++) {
            double d = out.diff_db[i * MEASURE_NSLOTS + s];
            if (lv[i].has[s])
                assert_true(fabs(d) < 1e-9);
            else
                assert_true(isnan(d));
        }
    /* +1 dB measured BVISPL at observer 1, sigma 0.5 dB: model - measured = -1 dB, normalised -2 */
    lv[1].db[MEASURE_BVISPL] += 1.0;
    lv[1].sigma_db = 0.5;
    assert_int_equal(measure_levels_residual(w, ews, &r, &set, &out, err, sizeof err), 0);
    assert_true(fabs(out.diff_db[1 * MEASURE_NSLOTS + MEASURE_BVISPL] + 1.0) < 1e-9);
    assert_true(fabs(out.norm[1 * MEASURE_NSLOTS + MEASURE_BVISPL] + 2.0) < 1e-9);
    const double n = NOBS * MEASURE_NMETRICS + nb;
    assert_true(fabs(out.mean_sq - 4.0 / n) < 1e-12);
    measure_kind_weights kw = {1.5, 7.0, 9.0};
    double J = -1;
    assert_int_equal(measure_objective(&kw, &out, NULL, NULL, &J, err, sizeof err), 0);
    assert_true(fabs(J - 1.5 * 4.0 / n) < 1e-12); /* kinds without residuals add nothing */
    assert_int_equal(measure_objective(NULL, &out, NULL, NULL, &J, err, sizeof err), 0);
    assert_true(fabs(J - 4.0 / n) < 1e-12);
    kw.vortices = -1;
    assert_int_equal(measure_objective(&kw, &out, NULL, NULL, &J, err, sizeof err), ENGINE_EINVAL);
    /* an observer map: measurement 0 is the model's observer 2 */
    int map[1] = {2};
    measure_levels one = {1, &lv[2], map};
    assert_int_equal(measure_levels_residual(w, ews, &r, &one, &out, err, sizeof err), 0);
    assert_true(out.mean_sq < 1e-24);
    /* refusals name the field */
    map[0] = NOBS;
    assert_int_equal(measure_levels_residual(w, ews, &r, &one, &out, err, sizeof err), ENGINE_EINVAL);
    lv[0].db[MEASURE_LFSPL] = NAN;
    assert_int_equal(measure_levels_residual(w, ews, &r, &set, &out, err, sizeof err), ENGINE_EINVAL);
    assert_non_null(strstr(err, "observers[0].levels.lfspl_db"));
    measure_levels big = {NOBS + 1, lv, NULL};
    assert_int_equal(measure_levels_residual(w, ews, &r, &big, &out, err, sizeof err), ENGINE_EINVAL);
    measure_workspace_free(w);
    engine_workspace_free(ews);
}

/* A synthetic result: one observer, a pure tone of 2.385 Pa at harmonic 11
 * of 40 Hz (440 Hz: band 16, 400 Hz, 355-447 Hz), plus two tones of 0.7
 * and 0.4 Pa at harmonics 25 and 27 (1000 and 1080 Hz: both band 20). */
static void levels_bands_pure_tone(void **state)
{
    (void)state;
    engine_rotor ro = ols_blade();
    engine_workspace *ews = make_ws(&ro);
    measure_workspace *w = make_mws(ews, &ro, 1, 1, 0);
    static double p[NS];
    for (int k = 0; k < NS; k++) {
        double t = 2 * M_PI * k / NS;
        p[k] = 2.385 * cos(11 * t + 0.3) + 0.7 * cos(25 * t - 1.1) + 0.4 * sin(27 * t);
    }
    engine_metrics m = {0};
    engine_result r = {0};
    r.nobs = 1;
    r.samples = NS;
    r.period_s = 1 / 40.0;
    r.sample_rate_hz = NS * 40.0;
    r.pressure_pa = p;
    r.metrics = &m;
    measure_level lv;
    memset(&lv, 0, sizeof lv);
    for (int k = 0; k < BANDS_N; k++) lv.has[MEASURE_BAND0 + k] = 1; /* every band measured at 0 dB */
    measure_levels set = {1, &lv, NULL};
    measure_levels_result out;
    char err[256];
    assert_int_equal(measure_levels_residual(w, ews, &r, &set, &out, err, sizeof err), 0);
    const double pref = 20e-6;
    for (int k = 0; k < BANDS_N; k++) {
        double l = out.model_db[MEASURE_BAND0 + k];
        if (k == 16)
            assert_true(fabs(l - 20 * log10(2.385 / sqrt(2) / pref)) < 1e-9);
        else if (k == 20)
            assert_true(fabs(l - 10 * log10((0.7 * 0.7 + 0.4 * 0.4) / 2 / (pref * pref))) < 1e-9);
        else
            assert_true(l == BANDS_FLOOR_DB);
        assert_true(fabs(out.diff_db[MEASURE_BAND0 + k] - l) < 1e-12);
    }
    printf("   440 Hz tone of 2.385 Pa: band 400 Hz %.4f dB (expected %.4f)\n", out.model_db[MEASURE_BAND0 + 16],
           20 * log10(2.385 / sqrt(2) / pref));
    measure_workspace_free(w);
    engine_workspace_free(ews);
}

/* ---------------------------------------------------------------- section loads */

static void loads_self(void **state)
{
    (void)state;
    engine_rotor ro = ols_blade();
    engine_workspace *ews = make_ws(&ro);
    char err[256];
    engine_result r;
    assert_int_equal(engine_evaluate(ews, &base, NULL, NULL, &r, err, sizeof err), 0);
    int nsec, nazi;
    const double *rr, *cn;
    assert_int_equal(engine_section_loads(ews, &nsec, &nazi, &rr, &cn, err, sizeof err), 0);
    measure_workspace *w = make_mws(ews, &ro, 0, nazi, 0);
    double *az = malloc(sizeof(double) * nazi), *v = malloc(sizeof(double) * nazi);
    assert_non_null(az);
    assert_non_null(v);
    const int i = nsec / 2;
    for (int j = 0; j < nazi; j++) {
        az[j] = 360.0 * j / nazi;
        v[j] = cn[(size_t)j * nsec + i];
    }
    measure_section_loads sl = {rr[i], nazi, az, v, NULL, 0};
    measure_loads_result out;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), 0);
    assert_int_equal(out.count, nazi);
    double worst = 0;
    for (int j = 0; j < nazi; j++) worst = fmax(worst, fabs(out.diff[j]));
    assert_true(worst < 1e-12);
    assert_true(out.mean_sq < 1e-20);
    assert_int_equal(out.nharm, MEASURE_HARMONICS);
    /* the same uniform samples: least squares and DFT agree */
    assert_true(fabs(out.mean_measured - out.mean_model) < 1e-12);
    for (int h = 1; h <= out.nharm; h++) assert_true(fabs(out.amp_measured[h] - out.amp_model[h]) < 1e-12);
    printf("   C_n M^2 at r/R %.4f: mean %.5f, 1/rev %.5f, 3/rev %.5f\n", rr[i], out.mean_model, out.amp_model[1],
           out.amp_model[3]);
    /* half-way between grid azimuths the mean of the neighbours, across 360 deg
     * too; the same azimuths a revolution earlier give the same */
    const int m = 16;
    for (int q = 0; q < m; q++) {
        int j = (q == m - 1) ? nazi - 1 : q * (nazi / m);
        az[q] = 360.0 * (j + 0.5) / nazi;
        v[q] = 0.5 * (cn[(size_t)j * nsec + i] + cn[(size_t)((j + 1) % nazi) * nsec + i]);
    }
    sl.n = m;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), 0);
    for (int q = 0; q < m; q++) assert_true(fabs(out.diff[q]) < 1e-12);
    for (int q = 0; q < m; q++) az[q] -= 360.0; /* one revolution earlier: the same loads */
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), 0);
    for (int q = 0; q < m; q++) assert_true(fabs(out.diff[q]) < 1e-12);
    /* refusals */
    sl.r_over_R = 1.2;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), ENGINE_EINVAL);
    assert_non_null(strstr(err, "r_over_R"));
    sl.r_over_R = rr[0] * 0.5;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), ENGINE_EINVAL);
    assert_non_null(strstr(err, "r_over_R"));
    sl.r_over_R = rr[i];
    double keep = az[3];
    az[3] = az[2];
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), ENGINE_EINVAL);
    assert_non_null(strstr(err, "azimuth_deg"));
    az[3] = keep;
    keep = az[m - 1];
    az[m - 1] = az[0] + 360.0;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), ENGINE_EINVAL);
    az[m - 1] = keep;
    sl.n = nazi + 1;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), ENGINE_EINVAL);
    free(az);
    free(v);
    measure_workspace_free(w);
    engine_workspace_free(ews);
}

/* The loading model with its mean thrust harmonic alone: N' triangular
 * (linear in r) at every azimuth, so C_n M^2 of the uniform chord is a line
 * in r; between strips the residual against that line vanishes. */
static void loads_linear_in_r(void **state)
{
    (void)state;
    double *p;
    unsigned char *fx;
    defaults(&p, &fx);
    memset(fx, 0, (size_t)effects_count());
    fx[EFFECTS_LOADING] = 1;
    for (int j = EFFECTS_P_T0; j < EFFECTS_NCORE; j++) p[j] = 0.0;
    p[EFFECTS_P_T0] = 1.0;
    engine_rotor ro = ols_blade();
    engine_workspace *ews = make_ws(&ro);
    char err[256];
    engine_result r;
    assert_int_equal(engine_evaluate(ews, &base, p, fx, &r, err, sizeof err), 0);
    int nsec, nazi;
    const double *rr, *cn;
    assert_int_equal(engine_section_loads(ews, &nsec, &nazi, &rr, &cn, err, sizeof err), 0);
    /* the line through the strips at azimuth 0 (least squares; exact for a linear field) */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < nsec; i++) sx += rr[i], sy += cn[i], sxx += rr[i] * rr[i], sxy += rr[i] * cn[i];
    const double slope = (nsec * sxy - sx * sy) / (nsec * sxx - sx * sx), icpt = (sy - slope * sx) / nsec;
    double scale = fabs(icpt) + fabs(slope);
    for (int i = 0; i < nsec; i++) assert_true(fabs(cn[i] - (icpt + slope * rr[i])) < 1e-12 * scale);
    measure_workspace *w = make_mws(ews, &ro, 0, 8, 0);
    double az[8], v[8];
    for (int q = 0; q < 8; q++) az[q] = 45.0 * q;
    for (int i = 0; i + 1 < nsec; i += 3) {
        const double x = rr[i] + 0.3 * (rr[i + 1] - rr[i]);
        for (int q = 0; q < 8; q++) v[q] = icpt + slope * x; /* mean thrust only: the same at every azimuth */
        measure_section_loads sl = {x, 8, az, v, NULL, 0.002};
        measure_loads_result out;
        assert_int_equal(measure_section_loads_residual(w, ews, &sl, &out, err, sizeof err), 0);
        for (int q = 0; q < 8; q++) assert_true(fabs(out.diff[q]) < 1e-11 * scale);
        assert_int_equal(out.nharm, 3); /* 8 samples determine harmonics 1..3 */
    }
    measure_workspace_free(w);
    engine_workspace_free(ews);
    free(p);
    free(fx);
}

static void interp_and_harmonics(void **state)
{
    (void)state;
    /* a field linear in x on a non-uniform grid: exact between the nodes */
    const double g[6] = {0.21, 0.3, 0.47, 0.5, 0.81, 0.97};
    double vg[6];
    for (int k = 0; k < 6; k++) vg[k] = 3.0 - 2.0 * g[k];
    for (double x = 0.21; x <= 0.97; x += 0.0137) {
        int i;
        double t;
        assert_int_equal(measure_interp_weights(g, 6, x, &i, &t), 0);
        assert_true(i >= 0 && i < 5 && t >= 0 && t <= 1);
        assert_true(fabs((1 - t) * vg[i] + t * vg[i + 1] - (3.0 - 2.0 * x)) < 1e-14);
    }
    int i;
    double t;
    assert_int_equal(measure_interp_weights(g, 6, 0.97, &i, &t), 0);
    assert_true(fabs((1 - t) * vg[i] + t * vg[i + 1] - vg[5]) < 1e-15);
    assert_int_equal(measure_interp_weights(g, 6, 0.2, &i, &t), ENGINE_EINVAL);
    assert_int_equal(measure_interp_weights(g, 6, 0.98, &i, &t), ENGINE_EINVAL);
    /* a0 + a3 cos(3 psi + phi) on uniform and non-uniform grids */
    enum { N = 2048 };
    static double psi[N], f[N];
    const double a0 = 0.083, a3 = 0.0127, phi = -2.1;
    for (int grid = 0; grid < 2; grid++) {
        for (int k = 0; k < N; k++) {
            psi[k] = 360.0 * k / N + (grid ? 0.07 * sin(0.37 * k) : 0.0) + (grid ? 17.0 : 0.0);
            f[k] = a0 + a3 * cos(3 * psi[k] * M_PI / 180 + phi);
        }
        double mean, amp[MEASURE_HARMONICS + 1], ph[MEASURE_HARMONICS + 1];
        char err[256];
        assert_int_equal(measure_harmonics(psi, f, N, MEASURE_HARMONICS, &mean, amp, ph, err, sizeof err), 0);
        assert_true(fabs(mean - a0) < 1e-12);
        assert_true(fabs(amp[3] - a3) < 1e-12);
        assert_true(fabs(remainder(ph[3] - phi, 2 * M_PI)) < 1e-12);
        for (int h = 1; h <= MEASURE_HARMONICS; h++)
            if (h != 3) assert_true(amp[h] < 1e-12);
    }
    double mean, amp[MEASURE_HARMONICS + 1], ph[MEASURE_HARMONICS + 1];
    assert_int_equal(measure_harmonics(psi, f, 20, MEASURE_HARMONICS, &mean, amp, ph, NULL, 0), ENGINE_EINVAL);
}

/* ---------------------------------------------------------------- vortices */

enum { B4 = 4 };

typedef struct {
    int nodes;
    double *x, *y, *z, *c, *a; /* [B4 * nodes] */
} wake_pic;

static wake_pic picture(engine_workspace *ews, const engine_condition *cond, const double *p, const unsigned char *fx,
                        double psi_ref)
{
    wake_pic w;
    char err[256];
    assert_int_equal(
        engine_tip_vortex_at(ews, cond, p, fx, psi_ref, 0, 0, NULL, NULL, NULL, NULL, NULL, &w.nodes, err, sizeof err),
        0);
    const size_t m = (size_t)B4 * w.nodes;
    w.x = malloc(sizeof(double) * 5 * m);
    assert_non_null(w.x);
    w.y = w.x + m, w.z = w.y + m, w.c = w.z + m, w.a = w.c + m;
    for (int k = 0; k < B4; k++) {
        int got;
        size_t o = (size_t)k * w.nodes;
        assert_int_equal(engine_tip_vortex_at(ews, cond, p, fx, psi_ref, k, w.nodes, w.x + o, w.y + o, w.z + o, w.c + o,
                                              w.a + o, &got, err, sizeof err),
                         0);
        assert_int_equal(got, w.nodes);
    }
    return w;
}

static void vortex_residuals(void **state)
{
    (void)state;
    double *p;
    unsigned char *fx;
    defaults(&p, &fx);
    fx[EFFECTS_WAKE_CONTRACTION] = 1;
    engine_rotor ro = ols_blade();
    ro.blades = B4;
    const double R = ro.radius_m;
    engine_workspace *ews = make_ws(&ro);
    char err[256];
    enum { NV = 8 };
    measure_workspace *w = make_mws(ews, &ro, 0, 0, NV);
    wake_pic w0 = picture(ews, &base, p, fx, 0.0);
    /* engine_tip_vortex is engine_tip_vortex_at psi_ref = 0 */
    {
        double *q = malloc(sizeof(double) * 5 * w0.nodes);
        assert_non_null(q);
        int got;
        assert_int_equal(engine_tip_vortex(ews, &base, p, fx, 2, w0.nodes, q, q + w0.nodes, q + 2 * w0.nodes,
                                           q + 3 * w0.nodes, q + 4 * w0.nodes, &got, err, sizeof err),
                         0);
        for (int m = 0; m < w0.nodes; m++)
            assert_true(q[m] == w0.x[2 * w0.nodes + m] && q[2 * w0.nodes + m] == w0.z[2 * w0.nodes + m]);
        /* the shape without a condition; a non-finite psi_ref refused; 360 deg is 0 */
        int nn = 0;
        assert_int_equal(
            engine_tip_vortex_at(ews, NULL, NULL, NULL, 0.0, 3, 0, NULL, NULL, NULL, NULL, NULL, &nn, err, sizeof err),
            0);
        assert_int_equal(nn, w0.nodes);
        assert_int_equal(
            engine_tip_vortex_at(ews, NULL, NULL, NULL, 0.0, 4, 0, NULL, NULL, NULL, NULL, NULL, &nn, err, sizeof err),
            ENGINE_EINVAL);
        assert_int_equal(engine_tip_vortex_at(ews, &base, p, fx, NAN, 0, w0.nodes, q, q + w0.nodes, q + 2 * w0.nodes,
                                              q + 3 * w0.nodes, q + 4 * w0.nodes, &got, err, sizeof err),
                         ENGINE_EINVAL);
        assert_int_equal(engine_tip_vortex_at(ews, &base, p, fx, 360.0, 1, w0.nodes, q, q + w0.nodes, q + 2 * w0.nodes,
                                              q + 3 * w0.nodes, q + 4 * w0.nodes, &got, err, sizeof err),
                         0);
        for (int m = 0; m < w0.nodes; m++)
            assert_true(fabs(q[m] - w0.x[w0.nodes + m]) < 1e-12 && fabs(q[w0.nodes + m] - w0.y[w0.nodes + m]) < 1e-12 &&
                        fabs(q[2 * w0.nodes + m] - w0.z[w0.nodes + m]) < 1e-12);
        free(q);
    }
    /* on a node: distance 0, that blade, that age */
    measure_vortex v[NV];
    memset(v, 0, sizeof v);
    int kb[NV], mb[NV];
    for (int q = 0; q < NV; q++) {
        kb[q] = q % B4;
        mb[q] = 4 + 4 * q; /* within the first half revolution */
        size_t o = (size_t)kb[q] * w0.nodes + mb[q];
        v[q] = (measure_vortex){0.0, w0.x[o], w0.y[o], w0.z[o], 0.0, 0.0, 0.0};
    }
    measure_vortex_result out;
    assert_int_equal(measure_vortex_residual(w, ews, &base, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) {
        const measure_vortex_miss *m = &out.miss[q];
        assert_true(m->dist_m < 1e-12);
        assert_int_equal(m->blade, kb[q]);
        assert_true(fabs(m->age_deg - w0.a[(size_t)kb[q] * w0.nodes + mb[q]]) < 1e-9);
        assert_true(isnan(m->core_diff_m));
    }
    assert_true(out.mean_sq < 1e-20);
    /* moved 0.05 R off the curve, perpendicular to both segments at the node:
     * 0.05 R away, the miss (model - measured) the negative displacement */
    for (int q = 0; q < NV; q++) {
        size_t o = (size_t)kb[q] * w0.nodes + mb[q];
        double e1[3] = {w0.x[o] - w0.x[o - 1], w0.y[o] - w0.y[o - 1], w0.z[o] - w0.z[o - 1]};
        double e2[3] = {w0.x[o + 1] - w0.x[o], w0.y[o + 1] - w0.y[o], w0.z[o + 1] - w0.z[o]};
        double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double l = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        assert_true(l > 0);
        if (nrm[2] < 0) l = -l; /* upward: the older wake lies below */
        for (int c = 0; c < 3; c++) nrm[c] *= 0.05 * R / l;
        v[q] = (measure_vortex){0.0, w0.x[o] + nrm[0], w0.y[o] + nrm[1], w0.z[o] + nrm[2], 0.001, 0.025, 0.0};
    }
    assert_int_equal(measure_vortex_residual(w, ews, &base, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) {
        const measure_vortex_miss *m = &out.miss[q];
        size_t o = (size_t)kb[q] * w0.nodes + mb[q];
        assert_int_equal(m->blade, kb[q]);
        assert_true(fabs(m->dist_R - 0.05) < 1e-12);
        assert_true(fabs(m->dist_m - 0.05 * R) < 1e-12);
        assert_true(fabs(m->dx_m + (v[q].x_m - w0.x[o])) < 1e-12 && fabs(m->dy_m + (v[q].y_m - w0.y[o])) < 1e-12 &&
                    fabs(m->dz_m + (v[q].z_m - w0.z[o])) < 1e-12);
        assert_true(fabs(m->norm - 2.0) < 1e-10); /* 0.05 R / sigma 0.025 R */
        assert_true(fabs(m->core_diff_m - (w0.c[o] - 0.001)) < 1e-12);
    }
    assert_true(fabs(out.mean_sq - 4.0) < 1e-9);
    measure_kind_weights kw = {0, 0, 0.5};
    double J;
    assert_int_equal(measure_objective(&kw, NULL, NULL, &out, &J, err, sizeof err), 0);
    assert_true(fabs(J - 2.0) < 1e-9);
    /* periodicity of the forward-flight wake: at psi_ref = 90 deg (4 blades)
     * a node of blade j at psi_ref 0 lies on blade j - 1's vortex, at the same
     * age; the psi = 0 picture rotated by 90 deg does not */
    for (int q = 0; q < NV; q++) {
        size_t o = (size_t)kb[q] * w0.nodes + mb[q];
        v[q] = (measure_vortex){90.0, w0.x[o], w0.y[o], w0.z[o], 0.0, 0.0, 0.0};
    }
    assert_int_equal(measure_vortex_residual(w, ews, &base, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) {
        assert_true(out.miss[q].dist_m < 1e-12);
        assert_int_equal(out.miss[q].blade, (kb[q] + B4 - 1) % B4);
        assert_true(fabs(out.miss[q].age_deg - w0.a[(size_t)kb[q] * w0.nodes + mb[q]]) < 1e-9);
    }
    double rot_worst = 0;
    for (int q = 0; q < NV; q++) {
        size_t o = (size_t)kb[q] * w0.nodes + mb[q];
        v[q].x_m = -w0.y[o]; /* rotated by +90 deg about z */
        v[q].y_m = w0.x[o];
    }
    assert_int_equal(measure_vortex_residual(w, ews, &base, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) rot_worst = fmax(rot_worst, out.miss[q].dist_R);
    printf("   forward flight: the psi = 0 wake rotated by 90 deg misses the psi_ref = 90 wake by up to %.4f R\n",
           rot_worst);
    assert_true(rot_worst > 1e-3);
    /* hover: axisymmetric, the picture at psi_ref is the psi = 0 one rotated by psi_ref */
    wake_pic h0 = picture(ews, &hover, p, fx, 0.0);
    const double a = 37.0 * M_PI / 180;
    for (int q = 0; q < NV; q++) {
        size_t o = (size_t)kb[q] * h0.nodes + mb[q];
        v[q] = (measure_vortex){
            37.0, h0.x[o] * cos(a) - h0.y[o] * sin(a), h0.x[o] * sin(a) + h0.y[o] * cos(a), h0.z[o], 0.0, 0.0, 0.0};
    }
    assert_int_equal(measure_vortex_residual(w, ews, &hover, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) {
        assert_true(out.miss[q].dist_m < 1e-12);
        assert_int_equal(out.miss[q].blade, kb[q]);
    }
    /* hover with C = 0: a planar (spiral) wake in z = 0; 0.05 R above a node
     * the miss is straight down */
    p[EFFECTS_P_C] = 0.0;
    wake_pic hp = picture(ews, &hover, p, fx, 0.0);
    for (size_t o = 0; o < (size_t)B4 * hp.nodes; o++) assert_true(fabs(hp.z[o]) < 1e-15);
    for (int q = 0; q < NV; q++) {
        size_t o = (size_t)kb[q] * hp.nodes + mb[q];
        v[q] = (measure_vortex){0.0, hp.x[o], hp.y[o], hp.z[o] + 0.05 * R, 0.0, 0.0, 0.0};
    }
    assert_int_equal(measure_vortex_residual(w, ews, &hover, p, fx, v, NV, &out, err, sizeof err), 0);
    for (int q = 0; q < NV; q++) {
        const measure_vortex_miss *m = &out.miss[q];
        assert_int_equal(m->blade, kb[q]);
        assert_true(fabs(m->dist_R - 0.05) < 1e-12);
        assert_true(fabs(m->dz_m + 0.05 * R) < 1e-12 && fabs(m->dx_m) < 1e-12 && fabs(m->dy_m) < 1e-12);
        assert_true(fabs(m->norm - 1.0) < 1e-10); /* default sigma 0.05 R */
    }
    /* refusals */
    v[1].psi_ref_deg = NAN;
    assert_int_equal(measure_vortex_residual(w, ews, &hover, p, fx, v, NV, &out, err, sizeof err), ENGINE_EINVAL);
    assert_non_null(strstr(err, "vortices[1]"));
    assert_int_equal(measure_vortex_residual(w, ews, &hover, p, fx, v, NV + 1, &out, err, sizeof err), ENGINE_EINVAL);
    /* a rotor that is not the workspace's */
    engine_rotor r2 = ro;
    r2.blades = 2;
    measure_sizes sz = {0, 0, 1};
    assert_null(measure_workspace_alloc(ews, &r2, &sz, err, sizeof err));
    free(w0.x);
    free(h0.x);
    free(hp.x);
    measure_workspace_free(w);
    engine_workspace_free(ews);
    free(p);
    free(fx);
}

/* ---------------------------------------------------------------- HART II (smoke) */

/* The HART II baseline (../shared/anchors/hart2/bl-dataset.json): its rotor,
 * condition and every fifth PIV centre, against the registry defaults. No
 * accuracy is claimed (that is the identification's job): the measured
 * station 0.87 R lies within the load strips, every centre finds a vortex,
 * and the miss vector's length is the distance. The figures are printed
 * for the "before identification" report. */
static void hart2_smoke(void **state)
{
    (void)state;
    engine_rotor ro = {0};
    ro.blades = 4;
    ro.radius_m = 2.0;
    ro.chord_m = 0.12121;
    ro.thickness_ratio = 0.12;
    ro.twist_deg = -7.949;
    ro.root_cutout = 0.22;
    ro.cd0 = 0.008;
    const engine_condition bl = {0.150751, 0.638689, 0.0045737, 0.0040804, 1.2055, 341.7, 1, 4.205};
    enum { NV = 10 };
    static const measure_vortex v[NV] = {
        {10.0, 1.54731, 0.80881, 0.00916, 0, 0, 0},   {70.0, -1.31813, 0.81201, 0.21096, 0, 0, 0},
        {20.0, 1.37786, 1.12792, 0.05301, 0, 0, 0},   {20.0, 0.11306, 1.39458, 0.23516, 0, 0, 0},
        {70.0, -0.72163, 1.40285, 0.20246, 0, 0, 0},  {70.0, -0.82087, 1.70425, 0.12895, 0, 0, 0},
        {20.0, -1.3233, -0.79645, 0.19043, 0, 0, 0},  {20.0, -1.02433, -1.39954, 0.15635, 0, 0, 0},
        {20.0, -0.72166, -1.69824, 0.14121, 0, 0, 0}, {20.0, 0.32898, -1.93342, 0.17335, 0, 0, 0}};
    engine_observer obs[1] = {{0.699, 1.81, -2.161}};
    engine_options o = {0};
    o.samples = 256;
    char err[256];
    engine_workspace *ews = engine_workspace_alloc(&ro, obs, 1, &o, err, sizeof err);
    assert_non_null(ews);
    engine_result r;
    assert_int_equal(engine_evaluate(ews, &bl, NULL, NULL, &r, err, sizeof err), 0);
    measure_workspace *w = make_mws(ews, &ro, 0, 8, NV);
    double az[8], cn[8];
    for (int q = 0; q < 8; q++) az[q] = 45.0 * q, cn[q] = 0.1;
    measure_section_loads sl = {0.87, 8, az, cn, NULL, 0};
    measure_loads_result ld;
    assert_int_equal(measure_section_loads_residual(w, ews, &sl, &ld, err, sizeof err), 0);
    measure_vortex_result out;
    assert_int_equal(measure_vortex_residual(w, ews, &bl, NULL, NULL, v, NV, &out, err, sizeof err), 0);
    double mean = 0;
    for (int q = 0; q < NV; q++) {
        const measure_vortex_miss *m = &out.miss[q];
        assert_true(m->blade >= 0 && m->blade < 4 && m->age_deg >= 0);
        assert_true(fabs(sqrt(m->dx_m * m->dx_m + m->dy_m * m->dy_m + m->dz_m * m->dz_m) - m->dist_m) < 1e-12);
        assert_true(fabs(m->dist_R * ro.radius_m - m->dist_m) < 1e-12);
        assert_true(m->dist_R < 1.0);
        mean += m->dist_R / NV;
        printf("   HART II psi_ref %4.0f (%6.3f, %6.3f, %6.3f) m: blade %d age %5.1f deg, miss %.3f R (dz %+.3f R)\n",
               v[q].psi_ref_deg, v[q].x_m, v[q].y_m, v[q].z_m, m->blade + 1, m->age_deg, m->dist_R,
               m->dz_m / ro.radius_m);
    }
    printf("   HART II, registry defaults: mean vortex miss %.3f R over %d centres; C_n M^2 mean at 0.87 R %.4f\n",
           mean, NV, ld.mean_model);
    measure_workspace_free(w);
    engine_workspace_free(ews);
}

/* ---------------------------------------------------------------- allocation */

static void residuals_allocate_nothing(void **state)
{
    (void)state;
    double *p;
    unsigned char *fx;
    defaults(&p, &fx);
    engine_rotor ro = ols_blade();
    engine_workspace *ews = make_ws(&ro);
    char err[256];
    engine_result r;
    assert_int_equal(engine_evaluate(ews, &base, p, fx, &r, err, sizeof err), 0);
    int nsec, nazi;
    const double *rr, *cn;
    assert_int_equal(engine_section_loads(ews, &nsec, &nazi, &rr, &cn, err, sizeof err), 0);
    measure_sizes sz = {NOBS, 64, 4};
    /* the workspace: every injected failure reported, nothing leaked */
    long live0 = ai_live(), points = 0;
    for (long k = 1;; k++) {
        ai_arm(k);
        measure_workspace *t = measure_workspace_alloc(ews, &ro, &sz, err, sizeof err);
        int fired = ai_fired();
        ai_disarm();
        if (!fired) {
            assert_non_null(t);
            measure_workspace_free(t);
            points = k - 1;
            break;
        }
        assert_null(t);
        assert_true(engine_error_is_enomem(err));
        assert_true(ai_live() == live0);
    }
    assert_true(points >= 5);
    measure_workspace *w = make_mws(ews, &ro, NOBS, 64, 4);
    measure_level lv[NOBS];
    memset(lv, 0, sizeof lv);
    for (int i = 0; i < NOBS; i++) {
        lv[i].has[MEASURE_BVISPL] = lv[i].has[MEASURE_BAND0 + 20] = 1;
        lv[i].db[MEASURE_BVISPL] = 90;
        lv[i].db[MEASURE_BAND0 + 20] = 80;
    }
    measure_levels set = {NOBS, lv, NULL};
    double az[64], v[64];
    for (int q = 0; q < 64; q++) az[q] = 5.625 * q, v[q] = 0.05;
    measure_section_loads sl = {0.8, 64, az, v, NULL, 0};
    measure_vortex vt[4] = {{10, 0.5, 0.5, 0, 0, 0, 0},
                            {10, -0.5, 0.5, -0.1, 0, 0, 0},
                            {40, 0.7, -0.3, 0, 0, 0, 0},
                            {40, 0.1, 0.9, 0.05, 0, 0, 0}};
    measure_levels_result lo;
    measure_loads_result ld;
    measure_vortex_result vo;
    double J;
    ai_arm(1000000000L); /* counts without failing */
    int rc = measure_levels_residual(w, ews, &r, &set, &lo, err, sizeof err);
    rc |= measure_section_loads_residual(w, ews, &sl, &ld, err, sizeof err);
    rc |= measure_vortex_residual(w, ews, &base, p, fx, vt, 4, &vo, err, sizeof err);
    rc |= measure_objective(NULL, &lo, &ld, &vo, &J, err, sizeof err);
    long count = ai_allocations();
    ai_disarm();
    assert_int_equal(rc, 0);
    printf("   residuals of %d observers, %d load samples, %d vortices: %ld allocations, J = %.4g\n", NOBS, 64, 4,
           count, J);
    assert_true(count == 0);
    assert_true(J > 0 && isfinite(J));
    assert_true(fabs(J - (lo.mean_sq + ld.mean_sq + vo.mean_sq)) < 1e-12 * J);
    measure_workspace_free(w);
    engine_workspace_free(ews);
    free(p);
    free(fx);
}

int main(void)
{
    gsl_set_error_handler_off();
    ai_init();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(levels_self_and_offset),
        cmocka_unit_test(levels_bands_pure_tone),
        cmocka_unit_test(loads_self),
        cmocka_unit_test(loads_linear_in_r),
        cmocka_unit_test(interp_and_harmonics),
        cmocka_unit_test(vortex_residuals),
        cmocka_unit_test(hart2_smoke),
        cmocka_unit_test(residuals_allocate_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
