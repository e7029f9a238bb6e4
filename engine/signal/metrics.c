/*
 * metrics.c — OASPL, BVISPL, LFSPL, peak-to-peak and dBA of one revolution.
 */
#include "engine/signal/metrics.h"
#include "engine/signal/fftw_lock.h"
#include "engine/signal/units.h"

#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* FFTW's planner is not re-entrant: every plan is made and destroyed under
 * the engine's one planner lock (fftw_lock.h, shared with fit.c). */

struct metrics_workspace {
    int n;
    double *in, *in2;
    fftw_complex *out, *out2;
    fftw_plan plan;
};

metrics_workspace *metrics_alloc(int samples)
{
    if (samples < 2) return NULL;
    metrics_workspace *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->n = samples;
    w->in = fftw_alloc_real((size_t)samples);
    w->out = fftw_alloc_complex((size_t)samples / 2 + 1);
    w->in2 = fftw_alloc_real((size_t)samples);
    w->out2 = fftw_alloc_complex((size_t)samples / 2 + 1);
    if (w->in && w->out && w->in2 && w->out2) {
        engine_fftw_lock();
        w->plan = fftw_plan_dft_r2c_1d(samples, w->in, w->out, FFTW_ESTIMATE);
        engine_fftw_unlock();
    }
    if (!w->plan) {
        metrics_free(w);
        return NULL;
    }
    return w;
}

void metrics_free(metrics_workspace *w)
{
    if (!w) return;
    if (w->plan) {
        engine_fftw_lock();
        fftw_destroy_plan(w->plan);
        engine_fftw_unlock();
    }
    fftw_free(w->in);
    fftw_free(w->out);
    fftw_free(w->in2);
    fftw_free(w->out2);
    free(w);
}

double metrics_a_weighting_gain(double f)
{
    /* IEC 61672-1 eq. (E.6) with the +2.00 dB normalisation at 1 kHz: 10^(2.00/10) = 1.584893 */
    double f2 = f * f;
    double ra = 12194.0 * 12194.0 * f2 * f2 /
                ((f2 + 20.6 * 20.6) * sqrt((f2 + 107.7 * 107.7) * (f2 + 737.9 * 737.9)) * (f2 + 12194.0 * 12194.0));
    return ra * ra * 1.5848931924611136;
}

double metrics_a_weighting_db(double f) { return 10.0 * log10(metrics_a_weighting_gain(f)); }

static double level_db(double ms) { return 10.0 * log10(ms / (UNITS_PREF_PA * UNITS_PREF_PA) + 1e-300); }

int metrics_compute(metrics_workspace *w, const double *p, double period_s, int blades, engine_metrics *m, double *amp,
                    double *phase)
{
    const int n = w->n, nh = n / 2;
    if (!(period_s > 0.0) || blades < 1) return -1;
    double mean = 0.0, lo = p[0], hi = p[0];
    for (int k = 0; k < n; k++) {
        mean += p[k];
        lo = p[k] < lo ? p[k] : lo;
        hi = p[k] > hi ? p[k] : hi;
    }
    mean /= n;
    for (int k = 0; k < n; k++) w->in[k] = p[k] - mean;
    fftw_execute_dft_r2c(w->plan, w->in, w->out);
    double all = 0.0, bvi = 0.0, lf = 0.0, dba = 0.0;
    for (int h = 0; h <= nh; h++) {
        double re = w->out[h][0], im = w->out[h][1];
        /* mean square of harmonic h: 2 |X|^2 / N^2, the Nyquist bin |X|^2 / N^2 */
        double a = (h == 0 || (2 * h == n)) ? sqrt(re * re + im * im) / n : 2.0 * sqrt(re * re + im * im) / n;
        double ms = (h == 0) ? 0.0 : ((2 * h == n) ? a * a : 0.5 * a * a);
        if (amp) amp[h] = h ? a : fabs(mean);
        if (phase) phase[h] = h ? atan2(im, re) : (mean < 0.0 ? M_PI : 0.0);
        if (h == 0) continue;
        all += ms;
        if (h % blades == 0) {
            int bp = h / blades;
            if (bp >= METRICS_BVI_LO && bp <= METRICS_BVI_HI) bvi += ms;
            if (bp >= 1 && bp <= METRICS_LF_HI) lf += ms;
        }
        dba += ms * pow(10.0, metrics_a_weighting_db(h / period_s) / 10.0);
    }
    m->oaspl_db = level_db(all);
    m->bvispl_db = level_db(bvi);
    m->lfspl_db = level_db(lf);
    m->dba = level_db(dba);
    m->peak_to_peak_pa = hi - lo;
    return 0;
}

