/* process.c — POST /process: validation and the job runner (see process.h).
 *
 * The dataset it writes (CONTRACT.md "Measurement dataset"): source
 * "flight_test", the request's rotor, one condition labelled with the run's
 * name, phase_reference "unknown" (no once-per-rev sensor: the fit aligns
 * each observer), and one observer per angular bin of each microphone's
 * path: label "<mic>_b<k>", azimuth_deg, elevation_deg, radius_m (the
 * hemisphere radius), sample_rate_hz = samples / (mean measured rotor
 * period), pressure_pa (one averaged main-rotor revolution), noise_pa (the
 * standard deviation of that average, average.h). The condition: the
 * request's "condition" if given; otherwise mach_hover from the measured
 * rotor speed, mu from the mean track speed, ct from flight.mass_kg, lambda
 * from eq. 2.19 at the tip-path-plane angle. That angle (and the tilt of the
 * hub frame of the directions) comes from attitude, the tracked pitch/roll,
 * the condition's alpha_tpp_deg, or trim eq. 2.16 (flight.mass_kg and the
 * rotor's flat_plate_area_m2), else a level plane is assumed and said so.
 * The job's result: dataset_id, the condition, how the attitude was
 * obtained, per microphone the rotor periods, and per observer its quality
 * (revolutions averaged, eq. 4.5 moving standard deviation, spread, level,
 * tail-rotor level, residual spectrum). */
#include "api/process.h"
#include "api/formats/wav.h"
#include "api/datasets.h"
#include "api/validate.h"
#include "engine/signal/units.h"
#include "engine/engine.h"
#include "engine/flight/process.h"
#include "engine/trim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char label[64];
    double pos[3], fs, t0;
    int n;
    double *p;
} preq_mic;

typedef struct preq {
    const char *name;
    const json_t *rotor_j, *condition_j;
    api_rotor rotor;
    int blades;
    double a0, rho, f_main, f_tail, radius, bin_deg;
    int samples;
    int ntrack;
    double *tt, *tx, *ty, *tz, *th, *tp, *tr; /* th, tp, tr may be NULL */
    double clock_offset;
    int has_attitude;
    double pitch, roll;
    int has_mass;
    double mass;
    int nmics;
    preq_mic *mics;
    struct preq *repeats; /* further runs of the same condition ("repeats"), tracking and mics only */
    int nrepeats;
} preq;

static void preq_free(preq *q)
{
    for (int k = 0; k < q->nrepeats && q->repeats; k++) preq_free(&q->repeats[k]);
    free(q->repeats);
    free(q->tt);
    free(q->th);
    free(q->tp);
    for (int i = 0; i < q->nmics && q->mics; i++) free(q->mics[i].p);
    free(q->mics);
    api_rotor_free(&q->rotor);
    memset(q, 0, sizeof *q);
}

/* A numeric array field of exactly n (n < 0: any 1..max) finite values. */
static int num_array(const json_t *o, const char *key, const char *path, long n, long max, double **out, long *len,
                     api_invalid *e)
{
    char f[200];
    snprintf(f, sizeof f, "%s.%s", path, key);
    const json_t *a = json_object_get(o, key);
    if (!json_is_array(a)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an array of numbers", f);
    long m = (long)json_array_size(a);
    if ((n >= 0 && m != n) || m < 1 || m > max)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s has %ld values; %s are required", f, m,
                               n >= 0 ? "as many as tracking.time_s" : "1 to the limit");
    double *v = malloc(sizeof(double) * (size_t)m);
    if (!v) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    for (long i = 0; i < m; i++) {
        const json_t *x = json_array_get(a, (size_t)i);
        if (!json_is_number(x) || !isfinite(json_number_value(x))) {
            free(v);
            return api_invalid_set(e, API_P_VALIDATION, f, "%s[%ld] must be a finite number", f, i);
        }
        v[i] = json_number_value(x);
    }
    *out = v;
    if (len) *len = m;
    return 0;
}

