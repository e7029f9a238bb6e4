/* ricker.c — Ricker-wavelet blade-passage detection (see ricker.h). */
#include "engine/flight/ricker.h"
#include "engine/engine.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

double ricker_scale(double f_hz, double sigma) { return M_SQRT2 / (sigma * 2.0 * M_PI * f_hz); }

double ricker_wavelet(double x, double sigma)
{
    double q = x * x / (sigma * sigma);
    return (1.0 - q) * exp(-0.5 * q) / (sigma * sigma * sigma * sqrt(2.0 * M_PI));
}

/* a^1/2 xi^(a W): the transfer function of scale a at angular frequency W. */
static double ricker_gain(double a, double sigma, double W)
{
    double w = a * W;
    return sqrt(a) * w * w * exp(-0.5 * sigma * sigma * w * w);
}

static size_t pow2_at_least(size_t n)
{
    size_t m = 1;
    while (m < n) m <<= 1;
    return m;
}

/* Zero-padded forward FFT of u into spec[nfft] (halfcomplex). */
static int forward(const double *u, int n, size_t nfft, double *spec)
{
    memcpy(spec, u, sizeof(double) * (size_t)n);
    memset(spec + n, 0, sizeof(double) * (nfft - (size_t)n));
    return gsl_fft_real_radix2_transform(spec, 1, nfft) == GSL_SUCCESS ? 0 : -1;
}

/* One scale: work = IFFT(spec * gain), first n samples into out. */
static int one_scale(const double *spec, size_t nfft, double fs, double a, double sigma, double *work, double *out,
                     int n)
{
    double dW = 2.0 * M_PI * fs / (double)nfft;
    work[0] = 0.0;
    for (size_t k = 1; k < nfft / 2; k++) {
        double g = ricker_gain(a, sigma, dW * (double)k);
        work[k] = spec[k] * g;
        work[nfft - k] = spec[nfft - k] * g;
    }
    work[nfft / 2] = spec[nfft / 2] * ricker_gain(a, sigma, dW * (double)(nfft / 2));
    if (gsl_fft_halfcomplex_radix2_inverse(work, 1, nfft) != GSL_SUCCESS) return -1;
    memcpy(out, work, sizeof(double) * (size_t)n);
    return 0;
}

/* Zero padding: the wavelet's support (|x| < 6 sigma) at the largest scale. */
static size_t fft_size(int n, double fs, double a_max, double sigma)
{
    return pow2_at_least((size_t)n + (size_t)ceil(6.0 * sigma * a_max * fs) + 2);
}

int ricker_transform(const double *u, int n, double fs_hz, double a_s, double sigma, double *out, char *err,
                     size_t errn)
{
    if (n < 4 || n > RICKER_MAX_SAMPLES || !(fs_hz > 0) || !(a_s > 0) || !(sigma > 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "ricker: bad transform arguments");
    }
    size_t nfft = fft_size(n, fs_hz, a_s, sigma);
    double *spec = malloc(sizeof(double) * nfft * 2);
    if (!spec) { return engine_error(err, errn, ENGINE_ENOMEM, "ricker: out of memory"); }
    int rc = forward(u, n, nfft, spec) || one_scale(spec, nfft, fs_hz, a_s, sigma, spec + nfft, out, n);
    free(spec);
    if (rc) return engine_error(err, errn, ENGINE_ENOMEM, "ricker: FFT failed"); /* GSL's workspaces */
    return 0;
}

/* s[k]: signed U at the scale of largest power at k (Fig. 4.6). */
static int best_scale_signal(const double *u, int n, double fs, const ricker_options *o, double *s)
{
    double f0 = o->passage_hz * o->lo, f1 = o->passage_hz * o->hi;
    size_t nfft = fft_size(n, fs, ricker_scale(f0, o->sigma), o->sigma);
    double *spec = malloc(sizeof(double) * (nfft * 2 + (size_t)n));
    if (!spec) return -1;
    double *work = spec + nfft, *ua = work + nfft;
    int rc = forward(u, n, nfft, spec);
    for (int k = 0; k < n; k++) s[k] = 0.0;
    for (int j = 0; j < o->scales && rc == 0; j++) {
        double f = o->scales > 1 ? f0 + (f1 - f0) * j / (o->scales - 1) : o->passage_hz;
        rc = one_scale(spec, nfft, fs, ricker_scale(f, o->sigma), o->sigma, work, ua, n);
        for (int k = 0; k < n && rc == 0; k++)
            if (fabs(ua[k]) > fabs(s[k])) s[k] = ua[k];
    }
    free(spec);
    return rc;
}

