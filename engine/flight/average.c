/* average.c — periodic ensemble averaging per angular bin, re-phasing,
 * main/tail separation, residual spectrum, quality (see average.h). */
#include "engine/flight/average.h"
#include "engine/engine.h"
#include "engine/signal/units.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>
#include <gsl/gsl_spline.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (M_PI / 180.0)

/* ---- small kernels ---------------------------------------------------- */

static int is_pow2(int n) { return n >= 2 && (n & (n - 1)) == 0; }

static size_t pow2_at_least(size_t n)
{
    size_t m = 1;
    while (m < n) m <<= 1;
    return m;
}

/* 4-point cubic Lagrange weights at fraction u of [y0, y1] (points -1..2). */
static void lagrange4(double u, double w[4])
{
    w[0] = -u * (u - 1) * (u - 2) / 6;
    w[1] = (u + 1) * (u - 1) * (u - 2) / 2;
    w[2] = -(u + 1) * u * (u - 2) / 2;
    w[3] = (u + 1) * u * (u - 1) / 6;
}

/* y[n] at fractional index x: cubic inside, linear in the end intervals. */
static double interp_at(const double *y, int n, double x)
{
    if (x <= 0) return y[0];
    if (x >= n - 1) return y[n - 1];
    int i = (int)floor(x);
    double u = x - i;
    if (i < 1 || i > n - 3) return y[i] + u * (y[i + 1] - y[i]);
    double w[4];
    lagrange4(u, w);
    return w[0] * y[i - 1] + w[1] * y[i] + w[2] * y[i + 1] + w[3] * y[i + 2];
}

/* periodic y[N] at fractional index x */
static double interp_circ(const double *y, int N, double x)
{
    double f = floor(x);
    long i = (long)(f - N * floor(f / N));
    double w[4];
    lagrange4(x - f, w);
    return w[0] * y[(i + N - 1) % N] + w[1] * y[i % N] + w[2] * y[(i + 1) % N] + w[3] * y[(i + 2) % N];
}

/* ---- public kernels ---------------------------------------------------- */

void average_moving_std(const double *x, int n, int half, double *sigma)
{
    for (int k = 0; k < n; k++) {
        double s = 0;
        int cnt = 0;
        for (int m = k - half; m <= k + half; m++) {
            if (m < 0 || m >= n) continue;
            double mean = 0; /* central moving average at m */
            int c = 0;
            for (int q = m - half; q <= m + half; q++)
                if (q >= 0 && q < n) {
                    mean += x[q];
                    c++;
                }
            mean /= c;
            s += (x[m] - mean) * (x[m] - mean);
            cnt++;
        }
        sigma[k] = cnt > 1 ? sqrt(s / (cnt - 1)) : 0.0; /* 2N for a full window of 2N+1 */
    }
}

double average_xcorr_lag(const double *a, const double *b, int N, int max_lag, double *work)
{
    double *A = work, *B = work + N, *C = work + 2 * N;
    memcpy(A, a, sizeof(double) * (size_t)N);
    memcpy(B, b, sizeof(double) * (size_t)N);
    if (gsl_fft_real_radix2_transform(A, 1, (size_t)N) || gsl_fft_real_radix2_transform(B, 1, (size_t)N)) return 0.0;
    /* c[l] = sum_j a[j] b[j + l]  <->  conj(A) B */
    C[0] = A[0] * B[0];
    C[N / 2] = A[N / 2] * B[N / 2];
    for (int k = 1; k < N / 2; k++) {
        double ar = A[k], ai = A[N - k], br = B[k], bi = B[N - k];
        C[k] = ar * br + ai * bi;
        C[N - k] = ar * bi - ai * br;
    }
    if (gsl_fft_halfcomplex_radix2_inverse(C, 1, (size_t)N)) return 0.0;
    if (max_lag > N / 2 - 1) max_lag = N / 2 - 1;
    int best = 0;
    for (int l = -max_lag; l <= max_lag; l++)
        if (C[(l + N) % N] > C[(best + N) % N]) best = l;
    double y0 = C[(best - 1 + N) % N], y1 = C[(best + N) % N], y2 = C[(best + 1 + N) % N];
    double den = y0 - 2 * y1 + y2, d = den < 0 ? 0.5 * (y0 - y2) / den : 0.0;
    return best + (fabs(d) <= 1.0 ? d : 0.0);
}

