/* interchange.c — writing a model hemisphere in the interchange formats
 * (issue 9): "aam-netcdf" (AAM/RNM source sphere, NETCDF3 classic, through
 * libnetcdf), "norah2-hem" (NORAH2 / ECAC Doc 32 text table) and
 * "bands-csv" (the evaluated grid's one-third-octave levels, for
 * spreadsheets). The angle mapping is derived in api/formats/interchange.h.
 *
 * From harmonics to the files: each evaluated direction's rotor harmonics
 * (fmt_grid.amp_pa) give band energies (engine/bands.h); an ART
 * direction takes the bilinear interpolation, in energy, of the four
 * evaluated directions around it (exact where it is one of them), and a
 * direction outside the evaluated elevations has no value (-999). The level
 * at the file's radius R is
 *     L = 10 lg(E / p_ref^2) + 20 lg(r_eval / R) - alpha(f_k) R
 * the last term (ISO 9613-1 at the exact band centre, in the stated
 * atmosphere) when the file's levels include the absorption from the hub to
 * R: always for NORAH2 (FREEFIELD 2) and by default for AAM (as measured
 * spheres carry it over their first radius); "interchange": {"absorption":
 * false} leaves it out. Bands with no energy, or below -100 dB, are -999 as
 * in the shipped spheres, and the metadata count both kinds of empty cells.
 *
 * Request options (parsed by api/request.c into fmt_options), all optional,
 * in "interchange": radius_m (the file's
 * radius: 30.48 m AAM, 60 m NORAH2, the evaluated radius for bands-csv),
 * absorption, temperature_k, relative_humidity_pct, pressure_pa (ICAO
 * 298.15 K, 70 %, 101325 Pa), flight_path_deg (else flight.flight_path_deg,
 * else 0 and labelled unknown), weight_kg (else flight.mass_kg, else the
 * thrust C_T rho pi R^2 (Omega R)^2 / g), upper_hemisphere (AAM: PHI
 * -180..180 so that the model's upper hemisphere travels too),
 * phi_step_deg, theta_step_deg (AAM: 10, 5), title.
 */
#include "api/formats/interchange.h"
#include "engine/signal/units.h"

#include <math.h>
#include <netcdf.h>
#include <netcdf_mem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define D2R    (M_PI / 180.0)
#define KT_M_S 0.514444444444444 /* 1 kt = 1852 m / 3600 s */
#define LB_KG  0.45359237
#define FT_M   0.3048

/* ---- formats ---- */

fmt_kind fmt_find(const char *f)
{
    if (!f) return FMT_NONE;
    if (strcmp(f, "aam-netcdf") == 0) return FMT_AAM;
    if (strcmp(f, "norah2-hem") == 0) return FMT_HEM;
    if (strcmp(f, "bands-csv") == 0) return FMT_BANDS_CSV;
    return FMT_NONE;
}

int fmt_known(const char *format) { return fmt_find(format) != FMT_NONE; }

double fmt_default_radius(fmt_kind kind, double evaluated_radius_m)
{
    return kind == FMT_AAM ? FMT_AAM_RADIUS_M : kind == FMT_HEM ? FMT_HEM_POLDIST_M : evaluated_radius_m;
}

/* A stream of open_memstream closed into out: 0, or ENGINE_ENOMEM. */
static int stream_finish(FILE *m, char **buf, size_t *len, const char *content_type, fmt_output *out)
{
    if (fclose(m) != 0 || !*buf) {
        free(*buf);
        *buf = NULL;
        return ENGINE_ENOMEM;
    }
    out->buf = *buf;
    out->len = *len;
    out->content_type = content_type;
    return ENGINE_OK;
}

/* ---- evaluated grid -> band energies -> ART levels ---- */

