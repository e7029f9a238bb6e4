/*
 * test_footprint.c — POST /footprint through api_dispatch on a temporary
 * store seeded with the demo models (issue 17):
 *  - validation names the field;
 *  - a steady level flyover costs one source evaluation, whatever the number
 *    of emission times; the receiver under the track is louder than one
 *    500 m to the side; SEL exceeds LAmax (an event longer than 1 s) and
 *    LASmax does not exceed LAmax; the LA(t) history peaks after the closest
 *    approach by the travel time;
 *  - hard ground adds +6.02 dB to the free field at a receiver on the
 *    ground (direct and image paths equal: coherent doubling), a soft one less;
 *  - LA at the closest point in free field without absorption equals
 *    /predict's dBA straight below at that distance;
 *  - grid arrays are ny x nx; contour areas shrink as the level rises and sum
 *    to the grid's area at a level below every value; each level is a GeoJSON
 *    MultiPolygon of closed rings (outer counter-clockwise, holes clockwise)
 *    whose shoelace area is the area_m2 reported, and an interior grid point is
 *    inside the polygons exactly when its value is at or above the level;
 *  - an alternative equal to the base has zero differences; one 150 m higher
 *    is quieter under the track;
 *  - a stored NORAH2 hemisphere re-propagated along a level flyover
 *    reproduces Doc 32's formulas (computed in the test) within 0.2 dB;
 *  - a trajectory given as straight segments (start + segments[] with their
 *    quantities, durations from the airspeed) gives the same receivers'
 *    metrics as the equivalent point path (0.01 dB), in one segment or in two
 *    whose second inherits the first's quantities; a descent segment without
 *    flight_path_deg flies the geometric angle as its point path does;
 *    segments' faults name the segment's field;
 *  - ?format=csv gives the grid as CSV; a large request becomes a job (202)
 *    that runs to a succeeded job holding the grid.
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

#include "api/api.h"
#include "api/jobs.h"
#include "engine/signal/bands.h"
#include "engine/signal/metrics.h"
#include "tests/support/store.h"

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

static int post_q(const char *body, const char *query, api_response *res)
{
    memset(res, 0, sizeof *res);
    json_error_t e;
    json_t *b = json_loads(body, 0, &e);
    if (!b) fprintf(stderr, "bad test JSON: %s\n%s\n", e.text, body);
    assert_non_null(b);
    api_request req = {
        .method = "POST", .path = "/footprint", .body = b, .content_type = "application/json", .query = query};
    int st = api_dispatch(&ctx, &req, res);
    json_decref(b);
    return st ? st : res->status;
}

static void expect_problem(const char *body, int status, const char *field)
{
    api_response res;
    int st = post_q(body, NULL, &res);
    const char *f = json_string_value(json_object_get(res.json, "field"));
    if (st != status || (field && (!f || strcmp(f, field)))) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "  %s -> %d %s (want %d %s)\n", body, st, d ? d : "", status, field ? field : "");
        free(d);
    }
    assert_int_equal(st, status);
    if (field) assert_string_equal(f, field);
    api_response_clear(&res);
}

/* A level pass along x at height h from -L to +L at 30.9 m/s (Bell 206B3, 1450 kg, 394 rpm). */
static void level_pass(char *buf, size_t n, double h, double half_len)
{
    double v = 30.9, t = 2 * half_len / v;
    snprintf(buf, n,
             "{\"time_s\":[0,%g],\"x_m\":[%g,%g],\"y_m\":[0,0],\"z_m\":[%g,%g],\"airspeed_m_s\":30.9,"
             "\"flight_path_deg\":0,\"mass_kg\":1450,\"rotor_rpm\":394}",
             t, -half_len, half_len, h, h);
}

