/* test_plugins.c — an effect plug-in (tests/plugins/pitch_dissimilarity.c,
 * the README's examples/effects/pitch_dissimilarity.c) loaded from a folder
 * by real processes, and the whole "add the missing effect" loop through
 * HTTP:
 *   - measurements made by the offline `frame --effects-dir` with blade 1
 *     pitched 0.5 deg above the other (plus noise);
 *   - a frame-server WITHOUT the plug-in identifies a model and diagnose
 *     reports the error unexplained (beyond the noise, in the
 *     non-blade-passage harmonics, no candidate significant);
 *   - restarted WITH it (--effects-dir): GET /effects lists it with its file,
 *     version and the sha256 of the file (against sha256sum), diagnose ranks
 *     it first, and the re-identification with it brings the error to the
 *     noise floor; the model records the plug-in (file, version, hash);
 *   - a plug-in whose hook reports an error: the job fails with its message;
 *   - restarted without the plug-in: the model that needs it is a 409 naming
 *     the effect and the plug-in; those that do not (identified without it,
 *     or with it loaded but off) still answer;
 *   - a folder with a plug-in of another ABI: the server refuses to start,
 *     naming the file;
 *   - a plug-in whose blade hook refuses a value of its input
 *     (tests/plugins/refusing_input.c): /timehistory answers a 422 problem
 *     with the hook's message, /identify's job fails with it, and the server
 *     keeps answering (the same request with the input at 0 is a 200). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "tests/support/harness.h"

static th_server srv;
static char dir_on[64], dir_bad[64];
static const char *args_off[] = {"--workers", "1", NULL};
static const char *args_on[] = {"--workers", "1", "--effects-dir", dir_on, NULL};

static json_t *req(const char *method, const char *path, const char *body, long *status)
{
    const char *h[] = {"Content-Type: application/json", NULL};
    th_response r;
    if (th_request(&srv, method, path, body, body ? strlen(body) : 0, h, &r) != 0) return NULL;
    *status = r.status;
    json_t *j = json_loads(r.body, 0, NULL);
    th_response_free(&r);
    return j;
}

static double noise(unsigned *s)
{
    double u1 = (rand_r(s) + 1.0) / (RAND_MAX + 2.0), u2 = (rand_r(s) + 1.0) / (RAND_MAX + 2.0);
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

static void plugin_dir(char *out, const char *const *names)
{
    snprintf(out, 64, "/tmp/frame-plugins-XXXXXX");
    assert_non_null(mkdtemp(out));
    for (; *names; names++) {
        char cmd[1024];
        snprintf(cmd, sizeof cmd, "cp %s/plugins/%s %s/", th_build(), *names, out);
        assert_int_equal(system(cmd), 0);
    }
}

#define TH_RQ                                                                                                     \
    "{\"rotor\":{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971," \
    "\"twist_deg\":-10,\"root_cutout\":0.2},\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,"       \
    "\"lambda\":0.0135},\"samples\":256,\"effects\":{\"pitch_dissimilarity\":true},"                              \
    "\"params\":{\"gamma0\":1.1,\"pitch_dissimilarity.dtheta_deg\":0.5},\"observers\":["                          \
    "{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25},{\"azimuth_deg\":120,\"elevation_deg\":35,"      \
    "\"radius_m\":3.25},{\"azimuth_deg\":240,\"elevation_deg\":35,\"radius_m\":3.25},{\"azimuth_deg\":20,"        \
    "\"elevation_deg\":30,\"radius_m\":3.25},{\"azimuth_deg\":90,\"elevation_deg\":-30,\"radius_m\":3.25},"       \
    "{\"azimuth_deg\":300,\"elevation_deg\":-45,\"radius_m\":3.25}]}"

/* The measurements, made by the offline CLI with the plug-in on, stored. */
static long make_dataset(void)
{
    char cmd[512], *out = NULL;
    snprintf(cmd, sizeof cmd, "%s/frame --effects-dir %s timehistory", th_build(), dir_on);
    assert_int_equal(th_run(cmd, TH_RQ, &out), 0);
    json_t *th = json_loads(out, 0, NULL);
    free(out);
    assert_non_null(th);
    json_t *in = json_loads(TH_RQ, 0, NULL);
    json_t *obs = json_array();
    unsigned seed = 11;
    size_t i;
    json_t *o;
    json_array_foreach(json_object_get(th, "observers"), i, o)
    {
        json_t *p = json_array();
        size_t k;
        json_t *v;
        json_array_foreach(json_object_get(o, "pressure_pa"), k, v)
            json_array_append_new(p, json_real(json_number_value(v) + 0.05 * noise(&seed)));
        char lab[24];
        snprintf(lab, sizeof lab, "m%zu", i + 1);
        json_array_append_new(
            obs,
            json_pack("{s:s,s:O,s:O,s:O,s:O,s:o,s:f}", "label", lab, "azimuth_deg", json_object_get(o, "azimuth_deg"),
                      "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m", json_object_get(o, "radius_m"),
                      "sample_rate_hz", json_object_get(th, "sample_rate_hz"), "pressure_pa", p, "noise_pa", 0.05));
    }
    assert_int_equal(json_array_size(obs), 6);
    json_t *ds =
        json_pack("{s:s,s:s,s:O,s:[{s:s,s:O,s:s,s:o}]}", "name", "hidden pitch dissimilarity", "source", "simulation",
                  "rotor", json_object_get(in, "rotor"), "conditions", "label", "baseline", "condition",
                  json_object_get(in, "condition"), "phase_reference", "once_per_rev", "observers", obs);
    char *s = json_dumps(ds, JSON_COMPACT);
    long st;
    json_t *r = req("POST", "/datasets", s, &st);
    assert_int_equal(st, 201);
    long id = (long)json_integer_value(json_object_get(r, "id"));
    free(s);
    json_decref(r);
    json_decref(ds);
    json_decref(in);
    json_decref(th);
    return id;
}

