/* bench_predict.c — the seed's §5.2 claim at full resolution (5 x 5 deg
 * BVISPL hemispheres, 512 samples): physics-based estimates (POST /predict)
 * of the -7.5 deg hemisphere from the -3, -6, -9 deg points and of the -3 deg
 * hemisphere from -6 and -9 deg, against the conventional energy
 * interpolation of the hemispheres (engine/conventional.h). tests/api/
 * test_predict.c asserts the same at 15 x 15 deg; this prints the table.
 * Usage: build/tests/bench/bench_predict */
#include <assert.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
#include "tests/support/claim.h"
#include "engine/conventional.h"

/* the test's cmocka assertions, as plain ones */
#define assert_int_equal(a, b) assert((a) == (b))
#define assert_true(a) assert(a)
#define assert_non_null(a) assert((a) != NULL)
#define assert_string_equal(a, b) assert(strcmp((a), (b)) == 0)

static api_ctx ctx;
static char dir[64];

static int setup(void)
{
    gsl_set_error_handler_off();
    snprintf(dir, sizeof dir, "/tmp/frame-bench-predict-XXXXXX");
    if (!mkdtemp(dir)) return -1;
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/frame.db", dir);
    ctx.store = db_store_open(path, err, sizeof err);
    ctx.db_ready = ctx.store != NULL;
    ctx.compute_threads = 2;
    ctx.workers = 1;
    ctx.openapi_path = "api/openapi.json";
    return ctx.store && api_seed_demo(&ctx, err, sizeof err) >= 0 ? 0 : -1;
}

static int teardown(void)
{
    db_store_close(ctx.store);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* POST /predict (or another path) with a JSON body; returns the status. */
static int post(const char *path, json_t *body, api_response *res)
{
    memset(res, 0, sizeof *res);
    api_request req = {0};
    req.method = "POST";
    req.path = path;
    req.body = body;
    req.content_type = "application/json";
    int st = api_dispatch(&ctx, &req, res);
    json_decref(body);
    return st ? st : res->status;
}

static json_t *jparse(const char *s)
{
    json_error_t e;
    json_t *j = json_loads(s, 0, &e);
    if (!j) fprintf(stderr, "bad test JSON: %s\n", e.text);
    return j;
}

/* The demo Bell 206B3 model (first seeded) and its -7.5 deg point. */
static long long bell_id(void) { return 1; }

typedef claim_points pts;
#define pts_clear claim_points_clear

/* The demo model's points, in seeding order: -3, -6, -7.5, -9 deg. */
static void bell_points(pts *s)
{
    assert_int_equal(claim_points_of(ctx.store, bell_id(), s), 0);
    assert_int_equal(s->n, 4);
}

/* A new model with the Bell rotor and the chosen points of the demo model. */
static long long model_with(const int *which, int k)
{
    long long id = claim_model_with(ctx.store, bell_id(), which, k);
    assert_true(id > 0);
    return id;
}

static void condition_of(const db_point_row *p, char *out, size_t n)
{
    snprintf(out, n, "{\"mu\":%.10g,\"mach_hover\":%.10g,\"ct\":%.10g,\"lambda\":%.10g}", p->mu, p->mach_hover, p->ct,
             p->lambda);
}

/* ---- the seed's claim (§5.2) ---- */

#define GRID "\"azimuth_step_deg\":5,\"elevation_step_deg\":5,\"samples\":512,\"metric\":\"bvispl\",\"radius_m\":30"

typedef claim_hemi hemi;
typedef claim_errs errs;
#define compare claim_compare
#define share_better claim_share_better

static void hemi_of(const api_response *res, hemi *h)
{
    assert_int_equal(claim_hemi_of(res, h), 0);
}

/* Truth: the demo model at its own point (nearest = the point itself). */
static void truth_hemi(const db_point_row *p, hemi *h)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":1,\"condition\":%s," GRID "}", cond);
    api_response res;
    assert_int_equal(post("/hemisphere", jparse(b), &res), 200);
    assert_true(json_number_value(json_object_get(res.json, "point_distance")) < 1e-9);
    hemi_of(&res, h);
    api_response_clear(&res);
}

static void predict_hemi(long long model, const db_point_row *p, const char *estimator, hemi *h, int *extrap)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"%s\"," GRID "}", model, cond, estimator);
    api_response res;
    assert_int_equal(post("/predict", jparse(b), &res), 200);
    *extrap = json_is_true(json_object_get(res.json, "extrapolated"));
    hemi_of(&res, h);
    api_response_clear(&res);
}


