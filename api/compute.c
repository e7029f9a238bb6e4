/* compute.c — POST /timehistory and POST /hemisphere: the engine behind JSON.
 * Inputs come either explicitly (rotor, condition, params, effects) or from a
 * stored model (model_id: its rotor and effects, and the identified point
 * nearest the condition — the estimators of issue 5 replace the latter). */
#include "api/handlers.h"
#include "api/validate.h"
#include "engine/effects.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    api_rotor rotor;
    engine_condition cond;
    double *params;
    unsigned char *effects;
    engine_options opt;
    api_loads loads;
    long long model_id, point_id;
    double point_distance;
} compute_inputs;

static void inputs_free(compute_inputs *in)
{
    api_rotor_free(&in->rotor);
    api_loads_free(&in->loads);
    free(in->params);
    free(in->effects);
}

typedef struct {
    int found;
    long long id;
    double distance;
    char *params_json;
} nearest_ud;

static int nearest_cb(const db_point_row *p, void *u)
{
    nearest_ud *ud = u;
    if (ud->found) return 1;
    ud->found = 1;
    ud->id = p->id;
    ud->distance = p->distance;
    ud->params_json = p->params_json ? strdup(p->params_json) : NULL;
    return 1;
}

static int from_model(api_ctx *ctx, const json_t *body, compute_inputs *in, api_response *res)
{
    json_t *mid = json_object_get(body, "model_id");
    if (!json_is_integer(mid) || json_integer_value(mid) <= 0)
        return api_problem(res, API_P_VALIDATION, "model_id", "model_id must be a positive integer");
    in->model_id = json_integer_value(mid);
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    db_model_row m = {0};
    if (db_model_get(c, in->model_id, &m) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "model_id", "no model %lld", in->model_id);
    char *rname = NULL, *rjson = NULL;
    int rc = db_rotor_get(c, m.rotor_id, &rname, &rjson);
    json_t *rotor = rc == DB_OK ? json_loads(rjson, 0, NULL) : NULL;
    json_t *effects = m.effects_json ? json_loads(m.effects_json, 0, NULL) : NULL;
    free(rname);
    free(rjson);
    db_model_clear(&m);
    rc = rotor ? api_rotor_parse(rotor, "model.rotor", &in->rotor, res) :
                 api_problem(res, API_P_INTERNAL, "model_id", "model %lld has no readable rotor", in->model_id);
    if (!rc) rc = api_effects_parse(effects, "model.effects", in->effects, res);
    json_decref(rotor);
    json_decref(effects);
    if (rc) return res->status;
    /* the identified point nearest the condition, in governing parameters scaled by typical spans */
    const double g[4] = {in->cond.mu, in->cond.mach_hover, in->cond.ct, in->cond.lambda};
    const double scale[4] = {0.1, 0.1, 0.002, 0.01};
    nearest_ud ud = {0};
    if (db_point_nearest(c, in->model_id, g, scale, 1, nearest_cb, &ud) != DB_OK || !ud.found)
        return api_problem(res, API_P_VALIDATION, "model_id", "model %lld has no identified points",
                           in->model_id);
    json_t *params = ud.params_json ? json_loads(ud.params_json, 0, NULL) : NULL;
    free(ud.params_json);
    in->point_id = ud.id;
    in->point_distance = ud.distance;
    rc = api_params_parse(params, "model.points.params", in->params, res);
    json_decref(params);
    return rc ? res->status : 0;
}

