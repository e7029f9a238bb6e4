/*
 * interchange.h — hemisphere interchange formats (issue 9): AAM/RNM netCDF
 * source spheres, NORAH2 / ECAC Doc 32 .hem tables and a band CSV, written
 * from a model hemisphere (api/interchange.c) and read back for import
 * (api/interchange_read.c). The layouts follow ../shared/anchors/formats.md.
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
 * Ownership: interchange_sphere owns its arrays and meta
 * (interchange_sphere_free); interchange_band_grid likewise.
 */
#ifndef FRAME_API_INTERCHANGE_H
#define FRAME_API_INTERCHANGE_H

#include "api/compute.h"
#include "engine/signal/bands.h"

#define INTERCHANGE_MISSING (-999.0)   /* the formats' "no value" */
#define INTERCHANGE_AAM_RADIUS_M 30.48 /* 100 ft */
#define INTERCHANGE_HEM_POLDIST_M 60.0
/* ICAO reference atmosphere of the NORAH2 tables, used by default. */
#define INTERCHANGE_T_K 298.15
#define INTERCHANGE_RH_PCT 70.0
#define INTERCHANGE_P_PA 101325.0
#define INTERCHANGE_MAX_CELLS (1 << 22) /* phi x theta x frequency a file may hold */

void interchange_art_from_frame(double az_deg, double el_deg, double *theta_deg, double *phi_deg);
void interchange_frame_from_art(double theta_deg, double phi_deg, double *az_deg, double *el_deg);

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
    const char *format;            /* "aam-netcdf" or "norah2-hem" (static) */
} interchange_sphere;

void interchange_sphere_free(interchange_sphere *s);
/* Readers: 0, or -1 with the reason in err[n] (the file is refused whole). */
int interchange_read_aam(const void *buf, size_t len, interchange_sphere *s, char *err, size_t n);
int interchange_read_hem(const char *buf, size_t len, interchange_sphere *s, char *err, size_t n);
/* {"phi_deg", "theta_deg", "frequency_hz", "levels_db"[phi][theta][freq]
 * (null = no value)} and back. */
json_t *interchange_levels_json(const interchange_sphere *s);
int interchange_levels_parse(const json_t *j, interchange_sphere *s, char *err, size_t n);
/* Whether the file's levels include absorption from the centre to radius_m,
 * in which atmosphere (the file's, or the ICAO reference when it does not
 * say); 0 when they do not. */
int interchange_absorption(const interchange_sphere *s, double *t_k, double *rh_pct, double *p_pa);

/* ---- a stored measured hemisphere on FRAME's grid (for method:
 * conventional, issue 5) ----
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
} interchange_band_grid;

int api_hemisphere_band_grid(api_ctx *ctx, long long id, const compute_grid_spec *spec,
                             interchange_band_grid *out, api_response *res);
/* The same from a sphere in memory. 0 or -1 (out of memory). */
int interchange_band_grid_from_sphere(const interchange_sphere *s, const compute_grid_spec *spec,
                                      interchange_band_grid *out);
void interchange_band_grid_free(interchange_band_grid *g);

/* The grid /hemisphere should evaluate for an interchange format: the
 * format's radius (unless the body gives radius_m) and the whole lower
 * hemisphere 0..90 (or -90..90 with interchange.upper_hemisphere), unless
 * the body gives elevation_min_deg / elevation_max_deg. For api_hemisphere
 * to call after compute_grid_parse. 0 or a 422 problem. */
int api_interchange_grid_spec(const char *format, const json_t *body, compute_grid_spec *spec, api_response *res);

#endif
