/*
 * blade.c — blade discretisation (see blade.h for the choices).
 */
#include "engine/blade.h"
#include "engine/engine.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_integration.h>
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
    if (!a) return ENGINE_ENOMEM;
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

/* Gauss quadrature on [0, 1] with the NACA 00xx thickness as weight
 * function: nodes x[k], weights w[k] (sum w = blade_naca_area(1)). The
 * measure is polynomial in u = sqrt(x), so a 64-point Gauss-Legendre rule in
 * u represents it exactly; the Stieltjes procedure gives the three-term
 * recurrence, the Jacobi matrix's eigen-decomposition (Golub-Welsch) the
 * rule. A point source at each node carrying the weight's share of the
 * section volume integrates the chordwise distribution of monopoles exactly
 * for a smooth (chord-compact per node) field; see test_thickness.c. */
int blade_naca_gauss(int nc, double *x, double *w)
{
    enum { NQ = 64, MAXN = 64 };
    if (nc < 1 || nc > MAXN) return ENGINE_EINVAL;
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(NQ);
    if (!t) return ENGINE_ENOMEM;
    double xq[NQ], wq[NQ], p0[NQ], p1[NQ], alpha[MAXN], beta[MAXN];
    for (int i = 0; i < NQ; i++) {
        double u, wu;
        gsl_integration_glfixed_point(0.0, 1.0, (size_t)i, &u, &wu, t);
        xq[i] = u * u;
        wq[i] = wu * 2.0 * u * blade_naca_thickness(u * u);
        p0[i] = 0.0;
        p1[i] = 1.0;
    }
    gsl_integration_glfixed_table_free(t);
    double norm_prev = 1.0, mu0 = 0.0;
    for (int k = 0; k < nc; k++) {
        double nrm = 0.0, xn = 0.0;
        for (int i = 0; i < NQ; i++) {
            nrm += wq[i] * p1[i] * p1[i];
            xn += wq[i] * xq[i] * p1[i] * p1[i];
        }
        if (k == 0) mu0 = nrm;
        alpha[k] = xn / nrm;
        beta[k] = k ? nrm / norm_prev : 0.0;
        norm_prev = nrm;
        for (int i = 0; i < NQ; i++) {
            double pn = (xq[i] - alpha[k]) * p1[i] - (k ? beta[k] : 0.0) * p0[i];
            p0[i] = p1[i];
            p1[i] = pn;
        }
    }
    gsl_matrix *J = gsl_matrix_calloc((size_t)nc, (size_t)nc), *V = gsl_matrix_alloc((size_t)nc, (size_t)nc);
    gsl_vector *ev = gsl_vector_alloc((size_t)nc);
    gsl_eigen_symmv_workspace *e = gsl_eigen_symmv_alloc((size_t)nc);
    int rc = ENGINE_ENOMEM;
    if (J && V && ev && e) {
        for (int k = 0; k < nc; k++) {
            gsl_matrix_set(J, (size_t)k, (size_t)k, alpha[k]);
            if (k + 1 < nc) {
                gsl_matrix_set(J, (size_t)k, (size_t)k + 1, sqrt(beta[k + 1]));
                gsl_matrix_set(J, (size_t)k + 1, (size_t)k, sqrt(beta[k + 1]));
            }
        }
        rc = gsl_eigen_symmv(J, ev, V, e) ? ENGINE_ENOCONV : ENGINE_OK;
        gsl_eigen_symmv_sort(ev, V, GSL_EIGEN_SORT_VAL_ASC);
        for (int k = 0; rc == 0 && k < nc; k++) {
            double v0 = gsl_matrix_get(V, 0, (size_t)k);
            x[k] = gsl_vector_get(ev, (size_t)k);
            w[k] = mu0 * v0 * v0;
        }
    }
    gsl_eigen_symmv_free(e);
    gsl_vector_free(ev);
    gsl_matrix_free(V);
    gsl_matrix_free(J);
    return rc;
}

/* Chordwise sources of section s at the thickness-weighted Gauss nodes:
 * volumes sum to the section area times dr. */
static void chord_cells(blade_geometry *g, int s, const double *xg, const double *wg)
{
    const int nc = g->nc;
    const double c = g->chord[s], total = blade_naca_area(1.0);
    const double cp = cos(g->pitch[s]), sp = sin(g->pitch[s]);
    for (int k = 0; k < nc; k++) {
        double xi = c * (0.25 - xg[k]); /* from the quarter chord, + toward the leading edge */
        g->cell_xi[s * nc + k] = xi * cp;
        g->cell_zeta[s * nc + k] = xi * sp;
        g->cell_vol[s * nc + k] = g->area[s] * g->dr[s] * wg[k] / total;
    }
}

static int all_cells(blade_geometry *g)
{
    double xg[64], wg[64];
    int rc = blade_naca_gauss(g->nc, xg, wg);
    if (rc) return rc;
    for (int s = 0; s < g->ns; s++) chord_cells(g, s, xg, wg);
    return 0;
}

int blade_build_uniform(blade_geometry *g, int ns, int nc, double rc, double c, double tc, double twist_per_r)
{
    int st = alloc_arrays(g, ns, nc);
    if (st) return st;
    g->root = rc;
    g->tip = 1.0;
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc((size_t)ns);
    if (!t) {
        blade_free(g);
        return ENGINE_ENOMEM;
    }
    for (int s = 0; s < ns; s++) {
        double r, w;
        gsl_integration_glfixed_point(rc, 1.0, (size_t)s, &r, &w, t);
        g->r[s] = r;
        g->dr[s] = w; /* quadrature weight: the strip's width */
        g->chord[s] = c;
        g->pitch[s] = twist_per_r * (g->r[s] - 0.75);
        g->area[s] = blade_naca_area(1.0) * tc * c * c;
    }
    gsl_integration_glfixed_table_free(t);
    load_weights(g);
    if ((st = all_cells(g)) != 0) {
        blade_free(g);
        return st;
    }
    return 0;
}

int blade_build_sections(blade_geometry *g, int ns, int nc, const double *r, const double *dr, const double *chord,
                         const double *pitch, const double *area)
{
    int rc = alloc_arrays(g, ns, nc);
    if (rc) return rc;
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
    if ((rc = all_cells(g)) != 0) {
        blade_free(g);
        return rc;
    }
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
