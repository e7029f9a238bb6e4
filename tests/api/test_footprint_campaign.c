/*
 * test_footprint_campaign.c — footprint campaigns (issue 18, api/campaign.h): a /footprint with alternatives and
 * "campaign": true is one parent job with one child job per trajectory, claimed by any worker, on a temporary
 * store seeded with the demo models:
 *  - the parent's answer, put together when the last child succeeds, is the single job's: the same receivers'
 *    metrics and histories, grid arrays, contours (their areas), sources, and alternatives with their deltas
 *    against the main trajectory (json_equal on each); an alternative equal to the main trajectory, computed by
 *    another child, has zero differences, one 150 m higher is quieter under the track;
 *  - the same with measured hemispheres beside the model (their block and model minus measured) and with
 *    hemispheres alone;
 *  - GET /jobs/{id} of the parent shows its three children (queued, then succeeded, with their claimant);
 *  - a failing child fails the parent with its message and cancels the other children (no answer);
 *  - "campaign" must be a boolean; true without alternatives is a 422 naming "campaign"; a client's
 *    "campaign_child" is refused; without "campaign" (or false) a small request is answered at once, as before.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/campaign.h"
#include "api/handlers.h"
#include "api/jobs.h"
#include "tests/support/store.h"

#define OWNER "test:1:0"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    if (ts_store_open(&ctx, dir, 1)) return -1;
    ctx.compute_threads = 2;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

static db_conn *conn(void)
{
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    return c;
}

/* POST /footprint: the status, res kept for the caller (cleared by it). */
static int post(const char *body, api_response *res)
{
    memset(res, 0, sizeof *res);
    json_error_t e;
    json_t *b = json_loads(body, 0, &e);
    if (!b) fprintf(stderr, "bad test JSON: %s\n%s\n", e.text, body);
    assert_non_null(b);
    api_request req = {.method = "POST", .path = "/footprint", .body = b, .content_type = "application/json"};
    int st = api_dispatch(&ctx, &req, res);
    json_decref(b);
    return st ? st : res->status;
}

static void expect_problem(const char *body, int status, const char *field)
{
    api_response res;
    int st = post(body, &res);
    const char *f = json_string_value(json_object_get(res.json, "field"));
    if (st != status || (field && (!f || strcmp(f, field)))) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "  -> %d %s (want %d %s)\n", st, d ? d : "", status, field ? field : "");
        free(d);
    }
    assert_int_equal(st, status);
    if (field) assert_string_equal(f, field);
    api_response_clear(&res);
}

/* A level pass along x at height h from -300 to +300 m at 30.9 m/s (Bell 206B3, 1450 kg, 394 rpm). */
static void level_pass(char *buf, size_t n, double h)
{
    snprintf(buf, n,
             "{\"time_s\":[0,%g],\"x_m\":[-300,300],\"y_m\":[0,0],\"z_m\":[%g,%g],\"airspeed_m_s\":30.9,"
             "\"flight_path_deg\":0,\"mass_kg\":1450,\"rotor_rpm\":394}",
             600 / 30.9, h, h);
}

/* The request from src (the sources: model_id and / or hemispheres): a small grid, few emission times, the main
 * pass, the same pass again and one 150 m higher. */
static void request_from(char *b, size_t n, const char *src, const char *extra)
{
    char tr[512], hi[512];
    level_pass(tr, sizeof tr, 150);
    level_pass(hi, sizeof hi, 300);
    snprintf(b, n,
             "{%s,\"trajectory\":%s,\"ground\":{\"type\":\"hard\"},"
             "\"receivers\":[{\"label\":\"under\",\"x_m\":0,\"y_m\":0},{\"label\":\"side\",\"x_m\":0,\"y_m\":300}],"
             "\"grid\":{\"x_min_m\":-200,\"x_max_m\":200,\"y_min_m\":-200,\"y_max_m\":200,\"step_m\":100},"
             "\"metrics\":[\"sel_dba\",\"lamax_dba\"],\"thresholds_dba\":[70],"
             "\"alternatives\":[{\"name\":\"same\",\"trajectory\":%s},{\"name\":\"higher\",\"trajectory\":%s}],"
             "\"options\":{\"emission_step_s\":2.0,\"azimuth_step_deg\":15,\"elevation_step_deg\":10}%s}",
             src, tr, tr, hi, extra);
}

static void request(char *b, size_t n, const char *extra) { request_from(b, n, "\"model_id\":1", extra); }

