/* hemispheres.c — measured hemispheres imported from AAM netCDF spheres or
 * NORAH2 .hem tables (issue 9).
 *
 * POST /hemispheres   body: the file, Content-Type application/x-netcdf (or
 *                     application/netcdf; application/octet-stream with the
 *                     CDF signature) or text/plain (.hem); query: name, and
 *                     the governing parameters mu, mach_hover, ct, lambda
 *                     (all four or none; a FRAME-written file carries them)
 *                     → 201 {id, ...} with Location.
 * GET /hemispheres    list, newest first (limit, offset).
 * GET /hemispheres/{id}  levels on the file's ART grid and its metadata;
 *                     ?grid=frame resamples the band sum (OASPL) onto
 *                     FRAME's azimuth x elevation grid (radius_m,
 *                     azimuth_step_deg, elevation_step_deg, elevation_min_deg,
 *                     elevation_max_deg as /hemisphere), lossless, in the
 *                     /hemisphere JSON shape, for side-by-side views. */
#include "api/hemispheres.h"
#include "api/compute.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A query number: 0 absent, 1 present and valid, -1 invalid (problem set). */
static int query_number(const api_request *req, const char *key, double lo, double hi, double *v, api_response *res)
{
    char buf[64], *end;
    if (!api_arg(req, key, buf, sizeof buf)) return 0;
    errno = 0;
    *v = strtod(buf, &end);
    if (end == buf || *end || errno || !isfinite(*v) || *v < lo || *v > hi)
        return api_problem(res, API_P_VALIDATION, key, "%s must be a number in %g..%g", key, lo, hi), -1;
    return 1;
}

/* mu, mach_hover, ct, lambda from the query (all or none), else from a
 * FRAME-written file's metadata. */
static int import_condition(const api_request *req, const fmt_sphere *s, db_hemisphere_row *h, json_t **cond,
                            api_response *res)
{
    static const char *const key[4] = {"mu", "mach_hover", "ct", "lambda"};
    static const double lo[4] = {0, 0.01, 1e-5, -0.5}, hi[4] = {1.5, 1.5, 0.1, 0.5};
    double g[4];
    int got = 0;
    for (int i = 0; i < 4; i++) {
        int r = query_number(req, key[i], lo[i], hi[i], &g[i], res);
        if (r < 0) return res->status;
        got += r;
    }
    if (got && got < 4)
        return api_problem(res, API_P_VALIDATION, "mu",
                           "give all four governing parameters (mu, mach_hover, ct, lambda) or none");
    json_t *fm = json_object_get(json_object_get(s->meta, "attributes"), "frame_metadata");
    if (!fm) fm = json_object_get(s->meta, "frame_metadata");
    json_t *fc = json_object_get(fm, "condition");
    if (got == 4) {
        *cond = json_pack("{s:f,s:f,s:f,s:f,s:s}", "mu", g[0], "mach_hover", g[1], "ct", g[2], "lambda", g[3], "source",
                          "query");
    } else if (json_is_object(fc)) {
        for (int i = 0; i < 4; i++) g[i] = json_number_value(json_object_get(fc, key[i]));
        *cond = json_deep_copy(fc);
        json_object_set_new(*cond, "source", json_string("file (FRAME metadata)"));
        got = 4;
    }
    if (got == 4) {
        h->has_condition = 1;
        h->mu = g[0], h->mach_hover = g[1], h->ct = g[2], h->lambda = g[3];
    }
    return 0;
}

static int import_read(const api_request *req, fmt_sphere *s, api_response *res)
{
    const char *ct = req->content_type ? req->content_type : "";
    const char *b = req->raw_body;
    size_t n = req->raw_len;
    int cdf = b && n >= 4 && memcmp(b, "CDF", 3) == 0;
    int nc = strncmp(ct, "application/x-netcdf", 20) == 0 || strncmp(ct, "application/netcdf", 18) == 0 ||
             (strncmp(ct, "application/octet-stream", 24) == 0 && cdf);
    int text = strncmp(ct, "text/plain", 10) == 0;
    if (!nc && !text)
        return api_problem(res, API_P_MEDIA_TYPE, "Content-Type",
                           "send an AAM sphere as application/x-netcdf or a NORAH2 .hem as text/plain, not %s",
                           ct[0] ? ct : "no content type");
    if (!b || !n) return api_problem(res, API_P_VALIDATION, "body", "the body is empty: send the file itself");
    char err[256] = "";
    int rc = nc ? fmt_read_aam(b, n, s, err, sizeof err) : fmt_read_hem(b, n, s, err, sizeof err);
    if (rc)
        return api_problem(res, API_P_VALIDATION, "body", "not a usable %s file: %s", nc ? "AAM netCDF" : "NORAH2 .hem",
                           err);
    return 0;
}