/* Band energies (Pa^2) of every evaluated direction, [nel * naz * BANDS_N]. */
static double *grid_band_energy(int samples, const fmt_grid *g, double *outside_max)
{
    size_t nd = (size_t)g->nel * (size_t)g->naz;
    double *e = malloc(sizeof(double) * nd * BANDS_N);
    if (!e) return NULL;
    int nyq = samples % 2 == 0 && g->nharm == samples / 2 + 1;
    *outside_max = 0;
    for (size_t d = 0; d < nd; d++) {
        double out = 0, all = 0;
        bands_from_harmonics(g->amp_pa + d * (size_t)g->nharm, g->nharm, 1.0 / g->period_s, nyq, e + d * BANDS_N, &out);
        for (int k = 0; k < BANDS_N; k++) all += e[d * BANDS_N + k];
        double share = all + out > 0 ? out / (all + out) : 0;
        if (share > *outside_max) *outside_max = share;
    }
    return e;
}

/* The four evaluated directions around (az, el) and their bilinear weights;
 * -1 when el is outside the evaluated elevations. */
static int frame_weights(const fmt_grid *g, double az, double el, size_t idx[4], double w[4])
{
    double e0 = g->el[0], e1 = g->el[g->nel - 1];
    if (el < e0 - 1e-6 || el > e1 + 1e-6) return -1;
    int i0 = 0, i1 = 0;
    double fe = 0;
    if (g->nel > 1) {
        double x = (el - e0) / (g->el[1] - g->el[0]);
        i0 = (int)floor(x);
        i0 = i0 < 0 ? 0 : i0 > g->nel - 2 ? g->nel - 2 : i0;
        i1 = i0 + 1;
        fe = x - i0;
        fe = fe < 0 ? 0 : fe > 1 ? 1 : fe;
    }
    double a = fmod(az, 360.0);
    if (a < 0) a += 360.0;
    int j0 = 0, j1 = 0;
    double fa = 0;
    if (g->naz > 1) {
        double s = g->az[1] - g->az[0];
        j0 = (int)floor((a - g->az[0]) / s);
        j0 = j0 < 0 ? 0 : j0 > g->naz - 1 ? g->naz - 1 : j0;
        if (j0 < g->naz - 1) {
            j1 = j0 + 1;
            fa = (a - g->az[j0]) / s;
        } else { /* the wrap from the last azimuth back to the first */
            j1 = 0;
            fa = (a - g->az[j0]) / (360.0 - g->az[j0] + g->az[0]);
        }
        fa = fa < 0 ? 0 : fa > 1 ? 1 : fa;
    }
    size_t n = (size_t)g->naz;
    idx[0] = i0 * n + j0, idx[1] = i0 * n + j1, idx[2] = i1 * n + j0, idx[3] = i1 * n + j1;
    w[0] = (1 - fe) * (1 - fa), w[1] = (1 - fe) * fa, w[2] = fe * (1 - fa), w[3] = fe * fa;
    return 0;
}

typedef struct {
    int not_evaluated; /* directions outside the evaluated elevations */
    int no_energy;     /* band cells with no energy or below the floor */
    int cells;
    double outside_share;
} fill_stats;

/* The level of band energy e at the evaluated radius, at the file's radius. */
static double file_level(double e, int k, const fmt_grid *g, const fmt_options *o)
{
    if (!(e > 0)) return NAN;
    double alpha = o->absorption ? bands_absorption_db_m(bands_center_hz(k), o->t_k, o->rh_pct, o->p_pa) : 0;
    double l = bands_level_db(e) + 20.0 * log10(g->radius_m / o->radius_m) - alpha * o->radius_m;
    return l < BANDS_FLOOR_DB ? NAN : l;
}

/* Fills s (its grid set) from the evaluated grid's band energies e. */
static void fill_sphere(fmt_sphere *s, const fmt_grid *g, const double *e, const fmt_options *o, fill_stats *st)
{
    for (int i = 0; i < s->nphi; i++)
        for (int j = 0; j < s->ntheta; j++) {
            double az, el, w[4];
            size_t idx[4];
            double *l = s->level_db + ((size_t)i * s->ntheta + j) * BANDS_N;
            fmt_frame_from_art(s->theta[j], s->phi[i], &az, &el);
            int ok = frame_weights(g, az, el, idx, w) == 0;
            st->not_evaluated += !ok;
            for (int k = 0; k < BANDS_N; k++) {
                double ek = 0;
                for (int c = 0; ok && c < 4; c++) ek += w[c] * e[idx[c] * BANDS_N + k];
                l[k] = ok ? file_level(ek, k, g, o) : NAN;
                st->no_energy += ok && isnan(l[k]);
                st->cells++;
            }
        }
}

