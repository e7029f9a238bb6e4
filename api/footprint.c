/* footprint.c — POST /footprint (see footprint.h; issue 17).
 *
 * The request (CONTRACT.md; every field below is optional unless marked):
 *   model_id | hemispheres[] (ids of stored measured hemispheres) — at least one; both: side by side;
 *   trajectory (required): time_s[], x_m[], y_m[], z_m[] (ground frame, z above ground), and per point
 *     or constant airspeed_m_s, flight_path_deg, mass_kg, rotor_rpm (required with model_id),
 *     bank_deg (0), heading_deg (track direction), pitch_deg + roll_deg (tip-path plane; from trim
 *     unless given), accel_m_s2 (0), hemisphere_index (0: which of hemispheres[] a point uses);
 *     or start {x_m, y_m, z_m, time_s} + segments[] {x_m, y_m, z_m (its end), duration_s, quantities} (segments_expand);
 *   ambient: temperature_k (288.15), pressure_pa (101325), relative_humidity_pct (70),
 *     elevation_m (0: the ground's altitude for the ISA atmosphere of the trim), absorption (true);
 *   ground: type "soft" (default) | "hard" | "none", flow_resistivity_pa_s_m2 (200000, grassland),
 *     receiver_height_m (1.2: receivers without z_m);
 *   receivers[] {label, x_m, y_m, z_m} and/or grid {x_min_m, x_max_m, y_min_m, y_max_m, step_m, height_m};
 *   metrics[] of sel_dba, lamax_dba, lasmax_dba, epnl_db, time_above_s (default sel_dba, lamax_dba);
 *   thresholds_dba[] (time_above_s; default 65);
 *   contours {metric (sel_dba), levels_db[]} (grid only; default every 5 dB inside the grid's range);
 *   alternatives[] {name, trajectory}: other paths on the same receivers;
 *   options {emission_step_s 0.5, azimuth_step_deg 10, elevation_step_deg 5, samples 256, estimator,
 *     history (true: LA(t) per receiver), source_radius_m, source_plane ("trim": the source's condition from
 *     trim, pitch_deg / roll_deg orient its radiation only; "given": the condition at the given pitch_deg, alpha_TPP =
 *     pitch - flight path, mu = V cos(alpha) / V_tip and lambda from eq. 2.19, as /process makes a dataset's condition
 *     from a given attitude: the source a model identified from that dataset was fitted at)}.
 *
 * Physics per trajectory: emission times every emission_step_s on the track spline (engine/flight/track,
 * as /process); the flight quantities linearly interpolated there; each point's flight rounded to the
 * condition key (airspeed 0.5 m/s, flight path 0.25 deg, mass 5 kg, rpm 0.5, bank 1 deg, accel 0.1 m/s^2,
 * altitude 100 m: ~1 % in ISA density) — a steady path is one key; per distinct key the condition and the estimated params come
 * from /predict itself (api_predict in-process, the same flight -> trim -> estimator path), and the
 * model's source is evaluated ONCE on a hub-frame direction grid (azimuth every azimuth_step_deg,
 * elevation -30..90 deg every elevation_step_deg, radius source_radius_m (max(60 m, 10 R): NORAH2's POLDIST), compute_grid_eval as
 * /hemisphere does), its rotor harmonics 1..samples/2-1 as tones (mean square A^2/2). Between grid
 * directions each harmonic's mean square is interpolated bilinearly (engine/propagation/footprint.h): midway
 * between two elevation rows (77.5 deg, Bell 206B3) it reads /predict's dBA there to 0.01 dB (test_footprint).
 * The tip-path plane: heading, pitch = alpha_TPP + flight path (nose down < 0, as /process derives it
 * from trim) and roll = bank unless given. Measured hemispheres (the RNM / NORAH2 way): their lossless
 * band levels on the same grid (api_hemisphere_band_grid), elevation 0..90 in their own track frame
 * (heading, pitch = flight path, roll = bank), each band centre a tone. Then per receiver
 * footprint_receiver (retarded time, Doppler, spreading, absorption, ground, A-weighting) and the
 * metrics of engine/propagation/levels.h; EPNL from the band levels resampled at 0.5 s.
 *
 * Answer: {"receivers": [{label, x_m, y_m, z_m, <metrics>, "history": {"time_s", "la_dba"}}],
 *  "grid": {"x_m", "y_m", <metric>: [[...]] (grid.<metric>[i][j] at y_m[i], x_m[j])},
 *  "contours": GeoJSON FeatureCollection (per level a MultiPolygon of the region where the metric is at or
 *   above the level: marching-squares segments joined into closed rings, engine/propagation/contour.h, and
 *   area_m2 its area, the shoelace sum over the rings), "sources": the conditions used,
 *  "alternatives": [{name, receivers, grid, contours, delta: {receivers: [...], contour_areas_m2}}],
 *  "hemispheres": {...the same from the measured hemispheres, and delta model - measured}}.
 * ?format=csv: the grid as CSV (y_m, x_m, metrics); ?format=geojson: the contours alone. */
#include "api/footprint.h"
#include "api/handlers.h"
#include "api/compute.h"
#include "api/hemispheres.h"
#include "api/validate.h"
#include "engine/atmosphere.h"
#include "engine/flight/dedoppler.h"
#include "engine/flight/track.h"
#include "engine/propagation/contour.h"
#include "engine/propagation/footprint.h"
#include "engine/propagation/levels.h"
#include "engine/signal/bands.h"
#include "engine/signal/units.h"
#include "engine/trim.h"

#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FP_MAX_HEMI   16
#define FP_MAX_THR    8
#define FP_MAX_LEVEL  32
#define FP_MAX_ALT    8
#define FP_EL_MIN_DEG (-30.0) /* the lowest elevation of a model source grid (below the tip-path plane > 0) */

enum { Q_AIRSPEED, Q_FPA, Q_MASS, Q_RPM, Q_BANK, Q_HEADING, Q_PITCH, Q_ROLL, Q_ACCEL, Q_HEMI, Q_N };
static const char *const q_names[Q_N] = {"airspeed_m_s", "flight_path_deg", "mass_kg",   "rotor_rpm",
                                         "bank_deg",     "heading_deg",     "pitch_deg", "roll_deg",
                                         "accel_m_s2",   "hemisphere_index"};

enum { M_SEL, M_LAMAX, M_LASMAX, M_EPNL, M_TA, M_NBASE = M_TA };
static const char *const m_names[] = {"sel_dba", "lamax_dba", "lasmax_dba", "epnl_db", "time_above_s"};

typedef struct {
    int n;
    double *t, *x, *y, *z;
    double *q[Q_N]; /* [n] each, or NULL when not given */
    char name[64];
} fp_traj;

typedef struct {
    long long model_id;
    int nhemi;
    long long hemi[FP_MAX_HEMI];
    fp_traj traj;
    int nalt;
    fp_traj alt[FP_MAX_ALT];
    double t_k, p_pa, rh, elev_m;
    int absorption;
    footprint_ground ground;
    double sigma, rec_h;
    int nrec;
    double (*rec)[3];
    char (*label)[64];
    int has_grid, nx, ny;
    double gx0, gy0, gstep, gh;
    int want[M_TA + 1];
    int nthr;
    double thr[FP_MAX_THR];
    int contour_metric, nlev;
    double lev[FP_MAX_LEVEL];
    double step_s, az_step, el_step, src_r;
    int samples, history;
    int plane_given; /* options.source_plane "given": the source's condition at the given pitch_deg (not the trim's) */
    int campaign;    /* "campaign": true: one child job per trajectory (api/campaign.h) */
    const json_t *estimator;
} fp_req;

static void traj_free(fp_traj *t)
{
    free(t->t);
    for (int k = 0; k < Q_N; k++) free(t->q[k]);
    memset(t, 0, sizeof *t);
}

static void req_free(fp_req *r)
{
    traj_free(&r->traj);
    for (int k = 0; k < r->nalt; k++) traj_free(&r->alt[k]);
    free(r->rec);
    free(r->label);
    memset(r, 0, sizeof *r);
}

/* ---- parsing ---- */

static int num_array(const json_t *o, const char *key, const char *path, int n, double lo, double hi, double *out,
                     int *len, api_invalid *e)
{
    char f[200];
    api_path(f, sizeof f, "%s.%s", path, key);
    const json_t *a = json_object_get(o, key);
    if (!json_is_array(a)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an array of numbers", f);
    int m = (int)json_array_size(a);
    if ((n > 0 && m != n) || m < 2 || m > FOOTPRINT_MAX_POINTS)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s has %d values; %s", f, m,
                               n > 0 ? "it needs as many as time_s" : "2 to 20000 are accepted");
    for (int i = 0; i < m; i++) {
        const json_t *x = json_array_get(a, (size_t)i);
        double v = json_number_value(x);
        if (!json_is_number(x) || !isfinite(v) || v < lo || v > hi)
            return api_invalid_set(e, API_P_VALIDATION, f, "%s[%d] must be a number in [%g, %g]", f, i, lo, hi);
        if (out) out[i] = v;
    }
    if (len) *len = m;
    return 0;
}

/* A quantity given as a number or an array along the path: out[n] (malloc'd) or NULL when absent. */
static int quantity(const json_t *o, const char *key, const char *path, int n, double lo, double hi, double **out,
                    api_invalid *e)
{
    const json_t *v = json_object_get(o, key);
    *out = NULL;
    if (!v) return 0;
    double *a = malloc(sizeof(double) * (size_t)n);
    if (!a) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    *out = a;
    if (json_is_number(v)) {
        double x = json_number_value(v);
        char f[200];
        api_path(f, sizeof f, "%s.%s", path, key);
        if (!isfinite(x) || x < lo || x > hi)
            return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a number in [%g, %g]", f, lo, hi);
        for (int i = 0; i < n; i++) a[i] = x;
        return 0;
    }
    return num_array(o, key, path, n, lo, hi, a, NULL, e);
}

#define FP_SEG_DT_S 1.0 /* the longest time between the points a straight segment is expanded to */

/* trajectory.segments[] (with trajectory.start {time_s (0), x_m, y_m, z_m}): each segment a straight line to its end
 * {x_m, y_m, z_m} in duration_s (default: its length / airspeed_m_s), the quantities of q_names constant along it
 * (given on a segment, they hold for the following ones until given again). Expanded to the equivalent point path:
 * points every <= FP_SEG_DT_S along each segment with the segment's quantities, so a quantity that changes between
 * two segments changes linearly over the last sub-step of the first. *out is the point-form object. */
