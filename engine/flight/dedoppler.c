/* dedoppler.c — time-domain de-Dopplerization (see dedoppler.h). */
#include "engine/flight/dedoppler.h"
#include "engine/engine.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_spline.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define DEG          (M_PI / 180.0)
#define NEWTON_MAX   30
#define NEWTON_TOL_S 1e-12

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

int dedoppler_straight_line(const double x0[3], const double v[3], double t0_s, const double mic_pos[3], double t_s,
                            double a0, double *tau_s)
{
    /* |d - v s|^2 = a0^2 (T - s)^2, s = tau - t0, T = t - t0, d = mic - x0:
     * (v^2 - a0^2) s^2 + 2 (a0^2 T - d.v) s + d^2 - a0^2 T^2 = 0; the root
     * with s <= T (eq. A.10 for v along x1). */
    double d[3] = {mic_pos[0] - x0[0], mic_pos[1] - x0[1], mic_pos[2] - x0[2]};
    double T = t_s - t0_s, v2 = dot3(v, v), a2 = a0 * a0;
    double A = a2 - v2; /* > 0 subsonic */
    if (!(A > 0)) return -1;
    double B = a2 * T - dot3(d, v);
    double C = dot3(d, d) - a2 * T * T;
    double disc = B * B + A * C;
    if (disc < 0) disc = 0;
    *tau_s = t0_s + (B - sqrt(disc)) / A;
    return 0;
}

/* g(tau) = t - tau - r/a0 and g' = -(1 - M_r) at tau (eq. 4.1, A.8). */
static int retarded(const track *tr, const double *mic, double t, double a0, double tau, double *g, double *dg,
                    double *r, double *mr)
{
    double x[3], v[3];
    if (track_position(tr, tau, x, v)) return -1;
    double d[3] = {mic[0] - x[0], mic[1] - x[1], mic[2] - x[2]};
    *r = sqrt(dot3(d, d));
    *mr = *r > 0 ? dot3(d, v) / (a0 * *r) : 0.0;
    *g = t - tau - *r / a0;
    *dg = -(1.0 - *mr);
    return 0;
}

static double clampd(double x, double lo, double hi) { return x < lo ? lo : x > hi ? hi : x; }

int dedoppler_emission_time(const track *tr, const double mic_pos[3], double t_s, double a0, double guess,
                            double *tau_s, double *dist_m, double *mach_r)
{
    double t0 = track_t_first(tr), t1 = track_t_last(tr);
    double tau = guess;
    if (!isfinite(tau)) {
        double ts = clampd(t_s, t0, t1), x[3], v[3];
        if (track_position(tr, ts, x, v) || dedoppler_straight_line(x, v, ts, mic_pos, t_s, a0, &tau)) return -1;
    }
    double g = 0, dg = -1, r = 0, mr = 0;
    for (int it = 0; it < NEWTON_MAX; it++) {
        tau = clampd(tau, t0, t1);
        if (retarded(tr, mic_pos, t_s, a0, tau, &g, &dg, &r, &mr) || !(dg < 0)) return -1;
        double step = -g / dg;
        if ((tau <= t0 && step < 0) || (tau >= t1 && step > 0)) return -1; /* the root lies outside the track */
        tau += step;
        if (fabs(step) < NEWTON_TOL_S) {
            if (tau < t0 || tau > t1) return -1;
            *tau_s = tau;
            if (dist_m) *dist_m = r;
            if (mach_r) *mach_r = mr;
            return 0;
        }
    }
    return -1;
}