/* Resolves the inputs common to /timehistory and /hemisphere. */
static int inputs_parse(api_ctx *ctx, const json_t *body, compute_inputs *in, api_response *res)
{
    memset(in, 0, sizeof *in);
    in->params = calloc((size_t)effects_param_count(), sizeof(double));
    in->effects = calloc((size_t)effects_count(), 1);
    if (!in->params || !in->effects) return api_problem(res, API_P_INTERNAL, NULL, "out of memory");
    effects_defaults(in->params, in->effects);
    if (json_object_get(body, "flight"))
        return api_problem(res, API_P_NOT_IMPLEMENTED, "flight",
                           "a dimensional flight is turned into a condition by POST /predict (issue 5); give a condition here");
    if (api_condition_parse(json_object_get(body, "condition"), "condition", &in->cond, res))
        return res->status;
    int has_model = json_object_get(body, "model_id") != NULL;
    if (has_model) {
        if (json_object_get(body, "rotor"))
            return api_problem(res, API_P_VALIDATION, "rotor", "give either model_id or rotor, not both");
        if (from_model(ctx, body, in, res)) return res->status;
    } else if (api_rotor_parse(json_object_get(body, "rotor"), "rotor", &in->rotor, res)) {
        return res->status;
    }
    /* explicit params/effects override the model's */
    if (api_params_parse(json_object_get(body, "params"), "params", in->params, res) ||
        api_effects_parse(json_object_get(body, "effects"), "effects", in->effects, res))
        return res->status;
    long samples;
    if (api_integer(body, "samples", "", 0, 1024, 16, ENGINE_MAX_SAMPLES, &samples, res)) return res->status;
    in->opt.samples = (int)samples;
    json_t *o = json_object_get(body, "options");
    if (o) {
        static const char *const known[] = {"thickness_model", "spanwise", "chordwise", "wake_revolutions", NULL};
        if (!json_is_object(o)) return api_problem(res, API_P_VALIDATION, "options", "options must be an object");
        if (api_only_keys(o, "options", known, res)) return res->status;
        const char *tm = json_string_value(json_object_get(o, "thickness_model"));
        if (json_object_get(o, "thickness_model")) {
            if (tm && strcmp(tm, "compact") == 0) in->opt.thickness_model = ENGINE_THICKNESS_COMPACT;
            else if (tm && strcmp(tm, "chordwise") == 0) in->opt.thickness_model = ENGINE_THICKNESS_CHORDWISE;
            else return api_problem(res, API_P_VALIDATION, "options.thickness_model",
                                    "options.thickness_model must be \"compact\" or \"chordwise\"");
        }
        long v;
        if (api_integer(o, "spanwise", "options", 0, 0, 0, ENGINE_MAX_SECTIONS, &v, res)) return res->status;
        in->opt.spanwise = (int)v;
        if (api_integer(o, "chordwise", "options", 0, 0, 0, 256, &v, res)) return res->status;
        in->opt.chordwise = (int)v;
        if (api_integer(o, "wake_revolutions", "options", 0, 0, 0, 16, &v, res)) return res->status;
        in->opt.wake_revolutions = (int)v;
    }
    if (json_object_get(body, "loads")) {
        if (api_loads_parse(json_object_get(body, "loads"), "loads", &in->loads, res)) return res->status;
        in->opt.loads = &in->loads.l;
    }
    return 0;
}

static json_t *metrics_json(const engine_metrics *m)
{
    return json_pack("{s:f,s:f,s:f,s:f,s:f}", "oaspl_db", m->oaspl_db, "bvispl_db", m->bvispl_db,
                     "lfspl_db", m->lfspl_db, "peak_to_peak_pa", m->peak_to_peak_pa, "dba", m->dba);
}

static json_t *array_json(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

static json_t *condition_json(const engine_condition *c)
{
    json_t *j = json_pack("{s:f,s:f,s:f,s:f,s:f,s:f}", "mu", c->mu, "mach_hover", c->mach_hover, "ct",
                          c->ct, "lambda", c->lambda, "density_kg_m3", c->density_kg_m3,
                          "sound_speed_m_s", c->sound_speed_m_s);
    if (c->has_alpha_tpp) json_object_set_new(j, "alpha_tpp_deg", json_real(c->alpha_tpp_deg));
    return j;
}

static void add_source(json_t *out, const compute_inputs *in)
{
    json_object_set_new(out, "condition", condition_json(&in->cond));
    json_object_set_new(out, "params", api_params_json(in->params));
    json_object_set_new(out, "effects", api_effects_json(in->effects));
    if (in->model_id) {
        json_object_set_new(out, "model_id", json_integer(in->model_id));
        json_object_set_new(out, "point_id", json_integer(in->point_id));
        json_object_set_new(out, "estimator", json_string("nearest"));
        json_object_set_new(out, "point_distance", json_real(in->point_distance));
    }
}

int api_timehistory(api_ctx *ctx, const api_request *req, api_response *res)
{
    compute_inputs in;
    api_observers obs = {0};
    int rc = inputs_parse(ctx, req->body, &in, res);
    if (!rc) rc = api_observers_parse(json_object_get(req->body, "observers"), "observers", &obs, res);
    if (rc) {
        inputs_free(&in);
        api_observers_free(&obs);
        return res->status;
    }
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&in.rotor.r, obs.xyz, obs.n, &in.opt, err, sizeof err);
    engine_result r;
    if (!ws || engine_evaluate(ws, &in.cond, in.params, in.effects, &r, err, sizeof err)) {
        api_problem(res, API_P_VALIDATION, NULL, "the engine refused the request: %s", err);
    } else {
        api_metrics_evaluations(1);
        json_t *list = json_array();
        json_t *time = json_array();
        for (int k = 0; k < r.samples; k++) json_array_append_new(time, json_real(k * r.period_s / r.samples));
        for (int i = 0; i < obs.n; i++) {
            json_t *o = json_pack("{s:f,s:f,s:f}", "azimuth_deg", obs.azimuth_deg[i], "elevation_deg",
                                  obs.elevation_deg[i], "radius_m", obs.radius_m[i]);
            if (obs.label[i][0]) json_object_set_new(o, "label", json_string(obs.label[i]));
            json_object_set(o, "time_s", time);
            json_object_set_new(o, "pressure_pa", array_json(r.pressure_pa + (size_t)i * r.samples, r.samples));
            json_t *comps = json_object();
            for (int c = 0; c < ENGINE_NCOMP; c++)
                if (r.component_pa[c])
                    json_object_set_new(comps, engine_component_name(c),
                                        array_json(r.component_pa[c] + (size_t)i * r.samples, r.samples));
            json_object_set_new(o, "components", comps);
            json_object_set_new(o, "metrics", metrics_json(&r.metrics[i]));
            json_array_append_new(list, o);
        }
        json_decref(time);
        res->status = 200;
        res->json = json_pack("{s:f,s:f,s:i,s:o}", "sample_rate_hz", r.sample_rate_hz, "period_s",
                              r.period_s, "samples", r.samples, "observers", list);
        add_source(res->json, &in);
    }
    engine_workspace_free(ws);
    inputs_free(&in);
    api_observers_free(&obs);
    return res->status;
}

