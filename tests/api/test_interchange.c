/*
 * test_interchange.c — the hemisphere interchange formats (issue 9) through
 * the api dispatcher, on a store in a temporary folder:
 * - the ART angle mapping at its anchors (nose, straight down, advancing
 *   side in the plane) and as a round trip;
 * - the AAM file as ncdump -h (netcdf-bin) shows it: classic format, the
 *   variable order, names, types, dimensions and units of formats.md;
 * - export -> POST /hemispheres -> GET gives back the levels libnetcdf reads
 *   from the file (f4) and the .hem text's (0.1 dB), and the metadata;
 * - the NORAH2 table equals the AAM sphere on their common cells;
 * - the band sum of the one-third-octave levels equals /hemisphere's
 *   narrowband OASPL (bands-csv on the evaluated grid, and the AAM sphere at
 *   the ART cells that are evaluated directions) within 0.1 dB;
 * - the stored sphere resampled on FRAME's grid (api_hemisphere_band_grid),
 *   absorption removed, agrees with the OASPL too;
 * - every import refusal.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <netcdf.h>
#include <netcdf_mem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/formats/interchange.h"
#include "api/hemispheres.h"
#include "api/request.h"
#include "tests/support/store.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    if (ts_store_open(&ctx, dir, 0)) return -1;
    ctx.compute_threads = 4;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

/* OLS 1/7 scale in forward flight; a 10 deg grid at 30.48 m (the AAM radius,
 * so that no spreading enters), 256 samples (harmonics to 4.5 kHz). */
static json_t *hemi_body(const char *format, json_t *interchange)
{
    json_t *b = json_pack("{s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f},s:{s:f,s:f,s:f,s:f,s:f,s:f},s:f,s:f,s:f,s:i}", "rotor",
                          "name", "OLS 1/7 scale", "blades", 2, "radius_m", 0.957, "chord_m", 0.1039, "thickness_ratio",
                          0.0971, "twist_deg", -10.0, "root_cutout", 0.2, "condition", "mu", 0.164, "mach_hover", 0.62,
                          "ct", 0.0054, "lambda", 0.0135, "density_kg_m3", 1.225, "sound_speed_m_s", 340.3, "radius_m",
                          30.48, "azimuth_step_deg", 10.0, "elevation_step_deg", 10.0, "samples", 256);
    if (format) json_object_set_new(b, "format", json_string(format));
    if (interchange) json_object_set_new(b, "interchange", interchange);
    return b;
}

static int call(const char *method, const char *path, const char *query, json_t *body, const char *raw, size_t len,
                const char *ct, api_response *res)
{
    api_request req = {0};
    req.method = method, req.path = path, req.query = query, req.raw_body = raw, req.raw_len = len,
    req.content_type = ct;
    char *text = NULL;
    if (body) {
        text = json_dumps(body, JSON_COMPACT);
        req.raw_body = text, req.raw_len = strlen(text), req.content_type = "application/json";
    }
    memset(res, 0, sizeof *res);
    int rc = api_dispatch(&ctx, &req, res);
    free(text);
    json_decref(body);
    return rc;
}

