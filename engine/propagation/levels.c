/* levels.c — single-event metrics (see levels.h). */
#include "engine/propagation/levels.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stddef.h>

#define P02 (UNITS_PREF_PA * UNITS_PREF_PA)

double levels_sel_db(const double *ms, const double *dt, int n)
{
    double e = 0;
    for (int k = 0; k < n; k++)
        if (ms[k] > 0 && dt[k] > 0) e += ms[k] * dt[k];
    return e > 0 ? 10.0 * log10(e / P02) : -INFINITY;
}

double levels_max_db(const double *t, const double *l, int n, double *t_max)
{
    int km = -1;
    for (int k = 0; k < n; k++)
        if (isfinite(l[k]) && (km < 0 || l[k] > l[km])) km = k;
    if (km < 0) {
        if (t_max) *t_max = NAN;
        return -INFINITY;
    }
    double best = l[km], tb = t[km];
    if (km > 0 && km < n - 1 && isfinite(l[km - 1]) && isfinite(l[km + 1])) {
        /* parabola through the three samples (unequal spacing) */
        double x0 = t[km - 1] - t[km], x2 = t[km + 1] - t[km];
        double y0 = l[km - 1] - l[km], y2 = l[km + 1] - l[km];
        double den = x0 * x2 * (x0 - x2);
        double a = (x2 * y0 - x0 * y2) / den, b = (x0 * x0 * y2 - x2 * x2 * y0) / den;
        if (a < 0) {
            double xv = -b / (2 * a);
            if (xv > x0 && xv < x2) {
                double v = l[km] + b * xv + a * xv * xv;
                if (v > best) best = v, tb = t[km] + xv;
            }
        }
    }
    if (t_max) *t_max = tb;
    return best;
}

double levels_weighted_max_db(const double *t, const double *l, int n, double tau)
{
    double y = 0, ymax = 0; /* mean square of the weighted level */
    for (int k = 0; k + 1 < n; k++) {
        double span = t[k + 1] - t[k];
        if (!(span > 0)) continue;
        int m = (int)ceil(span / LEVELS_SLOW_SUBSTEP_S);
        double h = span / m, dec = exp(-h / tau);
        double l0 = isfinite(l[k]) ? l[k] : -300, l1 = isfinite(l[k + 1]) ? l[k + 1] : -300;
        for (int j = 0; j < m; j++) {
            double lm = l0 + (l1 - l0) * (j + 0.5) / m;
            y = y * dec + (1 - dec) * P02 * pow(10.0, lm / 10.0);
            if (y > ymax) ymax = y;
        }
    }
    return ymax > 0 ? 10.0 * log10(ymax / P02) : -INFINITY;
}

double levels_time_above_s(const double *t, const double *l, int n, double thr)
{
    double s = 0;
    for (int k = 0; k + 1 < n; k++) {
        double a = l[k], b = l[k + 1], span = t[k + 1] - t[k];
        int ia = isfinite(a) && a > thr, ib = isfinite(b) && b > thr;
        if (ia && ib)
            s += span;
        else if (ia != ib && isfinite(a) && isfinite(b))
            s += span * (ia ? (a - thr) / (a - b) : (b - thr) / (b - a));
        else if (ia != ib) /* a jump from/to no sound: half the interval */
            s += 0.5 * span;
    }
    return s;
}

void levels_resample_db(const double *t, const double *l, int n, double t0, double dt, int m, double *out)
{
    int k = 0;
    for (int j = 0; j < m; j++) {
        double x = t0 + j * dt;
        if (n < 1 || x < t[0] || x > t[n - 1]) {
            out[j] = -INFINITY;
            continue;
        }
        while (k + 1 < n - 1 && t[k + 1] < x) k++;
        if (n == 1) {
            out[j] = l[0];
            continue;
        }
        double u = (x - t[k]) / (t[k + 1] - t[k]);
        out[j] = (isfinite(l[k]) && isfinite(l[k + 1])) ? l[k] + u * (l[k + 1] - l[k]) : (u < 0.5 ? l[k] : l[k + 1]);
    }
}

/* ---- EPNL: Annex 16 Vol. I App. 2 Table A2-3 (= 14 CFR 36 Table A36-3) ---- */
static const double NOY_SPL_A[24] = {91.0,     85.9,     87.3,     79.9,     79.8,     76.0,     74.0,     74.9,
                                     94.6,     INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, INFINITY,
                                     INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, INFINITY, 44.3,     50.7};
