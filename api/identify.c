/* identify.c — POST /identify: validate, store the job, answer 202. The
 * work itself runs in a worker (api/identify_run.c). Idempotency-Key: the
 * same key with the same body returns the same job; with another body 422. */
#include "api/datasets.h"
#include "api/handlers.h"
#include "api/identify.h"
#include "api/campaign.h"
#include "api/db_problem.h"
#include "api/identify_measure.h"
#include "api/rotor_match.h"
#include "api/validate.h"
#include "engine/effects.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* FNV-1a 64 of the canonical body, as hex. */
static void body_hash(const char *s, char out[17])
{
    unsigned long long h = 1469598103934665603ull;
    for (; *s; s++) {
        h ^= (unsigned char)*s;
        h *= 1099511628211ull;
    }
    snprintf(out, 17, "%016llx", h);
}

static int check_swarm(const json_t *s, api_response *res)
{
    static const char *const known[] = {"particles", "iterations",        "tolerance", "time_budget_s",
                                        "refine",    "stall_generations", NULL};
    if (!s) return 0;
    if (!json_is_object(s)) return api_problem(res, API_P_VALIDATION, "swarm", "swarm must be an object");
    if (api_only_keys(s, "swarm", known, res)) return res->status;
    long v;
    double d;
    if (api_integer(s, "particles", "swarm", 0, 0, 0, 100000, &v, res) ||
        api_integer(s, "iterations", "swarm", 0, IDENTIFY_DEFAULT_ITERATIONS, 1, 100000, &v, res) ||
        api_integer(s, "stall_generations", "swarm", 0, 25, 1, 100000, &v, res) ||
        api_number(s, "tolerance", "swarm", 0, 1e-4, 0, 1, &d, res) ||
        api_number(s, "time_budget_s", "swarm", 0, 0, 0, 30 * 86400, &d, res))
        return res->status;
    json_t *r = json_object_get(s, "refine");
    if (r && !json_is_boolean(r))
        return api_problem(res, API_P_VALIDATION, "swarm.refine", "swarm.refine must be true or false");
    return 0;
}

static int check_weights(const json_t *w, api_response *res)
{
    if (!w) return 0;
    if (!json_is_object(w))
        return api_problem(res, API_P_VALIDATION, "weights", "weights must be an object of observer label: weight");
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)w, k, v)
    {
        char f[160];
        snprintf(f, sizeof f, "weights.%s", k);
        if (!json_is_number(v) || !isfinite(json_number_value(v)) || json_number_value(v) < 0)
            return api_problem(res, API_P_VALIDATION, f, "%s must be a non-negative number", f);
    }
    return 0;
}

static int check_search(const json_t *s, api_response *res)
{
    if (!s) return 0;
    if (!json_is_array(s))
        return api_problem(res, API_P_VALIDATION, "search", "search must be an array of parameter names");
    size_t i;
    json_t *v;
    json_array_foreach(s, i, v)
    {
        char f[64];
        snprintf(f, sizeof f, "search[%zu]", i);
        int k = json_is_string(v) ? effects_param_index(json_string_value(v)) : -1;
        if (k < 0) return api_problem(res, API_P_VALIDATION, f, "%s is not a parameter (see GET /effects)", f);
        if (effects_param_get(k)->linear)
            return api_problem(res, API_P_VALIDATION, f, "%s (%s) enters linearly and is solved, not searched", f,
                               json_string_value(v));
    }
    return 0;
}

static int check_pareto(const json_t *p, api_response *res)
{
    static const char *const known[] = {"group_a", "group_b", "points", NULL};
    if (!p) return 0;
    if (!json_is_object(p)) return api_problem(res, API_P_VALIDATION, "pareto", "pareto must be an object");
    if (api_only_keys(p, "pareto", known, res)) return res->status;
    const char *g[] = {"group_a", "group_b"};
    for (int i = 0; i < 2; i++) {
        json_t *a = json_object_get(p, g[i]);
        char f[32];
        snprintf(f, sizeof f, "pareto.%s", g[i]);
        if (!json_is_array(a) || json_array_size(a) == 0)
            return api_problem(res, API_P_VALIDATION, f, "%s must be a non-empty array of observer labels", f);
    }
    long n;
    return api_integer(p, "points", "pareto", 0, 11, 2, 101, &n, res) ? res->status : 0;
}

/* An Idempotency-Key is stored with its job and compared on every submit:
 * at most API_IDEMPOTENCY_KEY_MAX printable ASCII characters (no control
 * characters, which would also split a log line). */