/* ---- hemisphere ---- */

typedef enum { M_OASPL, M_BVISPL, M_LFSPL, M_DBA, M_PP } metric_kind;

typedef struct {
    const compute_inputs *in;
    const engine_observer *obs;
    double *levels;
    int first, count;
    metric_kind metric;
    int failed;
    char err[256];
} hemi_task;

static double metric_of(const engine_metrics *m, metric_kind k)
{
    switch (k) {
    case M_OASPL: return m->oaspl_db;
    case M_BVISPL: return m->bvispl_db;
    case M_LFSPL: return m->lfspl_db;
    case M_DBA: return m->dba;
    default: return m->peak_to_peak_pa;
    }
}

/* Evaluates the observers [first, first + count) in chunks on one workspace. */
static void *hemi_run(void *arg)
{
    hemi_task *t = arg;
    enum { CHUNK = 64 };
    for (int s = 0; s < t->count && !t->failed; s += CHUNK) {
        int n = t->count - s < CHUNK ? t->count - s : CHUNK;
        engine_workspace *ws = engine_workspace_alloc(&t->in->rotor.r, t->obs + t->first + s, n,
                                                      &t->in->opt, t->err, sizeof t->err);
        engine_result r;
        if (!ws || engine_evaluate(ws, &t->in->cond, t->in->params, t->in->effects, &r, t->err,
                                   sizeof t->err)) {
            t->failed = 1;
        } else {
            for (int i = 0; i < n; i++) t->levels[t->first + s + i] = metric_of(&r.metrics[i], t->metric);
            api_metrics_evaluations(1);
        }
        engine_workspace_free(ws);
    }
    return NULL;
}

static char *hemi_csv(const double *az, int naz, const double *el, int nel, const double *lv, size_t *len)
{
    size_t cap = (size_t)(naz + 1) * (size_t)(nel + 1) * 16 + 64, n = 0;
    char *s = malloc(cap);
    if (!s) return NULL;
    n += (size_t)snprintf(s + n, cap - n, "elevation_deg");
    for (int j = 0; j < naz; j++) n += (size_t)snprintf(s + n, cap - n, ",%g", az[j]);
    n += (size_t)snprintf(s + n, cap - n, "\n");
    for (int i = 0; i < nel; i++) {
        n += (size_t)snprintf(s + n, cap - n, "%g", el[i]);
        for (int j = 0; j < naz; j++) n += (size_t)snprintf(s + n, cap - n, ",%.3f", lv[(size_t)i * naz + j]);
        n += (size_t)snprintf(s + n, cap - n, "\n");
    }
    *len = n;
    return s;
}

