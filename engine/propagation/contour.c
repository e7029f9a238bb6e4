/* contour.c — marching squares joined into closed, oriented rings (see contour.h). */
#include "engine/propagation/contour.h"
#include "engine/engine.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* the border: below every level, and so far below that an edge from a grid point to the
 * border crosses the level at the grid point itself (u = 0 or 1 in floating point) */
#define CONTOUR_PAD (-1e300)
#define CONTOUR_LOW (-1e9) /* a missing (non-finite) value */

typedef struct {
    const double *v;
    size_t stride;
    int nx, ny, NX, NY; /* the grid, and the grid with its border */
    double x0, y0, step, lev;
} grid;

/* value at bordered index (I, J): I = 0 and I = NY - 1, J = 0 and J = NX - 1 are the border */
static double val(const grid *g, int I, int J)
{
    if (I <= 0 || J <= 0 || I >= g->NY - 1 || J >= g->NX - 1) return CONTOUR_PAD;
    double x = g->v[((size_t)(I - 1) * g->nx + (J - 1)) * g->stride];
    return isfinite(x) ? x : CONTOUR_LOW;
}

/* Edges: horizontal H(I, J) from (I, J) to (I, J+1) is I NX + J; vertical V(I, J) from (I, J) to
 * (I+1, J) is NX NY + I NX + J. The crossing point of an edge, always interpolated from its
 * lower-index end (so both cells sharing the edge agree on it bit for bit). */
static void edge_point(const grid *g, long e, double *x, double *y)
{
    long hv = (long)g->NX * g->NY;
    int vert = e >= hv;
    long q = vert ? e - hv : e;
    int I = (int)(q / g->NX), J = (int)(q % g->NX);
    int I2 = vert ? I + 1 : I, J2 = vert ? J : J + 1;
    double a = val(g, I, J), b = val(g, I2, J2);
    double u = (g->lev - a) / (b - a);
    if (!(u >= 0)) u = 0;
    if (u > 1) u = 1;
    *x = g->x0 + ((J - 1) + u * (J2 - J)) * g->step;
    *y = g->y0 + ((I - 1) + u * (I2 - I)) * g->step;
}

static int inside_ring(const double *xy, int n, double px, double py)
{
    int c = 0;
    for (int k = 0, l = n - 1; k < n; l = k++) {
        double xk = xy[2 * k], yk = xy[2 * k + 1], xl = xy[2 * l], yl = xy[2 * l + 1];
        if ((yk > py) != (yl > py) && px < (xl - xk) * (py - yk) / (yl - yk) + xk) c = !c;
    }
    return c;
}

void contour_rings_free(contour_rings *r)
{
    if (!r) return;
    free(r->start), free(r->xy), free(r->area), free(r->outer);
    memset(r, 0, sizeof *r);
}