/* A worker's loop until nothing is left: claim, run (a child's end settles its parent). */
static int drain(void)
{
    int n = 0;
    db_job_row job = {0};
    while (api_job_claim(&ctx, conn(), OWNER, &job) == 1) {
        atomic_int stop = 0;
        api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
        assert_int_equal(api_job_run(&ctx, conn(), &job, &env), API_JOB_DONE);
        db_job_clear(&job);
        n++;
    }
    return n;
}

static json_t *get_job(int64_t id)
{
    char path[64];
    snprintf(path, sizeof path, "/jobs/%lld", (long long)id);
    api_request rq = {.method = "GET", .path = path};
    api_response res = {0};
    api_dispatch(&ctx, &rq, &res);
    assert_int_equal(res.status, 200);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static int64_t submit_campaign_from(const char *src)
{
    char b[4096];
    request_from(b, sizeof b, src, ",\"campaign\":true");
    api_response res;
    assert_int_equal(post(b, &res), 202);
    int64_t id = json_integer_value(json_object_get(res.json, "job_id"));
    api_response_clear(&res);
    assert_true(id > 0);
    return id;
}

static int64_t submit_campaign(void) { return submit_campaign_from("\"model_id\":1"); }

/* The single job of src's request, as a large request makes it today (no campaign member). */
static int64_t submit_single(const char *src)
{
    char b[4096];
    request_from(b, sizeof b, src, "");
    json_t *body = json_loads(b, 0, NULL);
    api_request rq = {.method = "POST", .path = "/footprint", .body = body, .content_type = "application/json"};
    api_response res = {0};
    assert_int_equal(api_job_submit(&ctx, conn(), &rq, "footprint", &res), 202);
    int64_t id = json_integer_value(json_object_get(res.json, "job_id"));
    api_response_clear(&res);
    json_decref(body);
    assert_true(id > 0);
    return id;
}

static json_t *stored_result(int64_t id)
{
    db_job_row j = {0};
    assert_int_equal(db_job_get(conn(), id, &j), DB_OK);
    assert_string_equal(j.state, "succeeded");
    json_t *r = json_loads(j.result_json, 0, NULL);
    db_job_clear(&j);
    assert_non_null(r);
    return r;
}

static void same_member(const json_t *a, const json_t *b, const char *key)
{
    const json_t *x = json_object_get(a, key), *y = json_object_get(b, key);
    if (!x || !json_equal(x, y)) fail_msg("the campaign's \"%s\" differs from the single job's", key);
}

static double rec_metric(const json_t *rc, int i, const char *m)
{
    return json_number_value(json_object_get(json_array_get(rc, (size_t)i), m));
}

static void test_campaign_equals_single_job(void **state)
{
    (void)state;
    int64_t single = submit_single("\"model_id\":1");
    int64_t camp = submit_campaign();
    json_t *v = get_job(camp); /* before any worker: running, three children queued */
    json_t *cs = json_object_get(v, "campaign");
    assert_string_equal(json_string_value(json_object_get(v, "state")), "running");
    assert_int_equal(json_integer_value(json_object_get(cs, "children")), 3);
    assert_int_equal(json_integer_value(json_object_get(cs, "queued")), 3);
    json_decref(v);
    double t0 = api_now_s();
    assert_int_equal(drain(), 1 + 3);
    printf("single job and 3 children run in %.2f s\n", api_now_s() - t0);
    v = get_job(camp);
    cs = json_object_get(v, "campaign");
    assert_string_equal(json_string_value(json_object_get(v, "state")), "succeeded");
    assert_int_equal(json_integer_value(json_object_get(cs, "children")), 3);
    assert_int_equal(json_integer_value(json_object_get(cs, "succeeded")), 3);
    assert_string_equal(json_string_value(json_array_get(json_object_get(cs, "claimed_by"), 0)), OWNER);
    json_decref(v);
    json_t *s = stored_result(single), *c = stored_result(camp);
    assert_null(json_object_get(s, "campaign"));
    assert_int_equal(json_integer_value(json_object_get(json_object_get(c, "campaign"), "children")), 3);
    static const char *const same[] = {"receivers", "grid",           "contours",           "alternatives",
                                       "sources",   "emission_times", "source_evaluations", NULL};
    for (int k = 0; same[k]; k++) same_member(s, c, same[k]);
    /* contour areas and alternatives' deltas in particular (within "contours" / "alternatives" above) */
    json_t *f = json_object_get(json_object_get(c, "contours"), "features");
    json_t *al = json_object_get(c, "alternatives");
    assert_true(json_array_size(f) >= 1);
    assert_int_equal(json_array_size(al), 2);
    for (size_t k = 0; k < json_array_size(f); k++)
        printf("contour %.0f dBA: %.0f m^2 (campaign), %.0f m^2 (single job)\n",
               json_number_value(json_object_get(json_object_get(json_array_get(f, k), "properties"), "level_db")),
               json_number_value(json_object_get(json_object_get(json_array_get(f, k), "properties"), "area_m2")),
               json_number_value(json_object_get(
                   json_object_get(json_array_get(json_object_get(json_object_get(s, "contours"), "features"), k),
                                   "properties"),
                   "area_m2")));
    /* the alternative equal to the main pass, computed by another child: no difference; 150 m higher: quieter */
    json_t *d0 = json_object_get(json_array_get(al, 0), "delta_receivers");
    json_t *d1 = json_object_get(json_array_get(al, 1), "delta_receivers");
    json_t *ca0 = json_object_get(json_array_get(al, 0), "contour_areas");
    printf("same pass: SEL %+.3g dB; 150 m higher: SEL %+.2f dB, LAmax %+.2f dB under the track\n",
           rec_metric(d0, 0, "sel_dba"), rec_metric(d1, 0, "sel_dba"), rec_metric(d1, 0, "lamax_dba"));
    for (int i = 0; i < 2; i++) {
        assert_true(rec_metric(d0, i, "sel_dba") == 0.0 && rec_metric(d0, i, "lamax_dba") == 0.0);
        assert_true(rec_metric(d1, i, "sel_dba") < 0 && rec_metric(d1, i, "lamax_dba") < 0);
    }
    for (size_t k = 0; k < json_array_size(ca0); k++)
        assert_true(json_number_value(json_object_get(json_array_get(ca0, k), "delta_area_m2")) == 0.0);
    assert_true(rec_metric(d1, 0, "lamax_dba") < -3);
    json_decref(s);
    json_decref(c);
    /* a late settle (another replica's) writes nothing more */
    assert_int_equal(api_campaign_settle(&ctx, conn(), camp), 0);
}

/* A stored NORAH2 .hem (FREEFIELD 2, POLDIST 60 m) of a source louder ahead than behind; its id. */
static long long store_hemisphere(void)
{
    static char hem[100000];
    size_t n = 0;
    n += (size_t)snprintf(hem + n, sizeof hem - n,
                          "POLDIST 60\nFREEFIELD 2\nTAMB 288.15\nRELHUM 70\nPAMB 101325\nNOVALUE -999\nACSPEED 30\n"
                          "GAMM 0\nTHETAOBSAC 10\n");
    for (int i = 0; i < 10; i++) n += (size_t)snprintf(hem + n, sizeof hem - n, "%d%s", 20 * i, i < 9 ? " " : "\n");
    n += (size_t)snprintf(hem + n, sizeof hem - n, "PHIOBSAC 10\n");
    for (int i = 0; i < 10; i++)
        n += (size_t)snprintf(hem + n, sizeof hem - n, "%d%s", -90 + 20 * i, i < 9 ? " " : "\n");
    n += (size_t)snprintf(hem + n, sizeof hem - n, "NFREQ 8\n");
    for (int k = 0; k < 8; k++) n += (size_t)snprintf(hem + n, sizeof hem - n, "%d%s", 63 << k, k < 7 ? " " : "\n");
    for (int p = 0; p < 10; p++) {
        n += (size_t)snprintf(hem + n, sizeof hem - n, "PHIOBSAC = %d\n", -90 + 20 * p);
        for (int t = 0; t < 10; t++) {
            n += (size_t)snprintf(hem + n, sizeof hem - n, "%d", 20 * t);
            for (int k = 0; k < 8; k++)
                n += (size_t)snprintf(hem + n, sizeof hem - n, " %.2f", 85.0 - 0.05 * t * 20 - k);
            n += (size_t)snprintf(hem + n, sizeof hem - n, "\n");
        }
    }
    api_request req = {.method = "POST",
                       .path = "/hemispheres",
                       .raw_body = hem,
                       .raw_len = n,
                       .content_type = "text/plain",
                       .query = "name=ahead"};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    if (res.status != 201) fail_msg("import: %d %s", res.status, json_dumps(res.json, 0));
    long long id = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    return id;
}

/* With measured hemispheres beside the model (the main trajectory's child computes them too), and with
 * hemispheres alone: the campaign's answer is the single job's, the hemispheres' block included. */
static void test_hemispheres(void **state)
{
    (void)state;
    long long hid = store_hemisphere();
    char src[2][96];
    snprintf(src[0], sizeof src[0], "\"model_id\":1,\"hemispheres\":[%lld]", hid);
    snprintf(src[1], sizeof src[1], "\"hemispheres\":[%lld]", hid);
    for (int k = 0; k < 2; k++) {
        int64_t single = submit_single(src[k]), camp = submit_campaign_from(src[k]);
        assert_int_equal(drain(), 1 + 3);
        json_t *s = stored_result(single), *c = stored_result(camp);
        static const char *const same[] = {"receivers", "grid", "contours", "alternatives", "sources", NULL};
        for (int m = 0; same[m]; m++) same_member(s, c, same[m]);
        if (k == 0) {
            same_member(s, c, "hemispheres");
            const json_t *d = json_object_get(json_object_get(c, "hemispheres"), "delta_model_minus_measured");
            printf("model minus measured under the track: SEL %+.2f dB\n", rec_metric(d, 0, "sel_dba"));
            assert_true(isfinite(rec_metric(d, 0, "sel_dba")));
        } else {
            assert_null(json_object_get(c, "hemispheres"));
            assert_int_equal(json_integer_value(json_object_get(c, "source_evaluations")), 0);
        }
        const json_t *d1 = json_object_get(json_array_get(json_object_get(c, "alternatives"), 1), "delta_receivers");
        printf("%s: 150 m higher SEL %+.2f dB under the track\n", k ? "hemisphere alone" : "model + hemisphere",
               rec_metric(d1, 0, "sel_dba"));
        assert_true(rec_metric(d1, 0, "sel_dba") < 0);
        json_decref(s);
        json_decref(c);
    }
}

static api_job_outcome run_failed(api_ctx *x, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)x, (void)c, (void)job;
    return api_job_fail(env, "the receivers ran out of %s", "patience");
}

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

