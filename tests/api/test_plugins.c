/* test_plugins.c — effect plug-ins (engine/effect_plugin.h, api/plugins.c)
 * in process: the SHA-256 a model records (FIPS 180-4 test vectors), the
 * refusals (another ABI, a name taken by a built-in effect or by an earlier
 * plug-in: each message naming the file(s); nothing of a refused plug-in
 * joins the registry, also when only its second effect is bad), a plug-in
 * built by a later header of the same ABI (larger frame_effect) taken, a hook that reports an error (the request is a
 * problem carrying the hook's message, no crash), and what the README's
 * plug-in does to the sound: a two-bladed rotor radiates only multiples of
 * 2/rev until one blade's pitch differs, then 1/rev appears, and the added
 * sound is linear in the pitch offset (loads linear in it, FW-H linear in
 * the loads). The same through a real frame-server: tests/server/test_plugins.c. */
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
#include <unistd.h>

#include "api/plugins.h"
#include "engine/effects.h"
#include "tests/support/harness.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(0)

static json_t *call(const char *method, const char *path, json_t *body, long *status)
{
    api_request req = {.method = method, .path = path, .body = body, .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    *status = res.status;
    json_t *j = res.json ? json_incref(res.json) : NULL;
    api_response_clear(&res);
    return j;
}

/* A folder under /tmp holding copies of the named plug-ins of BUILD/plugins. */
static void plugin_dir(char *out, size_t n, const char *const *names)
{
    snprintf(out, n, "/tmp/frame-plugins-XXXXXX");
    assert_non_null(mkdtemp(out));
    for (; *names; names++) {
        char cmd[1024];
        snprintf(cmd, sizeof cmd, "cp %s/plugins/%s %s/", th_build(), *names, out);
        assert_int_equal(system(cmd), 0);
    }
}

static void rm_dir(const char *d)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf %s", d);
    assert_int_equal(system(cmd), 0);
}

static void sha_of(const char *bytes, size_t len, size_t repeat, char hex[65])
{
    char path[] = "/tmp/frame-sha-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "wb");
    for (size_t i = 0; i < repeat; i++) assert_int_equal(fwrite(bytes, 1, len, f), len);
    fclose(f);
    assert_int_equal(api_sha256_file(path, hex), 0);
    unlink(path);
}