int api_hemisphere(api_ctx *ctx, const api_request *req, api_response *res)
{
    const json_t *b = req->body;
    compute_inputs in;
    if (inputs_parse(ctx, b, &in, res)) {
        inputs_free(&in);
        return res->status;
    }
    double radius, daz, del, elmin, elmax;
    const char *metric = json_string_value(json_object_get(b, "metric"));
    const char *format = json_string_value(json_object_get(b, "format"));
    static const char *metrics[] = {"oaspl", "bvispl", "lfspl", "dba", "peak_to_peak"};
    int mk = -1;
    for (int i = 0; i < 5; i++)
        if (!metric || strcmp(metric, metrics[i]) == 0) mk = metric ? i : M_BVISPL;
    int rc = 0;
    if (mk < 0 || (json_object_get(b, "metric") && !metric))
        rc = api_problem(res, API_P_VALIDATION, "metric", "metric must be one of oaspl, bvispl, lfspl, dba, peak_to_peak");
    else if (format && strcmp(format, "json") && strcmp(format, "csv"))
        rc = api_problem(res, API_P_VALIDATION, "format",
                         "format must be json or csv (aam-netcdf and norah2-hem arrive with issue 9)");
    else if (api_number(b, "radius_m", "", 0, 10 * in.rotor.r.radius_m, 1e-3, 1e5, &radius, res) ||
             api_number(b, "azimuth_step_deg", "", 0, 5, 0.5, 90, &daz, res) ||
             api_number(b, "elevation_step_deg", "", 0, 5, 0.5, 90, &del, res) ||
             api_number(b, "elevation_min_deg", "", 0, 0, -90, 90, &elmin, res) ||
             api_number(b, "elevation_max_deg", "", 0, 90, -90, 90, &elmax, res))
        rc = res->status;
    else if (elmax < elmin)
        rc = api_problem(res, API_P_VALIDATION, "elevation_max_deg", "elevation_max_deg must not be below elevation_min_deg");
    if (rc) {
        inputs_free(&in);
        return res->status;
    }
    if (!json_object_get(b, "samples")) in.opt.samples = 512;
    int naz = (int)floor(360.0 / daz + 1e-9);
    int nel = (int)floor((elmax - elmin) / del + 1e-9) + 1;
    int n = naz * nel;
    double *az = malloc(sizeof(double) * (size_t)(naz + nel + n));
    engine_observer *obs = malloc(sizeof *obs * (size_t)n);
    if (!az || !obs) {
        free(az);
        free(obs);
        inputs_free(&in);
        return api_problem(res, API_P_INTERNAL, NULL, "out of memory");
    }
    double *el = az + naz, *lv = el + nel;
    const double d2r = M_PI / 180;
    for (int j = 0; j < naz; j++) az[j] = j * daz;
    for (int i = 0; i < nel; i++) el[i] = elmin + i * del;
    for (int i = 0; i < nel; i++)
        for (int j = 0; j < naz; j++)
            obs[i * naz + j] = (engine_observer){radius * cos(el[i] * d2r) * cos(az[j] * d2r),
                                                 radius * cos(el[i] * d2r) * sin(az[j] * d2r),
                                                 -radius * sin(el[i] * d2r)};
    int nt = ctx->compute_threads > 0 ? ctx->compute_threads : 1;
    if (nt > 64) nt = 64;
    if (nt > n) nt = n;
    hemi_task tasks[64];
    pthread_t th[64];
    int started[64] = {0};
    for (int t = 0; t < nt; t++) {
        tasks[t] = (hemi_task){&in, obs, lv, n * t / nt, n * (t + 1) / nt - n * t / nt, (metric_kind)mk, 0, ""};
        started[t] = t > 0 && pthread_create(&th[t], NULL, hemi_run, &tasks[t]) == 0;
    }
    hemi_run(&tasks[0]);
    for (int t = 1; t < nt; t++) {
        if (started[t]) pthread_join(th[t], NULL);
        else hemi_run(&tasks[t]);
    }
    const char *err = NULL;
    for (int t = 0; t < nt; t++)
        if (tasks[t].failed) err = tasks[t].err;
    if (err) {
        api_problem(res, API_P_VALIDATION, NULL, "the engine refused the request: %s", err);
    } else if (format && strcmp(format, "csv") == 0) {
        res->text = hemi_csv(az, naz, el, nel, lv, &res->text_len);
        res->content_type = "text/csv; charset=utf-8";
        res->status = res->text ? 200 : api_problem(res, API_P_INTERNAL, NULL, "out of memory");
    } else {
        json_t *rows = json_array();
        for (int i = 0; i < nel; i++) json_array_append_new(rows, array_json(lv + (size_t)i * naz, naz));
        res->json = json_pack("{s:o,s:o,s:o,s:s,s:f,s:i}", "azimuth_deg", array_json(az, naz),
                              "elevation_deg", array_json(el, nel), "levels_db", rows, "metric",
                              metrics[mk], "radius_m", radius, "samples", in.opt.samples);
        add_source(res->json, &in);
        res->status = 200;
    }
    free(az);
    free(obs);
    inputs_free(&in);
    return res->status;
}
