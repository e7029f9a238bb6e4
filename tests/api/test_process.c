/* test_process.c — POST /process validation and the job runner end to end on
 * a store: a synthetic flyover (tests/engine/flyover_sim.h) as a CONTRACT.md
 * request, run as a job, giving a flight_test dataset that the dataset
 * validator (the one POST /datasets and /identify use) accepts. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/datasets.h"
#include "tests/support/store.h"
#include "api/process.h"
#include "api/identify.h"
#include "tests/engine/flyover_sim.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

static json_t *array_of(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

/* A 206B-like pass: 40 m/s at 120 m over two microphones, 5 kHz. */
static json_t *flyover_request_seeded(uint64_t seed_offset)
{
    sim_params s = sim_default();
    s.x_start = -330;
    s.x_end = 330;
    s.fs = 5000;
    double T = (s.x_end - s.x_start) / s.speed;
    int nt = (int)(T * 4) + 1;
    double *t = malloc(sizeof(double) * (size_t)nt * 4), *x = t + nt, *y = x + nt, *z = y + nt;
    for (int i = 0; i < nt; i++) {
        double p[3];
        t[i] = 0.25 * i;
        sim_source(&s, t[i], p);
        x[i] = p[0];
        y[i] = p[1];
        z[i] = p[2];
    }
    json_t *req = json_pack("{s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f,s:f,s:f},s:i,s:{s:f,s:f},s:f,s:f,s:f,s:i,"
                            "s:{s:o,s:o,s:o,s:o},s:{s:f,s:f},s:{s:f},s:[]}",
                            "name", "206B run A", "rotor", "name", "206B", "blades", 2, "radius_m", 5.08, "chord_m",
                            0.33, "thickness_ratio", 0.12, "twist_deg", -10.0, "root_cutout", 0.2, "flat_plate_area_m2",
                            1.1, "cd0", 0.008, "blades", 2, "ambient", "sound_speed_m_s", s.a0, "density_kg_m3", 1.225,
                            "main_rotor_hz", s.f_main, "tail_rotor_hz", s.f_main * s.tail_ratio, "hemisphere_radius_m",
                            s.rref, "bin_deg", 5, "tracking", "time_s", array_of(t, nt), "x_m", array_of(x, nt), "y_m",
                            array_of(y, nt), "z_m", array_of(z, nt), "attitude", "tpp_pitch_deg", s.pitch_deg,
                            "tpp_roll_deg", 0.0, "flight", "mass_kg", 1300.0, "microphones");
    free(t);
    const double mics[2][3] = {{0, 0, 1.2}, {10, -100, 1.2}};
    double t0 = 1.5;
    int n = (int)((T - 1.0 - t0) * s.fs);
    double *p = malloc(sizeof(double) * (size_t)n);
    for (int m = 0; m < 2; m++) {
        sim_record(&s, mics[m], t0, n, (uint64_t)m + 1 + seed_offset, p);
        json_array_append_new(json_object_get(req, "microphones"),
                              json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:o}", "label", m ? "m2" : "m1", "x_m", mics[m][0],
                                        "y_m", mics[m][1], "z_m", mics[m][2], "sample_rate_hz", s.fs, "start_time_s",
                                        t0, "pressure_pa", array_of(p, n)));
    }
    free(p);
    return req;
}

static json_t *flyover_request(void) { return flyover_request_seeded(0); }

static json_t *request;

static void expect_field(json_t *body, const char *field)
{
    api_response res = {0};
    int st = api_process_validate(body, &res);
    const char *f = json_string_value(json_object_get(res.json, "field"));
    if (st != 422 || !f || strcmp(f, field))
        fail_msg("want 422 on %s, got %d on %s (%s)", field, st, f ? f : "-",
                 json_string_value(json_object_get(res.json, "detail")));
    api_response_clear(&res);
}