static void test_validation(void **state)
{
    (void)state;
    char tr[512], b[2048];
    level_pass(tr, sizeof tr, 150, 300);
    expect_problem("{}", 422, "model_id");
    snprintf(b, sizeof b, "{\"model_id\":1,\"receivers\":[{\"x_m\":0,\"y_m\":0}]}");
    expect_problem(b, 422, "trajectory");
    snprintf(b, sizeof b, "{\"model_id\":1,\"trajectory\":%s}", tr);
    expect_problem(b, 422, "receivers");
    expect_problem("{\"model_id\":1,\"trajectory\":{\"time_s\":[0,1],\"x_m\":[0,1],\"y_m\":[0,0],\"z_m\":[100,100],"
                   "\"airspeed_m_s\":30,\"mass_kg\":1450},\"receivers\":[{\"x_m\":0,\"y_m\":0}]}",
                   422, "trajectory.rotor_rpm");
    expect_problem("{\"model_id\":1,\"trajectory\":{\"time_s\":[0,0],\"x_m\":[0,1],\"y_m\":[0,0],\"z_m\":[100,100],"
                   "\"airspeed_m_s\":30,\"mass_kg\":1450,\"rotor_rpm\":394},\"receivers\":[{\"x_m\":0,\"y_m\":0}]}",
                   422, "trajectory.time_s");
    expect_problem("{\"model_id\":1,\"trajectory\":{\"time_s\":[0,1],\"x_m\":[0,1,2],\"y_m\":[0,0],\"z_m\":[100,100],"
                   "\"airspeed_m_s\":30,\"mass_kg\":1450,\"rotor_rpm\":394},\"receivers\":[{\"x_m\":0,\"y_m\":0}]}",
                   422, "trajectory.x_m");
    snprintf(b, sizeof b, "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0}]}", tr);
    expect_problem(b, 422, "receivers[0].y_m");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"metrics\":[\"x\"]}", tr);
    expect_problem(b, 422, "metrics[0]");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"options\":"
             "{\"source_plane\":\"level\"}}",
             tr);
    expect_problem(b, 422, "options.source_plane");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"grid\":{\"x_min_m\":0,\"x_max_m\":-1,\"y_min_m\":0,\"y_max_m\":1,"
             "\"step_m\":1}}",
             tr);
    expect_problem(b, 422, "grid.x_max_m");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"ground\":{\"type\":\"ice\"}}",
             tr);
    expect_problem(b, 422, "ground.type");
    snprintf(b, sizeof b, "{\"model_id\":999,\"trajectory\":%s,\"receivers\":[{\"x_m\":0,\"y_m\":0}]}", tr);
    expect_problem(b, 404, "model_id");
}

static double metric(const json_t *rec, const char *m) { return json_number_value(json_object_get(rec, m)); }

static json_t *run(const char *body)
{
    api_response res;
    int st = post_q(body, NULL, &res);
    if (st != 200) {
        char *d = res.json ? json_dumps(res.json, 0) : NULL;
        fprintf(stderr, "-> %d %s\n", st, d ? d : "");
        free(d);
    }
    assert_int_equal(st, 200);
    json_t *doc = json_incref(res.json);
    api_response_clear(&res);
    return doc;
}

/* Shoelace area of a GeoJSON ring (closed: the first position repeated). */
static double ring_area(const json_t *ring)
{
    double a = 0;
    for (size_t k = 0; k + 1 < json_array_size(ring); k++) {
        const json_t *p = json_array_get(ring, k), *q = json_array_get(ring, k + 1);
        a += json_number_value(json_array_get(p, 0)) * json_number_value(json_array_get(q, 1)) -
             json_number_value(json_array_get(q, 0)) * json_number_value(json_array_get(p, 1));
    }
    return 0.5 * a;
}
/* Even-odd point in a MultiPolygon (every ring of every polygon). */
static int in_multipolygon(const json_t *mp, double x, double y)
{
    int c = 0;
    for (size_t p = 0; p < json_array_size(mp); p++)
        for (size_t r = 0; r < json_array_size(json_array_get(mp, p)); r++) {
            const json_t *ring = json_array_get(json_array_get(mp, p), r);
            for (size_t k = 0; k + 1 < json_array_size(ring); k++) {
                const json_t *a = json_array_get(ring, k), *b = json_array_get(ring, k + 1);
                double xa = json_number_value(json_array_get(a, 0)), ya = json_number_value(json_array_get(a, 1));
                double xb = json_number_value(json_array_get(b, 0)), yb = json_number_value(json_array_get(b, 1));
                if ((ya > y) != (yb > y) && x < (xb - xa) * (y - ya) / (yb - ya) + xa) c = !c;
            }
        }
    return c;
}
/* The contour features of a grid: MultiPolygons of closed, oriented rings whose shoelace sum is area_m2;
 * interior grid points inside exactly where the value is >= the level. Returns the number of rings. */
