/* test_campaign.c — identification campaigns (api/campaign.h) on the SQLite
 * store, one process: the same code path the PostgreSQL replicas take
 * (tests/server/test_campaign_pg.sh).
 *   - a campaign is the same identification split: its model has every
 *     condition in the dataset's order with the very parameters the single
 *     per_condition job finds (each condition's swarm has the same seed
 *     either way), one child per condition or per group of conditions;
 *   - GET /jobs/{id} of the parent counts its children by state; the model
 *     is written once, with the parent's end, and no child writes one; one
 *     child's run ends the parent (env.ended_parent: its callback is due once);
 *   - DELETE of the parent cancels the queued children and asks the running
 *     one to stop; a failed child fails the parent with its message and
 *     cancels the others (no model);
 *   - the rule: mode shared, or one condition, stays one job; a bad
 *     "campaign" member is a 422;
 *   - a running parent takes no compute threads: its child, the only job
 *     that computes, gets the whole budget (compute_threads 2). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/campaign.h"
#include "api/jobs.h"
#include "tests/support/store.h"

#define OWNER "test:1:0"
#define NCOND 4

TS_STORE_FIXTURE(0)

static db_conn *conn(void)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    return c;
}

static json_t *call(const char *method, const char *path, const char *body, int *status)
{
    api_request rq = {.method = method,
                      .path = path,
                      .raw_body = body,
                      .raw_len = body ? strlen(body) : 0,
                      .content_type = body ? "application/json" : NULL};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    *status = res.status;
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static json_t *post(const char *path, const char *body)
{
    int st;
    json_t *j = call("POST", path, body, &st);
    if (st >= 300) fail_msg("%s: %d %s", path, st, json_dumps(j, 0));
    return j;
}

static const char *rotor = "{\"name\":\"OLS 1/7 scale\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,"
                           "\"thickness_ratio\":0.0971,\"twist_deg\":-10,\"root_cutout\":0.2}";

/* A dataset of engine-made signals at three observers for n conditions of
 * different advance ratios. */
static int64_t dataset(int n)
{
    json_t *conds = json_array();
    for (int k = 0; k < n; k++) {
        double mu = 0.12 + 0.03 * k;
        char req[2048];
        snprintf(req, sizeof req,
                 "{\"rotor\":%s,\"condition\":{\"mu\":%g,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
                 "\"samples\":64,\"effects\":{\"bvi\":false},\"params\":{\"gamma0\":%g,\"T0\":0.97,\"D0\":0.07},"
                 "\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25},"
                 "{\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
                 "{\"azimuth_deg\":90,\"elevation_deg\":20,\"radius_m\":3.25}]}",
                 rotor, mu, 1.0 + 0.05 * k);
        json_t *th = post("/timehistory", req);
        json_t *obs = json_array();
        size_t i;
        json_t *o;
        json_array_foreach(json_object_get(th, "observers"), i, o) json_array_append_new(
            obs, json_pack("{s:s,s:O,s:O,s:O,s:O,s:O,s:f}", "label", (char[]){(char)('a' + i), 0}, "azimuth_deg",
                           json_object_get(o, "azimuth_deg"), "elevation_deg", json_object_get(o, "elevation_deg"),
                           "radius_m", json_object_get(o, "radius_m"), "sample_rate_hz",
                           json_object_get(th, "sample_rate_hz"), "pressure_pa", json_object_get(o, "pressure_pa"),
                           "noise_pa", 0.01));
        char label[16];
        snprintf(label, sizeof label, "c%d", k);
        json_array_append_new(conds, json_pack("{s:s,s:{s:f,s:f,s:f,s:f},s:s,s:o}", "label", label, "condition", "mu",
                                               mu, "mach_hover", 0.62, "ct", 0.0054, "lambda", 0.0135,
                                               "phase_reference", "once_per_rev", "observers", obs));
        json_decref(th);
    }
    json_t *ds = json_pack("{s:s,s:s,s:o,s:o}", "name", "campaign", "source", "synthetic", "rotor",
                           json_loads(rotor, 0, NULL), "conditions", conds);
    char *text = json_dumps(ds, JSON_COMPACT);
    json_decref(ds);
    json_t *r = post("/datasets", text);
    free(text);
    int64_t id = json_integer_value(json_object_get(r, "id"));
    json_decref(r);
    assert_true(id > 0);
    return id;
}

static int64_t submit(int64_t ds, const char *extra)
{
    char body[512];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%lld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],\"seed\":7,\"samples\":64,"
             "\"swarm\":{\"particles\":6,\"iterations\":6,\"refine\":false}%s}",
             (long long)ds, extra);
    json_t *r = post("/identify", body);
    int64_t id = json_integer_value(json_object_get(r, "job_id"));
    json_decref(r);
    assert_true(id > 0);
    return id;
}

static int ended[1024]; /* how many child runs reported ending each parent (its callback due) */

/* The worker's loop until nothing is left: claim, run (which settles a parent). */
static int drain(void)
{
    int n = 0;
    db_job_row job = {0};
    while (api_job_claim(&ctx, conn(), OWNER, &job) == 1) {
        atomic_int stop = 0;
        api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
        api_job_run(&ctx, conn(), &job, &env);
        if (env.ended_parent > 0 && env.ended_parent < 1024) ended[env.ended_parent]++;
        db_job_clear(&job);
        n++;
    }
    return n;
}

