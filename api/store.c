/* store.c — handlers over the stored objects: datasets, models, jobs, and
 * the endpoints whose issues have not landed yet (501). */
#include "api/datasets.h"
#include "api/handlers.h"
#include "api/process.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *parse_text(const char *s)
{
    if (!s) return json_null();
    json_t *j = json_loads(s, 0, NULL);
    return j ? j : json_string(s);
}

static long long need_id(const api_request *req, api_response *res, const char *what)
{
    long long id = api_parse_id(req->id);
    if (!id) api_problem(res, API_P_NOT_FOUND, "id", "%s id must be a positive integer", what);
    return id;
}

/* The {id} of the path and the store, or NULL with the problem in res. */
static db_conn *id_and_conn(api_ctx *ctx, const api_request *req, api_response *res, const char *what, long long *id)
{
    *id = need_id(req, res, what);
    return *id ? api_conn(ctx, res) : NULL;
}

/* A page of a list: {key: list, limit, offset}. */
static int list_response(api_response *res, const char *key, json_t *list, int limit, int offset)
{
    res->status = 200;
    res->json = json_pack("{s:o,s:i,s:i}", key, list, "limit", limit, "offset", offset);
    return 200;
}

/* ---- datasets ---- */

static int dataset_row_cb(const db_dataset_row *r, void *ud)
{
    json_array_append_new(ud, json_pack("{s:I,s:s,s:s?,s:I,s:i,s:i,s:s?}", "id", (json_int_t)r->id, "name",
                                        r->name ? r->name : "", "source", r->source, "rotor_id",
                                        (json_int_t)r->rotor_id, "conditions", r->nconditions, "observers",
                                        r->nobservers, "created_at", r->created_at));
    return 0;
}

int api_datasets_list(api_ctx *ctx, const api_request *req, api_response *res)
{
    int limit, offset;
    if (api_paging(req, res, &limit, &offset)) return res->status;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    json_t *list = json_array();
    db_dataset_list(c, limit, offset, dataset_row_cb, list);
    /* what each holds beyond the row's counts, from its document (read after the listing statement) */
    size_t i;
    json_t *row;
    json_array_foreach(list, i, row)
    {
        char *doc = NULL;
        if (db_dataset_get(c, json_integer_value(json_object_get(row, "id")), &doc) != DB_OK) continue;
        json_t *d = json_loads(doc, 0, NULL);
        free(doc);
        dataset_summary sum;
        api_dataset_count(d, &sum);
        json_decref(d);
        json_object_set_new(row, "samples", json_integer((json_int_t)sum.samples));
        api_dataset_summary_set(row, &sum);
    }
    return list_response(res, "datasets", list, limit, offset);
}

int api_datasets_get(api_ctx *ctx, const api_request *req, api_response *res)
{
    long long id;
    db_conn *c = id_and_conn(ctx, req, res, "dataset", &id);
    if (!c) return res->status;
    char *doc = NULL;
    if (db_dataset_get(c, id, &doc) != DB_OK) return api_problem(res, API_P_NOT_FOUND, "id", "no dataset %lld", id);
    json_t *j = parse_text(doc);
    free(doc);
    if (json_is_object(j)) json_object_set_new(j, "id", json_integer(id));
    res->status = 200;
    res->json = j;
    return 200;
}

/* ---- models ---- */

static json_t *point_json(const db_point_row *p)
{
    json_t *cond =
        json_pack("{s:f,s:f,s:f,s:f}", "mu", p->mu, "mach_hover", p->mach_hover, "ct", p->ct, "lambda", p->lambda);
    if (cond && p->inputs_json) json_object_set_new(cond, "inputs", parse_text(p->inputs_json)); /* issue 15 */
    json_t *j = json_pack("{s:I,s:s?,s:o,s:o}", "id", (json_int_t)p->id, "label", p->label, "condition", cond, "params",
                          parse_text(p->params_json));
    if (p->fit_json) json_object_set_new(j, "fit", parse_text(p->fit_json));
    return j;
}

static int point_cb(const db_point_row *p, void *ud)
{
    json_array_append_new(ud, point_json(p));
    return 0;
}

