/* claim.c — see claim.h. */
#include "tests/support/claim.h"
#include "engine/estim/conventional.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int copy_cb(const db_point_row *r, void *u)
{
    claim_points *s = u;
    if (s->n < 8) {
        s->p[s->n] = *r;
        s->p[s->n].label = r->label ? strdup(r->label) : NULL;
        s->p[s->n].params_json = r->params_json ? strdup(r->params_json) : NULL;
        s->p[s->n].fit_json = r->fit_json ? strdup(r->fit_json) : NULL;
        s->p[s->n].inputs_json = r->inputs_json ? strdup(r->inputs_json) : NULL;
        s->n++;
    }
    return 0;
}

void claim_points_clear(claim_points *s)
{
    for (int i = 0; i < s->n; i++) db_point_clear(&s->p[i]);
    s->n = 0;
}

int claim_points_of(db_store *store, long long model_id, claim_points *s)
{
    char err[256];
    db_conn *c = db_conn_get(store, err, sizeof err);
    memset(s, 0, sizeof *s);
    return c && db_point_list(c, model_id, copy_cb, s) == DB_OK ? 0 : -1;
}

long long claim_model_with(db_store *store, long long model_id, const int *which, int k)
{
    char err[256];
    db_conn *c = db_conn_get(store, err, sizeof err);
    db_model_row m = {0};
    claim_points all;
    if (!c || k > 8 || db_model_get(c, model_id, &m) != DB_OK) return -1;
    if (claim_points_of(store, model_id, &all)) {
        db_model_clear(&m);
        return -1;
    }
    db_point_row sel[8];
    for (int i = 0; i < k; i++) sel[i] = all.p[which[i]];
    db_model_row nm = m;
    nm.id = 0;
    nm.name = (char *)"subset of a model (test)";
    long long id = db_model_put_points(c, &nm, sel, (size_t)k, err, sizeof err);
    db_model_clear(&m);
    claim_points_clear(&all);
    return id > 0 ? id : -1;
}

int claim_hemi_of(const api_response *res, claim_hemi *h)
{
    json_t *rows = json_object_get(res->json, "levels_db");
    h->nel = (int)json_array_size(rows);
    h->naz = (int)json_array_size(json_array_get(rows, 0));
    if (h->nel * h->naz > CLAIM_MAX_DIRECTIONS) return -1;
    for (int i = 0; i < h->nel; i++)
        for (int j = 0; j < h->naz; j++)
            h->lv[i * h->naz + j] = json_number_value(json_array_get(json_array_get(rows, (size_t)i), (size_t)j));
    return 0;
}

static int hot_index(const claim_hemi *t)
{
    int n = t->nel * t->naz, hot = 0;
    for (int i = 1; i < n; i++)
        if (t->lv[i] > t->lv[hot]) hot = i;
    return hot;
}

double claim_share_better(const claim_hemi *truth, const double *a, const double *b)
{
    int n = truth->nel * truth->naz, hot = hot_index(truth), c = 0, better = 0;
    for (int i = 0; i < n; i++)
        if (truth->lv[i] >= truth->lv[hot] - 10) {
            c++;
            better += fabs(a[i] - truth->lv[i]) <= fabs(b[i] - truth->lv[i]);
        }
    return c ? (double)better / c : 0;
}

claim_errs claim_compare(const claim_hemi *truth, const double *est)
{
    int n = truth->nel * truth->naz, hot = hot_index(truth);
    claim_errs e = {fabs(est[hot] - truth->lv[hot]), 0, 0, 0, est};
    for (int i = 0; i < n; i++)
        if (truth->lv[i] >= truth->lv[hot] - 10) {
            double d = fabs(est[i] - truth->lv[i]);
            e.region_rms += d * d, e.region_max = fmax(e.region_max, d), e.nregion++;
        }
    e.region_rms = e.nregion ? sqrt(e.region_rms / e.nregion) : 0;
    return e;
}

/* ---- the §5.2 run ---- */

typedef struct {
    api_ctx *ctx;
    char grid[160];
} claim_run;

static int post_json(api_ctx *ctx, const char *path, const char *body, api_response *res)
{
    json_error_t e;
    memset(res, 0, sizeof *res);
    json_t *j = json_loads(body, 0, &e);
    if (!j) return -1;
    api_request req = {0};
    req.method = "POST";
    req.path = path;
    req.body = j;
    req.content_type = "application/json";
    int st = api_dispatch(ctx, &req, res);
    json_decref(j);
    return st ? st : res->status;
}

static void condition_of(const db_point_row *p, char *out, size_t n)
{
    snprintf(out, n, "{\"mu\":%.10g,\"mach_hover\":%.10g,\"ct\":%.10g,\"lambda\":%.10g}", p->mu, p->mach_hover, p->ct,
             p->lambda);
}

/* path's BVISPL hemisphere for body into h; *extrap (may be NULL) the flag. */
static int hemi_post(const claim_run *cr, const char *path, const char *body, claim_hemi *h, int *extrap)
{
    api_response res;
    int st = post_json(cr->ctx, path, body, &res);
    int rc = st == 200 ? claim_hemi_of(&res, h) : -1;
    if (st != 200) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "claim: %s -> %d %s\n", path, st, d ? d : "");
        free(d);
    }
    if (extrap) *extrap = json_is_true(json_object_get(res.json, "extrapolated"));
    api_response_clear(&res);
    return rc;
}

static int truth_of(const claim_run *cr, const db_point_row *p, claim_hemi *h)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":1,\"condition\":%s,%s}", cond, cr->grid);
    return hemi_post(cr, "/hemisphere", b, h, NULL);
}

