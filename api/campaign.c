/* campaign.c — identification and footprint campaigns: the parent's end
 * (the model in one transaction, or the footprint's answer) and the parent's
 * view (api/campaign.h). The split of a request into children is in
 * api/campaign_split.c: the submit (api/identify.c) needs only that, and the
 * end needs the footprint's assembly (api/footprint.c, which submits). */
#include "api/campaign.h"
#include "api/footprint.h"
#include "api/handlers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the children as the parent sees them ---- */

typedef struct {
    int n, cap, by_state[5], oom;
    double progress;
    int64_t evaluations, iteration;
    json_t *ids, *claimants;
    struct kid {
        int64_t id;
        char *state, *result_json, *error, *label;
    } * kid;
} kids_t;

static const char *const states[5] = {"queued", "running", "succeeded", "failed", "cancelled"};

static int kid_cb(const db_job_row *j, void *ud)
{
    kids_t *k = ud;
    if (k->n == k->cap) {
        int cap = k->cap ? 2 * k->cap : 16;
        struct kid *nk = realloc(k->kid, sizeof *nk * (size_t)cap);
        if (!nk) return k->oom = 1;
        k->kid = nk;
        k->cap = cap;
    }
    struct kid *d = &k->kid[k->n++];
    memset(d, 0, sizeof *d);
    d->id = j->id;
    d->state = strdup(j->state ? j->state : "");
    d->result_json = j->result_json ? strdup(j->result_json) : NULL;
    d->error = j->error ? strdup(j->error) : NULL;
    k->oom |= !d->state || (j->result_json && !d->result_json) || (j->error && !d->error);
    for (int s = 0; s < 5; s++) k->by_state[s] += j->state && !strcmp(j->state, states[s]);
    k->progress += j->progress;
    k->evaluations += j->evaluations;
    k->iteration += j->iteration;
    json_array_append_new(k->ids, json_integer(j->id));
    if (j->claimed_by) {
        int seen = 0;
        size_t i;
        json_t *v;
        json_array_foreach(k->claimants, i, v) seen |= !strcmp(json_string_value(v), j->claimed_by);
        if (!seen) json_array_append_new(k->claimants, json_string(j->claimed_by));
    }
    return 0;
}

static void kids_free(kids_t *k)
{
    for (int i = 0; i < k->n; i++) {
        free(k->kid[i].state);
        free(k->kid[i].result_json);
        free(k->kid[i].error);
    }
    free(k->kid);
    json_decref(k->ids);
    json_decref(k->claimants);
}

static int kids_load(db_conn *c, int64_t parent, kids_t *k)
{
    memset(k, 0, sizeof *k);
    k->ids = json_array();
    k->claimants = json_array();
    if (!k->ids || !k->claimants || db_job_children(c, parent, kid_cb, k) != DB_OK || k->oom) return -1;
    return 0;
}

/* ---- the parent's end ---- */

static char *dump(const json_t *j) { return j ? json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL; }