int average_circular_shift(double *b, int N, double lag, double *work)
{
    (void)work;
    if (gsl_fft_real_radix2_transform(b, 1, (size_t)N)) return -1;
    for (int k = 1; k < N / 2; k++) { /* B_k e^{+i 2 pi k lag / N} */
        double ph = 2 * M_PI * k * lag / N, c = cos(ph), s = sin(ph);
        double re = b[k], im = b[N - k];
        b[k] = re * c - im * s;
        b[N - k] = re * s + im * c;
    }
    b[N / 2] *= cos(M_PI * lag);
    return gsl_fft_halfcomplex_radix2_inverse(b, 1, (size_t)N) ? -1 : 0;
}

void average_between_runs(const double *values, int runs, int n, double *std)
{
    for (int i = 0; i < n; i++) {
        double s = 0, s2 = 0;
        int c = 0;
        for (int r = 0; r < runs; r++) {
            double v = values[r * n + i];
            if (isnan(v)) continue;
            s += v;
            s2 += v * v;
            c++;
        }
        std[i] = c > 1 ? sqrt(fmax(0.0, (s2 - s * s / c) / (c - 1))) : NAN;
    }
}

/* ---- the run ------------------------------------------------------------ */

typedef struct {
    const double *p; /* original signal */
    double *lp;      /* low-passed copy */
    int n;
    double t0, fs;
    gsl_spline *t_of_phi; /* revolution phase (revs) -> time */
    gsl_spline *phi_of_t;
    gsl_interp_accel *acc1, *acc2;
    int nrev; /* revolutions: phase 0 .. nrev */
    average_options o;
    double *X;    /* [K * N] revolutions of the current bin */
    double *work; /* [3 * max(N, Nt)] */
    double *tmp;  /* [max(N, Nt)] */
} ctx;

static double t_at_phase(ctx *c, double phi)
{
    double t;
    phi = fmin(fmax(phi, 0.0), (double)c->nrev);
    if (gsl_spline_eval_e(c->t_of_phi, phi, c->acc1, &t) != GSL_SUCCESS) return c->t0;
    return t;
}

static double phase_at_t(ctx *c, double t)
{
    double phi;
    const double *x = c->phi_of_t->x;
    t = fmin(fmax(t, x[0]), x[c->nrev]);
    if (gsl_spline_eval_e(c->phi_of_t, t, c->acc2, &phi) != GSL_SUCCESS) return 0.0;
    return phi;
}

static double lp_at(ctx *c, double t) { return interp_at(c->lp, c->n, (t - c->t0) * c->fs); }

/* Zero-phase FFT low-pass: unity below f1, raised-cosine to zero at f2. */
static int lowpass(const double *p, int n, double fs, double f1, double f2, double *out)
{
    memcpy(out, p, sizeof(double) * (size_t)n);
    if (f1 >= fs / 2) return 0;
    size_t nf = pow2_at_least((size_t)n);
    double *b = malloc(sizeof(double) * nf);
    if (!b) return -1;
    double mean = 0;
    for (int i = 0; i < n; i++) mean += p[i] / n;
    for (size_t i = 0; i < nf; i++) /* pad with the mean: smaller edge steps */
        b[i] = i < (size_t)n ? p[i] - mean : 0.0;
    int rc = gsl_fft_real_radix2_transform(b, 1, nf) ? -1 : 0;
    for (size_t k = 1; k <= nf / 2 && rc == 0; k++) {
        double f = fs * (double)k / (double)nf, g = 1.0;
        if (f >= f2)
            g = 0.0;
        else if (f > f1)
            g = 0.5 * (1 + cos(M_PI * (f - f1) / (f2 - f1)));
        b[k] *= g;
        if (k < nf / 2) b[nf - k] *= g;
    }
    if (rc == 0 && gsl_fft_halfcomplex_radix2_inverse(b, 1, nf)) rc = -1;
    for (int i = 0; i < n && rc == 0; i++) out[i] = b[i] + mean;
    free(b);
    return rc;
}

static void unit_dir(double az, double el, double u[3])
{
    u[0] = cos(el * DEG) * cos(az * DEG);
    u[1] = cos(el * DEG) * sin(az * DEG);
    u[2] = -sin(el * DEG);
}