void dedoppler_direction(const double d[3], double heading_deg, double pitch_deg, double roll_deg, double *azimuth_deg,
                         double *elevation_deg)
{
    double h = heading_deg * DEG, th = pitch_deg * DEG, ph = roll_deg * DEG;
    /* body axes in the ground frame (x east, y north, z up) */
    double F[3] = {sin(h), cos(h), 0}, Rt[3] = {cos(h), -sin(h), 0}, U[3] = {0, 0, 1};
    double F1[3], U1[3], R2[3], U2[3];
    for (int i = 0; i < 3; i++) { /* pitch about the lateral axis: nose down < 0 */
        F1[i] = cos(th) * F[i] + sin(th) * U[i];
        U1[i] = -sin(th) * F[i] + cos(th) * U[i];
    }
    for (int i = 0; i < 3; i++) { /* roll about F1: right side down > 0 */
        R2[i] = cos(ph) * Rt[i] - sin(ph) * U1[i];
        U2[i] = sin(ph) * Rt[i] + cos(ph) * U1[i];
    }
    double hx = -dot3(d, F1), hy = dot3(d, R2), hz = dot3(d, U2);
    double r = sqrt(hx * hx + hy * hy + hz * hz);
    double az = atan2(hy, hx) / DEG;
    if (az < 0) az += 360.0;
    if (az >= 360.0) az -= 360.0;
    *azimuth_deg = az;
    *elevation_deg = r > 0 ? asin(clampd(-hz / r, -1, 1)) / DEG : 0.0;
}

static int check_args(const track *tr, const dedoppler_mic *mic, const dedoppler_options *opt, char *err, size_t errn)
{
    if (!tr || !mic || !opt) { return engine_error(err, errn, ENGINE_EINVAL, "dedoppler: missing argument"); }
    if (!(mic->sample_rate_hz > 0) || !isfinite(mic->sample_rate_hz) || !isfinite(mic->start_time_s)) {
        return engine_error(err, errn, ENGINE_EINVAL, "sample_rate_hz: must be positive and finite");
    }
    if (mic->n < 4 || mic->n > DEDOPPLER_MAX_SAMPLES || !mic->pressure_pa) {
        return engine_error(err, errn, ENGINE_EINVAL, "pressure_pa: need 4 to %d samples", DEDOPPLER_MAX_SAMPLES);
    }
    if (!(opt->sound_speed_m_s > 0) || !(opt->radius_m > 0) || !(opt->out_rate_hz >= 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "dedoppler: sound speed and radius must be positive");
    }
    return 0;
}

/* Largest Mach number over the track, sampled at 1000 points. */
static double track_mach_max(const track *tr, double a0)
{
    double t0 = track_t_first(tr), t1 = track_t_last(tr), m = 0;
    for (int i = 0; i <= 1000; i++) {
        double x[3], v[3];
        if (track_position(tr, t0 + (t1 - t0) * i / 1000.0, x, v) == 0) m = fmax(m, sqrt(dot3(v, v)) / a0);
    }
    return m;
}

/* Step 1-2: emission times and spread-corrected pressures of every sample
 * whose emission lies inside the track. Returns the count. */
static int emission_samples(const track *tr, const dedoppler_mic *mic, const dedoppler_options *opt, double *tau,
                            double *pv)
{
    int m = 0;
    double guess = NAN, a0 = opt->sound_speed_m_s;
    for (int i = 0; i < mic->n; i++) {
        double t = mic->start_time_s + i / mic->sample_rate_hz, ti, r, mr;
        if (isfinite(guess)) { /* eq. A.10 on the tangent line at the last emission */
            double x[3], v[3];
            if (track_position(tr, guess, x, v) || dedoppler_straight_line(x, v, guess, mic->pos_m, t, a0, &ti))
                ti = guess;
            guess = ti;
        }
        if (dedoppler_emission_time(tr, mic->pos_m, t, a0, guess, &ti, &r, &mr)) {
            guess = NAN;
            continue;
        }
        if (m > 0 && !(ti > tau[m - 1])) continue; /* not strictly increasing: cannot happen subsonically */
        guess = ti;
        tau[m] = ti;
        pv[m] = mic->pressure_pa[i] * r / opt->radius_m;
        m++;
    }
    return m;
}

static void attitude_at(const track_point *s, const dedoppler_options *opt, double *h, double *p, double *r)
{
    if (opt->has_heading)
        *h = opt->heading_deg;
    else if (s->has_heading)
        *h = s->heading_deg;
    else
        *h = atan2(s->vel_m_s[0], s->vel_m_s[1]) / DEG;
    if (opt->has_attitude) {
        *p = opt->tpp_pitch_deg;
        *r = opt->tpp_roll_deg;
    } else if (s->has_attitude) {
        *p = s->pitch_deg;
        *r = s->roll_deg;
    } else {
        *p = *r = 0.0;
    }
}