int metrics_compute_split(metrics_workspace *w, const double *p, const double *q, const unsigned char *coherent,
                          double period_s, int blades, engine_metrics *m)
{
    const int n = w->n, nh = n / 2;
    if (!(period_s > 0.0) || blades < 1) return -1;
    double mp = 0.0, mq = 0.0, lo = p[0] + q[0], hi = lo;
    for (int k = 0; k < n; k++) {
        mp += p[k];
        mq += q[k];
        const double v = p[k] + q[k];
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
    }
    mp /= n;
    mq /= n;
    for (int k = 0; k < n; k++) {
        w->in[k] = p[k] - mp;
        w->in2[k] = q[k] - mq;
    }
    fftw_execute_dft_r2c(w->plan, w->in, w->out);
    fftw_execute_dft_r2c(w->plan, w->in2, w->out2);
    double all = 0.0, bvi = 0.0, lf = 0.0, dba = 0.0;
    for (int h = 1; h <= nh; h++) {
        const double *x = w->out[h], *y = w->out2[h];
        /* mean square of a line: 2 |X|^2 / N^2, the Nyquist bin |X|^2 / N^2 */
        const double k = (2 * h == n ? 1.0 : 2.0) / ((double)n * n);
        double ms;
        if (coherent[h])
            ms = k * ((x[0] + y[0]) * (x[0] + y[0]) + (x[1] + y[1]) * (x[1] + y[1]));
        else
            ms = k * (x[0] * x[0] + x[1] * x[1] + y[0] * y[0] + y[1] * y[1]);
        all += ms;
        if (h % blades == 0) {
            int bp = h / blades;
            if (bp >= METRICS_BVI_LO && bp <= METRICS_BVI_HI) bvi += ms;
            if (bp >= 1 && bp <= METRICS_LF_HI) lf += ms;
        }
        dba += ms * metrics_a_weighting_gain(h / period_s);
    }
    m->oaspl_db = level_db(all);
    m->bvispl_db = level_db(bvi);
    m->lfspl_db = level_db(lf);
    m->dba = level_db(dba);
    m->peak_to_peak_pa = hi - lo;
    return 0;
}

struct metrics_upsampler {
    int nlo, nhi;
    double *in, *out;
    fftw_complex *X;
    fftw_plan fwd, inv;
};

metrics_upsampler *metrics_upsampler_alloc(int nlo, int nhi)
{
    if (nlo < 2 || nhi < nlo) return NULL;
    metrics_upsampler *u = calloc(1, sizeof *u);
    if (!u) return NULL;
    u->nlo = nlo;
    u->nhi = nhi;
    u->in = fftw_alloc_real((size_t)nlo);
    u->out = fftw_alloc_real((size_t)nhi);
    u->X = fftw_alloc_complex((size_t)nhi / 2 + 1);
    if (u->in && u->out && u->X) {
        engine_fftw_lock();
        u->fwd = fftw_plan_dft_r2c_1d(nlo, u->in, u->X, FFTW_ESTIMATE);
        u->inv = fftw_plan_dft_c2r_1d(nhi, u->X, u->out, FFTW_ESTIMATE);
        engine_fftw_unlock();
    }
    if (!u->fwd || !u->inv) {
        metrics_upsampler_free(u);
        return NULL;
    }
    return u;
}

