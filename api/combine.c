/* combine.c — POST /models/combine: a combined wind-tunnel and flight-test
 * model (seed §5.3.1). The dependent parameters of a base model (e.g. the
 * OLS wind-tunnel model, which covers many conditions) are carried to a
 * target model's rotor (e.g. the full-scale Bell 206B3, measured at a few)
 * with bias factors on chosen parameters: for each parameter p, the factor
 * f_p minimises sum_k (f_p b_p(g_k) - t_p(g_k))^2 over the target's
 * identified points g_k, with b_p(g_k) the base model's estimate there
 * (engine/estimate: nearest, linear or rbf over the base's points), i.e.
 *   f_p = sum_k b_p t_p / sum_k b_p^2.
 * The combined model is a new model version: the base's points with the
 * factors applied, the target's rotor, parent = the base; its report lists
 * the factors, their residuals and the target it was tuned to. */
#include "api/handlers.h"
#include "api/points.h"
#include "api/validate.h"
#include "engine/effects.h"
#include "engine/engine.h"
#include "engine/estim/estimate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int load_points(db_conn *c, long long model, api_point_set *s, const char *field, api_response *res)
{
    db_model_row m = {0};
    if (db_model_get(c, model, &m) != DB_OK) return api_problem(res, API_P_NOT_FOUND, field, "no model %lld", model);
    db_model_clear(&m);
    if (api_point_set_load(c, model, s))
        return api_problem(res, API_P_INTERNAL, field, "the points of model %lld could not be read", model);
    if (s->n == 0) return api_problem(res, API_P_VALIDATION, field, "model %lld has no identified points", model);
    return 0;
}