static int check_idempotency_key(const char *key, api_response *res)
{
    if (!key) return 0;
    size_t n = strlen(key);
    if (n > API_IDEMPOTENCY_KEY_MAX)
        return api_problem(res, API_P_BAD_REQUEST, "Idempotency-Key",
                           "Idempotency-Key must be at most %d characters (got %zu)", API_IDEMPOTENCY_KEY_MAX, n);
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)key[i] < 0x20 || (unsigned char)key[i] > 0x7e)
            return api_problem(res, API_P_BAD_REQUEST, "Idempotency-Key",
                               "Idempotency-Key must be printable ASCII (character %zu is not)", i + 1);
    return 0;
}

int api_job_submit(api_ctx *ctx, db_conn *c, const api_request *req, const char *kind, api_response *res)
{
    if (check_idempotency_key(req->idempotency_key, res)) return res->status;
    /* the queue is bounded: past the cap a new job is refused for now (a
     * resubmission with a known Idempotency-Key still answers its job) */
    int cap = ctx->max_queued > 0 ? ctx->max_queued : API_JOB_MAX_QUEUED;
    if (!(req->idempotency_key && *req->idempotency_key && db_job_has_key(c, req->idempotency_key)) &&
        db_job_count(c, "queued") >= cap) {
        api_problem(res, API_P_UNAVAILABLE, NULL, "the job queue is full (%d jobs queued); retry later", cap);
        snprintf(res->retry_after, sizeof res->retry_after, "%d", API_JOB_QUEUE_RETRY_S);
        if (res->json) json_object_set_new(res->json, "retry_after_s", json_integer(API_JOB_QUEUE_RETRY_S));
        return res->status;
    }
    char *canon = json_dumps(req->body, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    char hash[17];
    body_hash(canon ? canon : "", hash);
    int existing = 0;
    char err[256] = "";
    /* a campaign (api/campaign.h): one parent job and its children */
    int nkids = 0, oom = 0;
    char **kids = canon ? api_campaign_children(c, kind, req->body, &nkids, &oom) : NULL;
    int64_t id = !canon || oom ? DB_EIO
                 : kids ? db_job_create_campaign(c, kind, canon, req->idempotency_key, hash, (const char *const *)kids,
                                                 nkids, &existing, err, sizeof err)
                        : db_job_create(c, kind, canon, req->idempotency_key, hash, &existing, err, sizeof err);
    api_campaign_children_free(kids, nkids);
    int wake = kids ? nkids : 1; /* every child may go to a worker of its own */
    free(canon);
    if (id == DB_ECONFLICT)
        return api_problem(res, API_P_VALIDATION, "Idempotency-Key",
                           "this Idempotency-Key was used with a different request body");
    if (id <= 0) return api_db_problem(res, id < 0 ? (int)id : DB_EIO, NULL, "cannot store the job", err);
    for (int w = 0; w < wake && !existing && id > 0 && ctx->job_submitted; w++) ctx->job_submitted(ctx->host);
    res->status = 202;
    snprintf(res->location, sizeof res->location, "/jobs/%lld", (long long)id);
    res->json = json_pack("{s:I,s:s,s:b}", "job_id", (json_int_t)id, "location", res->location, "existing", existing);
    return 202;
}

int api_identify(api_ctx *ctx, const api_request *req, api_response *res)
{
    static const char *const known[] = {
        "dataset_id",      "mode",      "effects",      "weights", "p",      "swarm",  "seed",
        "parent_model_id", "name",      "callback_url", "params",  "search", "pareto", "samples",
        "kind_weights",    "harmonics", "campaign",     NULL};
    const json_t *b = req->body;
    if (api_only_keys(b, "", known, res)) return res->status;
    long dataset_id, parent = 0, seed;
    double p;
    if (api_integer(b, "dataset_id", "", 1, 0, 1, 1L << 62, &dataset_id, res) ||
        api_integer(b, "parent_model_id", "", 0, 0, 1, 1L << 62, &parent, res) ||
        api_integer(b, "seed", "", 0, 1, 0, 1L << 62, &seed, res) || api_number(b, "p", "", 0, 2, 1, 64, &p, res))
        return res->status;
    long samples;
    if (api_integer(b, "samples", "", 0, 0, 16, 16384, &samples, res)) return res->status;
    const char *mode = json_string_value(json_object_get(b, "mode"));
    if (json_object_get(b, "mode") && (!mode || (strcmp(mode, "per_condition") && strcmp(mode, "shared"))))
        return api_problem(res, API_P_VALIDATION, "mode", "mode must be \"per_condition\" or \"shared\"");
    identify_kind_weights kw;
    if (identify_kind_weights_parse(json_object_get(b, "kind_weights"), &kw, res)) return res->status;
    const char *hm = json_string_value(json_object_get(b, "harmonics"));
    if (json_object_get(b, "harmonics") && (!hm || (strcmp(hm, "search") && strcmp(hm, "hold"))))
        return api_problem(res, API_P_VALIDATION, "harmonics", "harmonics must be \"search\" or \"hold\"");
    json_t *name = json_object_get(b, "name");
    if (name && (!json_is_string(name) || json_string_length(name) > 200))
        return api_problem(res, API_P_VALIDATION, "name", "name must be a string of at most 200 characters");
    double *params = calloc((size_t)effects_param_count(), sizeof(double));
    unsigned char *eff = calloc((size_t)effects_count(), 1);
    int rc = !params || !eff ? api_problem(res, API_P_INTERNAL, NULL, "out of memory") : 0;
    if (!rc) {
        effects_defaults(params, eff);
        rc = api_effects_parse(json_object_get(b, "effects"), "effects", eff, res) ||
             api_params_parse(json_object_get(b, "params"), "params", params, res) ||
             check_swarm(json_object_get(b, "swarm"), res) || check_weights(json_object_get(b, "weights"), res) ||
             check_search(json_object_get(b, "search"), res) || check_pareto(json_object_get(b, "pareto"), res) ||
             api_campaign_check(b, res);
    }
    free(params);
    free(eff);
    if (rc) return res->status;
    const char *cb = json_string_value(json_object_get(b, "callback_url"));
    if (json_object_get(b, "callback_url")) {
        if (!cb || (strncmp(cb, "http://", 7) && strncmp(cb, "https://", 8)))
            return api_problem(res, API_P_VALIDATION, "callback_url", "callback_url must be an http(s) URL");
        if (json_string_length(json_object_get(b, "callback_url")) > 2048)
            return api_problem(res, API_P_VALIDATION, "callback_url", "callback_url must be at most 2048 characters");
        for (const char *q = cb; *q; q++) /* CR/LF would split the log line that names it */
            if ((unsigned char)*q < 0x21 || *q == 0x7f)
                return api_problem(res, API_P_VALIDATION, "callback_url",
                                   "callback_url must not contain spaces or control characters (position %d)",
                                   (int)(q - cb) + 1);
        if (json_string_length(json_object_get(b, "callback_url")) != strlen(cb))
            return api_problem(res, API_P_VALIDATION, "callback_url", "callback_url must not contain NUL");
        if (!api_host_allowed(cb, ctx->callback_hosts))
            return api_problem(res, API_P_VALIDATION, "callback_url",
                               "callback_url's host is not in the server's allow-list (--callback-hosts)");
    }
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    char *doc = NULL;
    if (db_dataset_get(c, dataset_id, &doc) != DB_OK)
        return api_problem(res, API_P_NOT_FOUND, "dataset_id", "no dataset %ld", dataset_id);
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    /* a condition with levels, section loads or vortices and no time history
     * is identified on those (api/identify_measure.h); one with nothing is refused */
    size_t i;
    json_t *jc;
    char msg[256];
    json_array_foreach(json_object_get(ds, "conditions"), i, jc)
    {
        if (!api_dataset_cond_no_time_history(jc, msg, sizeof msg)) continue;
        size_t k;
        json_t *o;
        int any = json_object_get(jc, "section_loads") || json_array_size(json_object_get(jc, "vortices"));
        json_array_foreach(json_object_get(jc, "observers"), k, o) any |= json_object_get(o, "levels") != NULL;
        if (any) continue;
        const char *lab = json_string_value(json_object_get(jc, "label"));
        json_decref(ds);
        return api_problem(res, API_P_VALIDATION, "dataset_id", "dataset %ld condition %s has no measurement to fit",
                           dataset_id, lab ? lab : "?");
    }
    json_decref(ds);
    if (parent) {
        db_model_row m = {0};
        int found = db_model_get(c, parent, &m) == DB_OK;
        db_model_clear(&m);
        if (!found) return api_problem(res, API_P_NOT_FOUND, "parent_model_id", "no model %ld", parent);
        if (api_rotor_check(c, parent, dataset_id, "parent_model_id", res)) return res->status;
    }
    return api_job_submit(ctx, c, req, "identify", res);
}
