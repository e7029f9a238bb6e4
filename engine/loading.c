/*
 * loading.c — Fourier series of eq. 2.22 on the source azimuth grid.
 */
#include "engine/loading.h"

#include <math.h>

void loading_tables(int n, double *cn, double *sn)
{
    for (int h = 1; h <= EFFECTS_HARMONICS; h++)
        for (int i = 0; i < n; i++) {
            double a = 2.0 * M_PI * (double)((long)h * i % n) / n;
            cn[(h - 1) * n + i] = cos(a);
            sn[(h - 1) * n + i] = sin(a);
        }
}

void loading_series(const double *c, int n, const double *cn, const double *sn, double *f, double *fd)
{
    for (int i = 0; i < n; i++) {
        f[i] = c[0];
        fd[i] = 0.0;
    }
    for (int h = 1; h <= EFFECTS_HARMONICS; h++) {
        double a = c[2 * h - 1], b = c[2 * h];
        if (a == 0.0 && b == 0.0) continue;
        const double *ch = cn + (h - 1) * n, *sh = sn + (h - 1) * n;
        for (int i = 0; i < n; i++) {
            f[i] += a * ch[i] + b * sh[i];
            fd[i] += h * (b * ch[i] - a * sh[i]);
        }
    }
}

void loading_basis(int j, int n, const double *cn, const double *sn, double *f, double *fd)
{
    double c[LOADING_NHALF] = {0};
    c[j] = 1.0;
    loading_series(c, n, cn, sn, f, fd);
}