static const double NOY_SPL_B[24] = {64, 60, 56, 53, 51, 48, 46, 44, 42, 40, 40, 40,
                                     40, 40, 38, 34, 32, 30, 29, 29, 30, 31, 37, 41};
static const double NOY_SPL_C[24] = {52, 51, 49, 47, 46, 45, 43, 42, 41, 40, 40, 40,
                                     40, 40, 38, 34, 32, 30, 29, 29, 30, 31, 34, 37};
static const double NOY_SPL_D[24] = {49, 44, 39, 34, 30, 27, 24, 21, 18, 16, 16, 16,
                                     16, 16, 15, 12, 9,  5,  4,  5,  6,  10, 17, 21};
static const double NOY_SPL_E[24] = {55, 51, 46, 42, 39, 36, 33, 30, 27, 25, 25, 25,
                                     25, 25, 23, 21, 18, 15, 14, 14, 15, 17, 23, 29};
static const double NOY_M_B[24] = {0.043478, 0.040570, 0.036831, 0.036831, 0.035336, 0.033333, 0.033333, 0.032051,
                                   0.030675, 0.030103, 0.030103, 0.030103, 0.030103, 0.030103, 0.030103, 0.029960,
                                   0.029960, 0.029960, 0.029960, 0.029960, 0.029960, 0.029960, 0.042285, 0.042285};
static const double NOY_M_C[24] = {0.030103, 0.030103, 0.030103, 0.030103, 0.030103, 0.030103, 0.030103, 0.030103,
                                   0.030103, 0,        0,        0,        0,        0,        0,        0,
                                   0,        0,        0,        0,        0,        0,        0.029960, 0.029960};
static const double NOY_M_D[24] = {0.079520, 0.068160, 0.068160, 0.059640, 0.053013, 0.053013, 0.053013, 0.053013,
                                   0.053013, 0.053013, 0.053013, 0.053013, 0.053013, 0.053013, 0.059640, 0.053013,
                                   0.053013, 0.047712, 0.047712, 0.053013, 0.053013, 0.068160, 0.079520, 0.059640};
static const double NOY_M_E[24] = {0.058098, 0.058098, 0.052288, 0.047534, 0.043573, 0.043573, 0.040221, 0.037349,
                                   0.034859, 0.034859, 0.034859, 0.034859, 0.034859, 0.034859, 0.034859, 0.040221,
                                   0.037349, 0.034859, 0.034859, 0.034859, 0.034859, 0.037349, 0.037349, 0.043573};

double levels_noy(int i, double spl)
{
    if (!isfinite(spl) || spl < NOY_SPL_D[i]) return 0;
    if (spl >= NOY_SPL_A[i]) return pow(10.0, NOY_M_C[i] * (spl - NOY_SPL_C[i]));
    if (spl >= NOY_SPL_B[i]) return pow(10.0, NOY_M_B[i] * (spl - NOY_SPL_B[i]));
    if (spl >= NOY_SPL_E[i]) return 0.3 * pow(10.0, NOY_M_E[i] * (spl - NOY_SPL_E[i]));
    return 0.1 * pow(10.0, NOY_M_D[i] * (spl - NOY_SPL_D[i]));
}

double levels_pnl(const double spl[24])
{
    double sum = 0, mx = 0;
    for (int i = 0; i < 24; i++) {
        double v = levels_noy(i, spl[i]);
        sum += v;
        if (v > mx) mx = v;
    }
    double nn = mx + 0.15 * (sum - mx);
    return nn > 0 ? 40.0 + 10.0 / log10(2.0) * log10(nn) : -INFINITY;
}

/* Band centre (nominal) of band i, Hz, for the tone correction's ranges. */
static double band_hz(int i) { return 1000.0 * pow(10.0, (i + LEVELS_PNL_FIRST_BAND - 20) / 10.0); }

