/* test_hart2_identify.c — the HART II baseline (tests/data/hart2, measured in
 * the DNW: 221-microphone BVISPL map, C_n M^2 at 0.87 R, PIV vortex centres)
 * before and after identification (issue 14). It reports, for the registry
 * defaults, the fit from the levels alone and the fit from levels + loads +
 * vortices: the BVISPL error over the plane (rms, mean, correlation), both
 * hot spots (level and microphone against the measured 113.5 dB advancing,
 * 111.5 dB retreating), the C_n M^2 error and the vortex-position error.
 *
 * The configuration is the best of the study below, through the service's own
 * identify job: the measured blade motion given as inputs, not identified —
 * the tip flap as blade_motion.measured with z0..z5s (the harmonics 0..5 fitted
 * to bl-blade-motion.json, as test_blade_motion_inputs does) and the tip
 * elastic torsion's 2/rev and 3/rev (the anchor's Fourier fit) as
 * control_inputs pitch, its 2/rev response gain identified; the loading
 * harmonics held ("harmonics": "hold": a BVISPL map, harmonics 6..40, does not
 * determine the 1/rev thrust, and letting the swarm move it bought map rms at
 * the cost of C_n M^2, 0.019..0.031 against the defaults' 0.018); swarm 24 x 20,
 * seed 5, no refinement (FRAME_HART_PARTICLES / FRAME_HART_ITERATIONS resize it).
 *
 * Asserted (independent expectations: the measurement): each fit lowers the
 * BVISPL rms over the plane below the registry defaults', the levels-only fit
 * keeps C_n M^2 within 25 % of the defaults' error, and — the physical
 * check — the model identified from the levels alone predicts C_n M^2 better
 * than the registry defaults (0.0160 against 0.0180 here; the measured inputs
 * alone give 0.0167; seeds 1, 2, 3: 0.0163, 0.0162, 0.0154). The other
 * targets are printed, not asserted: rms <= 2 dB is not met (2.20 here; seeds
 * 1, 2, 3: 2.50, 2.16, 2.52), and the hot spots within 1.5 dB at the measured
 * microphone or its neighbour are met with seeds 5 and 2, not with 1 and 3.
 * ~2 min on 2 loaded cores.
 *
 * The same program is the study (its assertions then test that configuration):
 *   FRAME_HART_PARTICLES, FRAME_HART_ITERATIONS  swarm size (24 x 20)
 *   FRAME_HART_SEED      the swarm's seed (5)
 *   FRAME_HART_REFINE    1: Nelder-Mead refinement after the swarm (0)
 *   FRAME_HART_MOTION    0: without the measured tip flap as inputs (1)
 *   FRAME_HART_TORSION   0: without the measured torsion as control_inputs (1)
 *   FRAME_HART_HARMONICS "search": the loading harmonics searched ("hold")
 *   FRAME_HART_SEARCH    the searched parameters, comma-separated (SEARCH below;
 *                        empty: the service's own choice)
 *   FRAME_HART_MAP       1: print the measured map and the residual map
 * Findings (levels-only fits, swarm 24 x 20, seed 5 unless said; S = the search
 * A,B,C,D,rr,r0,Cv,gamma0,gamma1c,gamma1s[,control_inputs.gain2]):
 *   configuration                         BVISPL rms  C_n M^2
 *   registry defaults                        4.87     0.0180
 *   defaults + measured flap + torsion       4.40     0.0167
 *   default search (session 4)               2.64     0.0198
 *   flap, S                                  3.17     0.0178
 *   flap + torsion, S                        2.62     0.0191  (seed 1: 2.40, 0.0305)
 *   flap + torsion, S, 48 x 30               2.45     0.0167
 *   flap + torsion, S, no open-jet corr.     2.85     0.0242
 *   harmonics hold, S, no inputs             2.39     0.0176
 *   harmonics hold, flap, S                  2.79     0.0181
 *   harmonics hold, flap + torsion, S        2.20     0.0160  (seeds 1/2/3: 2.50/2.16/2.52, 0.0163/0.0162/0.0154)
 *   the same, 48 x 30                        2.30     0.0165
 *   the same, 96 x 40 (3863 evaluations)     2.47     0.0175
 *   the same, BVISPL alone in the data       2.30     0.0148  (seed 1: 2.52, 0.0367)
 * A larger swarm lowers the fit's error (BVISPL, LFSPL and OASPL together, each
 * normalised) but not the BVISPL rms: 2.20 at 24 x 20 is partly the seed's luck.
 * With refinement (FRAME_HART_REFINE=1) a run did not finish in 7 to 15 min.
 * p (FRAME_HART_P) does not reach the measurement kinds (a fit with p = 4 is
 * identical to p = 2). The best fit's residual map keeps signed regions
 * (upstream retreating quadrant +2..+6 dB, upstream of the advancing hot spot
 * -3..-5 dB, the downstream edge +3..+7 dB): a directivity error that no
 * parameter of the search removes. */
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
#include <unistd.h>

