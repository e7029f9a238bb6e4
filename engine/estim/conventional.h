/*
 * conventional.h — the conventional, data-driven baseline (seed §5.2, as in
 * RNM): hemisphere levels interpolated on an energy basis between measured
 * conditions, per direction, linearly in one chosen parameter s (flight-path
 * angle, airspeed, or a governing parameter):
 *
 *   p^2(s) = p^2_a + (s - s_a) / (s_b - s_a) (p^2_b - p^2_a),  p^2 = 10^(L/10)
 *
 * between the two measured conditions bracketing s (sorted by s; duplicate
 * s values are averaged on an energy basis). Outside the measured range the
 * end pair is extended (linear extrapolation of p^2, as the seed's Figure
 * 5.27), and where that goes below CONVENTIONAL_FLOOR times the smaller of
 * the two end energies it is held there (an energy cannot be negative).
 *
 * Pure function, allocation inside (freed before returning), thread-safe.
 * Errors: 0 on success, negative with a message in err[n].
 */
#ifndef FRAME_CONVENTIONAL_H
#define FRAME_CONVENTIONAL_H

#include <stddef.h>

#define CONVENTIONAL_FLOOR          1e-3 /* -30 dB below the quieter end condition */
#define CONVENTIONAL_MAX_CONDITIONS 256

/* levels_db [m][ndir]: condition k at s[k]. out_db [ndir] at s_q;
 * *extrapolated (may be NULL) = 1 when s_q is outside [min s, max s]. */
int conventional_interpolate(const double *s, const double *levels_db, int m, int ndir, double s_q, double *out_db,
                             int *extrapolated, char *err, size_t n);

#endif
