/*
 * signature.h — where a residual sits: energy per band of rotor harmonics,
 * the observer's direction class, straight-line trends, and the share of a
 * residual that a set of signal directions explains once nuisance
 * directions (the loading harmonics, the fitted parameters) are projected
 * out. Pure numerics for GET /models/{id}/compare and /diagnose.
 *
 * Bands (one averaged revolution: DFT bin n is rotor harmonic n; blade-
 * passage harmonic k is rotor harmonic k b):
 *   SIGNATURE_LOWER  blade-passage harmonics 1..5      (LFSPL's band)
 *   SIGNATURE_BVI    blade-passage harmonics 6..40     (BVISPL's band)
 *   SIGNATURE_HIGH   blade-passage harmonics above 40
 *   SIGNATURE_OTHER  rotor harmonics that are not multiples of b: energy
 *                    from sources other than b identical blades (a tail
 *                    rotor, blade-to-blade differences, noise)
 * Energies are mean squares over the revolution, Pa^2 (A_n^2 / 2 per
 * harmonic of amplitude A_n); the four bands sum to the signal's variance.
 *
 * Ownership: every array is the caller's; signature_project allocates its
 * scratch per call (not for hot loops). No state.
 */
#ifndef FRAME_SIGNATURE_H
#define FRAME_SIGNATURE_H

#include <stddef.h>

enum { SIGNATURE_LOWER = 0, SIGNATURE_BVI, SIGNATURE_HIGH, SIGNATURE_OTHER, SIGNATURE_NBANDS };

/* "lower_harmonics", "bvi", "high", "non_blade_passage" */
const char *signature_band_name(int band);

/* Band of rotor harmonic n >= 1 for b blades. */
int signature_band_of(int n, int blades);

/* e[SIGNATURE_NBANDS] from the harmonic amplitudes amp[0..nh) (amp[0], the
 * mean, is ignored). */
void signature_bands(const double *amp, int nh, int blades, double *e);

/* Harmonic amplitudes amp[0..samples/2] of p[samples] by a direct DFT
 * (O(samples^2), allocation-free, thread-safe), scaled so that amp[n]^2 / 2
 * is harmonic n's mean square for every n >= 1, the Nyquist bin included
 * (so the bands sum to the variance exactly). */
void signature_harmonics(const double *p, int samples, double *amp);

/* Direction classes of an observer (CONTRACT.md angles): the plane
 * (|elevation| <= SIGNATURE_PLANE_DEG: in-plane; else below / above), the
 * side (advancing: 30 < azimuth < 150, retreating: 210 < azimuth < 330) and
 * fore-aft (ahead: 120 < azimuth < 240, aft: azimuth < 60 or > 300). */
#define SIGNATURE_PLANE_DEG 15.0
enum {
    SIGNATURE_IN_PLANE = 0,
    SIGNATURE_BELOW,
    SIGNATURE_ABOVE,
    SIGNATURE_ADVANCING,
    SIGNATURE_RETREATING,
    SIGNATURE_AHEAD,
    SIGNATURE_AFT,
    SIGNATURE_NDIRS
};
const char *signature_direction_name(int d); /* "in_plane", "below", ... */
/* in[d] = 1 when the observer belongs to class d. */
void signature_directions(double azimuth_deg, double elevation_deg, int *in);

/* Least-squares line y = slope x + intercept over n >= 2 points; r2 the
 * coefficient of determination (1 when y is constant and fitted exactly).
 * Returns -1 when x does not vary. */
typedef struct {
    double slope, intercept, r2;
} signature_line;
int signature_fit_line(const double *x, const double *y, int n, signature_line *out);

/* Projection of r[rows] onto the directions D (nd columns, column-major,
 * each [rows]) after the nuisance directions Z (nz columns) are projected
 * out of them: D~ = (I - P_Z) D; explained = ||P_D~ r||^2 and proj (may be
 * NULL) = P_D~ r. Columns that vanish (norm below 1e-9 of their original
 * norm after orthogonalisation) are dropped; *rank (may be NULL) receives
 * the number of directions kept. Modified Gram-Schmidt, twice.
 * 0 on success, -1 on allocation failure. */
int signature_project(const double *Z, int nz, const double *D, int nd, size_t rows, const double *r, double *explained,
                      double *proj, int *rank);

/* The same in two steps, for many direction sets against one nuisance:
 * signature_orthonormalise turns the n columns of Q (column-major, [rows]
 * each) into an orthonormal basis of their span in place, dropping
 * vanishing columns, and returns its rank k (the first k columns);
 * signature_explain projects D (nd <= SIGNATURE_MAX_DIRS columns, not
 * modified) off Q[0..k), then r onto what remains: explained energy,
 * proj (may be NULL), rank (may be NULL) and coef (may be NULL, [nd]): r's
 * component along each orthogonalised direction in turn (coef[0] > 0: r
 * leans the way D's first column points). scratch: [(nd) * rows]. */
#define SIGNATURE_MAX_DIRS 16
int signature_orthonormalise(double *Q, int n, size_t rows);
void signature_explain(const double *Q, int k, const double *D, int nd, size_t rows, const double *r, double *scratch,
                       double *explained, double *proj, int *rank, double *coef);

#endif