double levels_tone_correction(const double spl_in[24])
{
    /* 1-based band numbers as in the standard: band 1 = 50 Hz ... 24 = 10 kHz; index i-1 */
    double spl[25], s[26], s1[26], sb[25], spl1[25], spl2[25];
    int enc[25] = {0};
    for (int i = 1; i <= 24; i++) spl[i] = isfinite(spl_in[i - 1]) ? spl_in[i - 1] : 0.0;
    /* step 1: slopes from band 4 */
    for (int i = 4; i <= 24; i++) s[i] = spl[i] - spl[i - 1];
    /* steps 2-3: a change of slope above 5 dB marks a protrusion */
    for (int i = 5; i <= 24; i++) {
        if (fabs(s[i] - s[i - 1]) <= 5) continue;
        if (s[i] > 0 && s[i] > s[i - 1]) enc[i] = 1;
        if (s[i] <= 0 && s[i - 1] > 0) enc[i - 1] = 1;
    }
    /* step 4: adjusted levels */
    for (int i = 1; i <= 24; i++) spl1[i] = spl[i];
    for (int i = 3; i <= 23; i++)
        if (enc[i]) spl1[i] = 0.5 * (spl[i - 1] + spl[i + 1]);
    if (enc[24]) spl1[24] = spl[23] + s[23];
    /* step 5: new slopes, s'(3) = s'(4), imaginary 25th band s'(25) = s'(24) */
    for (int i = 4; i <= 24; i++) s1[i] = spl1[i] - spl1[i - 1];
    s1[3] = s1[4];
    s1[25] = s1[24];
    /* step 6: three-slope average */
    for (int i = 3; i <= 23; i++) sb[i] = (s1[i] + s1[i + 1] + s1[i + 2]) / 3.0;
    /* step 7: background */
    spl2[3] = spl[3];
    for (int i = 4; i <= 24; i++) spl2[i] = spl2[i - 1] + sb[i - 1];
    /* steps 8-10 */
    double cmax = 0;
    for (int i = 3; i <= 24; i++) {
        double f = spl[i] - spl2[i], c = 0, hz = band_hz(i - 1);
        if (f < 1.5) continue;
        int mid = hz >= 500 * 0.99 && hz <= 5000 * 1.01;
        if (mid)
            c = f >= 20 ? 20.0 / 3.0 : f >= 3 ? f / 3.0 : 2.0 * f / 3.0 - 1.0;
        else
            c = f >= 20 ? 10.0 / 3.0 : f >= 3 ? f / 6.0 : f / 3.0 - 0.5;
        if (c > cmax) cmax = c;
    }
    return cmax;
}

double levels_band_sharing_db(const double *spl, int n, int km)
{
    if (km < 0 || km >= n) return 0;
    double pnl = levels_pnl(spl + (size_t)km * 24);
    if (!isfinite(pnl)) return 0;
    /* Annex 16 Vol. I App. 2 4.4.2: PNLTA = PNL(kM) + the arithmetic mean of the tone corrections of the PNLTM record
     * and the records either side of it; a tone shared by two bands at kM lowers C(kM) but not its neighbours' */
    double c = 0;
    int m = 0;
    for (int k = km - 1; k <= km + 1; k++) {
        if (k < 0 || k >= n) continue;
        c += levels_tone_correction(spl + (size_t)k * 24), m++;
    }
    double db = pnl + c / m - (pnl + levels_tone_correction(spl + (size_t)km * 24));
    return db > 0 ? db : 0;
}

int levels_epnl(const double *spl, int n, double dt, double *epnl, double *pnltm_out, double *dur_out)
{
    double pnltm = -INFINITY;
    int km = -1;
    for (int k = 0; k < n; k++) {
        double v = levels_pnl(spl + (size_t)k * 24);
        if (!isfinite(v)) continue;
        v += levels_tone_correction(spl + (size_t)k * 24);
        if (v > pnltm) pnltm = v, km = k;
    }
    if (km < 0) return -1;
    int k1 = -1, k2 = -1;
    for (int k = 0; k < n; k++) {
        double v = levels_pnl(spl + (size_t)k * 24);
        if (!isfinite(v)) continue;
        v += levels_tone_correction(spl + (size_t)k * 24);
        if (v >= pnltm - 10.0) {
            if (k1 < 0) k1 = k;
            k2 = k;
        }
    }
    double e = 0;
    for (int k = k1; k <= k2; k++) {
        double v = levels_pnl(spl + (size_t)k * 24);
        if (isfinite(v)) e += pow(10.0, (v + levels_tone_correction(spl + (size_t)k * 24)) / 10.0);
    }
    double d = 10.0 * log10(e * dt / 10.0) - pnltm;
    *epnl = pnltm + d + levels_band_sharing_db(spl, n, km);
    if (pnltm_out) *pnltm_out = pnltm;
    if (dur_out) *dur_out = d;
    return 0;
}