static void dir_of_unit(const double u[3], double *az, double *el)
{
    double r = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    *az = atan2(u[1], u[0]) / DEG;
    if (*az < 0) *az += 360.0;
    *el = r > 0 ? asin(fmax(-1.0, fmin(1.0, -u[2] / r))) / DEG : 0.0;
}

/* Main rotor's periodic part at phase phi (bin revolutions k0..k0+K-1). */
static double main_periodic(const average_bin *b, double phi)
{
    int k = (int)floor(phi) - b->first_rev;
    if (k < 0) k = 0;
    if (k >= b->nrevs) k = b->nrevs - 1;
    double lag = b->lag_samples[k];
    return interp_circ(b->main_pa, b->samples, (phi - floor(phi)) * b->samples - lag);
}

static double tail_periodic(const average_bin *b, double ratio, double phi)
{
    if (!b->tail_pa) return 0.0;
    double pt = ratio * phi;
    return interp_circ(b->tail_pa, b->tail_samples, (pt - floor(pt)) * b->tail_samples);
}

/* Steps 1 and 3: revolutions (minus the tail's periodic part when known),
 * re-phased to the central one, averaged; spread across them. */
static int main_average(ctx *c, average_bin *b)
{
    int N = b->samples, K = b->nrevs, k0 = b->first_rev;
    for (int k = 0; k < K; k++)
        for (int j = 0; j < N; j++) {
            double phi = k0 + k + (double)j / N;
            c->X[(size_t)k * N + j] = lp_at(c, t_at_phase(c, phi)) - tail_periodic(b, c->o.tail_ratio, phi);
        }
    int ref = K / 2, maxlag = (int)ceil(c->o.max_lag * N);
    for (int k = 0; k < K; k++) {
        double *x = c->X + (size_t)k * N;
        b->lag_samples[k] = 0.0;
        if (c->o.no_rephase || k == ref) continue;
        b->lag_samples[k] = average_xcorr_lag(c->X + (size_t)ref * N, x, N, maxlag, c->work);
        if (average_circular_shift(x, N, b->lag_samples[k], c->work)) return -1;
    }
    double var = 0;
    for (int j = 0; j < N; j++) {
        double s = 0, s2 = 0;
        for (int k = 0; k < K; k++) {
            double v = c->X[(size_t)k * N + j];
            s += v;
            s2 += v * v;
        }
        b->main_pa[j] = s / K;
        var += K > 1 ? fmax(0.0, (s2 - s * s / K) / (K - 1)) : 0.0;
    }
    b->spread_pa = sqrt(var / N);
    b->noise_pa = b->spread_pa / sqrt((double)K);
    return 0;
}

/* Step 2: tail revolutions inside the bin, minus the main periodic part. */
static int tail_average(ctx *c, average_bin *b)
{
    int Nt = b->tail_samples;
    double r = c->o.tail_ratio, p0 = r * b->first_rev, p1 = r * (b->first_rev + b->nrevs);
    int m0 = (int)ceil(p0), m1 = (int)floor(p1);
    double *acc = c->tmp;
    memset(acc, 0, sizeof(double) * (size_t)Nt);
    int cnt = 0;
    for (int m = m0; m < m1; m++, cnt++)
        for (int j = 0; j < Nt; j++) {
            double phi = (m + (double)j / Nt) / r;
            acc[j] += lp_at(c, t_at_phase(c, phi)) - main_periodic(b, phi);
        }
    if (cnt == 0) return -1;
    for (int j = 0; j < Nt; j++) b->tail_pa[j] = acc[j] / cnt;
    b->tail_nrevs = cnt;
    b->tail_period_s = b->period_s / r;
    return 0;
}