static int sphere_alloc(fmt_sphere *s, int nphi, int ntheta)
{
    memset(s, 0, sizeof *s);
    s->nphi = nphi, s->ntheta = ntheta, s->nfreq = BANDS_N;
    s->phi = malloc(sizeof(double) * (size_t)(nphi + ntheta + BANDS_N));
    s->level_db = malloc(sizeof(double) * (size_t)nphi * (size_t)ntheta * BANDS_N);
    if (!s->phi || !s->level_db) {
        fmt_sphere_free(s);
        return -1;
    }
    s->theta = s->phi + nphi;
    s->freq = s->theta + ntheta;
    for (int k = 0; k < BANDS_N; k++) s->freq[k] = bands_nominal_hz(k);
    return 0;
}

/* ---- what every number means ---- */

typedef struct {
    double speed_kt, omega_r, alpha_tpp_deg, t_model_k, p_model_pa;
    int ground_in_levels;
} derived;

static void derive(const fmt_source *in, derived *d)
{
    d->omega_r = in->cond.mach_hover * in->cond.sound_speed_m_s;
    d->alpha_tpp_deg = engine_alpha_tpp_deg(&in->cond);
    d->speed_kt = in->cond.mu * d->omega_r / cos(d->alpha_tpp_deg * D2R) / KT_M_S;
    d->t_model_k = in->cond.sound_speed_m_s * in->cond.sound_speed_m_s / (UNITS_GAMMA_AIR * UNITS_R_AIR);
    d->p_model_pa = in->cond.density_kg_m3 * UNITS_R_AIR * d->t_model_k;
    d->ground_in_levels = in->ground_reflection;
}

