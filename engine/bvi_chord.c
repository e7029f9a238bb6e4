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

void bvi_chord_source(const bvi_chord_node *nd, int np, const double *cs, const double *sn, const double *L,
                      const double *Ld, const double *D, const double *Dd, const double *const *k, double *src)
{
    const double *k1n = k[0], *k2n = k[1], *k1p = k[2], *k2q = k[3];
    const double a = -nd->dr * nd->rate * nd->wk, b = -nd->dr * nd->wk, c = nd->dr * nd->rate * nd->wk;
    const double d = nd->dr * nd->wk, toidx = np / (2.0 * M_PI);
    for (int i = 0; i < np; i++) {
        double ut = nd->r * nd->rate + nd->ut_mu * sn[i];
        if (fabs(ut) < nd->ut_min) ut = ut < 0.0 ? -nd->ut_min : nd->ut_min;
        /* azimuth shift s = rate xi / U_T and its derivative (the node's load is L(psi + s(psi))) */
        const double s = nd->rate * nd->xi / ut, sd = -s * nd->ut_mu * cs[i] / ut;
        const double u = i + s * toidx;
        const double Li = bvi_chord_interp(L, np, u), Di = bvi_chord_interp(D, np, u);
        const double Ldi = bvi_chord_interp(Ld, np, u) * (1.0 + sd), Ddi = bvi_chord_interp(Dd, np, u) * (1.0 + sd);
        src[i] = a * Ldi * k1n[i] + b * Li * k2n[i] + c * Ddi * k1p[i] + d * Di * k2q[i];
    }
}
