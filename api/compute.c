/* compute.c — the engine behind JSON, shared by /timehistory, /hemisphere
 * and /predict (their handlers: timehistory.c, hemisphere.c, predict.c).
 * Inputs come either explicitly (rotor, condition, params, effects) or from a
 * stored model (model_id: its rotor and effects, and the identified point
 * nearest the condition — the estimators of issue 5 replace the latter). */
#include "api/compute.h"
#include "api/handlers.h"
#include "api/metric.h"
#include "api/points.h"
#include "api/plugins.h"
#include "engine/bvi_chord.h"
#include "engine/effects.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void compute_inputs_free(compute_inputs *in)
{
    api_rotor_free(&in->rotor);
    api_loads_free(&in->loads);
    free(in->params);
    free(in->effects);
    json_decref(in->source);
    memset(in, 0, sizeof *in);
}

int compute_inputs_init(compute_inputs *in, api_invalid *e)
{
    memset(in, 0, sizeof *in);
    in->params = calloc((size_t)effects_param_count(), sizeof(double));
    in->effects = calloc((size_t)effects_count(), 1);
    if (!in->params || !in->effects) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    effects_defaults(in->params, in->effects);
    in->opt.samples = 1024;
    return 0;
}

int compute_inputs_model(api_ctx *ctx, long long model_id, compute_inputs *in, api_invalid *e)
{
    in->model_id = model_id;
    db_conn *c = api_conn_v(ctx, e);
    if (!c) return e->status;
    db_model_row m = {0};
    int got = db_model_get(c, model_id, &m);
    if (got == DB_ENOTFOUND) return api_invalid_set(e, API_P_NOT_FOUND, "model_id", "no model %lld", model_id);
    if (got != DB_OK)
        return api_invalid_set(e, API_P_UNAVAILABLE, "model_id", "model %lld cannot be read now: %s", model_id,
                               db_strerror(got));
    char *rname = NULL, *rjson = NULL;
    int rc = db_rotor_get(c, m.rotor_id, &rname, &rjson);
    json_t *rotor = rc == DB_OK ? json_loads(rjson, 0, NULL) : NULL;
    json_t *effects = m.effects_json ? json_loads(m.effects_json, 0, NULL) : NULL;
    json_t *report = m.report_json ? json_loads(m.report_json, 0, NULL) : NULL; /* the plug-ins it records */
    free(rname);
    free(rjson);
    db_model_clear(&m);
    rc = rotor ? api_rotor_parse_v(rotor, "model.rotor", &in->rotor, e)
               : api_invalid_set(e, API_P_INTERNAL, "model_id", "model %lld has no readable rotor", model_id);
    if (!rc) rc = api_model_effects_parse_v(effects, report, model_id, in->effects, e);
    json_decref(rotor);
    json_decref(effects);
    json_decref(report);
    return rc ? e->status : 0;
}

/* The model's identified point nearest the condition (governing parameters
 * scaled by typical spans); the estimators of /predict do better. */
/* The front entry of an identified point's Pareto front nearest t (seed
 * §3.1.2: the observer weighting chosen at query time), or NULL. */
static json_t *pareto_pick(const char *fit_json, double t)
{
    json_t *fit = fit_json ? json_loads(fit_json, 0, NULL) : NULL;
    json_t *front = json_object_get(json_object_get(fit, "pareto"), "front"), *best = NULL;
    double bd = 1e300;
    size_t i;
    json_t *e;
    json_array_foreach(front, i, e)
    {
        double d = fabs(json_number_value(json_object_get(e, "t")) - t);
        if (d < bd) {
            bd = d;
            best = e;
        }
    }
    if (best) json_incref(best);
    json_decref(fit);
    return best;
}

