/* conventional.c — POST /hemisphere with method "conventional": the
 * RNM-style baseline (seed §5.2) between stored measured hemispheres. The
 * levels of each direction are interpolated on an energy basis (p²) linearly
 * in one governing parameter (default λ) between the measured conditions
 * (engine/conventional.c), so users can see the difference the physics
 * makes. Measured spheres hold 1/3-octave band levels, so the metrics are
 * the band sum (oaspl) and its A-weighted sum (dba); the harmonic metrics
 * (bvispl, lfspl) need the model. */
#include "api/compute.h"
#include "api/handlers.h"
#include "api/hemispheres.h"
#include "engine/estim/conventional.h"
#include "engine/signal/metrics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CONV_MAX 64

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

static double gov_of(const db_hemisphere_row *h, const char *p)
{
    return !strcmp(p, "mu") ? h->mu : !strcmp(p, "mach_hover") ? h->mach_hover : !strcmp(p, "ct") ? h->ct : h->lambda;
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

int api_hemisphere_conventional(api_ctx *ctx, const json_t *b, api_response *res)
{
    json_t *ids = json_object_get(b, "hemispheres");
    if (!json_is_array(ids) || json_array_size(ids) < 2 || json_array_size(ids) > CONV_MAX)
        return api_problem(res, API_P_VALIDATION, "hemispheres",
                           "method conventional needs hemispheres: the ids of 2..%d stored measured hemispheres", CONV_MAX);
    const char *param = json_string_value(json_object_get(b, "parameter"));
    if (!param) param = "lambda";
    if (strcmp(param, "lambda") && strcmp(param, "mu") && strcmp(param, "ct") && strcmp(param, "mach_hover"))
        return api_problem(res, API_P_VALIDATION, "parameter", "parameter must be one of lambda, mu, ct, mach_hover");
    const char *metric = json_string_value(json_object_get(b, "metric"));
    if (!metric) metric = "oaspl";
    if (strcmp(metric, "oaspl") && strcmp(metric, "dba"))
        return api_problem(res, API_P_VALIDATION, "metric",
                           "measured hemispheres hold 1/3-octave bands: method conventional gives oaspl or dba "
                           "(bvispl and lfspl need the model's harmonics)");
    engine_condition cond;
    if (api_condition_parse(json_object_get(b, "condition"), "condition", &cond, res)) return res->status;
    double sq = !strcmp(param, "mu") ? cond.mu : !strcmp(param, "mach_hover") ? cond.mach_hover
                : !strcmp(param, "ct") ? cond.ct : cond.lambda;
    compute_grid_spec spec;
    if (compute_grid_parse(b, 30.48, &spec, res)) return res->status;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    int m = (int)json_array_size(ids), ndir = 0, naz = 0, nel = 0;
    double s[CONV_MAX], *levels = NULL, *az = NULL, *el = NULL;
    int rc = 0;
    for (int k = 0; k < m && !rc; k++) {
        char f[32];
        snprintf(f, sizeof f, "hemispheres[%d]", k);
        json_t *v = json_array_get(ids, (size_t)k);
        long long id = json_is_integer(v) ? json_integer_value(v) : 0;
        db_hemisphere_row h = {0};
        if (id <= 0 || db_hemisphere_get(c, id, &h) != DB_OK) {
            rc = api_problem(res, API_P_NOT_FOUND, f, "%s: no stored hemisphere %lld", f, id);
            break;
        }
        if (!h.has_condition) {
            db_hemisphere_clear(&h);
            rc = api_problem(res, API_P_VALIDATION, f, "%s: hemisphere %lld has no governing parameters (import it with mu, mach_hover, ct, lambda)", f, id);
            break;
        }
        s[k] = gov_of(&h, param);
        db_hemisphere_clear(&h);
        fmt_band_grid g = {0};
        if (api_hemisphere_band_grid(ctx, id, &spec, &g, res)) { rc = res->status; break; }
        if (!levels) {
            naz = g.naz;
            nel = g.nel;
            ndir = naz * nel;
            levels = malloc(sizeof(double) * (size_t)ndir * (size_t)(m + 1));
            az = malloc(sizeof(double) * (size_t)(naz + nel));
            if (!levels || !az) { fmt_band_grid_free(&g); rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory"); break; }
            el = az + naz;
            memcpy(az, g.az, sizeof(double) * (size_t)naz);
            memcpy(el, g.el, sizeof(double) * (size_t)nel);
        }
        for (int d = 0; d < ndir; d++)
            levels[(size_t)k * (size_t)ndir + (size_t)d] = !strcmp(metric, "dba") ? dba_of(&g, (size_t)d) : g.oaspl_db[d];
        fmt_band_grid_free(&g);
    }
    if (!rc) {
        double *out = levels + (size_t)m * (size_t)ndir;
        int extrap = 0;
        char err[256];
        if (conventional_interpolate(s, levels, m, ndir, sq, out, &extrap, err, sizeof err)) {
            rc = api_problem(res, API_P_VALIDATION, "hemispheres", "%s", err);
        } else {
            json_t *axs = json_array(), *els = json_array();
            for (int j = 0; j < naz; j++) json_array_append_new(axs, json_real(az[j]));
            for (int i = 0; i < nel; i++) json_array_append_new(els, json_real(el[i]));
            res->json = json_pack("{s:o,s:o,s:o,s:s,s:f,s:s,s:O,s:s,s:f,s:b}", "azimuth_deg", axs, "elevation_deg", els,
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