static int count_missing(const fmt_sphere *s)
{
    int m = 0;
    for (size_t c = 0; c < (size_t)s->nphi * s->ntheta * s->nfreq; c++) m += isnan(s->level_db[c]);
    return m;
}

static void default_name(const fmt_sphere *s, char *out, size_t n)
{
    const char *t = json_string_value(json_object_get(json_object_get(s->meta, "attributes"), "title"));
    snprintf(out, n, "%s", t && t[0] ? t : strcmp(s->format, "norah2-hem") == 0 ? "NORAH2 hemisphere" : "AAM sphere");
}

static int import_store(api_ctx *ctx, const api_request *req, fmt_sphere *s, api_response *res)
{
    char name[1024];
    if (!api_arg(req, "name", name, sizeof name)) default_name(s, name, sizeof name);
    if (!name[0]) return api_problem(res, API_P_VALIDATION, "name", "name must not be empty");
    /* jansson refuses invalid UTF-8: the answer and every list holding the name would lose it */
    if (!api_utf8_valid(name, strlen(name)))
        return api_problem(res, API_P_VALIDATION, "name", "name is not valid UTF-8 text");
    if (strlen(name) > 200) return api_problem(res, API_P_VALIDATION, "name", "name has more than 200 bytes");
    db_hemisphere_row h = {0};
    json_t *cond = NULL;
    if (import_condition(req, s, &h, &cond, res)) return res->status;
    db_conn *c = api_conn(ctx, res);
    if (!c) {
        json_decref(cond);
        return res->status;
    }
    double t, rh, p;
    int absorbed = fmt_absorption(s, &t, &rh, &p);
    json_object_set_new(s->meta, "levels_include_absorption",
                        absorbed ? json_pack("{s:f,s:f,s:f,s:f}", "to_radius_m", s->radius_m, "temperature_k", t,
                                             "relative_humidity_pct", rh, "pressure_pa", p)
                                 : json_false());
    json_object_set_new(s->meta, "cells",
                        json_string("measured or as the file says; -999 / NOVALUE cells are "
                                    "missing (null in levels_db)"));
    json_t *lv = fmt_levels_json(s);
    char *lv_s = json_dumps(lv, JSON_COMPACT | JSON_REAL_PRECISION(10));
    char *meta_s = json_dumps(s->meta, JSON_COMPACT | JSON_REAL_PRECISION(12));
    char *cond_s = cond ? json_dumps(cond, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
    json_decref(lv);
    h.name = name, h.format = (char *)s->format, h.meta_json = meta_s, h.levels_json = lv_s, h.condition_json = cond_s,
    h.radius_m = s->radius_m, h.nphi = s->nphi, h.ntheta = s->ntheta, h.nfreq = s->nfreq;
    char err[256] = "";
    int64_t id = lv_s && meta_s ? db_hemisphere_put(c, &h, err, sizeof err) : DB_EIO;
    free(lv_s), free(meta_s), free(cond_s);
    if (id <= 0) {
        json_decref(cond);
        return api_problem(res, API_P_INTERNAL, NULL, "cannot store the hemisphere: %s", err);
    }
    res->status = 201;
    snprintf(res->location, sizeof res->location, "/hemispheres/%lld", (long long)id);
    res->json = json_pack("{s:I,s:s,s:s,s:f,s:i,s:i,s:i,s:i,s:o}", "id", (json_int_t)id, "name", name, "format",
                          s->format, "radius_m", s->radius_m, "phi", s->nphi, "theta", s->ntheta, "frequencies",
                          s->nfreq, "missing_cells", count_missing(s), "condition", cond ? cond : json_null());
    return 201;
}

int api_hemispheres_import(api_ctx *ctx, const api_request *req, api_response *res)
{
    fmt_sphere s = {0};
    if (import_read(req, &s, res)) return res->status;
    import_store(ctx, req, &s, res);
    fmt_sphere_free(&s);
    return res->status;
}

static json_t *parse_or_null(const char *s)
{
    json_t *j = s ? json_loads(s, 0, NULL) : NULL;
    return j ? j : json_null();
}

static int row_cb(const db_hemisphere_row *r, void *ud)
{
    json_array_append_new(ud, json_pack("{s:I,s:s,s:s,s:f,s:i,s:i,s:i,s:o,s:s?}", "id", (json_int_t)r->id, "name",
                                        r->name ? r->name : "", "format", r->format ? r->format : "", "radius_m",
                                        r->radius_m, "phi", r->nphi, "theta", r->ntheta, "frequencies", r->nfreq,
                                        "condition", parse_or_null(r->condition_json), "created_at", r->created_at));
    return 0;
}

int api_hemispheres_list(api_ctx *ctx, const api_request *req, api_response *res)
{
    int limit, offset;
    if (api_paging(req, res, &limit, &offset)) return res->status;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    json_t *list = json_array();
    if (db_hemisphere_list(c, limit, offset, row_cb, list) != DB_OK) {
        json_decref(list);
        return api_problem(res, API_P_INTERNAL, NULL, "cannot list the hemispheres");
    }
    res->json = json_pack("{s:o,s:i,s:i}", "hemispheres", list, "limit", limit, "offset", offset);
    return res->status = 200;
}

/* FRAME's azimuth and elevation of every ART cell, and the band sum. */
static void add_frame_angles(json_t *out, const json_t *lv)
{
    json_t *phi = json_object_get(lv, "phi_deg"), *theta = json_object_get(lv, "theta_deg");
    json_t *levels = json_object_get(lv, "levels_db");
    json_t *az = json_array(), *el = json_array(), *sum = json_array();
    for (size_t i = 0; i < json_array_size(phi); i++) {
        json_t *ra = json_array(), *re = json_array(), *rs = json_array();
        for (size_t j = 0; j < json_array_size(theta); j++) {
            double a, e, l[1100];
            fmt_frame_from_art(json_number_value(json_array_get(theta, j)), json_number_value(json_array_get(phi, i)),
                               &a, &e);
            json_array_append_new(ra, json_real(round(a * 1e6) / 1e6));
            json_array_append_new(re, json_real(round(e * 1e6) / 1e6));
            json_t *cell = json_array_get(json_array_get(levels, i), j);
            int nf = (int)json_array_size(cell) < 1100 ? (int)json_array_size(cell) : 1100;
            for (int k = 0; k < nf; k++) {
                json_t *v = json_array_get(cell, (size_t)k);
                l[k] = json_is_number(v) ? json_number_value(v) : NAN;
            }
            double s = bands_sum_db(l, nf);
            json_array_append_new(rs, isfinite(s) ? json_real(round(s * 1e4) / 1e4) : json_null());
        }
        json_array_append_new(az, ra), json_array_append_new(el, re), json_array_append_new(sum, rs);
    }
    json_object_set_new(out, "frame_azimuth_deg", az);
    json_object_set_new(out, "frame_elevation_deg", el);
    json_object_set_new(out, "band_sum_db", sum);
}

static int get_frame_grid(api_ctx *ctx, const api_request *req, long long id, double radius_m, api_response *res)
{
    static const char *const keys[] = {"radius_m", "azimuth_step_deg", "elevation_step_deg", "elevation_min_deg",
                                       "elevation_max_deg"};
    json_t *q = json_object();
    for (int i = 0; i < 5; i++) {
        double v;
        int r = query_number(req, keys[i], -1e5, 1e5, &v, res);
        if (r < 0) return json_decref(q), res->status;
        if (r) json_object_set_new(q, keys[i], json_real(v));
    }
    compute_grid_spec spec;
    int rc = compute_grid_parse(q, radius_m, &spec, res);
    json_decref(q);
    if (rc) return res->status;
    fmt_band_grid g;
    if (api_hemisphere_band_grid(ctx, id, &spec, &g, res)) return res->status;
    json_t *az = json_array(), *el = json_array(), *rows = json_array();
    for (int j = 0; j < g.naz; j++) json_array_append_new(az, json_real(g.az[j]));
    for (int i = 0; i < g.nel; i++) {
        json_array_append_new(el, json_real(g.el[i]));
        json_t *row = json_array();
        for (int j = 0; j < g.naz; j++) {
            double v = g.oaspl_db[(size_t)i * g.naz + j];
            json_array_append_new(row, isfinite(v) ? json_real(v) : json_null());
        }
        json_array_append_new(rows, row);
    }
    res->json = json_pack("{s:I,s:o,s:o,s:o,s:s,s:f,s:s}", "id", (json_int_t)id, "azimuth_deg", az, "elevation_deg", el,
                          "levels_db", rows, "metric", "oaspl", "radius_m", g.radius_m, "note",
                          "band sum of the stored levels, any absorption they include removed, moved by spherical "
                          "spreading; null where the file has no value");
    fmt_band_grid_free(&g);
    return res->status = 200;
}

int api_hemispheres_get(api_ctx *ctx, const api_request *req, api_response *res)
{
    long long id = api_parse_id(req->id);
    if (!id) return api_problem(res, API_P_NOT_FOUND, "id", "hemisphere id must be a positive integer");
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    db_hemisphere_row h;
    if (db_hemisphere_get(c, id, &h) != DB_OK) return api_problem(res, API_P_NOT_FOUND, "id", "no hemisphere %lld", id);
    char grid[16];
    if (api_arg(req, "grid", grid, sizeof grid) && strcmp(grid, "art")) {
        double r = h.radius_m;
        db_hemisphere_clear(&h);
        if (strcmp(grid, "frame"))
            return api_problem(res, API_P_BAD_REQUEST, "grid", "grid must be art (the file's) or frame");
        return get_frame_grid(ctx, req, id, r, res);
    }
    json_t *lv = parse_or_null(h.levels_json);
    json_t *out = json_pack("{s:I,s:s,s:s,s:f,s:o,s:o,s:s?}", "id", (json_int_t)h.id, "name", h.name, "format",
                            h.format, "radius_m", h.radius_m, "condition", parse_or_null(h.condition_json), "metadata",
                            parse_or_null(h.meta_json), "created_at", h.created_at);
    db_hemisphere_clear(&h);
    if (json_is_object(lv)) {
        add_frame_angles(out, lv);
        json_object_del(lv, "radius_m");
        json_object_update(out, lv);
    }
    json_decref(lv);
    json_object_set_new(out, "angles",
                        json_string("ART: theta_deg from the nose (0) to the tail (180), phi_deg "
                                    "lateral from straight down, positive to starboard; levels_db"
                                    "[phi][theta][frequency], null = no value"));
    res->json = out;
    return res->status = 200;
}

/* The store I/O of method conventional and ?grid=frame: the codec resamples,
 * this reads the stored sphere. */
int api_hemisphere_band_grid(api_ctx *ctx, long long id, const fmt_grid_spec *spec, fmt_band_grid *out,
                             api_response *res)
{
    memset(out, 0, sizeof *out);
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    db_hemisphere_row h;
    if (db_hemisphere_get(c, id, &h) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "hemisphere_id", "no hemisphere %lld", id);
    fmt_sphere s = {0};
    char err[256] = "";
    json_t *lv = json_loads(h.levels_json, 0, NULL);
    s.meta = json_loads(h.meta_json, 0, NULL);
    s.format = strcmp(h.format, "norah2-hem") == 0 ? "norah2-hem" : "aam-netcdf";
    db_hemisphere_clear(&h);
    int rc = fmt_levels_parse(lv, &s, err, sizeof err);
    json_decref(lv);
    if (rc) {
        json_decref(s.meta);
        return api_problem(res, API_P_INTERNAL, "hemisphere_id", "hemisphere %lld: %s", id, err);
    }
    rc = fmt_band_grid_from_sphere(&s, spec, out);
    fmt_sphere_free(&s);
    return rc ? api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory") : 0;
}

/* ---- a stored hemisphere as a levels dataset (POST /datasets) ---- */

/* For each of the 31 bands of bands_db, the file's frequency index (within
 * 6 % of the nominal centre, as fmt_band_grid_from_sphere takes it) or -1;
 * 0, or -1 when a frequency of the file is no one-third-octave band of
 * bands_db or two fall in the same band (narrowband levels are no band
 * levels: they would have to be summed, not read). */
static int sphere_bands(const fmt_sphere *s, int *band_f)
{
    for (int k = 0; k < BANDS_N; k++) band_f[k] = -1;
    for (int f = 0; f < s->nfreq; f++) {
        int hit = -1;
        for (int k = 0; k < BANDS_N && hit < 0; k++)
            if (fabs(s->freq[f] / bands_nominal_hz(k) - 1) < 0.06) hit = k;
        if (hit < 0 || band_f[hit] >= 0) return -1;
        band_f[hit] = f;
    }
    return 0;
}

/* The observers of sphere s: one per ART cell with a value, its levels as
 * bands_db at the file's radius (null where the file has none). */
static json_t *sphere_observers(const fmt_sphere *s, const int *band_f)
{
    json_t *obs = json_array();
    for (int i = 0; obs && i < s->nphi; i++)
        for (int j = 0; j < s->ntheta; j++) {
            const double *l = s->level_db + ((size_t)i * s->ntheta + j) * s->nfreq;
            json_t *b = json_array();
            int any = 0;
            for (int k = 0; b && k < BANDS_N; k++) {
                double v = band_f[k] >= 0 ? l[band_f[k]] : NAN;
                any |= !isnan(v);
                json_array_append_new(b, isnan(v) ? json_null() : json_real(v));
            }
            if (!any) { /* not measured: skipped, never invented */
                json_decref(b);
                continue;
            }
            double az, el;
            char label[64];
            fmt_frame_from_art(s->theta[j], s->phi[i], &az, &el);
            snprintf(label, sizeof label, "phi%g_theta%g", s->phi[i], s->theta[j]);
            json_t *o =
                json_pack("{s:s,s:f,s:f,s:f,s:{s:o}}", "label", label, "azimuth_deg", round(az * 1e6) / 1e6,
                          "elevation_deg", round(el * 1e6) / 1e6, "radius_m", s->radius_m, "levels", "bands_db", b);
            if (!o || json_array_append_new(obs, o)) {
                json_decref(obs);
                return NULL;
            }
        }
    return obs;
}

/* The stored sphere id into s; 0 or a problem. */
static int sphere_load(db_conn *c, long long id, fmt_sphere *s, db_hemisphere_row *h, api_response *res)
{
    if (db_hemisphere_get(c, id, h) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "hemisphere_id", "no hemisphere %lld", id);
    char err[256] = "";
    json_t *lv = json_loads(h->levels_json, 0, NULL);
    s->meta = json_loads(h->meta_json, 0, NULL);
    s->format = strcmp(h->format, "norah2-hem") == 0 ? "norah2-hem" : "aam-netcdf";
    int rc = fmt_levels_parse(lv, s, err, sizeof err);
    json_decref(lv);
    if (rc) return api_problem(res, API_P_INTERNAL, "hemisphere_id", "hemisphere %lld: %s", id, err);
    s->radius_m = h->radius_m;
    return 0;
}

/* The request's rotor, else the one the hemisphere carries if it is complete. */
static json_t *sphere_rotor(const json_t *body, const fmt_sphere *s, long long id, api_response *res)
{
    json_t *r = json_object_get(body, "rotor");
    if (!r) {
        json_t *fm = json_object_get(json_object_get(s->meta, "attributes"), "frame_metadata");
        if (!fm) fm = json_object_get(s->meta, "frame_metadata");
        api_rotor rot = {0};
        api_invalid e = {0};
        r = json_object_get(fm, "rotor");
        int ok = r && !api_rotor_parse_v(r, "rotor", &rot, &e);
        api_rotor_free(&rot);
        if (!ok) {
            api_problem(res, API_P_VALIDATION, "rotor", "rotor is required: hemisphere %lld carries no complete rotor",
                        id);
            return NULL;
        }
    }
    return json_deep_copy(r);
}

/* The request's condition, else the hemisphere's (without its note on where it came from). */
static json_t *sphere_condition(const json_t *body, const db_hemisphere_row *h, long long id, api_response *res)
{
    json_t *c = json_object_get(body, "condition");
    if (c) return json_deep_copy(c);
    json_t *hc = h->condition_json ? json_loads(h->condition_json, 0, NULL) : NULL;
    if (!json_is_object(hc)) {
        json_decref(hc);
        api_problem(res, API_P_VALIDATION, "condition", "condition is required: hemisphere %lld carries none", id);
        return NULL;
    }
    json_object_del(hc, "source");
    return hc;
}

json_t *api_dataset_from_hemisphere(api_ctx *ctx, const json_t *body, api_response *res)
{
    static const char *const known[] = {"hemisphere_id", "condition", "rotor",       "name",
                                        "label",         "source",    "description", NULL};
    long id;
    if (api_only_keys(body, "", known, res) || api_integer(body, "hemisphere_id", "", 1, 0, 1, 1L << 62, &id, res))
        return NULL;
    api_rotor rot = {0};
    engine_condition cond;
    /* the request's own members named as the request names them */
    if (json_object_get(body, "rotor")) {
        int rc = api_rotor_parse(json_object_get(body, "rotor"), "rotor", &rot, res);
        api_rotor_free(&rot);
        if (rc) return NULL;
    }
    if (json_object_get(body, "condition") &&
        api_condition_parse(json_object_get(body, "condition"), "condition", &cond, res))
        return NULL;
    static const char *const text[] = {"name", "label"};
    for (int i = 0; i < 2; i++) {
        const json_t *t = json_object_get(body, text[i]);
        if (t && (!json_is_string(t) || json_string_length(t) == 0 || json_string_length(t) > 128)) {
            api_problem(res, API_P_VALIDATION, text[i], "%s must be a string of 1..128 characters", text[i]);
            return NULL;
        }
    }
    const json_t *js = json_object_get(body, "source");
    if (js && !json_is_string(js)) {
        api_problem(res, API_P_VALIDATION, "source",
                    "source must be one of wind_tunnel, flight_test, synthetic, simulation (the hemisphere is the "
                    "provenance)");
        return NULL;
    }
    db_conn *c = api_conn(ctx, res);
    if (!c) return NULL;
    fmt_sphere s = {0};
    db_hemisphere_row h = {0};
    json_t *doc = NULL, *obs = NULL, *rotor = NULL, *condition = NULL;
    int band_f[BANDS_N];
    if (sphere_load(c, id, &s, &h, res)) goto done;
    if (sphere_bands(&s, band_f)) {
        api_problem(res, API_P_VALIDATION, "hemisphere_id",
                    "hemisphere %ld holds levels at frequencies that are not one-third-octave bands (10 Hz - 10 kHz, "
                    "one level per band): only band levels make a levels dataset",
                    id);
        goto done;
    }
    if (!(rotor = sphere_rotor(body, &s, id, res)) || !(condition = sphere_condition(body, &h, id, res))) goto done;
    obs = sphere_observers(&s, band_f);
    if (!obs) {
        api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        goto done;
    }
    if (json_array_size(obs) == 0) {
        api_problem(res, API_P_VALIDATION, "hemisphere_id", "hemisphere %ld has no cell with a value", id);
        goto done;
    }
    const char *label = json_string_value(json_object_get(body, "label"));
    const char *name = json_string_value(json_object_get(body, "name"));
    char deflabel[64];
    snprintf(deflabel, sizeof deflabel, "hemisphere %ld", id);
    double t, rh, p;
    int absorbed = fmt_absorption(&s, &t, &rh, &p);
    json_t *src = json_pack("{s:I,s:s,s:s,s:f,s:b,s:s}", "hemisphere_id", (json_int_t)id, "hemisphere", h.name,
                            "format", s.format, "radius_m", s.radius_m, "levels_include_absorption", absorbed, "levels",
                            "bands_db: the file's one-third-octave levels at radius_m as stored; cells "
                            "without a value skipped");
    if (src && js) json_object_set(src, "kind", (json_t *)js);
    doc = json_pack("{s:s,s:o,s:o,s:[{s:s,s:o,s:o}]}", "name", name ? name : h.name, "source", src, "rotor", rotor,
                    "conditions", "label", label ? label : deflabel, "condition", condition, "observers", obs);
    rotor = condition = obs = NULL; /* the pack took them, or freed them on failure */
    if (doc && json_object_get(body, "description"))
        json_object_set(doc, "description", json_object_get(body, "description"));
    if (!doc) api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
done:
    json_decref(obs);
    json_decref(rotor);
    json_decref(condition);
    db_hemisphere_clear(&h);
    fmt_sphere_free(&s);
    return doc;
}