static int check_rings(const json_t *features, const json_t *grid, const char *metric)
{
    int rings = 0;
    const json_t *xs = json_object_get(grid, "x_m"), *ys = json_object_get(grid, "y_m"),
                 *gv = json_object_get(grid, metric);
    for (size_t f = 0; f < json_array_size(features); f++) {
        const json_t *ft = json_array_get(features, f), *geo = json_object_get(ft, "geometry");
        assert_string_equal(json_string_value(json_object_get(geo, "type")), "MultiPolygon");
        const json_t *mp = json_object_get(geo, "coordinates");
        double lev = json_number_value(json_object_get(json_object_get(ft, "properties"), "level_db"));
        double area = json_number_value(json_object_get(json_object_get(ft, "properties"), "area_m2")), sum = 0;
        for (size_t p = 0; p < json_array_size(mp); p++)
            for (size_t r = 0; r < json_array_size(json_array_get(mp, p)); r++) {
                const json_t *ring = json_array_get(json_array_get(mp, p), r);
                size_t n = json_array_size(ring);
                assert_true(n >= 4);
                assert_true(json_equal(json_array_get(ring, 0), json_array_get(ring, n - 1))); /* closed */
                double a = ring_area(ring);
                assert_true(r == 0 ? a > 0 : a < 0); /* outer counter-clockwise, holes clockwise */
                sum += a, rings++;
            }
        printf("contour %.0f dBA: %zu polygon(s), shoelace %.1f m^2, area_m2 %.1f\n", lev, json_array_size(mp), sum,
               area);
        assert_true(fabs(sum - area) <= 1e-9 * fmax(1, area));
        for (size_t i = 1; i + 1 < json_array_size(ys); i++)
            for (size_t j = 1; j + 1 < json_array_size(xs); j++) {
                double v = json_number_value(json_array_get(json_array_get(gv, i), j));
                if (fabs(v - lev) < 1e-9) continue;
                assert_int_equal(in_multipolygon(mp, json_number_value(json_array_get(xs, j)),
                                                 json_number_value(json_array_get(ys, i))),
                                 v >= lev);
            }
    }
    return rings;
}

static void test_flyover(void **state)
{
    (void)state;
    char tr[512], tr2[512], b[4096];
    level_pass(tr, sizeof tr, 150, 600);
    level_pass(tr2, sizeof tr2, 300, 600);
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"ground\":{\"type\":\"hard\"},"
             "\"receivers\":[{\"label\":\"under\",\"x_m\":0,\"y_m\":0},{\"label\":\"side\",\"x_m\":0,\"y_m\":500}],"
             "\"grid\":{\"x_min_m\":-300,\"x_max_m\":300,\"y_min_m\":-300,\"y_max_m\":300,\"step_m\":150},"
             "\"metrics\":[\"sel_dba\",\"lamax_dba\",\"lasmax_dba\",\"epnl_db\",\"time_above_s\"],"
             "\"thresholds_dba\":[60],\"contours\":{\"levels_db\":[0,45,50,55]},"
             "\"alternatives\":[{\"name\":\"same\",\"trajectory\":%s},{\"name\":\"higher\",\"trajectory\":%s}],"
             "\"options\":{\"emission_step_s\":1.0}}",
             tr, tr, tr2);
    json_t *doc = run(b);
    json_t *rc = json_object_get(doc, "receivers");
    assert_int_equal(json_array_size(rc), 2);
    json_t *u = json_array_get(rc, 0), *s = json_array_get(rc, 1);
    double sel = metric(u, "sel_dba"), lmax = metric(u, "lamax_dba"), las = metric(u, "lasmax_dba");
    double epnl = metric(u, "epnl_db");
    printf("under the track: SEL %.1f dBA, LAmax %.1f, LASmax %.1f, EPNL %.1f EPNdB, 60 dBA for %.1f s; "
           "500 m aside: SEL %.1f dBA; %lld source evaluation(s) for %lld emission times\n",
           sel, lmax, las, epnl, json_number_value(json_object_get(json_object_get(u, "time_above_s"), "60")),
           metric(s, "sel_dba"), (long long)json_integer_value(json_object_get(doc, "source_evaluations")),
           (long long)json_integer_value(json_object_get(doc, "emission_times")));
    /* one for the base (and the identical alternative), one for the alternative 150 m higher (its own ISA density) */
    assert_int_equal(json_integer_value(json_object_get(doc, "source_evaluations")), 2);
    assert_true(isfinite(sel) && isfinite(lmax) && isfinite(epnl));
    assert_true(sel > lmax && las <= lmax + 0.01 && las > lmax - 6);
    assert_true(metric(s, "sel_dba") < sel - 3);
    /* the history peaks about when sound from the closest point arrives (x = 0 at 19.4 s, + 150/c) */
    json_t *h = json_object_get(u, "history");
    json_t *ht = json_object_get(h, "time_s"), *hl = json_object_get(h, "la_dba");
    size_t km = 0;
    for (size_t k = 0; k < json_array_size(hl); k++)
        if (json_number_value(json_array_get(hl, k)) > json_number_value(json_array_get(hl, km))) km = k;
    double tpk = json_number_value(json_array_get(ht, km)), tcpa = 600 / 30.9 + 150 / 340.3;
    printf("LA(t) peak at %.2f s (closest approach heard at %.2f s)\n", tpk, tcpa);
    assert_true(fabs(tpk - tcpa) < 4);
    /* grid */
    json_t *g = json_object_get(doc, "grid");
    assert_int_equal(json_array_size(json_object_get(g, "x_m")), 5);
    json_t *gs = json_object_get(g, "sel_dba");
    assert_int_equal(json_array_size(gs), 5);
    assert_int_equal(json_array_size(json_array_get(gs, 0)), 5);
    /* contours: areas shrink with the level; below every value the area is the grid's */
    json_t *f = json_object_get(json_object_get(doc, "contours"), "features");
    assert_int_equal(json_array_size(f), 4);
    double a0 = json_number_value(json_object_get(json_object_get(json_array_get(f, 0), "properties"), "area_m2"));
    assert_true(fabs(a0 - 600.0 * 600.0) < 1e-6);
    for (size_t k = 1; k < 4; k++) {
        double ak = json_number_value(json_object_get(json_object_get(json_array_get(f, k), "properties"), "area_m2"));
        double ap =
            json_number_value(json_object_get(json_object_get(json_array_get(f, k - 1), "properties"), "area_m2"));
        printf("contour %.0f dBA: %.0f m^2\n",
               json_number_value(json_object_get(json_object_get(json_array_get(f, k), "properties"), "level_db")), ak);
        assert_true(ak <= ap);
    }
    assert_true(check_rings(f, g, "sel_dba") >= 4);
    /* alternatives */
    json_t *al = json_object_get(doc, "alternatives");
    assert_int_equal(json_array_size(al), 2);
    json_t *d0 = json_array_get(json_object_get(json_array_get(al, 0), "delta_receivers"), 0);
    assert_true(fabs(metric(d0, "sel_dba")) < 1e-12 && fabs(metric(d0, "lamax_dba")) < 1e-12);
    json_t *d1 = json_array_get(json_object_get(json_array_get(al, 1), "delta_receivers"), 0);
    printf("150 m higher: SEL %+.1f dB, LAmax %+.1f dB under the track\n", metric(d1, "sel_dba"),
           metric(d1, "lamax_dba"));
    assert_true(metric(d1, "sel_dba") < -1 && metric(d1, "lamax_dba") < -3);
    json_decref(doc);
}

