/* bands.c — one-third-octave bands (IEC 61260-1, base 10) and ISO 9613-1
 * atmospheric absorption. */
#include "engine/signal/bands.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stddef.h>

/* IEC 61260-1 Annex E / ISO 266 preferred frequencies, 10 Hz - 10 kHz. */
static const double nominal_hz[BANDS_N] = {10,   12.5, 16,   20,   25,   31.5, 40,   50,   63,   80,   100,
                                           125,  160,  200,  250,  315,  400,  500,  630,  800,  1000, 1250,
                                           1600, 2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000};

double bands_nominal_hz(int k) { return k >= 0 && k < BANDS_N ? nominal_hz[k] : NAN; }

double bands_center_hz(int k) { return k >= 0 && k < BANDS_N ? 1000.0 * pow(10.0, (k - 20) / 10.0) : NAN; }

void bands_edges(int k, double *lo_hz, double *hi_hz)
{
    /* fm G^(-1/2b) and fm G^(1/2b), G = 10^(3/10), b = 3: the edges sit at
     * half-integer band numbers, each computed once so that band k's upper
     * edge is bit for bit band k + 1's lower one. */
    if (lo_hz) *lo_hz = 1000.0 * pow(10.0, (k - 20.5) / 10.0);
    if (hi_hz) *hi_hz = 1000.0 * pow(10.0, (k - 19.5) / 10.0);
}

int bands_index(double f_hz)
{
    if (!(f_hz > 0) || !isfinite(f_hz)) return -1;
    /* fractional band number from 10 Hz's lower edge: x = 10 lg(f / 1000) + 20 + 1/2 */
    int k = (int)floor(10.0 * log10(f_hz / 1000.0) + 20.5);
    /* floor() near an edge may be off by one ulp: settle it on the edges themselves */
    for (int step = 0; step < 2; step++) {
        double lo, hi;
        bands_edges(k, &lo, &hi);
        if (f_hz < lo)
            k--;
        else if (f_hz >= hi)
            k++;
    }
    return k >= 0 && k < BANDS_N ? k : -1;
}

int bands_from_harmonics(const double *amp_pa, int nharm, double f1_hz, int last_is_nyquist, double *ms_pa2,
                         double *outside_pa2)
{
    if (!amp_pa || !ms_pa2 || nharm < 0 || !(f1_hz > 0)) return -1;
    double out = 0;
    for (int k = 0; k < BANDS_N; k++) ms_pa2[k] = 0;
    for (int n = 1; n < nharm; n++) {
        double a = amp_pa[n];
        double ms = (last_is_nyquist && n == nharm - 1) ? a * a : 0.5 * a * a;
        int k = bands_index(n * f1_hz);
        if (k >= 0)
            ms_pa2[k] += ms;
        else
            out += ms;
    }
    if (outside_pa2) *outside_pa2 = out;
    return 0;
}

double bands_level_db(double ms_pa2)
{
    return ms_pa2 > 0 ? 10.0 * log10(ms_pa2 / (UNITS_PREF_PA * UNITS_PREF_PA)) : -INFINITY;
}

double bands_sum_db(const double *level_db, int n)
{
    double e = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(level_db[i])) e += pow(10.0, level_db[i] / 10.0);
    return e > 0 ? 10.0 * log10(e) : -INFINITY;
}

double bands_absorption_db_m(double f, double t_k, double rh_pct, double p_pa)
{
    if (!(f > 0) || !(t_k > 0) || !(rh_pct >= 0) || !(p_pa > 0)) return NAN;
    const double pr = 101325.0, t0 = 293.15, t01 = 273.16; /* reference pressure, temperature, triple point */
    double pa = p_pa / pr, tr = t_k / t0;
    /* Annex B: saturation vapour pressure psat / pr = 10^C; eq. (B.1) molar concentration h in % */
    double c = -6.8346 * pow(t01 / t_k, 1.261) + 4.6151;
    double h = rh_pct * pow(10.0, c) / pa;
    /* eqs. (3), (4): relaxation frequencies of oxygen and nitrogen, Hz */
    double fro = pa * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h));
    double frn = pa / sqrt(tr) * (9.0 + 280.0 * h * exp(-4.170 * (pow(tr, -1.0 / 3.0) - 1.0)));
    /* eq. (5): classical + rotational term, then the two vibrational relaxations */
    double a = 1.84e-11 / pa * sqrt(tr) + pow(tr, -2.5) * (0.01275 * exp(-2239.1 / t_k) / (fro + f * f / fro) +
                                                           0.1068 * exp(-3352.0 / t_k) / (frn + f * f / frn));
    return 8.686 * f * f * a;
}

double bands_move_db(double level_r0_db, double r0_m, double r_m, double alpha_db_m)
{
    return level_r0_db + 20.0 * log10(r0_m / r_m) - alpha_db_m * (r_m - r0_m);
}