/* Step 4: Welch PSD of the residual over the bin's samples. */
static int residual_spectrum(ctx *c, average_bin *b)
{
    double ta = t_at_phase(c, b->first_rev), tb = t_at_phase(c, b->first_rev + b->nrevs);
    int i0 = (int)ceil((ta - c->t0) * c->fs), i1 = (int)floor((tb - c->t0) * c->fs);
    if (i0 < 0) i0 = 0;
    if (i1 > c->n - 1) i1 = c->n - 1;
    int len = i1 - i0 + 1, L = c->o.spectrum_len;
    while (L > len && L > 64) L /= 2;
    if (len < L) return -1;
    b->nfreq = L / 2 + 1;
    b->df_hz = c->fs / L;
    b->residual_psd = calloc((size_t)b->nfreq, sizeof(double));
    double *res = malloc(sizeof(double) * (size_t)len), *seg = malloc(sizeof(double) * (size_t)L);
    int rc = (b->residual_psd && res && seg) ? 0 : ENGINE_ENOMEM;
    for (int i = 0; i < len && rc == 0; i++) {
        double t = c->t0 + (i0 + i) / c->fs, phi = phase_at_t(c, t);
        res[i] = c->p[i0 + i] - main_periodic(b, phi) - tail_periodic(b, c->o.tail_ratio, phi);
    }
    double wss = 0;
    for (int j = 0; j < L; j++) {
        double w = 0.5 - 0.5 * cos(2 * M_PI * j / L);
        wss += w * w;
    }
    int nseg = 0;
    for (int s0 = 0; s0 + L <= len && rc == 0; s0 += L / 2, nseg++) {
        for (int j = 0; j < L; j++) seg[j] = res[s0 + j] * (0.5 - 0.5 * cos(2 * M_PI * j / L));
        if (gsl_fft_real_radix2_transform(seg, 1, (size_t)L)) {
            rc = -1;
            break;
        }
        for (int k = 0; k <= L / 2; k++) {
            double re = seg[k], im = (k == 0 || k == L / 2) ? 0.0 : seg[L - k];
            double one = (k == 0 || k == L / 2) ? 1.0 : 2.0;
            b->residual_psd[k] += one * (re * re + im * im) / (c->fs * wss);
        }
    }
    for (int k = 0; k < b->nfreq && nseg > 0; k++) b->residual_psd[k] /= nseg;
    free(res);
    free(seg);
    return rc;
}

static int bin_alloc(average_bin *b, int N, int Nt, int K, int tail)
{
    b->samples = N;
    b->tail_samples = tail ? Nt : 0;
    b->main_pa = calloc((size_t)N, sizeof(double));
    b->lag_samples = calloc((size_t)K, sizeof(double));
    b->tail_pa = tail ? calloc((size_t)Nt, sizeof(double)) : NULL;
    return (b->main_pa && b->lag_samples && (!tail || b->tail_pa)) ? 0 : ENGINE_ENOMEM;
}

/* Main (plain average: the tail is not yet known and would steer the
 * cross-correlation), tail, main re-phased, tail, main re-phased. */
static int process_bin(ctx *c, average_bin *b)
{
    double *tp = b->tail_pa;
    int rephase = !c->o.no_rephase;
    b->tail_pa = NULL;
    c->o.no_rephase = tp != NULL || !rephase;
    int rc = main_average(c, b);
    b->tail_pa = tp;
    c->o.no_rephase = !rephase;
    for (int it = 0; it < 2 && tp && rc == 0; it++) rc = tail_average(c, b) || main_average(c, b);
    return rc ? ENGINE_EINVAL : residual_spectrum(c, b); /* the data: no tail revolution, a bad shift */
}

static int fill_options(const average_options *in, average_options *o, char *err, size_t errn)
{
    *o = in ? *in : (average_options){0};
    if (o->samples == 0) o->samples = 1024;
    if (o->tail_samples == 0) o->tail_samples = 256;
    if (o->bin_deg == 0) o->bin_deg = 5.0;
    if (o->min_revs == 0) o->min_revs = 2;
    if (o->max_lag == 0) o->max_lag = 0.03;
    if (o->spectrum_len == 0) o->spectrum_len = 2048;
    if (o->moving_half == 0) o->moving_half = 3;
    if (!is_pow2(o->samples) || o->samples > AVERAGE_MAX_SAMPLES || !is_pow2(o->tail_samples) ||
        o->tail_samples > AVERAGE_MAX_SAMPLES || !is_pow2(o->spectrum_len)) {
        return engine_error(err, errn, ENGINE_EINVAL, "samples: must be a power of two up to %d", AVERAGE_MAX_SAMPLES);
    }
    if (!(o->bin_deg > 0 && o->bin_deg <= 90) || o->min_revs < 1 || !(o->tail_ratio >= 0) ||
        !(o->max_lag > 0 && o->max_lag < 0.5) || o->moving_half < 1) {
        return engine_error(err, errn, ENGINE_EINVAL, "bin_deg: must be in (0, 90]; tail ratio >= 0");
    }
    return 0;
}