static void test_ground(void **state)
{
    (void)state;
    char tr[512], b[2048];
    level_pass(tr, sizeof tr, 150, 600);
    double sel[3];
    const char *kind[3] = {"none", "hard", "soft"};
    for (int k = 0; k < 3; k++) {
        snprintf(b, sizeof b,
                 "{\"model_id\":1,\"trajectory\":%s,\"ground\":{\"type\":\"%s\"},\"receivers\":[{\"x_m\":0,\"y_m\":0,"
                 "\"z_m\":0}],\"options\":{\"emission_step_s\":1.0,\"history\":false}}",
                 tr, kind[k]);
        json_t *doc = run(b);
        sel[k] = metric(json_array_get(json_object_get(doc, "receivers"), 0), "sel_dba");
        json_decref(doc);
    }
    printf("ground: hard %+.2f dB, soft %+.2f dB over free field\n", sel[1] - sel[0], sel[2] - sel[0]);
    assert_true(fabs(sel[1] - sel[0] - 20 * log10(2.0)) < 0.01); /* on the ground: coherent doubling, +6.02 dB */
    assert_true(sel[2] < sel[1]);
}

/* LA at the closest point of a pass in free field without absorption equals /predict's dBA straight below at that
 * distance (the same flight, the tip-path plane held level so that the direction is exactly the grid's nadir) */
static double la_overhead(int radius, double y)
{
    char b[2048];
    snprintf(
        b, sizeof b,
        "{\"model_id\":1,\"trajectory\":{\"time_s\":[0,20],\"x_m\":[-310,310],\"y_m\":[0,0],\"z_m\":[150,150],"
        "\"airspeed_m_s\":31,\"flight_path_deg\":0,\"mass_kg\":1450,\"rotor_rpm\":394,\"pitch_deg\":0,"
        "\"roll_deg\":0},\"ground\":{\"type\":\"none\"},\"ambient\":{\"absorption\":false},"
        "\"receivers\":[{\"x_m\":0,\"y_m\":%g,\"z_m\":0}],\"options\":{\"samples\":1024,\"emission_step_s\":0.5,%s}}",
        y, radius ? "\"source_radius_m\":150" : "\"history\":true");
    json_t *doc = run(b);
    /* emission 20 (tau = 10 s) is overhead: x = 0 */
    json_t *hl =
        json_object_get(json_object_get(json_array_get(json_object_get(doc, "receivers"), 0), "history"), "la_dba");
    double lamax = json_number_value(json_array_get(hl, 20));
    json_decref(doc);
    return lamax;
}