static json_t *model_json(db_conn *c, const db_model_row *m, int with_points)
{
    json_t *j = json_pack("{s:I,s:s?,s:s?,s:o,s:s?}", "id", (json_int_t)m->id, "name", m->name, "mode", m->mode,
                          "effects", parse_text(m->effects_json), "created_at", m->created_at);
    json_object_set_new(j, "rotor_id", json_integer(m->rotor_id));
    json_object_set_new(j, "parent_model_id", m->parent_id ? json_integer(m->parent_id) : json_null());
    json_object_set_new(j, "dataset_id", m->dataset_id ? json_integer(m->dataset_id) : json_null());
    if (m->report_json) json_object_set_new(j, "report", parse_text(m->report_json));
    if (with_points) {
        char *name = NULL, *rotor = NULL;
        if (db_rotor_get(c, m->rotor_id, &name, &rotor) == DB_OK) json_object_set_new(j, "rotor", parse_text(rotor));
        free(name);
        free(rotor);
        json_t *pts = json_array();
        db_point_list(c, m->id, point_cb, pts);
        json_object_set_new(j, "points", pts);
    }
    return j;
}

typedef struct {
    db_conn *c;
    json_t *list;
    int with_points;
} model_list_ud;

static int model_cb(const db_model_row *m, void *ud)
{
    model_list_ud *u = ud;
    json_array_append_new(u->list, model_json(u->c, m, u->with_points));
    return 0;
}

int api_models_list(api_ctx *ctx, const api_request *req, api_response *res)
{
    int limit, offset;
    if (api_paging(req, res, &limit, &offset)) return res->status;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    model_list_ud u = {c, json_array(), 0};
    db_model_list(c, limit, offset, model_cb, &u);
    return list_response(res, "models", u.list, limit, offset);
}

int api_models_get(api_ctx *ctx, const api_request *req, api_response *res)
{
    long long id;
    db_conn *c = id_and_conn(ctx, req, res, "model", &id);
    if (!c) return res->status;
    db_model_row m = {0};
    if (db_model_get(c, id, &m) != DB_OK) return api_problem(res, API_P_NOT_FOUND, "id", "no model %lld", id);
    res->json = model_json(c, &m, 1);
    db_model_clear(&m);
    res->status = 200;
    return 200;
}

/* One version of a lineage: its effects, overall error and per-observer
 * errors of each identified point, so the fall of the error is visible. */
static int history_cb(const db_model_row *m, void *ud)
{
    model_list_ud *u = ud;
    json_t *v = model_json(u->c, m, 0);
    json_t *rep = json_object_get(v, "report");
    json_t *err = json_object_get(rep, "error");
    json_object_set_new(v, "error", err ? json_incref(err) : json_null());
    json_t *pts = json_array();
    db_point_list(u->c, m->id, point_cb, pts);
    json_t *per = json_array();
    size_t i;
    json_t *p;
    json_array_foreach(pts, i, p)
    {
        json_t *fit = json_object_get(p, "fit");
        json_t *e =
            json_pack("{s:O,s:O}", "label", json_object_get(p, "label") ? json_object_get(p, "label") : json_null(),
                      "condition", json_object_get(p, "condition"));
        if (json_object_get(fit, "error")) json_object_set(e, "error", json_object_get(fit, "error"));
        if (json_object_get(fit, "observers")) json_object_set(e, "observers", json_object_get(fit, "observers"));
        json_array_append_new(per, e);
    }
    json_decref(pts);
    json_object_set_new(v, "points", per);
    json_array_append_new(u->list, v);
    return 0;
}

int api_models_history(api_ctx *ctx, const api_request *req, api_response *res)
{
    long long id;
    db_conn *c = id_and_conn(ctx, req, res, "model", &id);
    if (!c) return res->status;
    model_list_ud u = {c, json_array(), 0};
    if (db_model_lineage(c, id, history_cb, &u) != DB_OK || json_array_size(u.list) == 0) {
        json_decref(u.list);
        return api_problem(res, API_P_NOT_FOUND, "id", "no model %lld", id);
    }
    res->status = 200;
    res->json = json_pack("{s:I,s:o}", "model_id", (json_int_t)id, "versions", u.list);
    return 200;
}

/* ---- jobs: api/job_views.c ---- */

/* ---- endpoints of later issues ---- */

int api_process(api_ctx *ctx, const api_request *req, api_response *res)
{
    if (api_process_validate(req->body, res)) return res->status;
    db_conn *c = api_conn(ctx, res);
    return c ? api_job_submit(ctx, c, req, "process", res) : res->status;
}