/* The model of every child's points, written with the parent's end. */
static int complete(db_conn *c, const db_job_row *parent, kids_t *k)
{
    int ended = 0;
    json_t *rq = json_loads(parent->request_json ? parent->request_json : "", 0, NULL);
    json_t *reports = json_array(), *searched = NULL, *effects = NULL, *plugins = NULL, *ident = json_array();
    double total = 0, p = 2;
    json_int_t evals = 0, threads = 0, particles = 0;
    const char *unit = "Pa";
    size_t npts = 0, cap = 0;
    db_point_row *pts = NULL;
    json_t **res = calloc((size_t)k->n, sizeof *res);
    int bad = !rq || !reports || !ident || !res;
    for (int i = 0; i < k->n && !bad; i++) {
        json_t *r = res[i] = json_loads(k->kid[i].result_json ? k->kid[i].result_json : "", 0, NULL);
        json_t *cp = json_object_get(r, "campaign_points");
        if (!json_is_array(cp)) {
            bad = 1;
            break;
        }
        total += json_number_value(json_object_get(r, "error"));
        evals += json_integer_value(json_object_get(r, "evaluations"));
        if (json_integer_value(json_object_get(r, "threads")) > threads)
            threads = json_integer_value(json_object_get(r, "threads"));
        particles = json_integer_value(json_object_get(r, "particles"));
        p = json_number_value(json_object_get(r, "p"));
        if (json_is_string(json_object_get(r, "error_unit")))
            unit = json_string_value(json_object_get(r, "error_unit"));
        if (!searched) searched = json_object_get(r, "searched");
        if (!effects) effects = json_object_get(r, "effects");
        if (!plugins) plugins = json_object_get(r, "plugins");
        size_t a;
        json_t *v;
        json_array_foreach(json_object_get(r, "identifiability"), a, v) json_array_append(ident, v);
        json_array_foreach(cp, a, v)
        {
            if (npts == cap) {
                cap = cap ? 2 * cap : 16;
                db_point_row *np = realloc(pts, sizeof *np * cap);
                if (!np) {
                    bad = 1;
                    break;
                }
                pts = np;
            }
            db_point_row *q = &pts[npts++];
            memset(q, 0, sizeof *q);
            q->mu = json_number_value(json_object_get(v, "mu"));
            q->mach_hover = json_number_value(json_object_get(v, "mach_hover"));
            q->ct = json_number_value(json_object_get(v, "ct"));
            q->lambda = json_number_value(json_object_get(v, "lambda"));
            q->label = (char *)json_string_value(json_object_get(v, "label"));
            q->params_json = dump(json_object_get(v, "params"));
            q->fit_json = dump(json_object_get(v, "fit"));
            bad |= !q->params_json || !q->fit_json;
            json_array_append(reports, json_object_get(v, "fit"));
        }
    }
    char *eff = bad ? NULL : dump(effects);
    json_t *report =
        bad ? NULL
            : json_pack("{s:f,s:f,s:I,s:O?,s:I,s:O,s:I,s:{s:i,s:O}}", "error", total, "p", p, "evaluations", evals,
                        "searched", searched, "threads", threads, "conditions", reports, "particles", particles,
                        "campaign", "children", k->n, "claimed_by", k->claimants);
    if (report && plugins) json_object_set(report, "plugins", plugins);
    if (report && json_array_size(ident)) json_object_set(report, "identifiability", ident);
    char *rep = dump(report);
    json_t *rj = bad ? NULL
                     : json_pack("{s:f,s:s,s:I,s:i}", "error", total, "error_unit", unit, "evaluations", evals,
                                 "children", k->n);
    if (rj && json_array_size(ident)) json_object_set(rj, "identifiability", ident);
    char *res_s = dump(rj);
    int64_t dataset_id = json_integer_value(json_object_get(rq, "dataset_id"));
    db_model_row m = {0};
    char name[256];
    const char *nm = json_string_value(json_object_get(rq, "name"));
    if (nm) {
        snprintf(name, sizeof name, "%s", nm);
    } else {
        char *doc = NULL;
        json_t *ds = db_dataset_get(c, dataset_id, &doc) == DB_OK ? json_loads(doc, 0, NULL) : NULL;
        const char *dsn = json_string_value(json_object_get(ds, "name"));
        snprintf(name, sizeof name, "%.160s (per condition, job %lld, %.10s)", dsn && *dsn ? dsn : "dataset",
                 (long long)parent->id, parent->created_at ? parent->created_at : "");
        json_decref(ds);
        free(doc);
    }
    m.name = name;
    m.mode = "per_condition";
    m.dataset_id = dataset_id;
    m.parent_id = json_integer_value(json_object_get(rq, "parent_model_id"));
    m.effects_json = eff;
    m.report_json = rep;
    m.rotor_id = db_dataset_rotor(c, dataset_id);
    char err[256] = "";
    if (bad || !eff || !rep || !res_s) {
        ended = db_job_finish(c, parent->id, DB_CAMPAIGN_OWNER, "failed", NULL,
                              "the campaign's children's results could not be combined (out of memory or unreadable)",
                              0) == DB_OK;
    } else {
        int64_t mid = m.rotor_id > 0 ? db_job_succeed_with_model(c, parent->id, DB_CAMPAIGN_OWNER, &m, pts, npts, res_s,
                                                                 err, sizeof err)
                                     : DB_ENOTFOUND;
        /* DB_ECONFLICT: another replica's settle wrote it first (or the parent was cancelled) */
        ended = mid > 0;
        if (mid < 0 && mid != DB_ECONFLICT)
            ended = db_job_finish(c, parent->id, DB_CAMPAIGN_OWNER, "failed", NULL,
                                  err[0] ? err : "cannot store the campaign's model", 0) == DB_OK;
    }
    for (size_t i = 0; i < npts; i++) {
        free(pts[i].params_json);
        free(pts[i].fit_json);
    }
    free(pts);
    free(eff);
    free(rep);
    free(res_s);
    json_decref(report);
    json_decref(rj);
    json_decref(reports);
    json_decref(ident);
    for (int i = 0; res && i < k->n; i++) json_decref(res[i]);
    free(res);
    json_decref(rq);
    return ended;
}