#include <gsl/gsl_multifit.h>
#include <gsl/gsl_errno.h>

#include "api/api.h"
#include "api/identify.h"
#include "api/identify_measure.h"
#include "engine/effects.h"
#include "server/pool.h"
#include "tests/support/store.h"

/* the searched parameters: the wake and vortex model and the torsion's 2/rev response (the loading harmonics
 * are held: "harmonics": "hold") */
#define SEARCH "A,B,C,D,rr,r0,Cv,gamma0,gamma1c,gamma1s,control_inputs.gain2"

static api_ctx ctx;
static pool *compute;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    int rc = ts_store_open(&ctx, dir, 0);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[128];
    compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err);
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = cores > 0 ? (int)cores : 1;
    return rc;
}

static int teardown(void **state)
{
    (void)state;
    pool_free(compute);
    return ts_store_close(&ctx, dir);
}

static int env_int(const char *name, int def);

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef struct {
    double rms, mean, corr;
    double hot_meas[2], hot_model_at_meas[2], hot_model[2], hot_dist_m[2];
    char hot_meas_mic[2][64], hot_model_mic[2][64];
    double cn_rms, vx_rms_R;
} hart_figures;

/* The figures of params on the HART condition (all kinds evaluated). */
static void figures(const json_t *ds, const double *params, const unsigned char *eff, hart_figures *F)
{
    api_rotor rot;
    api_response res = {0};
    assert_int_equal(api_rotor_parse(json_object_get(ds, "rotor"), "rotor", &rot, &res), 0);
    const json_t *jc = json_array_get(json_object_get(ds, "conditions"), 0);
    identify_cond ic = {0};
    char err[256];
    assert_int_equal(identify_cond_load_any(&ic, jc, &rot, NULL, 0, err, sizeof err), 0);
    identify_meas m;
    char field[64], msg[256];
    assert_int_equal(identify_meas_read(&m, jc, rot.r.blades, ic.period_s, NULL, field, sizeof field, msg, sizeof msg),
                     0);
    identify_meas_eval *e = identify_meas_eval_alloc(&rot, &m, err, sizeof err);
    assert_non_null(e);
    identify_meas_out out;
    double t0 = now_s();
    int rc = identify_meas_eval_run(e, &ic.cond, params, eff, NULL, &out, err, sizeof err);
    if (rc) printf("evaluation: %s\n", err);
    assert_int_equal(rc, 0);
    printf("  (one evaluation of %d observers x %d samples + loads + wake: %.2f s)\n", m.nlev, m.samples, now_s() - t0);
    double s = 0, s2 = 0, sm = 0, sd = 0, smm = 0, sdd = 0, smd = 0;
    int n = 0;
    for (int side = 0; side < 2; side++) F->hot_meas[side] = F->hot_model[side] = -1e9;
    int hm[2] = {0, 0}, hd[2] = {0, 0};
    for (int o = 0; o < m.nlev; o++) {
        if (!m.lv[o].has[MEASURE_BVISPL]) continue;
        double me = m.lv[o].db[MEASURE_BVISPL], mo = out.levels->model_db[(size_t)o * MEASURE_NSLOTS + MEASURE_BVISPL];
        double d = mo - me;
        s += d, s2 += d * d, sm += me, sd += mo, smm += me * me, sdd += mo * mo, smd += me * mo, n++;
        int side = m.xyz[o].y_m > 0 ? 0 : 1; /* +y: advancing */
        if (me > F->hot_meas[side]) F->hot_meas[side] = me, hm[side] = o;
        if (mo > F->hot_model[side]) F->hot_model[side] = mo, hd[side] = o;
    }
    if (env_int("FRAME_HART_MAP", 0)) { /* measured and model - measured, one row per y (13 x 17 microphones) */
        printf("  map (rows y from +2.70 to -2.69 m, columns x from -4 to +4 m): measured dB | model - measured\n");
        for (int row = 12; row >= 0; row--) {
            printf("  ");
            for (int col = 0; col < 17; col++) {
                int o = row * 17 + col;
                printf("%4.0f", o < m.nlev ? m.lv[o].db[MEASURE_BVISPL] : 0.0);
            }
            printf(" |");
            for (int col = 0; col < 17; col++) {
                int o = row * 17 + col;
                printf("%+4.0f", o < m.nlev ? out.levels->model_db[(size_t)o * MEASURE_NSLOTS + MEASURE_BVISPL] -
                                                  m.lv[o].db[MEASURE_BVISPL]
                                            : 0.0);
            }
            printf("  (%s)\n", m.label[row * 17]);
        }
    }
    F->rms = sqrt(s2 / n);
    F->mean = s / n;
    double cov = smd / n - (sm / n) * (sd / n), vm = smm / n - pow(sm / n, 2), vd = sdd / n - pow(sd / n, 2);
    F->corr = vm > 0 && vd > 0 ? cov / sqrt(vm * vd) : NAN;
    for (int side = 0; side < 2; side++) {
        int a = hm[side], b = hd[side];
        F->hot_model_at_meas[side] = out.levels->model_db[(size_t)a * MEASURE_NSLOTS + MEASURE_BVISPL];
        F->hot_dist_m[side] = hypot(m.xyz[a].x_m - m.xyz[b].x_m, m.xyz[a].y_m - m.xyz[b].y_m);
        snprintf(F->hot_meas_mic[side], sizeof F->hot_meas_mic[side], "%s", m.label[a]);
        snprintf(F->hot_model_mic[side], sizeof F->hot_model_mic[side], "%s", m.label[b]);
    }
    double c2 = 0;
    for (int k = 0; k < out.loads->n; k++) c2 += out.loads->diff[k] * out.loads->diff[k];
    F->cn_rms = sqrt(c2 / out.loads->n);
    double v2 = 0;
    for (int k = 0; k < out.vortices->n; k++) v2 += pow(out.vortices->miss[k].dist_R, 2);
    F->vx_rms_R = sqrt(v2 / out.vortices->n);
    identify_meas_eval_free(e);
    identify_meas_free(&m);
    identify_cond_free(&ic);
    api_rotor_free(&rot);
}