static int make_splines(ctx *c, const double *starts, int nstarts)
{
    double *k = malloc(sizeof(double) * (size_t)nstarts);
    if (!k) return -1;
    for (int i = 0; i < nstarts; i++) k[i] = i;
    c->t_of_phi = gsl_spline_alloc(gsl_interp_cspline, (size_t)nstarts);
    c->phi_of_t = gsl_spline_alloc(gsl_interp_cspline, (size_t)nstarts);
    c->acc1 = gsl_interp_accel_alloc();
    c->acc2 = gsl_interp_accel_alloc();
    int rc = (c->t_of_phi && c->phi_of_t && c->acc1 && c->acc2 &&
              gsl_spline_init(c->t_of_phi, k, starts, (size_t)nstarts) == GSL_SUCCESS &&
              gsl_spline_init(c->phi_of_t, starts, k, (size_t)nstarts) == GSL_SUCCESS)
                 ? 0
                 : -1;
    free(k);
    c->nrev = nstarts - 1;
    return rc;
}

static void ctx_free(ctx *c)
{
    if (c->t_of_phi) gsl_spline_free(c->t_of_phi);
    if (c->phi_of_t) gsl_spline_free(c->phi_of_t);
    if (c->acc1) gsl_interp_accel_free(c->acc1);
    if (c->acc2) gsl_interp_accel_free(c->acc2);
    free(c->lp);
    free(c->X);
    free(c->work);
    free(c->tmp);
}

/* Per revolution (inner ones, 1 .. nrev-2): direction at its middle,
 * cumulative path angle, level in dB. */
static int revolution_geometry(ctx *c, const double *az, const double *el, double *path, double *u3, double *level)
{
    int N = c->o.samples;
    double prev[3] = {0};
    for (int k = 1; k <= c->nrev - 2; k++) {
        double tm = t_at_phase(c, k + 0.5), x = (tm - c->t0) * c->fs;
        int i = (int)fmin(fmax(floor(x + 0.5), 0), c->n - 1);
        double *u = u3 + 3 * k;
        unit_dir(az[i], el[i], u);
        path[k] =
            k == 1 ? 0.0
                   : path[k - 1] + acos(fmax(-1.0, fmin(1.0, u[0] * prev[0] + u[1] * prev[1] + u[2] * prev[2]))) / DEG;
        memcpy(prev, u, sizeof prev);
        double s = 0, s2 = 0;
        for (int j = 0; j < N; j++) {
            double v = lp_at(c, t_at_phase(c, k + (double)j / N));
            s += v;
            s2 += v * v;
        }
        double ms = fmax(s2 / N - (s / N) * (s / N), 1e-30);
        level[k] = 10 * log10(ms / (UNITS_PREF_PA * UNITS_PREF_PA));
    }
    return 0;
}

static int check_run_args(const double *p, int n, double fs, const double *az, const double *el, const double *starts,
                          int nstarts, char *err, size_t errn)
{
    if (!p || !az || !el || !starts || n < 16 || !(fs > 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "average: need a signal, its directions and a sample rate");
    }
    if (nstarts < 5) {
        return engine_error(err, errn, ENGINE_EINVAL, "average: need at least 4 revolutions, got %d", nstarts - 1);
    }
    for (int i = 1; i < nstarts; i++)
        if (!(starts[i] > starts[i - 1])) {
            return engine_error(err, errn, ENGINE_EINVAL, "average: revolution starts must increase (at %d)", i);
        }
    return 0;
}

/* Groups the inner revolutions into bins; returns the bin count. */
static int make_bins(ctx *c, const double *path, const double *u3, const double *level, const double *msd,
                     average_result *out)
{
    int nb = 0, k = 1;
    while (k <= c->nrev - 2 && nb < AVERAGE_MAX_BINS) {
        int idx = (int)floor(path[k] / c->o.bin_deg), k1 = k;
        while (k1 + 1 <= c->nrev - 2 && (int)floor(path[k1 + 1] / c->o.bin_deg) == idx) k1++;
        int K = k1 - k + 1;
        if (K >= c->o.min_revs) {
            average_bin *b = &out->bins[nb++];
            memset(b, 0, sizeof *b);
            b->first_rev = k;
            b->nrevs = K;
            b->path_deg = idx * c->o.bin_deg;
            double u[3] = {0}, lv = 0, sd = 0;
            for (int q = k; q <= k1; q++) {
                for (int d = 0; d < 3; d++) u[d] += u3[3 * q + d];
                lv += level[q] / K;
                sd += msd[q] / K;
            }
            dir_of_unit(u, &b->azimuth_deg, &b->elevation_deg);
            b->level_db = lv;
            b->moving_std_db = sd;
            b->period_s = (t_at_phase(c, k1 + 1) - t_at_phase(c, k)) / K;
        }
        k = k1 + 1;
    }
    return nb;
}