static json_t *labels_json(const fmt_source *in, const fmt_grid *g, const fmt_options *o, const derived *d,
                           const fill_stats *st)
{
    char abs_s[320], rad_s[480], cells_s[320];
    if (o->absorption)
        snprintf(abs_s, sizeof abs_s,
                 "included: ISO 9613-1 absorption from the hub to %.2f m at the exact band centres, in %.2f K, "
                 "%.1f %% RH, %.0f Pa",
                 o->radius_m, o->t_k, o->rh_pct, o->p_pa);
    else
        snprintf(abs_s, sizeof abs_s, "none: lossless free-field levels");
    snprintf(rad_s, sizeof rad_s, "levels evaluated by the model at %.3f m%s, given at %.3f m%s%s%s", g->radius_m,
             fabs(g->radius_m - o->radius_m) > 1e-9 ? " and moved by spherical spreading" : "", o->radius_m,
             o->radius_source ? " (" : "", o->radius_source ? o->radius_source : "", o->radius_source ? ")" : "");
    snprintf(cells_s, sizeof cells_s,
             "every value is modelled by FRAME, none measured; -999: %d of %d band cells, of which %d in %d "
             "directions outside the evaluated elevations %g..%g deg and the rest bands with no energy or below "
             "-100 dB",
             st->no_energy + st->not_evaluated * BANDS_N, st->cells, st->not_evaluated * BANDS_N, st->not_evaluated,
             g->el[0], g->el[g->nel - 1]);
    json_t *j = json_object();
    char source[96];
    snprintf(source, sizeof source, "FRAME %s rotor noise model prediction", in->version ? in->version : "");
    json_object_set_new(j, "source", json_string(source));
    json_object_set_new(j, "cells", json_string(cells_s));
    json_object_set_new(j, "radius", json_string(rad_s));
    json_object_set_new(j, "absorption", json_string(abs_s));
    json_object_set_new(j, "levels",
                        json_string("unweighted one-third-octave band levels (IEC 61260-1 base 10, 31 "
                                    "bands 10 Hz - 10 kHz) re 20 uPa of the rotor harmonics; each "
                                    "harmonic's energy in the band containing it (lo <= f < hi)"));
    json_object_set_new(j, "frame",
                        json_string("ART angles in the hub frame: forward = -x (into the free stream), "
                                    "starboard = +y (advancing side, counter-clockwise rotor), down = -z "
                                    "(tip-path-plane normal, not gravity)"));
    json_object_set_new(j, "azimuth_reference",
                        json_string("track: forward is the flight direction through the air "
                                    "(heading and track alike in still air, no sideslip)"));
    json_object_set_new(j, "speed_reference",
                        json_string("air: true airspeed mu Omega R / cos alpha_tpp; equals the "
                                    "ground speed in still air (the model has no wind)"));
    json_object_set_new(j, "doppler",
                        json_string("none: observers move with the hub, so frequencies are the "
                                    "emitted (source-frame) ones; DOPPLER_SHIFT_REMOVED = 1"));
    json_object_set_new(j, "ground",
                        json_string(d->ground_in_levels ? "ground_reflection effect on: the levels "
                                                          "include a reflecting plane below the hub"
                                                        : "free field (no ground reflection)"));
    char atm[200];
    snprintf(atm, sizeof atm, "model: density %.4f kg/m3, sound speed %.2f m/s (T %.2f K, p %.0f Pa for dry air)",
             in->cond.density_kg_m3, in->cond.sound_speed_m_s, d->t_model_k, d->p_model_pa);
    json_object_set_new(j, "atmosphere", json_string(atm));
    json_object_set_new(j, "flight_path_angle",
                        json_string(o->fpa_known ? "given in the request (deg, negative in "
                                                   "descent)"
                                                 : "unknown to the model: 0 written"));
    json_object_set_new(j, "weight", json_string(o->weight_source));
    if (st->outside_share > 1e-6) {
        char out[160];
        snprintf(out, sizeof out,
                 "up to %.3g %% of a direction's energy lies outside 8.9 Hz - 11.2 kHz and is in "
                 "no band",
                 100 * st->outside_share);
        json_object_set_new(j, "outside_bands", json_string(out));
    }
    return j;
}

/* The FRAME metadata every format carries (condition, options, labels). */
static json_t *meta_json(const fmt_source *in, const fmt_grid *g, const fmt_options *o, const derived *d,
                         const fill_stats *st)
{
    json_t *m =
        json_pack("{s:o,s:f,s:f,s:b,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:s,s:s,s:s,s:i}", "condition",
                  json_deep_copy(in->condition), "radius_m", o->radius_m, "evaluated_radius_m", g->radius_m,
                  "absorption", o->absorption, "temperature_k", o->t_k, "relative_humidity_pct", o->rh_pct,
                  "pressure_pa", o->p_pa, "speed_kt", d->speed_kt, "flight_path_deg", o->flight_path_deg, "weight_kg",
                  o->weight_kg, "alpha_tpp_deg", d->alpha_tpp_deg, "tip_speed_m_s", d->omega_r, "period_s", g->period_s,
                  "speed_reference", "air", "azimuth_reference", "track", "doppler", "none", "samples", in->samples);
    if (!m) return NULL;
    json_object_set_new(
        m, "rotor",
        json_pack("{s:s,s:i,s:f}", "name", in->rotor_name, "blades", in->blades, "radius_m", in->rotor_radius_m));
    if (in->model_id) json_object_set_new(m, "model_id", json_integer(in->model_id));
    json_object_set_new(m, "labels", labels_json(in, g, o, d, st));
    return m;
}

/* ---- AAM / RNM netCDF ---- */

typedef struct {
    const char *name, *unit;
    double value;
} aam_scalar;

