/*
 * interchange.h — hemisphere interchange formats (issue 9): AAM/RNM netCDF
 * source spheres, NORAH2 / ECAC Doc 32 .hem tables and a band CSV, written
 * from a model hemisphere (api/formats/interchange.c) and read back for import
 * (api/formats/interchange_read.c). The layouts follow ../shared/anchors/formats.md.
 * The codecs know the engine's types and jansson only: no store, no request
 * (the handlers parse the request into fmt_options and hand over buffers),
 * no problem documents (errors are a status and a message). Prefix fmt_.
 *
 * Angles. FRAME's hub frame is +x aft, +y advancing side, +z up; an observer
 * at azimuth phi (0 aft, 90 advancing, 180 ahead) and elevation theta
 * (positive below the tip-path plane) has the unit vector
 *     e = (cos theta cos phi, cos theta sin phi, -sin theta).
 * The ART angles of the formats are THETA from the nose (0 nose, 180 tail)
 * and PHI lateral from straight down (positive to starboard), with the unit
 * vector (cos THETA, sin THETA sin PHI, sin THETA cos PHI) in (forward,
 * starboard, down). Forward is -x (the free stream flows toward +x, so the
 * rotor moves toward -x), starboard is +y (blades turn counter-clockwise seen
 * from above, so the advancing side is the right-hand side looking forward),
 * down is -z. Equating components:
 *     cos THETA           = -cos theta cos phi
 *     sin THETA sin PHI   =  cos theta sin phi
 *     sin THETA cos PHI   =  sin theta
 * so THETA = acos(-cos theta cos phi), PHI = atan2(cos theta sin phi,
 * sin theta), and back theta = asin(sin THETA cos PHI), phi =
 * atan2(sin THETA sin PHI, -cos THETA) (mod 360). The nose (phi 180,
 * theta 0) is THETA 0; straight down (theta 90) is THETA 90, PHI 0; the
 * advancing side in the plane (phi 90, theta 0) is THETA 90, PHI 90.
 * PHI in [-90, 90] with THETA in [0, 180] covers the lower hemisphere and
 * its rim; |PHI| > 90 (up to 180, straight up) is the upper one. "Down" is
 * the tip-path-plane normal, not gravity (the files say so).
 *
 * Ownership: fmt_sphere owns its arrays and meta
 * (fmt_sphere_free); fmt_band_grid likewise.
 */
#ifndef FRAME_API_INTERCHANGE_H
#define FRAME_API_INTERCHANGE_H

#include <jansson.h>
#include <stddef.h>
#include "engine/engine.h"
#include "engine/signal/bands.h"

#define FMT_MISSING       (-999.0) /* the formats' "no value" */
#define FMT_AAM_RADIUS_M  30.48    /* 100 ft */
#define FMT_HEM_POLDIST_M 60.0
/* ICAO reference atmosphere of the NORAH2 tables, used by default. */
#define FMT_T_K           298.15
#define FMT_RH_PCT        70.0
#define FMT_P_PA          101325.0
#define FMT_MAX_CELLS     (1 << 22) /* phi x theta x frequency a file may hold */

/* ---- the ART sphere (api/formats/sphere.c) ---- */
void fmt_art_from_frame(double az_deg, double el_deg, double *theta_deg, double *phi_deg);
void fmt_frame_from_art(double theta_deg, double phi_deg, double *az_deg, double *el_deg);

/* A sphere on an ART grid: level_db[(i * ntheta + j) * nfreq + k] at
 * phi[i], theta[j], freq[k] (degrees, Hz), the file's levels at radius_m,
 * NAN where the file has no value. meta: what the file says besides
 * (scalars, header constants, attributes, FRAME's labels when it wrote it). */
typedef struct {
    int nphi, ntheta, nfreq;
    double *phi, *theta, *freq;
    double *level_db;
    double radius_m;
    json_t *meta;
    const char *format; /* "aam-netcdf" or "norah2-hem" (static) */
} fmt_sphere;

void fmt_sphere_free(fmt_sphere *s);

/* ---- readers (api/formats/interchange_read.c) ---- */
/* 0, or -1 with the reason in err[n] (the file is refused whole). */
int fmt_read_aam(const void *buf, size_t len, fmt_sphere *s, char *err, size_t n);
int fmt_read_hem(const char *buf, size_t len, fmt_sphere *s, char *err, size_t n);
/* {"phi_deg", "theta_deg", "frequency_hz", "levels_db"[phi][theta][freq]
 * (null = no value)} and back. */
