/*
 * footprint.h — the noise at a ground receiver from a source moving along a
 * flight path (issue 17): per emission time, the source's tones in the
 * direction of the receiver, Doppler-shifted, spread, absorbed, reflected by
 * the ground, A-weighted, summed in energy at the reception time.
 *
 * Frames: the ground frame of CONTRACT.md (x east, y north, z up above the
 * ground plane z = 0, metres). Directions from the hub: the hub frame of
 * CONTRACT.md (tip-path plane; azimuth 0 aft, 90 advancing side, elevation
 * positive below the plane), obtained from the heading, the tip-path-plane
 * pitch (nose down < 0) and roll (right side down > 0) exactly as the flight
 * test processing does (dedoppler_direction, engine/flight/dedoppler.h).
 *
 * The source: tones (frequency f_n, mean square ms_n at radius r_ref, no
 * absorption) on a regular direction grid: azimuth az_j = j 360/naz deg
 * (periodic), elevation el_i = el0 + i el_step (clamped at the ends).
 * Between grid directions the mean square of each tone is interpolated
 * bilinearly in (elevation, azimuth) — in energy, so the interpolation never
 * overshoots the neighbouring directions' levels.
 *
 * Per emission time tau_k (hub at x_s, velocity v) and receiver x_r:
 *   d = x_r - x_s, r = |d| (at least 1 m), M_r = v.d / (r c), t_k = tau_k + r / c;
 *   f'_n = f_n / (1 - M_r) (Doppler);
 *   ms'_n = ms_n (r_ref / r)^2 10^(-alpha(f'_n) r / 10) G_b(f'_n) — the level the
 *   co-moving virtual observer at r_ref in direction d sees, moved to r with
 *   the amplitude kept (the Doppler amplification belongs to the source, as
 *   in the flight-test processing: de-Dopplerization keeps it too);
 *   G_b the band-averaged ground factor of the one-third-octave band of f'_n
 *   (propagation.h), image source at (x_s, y_s, -z_s);
 *   LA_k = 10 lg( sum_n A(f'_n) ms'_n / p0^2 );
 *   dt_k = (1 - M_r) w_k, w_k the emission-time quadrature weight (trapezoid):
 *   the reception-time span the sample stands for (dt/dtau = 1 - M_r).
 * Tones outside the band range (8.9 Hz .. 11.2 kHz after the shift) are left
 * out (A-weighting -70 dB below, and the ground factor is defined per band).
 *
 * So for an omnidirectional source of constant ms at r_ref in level flight at
 * height h and speed V, without absorption, over a ground with G = const,
 * SEL = 10 lg( ms r_ref^2 G pi / (h V) / (p0^2 1 s) ) exactly in the limit
 * of a long path: int dt / r^2 over reception time = int (1 - M_r) dtau / r^2
 * = pi / (h V) (the odd part of M_r integrates to zero).
 *
 * Ownership: footprint_workspace holds every array a receiver needs
 * (allocated once per thread, reused for every receiver; nothing is
 * allocated in the loops). Sources and emissions are borrowed.
 */
#ifndef FRAME_FOOTPRINT_H
#define FRAME_FOOTPRINT_H

#include <stddef.h>

#include "engine/propagation/propagation.h"
#include "engine/propagation/levels.h"
#include "engine/signal/bands.h"

typedef struct {
    int naz, nel, ntone;
    double el0_deg, el_step_deg; /* az step = 360 / naz */
    const double *freq_hz;       /* [ntone], ascending */
    const double *ms_pa2;        /* [(i * naz + j) * ntone + n] */
    double r_ref_m;
} footprint_source;

typedef struct {
    double t_s, pos_m[3], vel_m_s[3];
    double heading_deg, pitch_deg, roll_deg;
    double weight_s; /* emission-time quadrature weight */
    int source;      /* index into the sources */
} footprint_emission;

typedef enum { FOOTPRINT_GROUND_NONE = 0, FOOTPRINT_GROUND_HARD, FOOTPRINT_GROUND_SOFT } footprint_ground;

typedef struct {
    double sound_speed_m_s, density_kg_m3;
    int absorption; /* 1: ISO 9613-1 with air */
    propagation_air air;
    footprint_ground ground;
    double flow_resistivity_pa_s_m2; /* soft ground */
    int want_bands;                  /* keep the unweighted band levels (EPNL) */
} footprint_options;

typedef struct footprint_workspace footprint_workspace;

/* Workspace for nemit emission times and sources of at most max_tones tones; NULL if out of memory. */
footprint_workspace *footprint_workspace_alloc(int nemit, int max_tones);
void footprint_workspace_free(footprint_workspace *w);

/* One receiver's history, valid until the next call on the workspace: n samples in reception order. */
typedef struct {
    int n;
    const double *t_s;     /* reception times */
    const double *la_db;   /* A-weighted level */
    const double *ms_a;    /* A-weighted mean square, Pa^2 */
    const double *dt_s;    /* reception-time weights */
    const double *band_db; /* [k * BANDS_N + b] unweighted band levels (want_bands), else NULL */
} footprint_history;

int footprint_receiver(footprint_workspace *w, const footprint_source *src, int nsrc, const footprint_emission *em,
                       int nemit, const footprint_options *o, const double rec_m[3], footprint_history *out);

#endif