int contour_rings_level(const double *v, size_t stride, int nx, int ny, double x0, double y0, double step, double lev,
                        contour_rings *out, char *err, size_t errn)
{
    memset(out, 0, sizeof *out);
    if (!v || nx < 2 || ny < 2 || nx > 100000 || ny > 100000 || (size_t)nx * ny > 50000000u || !(step > 0) ||
        !isfinite(lev) || !isfinite(x0) || !isfinite(y0) || stride < 1)
        return engine_error(err, errn, ENGINE_EINVAL, "contour: the grid needs nx, ny >= 2, step > 0, a finite level");
    grid g = {v, stride, nx, ny, nx + 2, ny + 2, x0, y0, step, lev};
    long hv = (long)g.NX * g.NY, ne = 2 * hv;
    long *nxt = malloc((size_t)ne * sizeof *nxt);
    if (!nxt) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory (contour: %ld edges)", ne);
    for (long e = 0; e < ne; e++) nxt[e] = -1;
    long nseg = 0;
    for (int I = 0; I + 1 < g.NY; I++)
        for (int J = 0; J + 1 < g.NX; J++) {
            /* corners counter-clockwise c0 (I, J), c1 (I, J+1), c2 (I+1, J+1), c3 (I+1, J); edge k runs ck -> ck+1 */
            double c[4] = {val(&g, I, J), val(&g, I, J + 1), val(&g, I + 1, J + 1), val(&g, I + 1, J)};
            long ed[4] = {(long)I * g.NX + J, hv + (long)I * g.NX + J + 1, (long)(I + 1) * g.NX + J,
                          hv + (long)I * g.NX + J};
            int in[4], ex[2], en[2], nex = 0, nen = 0;
            for (int k = 0; k < 4; k++) in[k] = c[k] >= lev;
            for (int k = 0; k < 4; k++) {
                int k2 = (k + 1) & 3;
                if (in[k] && !in[k2]) ex[nex++] = k;
                if (!in[k] && in[k2]) en[nen++] = k;
            }
            /* a segment runs from an exit crossing to an entry crossing: the region on its left */
            if (nex == 1) {
                nxt[ed[ex[0]]] = ed[en[0]];
                nseg++;
            } else if (nex == 2) { /* saddle */
                int joined = 0.25 * (c[0] + c[1] + c[2] + c[3]) >= lev;
                for (int q = 0; q < 2; q++) nxt[ed[ex[q]]] = ed[(ex[q] + (joined ? 1 : 3)) & 3];
                nseg += 2;
            }
        }
    int cap = 16, rc = ENGINE_OK;
    out->start = malloc((size_t)(cap + 1) * sizeof *out->start);
    out->xy = malloc((size_t)(nseg > 0 ? nseg : 1) * 2 * sizeof *out->xy);
    out->area = malloc((size_t)cap * sizeof *out->area);
    if (!out->start || !out->xy || !out->area) rc = ENGINE_ENOMEM;
    long np = 0;
    if (!rc) out->start[0] = 0;
    for (long e0 = 0; !rc && e0 < ne; e0++) {
        if (nxt[e0] < 0) continue;
        if (out->nrings == cap) {
            cap *= 2;
            int *s = realloc(out->start, (size_t)(cap + 1) * sizeof *s);
            if (s) out->start = s;
            double *a = realloc(out->area, (size_t)cap * sizeof *a);
            if (a) out->area = a;
            if (!s || !a) {
                rc = ENGINE_ENOMEM;
                break;
            }
        }
        long first = np;
        double A = 0;
        for (long e = e0; e >= 0 && np < nseg;) {
            edge_point(&g, e, &out->xy[2 * np], &out->xy[2 * np + 1]);
            np++;
            long n2 = nxt[e];
            nxt[e] = -1;
            if (n2 == e0) break;
            e = n2;
        }
        for (long k = first; k < np; k++) {
            long k2 = k + 1 < np ? k + 1 : first;
            A += out->xy[2 * k] * out->xy[2 * k2 + 1] - out->xy[2 * k2] * out->xy[2 * k + 1];
        }
        out->area[out->nrings] = 0.5 * A;
        out->total += 0.5 * A;
        out->start[++out->nrings] = (int)np;
    }
    free(nxt);
    if (!rc) {
        out->outer = malloc((size_t)(out->nrings > 0 ? out->nrings : 1) * sizeof *out->outer);
        if (!out->outer) rc = ENGINE_ENOMEM;
    }
    for (int r = 0; !rc && r < out->nrings; r++) {
        if (out->area[r] > 0) {
            out->outer[r] = r;
            continue;
        }
        /* a hole: the smallest outer ring around the middle of its first segment */
        const double *p = out->xy + 2 * (size_t)out->start[r];
        double px = 0.5 * (p[0] + p[2]), py = 0.5 * (p[1] + p[3]), best = INFINITY;
        out->outer[r] = -1;
        for (int o = 0; o < out->nrings; o++)
            if (out->area[o] > 0 && out->area[o] < best &&
                inside_ring(out->xy + 2 * (size_t)out->start[o], out->start[o + 1] - out->start[o], px, py))
                best = out->area[o], out->outer[r] = o;
    }
    if (rc) {
        contour_rings_free(out);
        return engine_error(err, errn, rc, "out of memory (contour rings)");
    }
    return ENGINE_OK;
}
