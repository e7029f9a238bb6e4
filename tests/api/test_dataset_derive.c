/*
 * test_dataset_derive.c — POST /datasets {"from_dataset", "as_levels"} (issue 17): a levels dataset derived from a
 * stored dataset's time histories, through the api dispatcher on a temporary store.
 *
 * One observer holds a revolution with a single tone of 2 Pa at rotor harmonic 28 (982 Hz), and beside it a tail-rotor
 * revolution (tail period T / 4.4) with a tone of 1 Pa at its harmonic 6 (926 Hz). Expected, independently of the
 * engine's routines: each tone's level 20 lg(A / sqrt 2 / 20 uPa), the two added as energies (lines at different
 * frequencies), dBA with the IEC 61672-1 closed-form A-weighting written out here, the 1 kHz band (891 - 1122 Hz) holds
 * both and every other band is null (no line). A second observer with only the main tone and noise_pa 0.01 Pa: its
 * band is kept (far above the noise). Refusals: an unknown level kind (422 naming as_levels[1]), a missing dataset
 * (404), a dataset without time histories (422 naming from_dataset). keep_pressure keeps the records.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(0)

#define NS 512 /* main revolution */
#define NT 64  /* tail revolution */

static const double R = 0.957, MH = 0.62, A0 = 340.3, TAIL_RATIO = 4.4;

/* IEC 61672-1 A-weighting (Annex E closed form), dB */
static double a_weight_db(double f)
{
    double f2 = f * f, c1 = 20.598997 * 20.598997, c2 = 107.65265 * 107.65265, c3 = 737.86223 * 737.86223,
           c4 = 12194.217 * 12194.217;
    double ra = c4 * f2 * f2 / ((f2 + c1) * sqrt((f2 + c2) * (f2 + c3)) * (f2 + c4));
    return 20 * log10(ra) + 2.00;
}

static double tone_db(double amp) { return 20 * log10(amp / sqrt(2) / 20e-6); }

static int call(const char *method, const char *path, json_t *body, api_response *res)
{
    api_request req = {.method = method, .path = path, .body = body, .content_type = "application/json"};
    char id[32] = "";
    const char *slash = strrchr(path, '/');
    if (slash && slash != path) snprintf(id, sizeof id, "%s", slash + 1), req.id = id;
    memset(res, 0, sizeof *res);
    api_dispatch(&ctx, &req, res);
    json_decref(body);
    return res->status;
}

static json_t *tone(int n, int h, double amp)
{
    json_t *a = json_array();
    for (int k = 0; k < n; k++) json_array_append_new(a, json_real(amp * cos(2 * M_PI * h * k / n + 0.3)));
    return a;
}

static int64_t store_source(void)
{
    const double T = 2 * M_PI * R / (MH * A0);
    json_t *o1 = json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:{s:o,s:f}}", "label", "a", "azimuth_deg", 30.0, "elevation_deg",
                           40.0, "radius_m", 3.0, "sample_rate_hz", NS / T, "pressure_pa", tone(NS, 28, 2.0),
                           "tail_rotor", "pressure_pa", tone(NT, 6, 1.0), "sample_rate_hz", NT / (T / TAIL_RATIO));
    json_t *o2 =
        json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:f}", "label", "b", "azimuth_deg", 90.0, "elevation_deg", 20.0, "radius_m",
                  3.0, "sample_rate_hz", NS / T, "pressure_pa", tone(NS, 28, 2.0), "noise_pa", 0.01);
    json_t *d = json_pack("{s:s,s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:[{s:s,s:{s:f,s:f,s:f,s:f,s:f},s:[o,o]}]}", "name",
                          "two tones", "source", "synthetic", "rotor", "name", "OLS", "blades", 2, "radius_m", R,
                          "chord_m", 0.1039, "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2,
                          "conditions", "label", "c", "condition", "mu", 0.164, "mach_hover", MH, "ct", 0.0054,
                          "lambda", 0.0135, "sound_speed_m_s", A0, "observers", o1, o2);
    assert_non_null(d);
    api_response res;
    if (call("POST", "/datasets", d, &res) != 201)
        fail_msg("POST /datasets %d: %s", res.status, json_string_value(json_object_get(res.json, "detail")));
    int64_t id = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    return id;
}