#define NCX(call)                                                           \
    do {                                                                    \
        int e_ = (call);                                                    \
        if (e_ != NC_NOERR) {                                               \
            snprintf(err, errn, "netCDF: %s (%s)", nc_strerror(e_), #call); \
            goto fail;                                                      \
        }                                                                   \
    } while (0)

static int put_unit(int nc, int var, const char *unit, int pad)
{
    char u[64];
    snprintf(u, sizeof u, pad ? "%-20s" : "%s", unit);
    return nc_put_att_text(nc, var, "unit", strlen(u), u);
}

static int put_text(int nc, const char *name, const char *text)
{
    return nc_put_att_text(nc, NC_GLOBAL, name, strlen(text), text);
}

/* Global attributes: title, azimuth_reference, then FRAME's labels as
 * frame_<name> and the whole metadata as frame_metadata (JSON). */
static int aam_attributes(int nc, const fmt_options *o, const json_t *meta)
{
    int e = put_text(nc, "title", o->title);
    if (!e) e = put_text(nc, "azimuth_reference", "track");
    const char *key;
    json_t *v;
    json_object_foreach(json_object_get(meta, "labels"), key, v)
    {
        char name[64];
        snprintf(name, sizeof name, "frame_%s", key);
        if (!e) e = put_text(nc, name, json_string_value(v));
    }
    char *s = json_dumps(meta, JSON_COMPACT | JSON_REAL_PRECISION(10));
    if (!e) e = s ? put_text(nc, "frame_metadata", s) : NC_ENOMEM;
    free(s);
    return e;
}

static int aam_write(const fmt_sphere *s, const fmt_options *o, const derived *d, const json_t *meta, fmt_output *out,
                     char *err, size_t errn)
{
    const aam_scalar head[] = {
        {"BB", "", 1},
        {"NB", "", 0},
        {"PT", "", 0},
        {"DOPPLER_SHIFT_REMOVED", "", 1},
        {"EMPTY_WEIGHT", "POUNDS", o->weight_kg / LB_KG},
        {"FUEL_WEIGHT", "POUNDS", 0},
        {"LOAD_WEIGHT", "POUNDS", 0},
        {"RADIUS", "FEET", o->radius_m / FT_M},
        {"FLIGHT_PATH_ANGLE", "DEGREE", o->flight_path_deg},
        {"PYLON_ANGLE", "DEGREE", 90},
        {"SPEED", "KNOTS", d->speed_kt},
    };
    const aam_scalar tail[] = {{"MASTTILT", "DEGREE", 0}};
    const aam_scalar extra[] = {{"AIR_DENSITY", "KG/M^3",
                                 json_real_value(json_object_get(json_object_get(meta, "condition"), "density_kg_m3"))},
                                {"AIRSPEED", "KNOTS", d->speed_kt},
                                {"GROSS_WEIGHT", "POUNDS", o->weight_kg / LB_KG}};
    enum { NH = sizeof head / sizeof *head, NX = sizeof extra / sizeof *extra };
    int nc = -1, dh[NH], vh[NH], dxyz, dphi, dth, dfr, dmt, vmt, dx[NX], vx[NX], vxyz, vphi, vth, vfr, vamp;
    size_t ncell = (size_t)s->nphi * s->ntheta * s->nfreq;
    float *f = malloc(sizeof(float) * (ncell + (size_t)s->nphi + (size_t)s->ntheta + (size_t)s->nfreq));
    NC_memio mem = {0};
    if (!f) return ENGINE_ENOMEM;
    NCX(nc_create_mem("frame-sphere.nc", NC_CLOBBER, 1 << 16, &nc)); /* format 0: NETCDF3 classic */
    for (int i = 0; i < NH; i++) NCX(nc_def_dim(nc, head[i].name, 1, &dh[i]));
    NCX(nc_def_dim(nc, "XYZ", 3, &dxyz));
    NCX(nc_def_dim(nc, "PHI", (size_t)s->nphi, &dphi));
    NCX(nc_def_dim(nc, "THETA", (size_t)s->ntheta, &dth));
    NCX(nc_def_dim(nc, "FREQUENCY", (size_t)s->nfreq, &dfr));
    NCX(nc_def_dim(nc, "MASTTILT", 1, &dmt));
    for (int i = 0; i < NX; i++) NCX(nc_def_dim(nc, extra[i].name, 1, &dx[i]));
    for (int i = 0; i < NH; i++) {
        NCX(nc_def_var(nc, head[i].name, NC_FLOAT, 1, &dh[i], &vh[i]));
        NCX(put_unit(nc, vh[i], head[i].unit, 1));
    }
    NCX(nc_def_var(nc, "XYZ", NC_FLOAT, 1, &dxyz, &vxyz));
    NCX(put_unit(nc, vxyz, "FEET", 0));
    NCX(nc_def_var(nc, "PHI", NC_FLOAT, 1, &dphi, &vphi));
    NCX(put_unit(nc, vphi, "DEGREE", 0));
    NCX(nc_def_var(nc, "THETA", NC_FLOAT, 1, &dth, &vth));
    NCX(put_unit(nc, vth, "DEGREE", 0));
    NCX(nc_def_var(nc, "FREQUENCY", NC_FLOAT, 1, &dfr, &vfr));
    NCX(put_unit(nc, vfr, "HERTZ", 0));
    int damp[3] = {dphi, dth, dfr};
    NCX(nc_def_var(nc, "AMPLITUDE", NC_FLOAT, 3, damp, &vamp));
    NCX(put_unit(nc, vamp, "DECIBEL", 0));
    NCX(nc_def_var(nc, tail[0].name, NC_FLOAT, 1, &dmt, &vmt));
    NCX(put_unit(nc, vmt, tail[0].unit, 1));
    for (int i = 0; i < NX; i++) {
        NCX(nc_def_var(nc, extra[i].name, NC_DOUBLE, 1, &dx[i], &vx[i]));
        NCX(put_unit(nc, vx[i], extra[i].unit, 1));
    }
    NCX(aam_attributes(nc, o, meta));
    NCX(nc_enddef(nc));
    for (int i = 0; i < NH; i++) {
        float v = (float)head[i].value;
        NCX(nc_put_var_float(nc, vh[i], &v));
    }
    float xyz[3] = {0, 0, 0}, mt = (float)tail[0].value;
    NCX(nc_put_var_float(nc, vxyz, xyz));
    for (size_t c = 0; c < ncell; c++) f[c] = isnan(s->level_db[c]) ? (float)FMT_MISSING : (float)s->level_db[c];
    float *fa = f + ncell;
    for (int i = 0; i < s->nphi; i++) fa[i] = (float)s->phi[i];
    for (int j = 0; j < s->ntheta; j++) fa[s->nphi + j] = (float)s->theta[j];
    for (int k = 0; k < s->nfreq; k++) fa[s->nphi + s->ntheta + k] = (float)s->freq[k];
    NCX(nc_put_var_float(nc, vphi, fa));
    NCX(nc_put_var_float(nc, vth, fa + s->nphi));
    NCX(nc_put_var_float(nc, vfr, fa + s->nphi + s->ntheta));
    NCX(nc_put_var_float(nc, vamp, f));
    NCX(nc_put_var_float(nc, vmt, &mt));
    for (int i = 0; i < NX; i++) NCX(nc_put_var_double(nc, vx[i], &extra[i].value));
    int e = nc_close_memio(nc, &mem);
    nc = -1;
    if (e != NC_NOERR) {
        snprintf(err, errn, "netCDF: %s (closing)", nc_strerror(e));
        goto fail;
    }
    free(f);
    out->buf = mem.memory;
    out->len = mem.size;
    out->content_type = "application/x-netcdf";
    return ENGINE_OK;
fail:
    if (nc >= 0) nc_abort(nc);
    free(f);
    char why[256];
    snprintf(why, sizeof why, "%s", err);
    snprintf(err, errn, "cannot write the AAM sphere: %s", why);
    return ENGINE_EINVAL;
}

/* ---- NORAH2 .hem ---- */

static void hem_constants(FILE *m, const fmt_options *o, const derived *d)
{
    const struct {
        const char *name;
        double v;
        const char *fmt;
    } c[] = {
        {"POLDIST", o->radius_m, "%.2f"},
        {"FREEFIELD", d->ground_in_levels ? 0 : 2, "%.0f"},
        {"TAMB", o->t_k, "%.2f"},
        {"RELHUM", o->rh_pct, "%.1f"},
        {"PAMB", o->p_pa, "%.0f"},
        {"NOVALUE", FMT_MISSING, "%.0f"},
        {"ACSPEED", d->speed_kt, "%.2f"},
        {"GAMM", o->flight_path_deg, "%.2f"},
        {"Tm", d->t_model_k - 273.15, "%.2f"},
        {"RHm", o->rh_pct, "%.1f"},
        {"Pm", d->p_model_pa, "%.0f"},
        {"RmOmega", d->omega_r, "%.2f"},
        {"PITCH", d->alpha_tpp_deg + o->flight_path_deg, "%.2f"},
        {"ROLL", 0, "%.1f"},
        {"TW", 0, "%.1f"},
        {"CW", 0, "%.1f"},
        {"HW", 0, "%.1f"},
    };
    for (size_t i = 0; i < sizeof c / sizeof *c; i++) {
        fprintf(m, "%-10s ", c[i].name);
        fprintf(m, c[i].fmt, c[i].v);
        fputc('\n', m);
    }
}

/* Header constants, the axes, then one block per PHIOBSAC of rows "THETA
 * L(10 Hz) ... L(10 kHz)" at 0.1 dB, as the shipped tables; FRAME's
 * metadata (labels, condition) on a final FRAMEMETA line. */
static int hem_write(const fmt_sphere *s, const fmt_options *o, const derived *d, const json_t *meta, fmt_output *out)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m) return ENGINE_ENOMEM;
    hem_constants(m, o, d);
    fprintf(m, "THETAOBSAC %d\n", s->ntheta);
    for (int j = 0; j < s->ntheta; j++) fprintf(m, "%s%g", j ? " " : "", s->theta[j]);
    fprintf(m, "\nPHIOBSAC %d\n", s->nphi);
    for (int i = 0; i < s->nphi; i++) fprintf(m, "%s%g", i ? " " : "", s->phi[i]);
    fprintf(m, "\nNFREQ %d\n", s->nfreq);
    for (int k = 0; k < s->nfreq; k++) fprintf(m, "%s%g", k ? " " : "", s->freq[k]);
    fputc('\n', m);
    for (int i = 0; i < s->nphi; i++) {
        fprintf(m, "PHIOBSAC = %g\n", s->phi[i]);
        for (int j = 0; j < s->ntheta; j++) {
            fprintf(m, "%g", s->theta[j]);
            const double *l = s->level_db + ((size_t)i * s->ntheta + j) * s->nfreq;
            for (int k = 0; k < s->nfreq; k++) {
                if (isnan(l[k]))
                    fprintf(m, " %.0f", FMT_MISSING);
                else
                    fprintf(m, " %.1f", l[k]);
            }
            fputc('\n', m);
        }
    }
    char *js = json_dumps(meta, JSON_COMPACT | JSON_REAL_PRECISION(10));
    fprintf(m, "FRAMEMETA %s\n", js ? js : "{}");
    free(js);
    return stream_finish(m, &buf, &len, "text/plain; charset=utf-8", out);
}