static json_t *get_job(int64_t id)
{
    char path[64];
    int st;
    snprintf(path, sizeof path, "/jobs/%lld", (long long)id);
    json_t *j = call("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    return j;
}

/* Children of parent in state (NULL: all), through the store's own listing. */
typedef struct {
    const char *state;
    int n;
} kid_count;

static int kid_cb(const db_job_row *r, void *ud)
{
    kid_count *k = ud;
    k->n += !k->state || !strcmp(r->state, k->state);
    return 0;
}

static int count(const char *state, int64_t parent)
{
    kid_count k = {state, 0};
    assert_int_equal(db_job_children(conn(), parent, kid_cb, &k), DB_OK);
    return k.n;
}

/* The model's points' gamma0 into g[], their labels checked to be c0, c1, ... */
typedef struct {
    int n;
    double g[16];
    char label[16][8];
} pts_t;

static int pt_cb(const db_point_row *p, void *ud)
{
    pts_t *t = ud;
    json_t *pj = json_loads(p->params_json, 0, NULL);
    t->g[t->n] = json_number_value(json_object_get(pj, "gamma0"));
    snprintf(t->label[t->n], sizeof t->label[0], "%s", p->label);
    json_decref(pj);
    t->n++;
    return 0;
}

static void model_points(int64_t job, pts_t *t)
{
    db_job_row j = {0};
    assert_int_equal(db_job_get(conn(), job, &j), DB_OK);
    assert_string_equal(j.state, "succeeded");
    assert_true(j.model_id > 0);
    memset(t, 0, sizeof *t);
    assert_int_equal(db_point_list(conn(), j.model_id, pt_cb, t), DB_OK);
    db_job_clear(&j);
}

static int64_t ds4;

static void test_campaign_equals_single_job(void **state)
{
    (void)state;
    ds4 = dataset(NCOND);
    int64_t single = submit(ds4, "");
    int64_t camp = submit(ds4, ",\"campaign\":true");
    int64_t grouped = submit(ds4, ",\"campaign\":{\"group\":3}");
    assert_int_equal(count(NULL, single), 0);
    assert_int_equal(count(NULL, camp), NCOND);
    assert_int_equal(count(NULL, grouped), 2); /* 3 + 1 conditions */
    json_t *v = get_job(camp);                 /* before any worker: running, every child queued */
    assert_string_equal(json_string_value(json_object_get(v, "state")), "running");
    assert_int_equal(json_integer_value(json_object_get(json_object_get(v, "campaign"), "queued")), NCOND);
    json_decref(v);
    assert_int_equal(drain(), 1 + NCOND + 2);
    pts_t a, b, g;
    model_points(single, &a);
    model_points(camp, &b);
    model_points(grouped, &g);
    assert_int_equal(a.n, NCOND);
    assert_int_equal(b.n, NCOND);
    assert_int_equal(g.n, NCOND);
    for (int k = 0; k < NCOND; k++) {
        char want[16];
        snprintf(want, sizeof want, "c%d", k);
        assert_string_equal(b.label[k], want);
        assert_string_equal(g.label[k], want);
        printf("   %s: gamma0 single %.9f, campaign %.9f, groups of 3 %.9f\n", want, a.g[k], b.g[k], g.g[k]);
        assert_true(fabs(a.g[k] - b.g[k]) <= 1e-9 * fabs(a.g[k]));
        assert_true(fabs(a.g[k] - g.g[k]) <= 1e-9 * fabs(a.g[k]));
    }
    /* the parent's end (and so its callback) came from exactly one child's run */
    assert_int_equal(ended[camp], 1);
    assert_int_equal(ended[grouped], 1);
    assert_int_equal(ended[single], 0);
    v = get_job(camp);
    json_t *cs = json_object_get(v, "campaign");
    assert_int_equal(json_integer_value(json_object_get(cs, "children")), NCOND);
    assert_int_equal(json_integer_value(json_object_get(cs, "succeeded")), NCOND);
    assert_true(json_number_value(json_object_get(v, "progress")) == 1.0);
    json_decref(v);
    /* the children hold their points in their results, never a model */
    assert_int_equal(count("succeeded", camp), NCOND);
    db_job_row j = {0};
    assert_int_equal(db_job_get(conn(), camp + 1, &j), DB_OK);
    assert_true(j.parent_id == camp && j.model_id == 0 && j.claimed_by && !strcmp(j.claimed_by, OWNER));
    db_job_clear(&j);
    /* settling again (another replica's late call) writes nothing more */
    assert_int_equal(db_job_get(conn(), camp, &j), DB_OK);
    int64_t mid = j.model_id;
    db_job_clear(&j);
    api_campaign_settle(&ctx, conn(), camp);
    assert_int_equal(db_job_get(conn(), camp, &j), DB_OK);
    assert_true(j.model_id == mid);
    db_job_clear(&j);
}

static void test_cancel_parent(void **state)
{
    (void)state;
    int64_t camp = submit(ds4, ",\"campaign\":true");
    db_job_row job = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), OWNER, &job), 1); /* one child running */
    assert_true(job.parent_id == camp);
    assert_int_equal(db_job_cancel(conn(), camp), DB_OK);
    db_job_row p = {0}, k = {0};
    assert_int_equal(db_job_get(conn(), camp, &p), DB_OK);
    assert_string_equal(p.state, "cancelled");
    assert_int_equal(count("cancelled", camp), NCOND - 1);
    assert_int_equal(db_job_get(conn(), job.id, &k), DB_OK);
    assert_string_equal(k.state, "running");
    assert_int_equal(k.cancel_requested, 1);
    db_job_row none = {0}; /* a row of its own: a claim overwrites the row it is given */
    assert_int_equal(api_job_claim(&ctx, conn(), "test:1:1", &none), 0); /* nothing left to claim */
    assert_int_equal(db_job_finish(conn(), job.id, OWNER, "cancelled", NULL, "test", 0), DB_OK);
    db_job_clear(&job);
    db_job_clear(&p);
    db_job_clear(&k);
    db_job_clear(&none);
}