static json_t *derive(int64_t from, json_t *kinds, int keep, int want, const char *field)
{
    api_response res;
    json_t *b = json_pack("{s:I,s:o}", "from_dataset", (json_int_t)from, "as_levels", kinds);
    if (keep) json_object_set_new(b, "keep_pressure", json_true());
    int st = call("POST", "/datasets", b, &res);
    if (st != want)
        fail_msg("derive %d (want %d): %s", st, want, json_string_value(json_object_get(res.json, "detail")));
    if (field) assert_string_equal(json_string_value(json_object_get(res.json, "field")), field);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static json_t *get_dataset(int64_t id)
{
    char path[48];
    snprintf(path, sizeof path, "/datasets/%lld", (long long)id);
    api_response res;
    assert_int_equal(call("GET", path, NULL, &res), 200);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static void levels_of_two_tones(void **state)
{
    (void)state;
    const double T = 2 * M_PI * R / (MH * A0), f1 = 28 / T, f2 = 6 * TAIL_RATIO / T;
    int64_t src = store_source();
    json_t *a = derive(src, json_pack("[s,s,s]", "oaspl_db", "dba", "bands_db"), 0, 201, NULL);
    int64_t lid = json_integer_value(json_object_get(a, "id"));
    assert_int_equal(json_integer_value(json_object_get(a, "level_observers")), 2);
    json_decref(a);
    json_t *d = get_dataset(lid),
           *obs = json_object_get(json_array_get(json_object_get(d, "conditions"), 0), "observers");
    json_t *o1 = json_array_get(obs, 0), *o2 = json_array_get(obs, 1);
    /* the records are gone, the levels there */
    assert_null(json_object_get(o1, "pressure_pa"));
    assert_null(json_object_get(o1, "tail_rotor"));
    json_t *L1 = json_object_get(o1, "levels"), *L2 = json_object_get(o2, "levels");
    double l1 = tone_db(2.0), l2 = tone_db(1.0), both = 10 * log10(pow(10, l1 / 10) + pow(10, l2 / 10));
    double both_a = 10 * log10(pow(10, (l1 + a_weight_db(f1)) / 10) + pow(10, (l2 + a_weight_db(f2)) / 10));
    double oaspl = json_number_value(json_object_get(L1, "oaspl_db")),
           dba = json_number_value(json_object_get(L1, "dba"));
    printf(
        "  main %.1f Hz + tail %.1f Hz: OASPL %.3f dB (expected %.3f), dBA %.3f (expected %.3f); main only: %.3f dBA "
        "(expected %.3f)\n",
        f1, f2, oaspl, both, dba, both_a, json_number_value(json_object_get(L2, "dba")), l1 + a_weight_db(f1));
    assert_true(fabs(oaspl - both) < 0.01);
    assert_true(fabs(dba - both_a) < 0.02);
    assert_true(fabs(json_number_value(json_object_get(L2, "oaspl_db")) - l1) < 0.01);
    assert_true(fabs(json_number_value(json_object_get(L2, "dba")) - (l1 + a_weight_db(f1))) < 0.02);
    /* bands: both tones in the 1 kHz band (index 20), every other band null */
    json_t *b1 = json_object_get(L1, "bands_db"), *b2 = json_object_get(L2, "bands_db");
    assert_int_equal(json_array_size(b1), 31);
    for (int k = 0; k < 31; k++) {
        if (k == 20) continue;
        assert_true(json_is_null(json_array_get(b1, (size_t)k)));
        assert_true(json_is_null(json_array_get(b2, (size_t)k)));
    }
    assert_true(fabs(json_number_value(json_array_get(b1, 20)) - both) < 0.01);
    assert_true(fabs(json_number_value(json_array_get(b2, 20)) - l1) < 0.01);
    /* the provenance */
    json_t *from = json_object_get(json_object_get(d, "source"), "derived_from");
    assert_int_equal(json_integer_value(json_object_get(from, "dataset_id")), src);
    assert_string_equal(json_string_value(json_object_get(json_object_get(d, "source"), "kind")), "synthetic");
    json_decref(d);
    /* keep_pressure: records and levels side by side */
    a = derive(src, json_pack("[s]", "dba"), 1, 201, NULL);
    d = get_dataset(json_integer_value(json_object_get(a, "id")));
    json_decref(a);
    o1 = json_array_get(json_object_get(json_array_get(json_object_get(d, "conditions"), 0), "observers"), 0);
    assert_int_equal(json_array_size(json_object_get(o1, "pressure_pa")), NS);
    assert_non_null(json_object_get(json_object_get(o1, "levels"), "dba"));
    assert_null(json_object_get(json_object_get(o1, "levels"), "bands_db"));
    json_decref(d);
    /* refusals */
    json_decref(derive(src, json_pack("[s,s]", "dba", "loudness"), 0, 422, "as_levels[1]"));
    json_decref(derive(src + 100, json_pack("[s]", "dba"), 0, 404, "from_dataset"));
    json_decref(derive(lid, json_pack("[s]", "dba"), 0, 422, "from_dataset"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(levels_of_two_tones)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