/* A footprint campaign's end: the answer of every child's trajectory, as the single job gives it. */
static int complete_footprint(db_conn *c, const db_job_row *parent, kids_t *k)
{
    const char **results = calloc((size_t)k->n, sizeof *results);
    json_t *doc = NULL;
    char err[512] = "out of memory";
    for (int i = 0; results && i < k->n; i++) results[i] = k->kid[i].result_json;
    int rc = results ? api_footprint_campaign_result(parent->request_json, results, k->n, &doc, err, sizeof err) : -1;
    free(results);
    json_t *cs = rc ? NULL : json_pack("{s:i,s:O}", "children", k->n, "claimed_by", k->claimants);
    char *text = cs && !json_object_set_new(doc, "campaign", cs) ? api_footprint_result_text(doc) : NULL;
    json_decref(doc);
    /* DB_ECONFLICT: another replica's settle wrote it first (or the parent was cancelled) */
    int ended = text ? db_job_finish(c, parent->id, DB_CAMPAIGN_OWNER, "succeeded", text, NULL, 0) == DB_OK
                     : db_job_finish(c, parent->id, DB_CAMPAIGN_OWNER, "failed", NULL,
                                     rc ? err : "out of memory for the campaign's answer", 0) == DB_OK;
    free(text);
    return ended;
}

/* A parent can end when every child has ended (or one failed or was cancelled). */
static int settle_loaded(db_conn *c, const db_job_row *parent, kids_t *k)
{
    if (!parent->state || strcmp(parent->state, "running") || k->n == 0) return 0;
    for (int i = 0; i < k->n; i++) {
        const struct kid *d = &k->kid[i];
        int failed = !strcmp(d->state, "failed"), cancelled = !strcmp(d->state, "cancelled");
        if (!failed && !cancelled) continue;
        char msg[600];
        snprintf(msg, sizeof msg, "child job %lld (%d of %d) %s: %s", (long long)d->id, i + 1, k->n,
                 failed ? "failed" : "was cancelled",
                 d->error ? d->error
                 : failed ? "no message"
                          : "cancelled");
        int ended =
            db_job_finish(c, parent->id, DB_CAMPAIGN_OWNER, failed ? "failed" : "cancelled", NULL, msg, 0) == DB_OK;
        db_job_cancel(c, parent->id); /* the children left (the parent has ended: DB_ECONFLICT) */
        return ended;
    }
    if (k->by_state[2] != k->n) return 0;
    return parent->kind && !strcmp(parent->kind, "footprint") ? complete_footprint(c, parent, k)
                                                              : complete(c, parent, k);
}

int api_campaign_settle(api_ctx *ctx, db_conn *c, int64_t parent_id)
{
    (void)ctx;
    db_job_row p = {0};
    if (db_job_get(c, parent_id, &p) != DB_OK) return 0;
    kids_t k;
    int ended = kids_load(c, parent_id, &k) == 0 ? settle_loaded(c, &p, &k) : 0;
    kids_free(&k);
    db_job_clear(&p);
    return ended;
}

void api_campaign_view(api_ctx *ctx, db_conn *c, const db_job_row *j, json_t *o, int64_t *iteration)
{
    (void)ctx;
    if (!c || !o || j->parent_id) return;
    int parent = j->lease_owner && !strcmp(j->lease_owner, DB_CAMPAIGN_OWNER);
    if (!parent && (!j->state || !strcmp(j->state, "queued") || !strcmp(j->state, "running"))) return;
    kids_t k;
    if (kids_load(c, j->id, &k) || k.n == 0) {
        kids_free(&k);
        return;
    }
    json_t *cs = json_pack("{s:i,s:O,s:O}", "children", k.n, "child_ids", k.ids, "claimed_by", k.claimants);
    for (int s = 0; cs && s < 5; s++) json_object_set_new(cs, states[s], json_integer(k.by_state[s]));
    if (cs) json_object_set_new(o, "campaign", cs);
    if (!strcmp(j->state, "running")) {
        json_object_set_new(o, "progress", json_real(k.progress / k.n));
        json_object_set_new(o, "evaluations", json_integer(k.evaluations));
        json_object_set_new(o, "iteration", json_integer(k.iteration));
        json_object_del(o, "lease");
        json_object_del(o, "stale");
        if (iteration) *iteration = k.iteration;
        /* a child ended on a replica that died before it settled the parent: settle it now */
        if (k.by_state[0] + k.by_state[1] == 0 || k.by_state[3] + k.by_state[4] > 0) settle_loaded(c, j, &k);
    }
    kids_free(&k);
}