/* Submits an identification and waits for its end: the job document. */
static json_t *run_job(const char *body)
{
    long st;
    json_t *j = req("POST", "/identify", body, &st);
    assert_int_equal(st, 202);
    long id = (long)json_integer_value(json_object_get(j, "job_id"));
    json_decref(j);
    char path[64];
    snprintf(path, sizeof path, "/jobs/%ld", id);
    for (int t = 0; t < 3000; t++) {
        j = req("GET", path, NULL, &st);
        const char *s = json_string_value(json_object_get(j, "state"));
        if (s && strcmp(s, "queued") && strcmp(s, "running")) return j;
        json_decref(j);
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    fail_msg("job %ld did not finish", id);
    return NULL;
}

static long identify(const char *body)
{
    json_t *j = run_job(body);
    assert_string_equal(json_string_value(json_object_get(j, "state")), "succeeded");
    long mid = (long)json_integer_value(json_object_get(j, "model_id"));
    json_decref(j);
    return mid;
}

static const json_t *find_effect(const json_t *list, const char *name)
{
    size_t i;
    json_t *e;
    json_array_foreach(list, i, e) if (strcmp(json_string_value(json_object_get(e, "name")), name) == 0) return e;
    return NULL;
}

static void test_refused_start(void **state)
{
    (void)state;
    char cmd[512], *out = NULL;
    snprintf(cmd, sizeof cmd, "%s/frame-server --port 0 --db %s/x.db --effects-dir %s 2>&1", th_build(), dir_bad,
             dir_bad);
    int rc = th_run(cmd, NULL, &out);
    printf("  exit %d: %s", rc, out);
    assert_int_equal(rc, 2);
    assert_non_null(strstr(out, "wrong_abi.so: built against effect plug-in ABI 3, this frame speaks ABI 2"));
    free(out);
}

static void test_loop(void **state)
{
    (void)state;
    long st;
    char body[1024], path[160];
    /* 1. without the plug-in: the dataset, a model, diagnose finds nothing that explains it */
    long ds = make_dataset();
    json_t *eff = req("GET", "/effects", NULL, &st);
    assert_null(find_effect(json_object_get(eff, "effects"), "pitch_dissimilarity"));
    json_decref(eff);
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"search\":[\"gamma0\"],\"swarm\":{\"particles\":12,\"iterations\":10,"
             "\"stall_generations\":5},\"name\":\"baseline\"}",
             ds);
    long m1 = identify(body);
    snprintf(path, sizeof path, "/models/%ld/diagnose?dataset=%ld", m1, ds);
    json_t *dx = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *u = json_object_get(dx, "unexplained");
    printf("  without the plug-in: unexplained %s (share %.3f)\n", json_string_value(json_object_get(u, "band")),
           json_number_value(json_object_get(u, "share")));
    assert_true(json_is_true(json_object_get(u, "beyond_noise")));
    assert_string_equal(json_string_value(json_object_get(u, "band")), "non_blade_passage");
    json_t *c = json_object_get(dx, "candidates");
    for (size_t i = 0; i < json_array_size(c); i++)
        assert_false(json_is_true(json_object_get(json_array_get(c, i), "significant")));
    json_decref(dx);

    /* 2. with it: listed with its origin, ranked first, the error falls to the noise floor */
    assert_int_equal(th_server_kill9_restart(&srv, args_on), 0);
    eff = req("GET", "/effects", NULL, &st);
    const json_t *pe = find_effect(json_object_get(eff, "effects"), "pitch_dissimilarity");
    assert_non_null(pe);
    const json_t *origin = json_object_get(pe, "origin");
    char cmd[256], *out = NULL;
    snprintf(cmd, sizeof cmd, "sha256sum %s/pitch_dissimilarity.so", dir_on);
    assert_int_equal(th_run(cmd, NULL, &out), 0);
    printf("  GET /effects origin: %s %s %s\n", json_string_value(json_object_get(origin, "file")),
           json_string_value(json_object_get(origin, "version")), json_string_value(json_object_get(origin, "sha256")));
    assert_string_equal(json_string_value(json_object_get(origin, "file")), "pitch_dissimilarity.so");
    assert_string_equal(json_string_value(json_object_get(origin, "version")), "1.0.0");
    assert_memory_equal(json_string_value(json_object_get(origin, "sha256")), out, 64);
    char sha[65];
    memcpy(sha, out, 64);
    sha[64] = 0;
    free(out);
    assert_null(json_object_get(find_effect(json_object_get(eff, "effects"), "bvi"), "origin"));
    json_decref(eff);
    dx = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    c = json_object_get(dx, "candidates");
    json_t *c0 = json_array_get(c, 0);
    double sug = json_number_value(json_object_get(json_object_get(json_object_get(c0, "evidence"), "suggested_params"),
                                                   "pitch_dissimilarity.dtheta_deg"));
    printf("  with it: first candidate %s (significant %d), suggested dtheta %.3f deg (truth 0.5)\n",
           json_string_value(json_object_get(c0, "effect")), json_is_true(json_object_get(c0, "significant")), sug);
    assert_string_equal(json_string_value(json_object_get(c0, "effect")), "pitch_dissimilarity");
    assert_true(json_is_true(json_object_get(c0, "significant")));
    json_decref(dx);
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"parent_model_id\":%ld,\"effects\":{\"pitch_dissimilarity\":true},"
             "\"search\":[\"gamma0\",\"pitch_dissimilarity.dtheta_deg\"],\"swarm\":{\"particles\":12,"
             "\"iterations\":10,\"stall_generations\":5},\"name\":\"with pitch_dissimilarity\"}",
             ds, m1);
    long m2 = identify(body);
    snprintf(path, sizeof path, "/models/%ld/compare?dataset=%ld", m1, ds);
    json_t *cmp = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    double floor = json_number_value(json_object_get(cmp, "noise_floor"));
    json_decref(cmp);
    snprintf(path, sizeof path, "/models/%ld/history", m2);
    json_t *h = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *v = json_object_get(h, "versions");
    assert_int_equal(json_array_size(v), 2);
    double e2 = json_number_value(json_object_get(json_array_get(v, 0), "error"));
    double e1 = json_number_value(json_object_get(json_array_get(v, 1), "error"));
    printf("  history: %.4g -> %.4g Pa (noise floor %.4g)\n", e1, e2, floor);
    assert_true(e2 <= 0.5 * e1 && e2 <= 1.5 * floor);
    json_decref(h);
    /* the model records the plug-in it was identified with */
    snprintf(path, sizeof path, "/models/%ld", m2);
    json_t *m = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_t *rec = json_array_get(json_object_get(json_object_get(m, "report"), "plugins"), 0);
    if (!rec) printf("  model: %s\n", json_dumps(m, JSON_COMPACT));
    assert_non_null(rec);
    assert_string_equal(json_string_value(json_object_get(rec, "effect")), "pitch_dissimilarity");
    assert_string_equal(json_string_value(json_object_get(rec, "file")), "pitch_dissimilarity.so");
    assert_string_equal(json_string_value(json_object_get(rec, "sha256")), sha);
    json_decref(m);

    /* a model identified with the plug-in loaded but its effect off (it needs nothing of it) */
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"effects\":{\"pitch_dissimilarity\":false},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":4,\"iterations\":2},\"name\":\"effect off\"}",
             ds);
    long m3 = identify(body);

    /* 3. a hook that reports an error: the job fails with its message */
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"effects\":{\"failing_hook\":true},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":4,\"iterations\":2}}",
             ds);
    json_t *job = run_job(body);
    const char *jerr = json_string_value(json_object_get(job, "error"));
    printf("  failing hook: %s: %s\n", json_string_value(json_object_get(job, "state")), jerr ? jerr : "(none)");
    assert_string_equal(json_string_value(json_object_get(job, "state")), "failed");
    assert_non_null(jerr);
    assert_non_null(strstr(jerr, "effect failing_hook (plug-in failing_hook.so) add_loads hook: the test hook always"));
    json_decref(job);

    /* 4. without the plug-in again: the model that needs it is a clear 409, the other one answers */
    assert_int_equal(th_server_kill9_restart(&srv, args_off), 0);
    snprintf(path, sizeof path, "/models/%ld/diagnose?dataset=%ld", m2, ds);
    json_t *p = req("GET", path, NULL, &st);
    const char *detail = json_string_value(json_object_get(p, "detail"));
    printf("  %ld: %s\n", st, detail ? detail : "(none)");
    assert_int_equal(st, 409);
    assert_non_null(strstr(detail, "effect pitch_dissimilarity of plug-in pitch_dissimilarity.so (version 1.0.0"));
    assert_non_null(strstr(detail, sha));
    json_decref(p);
    snprintf(body, sizeof body,
             "{\"model_id\":%ld,\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
             "\"samples\":64,\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25}]}",
             m2);
    p = req("POST", "/timehistory", body, &st);
    assert_int_equal(st, 409);
    assert_string_equal(json_string_value(json_object_get(p, "field")), "model.effects.pitch_dissimilarity");
    json_decref(p);
    snprintf(path, sizeof path, "/models/%ld/diagnose?dataset=%ld", m1, ds);
    p = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_decref(p);
    /* the model that had the effect off: its stored pitch_dissimilarity.dtheta_deg is not needed */
    snprintf(body, sizeof body,
             "{\"model_id\":%ld,\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135},"
             "\"samples\":64,\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25}]}",
             m3);
    p = req("POST", "/timehistory", body, &st);
    if (st != 200) printf("  model %ld: %ld %s\n", m3, st, json_string_value(json_object_get(p, "detail")));
    assert_int_equal(st, 200);
    json_decref(p);
    snprintf(path, sizeof path, "/models/%ld/diagnose?dataset=%ld", m3, ds);
    p = req("GET", path, NULL, &st);
    assert_int_equal(st, 200);
    json_decref(p);
}

