/*
 * dedoppler.h — time-domain de-Dopplerization (seed §4.2, eq. 4.1,
 * Appendix A): a ground microphone's recording turned into the signal of a
 * "virtual inflight observer" that moves with the hub at a fixed radius, in
 * the direction of the microphone as seen from the hub.
 *
 * For every recorded sample (received at t on the recording clock):
 *  1. the emission time tau solves eq. 4.1, t - tau - |x_mic - x_s(tau)|/a0 = 0.
 *     Start: eq. A.10 generalised to the straight line through the source
 *     state at the previous solution (at the track start for the first
 *     sample); then Newton on the tracking spline, g' = -(1 - M_r) (eq. A.8),
 *     to |dtau| < 1e-12 s (two or three steps).
 *  2. the spherical-spreading correction to the hemisphere radius:
 *     p_v = p * r(tau) / R_ref. Doppler amplification 1/|1 - M_r| is NOT
 *     removed (seed §4.2 and A.2: it belongs to the source, which the FW-H
 *     model accounts for). Atmospheric absorption is not corrected.
 *  3. the non-uniform (tau_i, p_v,i) are resampled onto a uniform emission-time
 *     grid by a natural cubic spline. Aliasing (§4.2): dtau/dt = 1/(1 - M_r),
 *     so while the source recedes (M_r < 0) the emission-time spacing shrinks
 *     to dt/(1 + |M_r|) and the recorded band reaches fs (1 + |M_r|)/2 in
 *     emission time; a uniform grid at fs would fold it. The output rate
 *     therefore defaults to fs * (1 + M_max), M_max the largest track Mach
 *     number, at least the local emission-time rate everywhere (the seed
 *     recommends 30 % more). The cubic spline's interpolation error is below
 *     -60 dB for content under fs/8; content near the recording's Nyquist is
 *     attenuated by the spline, not folded.
 *
 * Directions: the hub frame of CONTRACT.md: +x aft, +y advancing side
 * (starboard: blades turn counter-clockwise seen from above), +z up along the
 * tip-path-plane normal. Built from the heading (tracked, given, or the
 * horizontal track direction), then the tip-path-plane pitch (nose down < 0)
 * about the lateral axis and roll (right side down > 0) about the pitched
 * longitudinal axis. azimuth_deg: 0 aft, 90 advancing, 180 ahead, in [0, 360);
 * elevation_deg: positive below the tip-path plane.
 *
 * Time: output sample k is at emission time tau_k = t0_s + k / fs_hz on the
 * recording clock. A co-moving observer at R_ref receives it at
 * tau_k + R_ref / a0 (a constant delay, not applied).
 *
 * Ownership: dedoppler_run allocates out's arrays; dedoppler_signal_free
 * releases them. The track and the input samples are borrowed for the call.
 * Re-entrant: no state outside the arguments.
 */
#ifndef FRAME_DEDOPPLER_H
#define FRAME_DEDOPPLER_H

#include <stddef.h>

#include "engine/flight/track.h"

#define DEDOPPLER_MAX_SAMPLES 50000000

typedef struct {
    double pos_m[3]; /* microphone, ground frame */
    double sample_rate_hz;
    double start_time_s; /* recording clock of sample 0 */
    int n;
    const double *pressure_pa;
} dedoppler_mic;

typedef struct {
    double sound_speed_m_s;
    double radius_m;    /* hemisphere (reference) radius R_ref */
    double out_rate_hz; /* 0: sample_rate * (1 + M_max) */
    int has_attitude;   /* constant tip-path-plane attitude (else the track's, else level) */
    double tpp_pitch_deg, tpp_roll_deg;
    int has_heading; /* constant heading (else the track's, else the track direction) */
    double heading_deg;
} dedoppler_options;

typedef struct {
    int n;
    double t0_s, fs_hz;                  /* emission time of sample 0, uniform rate */
    double *pressure_pa;                 /* virtual observer at R_ref */
    double *azimuth_deg, *elevation_deg; /* hub-frame direction hub -> mic at tau_k */
    double *distance_m;                  /* |x_mic - x_s(tau_k)| */
    double *mach_r;                      /* source Mach number toward the mic, M_r(tau_k) */
} dedoppler_signal;

/* Emission time for reception time t at mic_pos: eq. 4.1 by Newton from
 * guess (NAN: the straight-line closed form at the track state of t).
 * Returns 0, or -1 when the emission falls outside the track. dist_m and
 * mach_r (either may be NULL) receive r(tau) and M_r(tau). */
int dedoppler_emission_time(const track *tr, const double mic_pos[3], double t_s, double a0, double guess,
                            double *tau_s, double *dist_m, double *mach_r);

/* Eq. A.10 generalised: emission time of t for a source moving on the
 * straight line x0 + v (tau - t0) (subsonic root). -1 if supersonic. */
int dedoppler_straight_line(const double x0[3], const double v[3], double t0_s, const double mic_pos[3], double t_s,
                            double a0, double *tau_s);

/* Hub-frame direction of the unit vector d (ground frame) for heading,
 * pitch and roll in degrees. */
void dedoppler_direction(const double d[3], double heading_deg, double pitch_deg, double roll_deg, double *azimuth_deg,
                         double *elevation_deg);

int dedoppler_run(const track *tr, const dedoppler_mic *mic, const dedoppler_options *opt, dedoppler_signal *out,
                  char *err, size_t errn);
void dedoppler_signal_free(dedoppler_signal *s);

#endif