static int nearest_point(api_ctx *ctx, const json_t *body, compute_inputs *in, api_invalid *e)
{
    db_conn *c = api_conn_v(ctx, e);
    if (!c) return e->status;
    const double scale[4] = {0.1, 0.1, 0.002, 0.01};
    api_point_near ud; /* nearest in the governing parameters and the known inputs (points.h) */
    if (api_point_nearest(c, in->model_id, &in->cond, scale, &ud) != DB_OK || !ud.found) {
        api_point_near_free(&ud);
        return api_invalid_set(e, API_P_VALIDATION, "model_id", "model %lld has no identified points", in->model_id);
    }
    if (ud.oom) {
        free(ud.params_json);
        free(ud.fit_json);
        return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    json_t *params = ud.params_json ? json_loads(ud.params_json, 0, NULL) : NULL;
    json_t *pt = json_object_get(body, "pareto_t");
    json_t *pick = NULL;
    if (pt) {
        if (!json_is_number(pt) || json_number_value(pt) < 0 || json_number_value(pt) > 1) {
            free(ud.params_json);
            free(ud.fit_json);
            json_decref(params);
            return api_invalid_set(e, API_P_VALIDATION, "pareto_t", "pareto_t must be a number in [0, 1]");
        }
        pick = pareto_pick(ud.fit_json, json_number_value(pt));
        if (!pick) {
            free(ud.params_json);
            free(ud.fit_json);
            json_decref(params);
            return api_invalid_set(e, API_P_VALIDATION, "pareto_t",
                                   "the model's point %lld has no Pareto front (identify with \"pareto\")",
                                   (long long)ud.id);
        }
        json_decref(params);
        params = json_incref(json_object_get(pick, "params"));
    }
    free(ud.params_json);
    free(ud.fit_json);
    in->point_id = ud.id;
    in->point_distance = ud.distance;
    api_model_params_prune(params); /* an absent plug-in's parameters (its effect was off: compute_inputs_model) */
    int rc = api_params_parse_stored_v(params, "model.points.params", in->params, e);
    json_decref(params);
    if (!rc) {
        in->source = json_pack("{s:s,s:I,s:f}", "estimator", "nearest", "point_id", (json_int_t)ud.id, "point_distance",
                               ud.distance);
        if (pick)
            json_object_set_new(in->source, "pareto",
                                json_pack("{s:O,s:O,s:O}", "t", json_object_get(pick, "t"), "error_a",
                                          json_object_get(pick, "error_a"), "error_b",
                                          json_object_get(pick, "error_b")));
    }
    json_decref(pick);
    return rc ? e->status : 0;
}

/* options.NAME as one of the strings of names[] (NULL-terminated): its index, -1 when absent, -2 with e set. */
static int option_choice(const json_t *o, const char *name, const char *const *names, api_invalid *e)
{
    const json_t *v = json_object_get(o, name);
    if (!v) return -1;
    const char *s = json_string_value(v);
    for (int i = 0; s && names[i]; i++)
        if (strcmp(s, names[i]) == 0) return i;
    char field[64], list[128] = "";
    snprintf(field, sizeof field, "options.%s", name);
    for (int i = 0; names[i]; i++)
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s\"%s\"", i ? " or " : "", names[i]);
    api_invalid_set(e, API_P_VALIDATION, field, "%s must be %s", field, list);
    return -2;
}

