/* indicial.c — Leishman-Beddoes indicial response (see indicial.h). */
#include "engine/indicial.h"
#include "engine/engine.h"

#include <math.h>
#include <stddef.h>

double indicial_wagner(double s)
{
    return 1.0 - INDICIAL_A1 * exp(-INDICIAL_B1 * s) - INDICIAL_A2 * exp(-INDICIAL_B2 * s);
}

double indicial_kussner(double s)
{
    return 1.0 - INDICIAL_G1 * exp(-INDICIAL_GB1 * s) - INDICIAL_G2 * exp(-INDICIAL_GB2 * s);
}

/* One pass of eqs. 2.40 from the lag states (x, y) before sample j0 = 0;
 * writes alpha_e if out != NULL, returns the final states. */
static void pass(int n, const double *alpha, int stride, const double *ds, double a1, double b1, double a2, double b2,
                 int periodic, double *x, double *y, double *out)
{
    double px = *x, py = *y;
    double prev = periodic ? alpha[(n - 1) * stride] : alpha[0];
    for (int j = 0; j < n; j++) {
        double a = alpha[j * stride];
        double da = a - prev;
        double step = (j == 0 && !periodic) ? 0.0 : ds[j];
        double h1 = exp(-0.5 * b1 * step), h2 = exp(-0.5 * b2 * step);
        px = px * h1 * h1 + a1 * da * h1; /* eq. 2.40a */
        py = py * h2 * h2 + a2 * da * h2; /* eq. 2.40b */
        prev = a;
        if (out) out[j * stride] = a - px - py; /* eq. 2.39 */
    }
    *x = px;
    *y = py;
}

int indicial_response(int n, const double *alpha, int stride, const double *ds, double beta2, int periodic,
                      double *alpha_e)
{
    return indicial_response_model(INDICIAL_WAGNER, n, alpha, stride, ds, beta2, periodic, alpha_e);
}

int indicial_response_model(int model, int n, const double *alpha, int stride, const double *ds, double beta2,
                            int periodic, double *alpha_e)
{
    if (model != INDICIAL_WAGNER && model != INDICIAL_KUSSNER) return ENGINE_EINVAL;
    const int g = model == INDICIAL_KUSSNER;
    const double a1 = g ? INDICIAL_G1 : INDICIAL_A1, a2 = g ? INDICIAL_G2 : INDICIAL_A2;
    const double c1 = g ? INDICIAL_GB1 : INDICIAL_B1, c2 = g ? INDICIAL_GB2 : INDICIAL_B2;
    if (n < 1 || stride < 1 || !alpha || !ds || !alpha_e || !(beta2 > 0.0 && beta2 <= 1.0)) return ENGINE_EINVAL;
    double stot = 0.0;
    for (int j = 0; j < n; j++) {
        if (!(ds[j] >= 0.0) || !isfinite(ds[j])) return ENGINE_EINVAL;
        if (j > 0 || periodic) stot += ds[j];
    }
    double b1 = c1 * beta2, b2 = c2 * beta2;
    double x = 0.0, y = 0.0;
    if (periodic) {
        /* X_end = X_start P + X_end(0): the periodic start is X_end(0) / (1 - P) */
        pass(n, alpha, stride, ds, a1, b1, a2, b2, 1, &x, &y, NULL);
        double p1 = exp(-b1 * stot), p2 = exp(-b2 * stot);
        x = (1.0 - p1) > 1e-14 ? x / (1.0 - p1) : 0.0;
        y = (1.0 - p2) > 1e-14 ? y / (1.0 - p2) : 0.0;
    }
    pass(n, alpha, stride, ds, a1, b1, a2, b2, periodic, &x, &y, alpha_e);
    return 0;
}
