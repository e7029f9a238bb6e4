/* generalise.h — issue 16's "Generalisation is what the physics is for", on
 * data the engine did not generate with the model's own settings. A truth
 * engine with other resolutions and physics options than the service's
 * models (gen_truth_options: span refinement on, Kuessner's gust response,
 * 40 load strips instead of 20, 6 wake revolutions instead of 4, 2048
 * azimuth steps instead of 1024) and parameters off the registry defaults
 * simulates BVISPL / LFSPL / OASPL at microphones on a plane below the OLS
 * rotor, with 0.3 dB Gaussian noise, at a descent sweep (inflow ratio lambda
 * falling at fixed mu, C_T, M_H: the tip-path plane tilts aft, the wake
 * comes nearer the disc). The service identifies one point per condition
 * (POST /identify, levels only), then /predict estimates one step beyond the
 * sweep with extrapolation "auto"; the conventional energy extrapolation
 * (engine/estim/conventional.c) extrapolates the truth's hemispheres at the
 * sweep (noisy as measured) to the same condition. Both against the truth's
 * hemisphere there: error at the truth's hot spot and over the region within
 * 10 dB of it (tests/support/claim.h). Used by tests/bench/
 * study_generalisation.c (reported; not a test: a sweep takes minutes on 2
 * cores, and the physics does not beat the energy extrapolation at the hot
 * spot on every sweep). FRAME_GEN_TRUTH selects controls
 * (gen_truth_options). Header-only (static functions): include it once. */
#ifndef FRAME_TEST_GENERALISE_H
#define FRAME_TEST_GENERALISE_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/api.h"
#include "api/identify.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/estim/conventional.h"
#include "tests/support/claim.h"
#include "tests/support/ols_rotor.h"
#include "tests/support/store.h"

#define GEN_NCOND   3
#define GEN_NMIC    25
#define GEN_MIC_Z   (-2.3)
#define GEN_NOISE   0.3
#define GEN_STEP    15
#define GEN_SAMPLES 256
#define GEN_RADIUS  30.0
typedef struct {
    double lam[GEN_NCOND], lam_target; /* the sweep and the step beyond it */
    int particles, iterations;         /* the identification's swarm */
    const char *search;                /* JSON array of the searched parameters */
} gen_setup;

typedef struct {
    double alpha_deg[GEN_NCOND + 1]; /* tip-path-plane angle of each condition (eq. 2.19), target last */
    double truth_hot_db;
    int hot_az_deg, hot_el_deg;
    claim_errs physics, trend, conv, defaults; /* extrapolation auto, trend, energy; registry defaults unidentified */
    int physics_extrapolated, conv_extrapolated;
    double share; /* region share where physics (auto) <= conventional */
    double identify_s, total_s;
    double fit_rms_db[GEN_NCOND]; /* identified BVISPL vs the noisy measured, rms over the microphones */
} gen_result;

