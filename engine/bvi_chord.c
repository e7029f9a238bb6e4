/* bvi_chord.c — chordwise distribution of the wake-induced dipole (see bvi_chord.h). */
#include "engine/bvi_chord.h"
#include "engine/engine.h"

#include <math.h>

int bvi_chord_rule(int n, double *x, double *w)
{
    if (n < 1 || n > BVI_CHORD_MAX || !x || !w) return ENGINE_EINVAL;
    /* Gauss rule of the weight sqrt((1 - x)/(1 + x)) = tan(theta / 2), x = cos theta:
     * the integral becomes int_0^pi (1 - cos theta) f dtheta, nodes the zeros of
     * W_n(cos theta) = sin((n + 1/2) theta) / sin(theta / 2). */
    for (int k = 1; k <= n; k++) {
        const double th = 2.0 * M_PI * k / (2.0 * n + 1.0);
        x[k - 1] = cos(th);
        w[k - 1] = 2.0 / (2.0 * n + 1.0) * (1.0 - cos(th)); /* (2 pi / (2n+1))(1 - x_k) / pi */
    }
    return 0;
}

double bvi_chord_xi(double x, double chord) { return -0.5 * chord * (x + 0.5); }

double bvi_chord_interp(const double *f, int np, double u)
{
    const double fl = floor(u), t = u - fl;
    long i0 = (long)fl % np;
    i0 += i0 < 0 ? np : 0;
    const long im = i0 == 0 ? np - 1 : i0 - 1, i1 = i0 + 1 == np ? 0 : i0 + 1, i2 = i1 + 1 == np ? 0 : i1 + 1;
    const double wm = -t * (t - 1.0) * (t - 2.0) / 6.0, w0 = (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0;
    const double w1 = -(t + 1.0) * t * (t - 2.0) / 2.0, w2 = (t + 1.0) * t * (t - 1.0) / 6.0;
    return wm * f[im] + w0 * f[i0] + w1 * f[i1] + w2 * f[i2];
}

void bvi_chord_loads(const bvi_chord_node *nd, int np, const double *cs, const double *sn, const double *in,
                     double *out)
{
    const double *L = in, *Ld = in + np, *D = in + 2 * np, *Dd = in + 3 * np;
    const double toidx = np / (2.0 * M_PI), wk = nd->wk;
    for (int i = 0; i < np; i++) {
        double ut = nd->r * nd->rate + nd->ut_mu * sn[i];
        if (fabs(ut) < nd->ut_min) ut = ut < 0.0 ? -nd->ut_min : nd->ut_min;
        /* azimuth shift s = rate xi / U_T and its derivative (the node's load is L(psi + s(psi))) */
        const double s = nd->rate * nd->xi / ut, sd = -s * nd->ut_mu * cs[i] / ut;
        const double u = i + s * toidx, dd = wk * (1.0 + sd);
        out[i] = wk * bvi_chord_interp(L, np, u);
        out[np + i] = dd * bvi_chord_interp(Ld, np, u);
        out[2 * np + i] = wk * bvi_chord_interp(D, np, u);
        out[3 * np + i] = dd * bvi_chord_interp(Dd, np, u);
    }
}