static void seed_claim(void)
{
    pts p;
    bell_points(&p);
    const double gam[4] = {-3.0, -6.0, -7.5, -9.0};
    hemi truth[4];
    for (int k = 0; k < 4; k++) truth_hemi(&p.p[k], &truth[k]);
    int n = truth[0].nel * truth[0].naz;
    int hot = 0;
    for (int i = 1; i < n; i++)
        if (truth[2].lv[i] > truth[2].lv[hot]) hot = i;
    printf("  truth -7.5 deg hot spot: %.1f dB BVISPL at azimuth %d, elevation %d deg\n", truth[2].lv[hot],
           5 * (hot % truth[0].naz), 5 * (hot / truth[0].naz));

    /* interpolation to -7.5 from -3, -6, -9 */
    const int from3[3] = {0, 1, 3};
    long long m3 = model_with(from3, 3);
    double s3[3] = {gam[0], gam[1], gam[3]}, lv3[3 * 19 * 72], conv[19 * 72];
    for (int k = 0; k < 3; k++) memcpy(lv3 + k * n, truth[from3[k]].lv, sizeof(double) * (size_t)n);
    int ex;
    assert_int_equal(conventional_interpolate(s3, lv3, 3, n, -7.5, conv, &ex, NULL, 0), 0);
    assert_int_equal(ex, 0);
    errs ec = compare(&truth[2], conv);
    hemi est, est_l;
    predict_hemi(m3, &p.p[2], "linear", &est_l, &ex);
    assert_int_equal(ex, 0);
    errs el = compare(&truth[2], est_l.lv);
    double share_i = share_better(&truth[2], est_l.lv, conv);
    predict_hemi(m3, &p.p[2], "rbf", &est, &ex);
    errs er = compare(&truth[2], est.lv);

    /* extrapolation to -3 from -6, -9 */
    const int from2[2] = {1, 3};
    long long m2 = model_with(from2, 2);
    double s2[2] = {gam[1], gam[3]}, lv2[2 * 19 * 72], conv2[19 * 72];
    for (int k = 0; k < 2; k++) memcpy(lv2 + k * n, truth[from2[k]].lv, sizeof(double) * (size_t)n);
    assert_int_equal(conventional_interpolate(s2, lv2, 2, n, -3.0, conv2, &ex, NULL, 0), 0);
    assert_int_equal(ex, 1);
    errs xc = compare(&truth[0], conv2);
    hemi est_x;
    predict_hemi(m2, &p.p[0], "linear", &est_x, &ex);
    assert_int_equal(ex, 1);
    errs xl = compare(&truth[0], est_x.lv);
    double share_x = share_better(&truth[0], est_x.lv, conv2);
    predict_hemi(m2, &p.p[0], "auto", &est, &ex);
    errs xa = compare(&truth[0], est.lv);

    printf("  BVISPL errors (dB), 5x5 deg grid, 512 samples, region = within 10 dB of the truth's maximum:\n");
    printf("  case                              hot spot  region RMS  region max  (n)\n");
    printf("  -7.5 from -3,-6,-9  physics linear  %6.2f     %6.2f     %6.2f  %d\n", el.hot, el.region_rms, el.region_max, el.nregion);
    printf("  -7.5 from -3,-6,-9  physics rbf     %6.2f     %6.2f     %6.2f\n", er.hot, er.region_rms, er.region_max);
    printf("  -7.5 from -3,-6,-9  conventional    %6.2f     %6.2f     %6.2f\n", ec.hot, ec.region_rms, ec.region_max);
    printf("  -3 from -6,-9       physics linear  %6.2f     %6.2f     %6.2f  %d\n", xl.hot, xl.region_rms, xl.region_max, xl.nregion);
    printf("  -3 from -6,-9       physics auto    %6.2f     %6.2f     %6.2f\n", xa.hot, xa.region_rms, xa.region_max);
    printf("  -3 from -6,-9       conventional    %6.2f     %6.2f     %6.2f\n", xc.hot, xc.region_rms, xc.region_max);
    printf("  physics-based (linear) error <= conventional in %.0f %% of the region (interpolation), %.0f %% "
           "(extrapolation)\n", 100 * share_i, 100 * share_x);
    (void)er;
    pts_clear(&p);
}

int main(void)
{
    if (setup()) {
        fprintf(stderr, "bench_predict: no store\n");
        return 1;
    }
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    seed_claim();
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("  wall time %.1f s (%d compute threads)\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec),
           ctx.compute_threads);
    return teardown() ? 1 : 0;
}