static int parse_tracking(const json_t *t, preq *q, api_invalid *e)
{
    static const char *const known[] = {"time_s",         "x_m", "y_m", "z_m", "heading_deg", "pitch_deg", "roll_deg",
                                        "clock_offset_s", NULL};
    if (!json_is_object(t))
        return api_invalid_set(e, API_P_VALIDATION, "tracking", "tracking is required (an object of arrays)");
    if (api_only_keys_v(t, "tracking", known, e)) return e->status;
    double *tmp[4] = {0};
    long n = 0;
    if (num_array(t, "time_s", "tracking", -1, PROCESS_MAX_TRACK_POINTS, &tmp[0], &n, e)) return e->status;
    q->ntrack = (int)n;
    q->tt = malloc(sizeof(double) * (size_t)n * 4);
    if (!q->tt) {
        free(tmp[0]);
        return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    }
    memcpy(q->tt, tmp[0], sizeof(double) * (size_t)n);
    free(tmp[0]);
    q->tx = q->tt + n;
    q->ty = q->tx + n;
    q->tz = q->ty + n;
    const char *keys[3] = {"x_m", "y_m", "z_m"};
    double *dst[3] = {q->tx, q->ty, q->tz};
    for (int k = 0; k < 3; k++) {
        double *v;
        if (num_array(t, keys[k], "tracking", n, n, &v, NULL, e)) return e->status;
        memcpy(dst[k], v, sizeof(double) * (size_t)n);
        free(v);
    }
    if (n < 2) return api_invalid_set(e, API_P_VALIDATION, "tracking.time_s", "tracking needs at least 2 points");
    for (long i = 1; i < n; i++)
        if (!(q->tt[i] > q->tt[i - 1]))
            return api_invalid_set(e, API_P_VALIDATION, "tracking.time_s",
                                   "tracking.time_s[%ld] must be later than the point before", i);
    if (json_object_get(t, "heading_deg") && num_array(t, "heading_deg", "tracking", n, n, &q->th, NULL, e))
        return e->status;
    int hp = json_object_get(t, "pitch_deg") != NULL, hr = json_object_get(t, "roll_deg") != NULL;
    if (hp != hr)
        return api_invalid_set(e, API_P_VALIDATION, hp ? "tracking.roll_deg" : "tracking.pitch_deg",
                               "tracking.pitch_deg and tracking.roll_deg go together");
    if (hp) {
        double *r = NULL;
        if (num_array(t, "pitch_deg", "tracking", n, n, &q->tp, NULL, e) ||
            num_array(t, "roll_deg", "tracking", n, n, &r, NULL, e))
            return e->status;
        q->tr = r; /* freed with tp: see below */
        double *both = realloc(q->tp, sizeof(double) * (size_t)n * 2);
        if (!both) {
            free(r);
            return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
        }
        memcpy(both + n, r, sizeof(double) * (size_t)n);
        free(r);
        q->tp = both;
        q->tr = both + n;
    }
    return api_number_v(t, "clock_offset_s", "tracking", 0, 0, -1e6, 1e6, &q->clock_offset, e);
}