int compute_inputs_overrides(const json_t *body, compute_inputs *in, api_invalid *e)
{
    if (api_params_parse_v(json_object_get(body, "params"), "params", in->params, e) ||
        api_effects_parse_v(json_object_get(body, "effects"), "effects", in->effects, e))
        return e->status;
    long samples;
    if (api_integer_v(body, "samples", "", 0, in->opt.samples ? in->opt.samples : 1024, 16, ENGINE_MAX_SAMPLES,
                      &samples, e))
        return e->status;
    in->opt.samples = (int)samples;
    json_t *o = json_object_get(body, "options");
    if (o) {
        static const char *const known[] = {"thickness_model",  "spanwise",      "chordwise",
                                            "wake_revolutions", "bvi_chordwise", "span_refinement",
                                            "gust_response",    "ground_plane",  NULL};
        if (!json_is_object(o)) return api_invalid_set(e, API_P_VALIDATION, "options", "options must be an object");
        if (api_only_keys_v(o, "options", known, e)) return e->status;
        const char *tm = json_string_value(json_object_get(o, "thickness_model"));
        if (json_object_get(o, "thickness_model")) {
            if (tm && strcmp(tm, "compact") == 0)
                in->opt.thickness_model = ENGINE_THICKNESS_COMPACT;
            else if (tm && strcmp(tm, "chordwise") == 0)
                in->opt.thickness_model = ENGINE_THICKNESS_CHORDWISE;
            else
                return api_invalid_set(e, API_P_VALIDATION, "options.thickness_model",
                                       "options.thickness_model must be \"compact\" or \"chordwise\"");
        }
        long v;
        if (api_integer_v(o, "spanwise", "options", 0, 0, 0, ENGINE_MAX_SECTIONS, &v, e)) return e->status;
        in->opt.spanwise = (int)v;
        if (api_integer_v(o, "chordwise", "options", 0, 0, 0, 256, &v, e)) return e->status;
        in->opt.chordwise = (int)v;
        if (api_integer_v(o, "wake_revolutions", "options", 0, 0, 0, 16, &v, e)) return e->status;
        in->opt.wake_revolutions = (int)v;
        if (api_integer_v(o, "bvi_chordwise", "options", 0, 0, 0, BVI_CHORD_MAX, &v, e)) return e->status;
        in->opt.bvi_chordwise = (int)v;
        /* issue 16's switches (engine/engine.h options): the engine had them, a request could not reach them */
        if (api_integer_v(o, "span_refinement", "options", 0, 0, -1, 16, &v, e)) return e->status;
        in->opt.span_refinement = (int)v;
        static const char *const gust[] = {"wagner", "kussner", NULL}, *const plane[] = {"tip_path_plane", "level",
                                                                                         NULL};
        int k;
        if ((k = option_choice(o, "gust_response", gust, e)) < -1) return e->status;
        if (k >= 0) in->opt.gust_response = k;
        if ((k = option_choice(o, "ground_plane", plane, e)) < -1) return e->status;
        if (k >= 0) in->opt.ground_level = k;
    }
    if (json_object_get(body, "loads")) {
        if (api_loads_parse_v(json_object_get(body, "loads"), "loads", &in->loads, e)) return e->status;
        in->opt.loads = &in->loads.l;
    }
    json_t *inc = json_object_get(body, "include");
    if (inc) {
        static const char *const names[] = {"section_loads", "tip_vortex", "harmonics"};
        if (!json_is_array(inc))
            return api_invalid_set(e, API_P_VALIDATION, "include", "include must be an array of names");
        size_t i;
        json_t *v;
        json_array_foreach(inc, i, v)
        {
            int k = -1;
            for (int j = 0; j < 3; j++)
                if (json_is_string(v) && !strcmp(json_string_value(v), names[j])) k = j;
            if (k < 0) {
                char f[32];
                snprintf(f, sizeof f, "include[%zu]", i);
                return api_invalid_set(e, API_P_VALIDATION, f, "%s must be section_loads, tip_vortex or harmonics", f);
            }
            in->include |= 1u << k;
        }
    }
    return 0;
}

static json_t *array_json(const double *x, int n);

/* The spectrum of one revolution at the rotor harmonics 1 .. samples/2. */
static json_t *harmonics_json(const double *p, int samples, double period_s)
{
    int h = samples / 2;
    double *amp = malloc(sizeof(double) * (size_t)(h + 1) * 2), *ph = amp ? amp + h + 1 : NULL;
    if (!amp || engine_harmonics(p, samples, amp, ph)) { /* an allocation failed */
        free(amp);
        return NULL;
    }
    json_t *n = json_array(), *f = json_array(), *a = json_array(), *d = json_array(), *l = json_array();
    for (int k = 1; k <= h; k++) {
        json_array_append_new(n, json_integer(k));
        json_array_append_new(f, json_real(k / period_s));
        json_array_append_new(a, json_real(amp[k]));
        json_array_append_new(d, json_real(ph[k] * 180 / M_PI));
        json_array_append_new(l, json_real(amp[k] > 0 ? 20 * log10(amp[k] / M_SQRT2 / UNITS_PREF_PA) : -1000));
    }
    free(amp);
    return json_pack("{s:o,s:o,s:o,s:o,s:o}", "harmonic", n, "frequency_hz", f, "amplitude_pa", a, "phase_deg", d,
                     "level_db", l);
}

static json_t *section_loads_json(engine_workspace *ws, const compute_inputs *in)
{
    int nsec, nazi;
    const double *r, *cn;
    char err[256];
    if (engine_section_loads(ws, &nsec, &nazi, &r, &cn, err, sizeof err)) return json_pack("{s:s}", "error", err);
    json_t *rr = json_array(), *rm = json_array(), *az = json_array(), *rows = json_array();
    for (int i = 0; i < nsec; i++) {
        json_array_append_new(rr, json_real(r[i]));
        json_array_append_new(rm, json_real(r[i] * in->rotor.r.radius_m));
    }
    for (int j = 0; j < nazi; j++) {
        json_array_append_new(az, json_real(360.0 * j / nazi));
        json_array_append_new(rows, array_json(cn + (size_t)j * nsec, nsec));
    }
    return json_pack("{s:o,s:o,s:o,s:o}", "r_m", rm, "r_over_R", rr, "azimuth_deg", az, "cn_m2", rows);
}