/* /predict's dBA at a hub-frame direction and radius, the flight of the passes below */
static double predict_dba(double az, double el, double r)
{
    api_response res;
    memset(&res, 0, sizeof res);
    /* the flight at the pass's altitude bin (150 m rounds to 200 m: the ISA density the footprint's condition has) */
    json_t *pb =
        json_pack("{s:i,s:{s:f,s:f,s:f,s:f,s:f},s:[{s:f,s:f,s:f}],s:i}", "model_id", 1, "flight", "airspeed_m_s", 31.0,
                  "flight_path_deg", 0.0, "mass_kg", 1450.0, "rotor_rpm", 394.0, "altitude_m", 200.0, "observers",
                  "azimuth_deg", az, "elevation_deg", el, "radius_m", r, "samples", 1024);
    api_request req = {.method = "POST", .path = "/predict", .body = pb, .content_type = "application/json"};
    assert_int_equal(api_dispatch(&ctx, &req, &res), 200);
    double dba = json_number_value(
        json_object_get(json_object_get(json_array_get(json_object_get(res.json, "observers"), 0), "metrics"), "dba"));
    api_response_clear(&res);
    json_decref(pb);
    return dba;
}

static void test_consistency(void **state)
{
    (void)state;
    double lamax = la_overhead(1, 0), ldef = la_overhead(0, 0), dba = predict_dba(0, 90, 150);
    printf("LA at the closest point %.2f dBA (source evaluated at 150 m), %.2f (at the default 60 m, spread to 150 m); "
           "/predict dBA 150 m straight below %.2f\n",
           lamax, ldef, dba);
    /* the same field: only the harmonics outside the band range (8.9 Hz .. 11.2 kHz) and the Nyquist bin differ */
    assert_true(fabs(lamax - dba) < 0.1);
    /* spreading from the source radius: the near field of a 5 m rotor at 60 m is small */
    assert_true(fabs(ldef - dba) < 0.5);
    /* between grid directions: a receiver 33.25 m to the right of the track (south of an eastbound pass) sees the
     * hub at 77.5 deg below the plane on the advancing side (azimuth 90), midway between the 75 and 80 deg rows */
    double yoff = -150 * tan(12.5 * M_PI / 180), lmid = la_overhead(1, yoff);
    double dmid = predict_dba(90, 77.5, sqrt(150 * 150 + yoff * yoff));
    printf("between grid rows (77.5 deg): footprint %.2f dBA, /predict %.2f dBA (bilinear-in-energy error %+.2f dB; "
           "the retreating side's direction would read %.2f)\n",
           lmid, dmid, lmid - dmid, predict_dba(270, 77.5, sqrt(150 * 150 + yoff * yoff)));
    assert_true(fabs(lmid - dmid) < 0.5);
}

/* Doc 32 / NORAH2: a stored .hem (FREEFIELD 2: levels at POLDIST 60 m with the absorption to it) of an
 * omnidirectional source, re-propagated along a level flyover over hard ground to a receiver on the ground, against
 * Doc 32's own formulas computed here: per band L(r) = L(60) + 20 lg(60 / r) - alpha (r - 60), +6.02 dB for the
 * coherent ground reflection at a receiver on the ground, A-weighting at the band centre, the energy summed over
 * the pass (dt 0.01 s). */