static void test_sha256_vectors(void **state)
{
    (void)state;
    char hex[65];
    sha_of("", 0, 0, hex); /* FIPS 180-4 examples */
    assert_string_equal(hex, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    sha_of("abc", 3, 1, hex);
    assert_string_equal(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    sha_of("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq", 56, 1, hex); /* two blocks of padding */
    assert_string_equal(hex, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    sha_of("aaaaaaaaaa", 10, 100000, hex); /* one million 'a' */
    assert_string_equal(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

static void test_refusals(void **state)
{
    (void)state;
    int n0 = effects_count(), p0 = effects_param_count();
    char d[64], err[1024];
    static const char *const abi[] = {"wrong_abi.so", NULL};
    plugin_dir(d, sizeof d, abi);
    assert_int_equal(api_plugins_load(d, err, sizeof err), -1);
    printf("  %s\n", err);
    assert_non_null(strstr(err, "wrong_abi.so:"));
    assert_non_null(strstr(err, "ABI 2"));
    assert_non_null(strstr(err, "ABI 1"));
    rm_dir(d);

    static const char *const builtin[] = {"bvi_again.so", NULL};
    plugin_dir(d, sizeof d, builtin);
    assert_int_equal(api_plugins_load(d, err, sizeof err), -1);
    printf("  %s\n", err);
    assert_non_null(strstr(err, "bvi_again.so:"));
    assert_non_null(strstr(err, "built-in effect bvi"));
    rm_dir(d);
    assert_int_equal(effects_count(), n0); /* nothing of a refused plug-in is registered */
    assert_int_equal(effects_param_count(), p0);

    /* the second of two plug-ins claiming one name: the first stays, the message names both files */
    static const char *const twice[] = {"pitch_dissimilarity.so", "pitch_dissimilarity_copy.so", NULL};
    plugin_dir(d, sizeof d, twice);
    assert_int_equal(api_plugins_load(d, err, sizeof err), -1);
    printf("  %s\n", err);
    assert_non_null(strstr(err, "pitch_dissimilarity_copy.so:"));
    assert_non_null(strstr(err, "plug-in pitch_dissimilarity.so"));
    rm_dir(d);
    assert_int_equal(effects_count(), n0 + 1);
    assert_int_equal(effects_param_count(), p0 + 1);
    assert_true(effects_find("pitch_dissimilarity") >= n0);
    assert_int_equal(api_plugins_load("/nonexistent/effects", err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/effects"));

    /* a plug-in is taken whole or not at all */
    static const char *const half[] = {"half_bad.so", NULL};
    plugin_dir(d, sizeof d, half);
    assert_int_equal(api_plugins_load(d, err, sizeof err), -1);
    printf("  %s\n", err);
    assert_non_null(strstr(err, "half_bad.so: effect tail_rotor collides with the built-in effect tail_rotor"));
    assert_int_equal(effects_find("half_good"), -1);
    rm_dir(d);
    /* a later header of the same ABI (a larger frame_effect, fields appended) is taken */
    static const char *const newer[] = {"newer_size.so", NULL};
    plugin_dir(d, sizeof d, newer);
    assert_int_equal(api_plugins_load(d, err, sizeof err), 0);
    rm_dir(d);
    assert_true(effects_find("newer_size") >= n0);
    assert_true(effects_param_index("newer_size.gain") >= p0);

    static const char *const failing[] = {"failing_hook.so", NULL};
    plugin_dir(d, sizeof d, failing);
    assert_int_equal(api_plugins_load(d, err, sizeof err), 0);
    rm_dir(d);
    assert_int_equal(api_plugins_count(), 3);
}

#define TH_REQUEST                                                                                                \
    "{\"rotor\":{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971," \
    "\"twist_deg\":-10,\"root_cutout\":0.2},\"condition\":{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,"       \
    "\"lambda\":0.0135},\"samples\":256,\"observers\":[{\"azimuth_deg\":150,\"elevation_deg\":30,"                \
    "\"radius_m\":3.25}]"

/* The observer's pressure with pitch_dissimilarity on at dtheta degrees. */
static void pressure(double dtheta, double *p, int n)
{
    char body[2048];
    snprintf(body, sizeof body,
             TH_REQUEST
             ",\"effects\":{\"pitch_dissimilarity\":true},\"params\":{\"pitch_dissimilarity.dtheta_deg\":%g}}",
             dtheta);
    long st;
    json_t *rq = json_loads(body, 0, NULL), *r = call("POST", "/timehistory", rq, &st);
    assert_int_equal(st, 200);
    json_t *pa = json_object_get(json_array_get(json_object_get(r, "observers"), 0), "pressure_pa");
    assert_int_equal(json_array_size(pa), n);
    for (int i = 0; i < n; i++) p[i] = json_number_value(json_array_get(pa, i));
    json_decref(r);
    json_decref(rq);
}

/* |harmonic k| of one revolution of n samples. */
static double harmonic(const double *p, int n, int k)
{
    double c = 0, s = 0;
    for (int i = 0; i < n; i++) c += p[i] * cos(2 * M_PI * k * i / n), s += p[i] * sin(2 * M_PI * k * i / n);
    return 2 * hypot(c, s) / n;
}

static void test_pitch_dissimilarity_sound(void **state)
{
    (void)state;
    enum { N = 256 };
    double p0[N], p1[N], p2[N], d1[N], d2[N];
    pressure(0.0, p0, N);
    pressure(1.0, p1, N);
    pressure(2.0, p2, N);
    double a0 = harmonic(p0, N, 1), a1 = harmonic(p1, N, 1), b2 = harmonic(p0, N, 2);
    for (int i = 0; i < N; i++) d1[i] = p1[i] - p0[i], d2[i] = p2[i] - p0[i];
    double num = 0, den = 0;
    for (int i = 0; i < N; i++) num += (d2[i] - 2 * d1[i]) * (d2[i] - 2 * d1[i]), den += d2[i] * d2[i];
    printf("  1/rev: %.3g Pa symmetric, %.3g Pa with 1 deg on blade 1 (2/rev %.3g Pa); nonlinearity %.2g\n", a0, a1, b2,
           sqrt(num / den));
    assert_true(a0 < 1e-6 * b2);         /* two alike blades: no 1/rev */
    assert_true(a1 > 1e-3 * b2);         /* one blade pitched: 1/rev */
    assert_true(sqrt(num / den) < 1e-6); /* linear in dtheta */
}

static void test_failing_hook(void **state)
{
    (void)state;
    long st;
    json_t *rq = json_loads(TH_REQUEST ",\"effects\":{\"failing_hook\":true}}", 0, NULL);
    json_t *r = call("POST", "/timehistory", rq, &st);
    const char *detail = json_string_value(json_object_get(r, "detail"));
    printf("  %ld: %s\n", st, detail ? detail : "(none)");
    assert_int_equal(st, 422);
    assert_non_null(detail);
    assert_non_null(strstr(detail, "effect failing_hook (plug-in failing_hook.so)"));
    assert_non_null(strstr(detail, "the test hook always fails (mu 0.164)"));
    json_decref(r);
    json_decref(rq);
    /* GET /effects: the plug-in's origin */
    r = call("GET", "/effects", NULL, &st);
    assert_int_equal(st, 200);
    size_t i;
    json_t *e, *o = NULL;
    json_array_foreach(json_object_get(r, "effects"), i,
                       e) if (strcmp(json_string_value(json_object_get(e, "name")), "failing_hook") == 0) o =
        json_object_get(e, "origin");
    assert_non_null(o);
    assert_string_equal(json_string_value(json_object_get(o, "file")), "failing_hook.so");
    assert_int_equal(strlen(json_string_value(json_object_get(o, "sha256"))), 64);
    json_decref(r);
}

/* ABI 1 and ABI 2 plug-ins side by side: the ABI 1 descriptor (smaller size)
 * is taken with none of the stage hooks; the ABI 2 one's circulation hook runs
 * through the host's trampoline (gain 2 doubles the bvi pressure: linear in
 * Gamma at fixed geometry) and its input joins the input vector. */
static void test_abi_versions(void **state)
{
    (void)state;
    int n0 = effects_count(), i0 = effects_input_count();
    char d[64], err[1024];
    static const char *const two[] = {"abi1_effect.so", "stage_hooks.so", NULL};
    plugin_dir(d, sizeof d, two);
    if (api_plugins_load(d, err, sizeof err)) fail_msg("%s", err);
    rm_dir(d);
    int a = effects_find("abi1_effect"), b = effects_find("stage_hooks");
    assert_true(a >= n0 && b >= n0);
    const effects_hooks *ha = effects_get(a)->hooks, *hb = effects_get(b)->hooks;
    assert_non_null(ha->add_loads);
    assert_true(!ha->blade && !ha->circulation && !ha->wake && !ha->core && !ha->source);
    assert_int_equal(effects_get(a)->ninputs, 0);
    assert_non_null(hb->circulation);
    assert_true(!hb->add_loads && !hb->blade);
    assert_int_equal(effects_input_count(), i0 + 1);
    assert_int_equal(effects_input_owner(effects_input_index("stage_hooks.offset_deg")), b);
    enum { N = 256 };
    double p[3][N];
    for (int k = 0; k < 3; k++) {
        char body[2048];
        snprintf(body, sizeof body,
                 TH_REQUEST ",\"effects\":{\"thickness\":false,\"loading\":false,\"stage_hooks\":%s},"
                            "\"params\":{\"stage_hooks.gain\":%g}}",
                 k ? "true" : "false", k == 2 ? 2.0 : 1.0);
        long st;
        json_t *rq = json_loads(body, 0, NULL), *r = call("POST", "/timehistory", rq, &st);
        if (st != 200) fail_msg("%ld: %s", st, json_string_value(json_object_get(r, "detail")));
        json_t *pa = json_object_get(json_array_get(json_object_get(r, "observers"), 0), "pressure_pa");
        assert_int_equal(json_array_size(pa), N);
        for (int i = 0; i < N; i++) p[k][i] = json_number_value(json_array_get(pa, i));
        json_decref(r);
        json_decref(rq);
    }
    double m = 0, d1 = 0, d2 = 0;
    for (int i = 0; i < N; i++) {
        m = fmax(m, fabs(p[0][i]));
        d1 = fmax(d1, fabs(p[1][i] - p[0][i]));
        d2 = fmax(d2, fabs(p[2][i] - 2 * p[0][i]));
    }
    printf(
        "  stage_hooks (ABI 2) circulation x2: bvi peak %.4g Pa, |p(gain 1) - p(off)| %.2g, |p(gain 2) - 2 p| %.2g\n",
        m, d1, d2);
    assert_true(m > 0.1);
    assert_true(d1 < 1e-9 * m && d2 < 1e-6 * m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sha256_vectors),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_pitch_dissimilarity_sound),
        cmocka_unit_test(test_failing_hook),
        cmocka_unit_test(test_abi_versions),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
