/*
 * track.h — the aircraft track: a smooth interpolating spline through the
 * tracking points, so the hub position and velocity (and, when tracked,
 * heading and tip-path-plane attitude) are known at any instant of the
 * recording clock (seed §4.2: "a continuous piecewise-defined spline is fit
 * to the tracking data").
 *
 * Frame: the ground frame of CONTRACT.md ("Flight-test recordings"): x east,
 * y north, z up, metres. Time: the tracking clock; clock_offset_s is added to
 * every tracking time to put it on the recording clock (t_rec = t_trk +
 * offset), and every query below is on the recording clock.
 *
 * Interpolation: natural cubic spline (C2; reproduces straight-line,
 * constant-speed motion exactly) through >= 3 points, linear through 2.
 * Heading (degrees, compass: 0 north, 90 east) is unwrapped before it is
 * splined; pitch and roll are splined as given. Outside [t_first, t_last]
 * track_state fails (no extrapolation).
 *
 * Ownership: track_alloc copies the arrays it is given; the caller frees
 * them whenever it likes. A track is immutable after track_alloc, so
 * track_state on one track from several threads is safe (GSL is evaluated
 * without an accelerator). track_free releases it.
 *
 * Errors: NULL / negative return with a one-line message in err[n].
 */
#ifndef FRAME_TRACK_H
#define FRAME_TRACK_H

#include <stddef.h>

#define TRACK_MAX_POINTS 1000000

typedef struct track track;

typedef struct {
    double pos_m[3];            /* hub position, ground frame */
    double vel_m_s[3];          /* hub velocity, ground frame */
    int has_heading;            /* heading_deg from tracking (else 0) */
    double heading_deg;         /* compass, 0 north, 90 east */
    int has_attitude;           /* pitch_deg/roll_deg from tracking (else 0) */
    double pitch_deg, roll_deg; /* tip-path plane vs horizontal, nose down < 0, right down > 0 */
} track_point;

/* n points at strictly increasing t_s. heading_deg, pitch_deg, roll_deg
 * may each be NULL (pitch and roll only together). */
track *track_alloc(int n, const double *t_s, const double *x_m, const double *y_m, const double *z_m,
                   const double *heading_deg, const double *pitch_deg, const double *roll_deg, double clock_offset_s,
                   char *err, size_t errn);
void track_free(track *tr);

/* Recording-clock span covered by the track. */
double track_t_first(const track *tr);
double track_t_last(const track *tr);

/* State at recording-clock time t_s; -1 outside the span or on a GSL error. */
int track_state(const track *tr, double t_s, track_point *out);

/* Position only (cheaper); -1 outside the span. */
int track_position(const track *tr, double t_s, double pos_m[3], double vel_m_s[3]);

#endif