/* Index of the maximum of s over [i0, i1], refined by a parabola; -1 if the
 * window is empty. */
static double peak_in(const double *s, int n, int i0, int i1)
{
    if (i0 < 1) i0 = 1;
    if (i1 > n - 2) i1 = n - 2;
    if (i1 < i0) return -1.0;
    int im = i0;
    for (int i = i0 + 1; i <= i1; i++)
        if (s[i] > s[im]) im = i;
    double y0 = s[im - 1], y1 = s[im], y2 = s[im + 1], den = y0 - 2 * y1 + y2;
    double d = den < 0 ? 0.5 * (y0 - y2) / den : 0.0;
    return im + (fabs(d) <= 1.0 ? d : 0.0);
}

static int fill_defaults(const ricker_options *in, ricker_options *o)
{
    *o = *in;
    if (o->lo <= 0) o->lo = 0.9;
    if (o->hi <= 0) o->hi = 1.1;
    if (o->scales <= 0) o->scales = 11;
    if (o->sigma <= 0) o->sigma = 1.0;
    return (o->passage_hz > 0 && o->lo < o->hi && o->scales <= RICKER_MAX_SCALES) ? 0 : -1;
}

int ricker_passages(const double *u, int n, double t0_s, double fs_hz, const ricker_options *opt, double *times,
                    int max, int *count, char *err, size_t errn)
{
    ricker_options o;
    *count = 0;
    if (!opt || fill_defaults(opt, &o) || n < 4 || n > RICKER_MAX_SAMPLES || !(fs_hz > 0)) {
        return engine_error(err, errn, ENGINE_EINVAL, "ricker: bad arguments (passage_hz, band, samples)");
    }
    double tb = fs_hz / o.passage_hz; /* nominal blade period, samples */
    if (n < 4 * tb) {
        return engine_error(err, errn, ENGINE_EINVAL, "ricker: the signal is shorter than 4 blade passages");
    }
    double *s = malloc(sizeof(double) * (size_t)n);
    if (!s || best_scale_signal(u, n, fs_hz, &o, s)) {
        free(s);
        return engine_error(err, errn, ENGINE_ENOMEM, "ricker: out of memory or FFT failure");
    }
    int edge = (int)ceil(6.0 * o.sigma * ricker_scale(o.passage_hz * o.lo, o.sigma) * fs_hz);
    double last = peak_in(s, n, edge, edge + (int)(1.3 * tb)), period = tb;
    int m = 0;
    while (last >= 0 && last < n - edge && m < max) {
        times[m++] = t0_s + last / fs_hz;
        double next = peak_in(s, n, (int)ceil(last + 0.7 * period), (int)floor(last + 1.3 * period));
        if (next < 0 || next >= n - edge) break;
        period = fmin(fmax(next - last, 0.85 * tb), 1.15 * tb);
        last = next;
    }
    free(s);
    *count = m;
    return 0;
}

/* Local quadratic fit of t(i) over [i - h, i + h] (clamped), at i. */
static double local_quadratic(const double *t, int n, int i, int h)
{
    int i0 = i - h, i1 = i + h;
    if (i0 < 0) {
        i1 -= i0;
        i0 = 0;
    }
    if (i1 > n - 1) {
        i0 -= i1 - (n - 1);
        i1 = n - 1;
    }
    if (i0 < 0) i0 = 0;
    if (i1 - i0 < 3) return t[i];
    /* normal equations in x = j - i, centred on the base point (well conditioned) */
    double S[5] = {0}, B[3] = {0};
    for (int j = i0; j <= i1; j++) {
        double x = j - i, y = t[j] - t[i], xp = 1;
        for (int k = 0; k < 5; k++, xp *= x) S[k] += xp;
        B[0] += y;
        B[1] += y * x;
        B[2] += y * x * x;
    }
    double a[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if (fabs(det) < 1e-300) return t[i];
    double c0 = B[0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (B[1] * a[2][2] - a[1][2] * B[2]) +
                a[0][2] * (B[1] * a[2][1] - a[1][1] * B[2]);
    return t[i] + c0 / det;
}

int ricker_revolutions(const double *passages, int np, int blades, int smooth, double *starts, int max)
{
    int m = 0;
    if (blades < 1) return 0;
    for (int i = 0; i < np && m < max; i += blades)
        starts[m++] = smooth > 0 ? local_quadratic(passages, np, i, smooth) : passages[i];
    return m;
}
