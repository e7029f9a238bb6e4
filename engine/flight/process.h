/*
 * process.h — the measurement-processing chain of seed Chapter 4 over all
 * ground microphones of one flight-test run: for each microphone,
 *   dedoppler_run  (§4.2: virtual inflight observer on the hemisphere),
 *   ricker_passages + ricker_revolutions  (§4.3: rotor periods from the signal),
 *   average_run  (§4.3, §4.5: per-bin averaged main/tail signals, residual, quality),
 * giving one virtual observer per angular bin along each microphone's path.
 *
 * Ownership: process_run allocates everything in process_result;
 * process_result_free releases it. The track, microphones and their samples
 * are borrowed for the call. Re-entrant.
 * Progress: progress(ud, fraction) is called after each microphone; a
 * nonzero return stops the run (process_run returns 1, result empty).
 * Errors: -1 with a one-line message naming the microphone in err[n].
 */
#ifndef FRAME_PROCESS_H
#define FRAME_PROCESS_H

#include <stddef.h>

#include "engine/flight/average.h"
#include "engine/flight/dedoppler.h"
#include "engine/flight/ricker.h"
#include "engine/flight/track.h"

#define PROCESS_MAX_MICS 256

typedef struct {
    int blades;
    double main_rotor_hz; /* nominal */
    double tail_rotor_hz; /* nominal; 0: no tail-rotor separation */
    double sound_speed_m_s;
    double radius_m; /* hemisphere radius */
    double bin_deg;  /* 0: 5 */
    int samples;     /* per revolution, 0: 1024 */
    int has_attitude;
    double tpp_pitch_deg, tpp_roll_deg;
    int has_heading;
    double heading_deg;
    int smooth_passages; /* ricker_revolutions fit half-width; 0: 4 b; <0: none */
    int min_revs;        /* 0: 2 */
} process_options;

typedef struct {
    int nstarts;      /* revolution boundaries found */
    double *starts_s; /* [nstarts], emission time */
    double mean_period_s, period_std_s;
    int first_bin, nbins; /* this microphone's observers in process_result.obs */
    double elevation_min_deg, elevation_max_deg;
} process_mic_result;

typedef struct {
    int mic;         /* index of the microphone */
    average_bin bin; /* owned */
} process_observer;

typedef struct {
    int nmics;
    process_mic_result *mics;
    int nobs;
    process_observer *obs;
} process_result;

int process_run(const track *tr, const dedoppler_mic *mics, int nmics, const process_options *opt, process_result *out,
                int (*progress)(void *ud, double fraction), void *ud, char *err, size_t errn);
void process_result_free(process_result *r);

#endif