static void print_figures(const char *what, const hart_figures *F)
{
    printf("%s\n  BVISPL over the plane: rms %.2f dB, mean %+.2f dB, correlation %.3f\n", what, F->rms, F->mean,
           F->corr);
    const char *side[2] = {"advancing", "retreating"};
    for (int k = 0; k < 2; k++)
        printf("  %s hot spot: measured %.1f dB at %s; model there %.1f dB (%+.1f); model's own hot spot %.1f dB at "
               "%s, %.2f m away\n",
               side[k], F->hot_meas[k], F->hot_meas_mic[k], F->hot_model_at_meas[k],
               F->hot_model_at_meas[k] - F->hot_meas[k], F->hot_model[k], F->hot_model_mic[k], F->hot_dist_m[k]);
    printf("  C_n M^2 rms error %.4f; vortex-position rms error %.3f R\n", F->cn_rms, F->vx_rms_R);
}

static json_t *hart(void)
{
    json_error_t e;
    json_t *d = json_load_file("tests/data/hart2/bl-dataset.json", 0, &e);
    assert_non_null(d);
    return d;
}

static long long post(json_t *d)
{
    long long id = ts_post_dataset(&ctx, d);
    assert_true(id > 0);
    return id;
}

static int env_int(const char *name, int def)
{
    const char *v = getenv(name);
    return v && *v ? atoi(v) : def;
}