void metrics_upsampler_free(metrics_upsampler *u)
{
    if (!u) return;
    engine_fftw_lock();
    if (u->fwd) fftw_destroy_plan(u->fwd);
    if (u->inv) fftw_destroy_plan(u->inv);
    engine_fftw_unlock();
    fftw_free(u->in);
    fftw_free(u->out);
    fftw_free(u->X);
    free(u);
}

void metrics_upsample(metrics_upsampler *u, const double *lo, double *hi)
{
    const int nl = u->nlo, nh = u->nhi;
    memcpy(u->in, lo, sizeof(double) * nl);
    fftw_execute(u->fwd);
    for (int h = nl / 2 + 1; h <= nh / 2; h++) u->X[h][0] = u->X[h][1] = 0.0;
    if (nl % 2 == 0 && nh > nl) {
        u->X[nl / 2][0] *= 0.5; /* the Nyquist line splits between +- nl/2 */
        u->X[nl / 2][1] = 0.0;
    }
    fftw_execute(u->inv);
    for (int k = 0; k < nh; k++) hi[k] = u->out[k] / nl;
}

struct metrics_placer {
    int n;
    double *buf;
    fftw_complex *X, *Y;
    fftw_plan fwd, inv;
};

metrics_placer *metrics_placer_alloc(int n)
{
    if (n < 2) return NULL;
    metrics_placer *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->n = n;
    p->buf = fftw_alloc_real((size_t)n);
    p->X = fftw_alloc_complex((size_t)n / 2 + 1);
    p->Y = fftw_alloc_complex((size_t)n / 2 + 1);
    if (p->buf && p->X && p->Y) {
        engine_fftw_lock();
        p->fwd = fftw_plan_dft_r2c_1d(n, p->buf, p->X, FFTW_ESTIMATE);
        p->inv = fftw_plan_dft_c2r_1d(n, p->Y, p->buf, FFTW_ESTIMATE);
        engine_fftw_unlock();
    }
    if (!p->fwd || !p->inv) {
        metrics_placer_free(p);
        return NULL;
    }
    return p;
}

void metrics_placer_free(metrics_placer *p)
{
    if (!p) return;
    engine_fftw_lock();
    if (p->fwd) fftw_destroy_plan(p->fwd);
    if (p->inv) fftw_destroy_plan(p->inv);
    engine_fftw_unlock();
    fftw_free(p->buf);
    fftw_free(p->X);
    fftw_free(p->Y);
    free(p);
}

void metrics_place(metrics_placer *p, const double *in, double ratio, double *out)
{
    const int n = p->n, nh = n / 2;
    memcpy(p->buf, in, sizeof(double) * n);
    fftw_execute(p->fwd);
    memset(p->Y, 0, sizeof(fftw_complex) * ((size_t)nh + 1));
    p->Y[0][0] = p->X[0][0];
    for (int h = 1; h <= nh; h++) {
        /* the nearest line, aliased as sampling n times per period aliases it */
        long m = lround(h * ratio) % n;
        double sg = 1.0; /* a line folded about the Nyquist: conjugate phase */
        if (m > nh) {
            m = n - m;
            sg = -1.0;
        }
        /* a Nyquist bin of in stands for half the amplitude of an ordinary
         * line; a line on the mean or the Nyquist of out keeps its real part */
        double k = (2 * h == n) ? 0.5 : 1.0;
        if (m == 0 || 2 * m == n) k *= 2.0;
        p->Y[m][0] += k * p->X[h][0];
        if (m != 0 && 2 * m != n) p->Y[m][1] += sg * k * p->X[h][1];
    }
    fftw_execute(p->inv);
    for (int k = 0; k < n; k++) out[k] += p->buf[k] / n;
}