/* ---- bands CSV: the evaluated grid itself ---- */

static int csv_write(const fmt_grid *g, const double *e, const fmt_options *o, const json_t *meta, fmt_output *out)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m) return ENGINE_ENOMEM;
    const char *key;
    json_t *v;
    json_object_foreach(json_object_get(meta, "labels"), key, v)
    {
        fprintf(m, "# %s: %s\n", key, json_string_value(v));
    }
    fprintf(m, "# empty band cell: no energy (or below -100 dB); band_sum_db: the energy sum of the bands\n");
    fprintf(m, "azimuth_deg,elevation_deg,art_theta_deg,art_phi_deg,radius_m,band_sum_db");
    for (int k = 0; k < BANDS_N; k++) fprintf(m, ",L_%g_hz_db", bands_nominal_hz(k));
    fputc('\n', m);
    for (int i = 0; i < g->nel; i++)
        for (int j = 0; j < g->naz; j++) {
            size_t d = (size_t)i * g->naz + j;
            double th, ph, l[BANDS_N];
            fmt_art_from_frame(g->az[j], g->el[i], &th, &ph);
            for (int k = 0; k < BANDS_N; k++) l[k] = file_level(e[d * BANDS_N + k], k, g, o);
            double sum = bands_sum_db(l, BANDS_N);
            fprintf(m, "%g,%g,%.4f,%.4f,%g,", g->az[j], g->el[i], th, ph, o->radius_m);
            if (isfinite(sum)) fprintf(m, "%.3f", sum);
            for (int k = 0; k < BANDS_N; k++) {
                if (isnan(l[k]))
                    fputc(',', m);
                else
                    fprintf(m, ",%.3f", l[k]);
            }
            fputc('\n', m);
        }
    return stream_finish(m, &buf, &len, "text/csv; charset=utf-8", out);
}