/* The measured tip flap's harmonics 0..5 (% R), least squares to the 23 unique points (test_blade_motion_inputs). */
#define NC 11
static double zc[NC];
static void fit_flap(const json_t *bm)
{
    json_t *f = json_object_get(bm, "tip_elastic_flap");
    json_t *a = json_object_get(f, "azimuth_deg"), *z = json_object_get(f, "z_tip_percent_R");
    int nm = (int)json_array_size(a) - 2; /* the first and last points repeat psi = 349 and 19 deg */
    assert_int_equal(nm, 23);
    gsl_matrix *X = gsl_matrix_alloc(nm, NC), *cov = gsl_matrix_alloc(NC, NC);
    gsl_vector *y = gsl_vector_alloc(nm), *c = gsl_vector_alloc(NC);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(nm, NC);
    assert_true(X && cov && y && c && w);
    for (int i = 0; i < nm; i++) {
        double psi = json_number_value(json_array_get(a, (size_t)i + 1)) * M_PI / 180.0;
        gsl_matrix_set(X, i, 0, 1.0);
        for (int h = 1; h <= 5; h++) {
            gsl_matrix_set(X, i, 2 * h - 1, cos(h * psi));
            gsl_matrix_set(X, i, 2 * h, sin(h * psi));
        }
        gsl_vector_set(y, i, json_number_value(json_array_get(z, (size_t)i + 1)));
    }
    double chisq;
    assert_int_equal(gsl_multifit_linear(X, y, c, cov, &chisq, w), 0);
    for (int k = 0; k < NC; k++) zc[k] = gsl_vector_get(c, k);
    gsl_multifit_linear_free(w);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
}

/* The configuration's condition inputs into the dataset, its effects into eff. */
static void configure(json_t *ds, unsigned char *eff)
{
    json_t *cond = json_object_get(json_array_get(json_object_get(ds, "conditions"), 0), "condition");
    json_t *in = json_object();
    if (env_int("FRAME_HART_MOTION", 1)) {
        static const char *const nm[NC] = {"z0", "z1c", "z1s", "z2c", "z2s", "z3c", "z3s", "z4c", "z4s", "z5c", "z5s"};
        json_error_t je;
        json_t *bm = json_load_file("tests/data/hart2/bl-blade-motion.json", 0, &je);
        assert_non_null(bm);
        fit_flap(bm);
        json_decref(bm);
        json_object_set_new(in, "blade_motion.measured", json_integer(1));
        char k[64];
        for (int i = 0; i < NC; i++) {
            snprintf(k, sizeof k, "blade_motion.%s", nm[i]);
            json_object_set_new(in, k, json_real(zc[i]));
        }
        eff[effects_find("blade_motion")] = 1;
    }
    if (env_int("FRAME_HART_TORSION", 1)) {
        json_error_t je;
        json_t *bm = json_load_file("tests/data/hart2/bl-blade-motion.json", 0, &je);
        assert_non_null(bm);
        json_t *ff = json_object_get(json_object_get(bm, "tip_elastic_torsion"), "fourier_fit_deg");
        /* a_nc cos n psi + a_ns sin n psi = theta_n cos(n psi - phi_n) */
        for (int h = 2; h <= 3; h++) {
            char kc[16], ks[16], kt[64], kp[64];
            snprintf(kc, sizeof kc, "a%dc", h), snprintf(ks, sizeof ks, "a%ds", h);
            double ac = json_number_value(json_object_get(ff, kc)), as = json_number_value(json_object_get(ff, ks));
            snprintf(kt, sizeof kt, "control_inputs.theta%d_deg", h);
            snprintf(kp, sizeof kp, "control_inputs.phi%d_deg", h);
            json_object_set_new(in, kt, json_real(hypot(ac, as)));
            json_object_set_new(in, kp, json_real(atan2(as, ac) * 180.0 / M_PI));
        }
        json_decref(bm);
        eff[effects_find("control_inputs")] = 1;
    }
    if (json_object_size(in)) printf("  condition inputs: %s\n", json_dumps(in, JSON_COMPACT | JSON_REAL_PRECISION(5)));
    json_object_set_new(cond, "inputs", in);
}