static int predict_of(const claim_run *cr, long long model, const db_point_row *p, const char *estimator,
                      const char *extrapolation, claim_hemi *h, int *extrap)
{
    char cond[256], b[1024];
    condition_of(p, cond, sizeof cond);
    snprintf(b, sizeof b, "{\"model_id\":%lld,\"condition\":%s,\"estimator\":\"%s\",\"extrapolation\":\"%s\",%s}",
             model, cond, estimator, extrapolation, cr->grid);
    return hemi_post(cr, "/predict", b, h, extrap);
}

static void row(const char *name, const claim_errs *e)
{
    printf("  %-44s %6.2f     %6.2f     %6.2f  %d\n", name, e->hot, e->region_rms, e->region_max, e->nregion);
}

int claim_seed_run(api_ctx *ctx, int step_deg, int samples, claim_result *r)
{
    claim_run cr = {ctx, ""};
    snprintf(cr.grid, sizeof cr.grid,
             "\"azimuth_step_deg\":%d,\"elevation_step_deg\":%d,\"samples\":%d,"
             "\"metric\":\"bvispl\",\"radius_m\":30",
             step_deg, step_deg, samples);
    memset(r, 0, sizeof *r);
    claim_points p;
    if (claim_points_of(ctx->store, 1, &p) || p.n != 4) return fprintf(stderr, "claim: no demo points\n"), -1;
    const double gam[4] = {-3.0, -6.0, -7.5, -9.0};
    static claim_hemi truth[4], est;
    static double lv[3 * CLAIM_MAX_DIRECTIONS], conv[CLAIM_MAX_DIRECTIONS];
    int rc = 0;
    for (int k = 0; k < 4 && !rc; k++) rc = truth_of(&cr, &p.p[k], &truth[k]);
    int n = truth[0].nel * truth[0].naz, hot = 0;
    for (int i = 1; i < n; i++)
        if (truth[2].lv[i] > truth[2].lv[hot]) hot = i;
    r->truth_hot_db = truth[2].lv[hot];
    r->hot_az_deg = step_deg * (hot % truth[0].naz), r->hot_el_deg = step_deg * (hot / truth[0].naz);

    /* interpolation to -7.5 from -3, -6, -9 */
    const int from3[3] = {0, 1, 3}, from2[2] = {1, 3};
    long long m3 = rc ? -1 : claim_model_with(ctx->store, 1, from3, 3);
    double s3[3] = {gam[0], gam[1], gam[3]}, s2[2] = {gam[1], gam[3]};
    if (m3 < 0) rc = -1;
    for (int k = 0; k < 3 && !rc; k++) memcpy(lv + k * n, truth[from3[k]].lv, sizeof(double) * (size_t)n);
    if (!rc) rc = conventional_interpolate(s3, lv, 3, n, -7.5, conv, &r->conv_interp_extrapolated, NULL, 0);
    if (!rc) r->interp_conv = claim_compare(&truth[2], conv);
    if (!rc) rc = predict_of(&cr, m3, &p.p[2], "linear", "auto", &est, &r->interp_extrapolated);
    if (!rc)
        r->interp_linear = claim_compare(&truth[2], est.lv),
        r->share_interp = claim_share_better(&truth[2], est.lv, conv);
    if (!rc) rc = predict_of(&cr, m3, &p.p[2], "rbf", "auto", &est, NULL);
    if (!rc) r->interp_rbf = claim_compare(&truth[2], est.lv);

    /* extrapolation to -3 from -6, -9 */
    long long m2 = rc ? -1 : claim_model_with(ctx->store, 1, from2, 2);
    if (m2 < 0) rc = -1;
    for (int k = 0; k < 2 && !rc; k++) memcpy(lv + k * n, truth[from2[k]].lv, sizeof(double) * (size_t)n);
    if (!rc) rc = conventional_interpolate(s2, lv, 2, n, -3.0, conv, &r->conv_extrap_extrapolated, NULL, 0);
    if (!rc) r->extrap_conv = claim_compare(&truth[0], conv);
    if (!rc) rc = predict_of(&cr, m2, &p.p[0], "linear", "auto", &est, &r->extrap_extrapolated);
    if (!rc)
        r->extrap_auto = claim_compare(&truth[0], est.lv),
        r->share_extrap = claim_share_better(&truth[0], est.lv, conv);
    if (!rc) rc = predict_of(&cr, m2, &p.p[0], "linear", "trend", &est, NULL);
    if (!rc) r->extrap_trend = claim_compare(&truth[0], est.lv);
    claim_points_clear(&p);
    if (rc) return fprintf(stderr, "claim: the comparison did not run\n"), -1;

    printf("  truth -7.5 deg hot spot: %.1f dB BVISPL at azimuth %d, elevation %d deg\n", r->truth_hot_db,
           r->hot_az_deg, r->hot_el_deg);
    printf("  BVISPL errors (dB), %dx%d deg grid, %d samples, region = within 10 dB of the truth's maximum:\n",
           step_deg, step_deg, samples);
    printf("  case                                         hot spot  region RMS  region max  (n)\n");
    row("-7.5 from -3,-6,-9  physics linear", &r->interp_linear);
    row("-7.5 from -3,-6,-9  physics rbf", &r->interp_rbf);
    row("-7.5 from -3,-6,-9  conventional", &r->interp_conv);
    row("-3 from -6,-9  physics linear, auto (held)", &r->extrap_auto);
    row("-3 from -6,-9  physics linear, trend", &r->extrap_trend);
    row("-3 from -6,-9  conventional", &r->extrap_conv);
    printf("  physics-based error <= conventional in %.0f %% of the region (interpolation), %.0f %% "
           "(extrapolation)\n",
           100 * r->share_interp, 100 * r->share_extrap);
    return 0;
}
