/* job_views.c — the jobs as their readers see them: GET /jobs (summaries),
 * GET /jobs/{id} (the result, without its large parts), the large parts on
 * their own (GET /jobs/{id}/result/quality, or ?include=quality), DELETE
 * /jobs/{id} and the check before the event stream.
 *
 * A running job whose lease has lapsed (its worker died; no other worker
 * has taken it up yet) or was given up at shutdown says so ("lease":
 * "expired" / "released", "stale": true): its progress is the last one its
 * worker wrote, not a live figure. */
#include "api/handlers.h"
#include "api/jobs.h"
#include "api/campaign.h"
#include "api/db_problem.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Result members too large for a listing or the job itself: served at
 * /jobs/{id}/result/<name> (and with ?include=<name>). */
static const char *const large_parts[] = {"quality", NULL};

static json_t *parse_text(const char *s)
{
    if (!s) return json_null();
    json_t *j = json_loads(s, 0, NULL);
    return j ? j : json_string(s);
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The lease of a running job: held, expired (the worker is gone) or released. */
static void lease_json(json_t *o, const db_job_row *j)
{
    if (!j->state || strcmp(j->state, "running")) return;
    double now = wall_now();
    const char *lease = j->lease_expires <= 0 ? "released" : j->lease_expires < now ? "expired" : "held";
    json_object_set_new(o, "lease", json_string(lease));
    json_object_set_new(o, "stale", json_boolean(strcmp(lease, "held") != 0));
    if (!strcmp(lease, "expired")) json_object_set_new(o, "lease_expired_s", json_real(now - j->lease_expires));
}

/* The result with each large part replaced by {"href", "count"}, unless
 * include names it. */
static json_t *result_json(const db_job_row *j, const char *include)
{
    json_t *r = parse_text(j->result_json);
    if (!json_is_object(r)) return r;
    for (int k = 0; large_parts[k]; k++) {
        json_t *part = json_object_get(r, large_parts[k]);
        if (!part || (include && strstr(include, large_parts[k]))) continue;
        char href[96];
        snprintf(href, sizeof href, "/jobs/%lld/result/%s", (long long)j->id, large_parts[k]);
        json_object_set_new(r, large_parts[k],
                            json_pack("{s:s,s:I}", "href", href, "count",
                                      (json_int_t)(json_is_array(part) ? json_array_size(part) : 1)));
    }
    return r;
}

/* The job's row as JSON; result: 0 none (a listing's summary), 1 without
 * its large parts, 2 with those include names. */
static json_t *job_json(const db_job_row *j, int with_result, const char *include)
{
    json_t *o = json_pack("{s:I,s:s?,s:s?,s:f,s:I,s:I,s:s?,s:s?,s:s?}", "id", (json_int_t)j->id, "kind", j->kind,
                          "state", j->state, "progress", j->progress, "iteration", (json_int_t)j->iteration,
                          "evaluations", (json_int_t)j->evaluations, "created_at", j->created_at, "started_at",
                          j->started_at, "finished_at", j->finished_at);
    if (!o) return NULL;
    /* an error figure only where the job minimises one (identify; a processing job has none) */
    int minimises = !j->kind || strcmp(j->kind, "process") != 0;
    if (minimises && (j->iteration > 0 || j->best_error > 0))
        json_object_set_new(o, "best_error", json_real(j->best_error));
    if (j->model_id) json_object_set_new(o, "model_id", json_integer(j->model_id));
    if (j->dataset_id) json_object_set_new(o, "dataset_id", json_integer(j->dataset_id));
    if (j->error) json_object_set_new(o, "error", json_string(j->error));
    json_t *detail = j->progress_json ? parse_text(j->progress_json) : NULL;
    if (detail) {
        /* the phase at the top level too, where a list reader looks first */
        json_t *ph = json_object_get(detail, "phase");
        if (json_is_string(ph)) json_object_set(o, "phase", ph);
        json_t *unit = json_object_get(detail, "error_unit");
        if (json_is_string(unit)) json_object_set(o, "error_unit", unit);
        json_object_set_new(o, "detail", detail);
    }
    if (j->result_json && with_result)
        json_object_set_new(o, "result", result_json(j, with_result > 1 ? include : NULL));
    if (j->result_json && !with_result) {
        char href[64];
        snprintf(href, sizeof href, "/jobs/%lld", (long long)j->id);
        json_object_set_new(o, "result_href", json_string(href));
    }
    lease_json(o, j);
    json_object_set_new(o, "attempts", json_integer(j->attempts));
    return o;
}

json_t *api_job_json(const db_job_row *j) { return job_json(j, 1, NULL); }

static int job_cb(const db_job_row *j, void *ud)
{
    json_array_append_new(ud, job_json(j, 0, NULL));
    return 0;
}

static long long need_id(const api_request *req, api_response *res)
{
    long long id = api_parse_id(req->id);
    if (!id) api_problem(res, API_P_NOT_FOUND, "id", "job id must be a positive integer");
    return id;
}

int api_jobs_list(api_ctx *ctx, const api_request *req, api_response *res)
{
    int limit, offset;
    if (api_paging(req, res, &limit, &offset)) return res->status;
    char state[32];
    const char *st = NULL;
    if (api_arg(req, "state", state, sizeof state)) {
        static const char *ok[] = {"queued", "running", "succeeded", "failed", "cancelled"};
        for (int i = 0; i < 5; i++)
            if (strcmp(state, ok[i]) == 0) st = ok[i];
        if (!st)
            return api_problem(res, API_P_BAD_REQUEST, "state",
                               "state must be one of queued, running, succeeded, failed, cancelled");
    }
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    json_t *list = json_array();
    db_job_list(c, st, limit, offset, job_cb, list);
    res->status = 200;
    res->json = json_pack("{s:o,s:i,s:i}", "jobs", list, "limit", limit, "offset", offset);
    return 200;
}

/* The job of the path into *j (cleared by the caller), or the problem. */
static int load_job(api_ctx *ctx, const api_request *req, api_response *res, db_job_row *j)
{
    memset(j, 0, sizeof *j);
    long long id = need_id(req, res);
    db_conn *c = id ? api_conn(ctx, res) : NULL;
    if (!c) return res->status;
    if (db_job_get(c, id, j) != DB_OK) return api_problem(res, API_P_NOT_FOUND, "id", "no job %lld", id);
    return 0;
}

int api_jobs_get(api_ctx *ctx, const api_request *req, api_response *res)
{
    char include[64] = "";
    if (api_arg(req, "include", include, sizeof include) && strcmp(include, "quality"))
        return api_problem(res, API_P_BAD_REQUEST, "include", "include must be \"quality\"");
    db_job_row j;
    if (load_job(ctx, req, res, &j)) return res->status;
    res->json = job_json(&j, include[0] ? 2 : 1, include);
    api_campaign_view(ctx, api_conn(ctx, res), &j, res->json, NULL); /* a campaign's parent (api/campaign.h) */
    db_job_clear(&j);
    res->status = 200;
    return 200;
}

int api_jobs_quality(api_ctx *ctx, const api_request *req, api_response *res)
{
    db_job_row j;
    if (load_job(ctx, req, res, &j)) return res->status;
    json_t *r = j.result_json ? json_loads(j.result_json, 0, NULL) : NULL;
    json_t *q = json_object_get(r, "quality");
    int rc = 200;
    if (!q)
        rc = api_problem(res, API_P_NOT_FOUND, "id", "job %lld has no quality result (a finished processing job has)",
                         (long long)j.id);
    else
        res->json = json_pack("{s:I,s:O}", "job_id", (json_int_t)j.id, "quality", q);
    res->status = rc;
    json_decref(r);
    db_job_clear(&j);
    return rc;
}

int api_jobs_cancel(api_ctx *ctx, const api_request *req, api_response *res)
{
    long long id = need_id(req, res);
    db_conn *c = id ? api_conn(ctx, res) : NULL;
    if (!c) return res->status;
    int rc = db_job_cancel(c, id);
    if (rc == DB_ENOTFOUND) return api_problem(res, API_P_NOT_FOUND, "id", "no job %lld", id);
    if (rc == DB_ECONFLICT) return api_problem(res, API_P_CONFLICT, "id", "job %lld has already finished", id);
    if (rc != DB_OK) return api_db_problem(res, rc, NULL, "cannot cancel the job", NULL);
    return api_jobs_get(ctx, req, res) == 200 ? (res->status = 202) : res->status;
}

/* Validates the job; the server then streams its progress (server/sse.c). */
int api_jobs_events(api_ctx *ctx, const api_request *req, api_response *res)
{
    db_job_row j;
    if (load_job(ctx, req, res, &j)) return res->status;
    db_job_clear(&j);
    res->status = 200;
    res->stream_job_events = 1;
    res->content_type = "text/event-stream";
    return 200;
}
