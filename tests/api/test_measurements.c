/*
 * test_measurements.c — measurements as they exist (issue 14, first step)
 * stored as datasets, through the api dispatcher on a temporary store:
 * - the HART II baseline (tests/data/hart2, measured in the DNW) is stored
 *   as is: the answer, GET /datasets and GET /datasets/{id} count and give
 *   back 221 level observers, 2048 section-load samples and 46 vortices;
 * - every refusal of the new members is a 422 naming the field exactly,
 *   with its message; a source object and a condition without observers
 *   are accepted;
 * - a hemisphere made by the service's own /hemisphere (.hem), one cell
 *   blanked, imported by POST /hemispheres, becomes a levels dataset with
 *   one observer per cell with a value;
 * - /identify accepts the HART dataset and loads alone (kind_weights and
 *   harmonics validated, 422 naming the field); diagnose answers 422 with
 *   the clear message; a mixed dataset is read for identification with its
 *   time-history observers only, and compares.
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

#include "api/identify_core.h"
#include "api/request.h"
#include "api/validate.h"
#include "db/db.h"
#include "engine/effects.h"
#include "tests/support/store.h"

TS_STORE_FIXTURE(1)

static int call(const char *method, const char *path, const char *query, json_t *body, const char *raw, size_t len,
                const char *ct, api_response *res)
{
    api_request req = {0};
    req.method = method, req.path = path, req.query = query, req.raw_body = raw, req.raw_len = len,
    req.content_type = ct;
    char *text = NULL;
    if (body) {
        text = json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(17));
        req.raw_body = text, req.raw_len = strlen(text), req.content_type = "application/json";
    }
    memset(res, 0, sizeof *res);
    int rc = api_dispatch(&ctx, &req, res);
    free(text);
    json_decref(body);
    return rc;
}

static json_t *hart(void)
{
    json_error_t e;
    json_t *d = json_load_file("tests/data/hart2/bl-dataset.json", 0, &e);
    if (!d) fprintf(stderr, "tests/data/hart2/bl-dataset.json: %s\n", e.text);
    assert_non_null(d);
    return d;
}

static json_t *cond0(json_t *d) { return json_array_get(json_object_get(d, "conditions"), 0); }
static json_t *obs(json_t *d, size_t i) { return json_array_get(json_object_get(cond0(d), "observers"), i); }
static json_t *loads(json_t *d) { return json_object_get(cond0(d), "section_loads"); }

/* POST /datasets of d (stolen); the id, or 0 with the expected refusal checked. */
static long long post_dataset(json_t *d, int expect, const char *field, const char *detail)
{
    api_response res;
    call("POST", "/datasets", NULL, d, NULL, 0, NULL, &res);
    const char *f = json_string_value(json_object_get(res.json, "field"));
    const char *t = json_string_value(json_object_get(res.json, "detail"));
    if (res.status != expect || (field && (!f || strcmp(f, field))) || (detail && (!t || strcmp(t, detail))))
        printf("POST /datasets: %d field %s detail %s\n  expected %d %s: %s\n", res.status, f ? f : "-", t ? t : "-",
               expect, field ? field : "-", detail ? detail : "-");
    assert_int_equal(res.status, expect);
    if (field) assert_string_equal(f, field);
    if (detail) assert_string_equal(t, detail);
    long long id = expect == 201 ? json_integer_value(json_object_get(res.json, "id")) : 0;
    api_response_clear(&res);
    return id;
}