/* A hook refusing its input's value, through HTTP: a problem, a failed job with the message, no crash. */
static void test_refusing_hook(void **state)
{
    (void)state;
    static char dir_ref[64];
    static const char *const ref[] = {"refusing_input.so", NULL};
    plugin_dir(dir_ref, ref);
    const char *args_ref[] = {"--workers", "1", "--effects-dir", dir_ref, NULL};
    assert_int_equal(th_server_kill9_restart(&srv, args_ref), 0);
#define REF_RQ(fail)                                                                                                   \
    "{\"rotor\":{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971,"      \
    "\"twist_deg\":-10,\"root_cutout\":0.2},\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,"            \
    "\"lambda\":0.0135,\"inputs\":{\"refusing_input.fail\":" fail "}},\"samples\":64,\"effects\":{\"refusing_input\":" \
    "true},\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":0,\"radius_m\":3.25}]}"
    long st = 0;
    th_response raw;
    const char *h[] = {"Content-Type: application/json", NULL};
    const char *bad = REF_RQ("1");
    assert_int_equal(th_request(&srv, "POST", "/timehistory", bad, strlen(bad), h, &raw), 0);
    printf("  /timehistory, hook refusing: %ld %s\n", raw.status, raw.body ? raw.body : "(empty)");
    assert_int_equal(raw.status, 422);
    json_t *p = json_loads(raw.body, 0, NULL);
    th_response_free(&raw);
    assert_non_null(p);
    const char *detail = json_string_value(json_object_get(p, "detail"));
    assert_non_null(detail);
    assert_non_null(strstr(detail, "refusing_input.fail = 1: this condition is refused by the test hook"));
    json_decref(p);
    /* the server is alive and the same effect answers when its input does not ask for the refusal */
    json_t *ok = req("POST", "/timehistory", REF_RQ("0"), &st);
    assert_int_equal(st, 200);
    /* a dataset measured at the refused condition: its identification fails with the hook's message */
    json_t *o = json_array_get(json_object_get(ok, "observers"), 0);
    json_t *in = json_loads(REF_RQ("1"), 0, NULL);
    json_t *ds = json_pack("{s:s,s:s,s:O,s:[{s:s,s:O,s:s,s:[{s:s,s:f,s:f,s:f,s:O,s:O,s:f}]}]}", "name", "refused",
                           "source", "simulation", "rotor", json_object_get(in, "rotor"), "conditions", "label", "c1",
                           "condition", json_object_get(in, "condition"), "phase_reference", "once_per_rev",
                           "observers", "label", "m1", "azimuth_deg", 180.0, "elevation_deg", 0.0, "radius_m", 3.25,
                           "sample_rate_hz", json_object_get(ok, "sample_rate_hz"), "pressure_pa",
                           json_object_get(o, "pressure_pa"), "noise_pa", 0.05);
    assert_non_null(ds);
    char *s = json_dumps(ds, JSON_COMPACT);
    json_t *r = req("POST", "/datasets", s, &st);
    if (st != 201) printf("  /datasets %ld: %s\n", st, r ? json_dumps(r, 0) : "");
    assert_int_equal(st, 201);
    long id = (long)json_integer_value(json_object_get(r, "id"));
    free(s);
    json_decref(r);
    json_decref(ds);
    json_decref(in);
    json_decref(ok);
    char body[512];
    snprintf(body, sizeof body,
             "{\"dataset_id\":%ld,\"effects\":{\"refusing_input\":true},\"search\":[\"gamma0\"],"
             "\"swarm\":{\"particles\":4,\"iterations\":2}}",
             id);
    json_t *job = run_job(body);
    const char *jerr = json_string_value(json_object_get(job, "error"));
    printf("  identify, hook refusing: %s: %s\n", json_string_value(json_object_get(job, "state")),
           jerr ? jerr : "(none)");
    assert_string_equal(json_string_value(json_object_get(job, "state")), "failed");
    assert_non_null(jerr);
    assert_non_null(strstr(jerr, "refusing_input.fail = 1: this condition is refused by the test hook"));
    json_decref(job);
    json_t *hl = req("GET", "/health", NULL, &st);
    assert_int_equal(st, 200);
    json_decref(hl);
#undef REF_RQ
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir_ref);
    assert_int_equal(system(cmd), 0);
}

static int setup(void **state)
{
    (void)state;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    static const char *const on[] = {"pitch_dissimilarity.so", "failing_hook.so", NULL};
    static const char *const bad[] = {"pitch_dissimilarity.so", "wrong_abi.so", NULL};
    plugin_dir(dir_on, on);
    plugin_dir(dir_bad, bad);
    return th_server_start(&srv, args_off);
}

static int teardown(void **state)
{
    (void)state;
    int rc = th_server_stop(&srv);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf %s %s", dir_on, dir_bad);
    if (system(cmd) != 0) rc = -1;
    curl_global_cleanup();
    return rc;
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_refused_start), cmocka_unit_test(test_loop),
                                       cmocka_unit_test(test_refusing_hook)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