static json_t *tip_vortex_json(engine_workspace *ws, const compute_inputs *in)
{
    json_t *trails = json_array();
    char err[256];
    for (int b = 0; b < in->rotor.r.blades; b++) {
        int n = 0;
        if (engine_tip_vortex(ws, &in->cond, in->params, in->effects, b, 0, NULL, NULL, NULL, NULL, NULL, &n, err,
                              sizeof err) ||
            n <= 0)
            return json_pack("{s:s}", "error", err);
        double *buf = malloc(sizeof(double) * 5 * (size_t)n);
        if (!buf) {
            json_decref(trails);
            return NULL;
        }
        double *x = buf, *y = x + n, *z = y + n, *c = z + n, *age = c + n;
        int got = 0;
        if (!engine_tip_vortex(ws, &in->cond, in->params, in->effects, b, n, x, y, z, c, age, &got, err, sizeof err)) {
            if (got > n) got = n;
            json_array_append_new(trails,
                                  json_pack("{s:i,s:o,s:o,s:o,s:o,s:o}", "blade", b + 1, "wake_age_deg",
                                            array_json(age, got), "x_m", array_json(x, got), "y_m", array_json(y, got),
                                            "z_m", array_json(z, got), "core_m", array_json(c, got)));
        }
        free(buf);
    }
    return json_pack("{s:o}", "trails", trails);
}

int compute_inputs_parse(api_ctx *ctx, const json_t *body, compute_inputs *in, api_invalid *e)
{
    if (compute_inputs_init(in, e)) return e->status;
    if (json_object_get(body, "flight"))
        return api_invalid_set(
            e, API_P_VALIDATION, "flight",
            "a dimensional flight is turned into a condition by POST /predict; give a condition here");
    if (api_condition_parse_v(json_object_get(body, "condition"), "condition", &in->cond, e)) return e->status;
    if (json_object_get(body, "model_id")) {
        json_t *mid = json_object_get(body, "model_id");
        if (json_object_get(body, "rotor"))
            return api_invalid_set(e, API_P_VALIDATION, "rotor", "give either model_id or rotor, not both");
        if (!json_is_integer(mid) || json_integer_value(mid) <= 0)
            return api_invalid_set(e, API_P_VALIDATION, "model_id", "model_id must be a positive integer");
        if (compute_inputs_model(ctx, json_integer_value(mid), in, e) || nearest_point(ctx, body, in, e))
            return e->status;
    } else if (api_rotor_parse_v(json_object_get(body, "rotor"), "rotor", &in->rotor, e)) {
        return e->status;
    }
    return compute_inputs_overrides(body, in, e); /* explicit params/effects override the model's */
}

json_t *compute_metrics_json(const engine_metrics *m) { return api_metrics_json(m); }