static int alloc_signal(dedoppler_signal *out, int n)
{
    out->n = n;
    out->pressure_pa = malloc(sizeof(double) * (size_t)n);
    out->azimuth_deg = malloc(sizeof(double) * (size_t)n);
    out->elevation_deg = malloc(sizeof(double) * (size_t)n);
    out->distance_m = malloc(sizeof(double) * (size_t)n);
    out->mach_r = malloc(sizeof(double) * (size_t)n);
    if (out->pressure_pa && out->azimuth_deg && out->elevation_deg && out->distance_m && out->mach_r) return 0;
    dedoppler_signal_free(out);
    return -1;
}

/* Step 3 and the directions: the uniform grid. */
static int resample(const track *tr, const dedoppler_mic *mic, const dedoppler_options *opt, const double *tau,
                    const double *pv, int m, dedoppler_signal *out)
{
    double fo = opt->out_rate_hz > 0 ? opt->out_rate_hz
                                     : mic->sample_rate_hz * (1.0 + track_mach_max(tr, opt->sound_speed_m_s));
    int n = (int)floor((tau[m - 1] - tau[0]) * fo) + 1;
    if (n < 4 || alloc_signal(out, n)) return -1;
    out->t0_s = tau[0];
    out->fs_hz = fo;
    gsl_spline *sp = gsl_spline_alloc(gsl_interp_cspline, (size_t)m);
    gsl_interp_accel *acc = gsl_interp_accel_alloc();
    int rc = (sp && acc && gsl_spline_init(sp, tau, pv, (size_t)m) == GSL_SUCCESS) ? 0 : -1;
    for (int k = 0; k < n && rc == 0; k++) {
        double tk = fmin(tau[0] + k / fo, tau[m - 1]);
        track_point s;
        if (gsl_spline_eval_e(sp, tk, acc, &out->pressure_pa[k]) != GSL_SUCCESS || track_state(tr, tk, &s)) {
            rc = -1;
            break;
        }
        double d[3] = {mic->pos_m[0] - s.pos_m[0], mic->pos_m[1] - s.pos_m[1], mic->pos_m[2] - s.pos_m[2]};
        double h, p, r;
        attitude_at(&s, opt, &h, &p, &r);
        dedoppler_direction(d, h, p, r, &out->azimuth_deg[k], &out->elevation_deg[k]);
        out->distance_m[k] = sqrt(dot3(d, d));
        out->mach_r[k] =
            out->distance_m[k] > 0 ? dot3(d, s.vel_m_s) / (opt->sound_speed_m_s * out->distance_m[k]) : 0.0;
    }
    if (sp) gsl_spline_free(sp);
    if (acc) gsl_interp_accel_free(acc);
    if (rc) dedoppler_signal_free(out);
    return rc;
}

int dedoppler_run(const track *tr, const dedoppler_mic *mic, const dedoppler_options *opt, dedoppler_signal *out,
                  char *err, size_t errn)
{
    *out = (dedoppler_signal){0};
    if (check_args(tr, mic, opt, err, errn)) return ENGINE_EINVAL;
    double *tau = malloc(sizeof(double) * (size_t)mic->n * 2);
    if (!tau) { return engine_error(err, errn, ENGINE_ENOMEM, "dedoppler: out of memory"); }
    double *pv = tau + mic->n;
    int m = emission_samples(tr, mic, opt, tau, pv);
    int rc = ENGINE_EINVAL;
    if (m < 4)
        engine_error(err, errn, rc, "dedoppler: the recording does not overlap the track (%d samples)", m);
    else if ((rc = resample(tr, mic, opt, tau, pv, m, out)) != 0)
        rc = engine_error(err, errn, ENGINE_ENOMEM, "dedoppler: resampling failed (GSL or memory)");
    free(tau);
    return rc;
}

void dedoppler_signal_free(dedoppler_signal *s)
{
    if (!s) return;
    free(s->pressure_pa);
    free(s->azimuth_deg);
    free(s->elevation_deg);
    free(s->distance_m);
    free(s->mach_r);
    *s = (dedoppler_signal){0};
}