static void test_validate(void **state)
{
    (void)state;
    if (!request) request = flyover_request();
    api_response res = {0};
    assert_int_equal(api_process_validate(request, &res), 0);
    api_response_clear(&res);
    json_t *b = json_deep_copy(request);
    json_object_del(b, "tracking");
    expect_field(b, "tracking");
    json_decref(b);
    b = json_deep_copy(request);
    json_array_set_new(json_object_get(json_object_get(b, "tracking"), "time_s"), 3, json_real(0.1));
    expect_field(b, "tracking.time_s");
    json_decref(b);
    b = json_deep_copy(request);
    json_object_set_new(json_array_get(json_object_get(b, "microphones"), 1), "wav_base64", json_string("UklGRg=="));
    expect_field(b, "microphones[1].wav_base64");
    json_decref(b);
    b = json_deep_copy(request);
    json_object_del(b, "flight");
    expect_field(b, "flight.mass_kg");
    json_decref(b);
    b = json_deep_copy(request);
    json_object_set_new(json_object_get(b, "ambient"), "sound_speed_m_s", json_real(-3));
    expect_field(b, "ambient.sound_speed_m_s");
    json_decref(b);
    b = json_deep_copy(request);
    json_object_set_new(b, "samples", json_integer(1000));
    expect_field(b, "samples");
    json_decref(b);
    b = json_deep_copy(request);
    json_array_set_new(json_object_get(json_array_get(json_object_get(b, "microphones"), 0), "pressure_pa"), 7,
                       json_string("x"));
    expect_field(b, "microphones[0].pressure_pa");
    json_decref(b);
}