static void test_failed_child_fails_parent(void **state)
{
    (void)state;
    int64_t camp = submit_campaign();
    db_job_row job = {0};
    assert_int_equal(api_job_claim(&ctx, conn(), OWNER, &job), 1);
    assert_true(job.parent_id == camp);
    atomic_int stop = 0;
    api_job_env env = {.owner = OWNER, .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run_with(&ctx, conn(), &job, &env, run_failed), API_JOB_FAILED);
    assert_true(env.ended_parent == camp);
    db_job_row p = {0};
    assert_int_equal(db_job_get(conn(), camp, &p), DB_OK);
    assert_string_equal(p.state, "failed");
    assert_non_null(strstr(p.error, "the receivers ran out of patience"));
    assert_null(p.result_json);
    kid_count k = {"cancelled", 0};
    assert_int_equal(db_job_children(conn(), camp, kid_cb, &k), DB_OK);
    assert_int_equal(k.n, 2);
    assert_int_equal(drain(), 0);
    db_job_clear(&job);
    db_job_clear(&p);
}

static void test_validation_and_default(void **state)
{
    (void)state;
    char b[4096], tr[512];
    request(b, sizeof b, ",\"campaign\":\"yes\"");
    expect_problem(b, 422, "campaign");
    request(b, sizeof b, ",\"campaign\":{\"group\":2}");
    expect_problem(b, 422, "campaign");
    request(b, sizeof b, ",\"campaign_child\":{\"trajectory\":1}");
    expect_problem(b, 422, NULL);
    level_pass(tr, sizeof tr, 150);
    snprintf(b, sizeof b, "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"campaign\":true}",
             tr);
    expect_problem(b, 422, "campaign");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"alternatives\":[],"
             "\"campaign\":true}",
             tr);
    expect_problem(b, 422, "campaign");
    /* without a campaign, a small request is answered at once, as before */
    int before = db_job_count(conn(), NULL);
    const char *extra[2] = {"", ",\"campaign\":false"};
    for (int k = 0; k < 2; k++) {
        request(b, sizeof b, extra[k]);
        api_response res;
        assert_int_equal(post(b, &res), 200);
        assert_int_equal(json_array_size(json_object_get(res.json, "alternatives")), 2);
        api_response_clear(&res);
    }
    assert_int_equal(db_job_count(conn(), NULL), before);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_campaign_equals_single_job),
        cmocka_unit_test(test_hemispheres),
        cmocka_unit_test(test_failed_child_fails_parent),
        cmocka_unit_test(test_validation_and_default),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