static void test_doc32(void **state)
{
    (void)state;
    static char hem[200000];
    size_t n = 0;
    double lvl[31];
    for (int k = 0; k < 31; k++) lvl[k] = k <= 23 ? 80.0 - 0.3 * k : 50.0; /* falling to 2 kHz, low above */
    n += (size_t)snprintf(hem + n, sizeof hem - n,
                          "POLDIST 60\nFREEFIELD 2\nTAMB 298.15\nRELHUM 70\nPAMB 101325\nNOVALUE -999\nACSPEED 60\n"
                          "GAMM 0\nTHETAOBSAC 19\n");
    for (int i = 0; i < 19; i++) n += (size_t)snprintf(hem + n, sizeof hem - n, "%d%s", 10 * i, i < 18 ? " " : "\n");
    n += (size_t)snprintf(hem + n, sizeof hem - n, "PHIOBSAC 19\n");
    for (int i = 0; i < 19; i++)
        n += (size_t)snprintf(hem + n, sizeof hem - n, "%d%s", -90 + 10 * i, i < 18 ? " " : "\n");
    n += (size_t)snprintf(hem + n, sizeof hem - n, "NFREQ 31\n");
    for (int k = 0; k < 31; k++)
        n += (size_t)snprintf(hem + n, sizeof hem - n, "%g%s", bands_nominal_hz(k), k < 30 ? " " : "\n");
    for (int p = 0; p < 19; p++) {
        n += (size_t)snprintf(hem + n, sizeof hem - n, "PHIOBSAC = %d\n", -90 + 10 * p);
        for (int t = 0; t < 19; t++) {
            n += (size_t)snprintf(hem + n, sizeof hem - n, "%d", 10 * t);
            for (int k = 0; k < 31; k++) n += (size_t)snprintf(hem + n, sizeof hem - n, " %.2f", lvl[k]);
            n += (size_t)snprintf(hem + n, sizeof hem - n, "\n");
        }
    }
    api_response res;
    memset(&res, 0, sizeof res);
    api_request req = {.method = "POST",
                       .path = "/hemispheres",
                       .raw_body = hem,
                       .raw_len = n,
                       .content_type = "text/plain",
                       .query = "name=omni"};
    api_dispatch(&ctx, &req, &res);
    if (res.status != 201) {
        char *d = json_dumps(res.json, 0);
        fprintf(stderr, "import: %d %s\n", res.status, d ? d : "");
        free(d);
    }
    assert_int_equal(res.status, 201);
    long long id = json_integer_value(json_object_get(res.json, "id"));
    api_response_clear(&res);
    const double h = 150, v = 20, half = 1200;
    char b[2048];
    snprintf(b, sizeof b,
             "{\"hemispheres\":[%lld],\"trajectory\":{\"time_s\":[0,%g],\"x_m\":[%g,%g],\"y_m\":[0,0],"
             "\"z_m\":[%g,%g]},\"ambient\":{\"temperature_k\":298.15,\"relative_humidity_pct\":70},"
             "\"ground\":{\"type\":\"hard\"},\"receivers\":[{\"x_m\":0,\"y_m\":0,\"z_m\":0}],"
             "\"options\":{\"history\":false}}",
             id, 2 * half / v, -half, half, h, h);
    json_t *doc = run(b);
    double sel = metric(json_array_get(json_object_get(doc, "receivers"), 0), "sel_dba");
    json_decref(doc);
    double e = 0;
    for (double tau = -half / v; tau <= half / v; tau += 0.01) {
        double x = v * tau, r = sqrt(x * x + h * h);
        for (int k = 0; k < 31; k++) {
            double f = bands_center_hz(k), a = bands_absorption_db_m(f, 298.15, 70, 101325);
            double l = lvl[k] + 20 * log10(60 / r) - a * (r - 60) + 20 * log10(2.0) + metrics_a_weighting_db(f);
            e += pow(10, l / 10) * 0.01;
        }
    }
    double expect = 10 * log10(e);
    printf("Doc 32 re-propagation of a stored .hem: SEL %.2f dBA, Doc 32's formulas %.2f dBA\n", sel, expect);
    assert_true(fabs(sel - expect) < 0.2);
    /* side by side with the model: the measured block and model - measured at each receiver */
    char tr[512];
    level_pass(tr, sizeof tr, 150, 600);
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"hemispheres\":[%lld],\"trajectory\":%s,\"ground\":{\"type\":\"hard\"},"
             "\"receivers\":[{\"x_m\":0,\"y_m\":0,\"z_m\":0}],\"options\":{\"history\":false,\"emission_step_s\":1}}",
             id, tr);
    doc = run(b);
    double sm = metric(json_array_get(json_object_get(doc, "receivers"), 0), "sel_dba");
    json_t *hb = json_object_get(doc, "hemispheres");
    double sh = metric(json_array_get(json_object_get(hb, "receivers"), 0), "sel_dba");
    double dd = metric(json_array_get(json_object_get(hb, "delta_model_minus_measured"), 0), "sel_dba");
    printf("side by side: model %.2f dBA, measured hemisphere %.2f dBA, delta %+.2f\n", sm, sh, dd);
    assert_true(isfinite(sm) && isfinite(sh) && fabs(dd - (sm - sh)) < 1e-9);
    json_decref(doc);
}

static void test_formats_and_job(void **state)
{
    (void)state;
    char tr[512], b[2048];
    level_pass(tr, sizeof tr, 150, 300);
    snprintf(
        b, sizeof b,
        "{\"model_id\":1,\"trajectory\":%s,\"grid\":{\"x_min_m\":-100,\"x_max_m\":100,\"y_min_m\":0,\"y_max_m\":100,"
        "\"step_m\":100},\"options\":{\"emission_step_s\":2.0}}",
        tr);
    api_response res;
    assert_int_equal(post_q(b, "format=csv", &res), 200);
    assert_non_null(res.text);
    assert_true(strncmp(res.text, "y_m,x_m,sel_dba,lamax_dba\n", 26) == 0);
    int lines = 0;
    for (const char *p = res.text; *p; p++) lines += *p == '\n';
    assert_int_equal(lines, 1 + 6);
    api_response_clear(&res);
    /* large: 41 x 41 receivers x 40 emission times */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":%s,\"grid\":{\"x_min_m\":-1000,\"x_max_m\":1000,\"y_min_m\":-1000,"
             "\"y_max_m\":1000,\"step_m\":50}}",
             tr);
    assert_int_equal(post_q(b, NULL, &res), 202);
    long long jid = json_integer_value(json_object_get(res.json, "job_id"));
    assert_true(jid > 0);
    api_response_clear(&res);
    /* the job runs to its end with the answer as its result */
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    db_job_row row;
    assert_int_equal(api_job_claim(&ctx, c, "test:1:1", &row), 1);
    assert_int_equal(row.id, jid);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:1", .stop = &stop, .lease_s = 60};
    assert_int_equal(api_job_run(&ctx, c, &row, &env), API_JOB_DONE);
    api_job_row_clear(&row);
    db_job_row done;
    assert_int_equal(db_job_get(c, jid, &done), DB_OK);
    assert_string_equal(done.state, "succeeded");
    json_t *result = json_loads(done.result_json, 0, NULL);
    json_t *gs = json_object_get(json_object_get(result, "grid"), "sel_dba");
    assert_int_equal(json_array_size(gs), 41);
    assert_int_equal(json_array_size(json_array_get(gs, 0)), 41);
    json_decref(result);
    db_job_clear(&done);
}