/* ---- the hooks of /hemisphere and /predict ---- */

static int art_grid(fmt_sphere *s, const fmt_options *o)
{
    double pmax = o->upper ? 180 : 90, pstep = o->kind == FMT_HEM ? 10 : o->phi_step;
    double tstep = o->kind == FMT_HEM ? 10 : o->theta_step;
    int nphi = (int)lround(2 * pmax / pstep) + 1, nth = (int)lround(180 / tstep) + 1;
    if (sphere_alloc(s, nphi, nth)) return -1;
    for (int i = 0; i < nphi; i++) s->phi[i] = -pmax + i * pstep;
    for (int j = 0; j < nth; j++) s->theta[j] = j * tstep;
    s->radius_m = o->radius_m;
    s->format = o->kind == FMT_AAM ? "aam-netcdf" : "norah2-hem";
    return 0;
}

int fmt_write(const fmt_options *o, const fmt_source *in, const fmt_grid *g, fmt_output *out, char *err, size_t n)
{
    memset(out, 0, sizeof *out);
    if (err && n) err[0] = 0;
    if (o->kind == FMT_NONE) return snprintf(err, n, "not an interchange format"), ENGINE_EINVAL;
    if (!g->amp_pa || g->nharm < 2 || !(g->period_s > 0) || g->nel < 1 || g->naz < 1)
        return snprintf(err, n, "the %s writer needs the grid's harmonic amplitudes",
                        o->kind == FMT_AAM   ? "aam-netcdf"
                        : o->kind == FMT_HEM ? "norah2-hem"
                                             : "bands-csv"),
               ENGINE_EINVAL;
    derived d;
    derive(in, &d);
    fill_stats st = {0};
    double *e = grid_band_energy(in->samples, g, &st.outside_share);
    if (!e) return ENGINE_ENOMEM;
    fmt_sphere s = {0};
    if (o->kind != FMT_BANDS_CSV && art_grid(&s, o)) {
        free(e);
        return ENGINE_ENOMEM;
    }
    if (o->kind != FMT_BANDS_CSV) fill_sphere(&s, g, e, o, &st);
    json_t *meta = meta_json(in, g, o, &d, &st);
    int rc = !meta                ? ENGINE_ENOMEM
             : o->kind == FMT_AAM ? aam_write(&s, o, &d, meta, out, err, n)
             : o->kind == FMT_HEM ? hem_write(&s, o, &d, meta, out)
                                  : csv_write(g, e, o, meta, out);
    json_decref(meta);
    fmt_sphere_free(&s);
    free(e);
    return rc;
}