/* The identified parameter vector of dataset ds (into p). */
static double cpu_total;
static void identify(long long ds, const unsigned char *effx, double *p)
{
    int np = env_int("FRAME_HART_PARTICLES", 24), ni = env_int("FRAME_HART_ITERATIONS", 20);
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    json_t *rq = json_pack("{s:I,s:I,s:{s:i,s:i,s:b}}", "dataset_id", (json_int_t)ds, "seed",
                           (json_int_t)env_int("FRAME_HART_SEED", 5), "swarm", "particles", np, "iterations", ni,
                           "refine", env_int("FRAME_HART_REFINE", 0));
    json_t *ef = json_object(), *pr = json_object();
    if (effx[effects_find("blade_motion")]) {
        json_object_set_new(ef, "blade_motion", json_true());
        json_object_set_new(pr, "blade_motion.hinge_offset", json_real(0.2));
        json_object_set_new(pr, "blade_motion.precone_deg", json_real(2.5));
    }
    if (effx[effects_find("control_inputs")]) json_object_set_new(ef, "control_inputs", json_true());
    const char *hm = getenv("FRAME_HART_HARMONICS") ? getenv("FRAME_HART_HARMONICS") : "hold";
    if (hm && *hm) json_object_set_new(rq, "harmonics", json_string(hm));
    json_object_set_new(rq, "effects", ef);
    json_object_set_new(rq, "params", pr);
    const char *se = getenv("FRAME_HART_SEARCH") ? getenv("FRAME_HART_SEARCH") : SEARCH;
    if (se && *se) {
        json_t *a = json_array();
        char buf[1024];
        snprintf(buf, sizeof buf, "%s", se);
        for (char *sv = NULL, *t = strtok_r(buf, ",", &sv); t; t = strtok_r(NULL, ",", &sv))
            json_array_append_new(a, json_string(t));
        json_object_set_new(rq, "search", a);
    }
    char *body = json_dumps(rq, JSON_COMPACT);
    printf("  request: %s\n", body);
    json_decref(rq);
    int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
    free(body);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "h2:1:0", 7200, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "h2:1:0", .stop = &stop, .lease_s = 7200};
    double t0 = now_s();
    clock_t k0 = clock();
    int rc = api_identify_run(&ctx, c, &row, &env);
    double cpu = (double)(clock() - k0) / CLOCKS_PER_SEC;
    cpu_total = cpu;
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    assert_int_equal(rc, 0);
    printf("  identified in %.0f s wall, %.0f s CPU, %lld evaluations (swarm %d x %d)\n", now_s() - t0, cpu,
           (long long)row.evaluations, np, ni);
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", (long long)row.model_id);
    db_job_clear(&row);
    api_request req = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    json_t *pt = json_array_get(json_object_get(res.json, "points"), 0);
    unsigned char eff[64];
    effects_defaults(p, eff);
    api_response r2 = {0};
    assert_int_equal(api_params_parse(json_object_get(pt, "params"), "params", p, &r2), 0);
    json_t *idf = json_object_get(json_object_get(pt, "fit"), "identifiability");
    const char *k;
    json_t *v;
    printf("  params:");
    json_object_foreach(idf, k, v)
        printf(" %s %.4g%s", k, json_number_value(json_object_get(json_object_get(pt, "params"), k)),
               json_is_true(json_object_get(v, "determined")) ? "" : " (undetermined)");
    printf("\n");
    api_response_clear(&res);
}