static void test_run_job(void **state)
{
    (void)state;
    if (!request) request = flyover_request();
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    char *body = json_dumps(request, JSON_COMPACT);
    int64_t id = db_job_create(c, "process", body, NULL, NULL, NULL, err, sizeof err);
    free(body);
    assert_true(id > 0);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "test:1:0", 60, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:0", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_process_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("job %s: %s", row.state, row.error ? row.error : "");
    /* issue 19: the progress counter is the per cent of the runs processed (was 1000), and a
     * processing job, which minimises nothing, shows no error figure (was best_error 0) */
    json_t *view = api_job_json(&row);
    printf("   job figures: iteration %lld, best_error %s, phase %s\n", (long long)row.iteration,
           json_object_get(view, "best_error") ? "shown" : "absent", json_string_value(json_object_get(view, "phase")));
    assert_true(row.iteration >= 0 && row.iteration <= 100);
    assert_null(json_object_get(view, "best_error"));
    json_decref(view);
    json_t *res = json_loads(row.result_json, 0, NULL);
    int64_t did = json_integer_value(json_object_get(res, "dataset_id"));
    assert_true(did > 0);
    assert_int_equal(row.dataset_id, did);
    int nobs = (int)json_integer_value(json_object_get(res, "observers"));
    printf("   dataset %lld: %d virtual observers, mean period %.5f s, attitude %s\n", (long long)did, nobs,
           json_real_value(json_object_get(res, "mean_period_s")), json_string_value(json_object_get(res, "attitude")));
    assert_true(nobs >= 10);
    assert_int_equal(json_array_size(json_object_get(res, "quality")), (size_t)nobs);
    char *ds = NULL;
    assert_int_equal(db_dataset_get(c, did, &ds), 0);
    json_t *doc = json_loads(ds, 0, NULL);
    free(ds);
    assert_string_equal(json_string_value(json_object_get(doc, "source")), "flight_test");
    api_rotor rot;
    dataset_summary sum;
    api_response vr = {0};
    assert_int_equal(api_dataset_validate(doc, &rot, &sum, &vr), 0);
    api_rotor_free(&rot);
    assert_int_equal(sum.observers, nobs);
    json_t *o0 = json_array_get(json_object_get(json_array_get(json_object_get(doc, "conditions"), 0), "observers"), 0);
    assert_int_equal(json_array_size(json_object_get(o0, "pressure_pa")), 1024);
    assert_true(json_real_value(json_object_get(o0, "noise_pa")) > 0);
    json_t *cond = json_object_get(json_array_get(json_object_get(doc, "conditions"), 0), "condition");
    double mh = json_real_value(json_object_get(cond, "mach_hover"));
    assert_true(fabs(mh - 2 * M_PI * 6.53 * 5.08 / 340.3) < 0.01 * mh);
    json_decref(doc);
    json_decref(res);
    db_job_clear(&row);

    /* the processed dataset goes straight into identification */
    char idreq[256];
    snprintf(idreq, sizeof idreq,
             "{\"dataset_id\":%lld,\"effects\":{\"bvi\":false},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":4,\"iterations\":1,\"refine\":false},\"samples\":256}",
             (long long)did);
    int64_t jid = db_job_create(c, "identify", idreq, NULL, NULL, NULL, err, sizeof err);
    assert_true(jid > 0);
    assert_true(db_job_claim(c, "test:1:0", 60, &row) == jid);
    assert_int_equal(api_identify_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, jid, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("identify job %s: %s", row.state, row.error ? row.error : "");
    assert_true(row.model_id > 0);
    printf("   identified model %lld from the processed dataset\n", (long long)row.model_id);
    db_job_clear(&row);
}

/* Repeated runs of one condition (Figs. 5.16-5.18): the same pass flown again
 * (another noise realisation); each direction's between-run standard
 * deviation is reported, and noise_pa is at least it. */
static void test_repeats(void **state)
{
    (void)state;
    json_t *req = flyover_request_seeded(0), *again = flyover_request_seeded(100);
    json_object_set_new(req, "repeats",
                        json_pack("[{s:O,s:O}]", "tracking", json_object_get(again, "tracking"), "microphones",
                                  json_object_get(again, "microphones")));
    json_decref(again);
    api_response vr = {0};
    assert_int_equal(api_process_validate(req, &vr), 0);
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    char *body = json_dumps(req, JSON_COMPACT);
    json_decref(req);
    int64_t id = db_job_create(c, "process", body, NULL, NULL, NULL, err, sizeof err);
    free(body);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "test:1:0", 60, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:0", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_process_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    assert_string_equal(row.state, "succeeded");
    json_t *res = json_loads(row.result_json, 0, NULL);
    size_t i;
    json_t *q;
    int matched = 0;
    double worst = 0;
    json_array_foreach(json_object_get(res, "quality"), i, q)
    {
        if (json_integer_value(json_object_get(q, "runs")) < 2) continue;
        matched++;
        double b = json_number_value(json_object_get(q, "between_runs_pa")),
               nz = json_number_value(json_object_get(q, "noise_pa"));
        assert_true(b > 0);
        assert_true(nz >= b - 1e-12);
        worst = fmax(worst, json_number_value(json_object_get(q, "bvispl_between_runs_db")));
    }
    printf("   %d of %zu directions matched in both runs; largest BVISPL spread between runs %.2f dB\n", matched,
           json_array_size(json_object_get(res, "quality")), worst);
    assert_true(matched >= 10);
    assert_true(worst < 1.0); /* the same pass with another noise realisation: small spread */
    json_decref(res);
    db_job_clear(&row);
}

int main(void)
{
    /* FRAME_EXAMPLE_OUT=examples/flyover.json writes the request of these tests (the README's /process
     * example) and exits */
    const char *example = getenv("FRAME_EXAMPLE_OUT");
    if (example) {
        json_t *req = flyover_request();
        int rc = json_dump_file(req, example, JSON_COMPACT | JSON_REAL_PRECISION(7));
        json_decref(req);
        return rc ? 1 : 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_validate),
        cmocka_unit_test(test_run_job),
        cmocka_unit_test(test_repeats),
    };
    int rc = cmocka_run_group_tests(tests, setup, teardown);
    json_decref(request);
    return rc;
}
