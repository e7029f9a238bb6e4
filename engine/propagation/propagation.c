/* propagation.c — absorption, ground, Doppler and spreading (see propagation.h). */
#include "engine/propagation/propagation.h"
#include "engine/signal/bands.h"

#include <math.h>

int propagation_air_init(propagation_air *a, double t_k, double rh_pct, double p_pa)
{
    if (!(t_k > 0) || !(rh_pct >= 0) || !(p_pa > 0) || !isfinite(t_k) || !isfinite(rh_pct) || !isfinite(p_pa))
        return -1;
    /* the same constants as bands_absorption_db_m (ISO 9613-1 eqs. 3-5, Annex B), factored */
    const double pr = 101325.0, t0 = 293.15, t01 = 273.16;
    double pa = p_pa / pr, tr = t_k / t0;
    double c = -6.8346 * pow(t01 / t_k, 1.261) + 4.6151;
    double h = rh_pct * pow(10.0, c) / pa;
    a->t_k = t_k, a->rh_pct = rh_pct, a->p_pa = p_pa;
    a->fro_hz = pa * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h));
    a->frn_hz = pa / sqrt(tr) * (9.0 + 280.0 * h * exp(-4.170 * (pow(tr, -1.0 / 3.0) - 1.0)));
    a->c0 = 8.686 * 1.84e-11 / pa * sqrt(tr);
    a->co = 8.686 * pow(tr, -2.5) * 0.01275 * exp(-2239.1 / t_k);
    a->cn = 8.686 * pow(tr, -2.5) * 0.1068 * exp(-3352.0 / t_k);
    return 0;
}

double propagation_alpha_db_m(const propagation_air *a, double f)
{
    double f2 = f * f;
    return f2 * (a->c0 + a->co / (a->fro_hz + f2 / a->fro_hz) + a->cn / (a->frn_hz + f2 / a->frn_hz));
}

double complex propagation_delany_bazley(double f_hz, double sigma, double rho)
{
    if (!(sigma < INFINITY)) return INFINITY;
    double x = rho * f_hz / sigma;
    return 1.0 + 0.0571 * pow(x, -0.754) + I * 0.087 * pow(x, -0.732);
}

/* Humlicek (1982) w4: W(z) for Im z >= 0, four regions of rational approximations. */
static double complex humlicek(double complex z)
{
    double x = creal(z), y = cimag(z);
    double complex t = y - I * x, u, w;
    double s = fabs(x) + y;
    if (s >= 15.0) {
        w = t * 0.5641896 / (0.5 + t * t);
    } else if (s >= 5.5) {
        u = t * t;
        w = t * (1.410474 + u * 0.5641896) / (0.75 + u * (3.0 + u));
    } else if (y >= 0.195 * fabs(x) - 0.176) {
        w = (16.4955 + t * (20.20933 + t * (11.96482 + t * (3.778987 + t * 0.5642236)))) /
            (16.4955 + t * (38.82363 + t * (39.27121 + t * (21.69274 + t * (6.699398 + t)))));
    } else {
        u = t * t;
        w = cexp(u) -
            t *
                (36183.31 -
                 u * (3321.9905 - u * (1540.787 - u * (219.0313 - u * (35.76683 - u * (1.320522 - u * 0.56419)))))) /
                (32066.6 -
                 u * (24322.84 -
                      u * (9022.228 - u * (2186.181 - u * (364.2191 - u * (61.57037 - u * (1.841439 - u)))))));
    }
    return w;
}

double complex propagation_faddeeva(double complex z)
{
    if (cimag(z) >= 0) return humlicek(z);
    /* W(-z) = 2 exp(-z^2) - W(z): reflect into the upper half plane */
    return 2.0 * cexp(-z * z) - humlicek(-z);
}

double complex propagation_plane_reflection(double complex z, double psi)
{
    if (isinf(creal(z)) || isinf(cimag(z))) return 1.0;
    double s = sin(psi);
    return (z * s - 1.0) / (z * s + 1.0);
}

double complex propagation_spherical_reflection(double complex z, double k, double r2, double psi)
{
    if (isinf(creal(z)) || isinf(cimag(z))) return 1.0;
    double complex rp = propagation_plane_reflection(z, psi);
    double complex a = sin(psi) + 1.0 / z;
    /* w = (1 + i)/2 sqrt(k r2) (sin psi + 1/Z), Chien-Soroka's numerical distance (no sign choice: where
     * Im w < 0, the surface wave of a reactive ground, W comes from the reflection formula) */
    double complex w = csqrt(0.5 * I * k * r2) * a;
    double complex f = 1.0 + I * sqrt(M_PI) * w * propagation_faddeeva(w);
    return rp + (1.0 - rp) * f;
}

double propagation_ground_factor(double complex q, double r1, double r2, double f_lo, double f_hi, double c)
{
    double a = cabs(q) * (r2 > 0 ? r1 / r2 : 1.0), phi = carg(q), dr = r2 - r1;
    double klo = 2 * M_PI * f_lo / c, khi = 2 * M_PI * f_hi / c, x = (khi - klo) * dr, mean;
    if (fabs(x) < 1e-6) /* coherent across the band */
        mean = cos(0.5 * (klo + khi) * dr + phi);
    else
        mean = (sin(khi * dr + phi) - sin(klo * dr + phi)) / x;
    double g = 1.0 + a * a + 2.0 * a * mean;
    return g > 0 ? g : 0;
}

double propagation_doppler(double mach_r) { return 1.0 / (1.0 - mach_r); }

double propagation_spreading(double r_ref, double r) { return (r_ref / r) * (r_ref / r); }