/* SEL and LAmax at each receiver of two answers: the largest difference (dB). */
static double max_diff(const json_t *a, const json_t *b)
{
    const json_t *ra = json_object_get(a, "receivers"), *rb = json_object_get(b, "receivers");
    assert_int_equal(json_array_size(ra), json_array_size(rb));
    double d = 0;
    for (size_t i = 0; i < json_array_size(ra); i++)
        for (int m = 0; m < 2; m++) {
            const char *k = m ? "lamax_dba" : "sel_dba";
            double x = metric(json_array_get(ra, i), k), y = metric(json_array_get(rb, i), k);
            assert_true(isfinite(x) && isfinite(y));
            d = fmax(d, fabs(x - y));
        }
    return d;
}

static void test_segments(void **state)
{
    (void)state;
    static const char *rec =
        "\"receivers\":[{\"x_m\":0,\"y_m\":0},{\"x_m\":-400,\"y_m\":200},{\"x_m\":500,\"y_m\":-300}],"
        "\"options\":{\"emission_step_s\":1.0}";
    static const char *q = "\"airspeed_m_s\":30.9,\"mass_kg\":1450,\"rotor_rpm\":394";
    char tr[512], b[4096];
    level_pass(tr, sizeof tr, 150, 600);
    snprintf(b, sizeof b, "{\"model_id\":1,\"trajectory\":%s,%s}", tr, rec);
    json_t *pts = run(b);
    /* one segment: the same line, its duration from the airspeed (1200 m / 30.9 m/s) */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":-600,\"y_m\":0,\"z_m\":150},\"segments\":["
             "{\"x_m\":600,\"y_m\":0,\"z_m\":150,\"flight_path_deg\":0,%s}]},%s}",
             q, rec);
    json_t *one = run(b);
    /* two segments meeting at x = 0; the second inherits every quantity */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":-600,\"y_m\":0,\"z_m\":150},\"segments\":["
             "{\"x_m\":0,\"y_m\":0,\"z_m\":150,\"flight_path_deg\":0,%s},{\"x_m\":600,\"y_m\":0,\"z_m\":150}]},%s}",
             q, rec);
    json_t *two = run(b);
    double d1 = max_diff(pts, one), d2 = max_diff(pts, two);
    printf("segments vs points: one segment %.4f dB, two segments %.4f dB (SEL %.2f dBA under the track); "
           "emission times %lld / %lld / %lld\n",
           d1, d2, metric(json_array_get(json_object_get(pts, "receivers"), 0), "sel_dba"),
           (long long)json_integer_value(json_object_get(pts, "emission_times")),
           (long long)json_integer_value(json_object_get(one, "emission_times")),
           (long long)json_integer_value(json_object_get(two, "emission_times")));
    assert_true(d1 < 0.01 && d2 < 0.01);
    assert_int_equal(json_integer_value(json_object_get(one, "emission_times")),
                     json_integer_value(json_object_get(pts, "emission_times")));
    assert_int_equal(json_integer_value(json_object_get(two, "source_evaluations")), 1);
    json_decref(one), json_decref(two), json_decref(pts);
    /* a 6 degree descent without flight_path_deg: the angle from the geometry on both forms */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"time_s\":[0,%.17g],\"x_m\":[-600,600],\"y_m\":[0,0],"
             "\"z_m\":[276.1,150],%s},%s}",
             sqrt(1200.0 * 1200.0 + 126.1 * 126.1) / 30.9, q, rec);
    pts = run(b);
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":-600,\"y_m\":0,\"z_m\":276.1},\"segments\":["
             "{\"x_m\":600,\"y_m\":0,\"z_m\":150,%s}]},%s}",
             q, rec);
    one = run(b);
    d1 = max_diff(pts, one);
    printf("descent segment vs points: %.4f dB\n", d1);
    assert_true(d1 < 0.01);
    json_decref(one), json_decref(pts);
    /* faults name the segment's field */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":0,\"y_m\":0,\"z_m\":150},\"segments\":["
             "{\"x_m\":0,\"y_m\":0,\"z_m\":150,%s}]},%s}",
             q, rec);
    expect_problem(b, 422, "trajectory.segments[0].duration_s"); /* zero length: no duration from the airspeed */
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":0,\"y_m\":0,\"z_m\":150},\"segments\":["
             "{\"x_m\":100,\"y_m\":0,\"z_m\":150,%s},{\"x_m\":200,\"y_m\":0,\"z_m\":150,\"bank_deg\":10}]},%s}",
             q, rec);
    expect_problem(b, 422, "trajectory.segments[1].bank_deg");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":0,\"y_m\":0,\"z_m\":150},\"segments\":["
             "{\"x_m\":100,\"y_m\":0,%s}]},%s}",
             q, rec);
    expect_problem(b, 422, "trajectory.segments[0].z_m");
    snprintf(b, sizeof b, "{\"model_id\":1,\"trajectory\":{\"segments\":[{\"x_m\":100,\"y_m\":0,\"z_m\":150,%s}]},%s}",
             q, rec);
    expect_problem(b, 422, "trajectory.start");
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"start\":{\"x_m\":0,\"y_m\":0,\"z_m\":150},\"time_s\":[0,1],"
             "\"segments\":[{\"x_m\":100,\"y_m\":0,\"z_m\":150,%s}]},%s}",
             q, rec);
    expect_problem(b, 422, "trajectory.time_s");
}