static int parse_mic(const json_t *m, const char *f, preq_mic *out, long *total, api_invalid *e)
{
    static const char *const known[] = {"label",
                                        "x_m",
                                        "y_m",
                                        "z_m",
                                        "sample_rate_hz",
                                        "start_time_s",
                                        "pressure_pa",
                                        "wav_base64",
                                        "wav_channel",
                                        "wav_pa_per_unit",
                                        NULL};
    if (!json_is_object(m)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
    if (api_only_keys_v(m, f, known, e)) return e->status;
    const json_t *l = json_object_get(m, "label");
    char lf[200];
    snprintf(lf, sizeof lf, "%s.label", f);
    if (!json_is_string(l) || json_string_length(l) == 0 || json_string_length(l) > 48)
        return api_invalid_set(e, API_P_VALIDATION, lf, "%s must be a string of 1..48 characters", lf);
    snprintf(out->label, sizeof out->label, "%s", json_string_value(l));
    int wav = json_object_get(m, "wav_base64") != NULL;
    if (api_number_v(m, "x_m", f, 1, 0, -1e6, 1e6, &out->pos[0], e) ||
        api_number_v(m, "y_m", f, 1, 0, -1e6, 1e6, &out->pos[1], e) ||
        api_number_v(m, "z_m", f, 0, 0, -1e4, 1e4, &out->pos[2], e) ||
        api_number_v(m, "sample_rate_hz", f, !wav, 0, 500, 1e6, &out->fs, e) ||
        api_number_v(m, "start_time_s", f, 0, 0, -1e6, 1e6, &out->t0, e))
        return e->status;
    long n = 0;
    if (wav) {
        /* a WAV file (base64): libsndfile's normalised samples times
         * wav_pa_per_unit (default 1: the file holds pascals, as a float WAV
         * of a calibrated recording does); its own sample rate */
        char wf[200], err[256];
        snprintf(wf, sizeof wf, "%s.wav_base64", f);
        const json_t *w = json_object_get(m, "wav_base64");
        if (json_object_get(m, "pressure_pa"))
            return api_invalid_set(e, API_P_VALIDATION, wf, "%s: give pressure_pa or wav_base64, not both", wf);
        if (!json_is_string(w) || json_string_length(w) < 8)
            return api_invalid_set(e, API_P_VALIDATION, wf, "%s must be the WAV file in base64", wf);
        double scale, fs_file;
        long ch;
        if (api_number_v(m, "wav_pa_per_unit", f, 0, 1.0, 1e-9, 1e9, &scale, e) ||
            api_integer_v(m, "wav_channel", f, 0, 0, 0, 255, &ch, e))
            return e->status;
        size_t cap = json_string_length(w) * 3 / 4 + 4;
        unsigned char *bytes = malloc(cap);
        if (!bytes) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
        char why[160];
        long nb = fmt_base64_decode_msg(json_string_value(w), json_string_length(w), bytes, cap, why, sizeof why);
        int channels = 0;
        int rc = nb <= 0 ? -1
                         : fmt_wav_read(bytes, (size_t)nb, (int)ch, scale, &out->p, &n, &fs_file, &channels, err,
                                        sizeof err);
        free(bytes);
        if (nb < 0) return api_invalid_set(e, API_P_VALIDATION, wf, "%s is not valid base64: %s", wf, why);
        if (nb == 0) return api_invalid_set(e, API_P_VALIDATION, wf, "%s is empty", wf);
        if (rc) return api_invalid_set(e, API_P_VALIDATION, wf, "%s: %s", wf, err);
        if (n > PROCESS_MAX_MIC_SAMPLES)
            return api_invalid_set(e, API_P_VALIDATION, wf, "%s holds %ld samples; at most %ld", wf, n,
                                   (long)PROCESS_MAX_MIC_SAMPLES);
        if (json_object_get(m, "sample_rate_hz") && fabs(out->fs - fs_file) > 1e-6 * fs_file) {
            char sf[200];
            snprintf(sf, sizeof sf, "%s.sample_rate_hz", f);
            return api_invalid_set(e, API_P_VALIDATION, sf, "%s = %g but the WAV file says %g Hz", sf, out->fs,
                                   fs_file);
        }
        out->fs = fs_file;
    } else if (num_array(m, "pressure_pa", f, -1, PROCESS_MAX_MIC_SAMPLES, &out->p, &n, e)) {
        return e->status;
    }
    out->n = (int)n;
    *total += n;
    if (*total > PROCESS_MAX_TOTAL_SAMPLES)
        return api_invalid_set(e, API_P_VALIDATION, "microphones", "more than %ld samples in all",
                               PROCESS_MAX_TOTAL_SAMPLES);
    return 0;
}

static int parse_mics(const json_t *a, preq *q, api_invalid *e)
{
    if (!json_is_array(a) || json_array_size(a) == 0 || json_array_size(a) > PROCESS_MAX_MICS)
        return api_invalid_set(e, API_P_VALIDATION, "microphones", "microphones must be an array of 1..%d",
                               PROCESS_MAX_MICS);
    q->nmics = (int)json_array_size(a);
    q->mics = calloc((size_t)q->nmics, sizeof *q->mics);
    if (!q->mics) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    long total = 0;
    for (int i = 0; i < q->nmics; i++) {
        char f[64];
        snprintf(f, sizeof f, "microphones[%d]", i);
        if (parse_mic(json_array_get(a, (size_t)i), f, &q->mics[i], &total, e)) return e->status;
        for (int k = 0; k < i; k++)
            if (!strcmp(q->mics[k].label, q->mics[i].label)) {
                snprintf(f, sizeof f, "microphones[%d].label", i);
                return api_invalid_set(e, API_P_VALIDATION, f, "%s repeats microphone %d's label", f, k);
            }
    }
    return 0;
}

static int parse_scalars(const json_t *b, preq *q, api_invalid *e)
{
    const json_t *amb = json_object_get(b, "ambient");
    static const char *const amb_known[] = {"sound_speed_m_s", "density_kg_m3", NULL};
    if (!json_is_object(amb))
        return api_invalid_set(e, API_P_VALIDATION, "ambient", "ambient is required: {sound_speed_m_s, density_kg_m3}");
    long blades = q->rotor.r.blades, samples;
    if (api_only_keys_v(amb, "ambient", amb_known, e) ||
        api_number_v(amb, "sound_speed_m_s", "ambient", 1, 0, 200, 500, &q->a0, e) ||
        api_number_v(amb, "density_kg_m3", "ambient", 0, 1.225, 0.1, 3, &q->rho, e) ||
        api_integer_v(b, "blades", "", 0, blades, 1, 12, &blades, e) ||
        api_number_v(b, "main_rotor_hz", "", 1, 0, 0.5, 200, &q->f_main, e) ||
        api_number_v(b, "tail_rotor_hz", "", 0, 0, 0, 2000, &q->f_tail, e) ||
        api_number_v(b, "hemisphere_radius_m", "", 0, 30, 0.5, 1e4, &q->radius, e) ||
        api_number_v(b, "bin_deg", "", 0, 5, 0.5, 45, &q->bin_deg, e) ||
        api_integer_v(b, "samples", "", 0, 1024, 64, 8192, &samples, e))
        return e->status;
    if (samples & (samples - 1))
        return api_invalid_set(e, API_P_VALIDATION, "samples", "samples must be a power of two (64..8192)");
    if (q->f_tail > 0 && q->f_tail < 1.5 * q->f_main)
        return api_invalid_set(e, API_P_VALIDATION, "tail_rotor_hz",
                               "tail_rotor_hz must be 0 (none) or well above main_rotor_hz");
    q->blades = (int)blades;
    q->samples = (int)samples;
    return 0;
}

static int parse_attitude_flight(const json_t *b, preq *q, api_invalid *e)
{
    const json_t *att = json_object_get(b, "attitude");
    static const char *const att_known[] = {"tpp_pitch_deg", "tpp_roll_deg", NULL};
    if (att) {
        if (!json_is_object(att) || api_only_keys_v(att, "attitude", att_known, e) ||
            api_number_v(att, "tpp_pitch_deg", "attitude", 1, 0, -45, 45, &q->pitch, e) ||
            api_number_v(att, "tpp_roll_deg", "attitude", 0, 0, -60, 60, &q->roll, e))
            return e->status ? e->status
                             : api_invalid_set(e, API_P_VALIDATION, "attitude", "attitude must be an object");
        q->has_attitude = 1;
    }
    const json_t *fl = json_object_get(b, "flight");
    if (fl) {
        if (!json_is_object(fl)) return api_invalid_set(e, API_P_VALIDATION, "flight", "flight must be an object");
        if (json_object_get(fl, "mass_kg")) {
            if (api_number_v(fl, "mass_kg", "flight", 1, 0, 1, 1e6, &q->mass, e)) return e->status;
            q->has_mass = 1;
        }
    }
    q->condition_j = json_object_get(b, "condition");
    if (q->condition_j) {
        engine_condition ec;
        if (api_condition_parse_v(q->condition_j, "condition", &ec, e)) return e->status;
    } else if (!q->has_mass) {
        return api_invalid_set(e, API_P_VALIDATION, "flight.mass_kg",
                               "give condition (the governing parameters) or flight.mass_kg to derive C_T");
    }
    return 0;
}

/* Repeated runs of the same condition (seed §4.5, Figs. 5.16-5.18): each
 * {tracking, microphones, attitude?} is processed like the main run; the
 * standard deviation between the runs' averaged waveforms per direction goes
 * into the dataset's noise_pa. The scalars and the rotor are the main run's
 * (the repeats hold no rotor of their own: api_rotor_free is not called on
 * them). */
#define PROCESS_MAX_REPEATS 16
static int parse_repeats(const json_t *a, preq *q, api_invalid *e)
{
    static const char *const known[] = {"tracking", "microphones", "attitude", NULL};
    if (!a) return 0;
    if (!json_is_array(a) || json_array_size(a) > PROCESS_MAX_REPEATS)
        return api_invalid_set(e, API_P_VALIDATION, "repeats", "repeats must be an array of at most %d runs",
                               PROCESS_MAX_REPEATS);
    q->nrepeats = (int)json_array_size(a);
    q->repeats = calloc((size_t)q->nrepeats + 1, sizeof *q->repeats);
    if (!q->repeats) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    for (int k = 0; k < q->nrepeats; k++) {
        const json_t *r = json_array_get(a, (size_t)k);
        char f[32];
        snprintf(f, sizeof f, "repeats[%d]", k);
        if (!json_is_object(r)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
        if (api_only_keys_v(r, f, known, e)) return e->status;
        preq *p = &q->repeats[k];
        *p = *q; /* the scalars */
        memset(&p->rotor, 0, sizeof p->rotor);
        p->repeats = NULL;
        p->nrepeats = 0;
        p->tt = p->th = p->tp = p->tr = NULL;
        p->mics = NULL;
        p->nmics = 0;
        json_t *att = json_object_get(r, "attitude");
        if (att) {
            double pitch, roll;
            if (api_number_v(att, "tpp_pitch_deg", f, 1, 0, -45, 45, &pitch, e) ||
                api_number_v(att, "tpp_roll_deg", f, 0, 0, -45, 45, &roll, e))
                return e->status;
            p->has_attitude = 1, p->pitch = pitch, p->roll = roll;
        }
        api_invalid sub = {0};
        if (parse_tracking(json_object_get(r, "tracking"), p, &sub) ||
            parse_mics(json_object_get(r, "microphones"), p, &sub)) {
            if (sub.kind != API_P_VALIDATION) { /* out of memory: as it is */
                *e = sub;
                return e->status;
            }
            char ff[256];
            api_path(ff, sizeof ff, "%s.%s", f, sub.field);
            return api_invalid_set(e, API_P_VALIDATION, ff, "%s: %s", f, sub.detail);
        }
    }
    return 0;
}

static int parse_request(const json_t *b, preq *q, api_invalid *e)
{
    static const char *const known[] = {
        "name",        "rotor",   "blades",   "ambient",  "main_rotor_hz", "tail_rotor_hz", "hemisphere_radius_m",
        "bin_deg",     "samples", "tracking", "attitude", "microphones",   "flight",        "condition",
        "description", "repeats", NULL};
    memset(q, 0, sizeof *q);
    if (!json_is_object(b)) return api_invalid_set(e, API_P_VALIDATION, "body", "a /process request is a JSON object");
    if (api_only_keys_v(b, "", known, e)) return e->status;
    const json_t *nm = json_object_get(b, "name");
    if (!json_is_string(nm) || json_string_length(nm) == 0 || json_string_length(nm) > 200)
        return api_invalid_set(e, API_P_VALIDATION, "name", "name must be a string of 1..200 characters");
    q->name = json_string_value(nm);
    q->rotor_j = json_object_get(b, "rotor");
    if (api_rotor_parse_v(q->rotor_j, "rotor", &q->rotor, e)) return e->status;
    if (parse_scalars(b, q, e) || parse_attitude_flight(b, q, e) ||
        parse_tracking(json_object_get(b, "tracking"), q, e) || parse_mics(json_object_get(b, "microphones"), q, e))
        return e->status;
    return parse_repeats(json_object_get(b, "repeats"), q, e);
}

int api_process_validate(const json_t *body, api_response *res)
{
    preq q;
    api_invalid e = {0};
    int rc = parse_request(body, &q, &e);
    preq_free(&q);
    return rc ? api_invalid_problem(res, &e) : 0;
}

/* ---- the runner ---------------------------------------------------------- */

typedef struct {
    db_conn *c;
    const db_job_row *job;
    api_job_env *env;
    int run, runs; /* the run being processed (0: the main one, then the repeats) of runs */
    int last_pct;  /* the last per cent written */
} run_state;

/* The engine's progress callback: the fraction of all runs into the job's
 * row (iteration: per cent of the runs, no error figure: a processing job
 * minimises nothing); nonzero (stop) when api_job_should_stop says so
 * (shutdown, cancel, lost lease). Written when the per cent changes. */
static int on_progress(void *ud, double frac)
{
    run_state *s = ud;
    double all = ((double)s->run + (frac < 0 ? 0 : frac > 1 ? 1 : frac)) / (s->runs > 0 ? s->runs : 1);
    int pct = (int)(100 * all);
    if (pct != s->last_pct) {
        char pj[128];
        snprintf(pj, sizeof pj, "{\"phase\":\"%s\",\"run\":%d,\"runs\":%d}", s->run ? "repeats" : "processing",
                 s->run + 1, s->runs);
        api_job_progress(s->c, s->job, s->env, 0.95 * all, pct, 0, 0, pj, NULL, 0);
        s->last_pct = pct;
    }
    return api_job_should_stop(s->env);
}

/* Mean track speed and flight-path angle over the run. */
static void track_speed(const preq *q, double *v, double *gamma)
{
    int n = q->ntrack;
    double dt = q->tt[n - 1] - q->tt[0];
    double dx = q->tx[n - 1] - q->tx[0], dy = q->ty[n - 1] - q->ty[0], dz = q->tz[n - 1] - q->tz[0];
    double h = hypot(dx, dy);
    *v = sqrt(h * h + dz * dz) / dt;
    *gamma = atan2(dz, h);
}

/* The governing condition of the run (see the top of the file). */
static json_t *make_condition(const preq *q, double period_s, char *err, size_t errn)
{
    if (q->condition_j) return json_deep_copy(q->condition_j);
    double R = q->rotor.r.radius_m, omega = 2 * M_PI / period_s, vt = omega * R;
    double v, gamma;
    track_speed(q, &v, &gamma);
    double ct = q->mass * TRIM_G0 / (q->rho * M_PI * R * R * vt * vt);
    double pitch = q->has_attitude ? q->pitch : q->tp ? q->tp[q->ntrack / 2] : 0.0;
    double alpha = pitch * M_PI / 180 - gamma;
    double mu = v / vt * cos(alpha), lambda;
    if (trim_inflow_ratio(mu, ct, alpha, NAN, &lambda, err, errn)) return NULL;
    return json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "mu", mu, "mach_hover", vt / q->a0, "ct", ct, "lambda", lambda,
                     "density_kg_m3", q->rho, "sound_speed_m_s", q->a0, "alpha_tpp_deg", alpha * 180 / M_PI);
}

/* Tip-path-plane pitch when neither attitude nor tracked pitch is given:
 * from the condition's alpha_tpp_deg, or trim (eq. 2.16) at the nominal
 * rotor speed; pitch = alpha_TPP + gamma (both nose up > 0). 0 if neither. */
static int derive_pitch(const preq *q, double *pitch_deg)
{
    double v, gamma;
    track_speed(q, &v, &gamma);
    const json_t *a = q->condition_j ? json_object_get(q->condition_j, "alpha_tpp_deg") : NULL;
    if (a && json_is_number(a)) {
        *pitch_deg = json_number_value(a) + gamma * 180 / M_PI;
        return 1;
    }
    if (!q->has_mass) return 0;
    double R = q->rotor.r.radius_m, vt = 2 * M_PI * q->f_main * R;
    double ct = q->mass * TRIM_G0 / (q->rho * M_PI * R * R * vt * vt);
    double sol = q->rotor.r.blades * q->rotor.r.chord_m / (M_PI * R);
    double alpha =
        trim_alpha_tpp(v / vt, ct, q->rotor.r.flat_plate_area_m2 / (M_PI * R * R), sol, q->rotor.r.cd0, gamma, 0, 1);
    if (!isfinite(alpha)) return 0;
    *pitch_deg = (alpha + gamma) * 180 / M_PI;
    return 1;
}

static double mean_period(const process_result *r, double nominal)
{
    double s = 0;
    int n = 0;
    for (int m = 0; m < r->nmics; m++)
        if (r->mics[m].nstarts > 1) {
            s += r->mics[m].mean_period_s * (r->mics[m].nstarts - 1);
            n += r->mics[m].nstarts - 1;
        }
    return n ? s / n : nominal;
}

static json_t *double_array(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n && a; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

static double rms_db(const double *x, int n)
{
    double m = 0, s = 0;
    for (int i = 0; i < n; i++) m += x[i] / n;
    for (int i = 0; i < n; i++) s += (x[i] - m) * (x[i] - m) / n;
    return 10 * log10(fmax(s, 1e-30) / (UNITS_PREF_PA * UNITS_PREF_PA));
}

/* observers of the dataset and their quality for the result */
static void make_observers(const preq *q, const process_result *r, double period, json_t *obs, json_t *qual)
{
    for (int i = 0; i < r->nobs; i++) {
        const average_bin *b = &r->obs[i].bin;
        const preq_mic *m = &q->mics[r->obs[i].mic];
        char label[80];
        snprintf(label, sizeof label, "%s_b%02d", m->label, i - r->mics[r->obs[i].mic].first_bin);
        json_t *ob =
            json_pack("{s:s,s:f,s:f,s:f,s:f,s:o,s:f}", "label", label, "azimuth_deg", b->azimuth_deg, "elevation_deg",
                      b->elevation_deg, "radius_m", q->radius, "sample_rate_hz", b->samples / period, "pressure_pa",
                      double_array(b->main_pa, b->samples), "noise_pa", b->noise_pa);
        /* the tail rotor's revolution: its energy for a levels dataset (api/dataset_derive.c, issue 17) */
        if (ob && b->tail_pa && b->tail_period_s > 0)
            json_object_set_new(ob, "tail_rotor",
                                json_pack("{s:o,s:f}", "pressure_pa", double_array(b->tail_pa, b->tail_samples),
                                          "sample_rate_hz", b->tail_samples / b->tail_period_s));
        json_array_append_new(obs, ob);
        json_t *qo =
            json_pack("{s:s,s:s,s:i,s:f,s:f,s:f,s:f,s:f,s:f}", "label", label, "microphone", m->label, "revolutions",
                      b->nrevs, "period_s", b->period_s, "noise_pa", b->noise_pa, "spread_pa", b->spread_pa,
                      "moving_std_db", b->moving_std_db, "level_db", b->level_db, "path_deg", b->path_deg);
        if (b->tail_pa) json_object_set_new(qo, "tail_rotor_level_db", json_real(rms_db(b->tail_pa, b->tail_samples)));
        if (b->residual_psd)
            json_object_set_new(
                qo, "residual",
                json_pack("{s:f,s:o}", "df_hz", b->df_hz, "psd_pa2_hz", double_array(b->residual_psd, b->nfreq)));
        json_array_append_new(qual, qo);
    }
}

/* Between repeated runs: for each direction of the main run, the nearest
 * observer of every repeat within half a bin, re-phased to the main run's
 * waveform by cross-correlation, and the standard deviation across the runs
 * sample by sample, as an RMS over the revolution (Pa) — and of the BVI
 * level (dB, Fig. 5.17). noise_pa becomes the larger of the within-run and
 * the between-run values. */
static void between_runs(const preq *q, const process_result *r, const process_result *rep, int nrep, json_t *obs,
                         json_t *qual)
{
    int N = q->samples;
    double *stack = malloc(sizeof(double) * (size_t)N * (size_t)(nrep + 1)),
           *work = malloc(sizeof(double) * 4 * (size_t)N);
    double *sd = malloc(sizeof(double) * (size_t)N), *lv = malloc(sizeof(double) * (size_t)(nrep + 1));
    for (int i = 0; stack && work && sd && lv && i < r->nobs; i++) {
        const average_bin *b = &r->obs[i].bin;
        int runs = 1;
        memcpy(stack, b->main_pa, sizeof(double) * (size_t)N);
        for (int k = 0; k < nrep; k++) {
            int best = -1;
            double bd = 1e300;
            for (int j = 0; j < rep[k].nobs; j++) {
                const average_bin *c = &rep[k].obs[j].bin;
                double daz = fabs(fmod(c->azimuth_deg - b->azimuth_deg + 540, 360) - 180),
                       del = fabs(c->elevation_deg - b->elevation_deg);
                if (daz <= 0.5 * q->bin_deg && del <= 0.5 * q->bin_deg && daz + del < bd) bd = daz + del, best = j;
            }
            if (best < 0 || rep[k].obs[best].bin.samples != N) continue;
            double *y = stack + (size_t)runs * N;
            memcpy(y, rep[k].obs[best].bin.main_pa, sizeof(double) * (size_t)N);
            double lag = average_xcorr_lag(stack, y, N, N / 8, work);
            average_circular_shift(y, N, lag, work);
            runs++;
        }
        json_t *qo = json_array_get(qual, (size_t)i), *o = json_array_get(obs, (size_t)i);
        json_object_set_new(qo, "runs", json_integer(runs));
        if (runs < 2) continue;
        double ms = 0;
        for (int t = 0; t < N; t++) {
            for (int k = 0; k < runs; k++) lv[k] = stack[(size_t)k * N + t];
            average_between_runs(lv, runs, 1, &sd[t]);
            ms += sd[t] * sd[t] / N;
        }
        double between = sqrt(ms), bv[PROCESS_MAX_REPEATS + 1], bstd;
        for (int k = 0; k < runs; k++) {
            engine_metrics m;
            engine_metrics_compute_blades(stack + (size_t)k * N, N, b->period_s, q->blades, &m);
            bv[k] = m.bvispl_db;
        }
        average_between_runs(bv, runs, 1, &bstd);
        json_object_set_new(qo, "between_runs_pa", json_real(between));
        json_object_set_new(qo, "bvispl_between_runs_db", json_real(bstd));
        if (between > b->noise_pa) {
            json_object_set_new(o, "noise_pa", json_real(between));
            json_object_set_new(qo, "noise_pa", json_real(between));
        }
    }
    free(stack);
    free(work);
    free(sd);
    free(lv);
}

static json_t *mic_report(const preq *q, const process_result *r)
{
    json_t *a = json_array();
    for (int m = 0; m < r->nmics; m++) {
        const process_mic_result *mr = &r->mics[m];
        json_array_append_new(a,
                              json_pack("{s:s,s:i,s:f,s:f,s:i,s:f,s:f}", "label", q->mics[m].label, "revolutions",
                                        mr->nstarts > 0 ? mr->nstarts - 1 : 0, "mean_period_s", mr->mean_period_s,
                                        "period_std_s", mr->period_std_s, "observers", mr->nbins, "elevation_min_deg",
                                        mr->elevation_min_deg, "elevation_max_deg", mr->elevation_max_deg));
    }
    return a;
}

/* Builds, validates and stores the dataset; returns its id or -1 with err. */
static int64_t store_dataset(db_conn *c, const preq *q, json_t *cond, json_t *obs, char *err, size_t errn)
{
    json_t *doc =
        json_pack("{s:s,s:s,s:O,s:[{s:s,s:O,s:s,s:O}]}", "name", q->name, "source", "flight_test", "rotor", q->rotor_j,
                  "conditions", "label", q->name, "condition", cond, "phase_reference", "unknown", "observers", obs);
    if (!doc) {
        snprintf(err, errn, "out of memory");
        return -1;
    }
    api_invalid vr = {0};
    api_rotor rot;
    dataset_summary sum;
    int64_t id = -1;
    if (api_dataset_validate_v(doc, &rot, &sum, &vr)) {
        snprintf(err, errn, "the processed dataset is not valid: %.240s", vr.detail);
    } else {
        char *rs = json_dumps(q->rotor_j, JSON_COMPACT | JSON_REAL_PRECISION(17));
        char *ds = json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(17));
        int64_t rid = rs ? db_rotor_put(c, q->rotor.name[0] ? q->rotor.name : q->name, rs, err, errn) : -1;
        id = rid > 0 && ds
                 ? db_dataset_put(c, q->name, "flight_test", rid, ds, sum.conditions, sum.observers, err, errn)
                 : -1;
        free(rs);
        free(ds);
    }
    api_rotor_free(&rot);
    json_decref(doc);
    return id;
}

static int run_chain(const preq *q, track *tr, run_state *st, process_result *r, char *err, size_t errn)
{
    dedoppler_mic *mics = calloc((size_t)q->nmics, sizeof *mics);
    if (!mics) {
        snprintf(err, errn, "out of memory");
        return -1;
    }
    for (int i = 0; i < q->nmics; i++)
        mics[i] = (dedoppler_mic){{q->mics[i].pos[0], q->mics[i].pos[1], q->mics[i].pos[2]},
                                  q->mics[i].fs,
                                  q->mics[i].t0,
                                  q->mics[i].n,
                                  q->mics[i].p};
    process_options o = {.blades = q->blades,
                         .main_rotor_hz = q->f_main,
                         .tail_rotor_hz = q->f_tail,
                         .sound_speed_m_s = q->a0,
                         .radius_m = q->radius,
                         .bin_deg = q->bin_deg,
                         .samples = q->samples,
                         .has_attitude = q->has_attitude,
                         .tpp_pitch_deg = q->pitch,
                         .tpp_roll_deg = q->roll,
                         .min_revs = 2};
    int rc = process_run(tr, mics, q->nmics, &o, r, on_progress, st, err, errn);
    free(mics);
    return rc;
}

api_job_outcome api_process_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env)
{
    (void)ctx;
    api_invalid vr = {0};
    json_error_t je;
    json_t *body = job->request_json ? json_loads(job->request_json, 0, &je) : NULL;
    preq q;
    char err[300] = "";
    if (!body || parse_request(body, &q, &vr)) {
        api_job_fail(env, "invalid request: %s", body ? vr.detail : "not JSON");
        if (body) preq_free(&q);
        json_decref(body);
        return API_JOB_FAILED;
    }
    const char *att = q.has_attitude ? "given" : q.tp ? "tracked" : "level (assumed)";
    if (!q.has_attitude && !q.tp && derive_pitch(&q, &q.pitch)) {
        q.has_attitude = 1;
        q.roll = 0;
        att = q.condition_j ? "condition alpha_tpp_deg" : "trim";
    }
    track *tr = track_alloc(q.ntrack, q.tt, q.tx, q.ty, q.tz, q.th, q.tp, q.tr, q.clock_offset, err, sizeof err);
    run_state st = {c, job, env, 0, 1 + q.nrepeats, -1};
    process_result r = {0};
    int rc = tr ? run_chain(&q, tr, &st, &r, err, sizeof err) : -1;
    track_free(tr);
    api_job_outcome out = API_JOB_DONE;
    if (rc == 1) { /* the progress callback said stop */
        out = api_job_stop_outcome(env);
    } else if (rc != 0 || r.nobs == 0) {
        out = api_job_fail(env, "%s", rc ? err : "no virtual observer had enough rotor revolutions (min 2 per bin)");
    } else {
        double period = mean_period(&r, 1.0 / q.f_main), pitch = q.has_attitude ? q.pitch : 0.0;
        json_t *cond = make_condition(&q, period, err, sizeof err);
        json_t *obs = json_array(), *qual = json_array();
        make_observers(&q, &r, period, obs, qual);
        /* repeated runs of the condition: processed alike, compared per direction */
        process_result *rep = q.nrepeats ? calloc((size_t)q.nrepeats, sizeof *rep) : NULL;
        int nrep = 0, cut = 0;
        for (int k = 0; rep && k < q.nrepeats && !cut; k++) {
            preq *p = &q.repeats[k];
            st.run = k + 1;
            if (!p->has_attitude && q.has_attitude) p->has_attitude = 1, p->pitch = q.pitch, p->roll = q.roll;
            track *rt = track_alloc(p->ntrack, p->tt, p->tx, p->ty, p->tz, p->th, p->tp, p->tr, p->clock_offset, err,
                                    sizeof err);
            int rrc = rt ? run_chain(p, rt, &st, &rep[nrep], err, sizeof err) : -1;
            if (rrc == 0)
                nrep++;
            else
                process_result_free(&rep[nrep]);
            cut = rrc == 1;
            track_free(rt);
        }
        if (nrep) between_runs(&q, &r, rep, nrep, obs, qual);
        for (int k = 0; k < nrep; k++) process_result_free(&rep[k]);
        free(rep);
        err[0] = 0;
        /* a repeat cut short by a stop would change the result: store nothing then */
        int64_t id = cut ? 0 : cond ? store_dataset(c, &q, cond, obs, err, sizeof err) : -1;
        if (id == 0) {
            json_decref(qual);
            out = api_job_stop_outcome(env);
        } else if (id > 0) {
            json_t *res = json_pack("{s:I,s:i,s:O,s:s,s:f,s:f,s:o,s:o}", "dataset_id", (json_int_t)id, "observers",
                                    r.nobs, "condition", cond, "attitude", att, "tpp_pitch_deg", pitch, "mean_period_s",
                                    period, "microphones", mic_report(&q, &r), "quality", qual);
            char *rs = json_dumps(res, JSON_COMPACT | JSON_REAL_PRECISION(10));
            char pj[64];
            snprintf(pj, sizeof pj, "{\"phase\":\"done\",\"run\":%d,\"runs\":%d}", st.runs, st.runs);
            api_job_progress(c, job, env, 0.999, 100, 0, 0, pj, NULL, 0);
            int frc = rs ? db_job_finish_ids(c, job->id, env->owner, "succeeded", rs, NULL, 0, id) : DB_EINVAL;
            env->dataset_id = id;
            if (frc == DB_ECONFLICT)
                out = API_JOB_LOST;
            else if (frc != DB_OK)
                out = api_job_fail(env, "cannot mark the job succeeded: %s", rs ? db_strerror(frc) : "out of memory");
            free(rs);
            json_decref(res);
        } else {
            json_decref(qual);
            out = api_job_fail(env, "%s", err[0] ? err : "cannot store the dataset");
        }
        json_decref(cond);
        json_decref(obs);
    }
    process_result_free(&r);
    preq_free(&q);
    json_decref(body);
    return out;
}