static json_t *get_json(const char *path, const char *query, int expect)
{
    api_response res;
    call("GET", path, query, NULL, NULL, 0, NULL, &res);
    assert_int_equal(res.status, expect);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static long long hart_id;

static void hart_stored(void **state)
{
    (void)state;
    api_response res;
    call("POST", "/datasets", NULL, hart(), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 201);
    json_t *j = res.json;
    hart_id = json_integer_value(json_object_get(j, "id"));
    assert_true(hart_id > 0);
    assert_int_equal(json_integer_value(json_object_get(j, "conditions")), 1);
    assert_int_equal(json_integer_value(json_object_get(j, "observers")), 221);
    assert_int_equal(json_integer_value(json_object_get(j, "level_observers")), 221);
    assert_int_equal(json_integer_value(json_object_get(j, "samples")), 0);
    assert_int_equal(json_integer_value(json_object_get(j, "section_load_samples")), 2048);
    assert_int_equal(json_integer_value(json_object_get(j, "vortices")), 46);
    api_response_clear(&res);

    char path[64];
    snprintf(path, sizeof path, "/datasets/%lld", hart_id);
    json_t *d = get_json(path, NULL, 200), *want = hart();
    json_object_set_new(want, "id", json_integer(hart_id));
    assert_true(json_equal(d, want)); /* the whole document back, with its id */
    assert_int_equal(json_array_size(json_object_get(cond0(d), "observers")), 221);
    assert_int_equal(json_array_size(json_object_get(loads(d), "cn_m2")), 2048);
    assert_int_equal(json_array_size(json_object_get(loads(d), "cm_m2")), 2048);
    assert_int_equal(json_array_size(json_object_get(cond0(d), "vortices")), 46);
    assert_true(fabs(json_number_value(json_object_get(json_object_get(obs(d, 0), "levels"), "bvispl_db")) - 87.33) <
                1e-9);
    json_decref(d);
    json_decref(want);

    json_t *l = get_json("/datasets", NULL, 200);
    json_t *row = NULL, *r;
    size_t i;
    json_array_foreach(json_object_get(l, "datasets"), i,
                       r) if (json_integer_value(json_object_get(r, "id")) == hart_id) row = r;
    assert_non_null(row);
    assert_int_equal(json_integer_value(json_object_get(row, "observers")), 221);
    assert_int_equal(json_integer_value(json_object_get(row, "level_observers")), 221);
    assert_int_equal(json_integer_value(json_object_get(row, "section_load_samples")), 2048);
    assert_int_equal(json_integer_value(json_object_get(row, "vortices")), 46);
    assert_int_equal(json_integer_value(json_object_get(row, "samples")), 0);
    assert_string_equal(json_string_value(json_object_get(row, "source")), "wind_tunnel");
    json_decref(l);
}

static json_t *levels(json_t *d, size_t i) { return json_object_get(obs(d, i), "levels"); }

static json_t *bands(int n, int nulls)
{
    json_t *b = json_array();
    for (int k = 0; k < n; k++) json_array_append_new(b, k < nulls ? json_null() : json_real(60 + k));
    return b;
}

static void level_refusals(void **state)
{
    (void)state;
    json_t *d;
    const char *f3 = "conditions[0].observers[3].levels.bands_db";
    d = hart(), json_object_set_new(levels(d, 3), "bands_db", bands(30, 0));
    post_dataset(d, 422, f3, "conditions[0].observers[3].levels.bands_db has 30 values; 31 are required");
    d = hart(), json_object_set_new(levels(d, 3), "bands_db", bands(31, 31));
    post_dataset(d, 422, f3, "conditions[0].observers[3].levels.bands_db has no value: every band is null");
    d = hart(), json_object_set_new(levels(d, 3), "bands_db", bands(31, 3));
    json_array_set_new(json_object_get(levels(d, 3), "bands_db"), 5, json_string("loud"));
    post_dataset(d, 422, f3, "conditions[0].observers[3].levels.bands_db[5] must be a level in [-50, 250] dB or null");
    d = hart(), json_object_set_new(levels(d, 3), "bands_db", json_string("60"));
    post_dataset(d, 422, f3,
                 "conditions[0].observers[3].levels.bands_db must be an array of 31 levels (null where not "
                 "measured)");
    d = hart(), json_object_set_new(obs(d, 3), "levels", json_pack("{s:f}", "sigma_db", 1.0));
    post_dataset(d, 422, "conditions[0].observers[3].levels",
                 "conditions[0].observers[3].levels has no metric: give at least one of bvispl_db, oaspl_db, lfspl_db, "
                 "dba, bands_db");
    d = hart(), json_object_set_new(obs(d, 3), "levels", json_object());
    post_dataset(d, 422, "conditions[0].observers[3].levels", NULL);
    d = hart(), json_object_set_new(obs(d, 3), "levels", json_array());
    post_dataset(d, 422, "conditions[0].observers[3].levels", "conditions[0].observers[3].levels must be an object");
    d = hart(), json_object_set_new(levels(d, 3), "bvispl_db", json_real(300));
    post_dataset(d, 422, "conditions[0].observers[3].levels.bvispl_db",
                 "conditions[0].observers[3].levels.bvispl_db = 300 is outside [-50, 250]");
    d = hart(), json_object_set_new(levels(d, 3), "dba", json_string("x"));
    post_dataset(d, 422, "conditions[0].observers[3].levels.dba",
                 "conditions[0].observers[3].levels.dba must be a number");
    d = hart(), json_object_set_new(levels(d, 3), "sigma_db", json_real(0));
    post_dataset(d, 422, "conditions[0].observers[3].levels.sigma_db",
                 "conditions[0].observers[3].levels.sigma_db must be above 0 dB");
    d = hart(), json_object_set_new(levels(d, 3), "epnl_db", json_real(90));
    post_dataset(d, 422, "conditions[0].observers[3].levels.epnl_db",
                 "unknown field conditions[0].observers[3].levels.epnl_db");
    /* a level observer's position is checked as any observer's */
    d = hart(), json_object_del(obs(d, 7), "z_m");
    post_dataset(d, 422, "conditions[0].observers[7].z_m", "conditions[0].observers[7].z_m is required");
    /* without levels an observer needs its time history, as before */
    d = hart(), json_object_del(obs(d, 2), "levels");
    post_dataset(d, 422, "conditions[0].observers[2].sample_rate_hz",
                 "conditions[0].observers[2].sample_rate_hz is required");
    /* the sample-rate and one-revolution rules apply to a time history beside levels */
    d = hart(), json_object_set_new(obs(d, 2), "pressure_pa", bands(20, 0));
    post_dataset(d, 422, "conditions[0].observers[2].sample_rate_hz",
                 "conditions[0].observers[2].sample_rate_hz is required");
    d = hart(), json_object_set_new(obs(d, 2), "pressure_pa", bands(20, 0));
    json_object_set_new(obs(d, 2), "sample_rate_hz", json_real(1000));
    post_dataset(d, 422, "conditions[0].observers[2].pressure_pa", NULL);
    /* levels with every metric and bands, sigma: accepted */
    d = hart();
    json_object_set_new(levels(d, 0), "bands_db", bands(31, 10));
    json_object_set_new(levels(d, 0), "dba", json_real(95));
    json_object_set_new(levels(d, 0), "sigma_db", json_real(0.5));
    json_object_set_new(obs(d, 1), "levels", json_pack("{s:o}", "bands_db", bands(31, 30)));
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
}

static void load_refusals(void **state)
{
    (void)state;
    json_t *d;
    const char *az = "conditions[0].section_loads.azimuth_deg";
    d = hart(), json_array_set_new(json_object_get(loads(d), "azimuth_deg"), 5, json_real(0.703125));
    post_dataset(d, 422, az, "conditions[0].section_loads.azimuth_deg[5] is not above the previous one");
    d = hart(), json_array_set_new(json_object_get(loads(d), "azimuth_deg"), 2047, json_real(360));
    post_dataset(d, 422, az, "conditions[0].section_loads.azimuth_deg[2047] must be an azimuth in [0, 360) degrees");
    d = hart(), json_array_set_new(json_object_get(loads(d), "azimuth_deg"), 0, json_real(-1));
    post_dataset(d, 422, az, "conditions[0].section_loads.azimuth_deg[0] must be an azimuth in [0, 360) degrees");
    d = hart();
    json_object_set_new(loads(d), "azimuth_deg", json_pack("[f,f,f]", 0.0, 90.0, 180.0));
    post_dataset(d, 422, az,
                 "conditions[0].section_loads.azimuth_deg must be an array of 4..16384 azimuths in degrees");
    d = hart(), json_array_remove(json_object_get(loads(d), "cn_m2"), 0);
    post_dataset(d, 422, "conditions[0].section_loads.cn_m2",
                 "conditions[0].section_loads.cn_m2 has 2047 values; azimuth_deg has 2048");
    d = hart(), json_array_append_new(json_object_get(loads(d), "cm_m2"), json_real(0));
    post_dataset(d, 422, "conditions[0].section_loads.cm_m2",
                 "conditions[0].section_loads.cm_m2 has 2049 values; azimuth_deg has 2048");
    d = hart(), json_array_set_new(json_object_get(loads(d), "cn_m2"), 9, json_null());
    post_dataset(d, 422, "conditions[0].section_loads.cn_m2",
                 "conditions[0].section_loads.cn_m2[9] must be a finite coefficient (|value| <= 100)");
    d = hart(), json_object_del(loads(d), "cn_m2");
    post_dataset(d, 422, "conditions[0].section_loads.cn_m2", "conditions[0].section_loads.cn_m2 is required");
    d = hart(), json_object_set_new(loads(d), "r_over_R", json_real(0));
    post_dataset(d, 422, "conditions[0].section_loads.r_over_R",
                 "conditions[0].section_loads.r_over_R must be in (0, 1]");
    d = hart(), json_object_set_new(loads(d), "r_over_R", json_real(1.2));
    post_dataset(d, 422, "conditions[0].section_loads.r_over_R",
                 "conditions[0].section_loads.r_over_R = 1.2 is outside [0, 1]");
    d = hart(), json_object_del(loads(d), "r_over_R");
    post_dataset(d, 422, "conditions[0].section_loads.r_over_R", "conditions[0].section_loads.r_over_R is required");
    d = hart(), json_object_set_new(loads(d), "sigma_cn_m2", json_real(0));
    post_dataset(d, 422, "conditions[0].section_loads.sigma_cn_m2",
                 "conditions[0].section_loads.sigma_cn_m2 must be above 0");
    d = hart(), json_object_set_new(loads(d), "psi_deg", json_array());
    post_dataset(d, 422, "conditions[0].section_loads.psi_deg", "unknown field conditions[0].section_loads.psi_deg");
    d = hart(), json_object_set_new(cond0(d), "section_loads", json_array());
    post_dataset(d, 422, "conditions[0].section_loads", "conditions[0].section_loads must be an object");
    /* with uncertainties and without cm_m2: accepted */
    d = hart();
    json_object_del(loads(d), "cm_m2");
    json_object_set_new(loads(d), "sigma_cn_m2", json_real(0.005));
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
}

static json_t *vortex(json_t *d, size_t i) { return json_array_get(json_object_get(cond0(d), "vortices"), i); }

static void vortex_refusals(void **state)
{
    (void)state;
    json_t *d;
    d = hart(), json_object_del(vortex(d, 2), "psi_ref_deg");
    post_dataset(d, 422, "conditions[0].vortices[2].psi_ref_deg", "conditions[0].vortices[2].psi_ref_deg is required");
    static const char *const xyz[] = {"x_m", "y_m", "z_m"};
    for (int k = 0; k < 3; k++) {
        char f[64], t[96];
        snprintf(f, sizeof f, "conditions[0].vortices[4].%s", xyz[k]);
        snprintf(t, sizeof t, "%s is required", f);
        d = hart(), json_object_del(vortex(d, 4), xyz[k]);
        post_dataset(d, 422, f, t);
    }
    d = hart(), json_object_set_new(vortex(d, 1), "side", json_string("upwind"));
    post_dataset(d, 422, "conditions[0].vortices[1].side",
                 "conditions[0].vortices[1].side must be \"advancing\" or \"retreating\"");
    d = hart(), json_object_set_new(vortex(d, 1), "core_radius_m", json_real(0));
    post_dataset(d, 422, "conditions[0].vortices[1].core_radius_m",
                 "conditions[0].vortices[1].core_radius_m must be above 0");
    d = hart(), json_object_set_new(vortex(d, 1), "age_deg", json_real(30));
    post_dataset(d, 422, "conditions[0].vortices[1].age_deg", "unknown field conditions[0].vortices[1].age_deg");
    d = hart(), json_object_set_new(vortex(d, 1), "label", json_string(""));
    post_dataset(d, 422, "conditions[0].vortices[1].label",
                 "conditions[0].vortices[1].label must be a string of 1..128 characters");
    d = hart(), json_array_set_new(json_object_get(cond0(d), "vortices"), 0, json_real(1));
    post_dataset(d, 422, "conditions[0].vortices[0]", "conditions[0].vortices[0] must be an object");
    d = hart(), json_object_set_new(cond0(d), "vortices", json_array());
    post_dataset(d, 422, "conditions[0].vortices", "conditions[0].vortices must be an array of 1..4096 vortices");
    /* a core radius and no side: accepted */
    d = hart();
    json_object_set_new(vortex(d, 1), "core_radius_m", json_real(0.02));
    json_object_del(vortex(d, 1), "side");
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
}

static void condition_and_source(void **state)
{
    (void)state;
    json_t *d;
    /* section loads or vortices alone make a condition */
    d = hart(), json_object_del(cond0(d), "observers"), json_object_del(cond0(d), "vortices");
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
    d = hart(), json_object_del(cond0(d), "observers"), json_object_del(cond0(d), "section_loads");
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
    /* nothing measured: the message of before */
    d = hart(), json_object_del(cond0(d), "observers"), json_object_del(cond0(d), "section_loads");
    json_object_del(cond0(d), "vortices");
    post_dataset(d, 422, "conditions[0].observers", "conditions[0].observers must be an array of 1..512 observers");
    d = hart(), json_object_set_new(cond0(d), "observers", json_array());
    post_dataset(d, 422, "conditions[0].observers", "conditions[0].observers must be an array of 1..512 observers");
    /* more than 512 observers when they hold levels only (a measured sphere has hundreds of cells) */
    d = hart();
    json_t *ob = json_object_get(cond0(d), "observers");
    for (int i = 0; i < 400; i++) {
        json_t *o = json_deep_copy(json_array_get(ob, (size_t)i % 221));
        char label[32];
        snprintf(label, sizeof label, "copy%d", i);
        json_object_set_new(o, "label", json_string(label));
        json_array_append_new(ob, o);
    }
    api_response res;
    call("POST", "/datasets", NULL, d, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 201);
    assert_int_equal(json_integer_value(json_object_get(res.json, "level_observers")), 621);
    api_response_clear(&res);
    /* a source object is the provenance, stored whole; its kind is the row's source */
    d = hart();
    json_object_set_new(d, "source",
                        json_pack("{s:s,s:s,s:s}", "kind", "wind_tunnel", "facility", "DNW-LLF", "cite",
                                  "van der Wall et al., AHS Forum 2003"));
    long long id = post_dataset(d, 201, NULL, NULL);
    char path[64];
    snprintf(path, sizeof path, "/datasets/%lld", id);
    json_t *g = get_json(path, NULL, 200);
    assert_string_equal(json_string_value(json_object_get(json_object_get(g, "source"), "facility")), "DNW-LLF");
    json_decref(g);
    json_t *l = get_json("/datasets", "limit=1", 200);
    json_t *row = json_array_get(json_object_get(l, "datasets"), 0);
    assert_int_equal(json_integer_value(json_object_get(row, "id")), id);
    assert_string_equal(json_string_value(json_object_get(row, "source")), "wind_tunnel");
    json_decref(l);
    d = hart(), json_object_set_new(d, "source", json_pack("{s:s}", "facility", "DNW-LLF"));
    assert_true(post_dataset(d, 201, NULL, NULL) > 0);
    d = hart(), json_object_set_new(d, "source", json_pack("{s:s}", "kind", "guess"));
    post_dataset(d, 422, "source.kind", "source.kind must be one of wind_tunnel, flight_test, synthetic, simulation");
    d = hart(), json_object_set_new(d, "source", json_string("guesswork"));
    post_dataset(d, 422, "source", "source must be one of wind_tunnel, flight_test, synthetic, simulation");
}

/* ---- a stored hemisphere as a levels dataset ---- */

static json_t *ols_rotor(void)
{
    return json_pack("{s:s,s:i,s:f,s:f,s:f,s:f,s:f}", "name", "OLS 1/7 scale", "blades", 2, "radius_m", 0.957,
                     "chord_m", 0.1039, "thickness_ratio", 0.0971, "twist_deg", -10.0, "root_cutout", 0.2);
}

static json_t *ols_condition(void)
{
    return json_pack("{s:f,s:f,s:f,s:f,s:f,s:f}", "mu", 0.164, "mach_hover", 0.62, "ct", 0.0054, "lambda", 0.0135,
                     "density_kg_m3", 1.225, "sound_speed_m_s", 340.3);
}

/* Replaces the levels of THETA theta in block PHIOBSAC = phi by -999 (no value). */
static char *blank_cell(const char *text, int phi, int theta)
{
    char key[48], row[16];
    snprintf(key, sizeof key, "PHIOBSAC = %d\n", phi);
    const char *p = strstr(text, key);
    assert_non_null(p);
    snprintf(row, sizeof row, "\n%d ", theta);
    const char *r = strstr(p + strlen(key) - 1, row);
    assert_non_null(r);
    r++;
    const char *end = strchr(r, '\n');
    size_t n = strlen(text);
    char *out = malloc(n + 400);
    assert_non_null(out);
    size_t k = (size_t)(r - text);
    memcpy(out, text, k);
    k += (size_t)sprintf(out + k, "%d", theta);
    for (int b = 0; b < 31; b++) k += (size_t)sprintf(out + k, " -999");
    strcpy(out + k, end);
    return out;
}

static void hemisphere_dataset(void **state)
{
    (void)state;
    api_response res;
    json_t *b = json_pack("{s:o,s:o,s:f,s:f,s:f,s:i,s:s,s:{s:f}}", "rotor", ols_rotor(), "condition", ols_condition(),
                          "radius_m", 30.48, "azimuth_step_deg", 10.0, "elevation_step_deg", 10.0, "samples", 128,
                          "format", "norah2-hem", "interchange", "radius_m", 30.48);
    call("POST", "/hemisphere", NULL, b, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    char *text = blank_cell(res.text, 0, 90); /* straight down: measured in every model sphere */
    api_response_clear(&res);
    call("POST", "/hemispheres", "name=made%20here", NULL, text, strlen(text), "text/plain", &res);
    free(text);
    assert_int_equal(res.status, 201);
    long long hid = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    char path[64];
    snprintf(path, sizeof path, "/hemispheres/%lld", hid);
    json_t *h = get_json(path, NULL, 200);
    json_t *lv = json_object_get(h, "levels_db");
    size_t cells = 0, with_value = 0;
    for (size_t i = 0; i < json_array_size(lv); i++)
        for (size_t j = 0; j < json_array_size(json_array_get(lv, i)); j++) {
            json_t *c = json_array_get(json_array_get(lv, i), j);
            int any = 0;
            for (size_t k = 0; k < json_array_size(c); k++) any |= json_is_number(json_array_get(c, k));
            cells++, with_value += any;
        }
    printf("hemisphere %lld: %zu cells, %zu with a value\n", hid, cells, with_value);
    assert_int_equal(cells, 19 * 19);
    assert_true(with_value < cells && with_value > 300);

    /* the condition the file carries; the rotor from the request */
    json_t *rq =
        json_pack("{s:I,s:o,s:s}", "hemisphere_id", (json_int_t)hid, "rotor", ols_rotor(), "name", "OLS sphere");
    call("POST", "/datasets", NULL, rq, NULL, 0, NULL, &res);
    if (res.status != 201) printf("%s\n", json_string_value(json_object_get(res.json, "detail")));
    assert_int_equal(res.status, 201);
    assert_int_equal(json_integer_value(json_object_get(res.json, "observers")), with_value);
    assert_int_equal(json_integer_value(json_object_get(res.json, "level_observers")), with_value);
    long long id = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    snprintf(path, sizeof path, "/datasets/%lld", id);
    json_t *d = get_json(path, NULL, 200);
    assert_string_equal(json_string_value(json_object_get(d, "name")), "OLS sphere");
    assert_int_equal(json_integer_value(json_object_get(json_object_get(d, "source"), "hemisphere_id")), hid);
    assert_true(fabs(json_number_value(json_object_get(json_object_get(cond0(d), "condition"), "ct")) - 0.0054) < 1e-9);
    /* each observer: a cell's direction at the file's radius, its 31 bands as stored */
    json_t *o;
    size_t i;
    int seen_blank = 0;
    json_array_foreach(json_object_get(cond0(d), "observers"), i, o)
    {
        double phi, theta;
        assert_int_equal(sscanf(json_string_value(json_object_get(o, "label")), "phi%lf_theta%lf", &phi, &theta), 2);
        seen_blank |= phi == 0 && theta == 90;
        assert_true(fabs(json_number_value(json_object_get(o, "radius_m")) - 30.48) < 1e-9);
        json_t *bd = json_object_get(json_object_get(o, "levels"), "bands_db");
        assert_int_equal(json_array_size(bd), 31);
        json_t *cell = json_array_get(json_array_get(lv, (size_t)lround((phi + 90) / 10)), (size_t)lround(theta / 10));
        for (size_t k = 0; k < 31; k++) {
            json_t *a = json_array_get(bd, k), *c = json_array_get(cell, k);
            assert_int_equal(json_is_null(a), !json_is_number(c));
            if (json_is_number(c)) assert_true(fabs(json_number_value(a) - json_number_value(c)) < 1e-9);
        }
        if (phi == 0 && theta == 90) /* straight down */
            assert_true(fabs(json_number_value(json_object_get(o, "elevation_deg")) - 90) < 1e-6);
    }
    assert_false(seen_blank); /* the blanked cell is skipped, not invented */
    json_decref(d);
    json_decref(h);

    /* the condition from the request, a label */
    rq = json_pack("{s:I,s:o,s:o,s:s}", "hemisphere_id", (json_int_t)hid, "rotor", ols_rotor(), "condition",
                   ols_condition(), "label", "cruise");
    assert_true(post_dataset(rq, 201, NULL, NULL) > 0);
    /* refusals */
    post_dataset(json_pack("{s:i,s:o}", "hemisphere_id", 999999, "rotor", ols_rotor()), 404, "hemisphere_id",
                 "no hemisphere 999999");
    char detail[128];
    snprintf(detail, sizeof detail, "rotor is required: hemisphere %lld carries no complete rotor", hid);
    post_dataset(json_pack("{s:I}", "hemisphere_id", (json_int_t)hid), 422, "rotor", detail);
    post_dataset(json_pack("{s:s,s:o}", "hemisphere_id", "1", "rotor", ols_rotor()), 422, "hemisphere_id",
                 "hemisphere_id must be an integer");
    post_dataset(
        json_pack("{s:I,s:o,s:{s:f}}", "hemisphere_id", (json_int_t)hid, "rotor", ols_rotor(), "condition", "mu", 0.1),
        422, "condition.mach_hover", "condition.mach_hover is required");
    post_dataset(json_pack("{s:I,s:o,s:i}", "hemisphere_id", (json_int_t)hid, "rotor", ols_rotor(), "label", 7), 422,
                 "label", "label must be a string of 1..128 characters");
    post_dataset(json_pack("{s:I,s:o,s:i}", "hemisphere_id", (json_int_t)hid, "rotor", ols_rotor(), "observers", 1),
                 422, "observers", "unknown field observers");
    /* a tiny file without a condition: the request must give one */
    static const char tiny[] = "POLDIST 60\nFREEFIELD 2\nTAMB 298.1\nRELHUM 70\nPAMB 101325\nNOVALUE -999\n"
                               "ACSPEED 80\nGAMM -6\nTHETAOBSAC 2\n0 90\nPHIOBSAC 2\n-90 0\nNFREQ 2\n1000 2000\n"
                               "PHIOBSAC = -90\n0 70.1 65.2\n90 -999 -999\nPHIOBSAC = 0\n0 72.5 66.0\n90 80.3 75.5\n";
    call("POST", "/hemispheres", NULL, NULL, tiny, sizeof tiny - 1, "text/plain", &res);
    assert_int_equal(res.status, 201);
    long long tid = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    snprintf(detail, sizeof detail, "condition is required: hemisphere %lld carries none", tid);
    post_dataset(json_pack("{s:I,s:o}", "hemisphere_id", (json_int_t)tid, "rotor", ols_rotor()), 422, "condition",
                 detail);
    rq = json_pack("{s:I,s:o,s:o}", "hemisphere_id", (json_int_t)tid, "rotor", ols_rotor(), "condition",
                   ols_condition());
    call("POST", "/datasets", NULL, rq, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 201);
    assert_int_equal(json_integer_value(json_object_get(res.json, "observers")), 3); /* 4 cells, one without a value */
    long long tds = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    snprintf(path, sizeof path, "/datasets/%lld", tds);
    d = get_json(path, NULL, 200);
    json_t *bd = json_object_get(json_object_get(obs(d, 2), "levels"), "bands_db"); /* PHI 0, THETA 90 */
    assert_true(fabs(json_number_value(json_array_get(bd, 20)) - 80.3) < 1e-9);     /* 1 kHz */
    assert_true(fabs(json_number_value(json_array_get(bd, 23)) - 75.5) < 1e-9);     /* 2 kHz */
    assert_true(json_is_null(json_array_get(bd, 0)) && json_is_null(json_array_get(bd, 30)));
    json_decref(d);
}

/* ---- identification, compare, diagnose ---- */

/* A model of a dataset's own rotor at the registry defaults, one point at
 * the given condition: compare and diagnose refuse a model of another rotor
 * (issue 19's rotor check), and the seeded models are the OLS's and the
 * Bell's. Stored directly, as api/seed.c stores the demo models. */
static long long defaults_model(long long dataset_id, const char *label, double mu, double mh, double ct, double lam)
{
    char err[256] = "";
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    int np = effects_param_count(), ne = effects_count();
    double *p = calloc((size_t)np, sizeof *p);
    unsigned char *eff = calloc((size_t)ne, 1);
    assert_true(p && eff);
    effects_defaults(p, eff);
    json_t *pj = api_params_json(p), *ej = api_effects_json(eff);
    db_point_row pt = {0,
                       0,
                       mu,
                       mh,
                       ct,
                       lam,
                       (char *)label,
                       json_dumps(pj, JSON_COMPACT | JSON_REAL_PRECISION(17)),
                       (char *)"{\"source\":\"registry defaults (test)\"}",
                       0};
    db_model_row m = {0};
    m.rotor_id = db_dataset_rotor(c, dataset_id);
    m.dataset_id = dataset_id;
    m.name = (char *)"registry defaults (test)";
    m.mode = (char *)"per_condition";
    m.effects_json = json_dumps(ej, JSON_COMPACT);
    m.report_json = (char *)"{}";
    long long id = db_model_put_points(c, &m, &pt, 1, err, sizeof err);
    if (id <= 0) fail_msg("model not stored: %s", err);
    free(pt.params_json), free(m.effects_json), free(p), free(eff);
    json_decref(pj), json_decref(ej);
    return id;
}

/* Identification takes levels, section loads and vortices without time
 * histories (issue 14); a job is queued for each. Compare and diagnose
 * work on the same kinds. */
static void identify_without_time_histories(void **state)
{
    (void)state;
    api_response res;
    call("POST", "/identify", NULL, json_pack("{s:I}", "dataset_id", (json_int_t)hart_id), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 202);
    api_response_clear(&res);
    char q[64], mpath[96];
    snprintf(q, sizeof q, "dataset=%lld", hart_id);
    long long hm = defaults_model(hart_id, "BL", 0.1508, 0.6387, 0.004574, 0.00408);
    /* compare: every kind side by side (a defaults model: only the shape of the answer is held) */
    snprintf(mpath, sizeof mpath, "/models/%lld/compare", hm);
    call("GET", mpath, q, NULL, NULL, 0, NULL, &res);
    if (res.status != 200) printf("compare: %s\n", json_string_value(json_object_get(res.json, "detail")));
    assert_int_equal(res.status, 200);
    json_t *cc = json_array_get(json_object_get(res.json, "conditions"), 0);
    json_t *lv = json_object_get(cc, "levels"), *pl = json_object_get(lv, "plane");
    assert_int_equal(json_array_size(json_object_get(lv, "observers")), 221);
    printf("  HART plane: on_plane %d, %.3f m below the hub, tilt %.2f deg, max deviation %.3f m\n",
           json_is_true(json_object_get(pl, "on_plane")),
           json_number_value(json_object_get(pl, "distance_below_hub_m")),
           json_number_value(json_object_get(pl, "tilt_from_tip_path_plane_deg")),
           json_number_value(json_object_get(pl, "max_deviation_m")));
    /* the microphones traverse one plane (the anchor's README: 2.215 m below the hub in the tunnel) */
    assert_true(json_is_true(json_object_get(pl, "on_plane")));
    assert_true(fabs(json_number_value(json_object_get(pl, "distance_below_hub_m")) - 2.215) < 0.01);
    json_t *sl = json_object_get(cc, "section_loads");
    assert_int_equal(json_array_size(json_object_get(sl, "model_cn_m2")), 2048);
    json_t *vx = json_object_get(cc, "vortices");
    assert_int_equal(json_array_size(json_object_get(vx, "centres")), 46);
    /* the age window of mu = 0.150751: 2 / mu rad */
    assert_true(fabs(json_number_value(json_object_get(vx, "age_window_deg")) - 2 / 0.150751 * 180 / M_PI) < 1e-6);
    size_t iv;
    json_t *cv;
    json_array_foreach(json_object_get(vx, "centres"), iv, cv)
    {
        double age = json_number_value(json_object_get(cv, "age_deg"));
        assert_true(age >= 0 && age <= json_number_value(json_object_get(vx, "age_window_deg")) + 1e-9);
    }
    api_response_clear(&res);
    /* diagnose screens the same residuals (api/diagnose_measure.c): one per level, per C_n M^2
     * sample and per vortex-centre coordinate; the ranking only (confirm=0) keeps this cheap */
    snprintf(mpath, sizeof mpath, "/models/%lld/diagnose", hm);
    char qd[96];
    snprintf(qd, sizeof qd, "%s&confirm=0", q);
    call("GET", mpath, qd, NULL, NULL, 0, NULL, &res);
    if (res.status != 200) printf("diagnose: %s\n", json_string_value(json_object_get(res.json, "detail")));
    assert_int_equal(res.status, 200);
    json_t *kinds = json_object_get(res.json, "kinds"); /* a dataset of these kinds only: the answer is theirs */
    /* the anchor's 221 microphones each give BVISPL, LFSPL and OASPL; 1024 x 2 C_n M^2 samples; 46 centres */
    printf("  diagnose residuals: %lld levels, %lld loads, %lld vortex coordinates\n",
           json_integer_value(json_object_get(json_object_get(kinds, "levels"), "residuals")),
           json_integer_value(json_object_get(json_object_get(kinds, "section_loads"), "residuals")),
           json_integer_value(json_object_get(json_object_get(kinds, "vortices"), "residuals")));
    assert_int_equal(json_integer_value(json_object_get(json_object_get(kinds, "levels"), "residuals")), 3 * 221);
    assert_int_equal(json_integer_value(json_object_get(json_object_get(kinds, "section_loads"), "residuals")), 2048);
    assert_int_equal(json_integer_value(json_object_get(json_object_get(kinds, "vortices"), "residuals")), 3 * 46);
    api_response_clear(&res);
    /* loads alone */
    json_t *d = hart();
    json_object_del(cond0(d), "observers"), json_object_del(cond0(d), "vortices");
    long long id = post_dataset(d, 201, NULL, NULL);
    call("POST", "/identify", NULL, json_pack("{s:I}", "dataset_id", (json_int_t)id), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 202);
    api_response_clear(&res);
    /* kind_weights: known kinds, non-negative numbers; harmonics: search or hold */
    struct {
        json_t *kw;
        const char *field, *detail;
    } bad[] = {
        {json_pack("{s:f}", "levels", -1.0), "kind_weights.levels",
         "kind_weights.levels must be a non-negative number"},
        {json_pack("{s:s}", "vortices", "x"), "kind_weights.vortices",
         "kind_weights.vortices must be a non-negative number"},
        {json_pack("{s:f}", "wakes", 1.0), "kind_weights.wakes", NULL},
        {json_pack("[f]", 1.0), "kind_weights", NULL},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        call("POST", "/identify", NULL, json_pack("{s:I,s:o}", "dataset_id", (json_int_t)id, "kind_weights", bad[k].kw),
             NULL, 0, NULL, &res);
        assert_int_equal(res.status, 422);
        assert_string_equal(json_string_value(json_object_get(res.json, "field")), bad[k].field);
        if (bad[k].detail) assert_string_equal(json_string_value(json_object_get(res.json, "detail")), bad[k].detail);
        api_response_clear(&res);
    }
    call("POST", "/identify", NULL, json_pack("{s:I,s:s}", "dataset_id", (json_int_t)id, "harmonics", "solve"), NULL, 0,
         NULL, &res);
    assert_int_equal(res.status, 422);
    assert_string_equal(json_string_value(json_object_get(res.json, "field")), "harmonics");
    api_response_clear(&res);
    call("POST", "/identify", NULL,
         json_pack("{s:I,s:{s:f,s:f,s:f,s:f},s:s}", "dataset_id", (json_int_t)id, "kind_weights", "levels", 1.0,
                   "section_loads", 2.0, "vortices", 0.0, "pressure", 1.0, "harmonics", "hold"),
         NULL, 0, NULL, &res);
    assert_int_equal(res.status, 202);
    api_response_clear(&res);
}

/* The OLS rotor's synthetic revolution of tests/api/cases/datasets_ok.json plus a level observer and loads. */
static void mixed_uses_time_histories(void **state)
{
    (void)state;
    json_error_t e;
    json_t *c = json_load_file("tests/api/cases/datasets_ok.json", 0, &e);
    assert_non_null(c);
    json_t *d = json_deep_copy(json_object_get(json_object_get(c, "request"), "body"));
    json_decref(c);
    json_t *ob = json_object_get(cond0(d), "observers");
    size_t nth = json_array_size(ob);
    json_array_insert_new(ob, 0,
                          json_pack("{s:s,s:f,s:f,s:f,s:{s:f,s:f}}", "label", "plane1", "x_m", 0.5, "y_m", 1.0, "z_m",
                                    -2.0, "levels", "bvispl_db", 101.5, "sigma_db", 1.0));
    json_object_set_new(cond0(d), "section_loads",
                        json_pack("{s:f,s:[f,f,f,f],s:[f,f,f,f]}", "r_over_R", 0.87, "azimuth_deg", 0.0, 90.0, 180.0,
                                  270.0, "cn_m2", 0.1, 0.12, 0.09, 0.11));
    json_t *keep = json_deep_copy(d);
    api_response res;
    call("POST", "/datasets", NULL, d, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 201);
    assert_int_equal(json_integer_value(json_object_get(res.json, "observers")), nth + 1);
    assert_int_equal(json_integer_value(json_object_get(res.json, "level_observers")), 1);
    assert_int_equal(json_integer_value(json_object_get(res.json, "section_load_samples")), 4);
    long long id = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    /* read for identification: the time-history observers only, in order */
    api_rotor rot;
    api_response r2 = {0};
    assert_int_equal(api_rotor_parse(json_object_get(keep, "rotor"), "rotor", &rot, &r2), 0);
    identify_cond ic = {0};
    char field[64] = "", msg[256] = "";
    assert_int_equal(identify_cond_read(&ic, cond0(keep), &rot, NULL, 0, field, sizeof field, msg, sizeof msg), 0);
    assert_int_equal(ic.nobs, (int)nth);
    assert_string_equal(ic.olabel[0], json_string_value(json_object_get(obs(keep, 1), "label")));
    identify_cond_free(&ic);
    api_rotor_free(&rot);
    json_decref(keep);
    /* submitted, and compared on its time histories */
    call("POST", "/identify", NULL, json_pack("{s:I}", "dataset_id", (json_int_t)id), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 202);
    api_response_clear(&res);
    char q[64];
    snprintf(q, sizeof q, "dataset=%lld", id);
    char mpath[96];
    snprintf(mpath, sizeof mpath, "/models/%lld/compare", defaults_model(id, "c", 0.164, 0.62, 0.0054, 0.0135));
    call("GET", mpath, q, NULL, NULL, 0, NULL, &res);
    if (res.status != 200) printf("compare: %s\n", json_string_value(json_object_get(res.json, "detail")));
    assert_int_equal(res.status, 200);
    /* the level observer and the loads beside the time histories */
    json_t *mc = json_array_get(json_object_get(res.json, "measurements"), 0);
    assert_int_equal(json_array_size(json_object_get(json_object_get(mc, "levels"), "observers")), 1);
    assert_int_equal(json_array_size(json_object_get(json_object_get(mc, "section_loads"), "measured_cn_m2")), 4);
    api_response_clear(&res);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hart_stored),
        cmocka_unit_test(level_refusals),
        cmocka_unit_test(load_refusals),
        cmocka_unit_test(vortex_refusals),
        cmocka_unit_test(condition_and_source),
        cmocka_unit_test(hemisphere_dataset),
        cmocka_unit_test(identify_without_time_histories),
        cmocka_unit_test(mixed_uses_time_histories),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