static void angles(void **state)
{
    (void)state;
    double th, ph, az, el;
    fmt_art_from_frame(180, 0, &th, &ph); /* the nose */
    assert_true(fabs(th) < 1e-9);
    fmt_art_from_frame(37, 90, &th, &ph); /* straight down, any azimuth */
    assert_true(fabs(th - 90) < 1e-6 && fabs(ph) < 1e-6);
    fmt_art_from_frame(90, 0, &th, &ph); /* advancing side in the plane = starboard */
    assert_true(fabs(th - 90) < 1e-9 && fabs(ph - 90) < 1e-9);
    fmt_art_from_frame(270, 0, &th, &ph); /* retreating side = port */
    assert_true(fabs(th - 90) < 1e-9 && fabs(ph + 90) < 1e-9);
    fmt_art_from_frame(0, 0, &th, &ph); /* aft = the tail */
    assert_true(fabs(th - 180) < 1e-9);
    fmt_art_from_frame(0, -90, &th, &ph); /* straight up */
    assert_true(fabs(th - 90) < 1e-6 && fabs(fabs(ph) - 180) < 1e-6);
    fmt_frame_from_art(0, 0, &az, &el);
    assert_true(fabs(az - 180) < 1e-9 && fabs(el) < 1e-9);
    fmt_frame_from_art(90, 0, &az, &el);
    assert_true(fabs(el - 90) < 1e-9);
    fmt_frame_from_art(90, 90, &az, &el);
    assert_true(fabs(az - 90) < 1e-9 && fabs(el) < 1e-9);
    /* round trip; the unit vectors agree component by component */
    for (double a = 0; a < 360; a += 17.5)
        for (double e = -85; e <= 85; e += 12.5) {
            fmt_art_from_frame(a, e, &th, &ph);
            fmt_frame_from_art(th, ph, &az, &el);
            double da = fmod(fabs(az - a), 360);
            assert_true(fabs(el - e) < 1e-9 && fmin(da, 360 - da) < 1e-9);
            double d2r = M_PI / 180;
            double fwd = cos(th * d2r), stb = sin(th * d2r) * sin(ph * d2r), down = sin(th * d2r) * cos(ph * d2r);
            assert_true(fabs(fwd + cos(e * d2r) * cos(a * d2r)) < 1e-12);
            assert_true(fabs(stb - cos(e * d2r) * sin(a * d2r)) < 1e-12);
            assert_true(fabs(down - sin(e * d2r)) < 1e-12);
            assert_true(ph >= -90 - 1e-9 ? 1 : e < 0); /* |PHI| > 90 only above the plane */
            if (e > 0) assert_true(fabs(ph) < 90);
        }
}

/* The exported AAM sphere (absorption as requested), kept for the tests. */
static char *aam_file;
static size_t aam_len;

static void export_aam(int absorption, char **buf, size_t *len)
{
    api_response res;
    call("POST", "/hemisphere", NULL, hemi_body("aam-netcdf", json_pack("{s:b}", "absorption", absorption)), NULL, 0,
         NULL, &res);
    if (res.status != 200) {
        char *s = json_dumps(res.json, 0);
        printf("%s\n", s);
        free(s);
    }
    assert_int_equal(res.status, 200);
    assert_string_equal(res.content_type, "application/x-netcdf");
    *buf = res.text, *len = res.text_len;
    res.text = NULL;
    api_response_clear(&res);
}

static char *write_tmp(const char *name, const char *buf, size_t len)
{
    static char path[192];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(buf, 1, len, f), len);
    fclose(f);
    return path;
}

static char *run(const char *cmd)
{
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t cap = 1 << 20, n = 0;
    char *out = malloc(cap);
    n = fread(out, 1, cap - 1, p);
    out[n] = 0;
    assert_int_equal(pclose(p), 0);
    return out;
}