static int ctx_init(ctx *c, const double *p, int n, double t0, double fs, const double *starts, int nstarts,
                    const average_options *o)
{
    memset(c, 0, sizeof *c);
    c->p = p;
    c->n = n;
    c->t0 = t0;
    c->fs = fs;
    c->o = *o;
    int M = o->samples > o->tail_samples ? o->samples : o->tail_samples;
    c->lp = malloc(sizeof(double) * (size_t)n);
    c->work = malloc(sizeof(double) * 3 * (size_t)M);
    c->tmp = malloc(sizeof(double) * (size_t)M);
    if (!c->lp || !c->work || !c->tmp || make_splines(c, starts, nstarts)) return -1;
    /* anti-alias for the resampling to `samples` per revolution (and the tail's) */
    double frev = (nstarts - 1) / (starts[nstarts - 1] - starts[0]);
    double nyq = 0.5 * o->samples * frev * 0.98; /* slowest revolution ~ 2 % slower */
    if (o->tail_ratio > 0) nyq = fmin(nyq, 0.5 * o->tail_samples * frev * o->tail_ratio * 0.98);
    return lowpass(p, n, fs, 0.7 * nyq, 0.9 * nyq, c->lp);
}

int average_run(const double *p, int n, double t0_s, double fs_hz, const double *az_deg, const double *el_deg,
                const double *starts, int nstarts, const average_options *opt, average_result *out, char *err,
                size_t errn)
{
    *out = (average_result){0};
    average_options o;
    if (fill_options(opt, &o, err, errn) || check_run_args(p, n, fs_hz, az_deg, el_deg, starts, nstarts, err, errn))
        return ENGINE_EINVAL;
    ctx c;
    int rc = ctx_init(&c, p, n, t0_s, fs_hz, starts, nstarts, &o);
    double *path = calloc((size_t)nstarts * 6, sizeof(double));
    out->bins = calloc(AVERAGE_MAX_BINS, sizeof(average_bin));
    if (rc || !path || !out->bins) {
        ctx_free(&c);
        free(path);
        free(out->bins);
        out->bins = NULL;
        return engine_error(err, errn, ENGINE_ENOMEM, "average: out of memory or GSL failure");
    }
    double *level = path + nstarts, *msd = level + nstarts, *u3 = msd + nstarts;
    revolution_geometry(&c, az_deg, el_deg, path, u3, level);
    average_moving_std(level + 1, c.nrev - 2, o.moving_half, msd + 1);
    out->nbins = make_bins(&c, path, u3, level, msd, out);
    int maxK = 0;
    for (int i = 0; i < out->nbins; i++) maxK = out->bins[i].nrevs > maxK ? out->bins[i].nrevs : maxK;
    c.X = malloc(sizeof(double) * (size_t)maxK * (size_t)o.samples + 1);
    rc = c.X ? 0 : ENGINE_ENOMEM;
    for (int i = 0; i < out->nbins && rc == 0; i++) {
        average_bin *b = &out->bins[i];
        rc = bin_alloc(b, o.samples, o.tail_samples, b->nrevs, o.tail_ratio > 0);
        if (!rc) rc = process_bin(&c, b);
    }
    ctx_free(&c);
    free(path);
    if (rc) {
        average_result_free(out);
        return engine_error(err, errn, rc, "average: out of memory or FFT failure");
    }
    return 0;
}

void average_result_free(average_result *r)
{
    if (!r || !r->bins) {
        if (r) *r = (average_result){0};
        return;
    }
    for (int i = 0; i < r->nbins; i++) {
        free(r->bins[i].main_pa);
        free(r->bins[i].tail_pa);
        free(r->bins[i].lag_samples);
        free(r->bins[i].residual_psd);
    }
    free(r->bins);
    *r = (average_result){0};
}
