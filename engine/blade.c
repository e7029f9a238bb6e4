/*
 * blade.c — blade discretisation (see blade.h for the choices).
 */
#include "engine/blade.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* NACA four-digit symmetric section: half thickness = 5 t (0.2969 sqrt x
 * - 0.1260 x - 0.3516 x^2 + 0.2843 x^3 - 0.1015 x^4). */
double blade_naca_thickness(double x)
{
    return 10.0 * (0.2969 * sqrt(x) - 0.1260 * x - 0.3516 * x * x + 0.2843 * x * x * x - 0.1015 * x * x * x * x);
}

double blade_naca_area(double x)
{
    double x2 = x * x;
    return 10.0 * (0.2969 * 2.0 / 3.0 * x * sqrt(x) - 0.063 * x2 - 0.1172 * x2 * x + 0.071075 * x2 * x2 -
                   0.0203 * x2 * x2 * x);
}

double blade_naca_moment(double x)
{
    double x2 = x * x;
    return 10.0 * (0.2969 * 0.4 * x2 * sqrt(x) - 0.042 * x2 * x - 0.0879 * x2 * x2 + 0.05686 * x2 * x2 * x -
                   0.1015 / 6.0 * x2 * x2 * x2);
}

static int alloc_arrays(blade_geometry *g, int ns, int nc)
{
    memset(g, 0, sizeof *g);
    g->ns = ns;
    g->nc = nc;
    double *a = calloc((size_t)ns * 6 + (size_t)ns * nc * 3, sizeof *a);
    if (!a) return -1;
    g->r = a;
    g->dr = a + ns;
    g->chord = a + 2 * ns;
    g->pitch = a + 3 * ns;
    g->area = a + 4 * ns;
    g->load_w = a + 5 * ns;
    g->cell_xi = a + 6 * ns;
    g->cell_zeta = g->cell_xi + (size_t)ns * nc;
    g->cell_vol = g->cell_zeta + (size_t)ns * nc;
    return 0;
}

/* Triangular load weight (zero at the hub, peak at the tip), normalised
 * discretely so the strips carry exactly the unit force. */
static void load_weights(blade_geometry *g)
{
    double sum = 0.0;
    for (int s = 0; s < g->ns; s++) sum += g->r[s] * g->dr[s];
    for (int s = 0; s < g->ns; s++) g->load_w[s] = sum > 0.0 ? g->r[s] / sum : 0.0;
}

/* Chordwise cells of section s: volumes sum to the section area times dr. */
static void chord_cells(blade_geometry *g, int s)
{
    const int nc = g->nc;
    const double c = g->chord[s], total = blade_naca_area(1.0);
    const double cp = cos(g->pitch[s]), sp = sin(g->pitch[s]);
    for (int k = 0; k < nc; k++) {
        double xa = 0.5 * (1.0 - cos(M_PI * k / nc)), xb = 0.5 * (1.0 - cos(M_PI * (k + 1) / nc));
        double a = blade_naca_area(xb) - blade_naca_area(xa);
        double xc = (blade_naca_moment(xb) - blade_naca_moment(xa)) / a;
        double xi = c * (0.25 - xc); /* from the quarter chord, + toward the leading edge */
        g->cell_xi[s * nc + k] = xi * cp;
        g->cell_zeta[s * nc + k] = xi * sp;
        g->cell_vol[s * nc + k] = g->area[s] * g->dr[s] * a / total;
    }
}

int blade_build_uniform(blade_geometry *g, int ns, int nc, double rc, double c, double tc,
                        double twist_per_r)
{
    if (alloc_arrays(g, ns, nc)) return -1;
    g->root = rc;
    g->tip = 1.0;
    for (int s = 0; s < ns; s++) {
        double s0 = (double)s / ns, s1 = (double)(s + 1) / ns;
        double ra = rc + (1.0 - rc) * 0.5 * (s0 + sin(0.5 * M_PI * s0));
        double rb = rc + (1.0 - rc) * 0.5 * (s1 + sin(0.5 * M_PI * s1));
        g->r[s] = 0.5 * (ra + rb);
        g->dr[s] = rb - ra;
        g->chord[s] = c;
        g->pitch[s] = twist_per_r * (g->r[s] - 0.75);
        g->area[s] = blade_naca_area(1.0) * tc * c * c;
    }
    load_weights(g);
    for (int s = 0; s < ns; s++) chord_cells(g, s);
    return 0;
}

int blade_build_sections(blade_geometry *g, int ns, int nc, const double *r, const double *dr,
                         const double *chord, const double *pitch, const double *area)
{
    if (alloc_arrays(g, ns, nc)) return -1;
    g->root = r[0] - 0.5 * dr[0];
    g->tip = r[ns - 1] + 0.5 * dr[ns - 1];
    for (int s = 0; s < ns; s++) {
        g->r[s] = r[s];
        g->dr[s] = dr[s];
        g->chord[s] = chord[s];
        g->pitch[s] = pitch[s];
        g->area[s] = area[s];
    }
    load_weights(g);
    for (int s = 0; s < ns; s++) chord_cells(g, s);
    return 0;
}

void blade_scale(blade_geometry *g, double k)
{
    const int n = g->ns, m = g->ns * g->nc;
    g->root *= k;
    g->tip *= k;
    for (int s = 0; s < n; s++) {
        g->r[s] *= k;
        g->dr[s] *= k;
        g->chord[s] *= k;
        g->area[s] *= k * k;
        g->load_w[s] /= k; /* w = r / sum(r dr): keeps sum load_w dr = 1 */
    }
    for (int i = 0; i < m; i++) {
        g->cell_xi[i] *= k;
        g->cell_zeta[i] *= k;
        g->cell_vol[i] *= k * k * k;
    }
}

void blade_free(blade_geometry *g)
{
    if (g) free(g->r);
    if (g) memset(g, 0, sizeof *g);
}