json_t *fmt_levels_json(const fmt_sphere *s);
int fmt_levels_parse(const json_t *j, fmt_sphere *s, char *err, size_t n);
/* Whether the file's levels include absorption from the centre to radius_m,
 * in which atmosphere (the file's, or the ICAO reference when it does not
 * say); 0 when they do not. */
int fmt_absorption(const fmt_sphere *s, double *t_k, double *rh_pct, double *p_pa);

/* ---- FRAME's azimuth x elevation grid ---- */
typedef struct {
    double radius_m, az_step_deg, el_step_deg, el_min_deg, el_max_deg;
    int want_harmonics; /* keep each direction's harmonic amplitudes */
    double bank_rad;    /* directions given in the level flight frame of a rotor rolled by this
                                  angle about the flight axis (x), advancing side down positive; 0 = none */
} fmt_grid_spec;

/* A model hemisphere as evaluated (api/compute.c fills it). */
typedef struct {
    int naz, nel, nharm, blades;
    double *az, *el; /* [naz], [nel] degrees (CONTRACT.md angles) */
    double radius_m, period_s;
    engine_metrics *metrics; /* [nel * naz], direction (i, j) at i * naz + j */
    double *amp_pa;          /* [nel * naz * nharm]: rotor harmonics 0..nharm-1, Pa amplitude; or NULL */
} fmt_grid;

/* ---- a measured sphere on FRAME's grid (for method: conventional) ----
 * level_db[(i * naz + j) * BANDS_N + k] at el[i], az[j], band k (centres
 * freq[k]), lossless (any absorption the file includes removed) and moved
 * to spec->radius_m by spherical spreading; bilinear in energy over the
 * measured corners (a cell with no value in any band drops out, weights
 * renormalised); a missing band of a measured cell is no energy
 * (-INFINITY); every band NAN where no corner was measured (or outside the
 * file's grid). oaspl_db: the band sum, NAN likewise. */
typedef struct {
    int naz, nel, nband;
    double *az, *el, *freq;
    double *level_db, *oaspl_db;
    double radius_m;
} fmt_band_grid;

/* 0 or -1 (out of memory). */
int fmt_band_grid_from_sphere(const fmt_sphere *s, const fmt_grid_spec *spec, fmt_band_grid *out);
void fmt_band_grid_free(fmt_band_grid *g);

/* ---- the writer (api/formats/interchange.c) ---- */
typedef enum { FMT_NONE, FMT_AAM, FMT_HEM, FMT_BANDS_CSV } fmt_kind;

/* The interchange format named name ("aam-netcdf", "norah2-hem",
 * "bands-csv"), or FMT_NONE. */
fmt_kind fmt_find(const char *name);
/* 1 if format is an interchange format this build writes. */
int fmt_known(const char *format);
/* The default radius of kind's files (the evaluated radius for bands-csv). */
double fmt_default_radius(fmt_kind kind, double evaluated_radius_m);

/* The request's "interchange" options, parsed and defaulted by the handler. */
typedef struct {
    fmt_kind kind;
    double radius_m;          /* the file's radius */
    int absorption;           /* levels include alpha R */
    double t_k, rh_pct, p_pa; /* atmosphere of the absorption */
    double flight_path_deg;
    int fpa_known; /* the request gave a flight path angle */
    double weight_kg;
    const char *weight_source; /* what weight_kg is (static text) */
    int upper;                 /* AAM: the upper hemisphere too */
    double phi_step, theta_step;
    char title[200];
    const char *radius_source; /* why radius_m is what it is (static text), or NULL */
} fmt_options;

/* What the files say about the source besides the levels. */
typedef struct {
    engine_condition cond;
    const json_t *condition; /* cond as the responses show it */
    const char *rotor_name;
    int blades;
    double rotor_radius_m;
    int samples;
    int ground_reflection; /* the levels include the ground reflection */
    long long model_id;    /* 0: none */
    const char *version;   /* FRAME's, for the files' source label */
} fmt_source;

typedef struct {
    char *buf; /* malloc'd */
    size_t len;
    const char *content_type; /* static */
} fmt_output;

/* Writes the grid (which must carry harmonic amplitudes) in o->kind.
 * ENGINE_OK, ENGINE_ENOMEM, or ENGINE_EINVAL with the reason in err[n]. */
int fmt_write(const fmt_options *o, const fmt_source *src, const fmt_grid *g, fmt_output *out, char *err, size_t n);

#endif