/* ncdump -h: the variables section, in order, exactly as formats.md. */
static void aam_layout(void **state)
{
    (void)state;
    export_aam(1, &aam_file, &aam_len);
    char *path = write_tmp("sphere.nc", aam_file, aam_len), cmd[300];
    snprintf(cmd, sizeof cmd, "ncdump -k '%s'", path);
    char *kind = run(cmd);
    assert_string_equal(kind, "classic\n");
    free(kind);
    snprintf(cmd, sizeof cmd, "ncdump -h '%s'", path);
    char *h = run(cmd);
    static const char *const want[] = {
        "float BB(BB) ;",
        "BB:unit = \"                    \" ;",
        "float NB(NB) ;",
        "NB:unit = \"                    \" ;",
        "float PT(PT) ;",
        "PT:unit = \"                    \" ;",
        "float DOPPLER_SHIFT_REMOVED(DOPPLER_SHIFT_REMOVED) ;",
        "DOPPLER_SHIFT_REMOVED:unit = \"                    \" ;",
        "float EMPTY_WEIGHT(EMPTY_WEIGHT) ;",
        "EMPTY_WEIGHT:unit = \"POUNDS              \" ;",
        "float FUEL_WEIGHT(FUEL_WEIGHT) ;",
        "FUEL_WEIGHT:unit = \"POUNDS              \" ;",
        "float LOAD_WEIGHT(LOAD_WEIGHT) ;",
        "LOAD_WEIGHT:unit = \"POUNDS              \" ;",
        "float RADIUS(RADIUS) ;",
        "RADIUS:unit = \"FEET                \" ;",
        "float FLIGHT_PATH_ANGLE(FLIGHT_PATH_ANGLE) ;",
        "FLIGHT_PATH_ANGLE:unit = \"DEGREE              \" ;",
        "float PYLON_ANGLE(PYLON_ANGLE) ;",
        "PYLON_ANGLE:unit = \"DEGREE              \" ;",
        "float SPEED(SPEED) ;",
        "SPEED:unit = \"KNOTS               \" ;",
        "float XYZ(XYZ) ;",
        "XYZ:unit = \"FEET\" ;",
        "float PHI(PHI) ;",
        "PHI:unit = \"DEGREE\" ;",
        "float THETA(THETA) ;",
        "THETA:unit = \"DEGREE\" ;",
        "float FREQUENCY(FREQUENCY) ;",
        "FREQUENCY:unit = \"HERTZ\" ;",
        "float AMPLITUDE(PHI, THETA, FREQUENCY) ;",
        "AMPLITUDE:unit = \"DECIBEL\" ;",
        "float MASTTILT(MASTTILT) ;",
        "MASTTILT:unit = \"DEGREE              \" ;",
        "double AIR_DENSITY(AIR_DENSITY) ;",
        "AIR_DENSITY:unit = \"KG/M^3              \" ;",
        "double AIRSPEED(AIRSPEED) ;",
        "AIRSPEED:unit = \"KNOTS               \" ;",
        "double GROSS_WEIGHT(GROSS_WEIGHT) ;",
        "GROSS_WEIGHT:unit = \"POUNDS              \" ;",
    };
    const char *vars = strstr(h, "variables:"), *glob = strstr(h, "// global attributes:");
    assert_non_null(vars);
    assert_non_null(glob);
    /* every line of the variables section, trimmed, is the next expected one */
    size_t k = 0;
    for (const char *p = vars + strlen("variables:\n"); p < glob;) {
        const char *e = strchr(p, '\n');
        while (*p == '\t' || *p == ' ') p++;
        size_t l = (size_t)(e - p);
        if (l) {
            assert_true(k < sizeof want / sizeof *want);
            if (strlen(want[k]) != l || strncmp(p, want[k], l))
                printf("line %zu: %.*s, want %s\n", k, (int)l, p, want[k]);
            assert_true(strlen(want[k]) == l && strncmp(p, want[k], l) == 0);
            k++;
        }
        p = e + 1;
    }
    assert_int_equal(k, sizeof want / sizeof *want);
    /* dimensions: the scalars' singletons in the variables' order, then the grid */
    const char *d = strstr(h, "dimensions:");
    const char *dims[] = {"BB = 1",
                          "NB = 1",
                          "PT = 1",
                          "DOPPLER_SHIFT_REMOVED = 1",
                          "EMPTY_WEIGHT = 1",
                          "FUEL_WEIGHT = 1",
                          "LOAD_WEIGHT = 1",
                          "RADIUS = 1",
                          "FLIGHT_PATH_ANGLE = 1",
                          "PYLON_ANGLE = 1",
                          "SPEED = 1",
                          "XYZ = 3",
                          "PHI = 19",
                          "THETA = 37",
                          "FREQUENCY = 31",
                          "MASTTILT = 1"};
    for (size_t i = 0; i < sizeof dims / sizeof *dims; i++) {
        const char *q = strstr(d, dims[i]);
        assert_non_null(q);
        assert_true(q < vars);
        d = q;
    }
    assert_non_null(strstr(glob, ":title = \"FRAME model hemisphere\""));
    assert_non_null(strstr(glob, ":azimuth_reference = \"track\""));
    assert_non_null(strstr(glob, ":frame_speed_reference = \"air"));
    assert_non_null(strstr(glob, ":frame_doppler = \"none"));
    assert_null(strstr(h, "_FillValue"));
    free(h);
}

