/* signature.c — bands, directions, lines and projections (signature.h). */
#include "engine/signal/signature.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *signature_band_name(int band)
{
    static const char *const names[SIGNATURE_NBANDS] = {"lower_harmonics", "bvi", "high", "non_blade_passage"};
    return band >= 0 && band < SIGNATURE_NBANDS ? names[band] : "?";
}

int signature_band_of(int n, int blades)
{
    if (blades < 1) blades = 1;
    if (n % blades) return SIGNATURE_OTHER;
    int k = n / blades;
    return k <= 5 ? SIGNATURE_LOWER : k <= 40 ? SIGNATURE_BVI : SIGNATURE_HIGH;
}

void signature_bands(const double *amp, int nh, int blades, double *e)
{
    for (int b = 0; b < SIGNATURE_NBANDS; b++) e[b] = 0.0;
    for (int n = 1; n < nh; n++) e[signature_band_of(n, blades)] += 0.5 * amp[n] * amp[n];
}

void signature_harmonics(const double *p, int samples, double *amp)
{
    const int N = samples, H = N / 2;
    for (int n = 0; n <= H; n++) {
        double c = 0.0, s = 0.0;
        for (int k = 0; k < N; k++) {
            /* the angle reduced modulo N keeps the argument small and exact */
            double t = 2.0 * M_PI * (double)(((long)n * k) % N) / N;
            c += p[k] * cos(t);
            s += p[k] * sin(t);
        }
        double a = sqrt(c * c + s * s) / N;
        /* the mean and the Nyquist bin count once; others twice (A_n = 2|X_n|/N) */
        amp[n] = (n == 0 || (N % 2 == 0 && n == H)) ? a : 2.0 * a;
    }
    /* Nyquist: A^2/2 must equal its mean square |X|^2/N^2, so scale by sqrt 2 */
    if (N % 2 == 0 && H > 0) amp[H] *= sqrt(2.0);
}

const char *signature_direction_name(int d)
{
    static const char *const names[SIGNATURE_NDIRS] = {"in_plane",   "below", "above", "advancing",
                                                       "retreating", "ahead", "aft"};
    return d >= 0 && d < SIGNATURE_NDIRS ? names[d] : "?";
}

void signature_directions(double az, double el, int *in)
{
    az = fmod(az, 360.0);
    if (az < 0) az += 360.0;
    in[SIGNATURE_IN_PLANE] = fabs(el) <= SIGNATURE_PLANE_DEG;
    in[SIGNATURE_BELOW] = el > SIGNATURE_PLANE_DEG;
    in[SIGNATURE_ABOVE] = el < -SIGNATURE_PLANE_DEG;
    in[SIGNATURE_ADVANCING] = az > 30.0 && az < 150.0;
    in[SIGNATURE_RETREATING] = az > 210.0 && az < 330.0;
    in[SIGNATURE_AHEAD] = az > 120.0 && az < 240.0;
    in[SIGNATURE_AFT] = az < 60.0 || az > 300.0;
}

int signature_fit_line(const double *x, const double *y, int n, signature_line *out)
{
    double mx = 0, my = 0;
    for (int i = 0; i < n; i++) {
        mx += x[i];
        my += y[i];
    }
    if (n < 2) return -1;
    mx /= n;
    my /= n;
    double sxx = 0, sxy = 0, syy = 0;
    for (int i = 0; i < n; i++) {
        sxx += (x[i] - mx) * (x[i] - mx);
        sxy += (x[i] - mx) * (y[i] - my);
        syy += (y[i] - my) * (y[i] - my);
    }
    if (!(sxx > 1e-300 * (1.0 + mx * mx))) return -1;
    out->slope = sxy / sxx;
    out->intercept = my - out->slope * mx;
    out->r2 = syy > 0 ? sxy * sxy / (sxx * syy) : 1.0;
    return 0;
}