static double gen_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double gen_gauss(uint64_t *s)
{
    double u[2];
    for (int k = 0; k < 2; k++) {
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        u[k] = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

/* The truth engine's options. FRAME_GEN_TRUTH (controls, to say which difference matters): "same" the model's
 * own options (only the parameters differ), "gust" Kuessner alone, "resolution" the resolution and the span
 * refinement alone (Wagner); unset: all of them. */
static engine_options gen_truth_options(void)
{
    const char *t = getenv("FRAME_GEN_TRUTH");
    engine_options o = {.samples = GEN_SAMPLES};
    int gust = !t || !strcmp(t, "gust"), res = !t || !strcmp(t, "resolution");
    if (gust) o.gust_response = 1;
    if (res) o.spanwise = 40, o.wake_revolutions = 6, o.azimuth_steps = 2048, o.span_refinement = 1;
    return o;
}

static engine_condition gen_cond(double lam)
{
    return (engine_condition){.mu = 0.164,
                              .mach_hover = 0.62,
                              .ct = 0.0054,
                              .lambda = lam,
                              .density_kg_m3 = 1.225,
                              .sound_speed_m_s = 340.294};
}

/* The truth's parameters: the registry's with the wake and the 1/rev loads off their defaults. */
static void gen_truth_params(double *p, unsigned char *eff)
{
    effects_defaults(p, eff);
    p[effects_param_index("gamma0")] = 1.15;
    p[effects_param_index("rr")] = 0.93;
    p[effects_param_index("T1s")] = -0.04;
    p[effects_param_index("D0")] = 0.09;
}

static void gen_mic(int i, engine_observer *o)
{
    *o = (engine_observer){-2.0 + 0.8 * (i % 5), -1.8 + 0.9 * (i / 5), GEN_MIC_Z};
}

/* The truth's BVISPL hemisphere on /predict's grid (api/compute.c: azimuth j step, elevation i step below the
 * plane, row-major [el][az]) at lam, noise sigma (0: none) from *seed. */
static int gen_truth_hemi(double lam, double sigma, uint64_t *seed, claim_hemi *h)
{
    h->naz = 360 / GEN_STEP, h->nel = 90 / GEN_STEP + 1;
    int n = h->naz * h->nel;
    engine_observer obs[CLAIM_MAX_DIRECTIONS];
    const double d2r = M_PI / 180;
    for (int i = 0; i < h->nel; i++)
        for (int j = 0; j < h->naz; j++) {
            double el = i * GEN_STEP * d2r, az = j * GEN_STEP * d2r;
            obs[i * h->naz + j] = (engine_observer){GEN_RADIUS * cos(el) * cos(az), GEN_RADIUS * cos(el) * sin(az),
                                                    -GEN_RADIUS * sin(el)};
        }
    engine_rotor rot = ols_blade();
    engine_options o = gen_truth_options();
    char err[256];
    double p[256];
    unsigned char eff[64];
    gen_truth_params(p, eff);
    engine_workspace *ws = engine_workspace_alloc(&rot, obs, n, &o, err, sizeof err);
    engine_condition c = gen_cond(lam);
    engine_result r;
    int rc = !ws || engine_evaluate(ws, &c, p, eff, &r, err, sizeof err);
    if (rc) fprintf(stderr, "truth hemisphere: %s\n", err);
    for (int k = 0; !rc && k < n; k++) h->lv[k] = r.metrics[k].bvispl_db + (sigma > 0 ? sigma * gen_gauss(seed) : 0);
    engine_workspace_free(ws);
    return rc ? -1 : 0;
}

/* The sweep's levels dataset (noisy truth at the microphones); its id or -1. */
static long long gen_dataset(api_ctx *ctx, const gen_setup *S, uint64_t *seed)
{
    engine_rotor rot = ols_blade();
    engine_observer obs[GEN_NMIC];
    for (int i = 0; i < GEN_NMIC; i++) gen_mic(i, &obs[i]);
    engine_options o = gen_truth_options();
    char err[256];
    double p[256];
    unsigned char eff[64];
    gen_truth_params(p, eff);
    engine_workspace *ws = engine_workspace_alloc(&rot, obs, GEN_NMIC, &o, err, sizeof err);
    if (!ws) return fprintf(stderr, "truth: %s\n", err), -1;
    json_t *conds = json_array();
    for (int c = 0; c < GEN_NCOND; c++) {
        engine_condition ec = gen_cond(S->lam[c]);
        engine_result r;
        if (engine_evaluate(ws, &ec, p, eff, &r, err, sizeof err)) {
            fprintf(stderr, "truth: %s\n", err);
            json_decref(conds);
            engine_workspace_free(ws);
            return -1;
        }
        json_t *ob = json_array();
        for (int i = 0; i < GEN_NMIC; i++) {
            char label[16];
            snprintf(label, sizeof label, "m%d", i);
            json_array_append_new(ob, json_pack("{s:s,s:f,s:f,s:f,s:{s:f,s:f,s:f,s:f}}", "label", label, "x_m",
                                                obs[i].x_m, "y_m", obs[i].y_m, "z_m", obs[i].z_m, "levels", "bvispl_db",
                                                r.metrics[i].bvispl_db + GEN_NOISE * gen_gauss(seed), "lfspl_db",
                                                r.metrics[i].lfspl_db + GEN_NOISE * gen_gauss(seed), "oaspl_db",
                                                r.metrics[i].oaspl_db + GEN_NOISE * gen_gauss(seed), "sigma_db",
                                                GEN_NOISE));
        }
        char label[32];
        snprintf(label, sizeof label, "lambda %.4f", S->lam[c]);
        json_array_append_new(conds, json_pack("{s:s,s:{s:f,s:f,s:f,s:f,s:f,s:f},s:o}", "label", label, "condition",
                                               "mu", ec.mu, "mach_hover", ec.mach_hover, "ct", ec.ct, "lambda",
                                               ec.lambda, "density_kg_m3", ec.density_kg_m3, "sound_speed_m_s",
                                               ec.sound_speed_m_s, "observers", ob));
    }
    engine_workspace_free(ws);
    json_t *ds = json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:o}", "name",
                           "OLS descent sweep, truth engine of other resolution and physics", "source", "synthetic",
                           "rotor", "name", "OLS 1/7", "blades", 2, "radius_m", 0.957, "chord_m", 0.1039,
                           "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2, "conditions", conds);
    long long id = ts_post_dataset(ctx, ds);
    json_decref(ds);
    return id;
}

/* Identifies dataset ds per condition; the model id or -1. Prints the points' parameters. */
static long long gen_identify(api_ctx *ctx, const gen_setup *S, long long ds, gen_result *R)
{
    char err[256], body[768];
    db_conn *c = db_conn_get(ctx->store, err, sizeof err);
    if (!c) return -1;
    snprintf(body, sizeof body,
             "{\"dataset_id\":%lld,\"seed\":3,\"search\":%s,\"swarm\":{\"particles\":%d,\"iterations\":%d}}", ds,
             S->search, S->particles, S->iterations);
    int64_t id = db_job_create(c, "identify", body, NULL, NULL, NULL, err, sizeof err);
    db_job_row row = {0};
    if (id <= 0 || db_job_claim(c, "gen:1:0", 7200, &row) != id) return fprintf(stderr, "job: %s\n", err), -1;
    atomic_int stop = 0;
    api_job_env env = {.owner = "gen:1:0", .stop = &stop, .lease_s = 7200};
    double t0 = gen_now();
    int rc = api_identify_run(ctx, c, &row, &env);
    R->identify_s = gen_now() - t0;
    db_job_clear(&row);
    if (db_job_get(c, id, &row) || strcmp(row.state, "succeeded") || rc) {
        fprintf(stderr, "identify: %s %s\n", row.state ? row.state : "?", row.error ? row.error : "");
        db_job_clear(&row);
        return -1;
    }
    long long model = row.model_id;
    printf("  identified %d conditions in %.0f s, %lld evaluations (swarm %d x %d, search %s)\n", GEN_NCOND,
           R->identify_s, (long long)row.evaluations, S->particles, S->iterations, S->search);
    db_job_clear(&row);
    char path[64];
    snprintf(path, sizeof path, "/models/%lld", model);
    api_request req = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(ctx, &req, &res);
    json_t *pts = json_object_get(res.json, "points");
    const char *names[] = {"gamma0", "gamma1s", "rr", "A", "D", "T1c", "T1s", "D0"};
    for (size_t k = 0; k < json_array_size(pts) && k < GEN_NCOND; k++) {
        json_t *pt = json_array_get(pts, k), *pp = json_object_get(pt, "params");
        printf("  lambda %.4f:", json_number_value(json_object_get(json_object_get(pt, "condition"), "lambda")));
        for (int i = 0; i < 8; i++) printf(" %s %.3f", names[i], json_number_value(json_object_get(pp, names[i])));
        json_t *lv = json_object_get(json_object_get(json_object_get(pt, "fit"), "kinds"), "levels");
        R->fit_rms_db[k] =
            json_object_get(lv, "bvispl_rms_db") ? json_number_value(json_object_get(lv, "bvispl_rms_db")) : NAN;
        printf("\n");
    }
    printf("  (truth: gamma0 1.15 rr 0.93 T1s -0.04 D0 0.09, the rest the registry's; other options and resolution)\n");
    api_response_clear(&res);
    return model;
}

static int gen_post(api_ctx *ctx, const char *path, const char *body, claim_hemi *h, int *extrap)
{
    json_error_t e;
    json_t *j = json_loads(body, 0, &e);
    if (!j) return -1;
    api_request req = {.method = "POST", .path = path, .body = j, .content_type = "application/json"};
    api_response res = {0};
    int st = api_dispatch(ctx, &req, &res);
    json_decref(j);
    st = st ? st : res.status;
    int rc = st == 200 ? claim_hemi_of(&res, h) : -1;
    if (st != 200) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "%s -> %d %s\n", path, st, d ? d : "");
        free(d);
    }
    if (extrap) *extrap = json_is_true(json_object_get(res.json, "extrapolated"));
    api_response_clear(&res);
    return rc;
}