static int segments_expand(const json_t *j, const char *path, json_t **out, api_invalid *e)
{
    static const char *const known[] = {"start", "segments", NULL};
    static const char *const sknown[] = {
        "x_m",       "y_m",      "z_m",         "duration_s", "airspeed_m_s", "flight_path_deg", "mass_kg",
        "rotor_rpm", "bank_deg", "heading_deg", "pitch_deg",  "roll_deg",     "accel_m_s2",      "hemisphere_index",
        NULL};
    static const char *const pknown[] = {"time_s", "x_m", "y_m", "z_m", NULL};
    char f[200];
    *out = NULL;
    if (api_only_keys_v(j, path, known, e)) return e->status;
    const json_t *st = json_object_get(j, "start"), *sg = json_object_get(j, "segments");
    api_path(f, sizeof f, "%s.start", path);
    if (!json_is_object(st))
        return api_invalid_set(e, API_P_VALIDATION, f, "%s {x_m, y_m, z_m} is required with segments", f);
    if (api_only_keys_v(st, f, pknown, e)) return e->status;
    double p0[4] = {0, 0, 0, 0}; /* time, x, y, z */
    for (int c = 0; c < 4; c++) {
        const json_t *v = json_object_get(st, pknown[c]);
        api_path(f, sizeof f, "%s.start.%s", path, pknown[c]);
        if (!v && c == 0) continue;
        if (!json_is_number(v) || !isfinite(json_number_value(v)))
            return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a number", f);
        p0[c] = json_number_value(v);
    }
    api_path(f, sizeof f, "%s.segments", path);
    int ns = json_is_array(sg) ? (int)json_array_size(sg) : 0;
    if (ns < 1 || ns > 1000)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an array of 1..1000 segments", f);
    json_t *o = json_object(), *arr[4 + Q_N] = {0};
    if (!o) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    *out = o;
    int have[Q_N] = {0};
    double cur[Q_N] = {0}, pos[4];
    memcpy(pos, p0, sizeof pos);
    for (int c = 0; c < 4; c++) json_object_set_new(o, pknown[c], arr[c] = json_array());
    for (int k = 0; k < Q_N; k++)
        if (json_object_get(json_array_get(sg, 0), q_names[k]))
            json_object_set_new(o, q_names[k], arr[4 + k] = json_array());
    for (int s = 0; s < ns; s++) {
        const json_t *g = json_array_get(sg, (size_t)s);
        api_path(f, sizeof f, "%s.segments[%d]", path, s);
        if (!json_is_object(g)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
        if (api_only_keys_v(g, f, sknown, e)) return e->status;
        double end[3];
        for (int c = 0; c < 3; c++) {
            const json_t *v = json_object_get(g, pknown[c + 1]);
            api_path(f, sizeof f, "%s.segments[%d].%s", path, s, pknown[c + 1]);
            if (!json_is_number(v) || !isfinite(json_number_value(v)))
                return api_invalid_set(e, API_P_VALIDATION, f, "%s (the segment's end) must be a number", f);
            end[c] = json_number_value(v);
        }
        for (int k = 0; k < Q_N; k++) {
            const json_t *v = json_object_get(g, q_names[k]);
            api_path(f, sizeof f, "%s.segments[%d].%s", path, s, q_names[k]);
            if (v && !json_is_number(v)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a number", f);
            if (v && !arr[4 + k])
                return api_invalid_set(e, API_P_VALIDATION, f, "%s: give %s on the first segment too", f, q_names[k]);
            if (v) cur[k] = json_number_value(v), have[k] = 1;
        }
        double len = sqrt((end[0] - pos[1]) * (end[0] - pos[1]) + (end[1] - pos[2]) * (end[1] - pos[2]) +
                          (end[2] - pos[3]) * (end[2] - pos[3]));
        const json_t *dv = json_object_get(g, "duration_s");
        double dur =
            dv ? json_number_value(dv) : (have[Q_AIRSPEED] && cur[Q_AIRSPEED] > 0 ? len / cur[Q_AIRSPEED] : NAN);
        api_path(f, sizeof f, "%s.segments[%d].duration_s", path, s);
        if ((dv && !json_is_number(dv)) || !isfinite(dur) || !(dur > 1e-3) || dur > 1e6)
            return api_invalid_set(
                e, API_P_VALIDATION, f,
                "%s must be a positive number (or give airspeed_m_s and a segment of non-zero length)", f);
        int m = (int)ceil(dur / FP_SEG_DT_S - 1e-9);
        if (m < 1) m = 1;
        if ((long)json_array_size(arr[0]) + m + 1 > FOOTPRINT_MAX_POINTS)
            return api_invalid_set(e, API_P_VALIDATION, f, "the segments expand to more than %d points (one each %g s)",
                                   FOOTPRINT_MAX_POINTS, FP_SEG_DT_S);
        /* the segment's start and its interior points carry its quantities; its end is the next one's start */
        for (int q = 0; q < m + (s == ns - 1); q++) {
            double u = (double)q / m;
            double pt[4] = {pos[0] + u * dur, pos[1] + u * (end[0] - pos[1]), pos[2] + u * (end[1] - pos[2]),
                            pos[3] + u * (end[2] - pos[3])};
            for (int c = 0; c < 4; c++) json_array_append_new(arr[c], json_real(pt[c]));
            for (int k = 0; k < Q_N; k++)
                if (arr[4 + k]) json_array_append_new(arr[4 + k], json_real(cur[k]));
        }
        pos[0] += dur, pos[1] = end[0], pos[2] = end[1], pos[3] = end[2];
    }
    return 0;
}

static int traj_parse(const json_t *j, const char *path, int need_flight, fp_traj *t, api_invalid *e)
{
    if (json_is_object(j) && json_object_get(j, "segments")) {
        json_t *pts = NULL;
        int rc = segments_expand(j, path, &pts, e);
        if (!rc) rc = traj_parse(pts, path, need_flight, t, e);
        json_decref(pts);
        return rc;
    }

    static const char *const known[] = {
        "time_s",   "x_m",         "y_m",       "z_m",      "airspeed_m_s", "flight_path_deg",  "mass_kg", "rotor_rpm",
        "bank_deg", "heading_deg", "pitch_deg", "roll_deg", "accel_m_s2",   "hemisphere_index", NULL};
    static const double lo[Q_N] = {0, -60, 1e-3, 1, -75, -1e5, -45, -75, -20, 0};
    static const double hi[Q_N] = {150, 60, 2e5, 1e5, 75, 1e5, 45, 75, 20, FP_MAX_HEMI - 1};
    if (!json_is_object(j)) return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object", path);
    if (api_only_keys_v(j, path, known, e)) return e->status;
    int n = 0;
    if (num_array(j, "time_s", path, 0, -1e7, 1e7, NULL, &n, e)) return e->status;
    t->n = n;
    t->t = malloc(sizeof(double) * (size_t)n * 4);
    if (!t->t) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    t->x = t->t + n, t->y = t->x + n, t->z = t->y + n;
    if (num_array(j, "time_s", path, n, -1e7, 1e7, t->t, NULL, e) ||
        num_array(j, "x_m", path, n, -1e6, 1e6, t->x, NULL, e) ||
        num_array(j, "y_m", path, n, -1e6, 1e6, t->y, NULL, e) || num_array(j, "z_m", path, n, 0.5, 2e4, t->z, NULL, e))
        return e->status;
    for (int i = 1; i < n; i++)
        if (!(t->t[i] > t->t[i - 1])) {
            char f[200];
            api_path(f, sizeof f, "%s.time_s", path);
            return api_invalid_set(e, API_P_VALIDATION, f, "%s[%d] must be later than the point before", f, i);
        }
    for (int k = 0; k < Q_N; k++)
        if (quantity(j, q_names[k], path, n, lo[k], hi[k], &t->q[k], e)) return e->status;
    for (int k = Q_AIRSPEED; need_flight && k <= Q_RPM; k++)
        if (!t->q[k] && k != Q_FPA) {
            char f[200];
            api_path(f, sizeof f, "%s.%s", path, q_names[k]);
            return api_invalid_set(e, API_P_VALIDATION, f, "%s is required with model_id (a number or an array)", f);
        }
    if ((t->q[Q_PITCH] != NULL) != (t->q[Q_ROLL] != NULL)) {
        char f[200];
        api_path(f, sizeof f, "%s.%s", path, t->q[Q_PITCH] ? "roll_deg" : "pitch_deg");
        return api_invalid_set(e, API_P_VALIDATION, f, "pitch_deg and roll_deg go together");
    }
    return 0;
}

static int metric_index(const char *s)
{
    for (int k = 0; s && k <= M_TA; k++)
        if (!strcmp(s, m_names[k])) return k;
    return -1;
}

static int parse_receivers(const json_t *a, fp_req *r, int extra, api_invalid *e)
{
    int n = a ? (int)json_array_size(a) : 0;
    if (a && (!json_is_array(a) || n < 1))
        return api_invalid_set(e, API_P_VALIDATION, "receivers", "receivers must be a non-empty array");
    long total = (long)n + extra;
    if (total > FOOTPRINT_MAX_RECEIVERS)
        return api_invalid_set(e, API_P_VALIDATION, a ? "receivers" : "grid",
                               "%ld receivers and grid points; at most %d", total, FOOTPRINT_MAX_RECEIVERS);
    r->nrec = n;
    r->rec = malloc(sizeof *r->rec * (size_t)(total ? total : 1));
    r->label = calloc((size_t)(n ? n : 1), sizeof *r->label);
    if (!r->rec || !r->label) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    static const char *const known[] = {"label", "x_m", "y_m", "z_m", NULL};
    for (int i = 0; i < n; i++) {
        const json_t *o = json_array_get(a, (size_t)i);
        char f[64];
        api_path(f, sizeof f, "receivers[%d]", i);
        if (!json_is_object(o)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
        if (api_only_keys_v(o, f, known, e) || api_number_v(o, "x_m", f, 1, 0, -1e6, 1e6, &r->rec[i][0], e) ||
            api_number_v(o, "y_m", f, 1, 0, -1e6, 1e6, &r->rec[i][1], e) ||
            api_number_v(o, "z_m", f, 0, r->rec_h, 0, 1e4, &r->rec[i][2], e))
            return e->status;
        const json_t *l = json_object_get(o, "label");
        if (l && (!json_is_string(l) || json_string_length(l) > 48)) {
            char lf[80];
            api_path(lf, sizeof lf, "%s.label", f);
            return api_invalid_set(e, API_P_VALIDATION, lf, "%s must be a string of at most 48 characters", lf);
        }
        if (l)
            snprintf(r->label[i], sizeof r->label[i], "%s", json_string_value(l));
        else
            snprintf(r->label[i], sizeof r->label[i], "r%d", i + 1);
    }
    return 0;
}

static int req_parse(const json_t *b, fp_req *r, api_invalid *e)
{
    static const char *const known[] = {
        "model_id", "hemispheres",    "trajectory", "ambient",      "ground",  "receivers", "grid",
        "metrics",  "thresholds_dba", "contours",   "alternatives", "options", "campaign",  NULL};
    memset(r, 0, sizeof *r);
    if (!json_is_object(b)) return api_invalid_set(e, API_P_VALIDATION, NULL, "the request body must be a JSON object");
    if (api_only_keys_v(b, "", known, e)) return e->status;
    const json_t *mid = json_object_get(b, "model_id"), *hs = json_object_get(b, "hemispheres");
    if (mid && (!json_is_integer(mid) || json_integer_value(mid) <= 0))
        return api_invalid_set(e, API_P_VALIDATION, "model_id", "model_id must be a positive integer");
    r->model_id = mid ? json_integer_value(mid) : 0;
    if (hs) {
        if (!json_is_array(hs) || json_array_size(hs) < 1 || json_array_size(hs) > FP_MAX_HEMI)
            return api_invalid_set(e, API_P_VALIDATION, "hemispheres",
                                   "hemispheres must be an array of 1..%d stored hemisphere ids", FP_MAX_HEMI);
        r->nhemi = (int)json_array_size(hs);
        for (int k = 0; k < r->nhemi; k++) {
            const json_t *v = json_array_get(hs, (size_t)k);
            if (!json_is_integer(v) || json_integer_value(v) <= 0) {
                char f[40];
                api_path(f, sizeof f, "hemispheres[%d]", k);
                return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a positive integer id", f);
            }
            r->hemi[k] = json_integer_value(v);
        }
    }
    if (!r->model_id && !r->nhemi)
        return api_invalid_set(e, API_P_VALIDATION, "model_id", "give model_id or hemispheres (or both)");
    if (!json_object_get(b, "trajectory"))
        return api_invalid_set(e, API_P_VALIDATION, "trajectory", "trajectory is required");
    if (traj_parse(json_object_get(b, "trajectory"), "trajectory", r->model_id != 0, &r->traj, e)) return e->status;
    /* ambient */
    const json_t *am = json_object_get(b, "ambient");
    static const char *const aknown[] = {"temperature_k", "pressure_pa", "relative_humidity_pct",
                                         "elevation_m",   "absorption",  NULL};
    if (am && (!json_is_object(am) || api_only_keys_v(am, "ambient", aknown, e)))
        return e->status ? e->status : api_invalid_set(e, API_P_VALIDATION, "ambient", "ambient must be an object");
    if (api_number_v(am, "temperature_k", "ambient", 0, ATMOSPHERE_T0, 200, 350, &r->t_k, e) ||
        api_number_v(am, "pressure_pa", "ambient", 0, ATMOSPHERE_P0, 3e4, 1.1e5, &r->p_pa, e) ||
        api_number_v(am, "relative_humidity_pct", "ambient", 0, 70, 0, 100, &r->rh, e) ||
        api_number_v(am, "elevation_m", "ambient", 0, 0, -500, 8000, &r->elev_m, e))
        return e->status;
    const json_t *ab = json_object_get(am, "absorption");
    if (ab && !json_is_boolean(ab))
        return api_invalid_set(e, API_P_VALIDATION, "ambient.absorption", "ambient.absorption must be true or false");
    r->absorption = ab ? json_is_true(ab) : 1;
    /* ground */
    const json_t *gr = json_object_get(b, "ground");
    static const char *const gknown[] = {"type", "flow_resistivity_pa_s_m2", "receiver_height_m", NULL};
    if (gr && (!json_is_object(gr) || api_only_keys_v(gr, "ground", gknown, e)))
        return e->status ? e->status : api_invalid_set(e, API_P_VALIDATION, "ground", "ground must be an object");
    const char *gt = json_string_value(json_object_get(gr, "type"));
    if (json_object_get(gr, "type") && (!gt || (strcmp(gt, "hard") && strcmp(gt, "soft") && strcmp(gt, "none"))))
        return api_invalid_set(e, API_P_VALIDATION, "ground.type", "ground.type must be hard, soft or none");
    r->ground = !gt || !strcmp(gt, "soft") ? FOOTPRINT_GROUND_SOFT
                : !strcmp(gt, "hard")      ? FOOTPRINT_GROUND_HARD
                                           : FOOTPRINT_GROUND_NONE;
    if (api_number_v(gr, "flow_resistivity_pa_s_m2", "ground", 0, 2e5, 1e3, 1e9, &r->sigma, e) ||
        api_number_v(gr, "receiver_height_m", "ground", 0, 1.2, 0, 100, &r->rec_h, e))
        return e->status;
    /* grid */
    const json_t *g = json_object_get(b, "grid");
    long ngrid = 0;
    if (g) {
        static const char *const known_g[] = {"x_min_m", "x_max_m", "y_min_m", "y_max_m", "step_m", "height_m", NULL};
        double x1, y1;
        if (!json_is_object(g)) return api_invalid_set(e, API_P_VALIDATION, "grid", "grid must be an object");
        if (api_only_keys_v(g, "grid", known_g, e) || api_number_v(g, "x_min_m", "grid", 1, 0, -1e6, 1e6, &r->gx0, e) ||
            api_number_v(g, "x_max_m", "grid", 1, 0, -1e6, 1e6, &x1, e) ||
            api_number_v(g, "y_min_m", "grid", 1, 0, -1e6, 1e6, &r->gy0, e) ||
            api_number_v(g, "y_max_m", "grid", 1, 0, -1e6, 1e6, &y1, e) ||
            api_number_v(g, "step_m", "grid", 1, 0, 0.1, 1e5, &r->gstep, e) ||
            api_number_v(g, "height_m", "grid", 0, r->rec_h, 0, 1e4, &r->gh, e))
            return e->status;
        if (!(x1 > r->gx0)) return api_invalid_set(e, API_P_VALIDATION, "grid.x_max_m", "x_max_m must exceed x_min_m");
        if (!(y1 > r->gy0)) return api_invalid_set(e, API_P_VALIDATION, "grid.y_max_m", "y_max_m must exceed y_min_m");
        double nxd = floor((x1 - r->gx0) / r->gstep + 1e-9) + 1, nyd = floor((y1 - r->gy0) / r->gstep + 1e-9) + 1;
        if (nxd * nyd > FOOTPRINT_MAX_RECEIVERS)
            return api_invalid_set(e, API_P_VALIDATION, "grid.step_m", "the grid has %.0f points; at most %d",
                                   nxd * nyd, FOOTPRINT_MAX_RECEIVERS);
        r->has_grid = 1, r->nx = (int)nxd, r->ny = (int)nyd;
        ngrid = (long)r->nx * r->ny;
    }
    const json_t *rc = json_object_get(b, "receivers");
    if (!rc && !g) return api_invalid_set(e, API_P_VALIDATION, "receivers", "give receivers[] or a grid (or both)");
    if (parse_receivers(rc, r, (int)ngrid, e)) return e->status;
    for (int i = 0; i < r->ny; i++)
        for (int j = 0; j < r->nx; j++) {
            double *p = r->rec[r->nrec + i * r->nx + j];
            p[0] = r->gx0 + j * r->gstep, p[1] = r->gy0 + i * r->gstep, p[2] = r->gh;
        }
    /* metrics */
    const json_t *ms = json_object_get(b, "metrics");
    if (ms) {
        if (!json_is_array(ms) || json_array_size(ms) < 1)
            return api_invalid_set(e, API_P_VALIDATION, "metrics", "metrics must be a non-empty array");
        for (size_t k = 0; k < json_array_size(ms); k++) {
            int m = metric_index(json_string_value(json_array_get(ms, k)));
            if (m < 0) {
                char f[40];
                api_path(f, sizeof f, "metrics[%zu]", k);
                return api_invalid_set(e, API_P_VALIDATION, f,
                                       "%s must be one of sel_dba, lamax_dba, lasmax_dba, epnl_db, time_above_s", f);
            }
            r->want[m] = 1;
        }
    } else {
        r->want[M_SEL] = r->want[M_LAMAX] = 1;
    }
    const json_t *th = json_object_get(b, "thresholds_dba");
    if (th) {
        if (!json_is_array(th) || json_array_size(th) < 1 || json_array_size(th) > FP_MAX_THR)
            return api_invalid_set(e, API_P_VALIDATION, "thresholds_dba", "thresholds_dba must hold 1..%d levels",
                                   FP_MAX_THR);
        r->nthr = (int)json_array_size(th);
        for (int k = 0; k < r->nthr; k++) {
            const json_t *v = json_array_get(th, (size_t)k);
            if (!json_is_number(v) || !isfinite(json_number_value(v)))
                return api_invalid_set(e, API_P_VALIDATION, "thresholds_dba", "thresholds_dba[%d] must be a number", k);
            r->thr[k] = json_number_value(v);
        }
    } else {
        r->nthr = 1, r->thr[0] = 65;
    }
    if (!r->want[M_TA]) r->nthr = 0;
    /* contours */
    const json_t *ct = json_object_get(b, "contours");
    r->contour_metric = r->want[M_SEL] ? M_SEL : r->want[M_LAMAX] ? M_LAMAX : r->want[M_LASMAX] ? M_LASMAX : M_EPNL;
    if (ct) {
        static const char *const cknown[] = {"metric", "levels_db", NULL};
        if (!json_is_object(ct) || api_only_keys_v(ct, "contours", cknown, e))
            return e->status ? e->status
                             : api_invalid_set(e, API_P_VALIDATION, "contours", "contours must be an object");
        if (!g) return api_invalid_set(e, API_P_VALIDATION, "contours", "contours need a grid");
        const json_t *cm = json_object_get(ct, "metric");
        if (cm) {
            int m = metric_index(json_string_value(cm));
            if (m < 0 || m == M_TA || !r->want[m])
                return api_invalid_set(e, API_P_VALIDATION, "contours.metric",
                                       "contours.metric must be one of the requested level metrics");
            r->contour_metric = m;
        }
        const json_t *lv = json_object_get(ct, "levels_db");
        if (lv) {
            if (!json_is_array(lv) || json_array_size(lv) < 1 || json_array_size(lv) > FP_MAX_LEVEL)
                return api_invalid_set(e, API_P_VALIDATION, "contours.levels_db",
                                       "contours.levels_db must hold 1..%d levels", FP_MAX_LEVEL);
            r->nlev = (int)json_array_size(lv);
            for (int k = 0; k < r->nlev; k++) {
                const json_t *v = json_array_get(lv, (size_t)k);
                if (!json_is_number(v) || !isfinite(json_number_value(v)))
                    return api_invalid_set(e, API_P_VALIDATION, "contours.levels_db",
                                           "contours.levels_db[%d] must be a number", k);
                r->lev[k] = json_number_value(v);
            }
        }
    }
    if (r->contour_metric == M_TA || !r->want[r->contour_metric]) r->contour_metric = -1;
    /* options */
    const json_t *op = json_object_get(b, "options");
    static const char *const oknown[] = {"emission_step_s", "azimuth_step_deg", "elevation_step_deg",
                                         "samples",         "estimator",        "history",
                                         "source_radius_m", "source_plane",     NULL};
    if (op && (!json_is_object(op) || api_only_keys_v(op, "options", oknown, e)))
        return e->status ? e->status : api_invalid_set(e, API_P_VALIDATION, "options", "options must be an object");
    long samples;
    if (api_number_v(op, "emission_step_s", "options", 0, 0.5, 0.01, 10, &r->step_s, e) ||
        api_number_v(op, "azimuth_step_deg", "options", 0, 10, 1, 45, &r->az_step, e) ||
        api_number_v(op, "elevation_step_deg", "options", 0, 5, 1, 30, &r->el_step, e) ||
        api_integer_v(op, "samples", "options", 0, 256, 32, 4096, &samples, e) ||
        api_number_v(op, "source_radius_m", "options", 0, 0, 1, 1e4, &r->src_r, e))
        return e->status;
    if (fmod(360.0, r->az_step) > 1e-9 || fmod(120.0, r->el_step) > 1e-9)
        return api_invalid_set(e, API_P_VALIDATION, "options.azimuth_step_deg",
                               "azimuth_step_deg must divide 360 and elevation_step_deg 120");
    r->samples = (int)samples & ~1;
    const json_t *hi = json_object_get(op, "history");
    if (hi && !json_is_boolean(hi))
        return api_invalid_set(e, API_P_VALIDATION, "options.history", "options.history must be true or false");
    r->history = hi ? json_is_true(hi) : 1;
    r->estimator = json_object_get(op, "estimator");
    if (r->estimator && !json_is_string(r->estimator))
        return api_invalid_set(e, API_P_VALIDATION, "options.estimator", "options.estimator must be a string");
    const json_t *pl = json_object_get(op, "source_plane");
    const char *pls = json_string_value(pl);
    if (pl && (!pls || (strcmp(pls, "trim") && strcmp(pls, "given"))))
        return api_invalid_set(e, API_P_VALIDATION, "options.source_plane",
                               "options.source_plane must be \"trim\" or \"given\"");
    r->plane_given = pls && !strcmp(pls, "given");
    /* alternatives */
    const json_t *al = json_object_get(b, "alternatives");
    if (al) {
        if (!json_is_array(al) || json_array_size(al) > FP_MAX_ALT)
            return api_invalid_set(e, API_P_VALIDATION, "alternatives", "alternatives must be an array of 0..%d",
                                   FP_MAX_ALT);
        for (size_t k = 0; k < json_array_size(al); k++) {
            const json_t *a = json_array_get(al, k);
            char f[64];
            api_path(f, sizeof f, "alternatives[%zu]", k);
            static const char *const alk[] = {"name", "trajectory", NULL};
            if (!json_is_object(a) || api_only_keys_v(a, f, alk, e))
                return e->status ? e->status : api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
            char tf[80];
            api_path(tf, sizeof tf, "%s.trajectory", f);
            r->nalt++;
            if (traj_parse(json_object_get(a, "trajectory"), tf, r->model_id != 0, &r->alt[k], e)) return e->status;
            const json_t *nm = json_object_get(a, "name");
            snprintf(r->alt[k].name, sizeof r->alt[k].name, "%s",
                     json_is_string(nm) ? json_string_value(nm) : "alternative");
            if (!json_is_string(nm)) snprintf(r->alt[k].name, sizeof r->alt[k].name, "alternative %zu", k + 1);
        }
    }
    /* a campaign fans the trajectories out to child jobs: without alternatives there is nothing to fan out */
    const json_t *cp = json_object_get(b, "campaign");
    if (cp && !json_is_boolean(cp))
        return api_invalid_set(e, API_P_VALIDATION, "campaign", "campaign must be true or false");
    r->campaign = json_is_true(cp);
    if (r->campaign && !r->nalt)
        return api_invalid_set(e, API_P_VALIDATION, "campaign",
                               "campaign: true needs alternatives (one child job per trajectory)");
    /* emission times */
    fp_traj *all[1 + FP_MAX_ALT] = {&r->traj};
    for (int k = 0; k < r->nalt; k++) all[k + 1] = &r->alt[k];
    for (int k = 0; k <= r->nalt; k++) {
        double span = all[k]->t[all[k]->n - 1] - all[k]->t[0];
        if (span / r->step_s + 1 > FOOTPRINT_MAX_EMISSIONS)
            return api_invalid_set(e, API_P_VALIDATION, "options.emission_step_s",
                                   "%.0f emission times on a trajectory; at most %d", span / r->step_s + 1,
                                   FOOTPRINT_MAX_EMISSIONS);
        if (all[k]->q[Q_HEMI])
            for (int i = 0; i < all[k]->n; i++)
                if ((int)all[k]->q[Q_HEMI][i] >= (r->nhemi ? r->nhemi : 1))
                    return api_invalid_set(e, API_P_VALIDATION, "trajectory.hemisphere_index",
                                           "hemisphere_index must name one of hemispheres[]");
    }
    return 0;
}

static long emission_count(const fp_traj *t, double step)
{
    return (long)floor((t->t[t->n - 1] - t->t[0]) / step + 1e-9) + 1;
}

/* ---- sources ---- */

typedef struct {
    double key[8];
    int hemi; /* -1: the model */
    footprint_source s;
    double *freq, *ms;
    json_t *info, *params; /* params: the model's, estimated at the condition */
    double alpha_tpp_deg;
    double el_need_deg; /* model: the lowest elevation (deg) a receiver sees it at */
} fp_src;

typedef struct {
    int n;
    fp_src v[FOOTPRINT_MAX_CONDITIONS + FP_MAX_HEMI];
} fp_srcs;

static void srcs_free(fp_srcs *s)
{
    for (int k = 0; k < s->n; k++) {
        free(s->v[k].freq);
        free(s->v[k].ms);
        json_decref(s->v[k].info);
        json_decref(s->v[k].params);
    }
    s->n = 0;
}

static double source_radius(const fp_req *r, const compute_inputs *in)
{
    return r->src_r > 0 ? r->src_r : fmax(60.0, 10 * in->rotor.r.radius_m);
}

/* Linear interpolation of q[n] at time t over times tt[n]. */
static double interp(const double *tt, const double *q, int n, double t)
{
    if (t <= tt[0]) return q[0];
    if (t >= tt[n - 1]) return q[n - 1];
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int m = (lo + hi) / 2;
        if (tt[m] <= t)
            lo = m;
        else
            hi = m;
    }
    double u = (t - tt[lo]) / (tt[hi] - tt[lo]);
    return q[lo] + u * (q[hi] - q[lo]);
}

/* The model's condition at the flight of key: /predict (in-process) for the condition and the estimated params; the
 * direction grid is evaluated later (model_grid), once the elevations the receivers see from this source are known. */
static int model_source(api_ctx *ctx, const fp_req *r, const double key[8], fp_src *out, api_response *res)
{
    json_t *flight = json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "airspeed_m_s", key[0], "flight_path_deg", key[1],
                               "mass_kg", key[2], "rotor_rpm", key[3], "bank_deg", key[4], "accel_m_s2", key[5],
                               "altitude_m", key[6], "isa_offset_k", 0.0);
    atmosphere_state st;
    if (flight && !atmosphere_isa(r->elev_m, 0, &st, NULL, 0))
        json_object_set_new(flight, "isa_offset_k", json_real(r->t_k - st.temperature_k));
    json_t *body = json_pack("{s:I,s:O,s:[{s:f,s:f,s:f}],s:i}", "model_id", (json_int_t)r->model_id, "flight", flight,
                             "observers", "azimuth_deg", 0.0, "elevation_deg", 30.0, "radius_m", 30.0, "samples", 32);
    if (!body) {
        json_decref(flight);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    if (r->estimator) json_object_set(body, "estimator", (json_t *)r->estimator);
    api_request preq = {.method = "POST", .path = "/predict", .body = body, .content_type = "application/json"};
    api_response pres = {0};
    api_predict(ctx, &preq, &pres);
    json_decref(body);
    if (pres.status != 200) {
        const char *d = json_string_value(json_object_get(pres.json, "detail"));
        const char *f = json_string_value(json_object_get(pres.json, "field"));
        int st2 = pres.status;
        api_problem(
            res,
            st2 == 503   ? API_P_UNAVAILABLE
            : st2 == 404 ? API_P_NOT_FOUND
                         : API_P_VALIDATION,
            st2 == 404 ? "model_id" : "trajectory",
            "the flight at airspeed %g m/s, flight path %g deg, mass %g kg, rpm %g, bank %g deg, altitude %g m: "
            "%s%s%s",
            key[0], key[1], key[2], key[3], key[4], key[6], f ? f : "", f ? ": " : "", d ? d : "no condition");
        api_response_clear(&pres);
        json_decref(flight);
        return res->status;
    }
    engine_condition c;
    memset(&c, 0, sizeof c);
    api_invalid e = {0};
    if (api_condition_parse_v(json_object_get(pres.json, "condition"), "condition", &c, &e)) {
        api_response_clear(&pres);
        json_decref(flight);
        return api_invalid_problem(res, &e);
    }
    if (isfinite(key[7]) && c.has_alpha_tpp) {
        /* options.source_plane "given" with pitch_deg: the source is the rotor at that plane's angle, not the trim's,
         * as /process makes a dataset's condition from a given attitude: mu = V cos(alpha) / V_tip, lambda from eq. 2.19
         * at alpha; the params estimated there (a second /predict, at the condition). The trim's angle would put the
         * source at another inflow than the one its radiation frame (pitch_deg) and the identification assumed. */
        double a0 = c.alpha_tpp_deg * M_PI / 180, a1 = key[7] * M_PI / 180, lam;
        char err[160] = "";
        c.mu = c.mu * cos(a1) / cos(a0);
        if (trim_inflow_ratio(c.mu, c.ct, a1, c.lambda, &lam, err, sizeof err)) {
            api_response_clear(&pres);
            json_decref(flight);
            return api_problem(res, API_P_VALIDATION, "trajectory.pitch_deg",
                               "no inflow at the given tip-path plane (%g deg): %s", key[7], err);
        }
        c.lambda = lam, c.alpha_tpp_deg = key[7];
        json_t *b2 = json_pack("{s:I,s:o,s:[{s:f,s:f,s:f}],s:i}", "model_id", (json_int_t)r->model_id, "condition",
                               api_condition_json(&c), "observers", "azimuth_deg", 0.0, "elevation_deg", 30.0,
                               "radius_m", 30.0, "samples", 32);
        api_response_clear(&pres);
        if (!b2) {
            json_decref(flight);
            return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        }
        if (r->estimator) json_object_set(b2, "estimator", (json_t *)r->estimator);
        preq.body = b2;
        api_predict(ctx, &preq, &pres);
        json_decref(b2);
        if (pres.status != 200) {
            const char *d = json_string_value(json_object_get(pres.json, "detail"));
            api_problem(res, pres.status == 503 ? API_P_UNAVAILABLE : API_P_VALIDATION, "trajectory.pitch_deg",
                        "the condition at the given tip-path plane (%g deg): %s", key[7], d ? d : "refused");
            api_response_clear(&pres);
            json_decref(flight);
            return res->status;
        }
    }
    out->alpha_tpp_deg = c.has_alpha_tpp ? c.alpha_tpp_deg : 0;
    out->hemi = -1;
    out->el_need_deg = INFINITY;
    out->info = json_pack("{s:O,s:O,s:O*,s:O*}", "flight", flight, "condition", json_object_get(pres.json, "condition"),
                          "estimator", json_object_get(pres.json, "estimator"), "extrapolated",
                          json_object_get(pres.json, "extrapolated"));
    out->params = json_incref(json_object_get(pres.json, "params"));
    json_decref(flight);
    api_response_clear(&pres);
    return out->info && out->params ? 0 : api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
}

/* The model's source on the hub-frame direction grid (compute_grid_eval, as /hemisphere does) from elevation el0_deg
 * (on the lattice -30 + k el_step: the rows the receivers need, so the bilinear weights are those of the full grid)
 * to 90 deg, at the condition and params model_source found. */
static int model_grid(api_ctx *ctx, const fp_req *r, fp_src *out, double el0_deg, api_response *res)
{
    compute_inputs in;
    api_invalid e = {0};
    int rc = compute_inputs_init(&in, &e) || compute_inputs_model(ctx, r->model_id, &in, &e) ||
             api_condition_parse_v(json_object_get(out->info, "condition"), "condition", &in.cond, &e) ||
             api_params_parse_v(out->params, "params", in.params, &e);
    if (rc) {
        compute_inputs_free(&in);
        return api_invalid_problem(res, &e);
    }
    in.opt.samples = r->samples;
    compute_grid_spec sp = {.radius_m = source_radius(r, &in),
                            .az_step_deg = r->az_step,
                            .el_step_deg = r->el_step,
                            .el_min_deg = el0_deg,
                            .el_max_deg = 90,
                            .want_harmonics = 1,
                            .bank_rad = 0};
    compute_grid g = {0};
    if (compute_grid_eval(ctx, &in, &sp, &g, res)) {
        compute_inputs_free(&in);
        return res->status;
    }
    int nt = g.nharm - 2, nd = g.naz * g.nel; /* harmonics 1 .. nharm-2: no mean, no Nyquist bin */
    free(out->freq), free(out->ms);
    out->freq = malloc(sizeof(double) * (size_t)(nt > 0 ? nt : 1));
    out->ms = malloc(sizeof(double) * (size_t)(nt > 0 ? nt : 1) * (size_t)nd);
    if (!out->freq || !out->ms || nt < 1) {
        compute_grid_free(&g);
        compute_inputs_free(&in);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    for (int n = 0; n < nt; n++) out->freq[n] = (n + 1) / g.period_s;
    for (int d = 0; d < nd; d++)
        for (int n = 0; n < nt; n++) {
            double a = g.amp_pa[(size_t)d * g.nharm + n + 1];
            out->ms[(size_t)d * nt + n] = 0.5 * a * a;
        }
    out->s = (footprint_source){.naz = g.naz,
                                .nel = g.nel,
                                .ntone = nt,
                                .el0_deg = g.el[0],
                                .el_step_deg = r->el_step,
                                .freq_hz = out->freq,
                                .ms_pa2 = out->ms,
                                .r_ref_m = g.radius_m};
    json_object_set_new(out->info, "source_radius_m", json_real(g.radius_m));
    json_object_set_new(out->info, "harmonics", json_integer(nt));
    json_object_set_new(out->info, "elevation_min_deg", json_real(g.el[0]));
    json_object_set_new(out->info, "directions", json_integer(nd));
    compute_grid_free(&g);
    compute_inputs_free(&in);
    return 0;
}

static int hemi_source(api_ctx *ctx, const fp_req *r, int k, fp_src *out, api_response *res)
{
    fmt_grid_spec sp = {
        .radius_m = 60, .az_step_deg = r->az_step, .el_step_deg = r->el_step, .el_min_deg = 0, .el_max_deg = 90};
    fmt_band_grid bg = {0};
    if (api_hemisphere_band_grid(ctx, r->hemi[k], &sp, &bg, res)) return res->status;
    int nt = bg.nband, nd = bg.naz * bg.nel;
    out->freq = malloc(sizeof(double) * (size_t)nt);
    out->ms = malloc(sizeof(double) * (size_t)nt * (size_t)nd);
    if (!out->freq || !out->ms) {
        fmt_band_grid_free(&bg);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    for (int n = 0; n < nt; n++) out->freq[n] = bg.freq[n];
    for (size_t q = 0; q < (size_t)nt * nd; q++) {
        double l = bg.level_db[q];
        out->ms[q] = isfinite(l) && l > -998 ? UNITS_PREF_PA * UNITS_PREF_PA * pow(10.0, l / 10) : 0;
    }
    out->s = (footprint_source){.naz = bg.naz,
                                .nel = bg.nel,
                                .ntone = nt,
                                .el0_deg = bg.el[0],
                                .el_step_deg = r->el_step,
                                .freq_hz = out->freq,
                                .ms_pa2 = out->ms,
                                .r_ref_m = bg.radius_m};
    out->hemi = k;
    out->info = json_pack("{s:I,s:f}", "hemisphere_id", (json_int_t)r->hemi[k], "radius_m", bg.radius_m);
    fmt_band_grid_free(&bg);
    return 0;
}

/* ---- emission times ---- */

typedef struct {
    int n;
    footprint_emission *e;
} fp_path;

/* The emission times of t with their source (model: by condition key, through srcs; hemi: hemisphere_index). */
static int build_path(api_ctx *ctx, const fp_req *r, const fp_traj *t, int hemi_mode, fp_srcs *srcs, fp_path *p,
                      api_response *res)
{
    char err[256] = "";
    track *tr = track_alloc(t->n, t->t, t->x, t->y, t->z, NULL, NULL, NULL, 0, err, sizeof err);
    if (!tr) return api_problem(res, API_P_VALIDATION, "trajectory", "trajectory: %s", err);
    p->n = (int)emission_count(t, r->step_s);
    p->e = calloc((size_t)p->n, sizeof *p->e);
    if (!p->e) {
        track_free(tr);
        return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    for (int k = 0; k < p->n; k++) {
        footprint_emission *e = &p->e[k];
        double tau = t->t[0] + k * r->step_s;
        if (tau > t->t[t->n - 1]) tau = t->t[t->n - 1];
        if (track_position(tr, tau, e->pos_m, e->vel_m_s)) {
            track_free(tr);
            return api_problem(res, API_P_VALIDATION, "trajectory", "the track has no position at %g s", tau);
        }
        e->t_s = tau;
        e->weight_s = (k == 0 || k == p->n - 1) ? 0.5 * r->step_s : r->step_s;
        double vh = hypot(e->vel_m_s[0], e->vel_m_s[1]);
        double hd = t->q[Q_HEADING] ? interp(t->t, t->q[Q_HEADING], t->n, tau)
                                    : (vh > 1e-6 ? atan2(e->vel_m_s[0], e->vel_m_s[1]) * 180 / M_PI : 0);
        double fpa = t->q[Q_FPA] ? interp(t->t, t->q[Q_FPA], t->n, tau) : atan2(e->vel_m_s[2], vh) * 180 / M_PI;
        double bank = t->q[Q_BANK] ? interp(t->t, t->q[Q_BANK], t->n, tau) : 0;
        e->heading_deg = hd;
        if (hemi_mode) {
            int hk = t->q[Q_HEMI] ? (int)lround(interp(t->t, t->q[Q_HEMI], t->n, tau)) : 0;
            int si = -1;
            for (int q = 0; q < srcs->n; q++)
                if (srcs->v[q].hemi == hk) si = q;
            e->source = si < 0 ? 0 : si;
            e->pitch_deg = t->q[Q_PITCH] ? interp(t->t, t->q[Q_PITCH], t->n, tau) : fpa;
            e->roll_deg = t->q[Q_ROLL] ? interp(t->t, t->q[Q_ROLL], t->n, tau) : bank;
            continue;
        }
        double key[8] = {
            0.5 * round(2 * interp(t->t, t->q[Q_AIRSPEED], t->n, tau)),
            0.25 * round(4 * fpa),
            5 * round(interp(t->t, t->q[Q_MASS], t->n, tau) / 5),
            0.5 * round(2 * interp(t->t, t->q[Q_RPM], t->n, tau)),
            round(bank),
            t->q[Q_ACCEL] ? 0.1 * round(10 * interp(t->t, t->q[Q_ACCEL], t->n, tau)) : 0,
            100 * round((r->elev_m + e->pos_m[2]) / 100),
            r->plane_given && t->q[Q_PITCH] ? 0.25 * round(4 * (interp(t->t, t->q[Q_PITCH], t->n, tau) - fpa)) : NAN};
        for (int q = 0; q < 8; q++) key[q] += 0.0; /* -0.0 -> +0.0: keys compare bytewise */
        int si = -1;
        for (int q = 0; q < srcs->n && si < 0; q++)
            if (srcs->v[q].hemi < 0 && !memcmp(srcs->v[q].key, key, sizeof key)) si = q;
        if (si < 0) {
            if (srcs->n >= FOOTPRINT_MAX_CONDITIONS) {
                track_free(tr);
                return api_problem(res, API_P_VALIDATION, "trajectory",
                                   "the paths have more than %d distinct flight conditions", FOOTPRINT_MAX_CONDITIONS);
            }
            fp_src *s = &srcs->v[srcs->n];
            memset(s, 0, sizeof *s);
            memcpy(s->key, key, sizeof key);
            if (model_source(ctx, r, key, s, res)) {
                json_decref(s->info), json_decref(s->params);
                memset(s, 0, sizeof *s);
                track_free(tr);
                return res->status;
            }
            si = srcs->n++;
        }
        e->source = si;
        e->pitch_deg = t->q[Q_PITCH] ? interp(t->t, t->q[Q_PITCH], t->n, tau) : srcs->v[si].alpha_tpp_deg + fpa;
        e->roll_deg = t->q[Q_ROLL] ? interp(t->t, t->q[Q_ROLL], t->n, tau) : bank;
    }
    track_free(tr);
    if (hemi_mode) return 0;
    /* The lowest elevation below the tip-path plane each model source is seen at from the receivers (the same
     * dedoppler_direction footprint_receiver takes): its grid need not start lower. Ground receivers are seen from
     * the disk mostly well below it, so this saves the rows from -30 deg up to there (a quarter of the grid on a 2 km
     * grid at 150 m) and changes no level: the rows kept are those of the full grid, the bilinear weights the same. */
    int ntotal = r->nrec + r->nx * r->ny;
    for (int k = 0; k < p->n; k++) {
        footprint_emission *e = &p->e[k];
        fp_src *s = &srcs->v[e->source];
        for (int i = 0; i < ntotal; i++) {
            double d[3] = {r->rec[i][0] - e->pos_m[0], r->rec[i][1] - e->pos_m[1], r->rec[i][2] - e->pos_m[2]}, az, el;
            dedoppler_direction(d, e->heading_deg, e->pitch_deg, e->roll_deg, &az, &el);
            if (el < s->el_need_deg) s->el_need_deg = el;
        }
    }
    for (int q = 0; q < srcs->n; q++) {
        fp_src *s = &srcs->v[q];
        if (s->hemi >= 0) continue;
        double need = isfinite(s->el_need_deg) ? s->el_need_deg : 90;
        int row = (int)floor((need - FP_EL_MIN_DEG) / r->el_step - 1e-6);
        if (row < 0) row = 0;
        double el0 = FP_EL_MIN_DEG + row * r->el_step;
        if (el0 > 90 - r->el_step)
            el0 = FP_EL_MIN_DEG + floor((90 - r->el_step - FP_EL_MIN_DEG) / r->el_step) * r->el_step;
        if (s->ms && s->s.el0_deg <= el0 + 1e-9) continue; /* evaluated for an earlier path, low enough */
        if (model_grid(ctx, r, s, el0, res)) return res->status;
    }
    return 0;
}

/* ---- receivers on the compute pool ---- */

typedef struct {
    const fp_req *r;
    const fp_path *p;
    footprint_source *src;
    int nsrc;
    footprint_options o;
    int nm;       /* metrics per receiver: M_TA + nthr */
    double *val;  /* [nrec_total * nm] */
    double *hist; /* [nrec * nemit * 2]: t, LA of explicit receivers (history), or NULL */
    footprint_workspace **ws;
    double **scr; /* per slot: EPNL scratch */
    int epnl_m;   /* uniform 0.5 s samples available */
    atomic_int failed;
} fp_task;

static void receiver_task(void *arg, int i, int slot)
{
    fp_task *t = arg;
    const fp_req *r = t->r;
    footprint_history h;
    if (footprint_receiver(t->ws[slot], t->src, t->nsrc, t->p->e, t->p->n, &t->o, r->rec[i], &h)) {
        atomic_store(&t->failed, 1);
        return;
    }
    double *v = t->val + (size_t)i * t->nm;
    for (int k = 0; k < t->nm; k++) v[k] = NAN;
    if (r->want[M_SEL]) v[M_SEL] = levels_sel_db(h.ms_a, h.dt_s, h.n);
    if (r->want[M_LAMAX]) v[M_LAMAX] = levels_max_db(h.t_s, h.la_db, h.n, NULL);
    if (r->want[M_LASMAX]) v[M_LASMAX] = levels_weighted_max_db(h.t_s, h.la_db, h.n, LEVELS_SLOW_TAU_S);
    for (int k = 0; k < r->nthr; k++) v[M_TA + k] = levels_time_above_s(h.t_s, h.la_db, h.n, r->thr[k]);
    if (r->want[M_EPNL] && h.band_db) {
        double *col = t->scr[slot], *res = col + h.n, *spl = res + t->epnl_m;
        int m = (int)floor((h.t_s[h.n - 1] - h.t_s[0]) / LEVELS_EPNL_DT_S) + 1;
        if (m > t->epnl_m) m = t->epnl_m;
        for (int b = 0; b < LEVELS_PNL_BANDS; b++) {
            for (int k = 0; k < h.n; k++) col[k] = h.band_db[(size_t)k * BANDS_N + b + LEVELS_PNL_FIRST_BAND];
            levels_resample_db(h.t_s, col, h.n, h.t_s[0], LEVELS_EPNL_DT_S, m, res);
            for (int j = 0; j < m; j++) spl[(size_t)j * LEVELS_PNL_BANDS + b] = res[j];
        }
        double e;
        if (!levels_epnl(spl, m, LEVELS_EPNL_DT_S, &e, NULL, NULL)) v[M_EPNL] = e;
    }
    if (t->hist && i < r->nrec) {
        double *o = t->hist + (size_t)i * t->p->n * 2;
        for (int k = 0; k < h.n; k++) o[2 * k] = h.t_s[k], o[2 * k + 1] = h.la_db[k];
    }
}

typedef struct {
    double *val;  /* [ntotal * nm] */
    double *hist; /* or NULL */
    int nemit;
} fp_result;

static int run_receivers(api_ctx *ctx, const fp_req *r, const fp_path *p, fp_srcs *srcs, fp_result *out,
                         api_response *res)
{
    int ntotal = r->nrec + r->nx * r->ny, nm = M_TA + r->nthr;
    fp_task t = {.r = r, .p = p, .nm = nm, .nsrc = srcs->n};
    atomic_init(&t.failed, 0);
    t.o = (footprint_options){.sound_speed_m_s = sqrt(UNITS_GAMMA_AIR * UNITS_R_AIR * r->t_k),
                              .density_kg_m3 = r->p_pa / (UNITS_R_AIR * r->t_k),
                              .absorption = r->absorption,
                              .ground = r->ground,
                              .flow_resistivity_pa_s_m2 = r->sigma,
                              .want_bands = r->want[M_EPNL]};
    propagation_air_init(&t.o.air, r->t_k, r->rh, r->p_pa);
    int maxt = 1;
    t.src = malloc(sizeof *t.src * (size_t)(srcs->n ? srcs->n : 1));
    for (int k = 0; t.src && k < srcs->n; k++)
        t.src[k] = srcs->v[k].s, maxt = maxt > t.src[k].ntone ? maxt : t.src[k].ntone;
    /* reception spans exceed the emission span by the largest travel-time difference */
    double span = p->e[p->n - 1].t_s - p->e[0].t_s, dmax = 0;
    for (int i = 0; i < ntotal; i++)
        for (int k = 0; k<p->n; k += p->n - 1> 0 ? p->n - 1 : 1) {
            double dx = r->rec[i][0] - p->e[k].pos_m[0], dy = r->rec[i][1] - p->e[k].pos_m[1],
                   dz = r->rec[i][2] - p->e[k].pos_m[2];
            dmax = fmax(dmax, sqrt(dx * dx + dy * dy + dz * dz));
        }
    t.epnl_m = (int)((span + dmax / t.o.sound_speed_m_s) / LEVELS_EPNL_DT_S) + 2;
    int nslots = api_parallel_slots(ctx, ntotal);
    out->val = malloc(sizeof(double) * (size_t)ntotal * nm);
    out->hist = r->history && r->nrec ? malloc(sizeof(double) * (size_t)r->nrec * p->n * 2) : NULL;
    out->nemit = p->n;
    t.val = out->val, t.hist = out->hist;
    t.ws = calloc((size_t)nslots, sizeof *t.ws);
    t.scr = calloc((size_t)nslots, sizeof *t.scr);
    int oom = !t.src || !out->val || (r->history && r->nrec && !out->hist) || !t.ws || !t.scr;
    for (int s = 0; !oom && s < nslots; s++) {
        t.ws[s] = footprint_workspace_alloc(p->n, maxt);
        t.scr[s] = r->want[M_EPNL] ? malloc(sizeof(double) * ((size_t)p->n + t.epnl_m * (1 + LEVELS_PNL_BANDS))) : NULL;
        oom = !t.ws[s] || (r->want[M_EPNL] && !t.scr[s]);
    }
    if (!oom) api_parallel(ctx, ntotal, nslots, receiver_task, &t);
    for (int s = 0; t.ws && s < nslots; s++) footprint_workspace_free(t.ws[s]);
    for (int s = 0; t.scr && s < nslots; s++) free(t.scr[s]);
    free(t.ws), free(t.scr), free(t.src);
    if (oom) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory for the footprint");
    if (atomic_load(&t.failed)) return api_problem(res, API_P_INTERNAL, NULL, "a receiver could not be computed");
    return 0;
}

/* ---- contours: marching squares joined into rings (engine/propagation/contour.h) ---- */

/* A ring as GeoJSON positions, closed (the first position repeated, RFC 7946 3.1.6). */
static json_t *ring_json(const contour_rings *cr, int r)
{
    json_t *a = json_array();
    int p0 = cr->start[r], p1 = cr->start[r + 1];
    for (int p = p0; p <= p1 && p1 > p0; p++) {
        int q = p < p1 ? p : p0;
        json_array_append_new(a, json_pack("[f,f]", cr->xy[2 * q], cr->xy[2 * q + 1]));
    }
    return a;
}

/* Per level a Feature whose geometry is the MultiPolygon of the region metric >= level (outer rings
 * counter-clockwise, holes clockwise) and area_m2 its area: the shoelace sum over those rings. NULL with
 * a problem in res when the rings cannot be built. */
static json_t *contours_json(const fp_req *r, const double *val, int nm, int metric, double *areas, int *nlev_out,
                             api_response *res)
{
    const double *g = val + (size_t)r->nrec * nm; /* grid block */
    int nx = r->nx, ny = r->ny, nlev = r->nlev;
    double lev[FP_MAX_LEVEL];
    memcpy(lev, r->lev, sizeof lev);
    if (!nlev) { /* every 5 dB inside the grid's range */
        double lo = INFINITY, hi = -INFINITY;
        for (int q = 0; q < nx * ny; q++) {
            double v = g[(size_t)q * nm + metric];
            if (isfinite(v)) lo = fmin(lo, v), hi = fmax(hi, v);
        }
        for (double l = 5 * ceil(lo / 5); isfinite(lo) && l <= hi && nlev < FP_MAX_LEVEL; l += 5) lev[nlev++] = l;
    }
    *nlev_out = nlev;
    json_t *fc = json_pack("{s:s,s:[],s:{s:s,s:s}}", "type", "FeatureCollection", "features", "properties", "frame",
                           "ground frame of /process: x east, y north, metres (not WGS 84)", "metric", m_names[metric]);
    json_t *feats = json_object_get(fc, "features");
    for (int l = 0; l < nlev; l++) {
        contour_rings cr = {0};
        char err[160];
        int rc = nx < 2 || ny < 2 ? 0 /* a single row or column encloses no area */
                                  : contour_rings_level(g + metric, (size_t)nm, nx, ny, r->gx0, r->gy0, r->gstep,
                                                        lev[l], &cr, err, sizeof err);
        if (rc) {
            contour_rings_free(&cr);
            json_decref(fc);
            api_engine_problem(res, rc, "contours", err);
            return NULL;
        }
        json_t *polys = json_array();
        for (int o = 0; o < cr.nrings; o++) {
            if (cr.outer[o] != o) continue;
            json_t *poly = json_array();
            json_array_append_new(poly, ring_json(&cr, o));
            for (int q = 0; q < cr.nrings; q++)
                if (q != o && cr.outer[q] == o) json_array_append_new(poly, ring_json(&cr, q));
            json_array_append_new(polys, poly);
        }
        if (areas) areas[l] = cr.total;
        json_array_append_new(feats,
                              json_pack("{s:s,s:{s:s,s:o},s:{s:f,s:f,s:s,s:i}}", "type", "Feature", "geometry", "type",
                                        "MultiPolygon", "coordinates", polys, "properties", "level_db", lev[l],
                                        "area_m2", cr.total, "metric", m_names[metric], "rings", cr.nrings));
        contour_rings_free(&cr);
    }
    return fc;
}

/* ---- the answer ---- */

static json_t *num_or_null(double v) { return isfinite(v) ? json_real(v) : json_null(); }

static void put_metrics(json_t *o, const fp_req *r, const double *v, const double *base, const char *prefix)
{
    char k[64];
    for (int m = 0; m < M_TA; m++) {
        if (!r->want[m]) continue;
        snprintf(k, sizeof k, "%s%s", prefix, m_names[m]);
        json_object_set_new(o, k, num_or_null(base ? v[m] - base[m] : v[m]));
    }
    if (r->nthr) {
        json_t *ta = json_object();
        for (int q = 0; q < r->nthr; q++) {
            char key[32];
            snprintf(key, sizeof key, "%g", r->thr[q]);
            json_object_set_new(ta, key, num_or_null(base ? v[M_TA + q] - base[M_TA + q] : v[M_TA + q]));
        }
        snprintf(k, sizeof k, "%stime_above_s", prefix);
        json_object_set_new(o, k, ta);
    }
}

/* receivers, grid, contours of one result; with base, the differences result - base too. */
static json_t *block_json(const fp_req *r, const fp_result *a, const fp_result *base, double *areas, int *nlev,
                          api_response *res)
{
    int nm = M_TA + r->nthr;
    json_t *o = json_object(), *rc = json_array();
    json_t *drc = base ? json_array() : NULL;
    for (int i = 0; i < r->nrec; i++) {
        const double *v = a->val + (size_t)i * nm;
        json_t *x = json_pack("{s:s,s:f,s:f,s:f}", "label", r->label[i], "x_m", r->rec[i][0], "y_m", r->rec[i][1],
                              "z_m", r->rec[i][2]);
        put_metrics(x, r, v, NULL, "");
        if (a->hist) {
            json_t *tt = json_array(), *ll = json_array();
            const double *h = a->hist + (size_t)i * a->nemit * 2;
            for (int k = 0; k < a->nemit; k++)
                json_array_append_new(tt, json_real(h[2 * k])), json_array_append_new(ll, num_or_null(h[2 * k + 1]));
            json_object_set_new(x, "history", json_pack("{s:o,s:o}", "time_s", tt, "la_dba", ll));
        }
        json_array_append_new(rc, x);
        if (base) {
            json_t *d = json_pack("{s:s}", "label", r->label[i]);
            put_metrics(d, r, v, base->val + (size_t)i * nm, "");
            json_array_append_new(drc, d);
        }
    }
    json_object_set_new(o, "receivers", rc);
    if (r->has_grid) {
        json_t *g = json_object(), *xs = json_array(), *ys = json_array();
        for (int j = 0; j < r->nx; j++) json_array_append_new(xs, json_real(r->gx0 + j * r->gstep));
        for (int i = 0; i < r->ny; i++) json_array_append_new(ys, json_real(r->gy0 + i * r->gstep));
        json_object_set_new(g, "x_m", xs);
        json_object_set_new(g, "y_m", ys);
        json_object_set_new(g, "height_m", json_real(r->gh));
        for (int m = 0; m < nm; m++) {
            if (m < M_TA && !r->want[m]) continue;
            json_t *rows = json_array(), *drows = base ? json_array() : NULL;
            for (int i = 0; i < r->ny; i++) {
                json_t *row = json_array(), *drow = base ? json_array() : NULL;
                for (int j = 0; j < r->nx; j++) {
                    size_t q = ((size_t)r->nrec + (size_t)i * r->nx + j) * nm + m;
                    json_array_append_new(row, num_or_null(a->val[q]));
                    if (base) json_array_append_new(drow, num_or_null(a->val[q] - base->val[q]));
                }
                json_array_append_new(rows, row);
                if (base) json_array_append_new(drows, drow);
            }
            char key[64];
            if (m < M_TA)
                snprintf(key, sizeof key, "%s", m_names[m]);
            else
                snprintf(key, sizeof key, "time_above_s_%g", r->thr[m - M_TA]);
            json_object_set_new(g, key, rows);
            if (base) {
                char dk[80];
                snprintf(dk, sizeof dk, "delta_%s", key);
                json_object_set_new(g, dk, drows);
            }
        }
        json_object_set_new(o, "grid", g);
        json_t *c = r->contour_metric >= 0 ? contours_json(r, a->val, nm, r->contour_metric, areas, nlev, res) : NULL;
        if (r->contour_metric >= 0 && !c) {
            if (drc) json_decref(drc);
            json_decref(o);
            return NULL;
        }
        if (c) json_object_set_new(o, "contours", c);
    }
    if (base) json_object_set_new(o, "delta_receivers", drc);
    return o;
}

/* What the trajectories computed: the receivers' values per trajectory (and along the main one from the measured
 * hemispheres beside a model), the sources used, the clocks. One job computes every trajectory; a campaign's child
 * one (api/campaign.h), and the parent puts its children's together (api_footprint_campaign_result). */
typedef struct {
    fp_result res[1 + FP_MAX_ALT], hres;
    json_t *sources;  /* the conditions (or hemispheres) used, in the order of first use */
    json_t *hsources; /* the hemispheres beside a model (the main trajectory's child), or NULL */
    int nsrc_eval;    /* model source evaluations */
    double t_compute, t_src, t_prop;
} fp_out;

static void out_free(fp_out *o)
{
    for (int k = 0; k <= FP_MAX_ALT; k++) free(o->res[k].val), free(o->res[k].hist);
    free(o->hres.val), free(o->hres.hist);
    json_decref(o->sources);
    json_decref(o->hsources);
    memset(o, 0, sizeof *o);
}

static json_t *infos_json(const fp_srcs *s)
{
    json_t *a = json_array();
    for (int k = 0; a && k < s->n; k++) json_array_append_new(a, json_incref(s->v[k].info));
    return a;
}

/* The trajectories into o: every one (only < 0), or trajectory only (0 the main one, with the measured hemispheres
 * beside a model; k the alternative k). */
static int compute_paths(api_ctx *ctx, const fp_req *r, int only, fp_out *o, api_response *res)
{
    memset(o, 0, sizeof *o);
    fp_srcs *srcs = calloc(1, sizeof *srcs), *hsrc = calloc(1, sizeof *hsrc);
    fp_path paths[1 + FP_MAX_ALT] = {{0}};
    fp_path hpath = {0};
    const fp_traj *tj[1 + FP_MAX_ALT] = {&r->traj};
    for (int k = 0; k < r->nalt; k++) tj[k + 1] = &r->alt[k];
    int rc = (!srcs || !hsrc) ? api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory") : 0;
    double t0 = api_now_s();
    int primary_model = r->model_id != 0, k0 = only < 0 ? 0 : only, k1 = only < 0 ? r->nalt : only;
    int beside = primary_model && r->nhemi && k0 == 0; /* model minus measured along the main trajectory */
    for (int k = 0; !rc && (!primary_model || beside) && k < r->nhemi; k++) {
        if (hsrc->n >= (int)(sizeof hsrc->v / sizeof hsrc->v[0])) break;
        rc = hemi_source(ctx, r, k, &hsrc->v[hsrc->n], res);
        if (!rc) hsrc->n++;
    }
    for (int k = k0; !rc && k <= k1; k++) {
        double ta = api_now_s();
        rc = build_path(ctx, r, tj[k], !primary_model, primary_model ? srcs : hsrc, &paths[k], res);
        double tb = api_now_s();
        if (!rc) rc = run_receivers(ctx, r, &paths[k], primary_model ? srcs : hsrc, &o->res[k], res);
        o->t_src += tb - ta, o->t_prop += api_now_s() - tb;
    }
    if (!rc && beside) {
        rc = build_path(ctx, r, &r->traj, 1, hsrc, &hpath, res);
        if (!rc) rc = run_receivers(ctx, r, &hpath, hsrc, &o->hres, res);
    }
    if (!rc) {
        o->sources = infos_json(primary_model ? srcs : hsrc);
        o->hsources = beside ? infos_json(hsrc) : NULL;
        o->nsrc_eval = primary_model ? srcs->n : 0;
        if (!o->sources || (beside && !o->hsources)) rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    o->t_compute = api_now_s() - t0;
    for (int k = 0; k <= r->nalt; k++) free(paths[k].e);
    free(hpath.e);
    if (srcs) srcs_free(srcs);
    if (hsrc) srcs_free(hsrc);
    free(srcs), free(hsrc);
    return rc;
}

/* The answer from every trajectory's values in o. */
static int assemble(const fp_req *r, const fp_out *o, json_t **out, api_response *res)
{
    int primary_model = r->model_id != 0;
    double areas[FP_MAX_LEVEL] = {0}, aa[FP_MAX_LEVEL];
    int nlev = 0, nl2 = 0, failed = 0;
    json_t *doc = block_json(r, &o->res[0], NULL, areas, &nlev, res);
    if (!doc) return res->status;
    json_object_set(doc, "sources", o->sources);
    json_object_set_new(doc, "source_evaluations", json_integer(o->nsrc_eval));
    json_object_set_new(doc, "emission_times", json_integer(o->res[0].nemit));
    json_object_set_new(doc, "emission_step_s", json_real(r->step_s));
    json_object_set_new(doc, "ambient",
                        json_pack("{s:f,s:f,s:f,s:f,s:b}", "temperature_k", r->t_k, "pressure_pa", r->p_pa,
                                  "relative_humidity_pct", r->rh, "sound_speed_m_s",
                                  sqrt(UNITS_GAMMA_AIR * UNITS_R_AIR * r->t_k), "absorption", r->absorption));
    json_object_set_new(doc, "ground",
                        json_pack("{s:s,s:f}", "type",
                                  r->ground == FOOTPRINT_GROUND_SOFT   ? "soft"
                                  : r->ground == FOOTPRINT_GROUND_HARD ? "hard"
                                                                       : "none",
                                  "flow_resistivity_pa_s_m2",
                                  r->ground == FOOTPRINT_GROUND_SOFT ? r->sigma : INFINITY));
    if (r->ground != FOOTPRINT_GROUND_SOFT) json_object_del(json_object_get(doc, "ground"), "flow_resistivity_pa_s_m2");
    if (r->nalt) {
        json_t *al = json_array();
        for (int k = 1; k <= r->nalt; k++) {
            json_t *b = block_json(r, &o->res[k], &o->res[0], aa, &nl2, res);
            if (!b) {
                failed = 1;
                break;
            }
            json_object_set_new(b, "name", json_string(r->alt[k - 1].name));
            json_object_set_new(b, "emission_times", json_integer(o->res[k].nemit));
            if (r->has_grid && r->contour_metric >= 0) {
                json_t *ca = json_array();
                for (int l = 0; l < nl2 && l < nlev; l++)
                    json_array_append_new(ca,
                                          json_pack("{s:f,s:f}", "area_m2", aa[l], "delta_area_m2", aa[l] - areas[l]));
                json_object_set_new(b, "contour_areas", ca);
            }
            json_array_append_new(al, b);
        }
        json_object_set_new(doc, "alternatives", al);
    }
    json_t *hb = primary_model && r->nhemi && !failed ? block_json(r, &o->hres, NULL, aa, &nl2, res) : NULL;
    if (primary_model && r->nhemi && !hb) failed = 1;
    if (hb) {
        /* model minus measured at the same receivers */
        json_t *d = json_array();
        int nm = M_TA + r->nthr;
        for (int i = 0; i < r->nrec; i++) {
            json_t *x = json_pack("{s:s}", "label", r->label[i]);
            put_metrics(x, r, o->res[0].val + (size_t)i * nm, o->hres.val + (size_t)i * nm, "");
            json_array_append_new(d, x);
        }
        json_object_set_new(hb, "delta_model_minus_measured", d);
        json_object_set(hb, "sources", o->hsources);
        json_object_set_new(doc, "hemispheres", hb);
    }
    json_object_set_new(doc, "compute_s", json_real(o->t_compute));
    json_object_set_new(doc, "sources_s", json_real(o->t_src));
    json_object_set_new(doc, "propagation_s", json_real(o->t_prop));
    if (failed) {
        json_decref(doc);
        return res->status;
    }
    *out = doc;
    return 0;
}

static int compute_all(api_ctx *ctx, const fp_req *r, json_t **out, api_response *res)
{
    fp_out o;
    int rc = compute_paths(ctx, r, -1, &o, res);
    if (!rc) rc = assemble(r, &o, out, res);
    out_free(&o);
    return rc;
}

/* ---- campaigns: one child job per trajectory (api/campaign.h) ----
 * A child's result is {"campaign_part": {...}}: its trajectory's values exactly (17 digits, non-finite ones as
 * "nan" / "inf" / "-inf"), so the parent's answer is the very one a single job computes. */

static json_t *vals_json(const double *v, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; a && i < n; i++)
        json_array_append_new(a, isfinite(v[i]) ? json_real(v[i])
                                 : isnan(v[i])  ? json_string("nan")
                                                : json_string(v[i] > 0 ? "inf" : "-inf"));
    return a;
}

static int vals_parse(const json_t *a, size_t n, double **out)
{
    *out = NULL;
    if (!json_is_array(a) || json_array_size(a) != n || !(*out = malloc(sizeof(double) * (n ? n : 1)))) return -1;
    for (size_t i = 0; i < n; i++) {
        const json_t *x = json_array_get(a, i);
        const char *s = json_string_value(x);
        if (json_is_number(x))
            (*out)[i] = json_number_value(x);
        else if (s && (!strcmp(s, "nan") || !strcmp(s, "inf") || !strcmp(s, "-inf")))
            (*out)[i] = !strcmp(s, "nan") ? NAN : !strcmp(s, "inf") ? INFINITY : -INFINITY;
        else
            return -1;
    }
    return 0;
}

static size_t nvals(const fp_req *r) { return ((size_t)r->nrec + (size_t)r->nx * r->ny) * (size_t)(M_TA + r->nthr); }

static json_t *result_part(const fp_req *r, const fp_result *a)
{
    json_t *p = json_pack("{s:o,s:i}", "values", vals_json(a->val, nvals(r)), "emission_times", a->nemit);
    if (p && a->hist) json_object_set_new(p, "history", vals_json(a->hist, (size_t)r->nrec * a->nemit * 2));
    return p;
}

static int result_parse(const fp_req *r, const json_t *p, fp_result *a)
{
    a->nemit = (int)json_integer_value(json_object_get(p, "emission_times"));
    if (a->nemit < 1 || vals_parse(json_object_get(p, "values"), nvals(r), &a->val)) return -1;
    int want_hist = r->history && r->nrec;
    return want_hist ? vals_parse(json_object_get(p, "history"), (size_t)r->nrec * a->nemit * 2, &a->hist) : 0;
}

/* A campaign child's part: trajectory k computed as a single job would. */
static json_t *campaign_part(api_ctx *ctx, const fp_req *r, int k, api_response *res)
{
    fp_out o;
    json_t *p = NULL;
    if (!compute_paths(ctx, r, k, &o, res)) {
        p = json_pack("{s:i,s:o,s:O,s:i,s:f,s:f,s:f}", "trajectory", k, "result", result_part(r, &o.res[k]), "sources",
                      o.sources, "source_evaluations", o.nsrc_eval, "compute_s", o.t_compute, "sources_s", o.t_src,
                      "propagation_s", o.t_prop);
        if (p && o.hsources)
            json_object_set_new(p, "hemispheres",
                                json_pack("{s:o,s:O}", "result", result_part(r, &o.hres), "sources", o.hsources));
        if (!p) api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    out_free(&o);
    return p;
}

int api_footprint_campaign_result(const char *request_json, const char *const *child_results, int n, json_t **doc,
                                  char *err, size_t errn)
{
    *doc = NULL;
    fp_req r;
    api_invalid e = {0};
    json_t *body = request_json ? json_loads(request_json, 0, NULL) : NULL;
    memset(&r, 0, sizeof r);
    int rc = !body || req_parse(body, &r, &e);
    json_decref(body);
    if (rc) {
        snprintf(err, errn, "the campaign's request: %s", e.detail[0] ? e.detail : "not JSON");
        req_free(&r);
        return -1;
    }
    fp_out o;
    memset(&o, 0, sizeof o);
    o.sources = json_array();
    rc = n != 1 + r.nalt || !o.sources;
    for (int k = 0; !rc && k < n; k++) {
        json_t *cr = child_results[k] ? json_loads(child_results[k], 0, NULL) : NULL;
        const json_t *p = json_object_get(cr, "campaign_part"), *h = json_object_get(p, "hemispheres");
        rc = json_integer_value(json_object_get(p, "trajectory")) != k ||
             result_parse(&r, json_object_get(p, "result"), &o.res[k]) || !json_is_array(json_object_get(p, "sources"));
        /* the sources in the order of first use, trajectory by trajectory, as one job finds them */
        size_t i, q;
        json_t *s, *t;
        json_array_foreach(rc ? NULL : json_object_get(p, "sources"), i, s)
        {
            int seen = 0;
            json_array_foreach(o.sources, q, t) seen |= json_equal(s, t);
            if (!seen) json_array_append(o.sources, s);
        }
        o.nsrc_eval = r.model_id ? (int)json_array_size(o.sources) : 0;
        if (!rc && k == 0 && r.model_id && r.nhemi) {
            rc = !h || result_parse(&r, json_object_get(h, "result"), &o.hres) ||
                 !json_is_array(json_object_get(h, "sources"));
            if (!rc) o.hsources = json_incref(json_object_get(h, "sources"));
        }
        o.t_compute += json_number_value(json_object_get(p, "compute_s"));
        o.t_src += json_number_value(json_object_get(p, "sources_s"));
        o.t_prop += json_number_value(json_object_get(p, "propagation_s"));
        if (rc) snprintf(err, errn, "child %d of %d: no readable trajectory %d in its result", k + 1, n, k);
        json_decref(cr);
    }
    if (!rc) {
        api_response res = {0};
        if (assemble(&r, &o, doc, &res)) {
            const char *d = json_string_value(json_object_get(res.json, "detail"));
            snprintf(err, errn, "%s", d ? d : "the footprint could not be assembled");
            rc = -1;
        }
        api_response_clear(&res);
    }
    out_free(&o);
    req_free(&r);
    return rc ? -1 : 0;
}

char *api_footprint_result_text(const json_t *doc)
{
    return doc ? json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(8)) : NULL;
}

int api_footprint_compute(api_ctx *ctx, const json_t *body, json_t **out, api_response *res)
{
    fp_req r;
    api_invalid e = {0};
    *out = NULL;
    if (req_parse(body, &r, &e)) {
        req_free(&r);
        return api_invalid_problem(res, &e);
    }
    int rc = compute_all(ctx, &r, out, res);
    req_free(&r);
    return rc;
}

/* The size of the request: receivers x emission times (all trajectories), or -1 with res filled. */
static long request_size(const json_t *body, api_response *res)
{
    fp_req r;
    api_invalid e = {0};
    if (req_parse(body, &r, &e)) {
        req_free(&r);
        api_invalid_problem(res, &e);
        return -1;
    }
    long n = emission_count(&r.traj, r.step_s);
    for (int k = 0; k < r.nalt; k++) n += emission_count(&r.alt[k], r.step_s);
    n *= (long)(r.nrec + r.nx * r.ny);
    req_free(&r);
    return n;
}

static int csv_answer(const json_t *doc, api_response *res)
{
    const json_t *g = json_object_get(doc, "grid");
    if (!g) return api_problem(res, API_P_VALIDATION, "format", "format=csv gives the grid; the request has none");
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    const json_t *xs = json_object_get(g, "x_m"), *ys = json_object_get(g, "y_m");
    const char *key;
    const json_t *v;
    fputs("y_m,x_m", m);
    json_object_foreach((json_t *)g, key, v) if (json_is_array(v) && json_is_array(json_array_get(v, 0)))
        fprintf(m, ",%s", key);
    fputc('\n', m);
    for (size_t i = 0; i < json_array_size(ys); i++)
        for (size_t j = 0; j < json_array_size(xs); j++) {
            fprintf(m, "%.3f,%.3f", json_number_value(json_array_get(ys, i)), json_number_value(json_array_get(xs, j)));
            json_object_foreach((json_t *)g, key, v) if (json_is_array(v) && json_is_array(json_array_get(v, 0)))
            {
                const json_t *c = json_array_get(json_array_get(v, i), j);
                if (json_is_number(c))
                    fprintf(m, ",%.2f", json_number_value(c));
                else
                    fputs(",", m);
            }
            fputc('\n', m);
        }
    return api_text_finish(m, &buf, &len, "text/csv; charset=utf-8", res);
}

int api_footprint(api_ctx *ctx, const api_request *req, api_response *res)
{
    char fmt[32] = "";
    api_arg(req, "format", fmt, sizeof fmt);
    if (fmt[0] && strcmp(fmt, "json") && strcmp(fmt, "csv") && strcmp(fmt, "geojson"))
        return api_problem(res, API_P_VALIDATION, "format", "format must be json, csv or geojson");
    long size = request_size(req->body, res);
    if (size < 0) return res->status;
    /* a campaign is a job whatever its size: its children are the jobs other workers take */
    if (size > FOOTPRINT_DIRECT_MAX || json_is_true(json_object_get(req->body, "campaign"))) {
        db_conn *c = api_conn(ctx, res);
        return c ? api_job_submit(ctx, c, req, "footprint", res) : res->status;
    }
    json_t *doc = NULL;
    if (api_footprint_compute(ctx, req->body, &doc, res)) return res->status;
    if (!strcmp(fmt, "csv")) {
        int rc = csv_answer(doc, res);
        json_decref(doc);
        return rc;
    }
    if (!strcmp(fmt, "geojson")) {
        json_t *c = json_incref(json_object_get(doc, "contours"));
        json_decref(doc);
        if (!c) return api_problem(res, API_P_VALIDATION, "format", "format=geojson gives the contours; give a grid");
        res->json = c;
        res->content_type = "application/geo+json";
        res->status = 200;
        return 200;
    }
    res->json = doc;
    res->status = 200;
    return 200;
}

api_job_outcome api_footprint_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env)
{
    json_error_t je;
    json_t *body = job->request_json ? json_loads(job->request_json, 0, &je) : NULL;
    if (!body) return api_job_fail(env, "invalid request: not JSON");
    api_job_progress(c, job, env, 0.01, 0, 0, NAN, NULL, NULL, 0);
    api_response res = {0};
    json_t *doc = NULL;
    /* a campaign's child (api/campaign.h): its one trajectory, for the parent to put together */
    json_t *cc = json_incref(json_object_get(body, "campaign_child"));
    int child = cc != NULL;
    json_object_del(body, "campaign_child");
    int rc;
    if (cc) {
        fp_req r;
        api_invalid e = {0};
        json_int_t k = json_integer_value(json_object_get(cc, "trajectory"));
        rc = req_parse(body, &r, &e) ? api_invalid_problem(&res, &e)
             : k < 0 || k > r.nalt
                 ? api_problem(&res, API_P_VALIDATION, "campaign_child", "no trajectory %lld", (long long)k)
                 : 0;
        json_t *part = rc ? NULL : campaign_part(ctx, &r, (int)k, &res);
        if (!rc && !part) rc = res.status ? res.status : 500;
        if (part) doc = json_pack("{s:o}", "campaign_part", part);
        if (part && !doc) rc = api_problem(&res, API_P_UNAVAILABLE, NULL, "out of memory");
        req_free(&r);
    } else {
        rc = api_footprint_compute(ctx, body, &doc, &res);
    }
    json_decref(cc);
    json_decref(body);
    if (rc) {
        const char *d = json_string_value(json_object_get(res.json, "detail"));
        api_job_outcome o = api_job_fail(env, "%s", d ? d : "the footprint failed");
        api_response_clear(&res);
        return o;
    }
    if (api_job_should_stop(env)) {
        json_decref(doc);
        return api_job_stop_outcome(env);
    }
    /* a child's part is exact (the parent's answer is then the single job's); the answer as stored always was */
    char *rs = child ? json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(17)) : api_footprint_result_text(doc);
    json_decref(doc);
    int frc = rs ? db_job_finish_ids(c, job->id, env->owner, "succeeded", rs, NULL, 0, 0) : DB_EINVAL;
    free(rs);
    if (frc == DB_ECONFLICT) return API_JOB_LOST;
    if (frc != DB_OK)
        return api_job_fail(env, "cannot mark the job succeeded: %s", rs ? db_strerror(frc) : "out of memory");
    return API_JOB_DONE;
}