int api_models_combine(api_ctx *ctx, const api_request *req, api_response *res)
{
    static const char *const known[] = {"base_model_id", "target_model_id", "params", "estimator", "name", NULL};
    const json_t *b = req->body;
    if (api_only_keys(b, "", known, res)) return res->status;
    long base, target;
    if (api_integer(b, "base_model_id", "", 1, 0, 1, 1L << 62, &base, res) ||
        api_integer(b, "target_model_id", "", 1, 0, 1, 1L << 62, &target, res))
        return res->status;
    json_t *pl = json_object_get(b, "params");
    if (!json_is_array(pl) || json_array_size(pl) == 0 || json_array_size(pl) > 64)
        return api_problem(res, API_P_VALIDATION, "params",
                           "params must name 1..64 dependent parameters to bias (e.g. [\"r0\", \"D\"])");
    int idx[64], np = (int)json_array_size(pl);
    for (int k = 0; k < np; k++) {
        char f[32];
        snprintf(f, sizeof f, "params[%d]", k);
        const char *name = json_string_value(json_array_get(pl, (size_t)k));
        idx[k] = name ? effects_param_index(name) : -1;
        if (idx[k] < 0) return api_problem(res, API_P_VALIDATION, f, "%s is not a parameter (see GET /effects)", f);
    }
    const char *est = json_string_value(json_object_get(b, "estimator"));
    int method = est ? estimate_method_find(est) : ESTIMATE_NEAREST;
    if (method < 0 || method == ESTIMATE_NEURAL)
        return api_problem(res, API_P_VALIDATION, "estimator", "estimator must be nearest, linear or rbf");
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    api_point_set B = {0}, T = {0};
    int rc = load_points(c, base, &B, "base_model_id", res) || load_points(c, target, &T, "target_model_id", res);
    estimate_model *em = NULL;
    char err[256] = "";
    if (!rc) {
        /* normalise each governing parameter's scale: the estimator does; nearest uses raw distances */
        /* the base's known inputs that vary are features too (api_point_set, issue 15) */
        em = B.dim <= ESTIMATE_MAX_DIM
                 ? estimate_fit((estimate_method)method, B.xf, B.y, B.n, B.dim, B.np, NULL, err, sizeof err)
                 : NULL;
        if (!em && B.dim > ESTIMATE_MAX_DIM)
            snprintf(err, sizeof err, "its points vary in %d known inputs (at most %d)", B.nvary, ESTIMATE_MAX_DIM - 4);
        if (!em && engine_error_is_enomem(err))
            rc = api_engine_problem(res, ENGINE_ENOMEM, "estimator", err);
        else if (!em)
            rc = api_problem(res, API_P_VALIDATION, "estimator", "cannot fit the base model's points: %s", err);
    }
    json_t *factors = json_object(), *fits = json_array();
    double *bt = calloc((size_t)np * 2, sizeof(double)), *bb = NULL, *be = NULL;
    if (!rc && (!bt || !factors || !fits)) rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (!rc) bb = bt + np; /* after the check: no arithmetic on a NULL pointer */
    if (!rc) be = malloc(sizeof(double) * (size_t)B.np * (size_t)T.n);
    if (!rc && !be) rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    int extrapolated_any = 0;
    for (int k = 0; !rc && k < T.n; k++) {
        int ex = 0;
        engine_condition tc = {0}; /* the target's point: governing parameters and known inputs */
        tc.mu = T.x[4 * k], tc.mach_hover = T.x[4 * k + 1], tc.ct = T.x[4 * k + 2], tc.lambda = T.x[4 * k + 3];
        memcpy(tc.inputs, T.in[k], sizeof tc.inputs);
        memcpy(tc.input_given, T.given[k], sizeof tc.input_given);
        double g[ESTIMATE_MAX_DIM];
        api_point_features(&tc, B.vary, B.nvary, g);
        if (estimate_eval(em, g, be + (size_t)B.np * (size_t)k, &ex, err, sizeof err))
            rc =
                api_problem(res, API_P_VALIDATION, "estimator", "cannot estimate at the target's point %d: %s", k, err);
        extrapolated_any |= ex;
        for (int j = 0; !rc && j < np; j++) {
            double bv = be[(size_t)B.np * (size_t)k + (size_t)idx[j]],
                   tv = T.y[(size_t)T.np * (size_t)k + (size_t)idx[j]];
            bt[j] += bv * tv;
            bb[j] += bv * bv;
        }
    }
    double f[64];
    for (int j = 0; !rc && j < np; j++) {
        const char *name = effects_param_get(idx[j])->name;
        if (!(bb[j] > 0)) {
            rc = api_problem(res, API_P_VALIDATION, "params",
                             "the base model's %s is zero at the target's conditions: no factor", name);
            break;
        }
        f[j] = bt[j] / bb[j];
        double ss = 0, st = 0;
        for (int k = 0; k < T.n; k++) {
            double bv = be[(size_t)B.np * (size_t)k + (size_t)idx[j]],
                   tv = T.y[(size_t)T.np * (size_t)k + (size_t)idx[j]];
            ss += (f[j] * bv - tv) * (f[j] * bv - tv);
            st += tv * tv;
        }
        if (json_object_set_new(factors, name, json_real(f[j])) ||
            json_array_append_new(fits, json_pack("{s:s,s:f,s:f,s:f}", "param", name, "factor", f[j], "inverse",
                                                  1 / f[j], "relative_rms_residual", st > 0 ? sqrt(ss / st) : 0.0)))
            rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    int64_t mid = 0;
    if (!rc) {
        /* the combined model: the base's points, biased; the target's rotor; lineage from the base */
        db_model_row mb = {0}, mt = {0};
        db_model_get(c, base, &mb);
        db_model_get(c, target, &mt);
        db_point_row *pts = calloc((size_t)B.n, sizeof *pts);
        int oom = !pts;
        for (int k = 0; pts && k < B.n; k++) {
            double *p = B.y + (size_t)B.np * (size_t)k;
            for (int j = 0; j < np; j++) p[idx[j]] *= f[j];
            json_t *pj = api_params_json(p);
            json_t *fit = json_pack("{s:s,s:I,s:I}", "source", "combined", "base_model_id", (json_int_t)base,
                                    "target_model_id", (json_int_t)target);
            pts[k] = (db_point_row){0,
                                    0,
                                    B.x[4 * k],
                                    B.x[4 * k + 1],
                                    B.x[4 * k + 2],
                                    B.x[4 * k + 3],
                                    B.label[k],
                                    json_dumps(pj, JSON_COMPACT | JSON_REAL_PRECISION(12)),
                                    json_dumps(fit, JSON_COMPACT),
                                    0};
            oom |= !pts[k].params_json || !pts[k].fit_json;
            engine_condition bc = {0}; /* the base point's known inputs stay with it */
            memcpy(bc.inputs, B.in[k], sizeof bc.inputs);
            memcpy(bc.input_given, B.given[k], sizeof bc.input_given);
            if (api_inputs_given(&bc)) {
                json_t *ij = api_inputs_json(&bc);
                pts[k].inputs_json = ij ? json_dumps(ij, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
                oom |= !pts[k].inputs_json;
                json_decref(ij);
            }
            json_decref(pj);
            json_decref(fit);
        }
        json_t *report = json_pack("{s:s,s:I,s:I,s:O,s:O,s:s,s:b,s:i}", "kind", "combined (seed 5.3.1)",
                                   "base_model_id", (json_int_t)base, "target_model_id", (json_int_t)target, "factors",
                                   factors, "fits", fits, "estimator", estimate_method_name((estimate_method)method),
                                   "target_extrapolated", extrapolated_any, "target_points", T.n);
        char *rep = json_dumps(report, JSON_COMPACT | JSON_REAL_PRECISION(12));
        json_decref(report);
        oom |= !rep;
        const char *nm = json_string_value(json_object_get(b, "name"));
        char name[256];
        snprintf(name, sizeof name, "%s", nm ? nm : "combined model");
        db_model_row m = {0};
        m.name = name;
        m.mode = mb.mode ? mb.mode : (char *)"per_condition";
        m.rotor_id = mt.rotor_id;
        m.parent_id = base;
        m.dataset_id = mt.dataset_id;
        m.effects_json = mb.effects_json;
        m.report_json = rep;
        mid = oom ? -1 : db_model_put_points(c, &m, pts, (size_t)B.n, err, sizeof err);
        for (int k = 0; pts && k < B.n; k++) {
            free(pts[k].params_json);
            free(pts[k].fit_json);
            free(pts[k].inputs_json);
        }
        free(pts);
        free(rep);
        db_model_clear(&mb);
        db_model_clear(&mt);
        if (oom)
            rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        else if (mid <= 0)
            rc = api_problem(res, API_P_INTERNAL, NULL, "cannot store the combined model: %s", err);
    }
    if (!rc) {
        res->status = 201;
        snprintf(res->location, sizeof res->location, "/models/%lld", (long long)mid);
        res->json = json_pack("{s:I,s:O,s:O,s:b}", "model_id", (json_int_t)mid, "factors", factors, "fits", fits,
                              "target_extrapolated", extrapolated_any);
        /* the model is stored; only its answer could not be built */
        if (!res->json) {
            res->location[0] = '\0';
            api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory (model %lld was stored)", (long long)mid);
        }
    }
    json_decref(factors);
    json_decref(fits);
    free(bt);
    free(be);
    estimate_free(em);
    api_point_set_free(&B);
    api_point_set_free(&T);
    return res->status;
}