static void gen_row(const char *name, const claim_errs *e)
{
    printf("  %-52s %6.2f     %6.2f     %6.2f  %d\n", name, e->hot, e->region_rms, e->region_max, e->nregion);
}

/* The whole study; 0 or -1. */
static int gen_run(api_ctx *ctx, const gen_setup *S, gen_result *R)
{
    memset(R, 0, sizeof *R);
    double t0 = gen_now();
    uint64_t seed = 0x9e3779b97f4a7c15u;
    for (int c = 0; c <= GEN_NCOND; c++) {
        engine_condition ec = gen_cond(c < GEN_NCOND ? S->lam[c] : S->lam_target);
        R->alpha_deg[c] = engine_alpha_tpp_deg(&ec);
    }
    long long ds = gen_dataset(ctx, S, &seed);
    long long model = ds > 0 ? gen_identify(ctx, S, ds, R) : -1;
    if (model <= 0) return -1;
    static claim_hemi truth, sweep[GEN_NCOND], est;
    static double lv[GEN_NCOND * CLAIM_MAX_DIRECTIONS], conv[CLAIM_MAX_DIRECTIONS];
    if (gen_truth_hemi(S->lam_target, 0, &seed, &truth)) return -1;
    int n = truth.nel * truth.naz;
    for (int c = 0; c < GEN_NCOND; c++) {
        if (gen_truth_hemi(S->lam[c], GEN_NOISE, &seed, &sweep[c])) return -1;
        memcpy(lv + (size_t)c * n, sweep[c].lv, sizeof(double) * (size_t)n);
    }
    char err[256];
    if (conventional_interpolate(S->lam, lv, GEN_NCOND, n, S->lam_target, conv, &R->conv_extrapolated, err, sizeof err))
        return fprintf(stderr, "conventional: %s\n", err), -1;
    R->conv = claim_compare(&truth, conv);
    char grid[256], cond[256], body[1024];
    snprintf(grid, sizeof grid,
             "\"azimuth_step_deg\":%d,\"elevation_step_deg\":%d,\"samples\":%d,\"metric\":\"bvispl\",\"radius_m\":%g",
             GEN_STEP, GEN_STEP, GEN_SAMPLES, GEN_RADIUS);
    engine_condition tc = gen_cond(S->lam_target);
    snprintf(cond, sizeof cond,
             "{\"mu\":%.10g,\"mach_hover\":%.10g,\"ct\":%.10g,\"lambda\":%.10g,\"density_kg_m3\":%.10g,"
             "\"sound_speed_m_s\":%.10g}",
             tc.mu, tc.mach_hover, tc.ct, tc.lambda, tc.density_kg_m3, tc.sound_speed_m_s);
    snprintf(body, sizeof body,
             "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"linear\",\"extrapolation\":\"auto\",%s}", model, cond,
             grid);
    if (gen_post(ctx, "/predict", body, &est, &R->physics_extrapolated)) return -1;
    R->physics = claim_compare(&truth, est.lv);
    R->share = claim_share_better(&truth, est.lv, conv);
    snprintf(body, sizeof body,
             "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"linear\",\"extrapolation\":\"trend\",%s}", model,
             cond, grid);
    if (gen_post(ctx, "/predict", body, &est, NULL)) return -1;
    R->trend = claim_compare(&truth, est.lv);
    /* the service's engine at the registry defaults, nothing identified: what the identification adds */
    snprintf(
        body, sizeof body,
        "{\"rotor\":{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971,"
        "\"twist_deg\":-10,\"root_cutout\":0.2},\"condition\":%s,%s}",
        cond, grid);
    if (gen_post(ctx, "/hemisphere", body, &est, NULL)) return -1;
    R->defaults = claim_compare(&truth, est.lv);
    int hot = 0;
    for (int i = 1; i < n; i++)
        if (truth.lv[i] > truth.lv[hot]) hot = i;
    R->truth_hot_db = truth.lv[hot];
    R->hot_az_deg = GEN_STEP * (hot % truth.naz), R->hot_el_deg = GEN_STEP * (hot / truth.naz);
    R->total_s = gen_now() - t0;
    printf("  sweep lambda");
    for (int c = 0; c < GEN_NCOND; c++) printf(" %.4f (alpha_tpp %+.2f deg)", S->lam[c], R->alpha_deg[c]);
    printf("; target %.4f (alpha_tpp %+.2f deg)\n", S->lam_target, R->alpha_deg[GEN_NCOND]);
    printf("  identified fit, BVISPL rms against the noisy measured (%.1f dB noise):", GEN_NOISE);
    for (int c = 0; c < GEN_NCOND; c++) printf(" %.2f", R->fit_rms_db[c]);
    printf(" dB\n  truth hot spot %.1f dB BVISPL at azimuth %d, elevation %d deg (%d deg grid, %g m)\n",
           R->truth_hot_db, R->hot_az_deg, R->hot_el_deg, GEN_STEP, GEN_RADIUS);
    printf("  BVISPL errors (dB) one step beyond the sweep   extrapolated flags: physics %d, conventional %d\n",
           R->physics_extrapolated, R->conv_extrapolated);
    printf("  case                                                 hot spot  region RMS  region max  (n)\n");
    gen_row("physics, /predict linear, extrapolation auto", &R->physics);
    gen_row("physics, /predict linear, extrapolation trend", &R->trend);
    gen_row("conventional energy extrapolation (noisy hemis)", &R->conv);
    gen_row("the engine at registry defaults (no identification)", &R->defaults);
    printf("  physics (auto) error <= conventional in %.0f %% of the region; study %.0f s\n", 100 * R->share,
           R->total_s);
    return 0;
}

#endif