/* The values libnetcdf itself reads from the file. */
static void nc_values(const char *buf, size_t len, float *amp, size_t n, double *speed, double *radius)
{
    int nc, v;
    void *copy = malloc(len);
    memcpy(copy, buf, len);
    assert_int_equal(nc_open_mem("t.nc", NC_NOWRITE, len, copy, &nc), NC_NOERR);
    assert_int_equal(nc_inq_varid(nc, "AMPLITUDE", &v), NC_NOERR);
    size_t start[3] = {0, 0, 0}, count[3] = {19, 37, 31};
    assert_true(n == 19 * 37 * 31);
    assert_int_equal(nc_get_vara_float(nc, v, start, count, amp), NC_NOERR);
    float f;
    nc_inq_varid(nc, "SPEED", &v);
    nc_get_var_float(nc, v, &f);
    *speed = f;
    nc_inq_varid(nc, "RADIUS", &v);
    nc_get_var_float(nc, v, &f);
    *radius = f;
    nc_close(nc);
    free(copy);
}

static json_t *get_json(const char *path, const char *query)
{
    api_response res;
    call("GET", path, query, NULL, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

static long long import(const char *buf, size_t len, const char *ct, const char *query, int expect)
{
    api_response res;
    call("POST", "/hemispheres", query, NULL, buf, len, ct, &res);
    if (res.status != expect) {
        char *s = json_dumps(res.json, 0);
        printf("import: %d %s\n", res.status, s);
        free(s);
    }
    assert_int_equal(res.status, expect);
    long long id = expect == 201 ? json_integer_value(json_object_get(res.json, "id")) : 0;
    if (expect >= 400) {
        const char *t = json_string_value(json_object_get(res.json, "detail"));
        printf("  refused (%d): %s\n", expect, t ? t : "?");
    }
    api_response_clear(&res);
    return id;
}

static double cell(const json_t *lv, int i, int j, int k)
{
    json_t *v = json_array_get(json_array_get(json_array_get(lv, (size_t)i), (size_t)j), (size_t)k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static void aam_round_trip(void **state)
{
    (void)state;
    static float amp[19 * 37 * 31];
    double speed, radius_ft;
    nc_values(aam_file, aam_len, amp, 19 * 37 * 31, &speed, &radius_ft);
    long long id = import(aam_file, aam_len, "application/x-netcdf", "name=OLS%20export", 201);
    char path[64];
    snprintf(path, sizeof path, "/hemispheres/%lld", id);
    json_t *j = get_json(path, NULL);
    json_t *lv = json_object_get(j, "levels_db");
    double worst = 0;
    int finite = 0, missing = 0;
    for (int i = 0; i < 19; i++)
        for (int t = 0; t < 37; t++)
            for (int k = 0; k < 31; k++) {
                double a = amp[(i * 37 + t) * 31 + k], b = cell(lv, i, t, k);
                if (a <= -998) {
                    assert_true(isnan(b));
                    missing++;
                } else {
                    worst = fmax(worst, fabs(a - b));
                    finite++;
                }
            }
    printf("AAM round trip: %d levels, %d missing, worst |dL| %.2e dB\n", finite, missing, worst);
    assert_true(worst < 1e-4);
    assert_true(finite > 19 * 37 * 10);
    assert_string_equal(json_string_value(json_object_get(j, "format")), "aam-netcdf");
    assert_string_equal(json_string_value(json_object_get(j, "name")), "OLS export");
    assert_true(fabs(json_number_value(json_object_get(j, "radius_m")) - 30.48) < 1e-4);
    json_t *vars = json_object_get(json_object_get(j, "metadata"), "variables");
    assert_true(fabs(json_number_value(json_object_get(vars, "SPEED")) - speed) < 1e-9);
    assert_true(fabs(json_number_value(json_object_get(vars, "DOPPLER_SHIFT_REMOVED")) - 1) < 1e-12);
    /* mu Omega R / cos alpha: 0.164 * 0.62 * 340.3 m/s = 34.6 m/s = 67 kt */
    assert_true(speed > 66 && speed < 69);
    json_t *cond = json_object_get(j, "condition");
    assert_true(fabs(json_number_value(json_object_get(cond, "mu")) - 0.164) < 1e-9);
    assert_true(fabs(json_number_value(json_object_get(cond, "lambda")) - 0.0135) < 1e-9);
    /* nose cell is THETA 0 -> FRAME azimuth 180, elevation 0 */
    json_t *az = json_object_get(j, "frame_azimuth_deg"), *el = json_object_get(j, "frame_elevation_deg");
    assert_true(fabs(json_number_value(json_array_get(json_array_get(az, 9), 0)) - 180) < 1e-6);
    assert_true(fabs(json_number_value(json_array_get(json_array_get(el, 9), 18))) - 90 < 1e-6);
    json_decref(j);
    /* the list shows it */
    j = get_json("/hemispheres", NULL);
    assert_true(json_array_size(json_object_get(j, "hemispheres")) >= 1);
    json_decref(j);
}

/* A .hem line's levels, for the text's own values. */
static int hem_row(const char *text, double phi, double theta, double *l)
{
    char key[64];
    snprintf(key, sizeof key, "PHIOBSAC = %g\n", phi);
    const char *p = strstr(text, key);
    if (!p) return -1;
    p += strlen(key);
    for (int j = 0; j < 19; j++) {
        char *end;
        double th = strtod(p, &end);
        p = end;
        for (int k = 0; k < 31; k++) l[k] = strtod(p, &end), p = end;
        if (fabs(th - theta) < 1e-9) return 0;
    }
    return -1;
}

static void hem_round_trip_and_agreement(void **state)
{
    (void)state;
    api_response res;
    call("POST", "/hemisphere", NULL, hemi_body("norah2-hem", json_pack("{s:f}", "radius_m", 30.48)), NULL, 0, NULL,
         &res);
    assert_int_equal(res.status, 200);
    char *text = res.text;
    size_t len = res.text_len;
    res.text = NULL;
    api_response_clear(&res);
    assert_non_null(strstr(text, "POLDIST    30.48\nFREEFIELD  2\nTAMB       298.15\nRELHUM     70.0\n"));
    assert_non_null(strstr(text, "NOVALUE    -999\n"));
    assert_non_null(strstr(text, "THETAOBSAC 19\n0 10 20 30"));
    long long id = import(text, len, "text/plain", NULL, 201);
    char path[64];
    snprintf(path, sizeof path, "/hemispheres/%lld", id);
    json_t *j = get_json(path, NULL);
    json_t *lv = json_object_get(j, "levels_db");
    assert_int_equal(json_array_size(lv), 19);
    assert_int_equal(json_array_size(json_array_get(lv, 0)), 19);
    /* the text's values back, and the AAM sphere (f4) on the common cells */
    static float amp[19 * 37 * 31];
    double speed, radius_ft;
    nc_values(aam_file, aam_len, amp, 19 * 37 * 31, &speed, &radius_ft);
    double worst_text = 0, worst_aam = 0;
    for (int i = 0; i < 19; i++)
        for (int t = 0; t < 19; t++) {
            double l[31];
            assert_int_equal(hem_row(text, -90 + 10 * i, 10 * t, l), 0);
            for (int k = 0; k < 31; k++) {
                double b = cell(lv, i, t, k), a = amp[(i * 37 + 2 * t) * 31 + k];
                if (l[k] <= -998) {
                    assert_true(isnan(b));
                    continue;
                }
                worst_text = fmax(worst_text, fabs(l[k] - b));
                if (a > -998) worst_aam = fmax(worst_aam, fabs(a - b));
            }
        }
    printf(".hem round trip: worst |dL| %.2e dB vs the text, %.3f dB vs the AAM sphere (0.1 dB rounding)\n", worst_text,
           worst_aam);
    assert_true(worst_text < 1e-6);
    assert_true(worst_aam <= 0.05 + 1e-4);
    json_t *consts = json_object_get(json_object_get(j, "metadata"), "constants");
    assert_true(fabs(json_number_value(json_object_get(consts, "ACSPEED")) - speed) < 0.006);
    assert_true(fabs(json_number_value(json_object_get(consts, "FREEFIELD")) - 2) < 1e-12);
    assert_true(json_is_object(json_object_get(j, "condition")));
    json_decref(j);
    free(text);
}

/* bands-csv band sums against /hemisphere's OASPL on the same grid. */
static void oaspl_agreement(void **state)
{
    (void)state;
    json_t *nb = NULL;
    api_response res;
    json_t *jb = hemi_body(NULL, NULL);
    json_object_set_new(jb, "metric", json_string("oaspl")); /* /hemisphere's default metric is bvispl */
    call("POST", "/hemisphere", NULL, jb, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    nb = json_incref(json_object_get(res.json, "levels_db"));
    api_response_clear(&res);
    call("POST", "/hemisphere", NULL, hemi_body("bands-csv", NULL), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    assert_string_equal(res.content_type, "text/csv; charset=utf-8");
    const char *p = strstr(res.text, "azimuth_deg,elevation_deg");
    assert_non_null(p);
    p = strchr(p, '\n') + 1;
    int rows = 0;
    double worst = 0;
    while (*p) {
        double az, el, th, ph, r, sum;
        assert_int_equal(sscanf(p, "%lf,%lf,%lf,%lf,%lf,%lf", &az, &el, &th, &ph, &r, &sum), 6);
        double o =
            json_number_value(json_array_get(json_array_get(nb, (size_t)lround(el / 10)), (size_t)lround(az / 10)));
        worst = fmax(worst, fabs(sum - o));
        rows++;
        p = strchr(p, '\n') + 1;
    }
    api_response_clear(&res);
    printf("bands-csv: %d directions, worst |band sum - OASPL| %.4f dB\n", rows, worst);
    assert_int_equal(rows, 36 * 10);
    assert_true(worst < 0.1);
    /* the AAM sphere without absorption: ART cells on evaluated directions */
    char *buf;
    size_t len;
    export_aam(0, &buf, &len);
    static float amp[19 * 37 * 31];
    double speed, rft;
    nc_values(buf, len, amp, 19 * 37 * 31, &speed, &rft);
    int nodes = 0;
    double worst_aam = 0;
    for (int i = 0; i < 19; i++)
        for (int t = 0; t < 37; t++) {
            double az, el, l[31];
            fmt_frame_from_art(5.0 * t, -90 + 10.0 * i, &az, &el);
            double ja = fmod(az, 10), ie = fmod(el, 10);
            if (fmin(ja, 10 - ja) > 1e-6 || fmin(ie, 10 - ie) > 1e-6) continue;
            for (int k = 0; k < 31; k++) l[k] = amp[(i * 37 + t) * 31 + k] <= -998 ? NAN : amp[(i * 37 + t) * 31 + k];
            double o = json_number_value(
                json_array_get(json_array_get(nb, (size_t)lround(el / 10)), (size_t)lround(az / 10) % 36));
            worst_aam = fmax(worst_aam, fabs(bands_sum_db(l, 31) - o));
            nodes++;
        }
    printf("AAM (no absorption): %d ART cells on evaluated directions, worst |band sum - OASPL| %.4f dB\n", nodes,
           worst_aam);
    assert_true(nodes >= 37 + 19);
    assert_true(worst_aam < 0.1);
    /* the stored sphere (with absorption) back on FRAME's grid, absorption removed */
    long long id = import(aam_file, aam_len, "application/x-netcdf", "name=grid", 201);
    compute_grid_spec spec = {30.48, 10, 10, 0, 90, 0, 0};
    fmt_band_grid g;
    assert_int_equal(api_hemisphere_band_grid(&ctx, id, &spec, &g, &res), 0);
    /* exact where a FRAME direction is an ART cell (the meridians az 0/180
     * and 90/270, and straight down); elsewhere two interpolations apart */
    double worst_grid = 0, worst_interp = 0;
    int have = 0;
    for (int i = 0; i < g.nel; i++)
        for (int j = 0; j < g.naz; j++) {
            double v = g.oaspl_db[i * g.naz + j];
            double o = json_number_value(json_array_get(json_array_get(nb, (size_t)i), (size_t)j));
            assert_false(isnan(v));
            if (j % 9 == 0 || i == g.nel - 1) {
                worst_grid = fmax(worst_grid, fabs(v - o));
                have++;
            } else {
                worst_interp = fmax(worst_interp, fabs(v - o));
            }
        }
    printf("stored sphere back on FRAME's grid (absorption removed): %d directions on ART cells, worst |band sum - "
           "OASPL| %.4f dB; %d others (interpolated twice) %.3f dB\n",
           have, worst_grid, g.nel * g.naz - have, worst_interp);
    assert_true(worst_grid < 0.1);
    assert_true(worst_interp < 1.5);
    assert_true(have >= 40);
    fmt_band_grid_free(&g);
    json_t *fg = get_json("/hemispheres/1", "grid=frame&azimuth_step_deg=30&elevation_step_deg=30");
    assert_int_equal(json_array_size(json_object_get(fg, "azimuth_deg")), 12);
    json_decref(fg);
    free(buf);
    json_decref(nb);
}

/* The model's upper hemisphere travels with upper_hemisphere: PHI -180..180. */
static void upper_hemisphere(void **state)
{
    (void)state;
    json_t *b = hemi_body("aam-netcdf", json_pack("{s:b,s:f}", "upper_hemisphere", 1, "theta_step_deg", 10.0));
    json_object_set_new(b, "elevation_min_deg", json_real(-90));
    json_object_set_new(b, "elevation_step_deg", json_real(30));
    json_object_set_new(b, "azimuth_step_deg", json_real(30));
    api_response res;
    call("POST", "/hemisphere", NULL, b, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    fmt_sphere s;
    char err[256] = "";
    assert_int_equal(fmt_read_aam(res.text, res.text_len, &s, err, sizeof err), 0);
    assert_int_equal(s.nphi, 37);
    assert_true(fabs(s.phi[0] + 180) < 1e-9 && fabs(s.phi[36] - 180) < 1e-9);
    int missing_dirs = 0;
    for (int i = 0; i < s.nphi; i++)
        for (int t = 0; t < s.ntheta; t++) {
            int all = 1;
            for (int k = 0; k < s.nfreq; k++) all &= isnan(s.level_db[((size_t)i * s.ntheta + t) * s.nfreq + k]);
            missing_dirs += all;
        }
    assert_int_equal(missing_dirs, 0);
    fmt_sphere_free(&s);
    api_response_clear(&res);
    /* without it, cells outside the evaluated elevations are -999 */
    b = hemi_body("norah2-hem", NULL);
    json_object_set_new(b, "elevation_max_deg", json_real(40));
    call("POST", "/hemisphere", NULL, b, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 200);
    assert_int_equal(fmt_read_hem(res.text, res.text_len, &s, err, sizeof err), 0);
    /* straight down (PHI 0, THETA 90) is elevation 90: not evaluated */
    for (int k = 0; k < 31; k++) assert_true(isnan(s.level_db[((size_t)9 * 19 + 9) * 31 + k]));
    fmt_sphere_free(&s);
    api_response_clear(&res);
    /* option errors name the field */
    call("POST", "/hemisphere", NULL, hemi_body("norah2-hem", json_pack("{s:b}", "absorption", 0)), NULL, 0, NULL,
         &res);
    assert_int_equal(res.status, 422);
    api_response_clear(&res);
    call("POST", "/hemisphere", NULL, hemi_body("aam-netcdf", json_pack("{s:f}", "colour", 1.0)), NULL, 0, NULL, &res);
    assert_int_equal(res.status, 422);
    api_response_clear(&res);
}

static void import_refusals(void **state)
{
    (void)state;
    static const char good[] = "POLDIST 60\nFREEFIELD 2\nTAMB 298.1\nRELHUM 70\nPAMB 101325\nNOVALUE -999\n"
                               "ACSPEED 80\nGAMM -6\nTHETAOBSAC 2\n0 90\nPHIOBSAC 2\n-90 0\nNFREQ 2\n1000 2000\n"
                               "PHIOBSAC = -90\n0 70.1 65.2\n90 71.0 -999\nPHIOBSAC = 0\n0 72.5 66.0\n90 80.3 75.5\n";
    long long id =
        import(good, sizeof good - 1, "text/plain", "name=tiny&mu=0.1&mach_hover=0.6&ct=0.005&lambda=0.01", 201);
    char path[64];
    snprintf(path, sizeof path, "/hemispheres/%lld", id);
    json_t *j = get_json(path, NULL);
    json_t *lv = json_object_get(j, "levels_db");
    assert_true(fabs(cell(lv, 1, 1, 0) - 80.3) < 1e-9 && isnan(cell(lv, 0, 1, 1)));
    assert_true(fabs(json_number_value(json_object_get(json_object_get(j, "condition"), "ct")) - 0.005) < 1e-12);
    json_decref(j);
    import(good, sizeof good - 1, "application/json", NULL, 415);
    import(good, sizeof good - 1, "image/png", NULL, 415);
    import("", 0, "text/plain", NULL, 422);
    import(good, sizeof good - 1, "text/plain", "mu=0.1&ct=0.005", 422); /* half a condition */
    import(good, sizeof good - 1, "text/plain", "mu=abc&mach_hover=0.6&ct=0.005&lambda=0.01", 422);
    import(good, 120, "text/plain", NULL, 422); /* truncated */
    char bad[sizeof good];
    memcpy(bad, good, sizeof good);
    memcpy(strstr(bad, "FREEFIELD 2"), "FREEFIELD 1", 11);
    import(bad, sizeof good - 1, "text/plain", NULL, 422);
    memcpy(bad, good, sizeof good);
    memcpy(strstr(bad, "TAMB 298.1"), "TAMB   25.", 10); /* degrees C */
    import(bad, sizeof good - 1, "text/plain", NULL, 422);
    memcpy(bad, good, sizeof good);
    memcpy(strstr(bad, "80.3"), "8x.3", 4);
    import(bad, sizeof good - 1, "text/plain", NULL, 422);
    memcpy(bad, good, sizeof good);
    memcpy(strstr(bad, "\n90 80.3"), "\n00 80.3", 8); /* THETA 0 twice */
    import(bad, sizeof good - 1, "text/plain", NULL, 422);
    import("PHIOBSEC 13\n", 12, "text/plain", NULL, 422);
    import("CDF\001garbage", 11, "application/x-netcdf", NULL, 422);
    import(good, sizeof good - 1, "application/x-netcdf", NULL, 422);
    /* a netCDF file in the wrong variable order */
    int nc, d, v;
    NC_memio mem;
    assert_int_equal(nc_create_mem("x.nc", 0, 4096, &nc), NC_NOERR);
    nc_def_dim(nc, "NB", 1, &d);
    nc_def_var(nc, "NB", NC_FLOAT, 1, &d, &v);
    nc_enddef(nc);
    assert_int_equal(nc_close_memio(nc, &mem), NC_NOERR);
    import(mem.memory, mem.size, "application/x-netcdf", NULL, 422);
    free(mem.memory);
    api_response res;
    call("GET", "/hemispheres/999999", NULL, NULL, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 404);
    api_response_clear(&res);
    call("GET", "/hemispheres/abc", NULL, NULL, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 404);
    api_response_clear(&res);
    call("GET", "/hemispheres", "limit=0", NULL, NULL, 0, NULL, &res);
    assert_int_equal(res.status, 400);
    api_response_clear(&res);
    free(aam_file);
}

/* The grid /hemisphere should evaluate for a format (for the lead's hook). */
static void grid_spec_hook(void **state)
{
    (void)state;
    api_invalid e;
    compute_grid_spec sp = {9.57, 5, 5, 0, 90, 0, 0};
    json_t *b = json_pack("{s:s}", "format", "aam-netcdf");
    assert_int_equal(api_grid_spec_for_format("aam-netcdf", b, &sp, &e), 0);
    assert_true(fabs(sp.radius_m - 30.48) < 1e-12 && sp.el_min_deg == 0 && sp.el_max_deg == 90 && sp.want_harmonics);
    json_decref(b);
    sp = (compute_grid_spec){9.57, 5, 5, 0, 90, 0, 0};
    b = json_pack("{s:f,s:{s:b}}", "radius_m", 12.0, "interchange", "upper_hemisphere", 1);
    sp.radius_m = 12.0;
    assert_int_equal(api_grid_spec_for_format("norah2-hem", b, &sp, &e), 0);
    assert_true(sp.radius_m == 12.0 && sp.el_min_deg == -90);
    json_decref(b);
    sp = (compute_grid_spec){9.57, 5, 5, 0, 90, 0, 0};
    assert_int_equal(api_grid_spec_for_format("json", NULL, &sp, &e), 0);
    assert_true(sp.radius_m == 9.57 && !sp.want_harmonics);
    assert_true(fmt_known("aam-netcdf") && fmt_known("norah2-hem") && fmt_known("bands-csv") && !fmt_known("csv") &&
                !fmt_known(NULL));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(angles),          cmocka_unit_test(aam_layout),
        cmocka_unit_test(aam_round_trip),  cmocka_unit_test(hem_round_trip_and_agreement),
        cmocka_unit_test(oaspl_agreement), cmocka_unit_test(upper_hemisphere),
        cmocka_unit_test(import_refusals), cmocka_unit_test(grid_spec_hook),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