static double dot(const double *a, const double *b, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* Orthogonalises v against q[0..k) twice (modified Gram-Schmidt). */
static void orthogonalise(double *v, const double *q, int k, size_t rows)
{
    for (int pass = 0; pass < 2; pass++)
        for (int j = 0; j < k; j++) {
            const double *qj = q + (size_t)j * rows;
            double c = dot(qj, v, rows);
            for (size_t i = 0; i < rows; i++) v[i] -= c * qj[i];
        }
}

/* Appends column v (normalised) to q[0..*k) when it does not vanish. */
static void append(double *q, int *k, const double *v, size_t rows)
{
    double *dst = q + (size_t)*k * rows;
    double n0 = sqrt(dot(v, v, rows));
    if (!(n0 > 0)) return;
    memcpy(dst, v, sizeof(double) * rows);
    orthogonalise(dst, q, *k, rows);
    double n1 = sqrt(dot(dst, dst, rows));
    if (!(n1 > 1e-9 * n0)) return;
    for (size_t i = 0; i < rows; i++) dst[i] /= n1;
    (*k)++;
}

int signature_project(const double *Z, int nz, const double *D, int nd, size_t rows, const double *r, double *explained,
                      double *proj, int *rank)
{
    double *q = malloc(sizeof(double) * rows * (size_t)(nz + nd + 1));
    if (!q) return -1;
    int k = 0;
    for (int j = 0; j < nz; j++) append(q, &k, Z + (size_t)j * rows, rows);
    int kz = k;
    for (int j = 0; j < nd; j++) append(q, &k, D + (size_t)j * rows, rows);
    double e = 0.0;
    if (proj) memset(proj, 0, sizeof(double) * rows);
    for (int j = kz; j < k; j++) {
        const double *qj = q + (size_t)j * rows;
        double c = dot(qj, r, rows);
        e += c * c;
        if (proj)
            for (size_t i = 0; i < rows; i++) proj[i] += c * qj[i];
    }
    if (explained) *explained = e;
    if (rank) *rank = k - kz;
    free(q);
    return 0;
}

int signature_orthonormalise(double *Q, int n, size_t rows)
{
    int k = 0;
    for (int j = 0; j < n; j++) {
        double *v = Q + (size_t)j * rows, *dst = Q + (size_t)k * rows;
        double n0 = sqrt(dot(v, v, rows));
        if (!(n0 > 0)) continue;
        orthogonalise(v, Q, k, rows);
        double n1 = sqrt(dot(v, v, rows));
        if (!(n1 > 1e-9 * n0)) continue;
        for (size_t i = 0; i < rows; i++) dst[i] = v[i] / n1;
        k++;
    }
    return k;
}

void signature_explain(const double *Q, int k, const double *D, int nd, size_t rows, const double *r, double *scratch,
                       double *explained, double *proj, int *rank, double *coef)
{
    int kd = 0;
    double e = 0.0;
    if (proj) memset(proj, 0, sizeof(double) * rows);
    for (int j = 0; j < nd && j < SIGNATURE_MAX_DIRS; j++) {
        const double *v = D + (size_t)j * rows;
        double *w = scratch + (size_t)kd * rows;
        double n0 = sqrt(dot(v, v, rows));
        if (coef) coef[j] = 0.0;
        if (!(n0 > 0)) continue;
        memcpy(w, v, sizeof(double) * rows);
        orthogonalise(w, Q, k, rows);
        orthogonalise(w, scratch, kd, rows);
        double n1 = sqrt(dot(w, w, rows));
        if (!(n1 > 1e-9 * n0)) continue;
        for (size_t i = 0; i < rows; i++) w[i] /= n1;
        double c = dot(w, r, rows);
        if (coef) coef[j] = c;
        e += c * c;
        if (proj)
            for (size_t i = 0; i < rows; i++) proj[i] += c * w[i];
        kd++;
    }
    if (explained) *explained = e;
    if (rank) *rank = kd;
}
