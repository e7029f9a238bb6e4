/* track.c — tracking spline (see track.h). */
#include "engine/flight/track.h"
#include "engine/engine.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_spline.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

enum { TR_X, TR_Y, TR_Z, TR_HEADING, TR_PITCH, TR_ROLL, TR_NCHAN };

struct track {
    int n;
    double t0, t1;
    gsl_spline *ch[TR_NCHAN]; /* NULL when the channel was not tracked */
};

static gsl_spline *spline_make(int n, const double *t, const double *y)
{
    const gsl_interp_type *type = n >= 3 ? gsl_interp_cspline : gsl_interp_linear;
    gsl_spline *s = gsl_spline_alloc(type, (size_t)n);
    if (!s) return NULL;
    if (gsl_spline_init(s, t, y, (size_t)n) != GSL_SUCCESS) {
        gsl_spline_free(s);
        return NULL;
    }
    return s;
}

static int check_inputs(int n, const double *t, const double *x, const double *y, const double *z, char *err,
                        size_t errn)
{
    if (n < 2 || n > TRACK_MAX_POINTS) {
        return engine_error(err, errn, ENGINE_EINVAL, "tracking: need 2 to %d points, got %d", TRACK_MAX_POINTS, n);
    }
    if (!t || !x || !y || !z) {
        return engine_error(err, errn, ENGINE_EINVAL, "tracking: time_s, x_m, y_m and z_m are required");
    }
    for (int i = 0; i < n; i++) {
        if (!isfinite(t[i]) || !isfinite(x[i]) || !isfinite(y[i]) || !isfinite(z[i])) {
            return engine_error(err, errn, ENGINE_EINVAL, "tracking: point %d is not finite", i);
        }
        if (i > 0 && !(t[i] > t[i - 1])) {
            return engine_error(err, errn, ENGINE_EINVAL, "tracking.time_s[%d]: times must increase strictly", i);
        }
    }
    return 0;
}

/* Heading unwrapped to a continuous angle, so 359 -> 1 is +2, not -358. */
static void unwrap_deg(int n, const double *in, double *out)
{
    out[0] = in[0];
    for (int i = 1; i < n; i++) {
        double d = fmod(in[i] - in[i - 1], 360.0);
        if (d > 180.0) d -= 360.0;
        if (d < -180.0) d += 360.0;
        out[i] = out[i - 1] + d;
    }
}

track *track_alloc(int n, const double *t_s, const double *x_m, const double *y_m, const double *z_m,
                   const double *heading_deg, const double *pitch_deg, const double *roll_deg, double clock_offset_s,
                   char *err, size_t errn)
{
    if (check_inputs(n, t_s, x_m, y_m, z_m, err, errn)) return NULL;
    if ((pitch_deg == NULL) != (roll_deg == NULL)) {
        engine_error(err, errn, ENGINE_EINVAL, "tracking: pitch_deg and roll_deg go together");
        return NULL;
    }
    track *tr = calloc(1, sizeof *tr);
    double *tt = malloc(sizeof(double) * (size_t)n * 2);
    if (!tr || !tt) {
        free(tr);
        free(tt);
        engine_error(err, errn, ENGINE_ENOMEM, "out of memory (tracking)");
        return NULL;
    }
    double *tmp = tt + n;
    for (int i = 0; i < n; i++) tt[i] = t_s[i] + clock_offset_s;
    tr->n = n;
    tr->t0 = tt[0];
    tr->t1 = tt[n - 1];
    const double *chan[TR_NCHAN] = {x_m, y_m, z_m, heading_deg, pitch_deg, roll_deg};
    int ok = 1;
    for (int c = 0; c < TR_NCHAN && ok; c++) {
        if (!chan[c]) continue;
        const double *src = chan[c];
        if (c == TR_HEADING) {
            unwrap_deg(n, chan[c], tmp);
            src = tmp;
        }
        for (int i = 0; i < n && c >= TR_HEADING; i++)
            if (!isfinite(chan[c][i])) ok = 0;
        if (ok && !(tr->ch[c] = spline_make(n, tt, src))) ok = -1; /* GSL's spline or accelerator allocation */
    }
    free(tt);
    if (ok <= 0) {
        if (ok < 0)
            engine_error(err, errn, ENGINE_ENOMEM, "out of memory (tracking spline)");
        else
            engine_error(err, errn, ENGINE_EINVAL, "tracking: heading/attitude not finite or spline failed");
        track_free(tr);
        return NULL;
    }
    return tr;
}

void track_free(track *tr)
{
    if (!tr) return;
    for (int c = 0; c < TR_NCHAN; c++)
        if (tr->ch[c]) gsl_spline_free(tr->ch[c]);
    free(tr);
}

double track_t_first(const track *tr) { return tr->t0; }
double track_t_last(const track *tr) { return tr->t1; }

int track_position(const track *tr, double t_s, double pos_m[3], double vel_m_s[3])
{
    if (!(t_s >= tr->t0 && t_s <= tr->t1)) return -1;
    for (int c = TR_X; c <= TR_Z; c++) {
        if (gsl_spline_eval_e(tr->ch[c], t_s, NULL, &pos_m[c]) != GSL_SUCCESS) return -1;
        if (vel_m_s && gsl_spline_eval_deriv_e(tr->ch[c], t_s, NULL, &vel_m_s[c]) != GSL_SUCCESS) return -1;
    }
    return 0;
}

static int eval_opt(const gsl_spline *s, double t, double *v)
{
    return gsl_spline_eval_e(s, t, NULL, v) == GSL_SUCCESS ? 0 : -1;
}

int track_state(const track *tr, double t_s, track_point *out)
{
    if (track_position(tr, t_s, out->pos_m, out->vel_m_s)) return -1;
    out->has_heading = tr->ch[TR_HEADING] != NULL;
    out->has_attitude = tr->ch[TR_PITCH] != NULL;
    out->heading_deg = out->pitch_deg = out->roll_deg = 0.0;
    if (out->has_heading) {
        if (eval_opt(tr->ch[TR_HEADING], t_s, &out->heading_deg)) return -1;
        out->heading_deg = fmod(out->heading_deg, 360.0);
        if (out->heading_deg < 0) out->heading_deg += 360.0;
    }
    if (out->has_attitude &&
        (eval_opt(tr->ch[TR_PITCH], t_s, &out->pitch_deg) || eval_opt(tr->ch[TR_ROLL], t_s, &out->roll_deg)))
        return -1;
    return 0;
}