static api_job_outcome run_failed(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x, (void)c, (void)job;
    return api_job_fail(env, "the rotor stalled at condition %d", 2);
}

static void test_failed_child_fails_parent(void **state)
{
    (void)state;
    int64_t camp = submit(ds4, ",\"campaign\":true");
    db_job_row job = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), OWNER, &job), 1);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run_with(&ctx, conn(), &job, &env, run_failed), API_JOB_FAILED);
    db_job_row p = {0};
    assert_int_equal(db_job_get(conn(), camp, &p), DB_OK);
    assert_string_equal(p.state, "failed");
    assert_non_null(strstr(p.error, "the rotor stalled at condition 2"));
    assert_true(p.model_id == 0);
    assert_int_equal(count("cancelled", camp), NCOND - 1);
    assert_int_equal(drain(), 0);
    db_job_clear(&job);
    db_job_clear(&p);
}

static void test_rule_and_validation(void **state)
{
    (void)state;
    int64_t shared = submit(ds4, ",\"mode\":\"shared\",\"campaign\":true");
    assert_int_equal(count(NULL, shared), 0);
    int64_t one = submit(ds4, ",\"campaign\":{\"group\":4}"); /* one child would be the whole job */
    assert_int_equal(count(NULL, one), 0);
    int64_t off = submit(ds4, ",\"campaign\":false");
    assert_int_equal(count(NULL, off), 0);
    assert_int_equal(db_job_cancel(conn(), shared), DB_OK);
    assert_int_equal(db_job_cancel(conn(), one), DB_OK);
    assert_int_equal(db_job_cancel(conn(), off), DB_OK);
    char body[256];
    int st;
    snprintf(body, sizeof body, "{\"dataset_id\":%lld,\"campaign\":{\"group\":0}}", (long long)ds4);
    json_t *e = call("POST", "/identify", body, &st);
    assert_int_equal(st, 422);
    json_decref(e);
    snprintf(body, sizeof body, "{\"dataset_id\":%lld,\"campaign\":\"yes\"}", (long long)ds4);
    e = call("POST", "/identify", body, &st);
    assert_int_equal(st, 422);
    json_decref(e);
}

/* A pool of two slots that runs its batches on the caller (api_parallel then runs them serially). */
static int serial_pool(void *pool, int n, int nslots, void (*fn)(void *arg, int i, int slot), void *arg)
{
    (void)pool, (void)n, (void)nslots, (void)fn, (void)arg;
    return -1;
}

/* A campaign's parent computes nothing: a child running beside it gets the whole thread budget, as the only job. */
static void test_parent_takes_no_threads(void **state)
{
    (void)state;
    int64_t camp = submit(ds4, ",\"campaign\":true");
    db_job_row job = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), OWNER, &job), 1);
    assert_true(job.parent_id == camp);
    ctx.parallel = serial_pool;
    ctx.pool_slots = 2;
    ctx.compute_threads = 2;
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    api_job_outcome o = api_job_run(&ctx, conn(), &job, &env);
    ctx.parallel = NULL, ctx.pool_slots = 0, ctx.compute_threads = 0;
    assert_int_equal(o, API_JOB_DONE);
    db_job_row k = {0};
    assert_int_equal(db_job_get(conn(), job.id, &k), DB_OK);
    json_t *r = json_loads(k.result_json, 0, NULL);
    printf("   a child beside its parent: %lld threads of 2\n",
           (long long)json_integer_value(json_object_get(r, "threads")));
    assert_int_equal(json_integer_value(json_object_get(r, "threads")), 2);
    json_decref(r);
    assert_int_equal(db_job_cancel(conn(), camp), DB_OK);
    db_job_clear(&k);
    db_job_clear(&job);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_campaign_equals_single_job), cmocka_unit_test(test_cancel_parent),
        cmocka_unit_test(test_failed_child_fails_parent),  cmocka_unit_test(test_rule_and_validation),
        cmocka_unit_test(test_parent_takes_no_threads),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