static void summary(const char *what, const hart_figures *F, double cpu)
{
    printf("SUMMARY %s | seed %d swarm %dx%d refine %d | rms %.2f mean %+.2f corr %.3f | adv %.1f (%+.1f) at %s %.2f m "
           "| ret %.1f (%+.1f) at %s %.2f m | CnM2 %.4f | vx %.3f R | cpu %.0f s\n",
           what, env_int("FRAME_HART_SEED", 5), env_int("FRAME_HART_PARTICLES", 24),
           env_int("FRAME_HART_ITERATIONS", 20), env_int("FRAME_HART_REFINE", 0), F->rms, F->mean, F->corr,
           F->hot_model_at_meas[0], F->hot_model_at_meas[0] - F->hot_meas[0], F->hot_model_mic[0], F->hot_dist_m[0],
           F->hot_model_at_meas[1], F->hot_model_at_meas[1] - F->hot_meas[1], F->hot_model_mic[1], F->hot_dist_m[1],
           F->cn_rms, F->vx_rms_R, cpu);
}

/* The targets, printed: rms <= 2 dB; each hot spot within 1.5 dB and the model's own maximum at the measured
 * microphone or its neighbour (the grid's spacing: 0.5 m in x, 0.46 m in y; a diagonal neighbour 0.68 m). */
static void targets(const char *what, const hart_figures *F)
{
    int hot = 1;
    for (int k = 0; k < 2; k++) hot &= fabs(F->hot_model_at_meas[k] - F->hot_meas[k]) <= 1.5 && F->hot_dist_m[k] < 0.7;
    printf("  targets (%s): rms <= 2 dB %s; hot spots within 1.5 dB at the measured microphone or its neighbour %s\n",
           what, F->rms <= 2.0 ? "met" : "NOT met", hot ? "met" : "NOT met");
}

static void hart2(void **state)
{
    (void)state;
    json_t *ds = hart();
    double p0[256];
    unsigned char eff0[64], eff[64];
    effects_defaults(p0, eff0);
    effects_defaults(p0, eff);
    configure(ds, eff);
    hart_figures F0, Fi, F1, F2;
    figures(ds, p0, eff0, &F0);
    print_figures("registry defaults:", &F0);
    summary("defaults", &F0, 0);
    double pd[256];
    memcpy(pd, p0, sizeof pd);
    pd[effects_param_index("blade_motion.hinge_offset")] = 0.2;
    pd[effects_param_index("blade_motion.precone_deg")] = 2.5;
    figures(ds, pd, eff, &Fi);
    print_figures("registry defaults with the measured blade motion as inputs:", &Fi);
    summary("defaults+inputs", &Fi, 0);
    /* levels alone */
    json_t *dl = json_deep_copy(ds);
    json_t *c0 = json_array_get(json_object_get(dl, "conditions"), 0);
    json_object_del(c0, "section_loads"), json_object_del(c0, "vortices");
    double p1[256], p2[256];
    identify(post(dl), eff, p1);
    json_decref(dl);
    figures(ds, p1, eff, &F1);
    print_figures("identified from the levels alone:", &F1);
    summary("levels", &F1, cpu_total);
    targets("levels alone", &F1);
    identify(post(json_deep_copy(ds)), eff, p2);
    figures(ds, p2, eff, &F2);
    print_figures("identified from levels + section loads + vortices:", &F2);
    summary("all", &F2, cpu_total);
    targets("all kinds", &F2);
    json_decref(ds);
    assert_true(F1.rms < F0.rms);
    assert_true(F2.rms < F0.rms);
    assert_true(F1.cn_rms <= 1.25 * F0.cn_rms);
    /* the physical check: identified from the levels alone, C_n M^2 better than the registry defaults */
    assert_true(F1.cn_rms < F0.cn_rms);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(hart2)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
