/* process.c — the whole Chapter 4 chain over all microphones (see process.h). */
#include "engine/flight/process.h"
#include "engine/engine.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int check_options(const process_options *o, int nmics, char *err, size_t errn)
{
    if (nmics < 1 || nmics > PROCESS_MAX_MICS) {
        return engine_error(err, errn, ENGINE_EINVAL, "microphones: need 1 to %d", PROCESS_MAX_MICS);
    }
    if (o->blades < 1 || o->blades > 12) { return engine_error(err, errn, ENGINE_EINVAL, "blades: must be 1 to 12"); }
    if (!(o->main_rotor_hz > 0) || !(o->tail_rotor_hz >= 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "main_rotor_hz: must be positive (tail_rotor_hz >= 0)");
    }
    if (!(o->sound_speed_m_s > 0) || !(o->radius_m > 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "sound_speed_m_s and hemisphere_radius_m must be positive");
    }
    return 0;
}

static void period_stats(const double *st, int n, double *mean, double *sd)
{
    double s = 0, s2 = 0;
    for (int i = 1; i < n; i++) {
        double T = st[i] - st[i - 1];
        s += T;
        s2 += T * T;
    }
    int m = n - 1;
    *mean = m > 0 ? s / m : 0;
    *sd = m > 1 ? sqrt(fmax(0, (s2 - s * s / m) / (m - 1))) : 0;
}

/* Appends the bins of ar to out (moves their arrays). */
static int append_bins(process_result *out, average_result *ar, int mic)
{
    if (ar->nbins == 0) return 0;
    process_observer *o = realloc(out->obs, sizeof *o * (size_t)(out->nobs + ar->nbins));
    if (!o) return -1;
    out->obs = o;
    for (int i = 0; i < ar->nbins; i++) {
        o[out->nobs + i].mic = mic;
        o[out->nobs + i].bin = ar->bins[i];
    }
    out->nobs += ar->nbins;
    free(ar->bins); /* the arrays now belong to out */
    *ar = (average_result){0};
    return 0;
}

static int one_mic(const track *tr, const dedoppler_mic *mic, const process_options *o, int idx, process_result *out,
                   char *err, size_t errn)
{
    dedoppler_options dopt = {.sound_speed_m_s = o->sound_speed_m_s,
                              .radius_m = o->radius_m,
                              .has_attitude = o->has_attitude,
                              .tpp_pitch_deg = o->tpp_pitch_deg,
                              .tpp_roll_deg = o->tpp_roll_deg,
                              .has_heading = o->has_heading,
                              .heading_deg = o->heading_deg};
    dedoppler_signal s;
    char e2[200] = "out of memory";
    int rc = dedoppler_run(tr, mic, &dopt, &s, e2, sizeof e2);
    if (rc) return engine_error(err, errn, rc, "microphones[%d]: %s", idx, e2);
    process_mic_result *mr = &out->mics[idx];
    mr->elevation_min_deg = 90;
    mr->elevation_max_deg = -90;
    for (int k = 0; k < s.n; k++) {
        mr->elevation_min_deg = fmin(mr->elevation_min_deg, s.elevation_deg[k]);
        mr->elevation_max_deg = fmax(mr->elevation_max_deg, s.elevation_deg[k]);
    }
    ricker_options ro = {.passage_hz = o->blades * o->main_rotor_hz};
    int maxp = (int)(s.n / s.fs_hz * ro.passage_hz * 1.3) + 8, np = 0;
    double *pass = malloc(sizeof(double) * (size_t)maxp);
    mr->starts_s = malloc(sizeof(double) * (size_t)maxp);
    rc = (pass && mr->starts_s) ? 0 : ENGINE_ENOMEM; /* e2 says "out of memory" */
    if (rc == 0) rc = ricker_passages(s.pressure_pa, s.n, s.t0_s, s.fs_hz, &ro, pass, maxp, &np, e2, sizeof e2);
    if (rc == 0) {
        int sm = o->smooth_passages == 0 ? 4 * o->blades : o->smooth_passages < 0 ? 0 : o->smooth_passages;
        mr->nstarts = ricker_revolutions(pass, np, o->blades, sm, mr->starts_s, maxp);
        period_stats(mr->starts_s, mr->nstarts, &mr->mean_period_s, &mr->period_std_s);
    }
    average_options ao = {.samples = o->samples,
                          .bin_deg = o->bin_deg,
                          .min_revs = o->min_revs,
                          .tail_ratio = o->tail_rotor_hz > 0 ? o->tail_rotor_hz / o->main_rotor_hz : 0};
    average_result ar = {0};
    if (rc == 0)
        rc = average_run(s.pressure_pa, s.n, s.t0_s, s.fs_hz, s.azimuth_deg, s.elevation_deg, mr->starts_s, mr->nstarts,
                         &ao, &ar, e2, sizeof e2);
    mr->first_bin = out->nobs;
    if (rc == 0 && append_bins(out, &ar, idx)) {
        snprintf(e2, sizeof e2, "out of memory");
        rc = ENGINE_ENOMEM;
    }
    mr->nbins = out->nobs - mr->first_bin;
    if (rc) engine_error(err, errn, rc, "microphones[%d]: %s", idx, e2);
    average_result_free(&ar);
    free(pass);
    dedoppler_signal_free(&s);
    return rc;
}

int process_run(const track *tr, const dedoppler_mic *mics, int nmics, const process_options *opt, process_result *out,
                int (*progress)(void *ud, double fraction), void *ud, char *err, size_t errn)
{
    *out = (process_result){0};
    if (!tr || !mics || !opt || check_options(opt, nmics, err, errn)) return ENGINE_EINVAL;
    out->mics = calloc((size_t)nmics, sizeof *out->mics);
    if (!out->mics) { return engine_error(err, errn, ENGINE_ENOMEM, "process: out of memory"); }
    out->nmics = nmics;
    for (int i = 0; i < nmics; i++) {
        int rc = one_mic(tr, &mics[i], opt, i, out, err, errn);
        if (rc) {
            process_result_free(out);
            return rc;
        }
        if (progress && progress(ud, (i + 1.0) / nmics)) {
            process_result_free(out);
            return 1;
        }
    }
    return 0;
}

void process_result_free(process_result *r)
{
    if (!r) return;
    for (int i = 0; i < r->nobs; i++) {
        average_bin *b = &r->obs[i].bin;
        free(b->main_pa);
        free(b->tail_pa);
        free(b->lag_samples);
        free(b->residual_psd);
    }
    free(r->obs);
    for (int i = 0; i < r->nmics; i++) free(r->mics[i].starts_s);
    free(r->mics);
    *r = (process_result){0};
}
