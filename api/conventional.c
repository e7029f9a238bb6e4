/* conventional.c — POST /hemisphere with method "conventional": the
 * RNM-style baseline (seed §5.2) between stored measured hemispheres. The
 * levels of each direction are interpolated on an energy basis (p²) linearly
 * in one governing parameter (default λ) between the measured conditions
 * (engine/conventional.c), so users can see the difference the physics
 * makes. Measured spheres hold 1/3-octave band levels, so the metrics are
 * the band sum (oaspl) and its A-weighted sum (dba); the harmonic metrics
 * (bvispl, lfspl) need the model. */
#include "api/request.h"
#include "api/metric.h"
#include "api/handlers.h"
#include "api/hemispheres.h"
#include "engine/estim/conventional.h"
#include "engine/signal/metrics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double dba_of(const fmt_band_grid *g, size_t d)
{
    double e = 0;
    int any = 0;
    for (int k = 0; k < g->nband; k++) {
        double L = g->level_db[d * (size_t)g->nband + (size_t)k];
        if (isnan(L)) return NAN;
        if (isinf(L)) continue;
        e += pow(10, (L + metrics_a_weighting_db(g->freq[k])) / 10);
        any = 1;
    }
    return any ? 10 * log10(e) : -INFINITY;
}

static json_t *levels_json(const double *lv, int nel, int naz)
{
    json_t *rows = json_array();
    for (int i = 0; i < nel; i++) {
        json_t *row = json_array();
        for (int j = 0; j < naz; j++) {
            double v = lv[(size_t)i * naz + j];
            json_array_append_new(row, isfinite(v) ? json_real(v) : json_null());
        }
        json_array_append_new(rows, row);
    }
    return rows;
}

int api_hemisphere_conventional(api_ctx *ctx, const api_conventional_request *rq, api_response *res)
{
    const char *param = api_governing_names[rq->parameter];
    const char *metric = api_metric_table[rq->metric].name;
    const engine_condition *q = &rq->cond;
    const double gq[API_GOVERNING_COUNT] = {q->mu, q->mach_hover, q->ct, q->lambda};
    double sq = gq[rq->parameter];
    const compute_grid_spec spec = rq->grid;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    int m = rq->n, ndir = 0, naz = 0, nel = 0;
    double s[API_CONVENTIONAL_MAX], *levels = NULL, *az = NULL, *el = NULL;
    int rc = 0;
    for (int k = 0; k < m && !rc; k++) {
        char f[32];
        snprintf(f, sizeof f, "hemispheres[%d]", k);
        long long id = rq->id[k];
        db_hemisphere_row h = {0};
        if (id <= 0 || db_hemisphere_get(c, id, &h) != DB_OK) {
            rc = api_problem(res, API_P_NOT_FOUND, f, "%s: no stored hemisphere %lld", f, id);
            break;
        }
        if (!h.has_condition) {
            db_hemisphere_clear(&h);
            rc = api_problem(
                res, API_P_VALIDATION, f,
                "%s: hemisphere %lld has no governing parameters (import it with mu, mach_hover, ct, lambda)", f, id);
            break;
        }
        const double gh[API_GOVERNING_COUNT] = {h.mu, h.mach_hover, h.ct, h.lambda};
        s[k] = gh[rq->parameter];
        db_hemisphere_clear(&h);
        fmt_band_grid g = {0};
        if (api_hemisphere_band_grid(ctx, id, &spec, &g, res)) {
            rc = res->status;
            break;
        }
        if (!levels) {
            naz = g.naz;
            nel = g.nel;
            ndir = naz * nel;
            levels = malloc(sizeof(double) * (size_t)ndir * (size_t)(m + 1));
            az = malloc(sizeof(double) * (size_t)(naz + nel));
            if (!levels || !az) {
                fmt_band_grid_free(&g);
                rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
                break;
            }
            el = az + naz;
            memcpy(az, g.az, sizeof(double) * (size_t)naz);
            memcpy(el, g.el, sizeof(double) * (size_t)nel);
        }
        for (int d = 0; d < ndir; d++)
            levels[(size_t)k * (size_t)ndir + (size_t)d] =
                rq->metric == API_METRIC_DBA ? dba_of(&g, (size_t)d) : g.oaspl_db[d];
        fmt_band_grid_free(&g);
    }
    if (!rc) {
        double *out = levels + (size_t)m * (size_t)ndir;
        int extrap = 0;
        char err[256];
        if (conventional_interpolate(s, levels, m, ndir, sq, out, &extrap, err, sizeof err)) {
            rc = api_problem(res, API_P_VALIDATION, "hemispheres", "%s", err);
        } else {
            json_t *axs = json_array(), *els = json_array(), *ids = json_array();
            for (int k = 0; k < m; k++) json_array_append_new(ids, json_integer(rq->id[k]));
            for (int j = 0; j < naz; j++) json_array_append_new(axs, json_real(az[j]));
            for (int i = 0; i < nel; i++) json_array_append_new(els, json_real(el[i]));
            res->json = json_pack("{s:o,s:o,s:o,s:s,s:f,s:s,s:o,s:s,s:f,s:b}", "azimuth_deg", axs, "elevation_deg", els,
                                  "levels_db", levels_json(out, nel, naz), "metric", metric, "radius_m", spec.radius_m,
                                  "method", "conventional", "hemispheres", ids, "parameter", param, "value", sq,
                                  "extrapolated", extrap);
            res->status = 200;
        }
    }
    free(levels);
    free(az);
    return res->status;
}