/* options.source_plane "given": the source's condition at the trajectory's tip-path plane, as /process makes a
 * dataset's from a given attitude: alpha_TPP = pitch - flight path (here 0), mu = V cos(alpha) / V_tip (the trim's mu
 * scaled by cos(alpha) / cos(alpha_trim)), C_T and M_tip kept, and lambda satisfying eq. 2.19,
 * tan(alpha) = (C_T / (2 sqrt(lambda^2 + mu^2)) - lambda) / mu; "trim" (the default) keeps the trim's plane */
static json_t *plane_condition(const char *plane)
{
    char b[1024];
    snprintf(b, sizeof b,
             "{\"model_id\":1,\"trajectory\":{\"time_s\":[0,20],\"x_m\":[-310,310],\"y_m\":[0,0],\"z_m\":[150,150],"
             "\"airspeed_m_s\":31,\"flight_path_deg\":0,\"mass_kg\":1450,\"rotor_rpm\":394,\"pitch_deg\":-1.5,"
             "\"roll_deg\":0},\"receivers\":[{\"x_m\":0,\"y_m\":0}],\"options\":{\"source_plane\":\"%s\","
             "\"emission_step_s\":2,\"history\":false}}",
             plane);
    json_t *doc = run(b);
    assert_int_equal(json_array_size(json_object_get(doc, "sources")), 1);
    json_t *c = json_incref(json_object_get(json_array_get(json_object_get(doc, "sources"), 0), "condition"));
    json_decref(doc);
    return c;
}

static void test_source_plane(void **state)
{
    (void)state;
    json_t *ct = plane_condition("trim"), *cg = plane_condition("given");
    double at = json_number_value(json_object_get(ct, "alpha_tpp_deg")),
           ag = json_number_value(json_object_get(cg, "alpha_tpp_deg"));
    double mu = json_number_value(json_object_get(cg, "mu")), lam = json_number_value(json_object_get(cg, "lambda")),
           c_t = json_number_value(json_object_get(cg, "ct")), a = ag * M_PI / 180;
    printf("source plane: trim %.3f deg (lambda %.5f), given %.3f deg (lambda %.5f)\n", at,
           json_number_value(json_object_get(ct, "lambda")), ag, lam);
    assert_true(fabs(at + 1.5) > 0.5); /* the trim's plane is another one: the check below means something */
    assert_true(fabs(ag + 1.5) < 1e-9);
    assert_true(fabs(mu / json_number_value(json_object_get(ct, "mu")) - cos(a) / cos(at * M_PI / 180)) < 1e-9);
    assert_true(fabs(c_t - json_number_value(json_object_get(ct, "ct"))) < 1e-12);
    assert_true(fabs(json_number_value(json_object_get(cg, "mach_hover")) -
                     json_number_value(json_object_get(ct, "mach_hover"))) < 1e-12);
    assert_true(fabs(tan(a) - (c_t / (2 * sqrt(lam * lam + mu * mu)) - lam) / mu) < 1e-6);
    json_decref(ct);
    json_decref(cg);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_validation),  cmocka_unit_test(test_flyover),      cmocka_unit_test(test_ground),
        cmocka_unit_test(test_consistency), cmocka_unit_test(test_doc32),        cmocka_unit_test(test_formats_and_job),
        cmocka_unit_test(test_segments),    cmocka_unit_test(test_source_plane),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
