/* conventional.c — RNM-style energy interpolation of hemisphere levels
 * (seed §5.2). See conventional.h. */
#include "engine/estim/conventional.h"
#include "engine/engine.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cmp_idx(const void *a, const void *b, void *ud)
{
    const double *s = ud;
    double x = s[*(const int *)a], y = s[*(const int *)b];
    return x < y ? -1 : x > y;
}

int conventional_interpolate(const double *s, const double *levels_db, int m, int ndir, double s_q, double *out_db,
                             int *extrapolated, char *err, size_t n)
{
    if (m < 1 || m > CONVENTIONAL_MAX_CONDITIONS)
        return engine_error(err, n, m < 1 ? ENGINE_EINVAL : ENGINE_ELIMIT, "need 1 to 256 measured conditions");
    if (ndir < 1) return engine_error(err, n, ENGINE_EINVAL, "need at least one direction");
    if (!isfinite(s_q)) return engine_error(err, n, ENGINE_EINVAL, "the target parameter is not finite");
    for (int k = 0; k < m; k++)
        if (!isfinite(s[k]))
            return engine_error(err, n, ENGINE_EINVAL, "a measured condition's parameter is not finite");
    for (size_t i = 0; i < (size_t)m * ndir; i++)
        if (!isfinite(levels_db[i])) return engine_error(err, n, ENGINE_EINVAL, "a measured level is not finite");
    int *ord = malloc(sizeof(int) * (size_t)m);
    double *us = malloc(sizeof(double) * (size_t)m), *e = malloc(sizeof(double) * (size_t)m * ndir);
    if (!ord || !us || !e) {
        free(ord), free(us), free(e);
        return engine_error(err, n, ENGINE_ENOMEM, "out of memory");
    }
    for (int k = 0; k < m; k++) ord[k] = k;
    qsort_r(ord, (size_t)m, sizeof(int), cmp_idx, (void *)s);
    /* distinct parameter values, energies averaged over duplicates */
    int u = 0;
    for (int k = 0; k < m; k++) {
        const double *l = levels_db + (size_t)ord[k] * ndir;
        int dup = u > 0 && fabs(s[ord[k]] - us[u - 1]) <= 1e-12 * fmax(1.0, fabs(us[u - 1]));
        int cnt = 1;
        if (dup) {
            for (int j = k - 1; j >= 0 && fabs(s[ord[j]] - us[u - 1]) <= 1e-12 * fmax(1.0, fabs(us[u - 1])); j--) cnt++;
            for (int d = 0; d < ndir; d++)
                e[(size_t)(u - 1) * ndir + d] += (pow(10, l[d] / 10) - e[(size_t)(u - 1) * ndir + d]) / cnt;
        } else {
            us[u] = s[ord[k]];
            for (int d = 0; d < ndir; d++) e[(size_t)u * ndir + d] = pow(10, l[d] / 10);
            u++;
        }
    }
    if (extrapolated) *extrapolated = s_q < us[0] || s_q > us[u - 1];
    if (u == 1) {
        for (int d = 0; d < ndir; d++) out_db[d] = 10 * log10(e[d]);
    } else {
        int a = 0;
        while (a < u - 2 && s_q > us[a + 1]) a++;
        double t = (s_q - us[a]) / (us[a + 1] - us[a]);
        for (int d = 0; d < ndir; d++) {
            double ea = e[(size_t)a * ndir + d], eb = e[(size_t)(a + 1) * ndir + d];
            double p2 = ea + t * (eb - ea), floor = CONVENTIONAL_FLOOR * fmin(ea, eb);
            out_db[d] = 10 * log10(p2 > floor ? p2 : floor);
        }
    }
    free(ord), free(us), free(e);
    return 0;
}