static json_t *array_json(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

json_t *compute_condition_json(const engine_condition *c) { return api_condition_json(c); }

static void add_source(json_t *out, const compute_inputs *in)
{
    json_object_set_new(out, "condition", compute_condition_json(&in->cond));
    json_object_set_new(out, "params", api_params_json(in->params));
    json_object_set_new(out, "effects", api_effects_json(in->effects));
    if (in->model_id) json_object_set_new(out, "model_id", json_integer(in->model_id));
    if (in->source) json_object_update(out, in->source);
}

int compute_observers_respond(const compute_inputs *in, const api_observers *obs, api_response *res)
{
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&in->rotor.r, obs->xyz, obs->n, &in->opt, err, sizeof err);
    engine_result r;
    int rc =
        ws ? engine_evaluate(ws, &in->cond, in->params, in->effects, &r, err, sizeof err) : engine_null_status(err);
    if (rc) {
        api_engine_problem(res, rc, NULL, err);
        engine_workspace_free(ws);
        return res->status;
    }
    api_metrics_evaluations(1);
    json_t *list = json_array();
    json_t *time = json_array();
    for (int k = 0; k < r.samples; k++) json_array_append_new(time, json_real(k * r.period_s / r.samples));
    for (int i = 0; i < obs->n; i++) {
        json_t *o = json_pack("{s:f,s:f,s:f}", "azimuth_deg", obs->azimuth_deg[i], "elevation_deg",
                              obs->elevation_deg[i], "radius_m", obs->radius_m[i]);
        if (obs->label[i][0]) json_object_set_new(o, "label", json_string(obs->label[i]));
        json_object_set(o, "time_s", time);
        json_object_set_new(o, "pressure_pa", array_json(r.pressure_pa + (size_t)i * r.samples, r.samples));
        json_t *comps = json_object();
        for (int c = 0; c < ENGINE_NCOMP; c++)
            if (r.component_pa[c])
                json_object_set_new(comps, engine_component_name(c),
                                    array_json(r.component_pa[c] + (size_t)i * r.samples, r.samples));
        json_object_set_new(o, "components", comps);
        json_object_set_new(o, "metrics", compute_metrics_json(&r.metrics[i]));
        if (in->include & COMPUTE_INCLUDE_HARMONICS) {
            json_t *h = harmonics_json(r.pressure_pa + (size_t)i * r.samples, r.samples, r.period_s);
            if (!h) {
                json_decref(o), json_decref(list), json_decref(time);
                engine_workspace_free(ws);
                return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory for the harmonics");
            }
            json_object_set_new(o, "harmonics", h);
        }
        json_array_append_new(list, o);
    }
    json_decref(time);
    res->status = 200;
    res->json = json_pack("{s:f,s:f,s:i,s:f,s:o}", "sample_rate_hz", r.sample_rate_hz, "period_s", r.period_s,
                          "samples", r.samples, "alpha_tpp_deg", r.alpha_tpp_deg, "observers", list);
    if (!res->json) {
        engine_workspace_free(ws);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    add_source(res->json, in);
    json_t *sl = in->include & COMPUTE_INCLUDE_SECTION_LOADS ? section_loads_json(ws, in) : NULL;
    json_t *tv = in->include & COMPUTE_INCLUDE_TIP_VORTEX ? tip_vortex_json(ws, in) : NULL;
    engine_workspace_free(ws);
    if (((in->include & COMPUTE_INCLUDE_SECTION_LOADS) && !sl) || ((in->include & COMPUTE_INCLUDE_TIP_VORTEX) && !tv)) {
        json_decref(sl), json_decref(tv);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    if (sl) json_object_set_new(res->json, "section_loads", sl);
    if (tv) json_object_set_new(res->json, "tip_vortex", tv);
    return res->status;
}

/* ---- hemisphere grids ---- */

enum { HEMI_CHUNK = 64 }; /* directions per workspace */

typedef struct {
    const compute_inputs *in;
    const engine_observer *obs;
    compute_grid *g;
    int n;                 /* directions */
    double *amp;           /* [nslots][samples / 2 + 1] harmonic scratch, or NULL */
    engine_workspace **ws; /* [nslots] one workspace per participant, reused over its chunks (NULL until its first) */
    atomic_int failed;     /* the first failing chunk + 1, or 0 */
    char err[256];         /* its message */
    engine_status status;  /* and its engine status */
} hemi_task;

/* Evaluates chunk k of the directions on its participant's workspace (a
 * task of the compute pool): allocated at the slot's first chunk, its
 * observers swapped in for the next (engine_workspace_observers), so the
 * condition's trim, wake and wake-induced loads are computed once per
 * participant and no chunk pays a fresh workspace's allocation. */
static void hemi_chunk(void *arg, int k, int slot)
{
    hemi_task *t = arg;
    compute_grid *g = t->g;
    if (atomic_load(&t->failed)) return;
    int first = k * HEMI_CHUNK, n = t->n - first < HEMI_CHUNK ? t->n - first : HEMI_CHUNK;
    int samples = t->in->opt.samples;
    double *amp = t->amp ? t->amp + (size_t)slot * (size_t)(samples / 2 + 1) : NULL;
    char err[256] = "";
    engine_workspace *ws = t->ws[slot];
    if (!ws) /* room for a full chunk whatever this one's size */
        ws = t->ws[slot] = engine_workspace_alloc(&t->in->rotor.r, t->obs, t->n < HEMI_CHUNK ? t->n : HEMI_CHUNK,
                                                  &t->in->opt, err, sizeof err);
    engine_result r;
    int rc = ws ? engine_workspace_observers(ws, t->obs + first, n, err, sizeof err) : engine_null_status(err);
    if (!rc) rc = engine_evaluate(ws, &t->in->cond, t->in->params, t->in->effects, &r, err, sizeof err);
    if (!ws && !err[0]) snprintf(err, sizeof err, "out of memory");
    engine_status status = (engine_status)rc;
    for (int i = 0; !rc && i < n; i++) {
        size_t d = (size_t)(first + i);
        g->metrics[d] = r.metrics[i];
        if (!amp) continue;
        /* on the workspace's own transform: allocation-free; a direction without harmonics is no answer */
        int hs = engine_workspace_harmonics(ws, r.pressure_pa + (size_t)i * (size_t)samples, amp, NULL);
        if (hs) {
            rc = hs, status = (engine_status)hs;
            snprintf(err, sizeof err, "the harmonics of direction %zu: %s", d, engine_status_text(hs));
            break;
        }
        memcpy(g->amp_pa + d * (size_t)g->nharm, amp, sizeof(double) * (size_t)g->nharm);
    }
    if (rc) {
        int none = 0;
        if (atomic_compare_exchange_strong(&t->failed, &none, k + 1)) {
            snprintf(t->err, sizeof t->err, "%s", err);
            t->status = status;
        }
    } else {
        g->period_s = r.period_s;
        api_metrics_evaluations(1);
    }
}

/* ---- the budget of one request ---- */

void compute_grid_size(const compute_grid_spec *sp, int *naz, int *nel)
{
    *naz = (int)floor(360.0 / sp->az_step_deg + 1e-9);
    *nel = (int)floor((sp->el_max_deg - sp->el_min_deg) / sp->el_step_deg + 1e-9) + 1;
}

static _Atomic long work_budget = COMPUTE_WORK_BUDGET, memory_budget = COMPUTE_MEMORY_BUDGET;

void compute_budget_set(long work, long bytes)
{
    if (work > 0) atomic_store(&work_budget, work);
    if (bytes > 0) atomic_store(&memory_budget, bytes);
}

long compute_work_budget(void) { return atomic_load(&work_budget); }

static double mib(double bytes) { return bytes / (1024.0 * 1024.0); }

int compute_budget_observers(const compute_inputs *in, long nobs, const char *field, api_invalid *e)
{
    long wb = atomic_load(&work_budget), mb = atomic_load(&memory_budget);
    double samples = in->opt.samples;
    double work = (double)nobs * samples;
    /* per observer: the total and every component, in the engine and in the answer; the harmonics' five arrays */
    double numbers = (double)nobs * samples * (1 + ENGINE_NCOMP) +
                     (in->include & COMPUTE_INCLUDE_HARMONICS ? (double)nobs * (samples / 2) * 5 : 0);
    double bytes = numbers * (COMPUTE_JSON_NUMBER_BYTES + 8.0);
    if (work > (double)wb)
        return api_invalid_set(e, API_P_VALIDATION, field,
                               "%ld %s x %d samples = %.0f observer-samples of work; a request may ask at most %ld "
                               "(fewer observers or samples)",
                               nobs, field, in->opt.samples, work, wb);
    if (bytes > (double)mb)
        return api_invalid_set(e, API_P_VALIDATION, field,
                               "%ld %s x %d samples need about %.0f MiB for the time histories; a request may hold at "
                               "most %.0f MiB (fewer observers or samples)",
                               nobs, field, in->opt.samples, mib(bytes), mib((double)mb));
    return 0;
}

int compute_budget_grid(const compute_inputs *in, const compute_grid_spec *g, int file, api_invalid *e)
{
    long wb = atomic_load(&work_budget), mb = atomic_load(&memory_budget);
    int naz, nel;
    compute_grid_size(g, &naz, &nel);
    double n = (double)naz * nel, samples = in->opt.samples;
    double work = n * samples;
    /* metrics, direction and level of each direction; a file keeps every harmonic of every direction */
    double bytes = n * (sizeof(engine_metrics) + sizeof(engine_observer) + COMPUTE_JSON_NUMBER_BYTES) +
                   (file ? n * (samples / 2 + 1) * sizeof(double) : 0);
    if (work <= (double)wb && bytes <= (double)mb) return 0;
    /* the field to change: samples when 512 (the grid default) would do, else the finer step */
    int at512 = n * 512 <= (double)wb;
    const char *field = samples > 512 && at512             ? "samples"
                        : g->az_step_deg <= g->el_step_deg ? "azimuth_step_deg"
                                                           : "elevation_step_deg";
    if (work > (double)wb)
        return api_invalid_set(e, API_P_VALIDATION, field,
                               "%d azimuths x %d elevations = %.0f directions x %d samples = %.0f observer-samples of "
                               "work; a request may ask at most %ld (a coarser grid, a smaller elevation range or "
                               "fewer samples)",
                               naz, nel, n, in->opt.samples, work, wb);
    return api_invalid_set(e, API_P_VALIDATION, field,
                           "%.0f directions x %d samples need about %.0f MiB; a request may hold at most %.0f MiB "
                           "(a coarser grid or fewer samples)",
                           n, in->opt.samples, mib(bytes), mib((double)mb));
}

int compute_grid_parse_v(const json_t *b, double default_radius_m, compute_grid_spec *g, api_invalid *e)
{
    memset(g, 0, sizeof *g);
    if (api_number_v(b, "radius_m", "", 0, default_radius_m, 1e-3, 1e5, &g->radius_m, e) ||
        api_number_v(b, "azimuth_step_deg", "", 0, 5, 0.5, 90, &g->az_step_deg, e) ||
        api_number_v(b, "elevation_step_deg", "", 0, 5, 0.5, 90, &g->el_step_deg, e) ||
        api_number_v(b, "elevation_min_deg", "", 0, 0, -90, 90, &g->el_min_deg, e) ||
        api_number_v(b, "elevation_max_deg", "", 0, 90, -90, 90, &g->el_max_deg, e))
        return e->status;
    if (g->el_max_deg < g->el_min_deg)
        return api_invalid_set(e, API_P_VALIDATION, "elevation_max_deg",
                               "elevation_max_deg must not be below elevation_min_deg");
    return 0;
}

int compute_grid_parse(const json_t *b, double default_radius_m, compute_grid_spec *g, api_response *res)
{
    api_invalid e;
    return compute_grid_parse_v(b, default_radius_m, g, &e) ? api_invalid_problem(res, &e) : 0;
}

void compute_grid_free(compute_grid *g)
{
    free(g->az);
    free(g->metrics);
    free(g->amp_pa);
    memset(g, 0, sizeof *g);
}

int compute_grid_eval(api_ctx *ctx, const compute_inputs *in, const compute_grid_spec *sp, compute_grid *g,
                      api_response *res)
{
    memset(g, 0, sizeof *g);
    api_invalid e;
    /* every caller checked the budget when parsing; this guards the allocations below all the same */
    if (compute_budget_grid(in, sp, sp->want_harmonics, &e)) return api_invalid_problem(res, &e);
    compute_grid_size(sp, &g->naz, &g->nel);
    g->radius_m = sp->radius_m;
    g->blades = in->rotor.r.blades;
    int n = g->naz * g->nel;
    g->nharm = sp->want_harmonics ? in->opt.samples / 2 + 1 : 0;
    g->az = malloc(sizeof(double) * (size_t)(g->naz + g->nel));
    g->metrics = calloc((size_t)n, sizeof *g->metrics);
    g->amp_pa = g->nharm ? calloc((size_t)n * (size_t)g->nharm, sizeof(double)) : NULL;
    engine_observer *obs = malloc(sizeof *obs * (size_t)n);
    if (!g->az || !g->metrics || !obs || (g->nharm && !g->amp_pa)) {
        free(obs);
        compute_grid_free(g);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    g->el = g->az + g->naz;
    const double d2r = M_PI / 180;
    for (int j = 0; j < g->naz; j++) g->az[j] = j * sp->az_step_deg;
    for (int i = 0; i < g->nel; i++) g->el[i] = sp->el_min_deg + i * sp->el_step_deg;
    const double cb = cos(sp->bank_rad), sb = sin(sp->bank_rad);
    for (int i = 0; i < g->nel; i++)
        for (int j = 0; j < g->naz; j++) {
            double x = sp->radius_m * cos(g->el[i] * d2r) * cos(g->az[j] * d2r),
                   y = sp->radius_m * cos(g->el[i] * d2r) * sin(g->az[j] * d2r),
                   z = -sp->radius_m * sin(g->el[i] * d2r);
            /* a level-frame direction seen from the banked hub frame */
            obs[i * g->naz + j] = (engine_observer){x, y * cb - z * sb, y * sb + z * cb};
        }
    int nchunks = (n + HEMI_CHUNK - 1) / HEMI_CHUNK;
    int nslots = api_parallel_slots(ctx, nchunks);
    hemi_task t = {.in = in, .obs = obs, .g = g, .n = n};
    atomic_init(&t.failed, 0);
    if (g->amp_pa && !(t.amp = malloc(sizeof(double) * (size_t)(in->opt.samples / 2 + 1) * (size_t)nslots))) {
        free(obs);
        compute_grid_free(g);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory for the hemisphere");
    }
    if (!(t.ws = calloc((size_t)nslots, sizeof *t.ws))) {
        free(t.amp);
        free(obs);
        compute_grid_free(g);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory for the hemisphere");
    }
    api_parallel(ctx, nchunks, nslots, hemi_chunk, &t);
    for (int k = 0; k < nslots; k++) engine_workspace_free(t.ws[k]);
    free(t.ws);
    free(t.amp);
    free(obs);
    if (atomic_load(&t.failed)) {
        api_engine_problem(res, t.status, NULL, t.err);
        compute_grid_free(g);
        return res->status;
    }
    return 0;
}

/* The grid of metric mk as CSV: a comment block saying what the numbers are
 * (metric, unit, radius and why, condition), a header row of azimuths, a
 * row per elevation. */
static int hemi_csv(const compute_inputs *in, const compute_grid *g, const compute_grid_output *o, api_response *res)
{
    int mk = o->metric;
    char *buf = NULL, *cond = NULL;
    size_t len = 0;
    json_t *cj = compute_condition_json(&in->cond);
    cond = cj ? json_dumps(cj, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    json_decref(cj);
    FILE *m = cond ? open_memstream(&buf, &len) : NULL;
    if (!m) {
        free(cond);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    const char *unit = mk == API_METRIC_PEAK_TO_PEAK ? "Pa"
                       : mk == API_METRIC_DBA        ? "dB(A) re 20 \xc2\xb5Pa"
                                                     : "dB re 20 \xc2\xb5Pa";
    fprintf(m, "# FRAME %s hemisphere: metric %s in %s\n", FRAME_VERSION, api_metric_table[mk].name, unit);
    fprintf(m, "# radius_m: %g (%s)\n", g->radius_m, o->radius_source ? o->radius_source : "radius_m");
    fprintf(m, "# condition: %s\n", cond);
    fprintf(m, "# samples: %d per revolution; rows: elevation_deg (positive below the rotor), columns: azimuth_deg\n",
            in->opt.samples);
    free(cond);
    fputs("elevation_deg", m);
    for (int j = 0; j < g->naz; j++) fprintf(m, ",%g", g->az[j]);
    fputc('\n', m);
    for (int i = 0; i < g->nel; i++) {
        fprintf(m, "%g", g->el[i]);
        for (int j = 0; j < g->naz; j++) fprintf(m, ",%.3f", api_metric_value(&g->metrics[(size_t)i * g->naz + j], mk));
        fputc('\n', m);
    }
    return api_text_finish(m, &buf, &len, "text/csv; charset=utf-8", res);
}

/* The grid in an interchange file (api/formats). */
static int grid_file(const compute_inputs *in, const compute_grid *g, const fmt_options *o, api_response *res)
{
    int gr = effects_find("ground_reflection");
    fmt_source src = {.cond = in->cond,
                      .condition = api_condition_json(&in->cond),
                      .rotor_name = in->rotor.name,
                      .blades = in->rotor.r.blades,
                      .rotor_radius_m = in->rotor.r.radius_m,
                      .samples = in->opt.samples,
                      .ground_reflection = gr >= 0 && in->effects[gr],
                      .model_id = in->model_id,
                      .version = FRAME_VERSION};
    if (!src.condition) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    fmt_output out;
    char err[512] = "";
    int rc = fmt_write(o, &src, g, &out, err, sizeof err);
    json_decref((json_t *)src.condition);
    if (rc == ENGINE_ENOMEM) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (rc) return api_problem(res, API_P_INTERNAL, NULL, "%s", err);
    res->text = out.buf;
    res->text_len = out.len;
    res->content_type = out.content_type;
    return res->status = 200;
}

int compute_grid_respond(const compute_inputs *in, const compute_grid *g, const compute_grid_output *o,
                         api_response *res)
{
    if (o->format == COMPUTE_FORMAT_FILE) return grid_file(in, g, &o->file, res);
    if (o->format == COMPUTE_FORMAT_CSV) return hemi_csv(in, g, o, res);
    json_t *rows = json_array();
    for (int i = 0; rows && i < g->nel; i++) {
        json_t *row = json_array();
        for (int j = 0; j < g->naz; j++)
            json_array_append_new(row, json_real(api_metric_value(&g->metrics[(size_t)i * g->naz + j], o->metric)));
        json_array_append_new(rows, row);
    }
    res->json = json_pack("{s:o,s:o,s:o,s:s,s:f,s:i}", "azimuth_deg", array_json(g->az, g->naz), "elevation_deg",
                          array_json(g->el, g->nel), "levels_db", rows, "metric", api_metric_table[o->metric].name,
                          "radius_m", g->radius_m, "samples", in->opt.samples);
    if (!res->json) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (o->radius_source) json_object_set_new(res->json, "radius_source", json_string(o->radius_source));
    add_source(res->json, in);
    return res->status = 200;
}
