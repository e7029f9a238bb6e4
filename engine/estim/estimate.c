/* estimate.c — nearest, Delaunay-linear, multiquadric RBF and Bayesian-
 * regularised neural-network estimators (seed §3.3). See estimate.h. */
#include "engine/estim/estimate.h"
#include "engine/engine.h"
#include "engine/rng.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <libqhull_r/qhull_ra.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOO_MAX_BRUTE 400 /* brute-force LOO refits above this many points are skipped (NaN) */

typedef struct {
    int h1, h2, nw;
    double *w; /* [nw]: W1 [h1][d+1], W2 [h2][h1+1], W3 [h2+1] */
    double gamma, alpha, beta;
} nn_net;

struct estimate_model {
    estimate_method method;
    int n, dim, nout, d;
    estimate_options opt;
    double *x, *y; /* [n][dim], [n][nout] copies */
    double center[ESTIMATE_MAX_DIM], scale[ESTIMATE_MAX_DIM];
    double mean[ESTIMATE_MAX_DIM];                     /* of the normalised points */
    double basis[ESTIMATE_MAX_DIM * ESTIMATE_MAX_DIM]; /* d orthonormal rows of dim */
    double *z;                                         /* [n][d] subspace coordinates */
    double *ymean;                                     /* [nout] */
    /* hull: d = 1 interval, d >= 2 simplices */
    double zmin, zmax;
    int nsimp;
    int *simp;    /* [nsimp][d + 1] point indices */
    double *sinv; /* [nsimp][d][d] inverse edge matrices */
    int *order;   /* d = 1: point indices sorted by z */
    /* rbf */
    double eps;
    double *rbf; /* [nout][n + d + 1] */
    /* neural */
    nn_net *nets;                 /* [nout] (w NULL: constant output) */
    double *ylo, *yhalf;          /* [nout] output scaling to [-1, 1] */
    double *loo;                  /* [n][nout] or NULL */
    unsigned char *hold;          /* [nout]: held outside the hull */
    double *ext_trend, *ext_hold; /* [nout] AUTO's RMS errors at the left-out vertices, or NULL */
    int n_validated;              /* vertices AUTO was tested on */
    int n_input;                  /* points given (before merging) */
    int *merged;                  /* [n_input]: merged index of each input point */
};

static const char *const method_names[ESTIMATE_NMETHODS] = {"nearest", "linear", "rbf", "neural"};

const char *estimate_method_name(estimate_method m)
{
    return m >= 0 && m < ESTIMATE_NMETHODS ? method_names[m] : "unknown";
}

int estimate_method_find(const char *name)
{
    for (int i = 0; name && i < ESTIMATE_NMETHODS; i++)
        if (strcmp(name, method_names[i]) == 0) return i;
    return -1;
}

static const char *const extrap_names[ESTIMATE_NEXTRAP] = {"trend", "hold", "auto"};

const char *estimate_extrap_name(estimate_extrap e)
{
    return e >= 0 && e < ESTIMATE_NEXTRAP ? extrap_names[e] : "unknown";
}

int estimate_extrap_find(const char *name)
{
    for (int i = 0; name && i < ESTIMATE_NEXTRAP; i++)
        if (strcmp(name, extrap_names[i]) == 0) return i;
    return -1;
}

void estimate_options_default(estimate_options *o)
{
    memset(o, 0, sizeof *o);
    o->nn_hidden1 = 8;
    o->nn_hidden2 = 8;
    o->nn_restarts = 3;
    o->nn_epochs = 300;
    o->nn_seed = 20100601ul;
}

void estimate_free(estimate_model *m)
{
    if (!m) return;
    if (m->nets)
        for (int k = 0; k < m->nout; k++) free(m->nets[k].w);
    free(m->nets);
    free(m->x);
    free(m->y);
    free(m->z);
    free(m->ymean);
    free(m->simp);
    free(m->sinv);
    free(m->order);
    free(m->rbf);
    free(m->ylo);
    free(m->yhalf);
    free(m->loo);
    free(m->merged);
    free(m->hold);
    free(m->ext_trend);
    free(m->ext_hold);
    free(m);
}

/* ---------------------------------------------------------------- geometry */

static double dist2(const double *a, const double *b, int d)
{
    double s = 0;
    for (int k = 0; k < d; k++) s += (a[k] - b[k]) * (a[k] - b[k]);
    return s;
}

/* Normalised coordinates of x (dim) into u (dim). */
static void normalise(const estimate_model *m, const double *x, double *u)
{
    for (int j = 0; j < m->dim; j++) u[j] = (x[j] - m->center[j]) / m->scale[j];
}

/* Subspace coordinates z (d) of x; returns the distance off the subspace. */
static double project(const estimate_model *m, const double *x, double *z)
{
    double u[ESTIMATE_MAX_DIM];
    normalise(m, x, u);
    for (int j = 0; j < m->dim; j++) u[j] -= m->mean[j];
    for (int k = 0; k < m->d; k++) {
        double s = 0;
        for (int j = 0; j < m->dim; j++) s += m->basis[k * m->dim + j] * u[j];
        z[k] = s;
    }
    double off = 0;
    for (int j = 0; j < m->dim; j++) {
        double r = u[j];
        for (int k = 0; k < m->d; k++) r -= m->basis[k * m->dim + j] * z[k];
        off += r * r;
    }
    return sqrt(off);
}

static void set_scaling(estimate_model *m)
{
    for (int j = 0; j < m->dim; j++) {
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < m->n; i++) {
            double v = m->x[i * m->dim + j];
            lo = v < lo ? v : lo;
            hi = v > hi ? v : hi;
        }
        m->center[j] = 0.5 * (lo + hi);
        double half = 0.5 * (hi - lo);
        /* zero spread (to rounding): centre only, the SVD sees no variance there */
        m->scale[j] = half > 1e-12 * fmax(1.0, fabs(m->center[j])) ? half : 1.0;
    }
}

/* The affine hull by SVD of the centred normalised points (padded to a
 * square-or-tall matrix for GSL). */
static int set_subspace(estimate_model *m, char *err, size_t errn)
{
    int rows = m->n > m->dim ? m->n : m->dim, dim = m->dim;
    gsl_matrix *a = gsl_matrix_calloc((size_t)rows, (size_t)dim);
    gsl_matrix *v = gsl_matrix_alloc((size_t)dim, (size_t)dim);
    gsl_vector *s = gsl_vector_alloc((size_t)dim);
    m->z = calloc((size_t)m->n * (size_t)(dim > 0 ? dim : 1), sizeof(double));
    if (!a || !v || !s || !m->z) {
        gsl_matrix_free(a), gsl_matrix_free(v), gsl_vector_free(s);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    }
    double u[ESTIMATE_MAX_DIM];
    memset(m->mean, 0, sizeof m->mean);
    for (int i = 0; i < m->n; i++) {
        normalise(m, m->x + (size_t)i * dim, u);
        for (int j = 0; j < dim; j++) m->mean[j] += u[j] / m->n;
    }
    for (int i = 0; i < m->n; i++) {
        normalise(m, m->x + (size_t)i * dim, u);
        for (int j = 0; j < dim; j++) gsl_matrix_set(a, (size_t)i, (size_t)j, u[j] - m->mean[j]);
    }
    int rc = gsl_linalg_SV_decomp_jacobi(a, v, s);
    if (rc == GSL_SUCCESS) {
        double smax = gsl_vector_max(s);
        m->d = 0;
        /* singular values come sorted, largest first */
        for (int k = 0; k < dim; k++)
            if (gsl_vector_get(s, (size_t)k) > ESTIMATE_RANK_TOL * smax && smax > 1e-300) m->d = k + 1;
        for (int k = 0; k < m->d; k++)
            for (int j = 0; j < dim; j++) m->basis[k * dim + j] = gsl_matrix_get(v, (size_t)j, (size_t)k);
        for (int i = 0; i < m->n; i++) project(m, m->x + (size_t)i * dim, m->z + (size_t)i * m->d);
    }
    gsl_matrix_free(a), gsl_matrix_free(v), gsl_vector_free(s);
    return rc == GSL_SUCCESS
               ? 0
               : engine_error(err, errn, ENGINE_ENOCONV, "SVD of the points failed: %s", gsl_strerror(rc));
}

/* Delaunay simplices of the subspace coordinates by qhull (d >= 2, n >= d + 2). */
static int delaunay(estimate_model *m, char *err, size_t errn)
{
    int d = m->d, n = m->n;
    coordT *pts = malloc(sizeof(coordT) * (size_t)n * (size_t)d);
    if (!pts) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    for (size_t i = 0; i < (size_t)n * (size_t)d; i++) pts[i] = m->z[i];
    char cmd[64], ebuf[512] = "";
    snprintf(cmd, sizeof cmd, "qhull d Qt Qbb %s", d <= 3 ? "Qz" : "Qx");
    /* qhull reports to a stream: an in-memory one, so nothing reaches a file */
    FILE *ef = fmemopen(ebuf, sizeof ebuf - 1, "w");
    qhT qh_qh, *qh = &qh_qh;
    qh_zero(qh, ef);
    int code = qh_new_qhull(qh, d, n, pts, False, cmd, NULL, ef);
    int rc = 0;
    if (code) {
        if (ef) fflush(ef);
        rc = engine_error(err, errn, code == qh_ERRmem ? ENGINE_ENOMEM : ENGINE_EINVAL,
                          "qhull Delaunay triangulation failed (code %d): %.200s", code, ebuf);
    } else {
        facetT *facet;
        vertexT *vertex, **vertexp;
        int count = 0;
        /* FORALLfacets, spelled out */
        for (facet = qh->facet_list; facet && facet->next; facet = facet->next)
            if (!facet->upperdelaunay) count++;
        m->simp = malloc(sizeof(int) * (size_t)(count ? count : 1) * (size_t)(d + 1));
        if (!m->simp) rc = engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        m->nsimp = 0;
        for (facet = qh->facet_list; facet && facet->next; facet = facet->next) {
            if (rc || facet->upperdelaunay) continue;
            int k = 0, ok = 1, *s = m->simp + (size_t)m->nsimp * (size_t)(d + 1);
            FOREACHvertex_(facet->vertices)
            {
                int id = qh_pointid(qh, vertex->point);
                if (k > d || id < 0 || id >= n)
                    ok = 0;
                else
                    s[k++] = id;
            }
            if (ok && k == d + 1) m->nsimp++;
        }
    }
    qh_freeqhull(qh, !qh_ALL);
    int curlong, totlong;
    qh_memfreeshort(qh, &curlong, &totlong);
    if (ef) fclose(ef);
    free(pts);
    return rc;
}

/* Inverse edge matrix of each simplex; degenerate (zero-volume) ones are dropped. */
static int simplex_inverses(estimate_model *m, char *err, size_t errn)
{
    int d = m->d;
    m->sinv = malloc(sizeof(double) * (size_t)(m->nsimp ? m->nsimp : 1) * (size_t)(d * d));
    gsl_matrix *t = gsl_matrix_alloc((size_t)d, (size_t)d), *inv = gsl_matrix_alloc((size_t)d, (size_t)d);
    gsl_permutation *p = gsl_permutation_alloc((size_t)d);
    if (!m->sinv || !t || !inv || !p) {
        gsl_matrix_free(t), gsl_matrix_free(inv), gsl_permutation_free(p);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    }
    int kept = 0;
    for (int s = 0; s < m->nsimp; s++) {
        const int *v = m->simp + (size_t)s * (size_t)(d + 1);
        const double *z0 = m->z + (size_t)v[0] * d;
        double edges = 1;
        for (int c = 0; c < d; c++) {
            const double *zc = m->z + (size_t)v[c + 1] * d;
            double len = 0;
            for (int r = 0; r < d; r++) {
                gsl_matrix_set(t, (size_t)r, (size_t)c, zc[r] - z0[r]);
                len += (zc[r] - z0[r]) * (zc[r] - z0[r]);
            }
            edges *= sqrt(len);
        }
        int sign;
        if (gsl_linalg_LU_decomp(t, p, &sign) != GSL_SUCCESS) continue;
        double det = fabs(gsl_linalg_LU_det(t, sign));
        if (!(det > 1e-10 * edges) || gsl_linalg_LU_invert(t, p, inv) != GSL_SUCCESS) continue;
        memmove(m->simp + (size_t)kept * (size_t)(d + 1), v, sizeof(int) * (size_t)(d + 1));
        for (int r = 0; r < d; r++)
            for (int c = 0; c < d; c++)
                m->sinv[(size_t)kept * d * d + r * d + c] = gsl_matrix_get(inv, (size_t)r, (size_t)c);
        kept++;
    }
    m->nsimp = kept;
    gsl_matrix_free(t), gsl_matrix_free(inv), gsl_permutation_free(p);
    return kept ? 0
                : engine_error(err, errn, ENGINE_EINVAL,
                               "the triangulation of the points has no simplex of positive volume");
}

/* Merges coincident points (normalised distance below ESTIMATE_MERGE_TOL):
 * their values are averaged; m->merged[i] is the merged index of input i. */
static int merge_points(estimate_model *m, char *err, size_t errn)
{
    int n = m->n, dim = m->dim, nout = m->nout, u = 0;
    m->merged = malloc(sizeof(int) * (size_t)n);
    int *count = calloc((size_t)n, sizeof(int));
    if (!m->merged || !count) {
        free(count);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    }
    double ui[ESTIMATE_MAX_DIM], uj[ESTIMATE_MAX_DIM];
    for (int i = 0; i < n; i++) {
        normalise(m, m->x + (size_t)i * dim, ui);
        int found = -1;
        for (int j = 0; j < u && found < 0; j++) {
            normalise(m, m->x + (size_t)j * dim, uj);
            if (dist2(ui, uj, dim) < ESTIMATE_MERGE_TOL * ESTIMATE_MERGE_TOL) found = j;
        }
        if (found < 0) {
            found = u++;
            memmove(m->x + (size_t)found * dim, m->x + (size_t)i * dim, sizeof(double) * (size_t)dim);
            memmove(m->y + (size_t)found * nout, m->y + (size_t)i * nout, sizeof(double) * (size_t)nout);
        } else {
            for (int o = 0; o < nout; o++) m->y[(size_t)found * nout + o] += m->y[(size_t)i * nout + o];
        }
        count[found]++;
        m->merged[i] = found;
    }
    for (int j = 0; j < u; j++)
        for (int o = 0; o < nout; o++) m->y[(size_t)j * nout + o] /= count[j];
    m->n_input = n;
    m->n = u;
    free(count);
    return 0;
}

static int cmp_z(const void *a, const void *b, void *ud)
{
    const double *z = ud;
    double za = z[*(const int *)a], zb = z[*(const int *)b];
    return za < zb ? -1 : za > zb;
}

static int set_hull(estimate_model *m, char *err, size_t errn)
{
    int d = m->d;
    if (d == 0) return 0;
    if (d == 1) {
        m->order = malloc(sizeof(int) * (size_t)m->n);
        if (!m->order) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        for (int i = 0; i < m->n; i++) m->order[i] = i;
        qsort_r(m->order, (size_t)m->n, sizeof(int), cmp_z, m->z);
        m->zmin = m->z[m->order[0]];
        m->zmax = m->z[m->order[m->n - 1]];
        return 0;
    }
    if (m->n == d + 1) { /* one simplex: qhull needs d + 2 points */
        m->simp = malloc(sizeof(int) * (size_t)(d + 1));
        if (!m->simp) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        for (int i = 0; i <= d; i++) m->simp[i] = i;
        m->nsimp = 1;
    } else {
        int rc = delaunay(m, err, errn);
        if (rc) return rc;
    }
    return simplex_inverses(m, err, errn);
}

/* Barycentric coordinates bary[d + 1] of z in simplex s; returns the smallest. */
static double barycentric(const estimate_model *m, int s, const double *z, double *bary)
{
    int d = m->d;
    const int *v = m->simp + (size_t)s * (size_t)(d + 1);
    const double *z0 = m->z + (size_t)v[0] * d, *inv = m->sinv + (size_t)s * d * d;
    double sum = 0, mn;
    for (int r = 0; r < d; r++) {
        double b = 0;
        for (int c = 0; c < d; c++) b += inv[r * d + c] * (z[c] - z0[c]);
        bary[r + 1] = b;
        sum += b;
    }
    bary[0] = 1 - sum;
    mn = bary[0];
    for (int r = 1; r <= d; r++) mn = bary[r] < mn ? bary[r] : mn;
    return mn;
}

/* The simplex containing z, or (outside) the one whose smallest barycentric
 * coordinate is largest. *inside = 1 if contained. */
static int locate(const estimate_model *m, const double *z, double *bary, int *inside)
{
    double b[ESTIMATE_MAX_DIM + 1], best = -INFINITY;
    int bs = 0;
    for (int s = 0; s < m->nsimp; s++) {
        double mn = barycentric(m, s, z, b);
        if (mn > best) {
            best = mn;
            bs = s;
            memcpy(bary, b, sizeof(double) * (size_t)(m->d + 1));
            if (mn >= -ESTIMATE_HULL_TOL) break;
        }
    }
    *inside = best >= -ESTIMATE_HULL_TOL;
    return bs;
}

static int inside_z(const estimate_model *m, const double *z, double off)
{
    if (off > ESTIMATE_HULL_TOL * (1 + sqrt((double)m->dim))) return 0;
    if (m->d == 0) return 1;
    if (m->d == 1) return z[0] >= m->zmin - ESTIMATE_HULL_TOL && z[0] <= m->zmax + ESTIMATE_HULL_TOL;
    double b[ESTIMATE_MAX_DIM + 1];
    int in;
    locate(m, z, b, &in);
    return in;
}

int estimate_inside(const estimate_model *m, const double *xq)
{
    double z[ESTIMATE_MAX_DIM];
    double off = project(m, xq, z);
    return inside_z(m, z, off);
}

/* ---------------------------------------------------------------- methods */

static void eval_nearest(const estimate_model *m, const double *z, double *y)
{
    int best = 0;
    double bd = INFINITY;
    for (int i = 0; i < m->n; i++) {
        double s = 0;
        for (int k = 0; k < m->d; k++) s += (z[k] - m->z[(size_t)i * m->d + k]) * (z[k] - m->z[(size_t)i * m->d + k]);
        if (s < bd) bd = s, best = i;
    }
    memcpy(y, m->y + (size_t)best * m->nout, sizeof(double) * (size_t)m->nout);
}

static void eval_linear(const estimate_model *m, const double *z, double *y)
{
    int nout = m->nout;
    if (m->d == 1) {
        int n = m->n, k = 0;
        /* segment [order[k], order[k+1]] (points are distinct: merged at fit); end segments extended */
        while (k < n - 2 && z[0] > m->z[m->order[k + 1]]) k++;
        int a = m->order[k], b = m->order[k + 1];
        double t = (z[0] - m->z[a]) / (m->z[b] - m->z[a]);
        for (int o = 0; o < nout; o++) y[o] = (1 - t) * m->y[(size_t)a * nout + o] + t * m->y[(size_t)b * nout + o];
        return;
    }
    double bary[ESTIMATE_MAX_DIM + 1];
    int in, s = locate(m, z, bary, &in);
    const int *v = m->simp + (size_t)s * (size_t)(m->d + 1);
    for (int o = 0; o < nout; o++) {
        double acc = 0;
        for (int r = 0; r <= m->d; r++) acc += bary[r] * m->y[(size_t)v[r] * nout + o];
        y[o] = acc;
    }
}

static double mq(double eps, double r2) { return sqrt(1 + eps * eps * r2); } /* eq. 3.6 */

static void eval_rbf(const estimate_model *m, const double *z, double *y)
{
    int n = m->n, d = m->d, na = n + d + 1;
    for (int o = 0; o < m->nout; o++) {
        const double *c = m->rbf + (size_t)o * na;
        double acc = c[n];
        for (int k = 0; k < d; k++) acc += c[n + 1 + k] * z[k];
        for (int i = 0; i < n; i++) acc += c[i] * mq(m->eps, dist2(z, m->z + (size_t)i * d, d));
        y[o] = acc;
    }
}

/* ---- RBF: the saddle-point system [Phi P; P^T 0] and its inverse ---- */

/* Fills inv with the inverse of the augmented matrix at eps; returns its
 * 1-norm condition number (INFINITY if singular). */
static double rbf_inverse(const estimate_model *m, double eps, gsl_matrix *a, gsl_matrix *inv, gsl_permutation *p)
{
    int n = m->n, d = m->d, na = n + d + 1;
    gsl_matrix_set_zero(a);
    for (int i = 0; i < n; i++) {
        const double *zi = m->z + (size_t)i * d;
        for (int j = 0; j < n; j++)
            gsl_matrix_set(a, (size_t)i, (size_t)j, mq(eps, dist2(zi, m->z + (size_t)j * d, d)));
        gsl_matrix_set(a, (size_t)i, (size_t)n, 1.0);
        gsl_matrix_set(a, (size_t)n, (size_t)i, 1.0);
        for (int k = 0; k < d; k++) {
            gsl_matrix_set(a, (size_t)i, (size_t)(n + 1 + k), zi[k]);
            gsl_matrix_set(a, (size_t)(n + 1 + k), (size_t)i, zi[k]);
        }
    }
    double norm_a = 0, norm_inv = 0;
    for (int j = 0; j < na; j++) {
        double s = 0;
        for (int i = 0; i < na; i++) s += fabs(gsl_matrix_get(a, (size_t)i, (size_t)j));
        norm_a = s > norm_a ? s : norm_a;
    }
    int sign;
    if (gsl_linalg_LU_decomp(a, p, &sign) != GSL_SUCCESS) return INFINITY;
    for (int i = 0; i < na; i++)
        if (gsl_matrix_get(a, (size_t)i, (size_t)i) == 0) return INFINITY;
    if (gsl_linalg_LU_invert(a, p, inv) != GSL_SUCCESS) return INFINITY;
    for (int j = 0; j < na; j++) {
        double s = 0;
        for (int i = 0; i < na; i++) s += fabs(gsl_matrix_get(inv, (size_t)i, (size_t)j));
        norm_inv = s > norm_inv ? s : norm_inv;
    }
    double c = norm_a * norm_inv;
    return isfinite(c) ? c : INFINITY;
}

/* Rippa's leave-one-out errors (estimate - value) at eps into e[n][nout]
 * from the inverse; returns the cost sum e^2 / var, or INFINITY where a
 * point's removal leaves the tail undetermined ((A^-1)_kk = 0). */
static double rbf_rippa(const estimate_model *m, const gsl_matrix *inv, const double *var, double *e)
{
    int n = m->n, nout = m->nout;
    double cost = 0;
    for (int k = 0; k < n; k++) {
        double dkk = gsl_matrix_get(inv, (size_t)k, (size_t)k);
        if (!(fabs(dkk) > 1e-14 * fabs(gsl_matrix_get(inv, 0, 0)) + 1e-300)) return INFINITY;
        for (int o = 0; o < nout; o++) {
            double ck = 0;
            for (int j = 0; j < n; j++) ck += gsl_matrix_get(inv, (size_t)k, (size_t)j) * m->y[(size_t)j * nout + o];
            double ek = -ck / dkk;
            if (e) e[(size_t)k * nout + o] = ek;
            if (var[o] > 0) cost += ek * ek / var[o];
        }
    }
    return cost;
}

static int fit_rbf(estimate_model *m, char *err, size_t errn)
{
    int n = m->n, d = m->d, na = n + d + 1, nout = m->nout;
    gsl_matrix *a = gsl_matrix_alloc((size_t)na, (size_t)na), *inv = gsl_matrix_alloc((size_t)na, (size_t)na);
    gsl_permutation *p = gsl_permutation_alloc((size_t)na);
    double *var = calloc((size_t)nout, sizeof(double));
    m->rbf = calloc((size_t)nout * (size_t)na, sizeof(double));
    int rc = 0;
    if (!a || !inv || !p || !var || !m->rbf) {
        rc = engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        goto done;
    }
    for (int o = 0; o < nout; o++) {
        for (int i = 0; i < n; i++) {
            double r = m->y[(size_t)i * nout + o] - m->ymean[o];
            var[o] += r * r / n;
        }
        if (!(var[o] > 1e-24 * (m->ymean[o] * m->ymean[o] + 1e-300))) var[o] = 0;
    }
    /* shape factor: fixed, or the Rippa-LOO minimum over a log grid */
    double best_eps = m->opt.rbf_eps, best = INFINITY;
    if (!(best_eps > 0)) {
        for (int g = 0; g < ESTIMATE_RBF_EPS_GRID; g++) {
            double eps = ESTIMATE_RBF_EPS_MIN *
                         pow(ESTIMATE_RBF_EPS_MAX / ESTIMATE_RBF_EPS_MIN, g / (ESTIMATE_RBF_EPS_GRID - 1.0));
            double cond = rbf_inverse(m, eps, a, inv, p);
            if (!(cond < 1e13)) continue;
            double cost = rbf_rippa(m, inv, var, NULL);
            if (cost < best * (1 - 1e-9)) best = cost, best_eps = eps;
        }
        if (!(best_eps > 0)) { /* LOO undefined (too few points): 1 / mean spacing */
            double s = 0;
            for (int i = 0; i < n; i++) {
                double nn = INFINITY;
                for (int j = 0; j < n; j++)
                    if (j != i) nn = fmin(nn, dist2(m->z + (size_t)i * d, m->z + (size_t)j * d, d));
                s += isfinite(nn) ? sqrt(nn) / n : 0;
            }
            best_eps = s > 0 ? 1 / s : 1;
        }
    }
    m->eps = best_eps;
    if (!(rbf_inverse(m, m->eps, a, inv, p) < INFINITY)) {
        rc = engine_error(err, errn, ENGINE_EINVAL, "the RBF system is singular at shape factor %g", m->eps);
        goto done;
    }
    for (int o = 0; o < nout; o++)
        for (int r = 0; r < na; r++) {
            double c = 0;
            for (int j = 0; j < n; j++) c += gsl_matrix_get(inv, (size_t)r, (size_t)j) * m->y[(size_t)j * nout + o];
            m->rbf[(size_t)o * na + r] = c;
        }
    if (m->opt.loo) { /* closed form at the chosen eps where defined */
        m->loo = malloc(sizeof(double) * (size_t)n * (size_t)nout);
        if (!m->loo) /* not the refits instead: their errors differ from the closed form's */
            rc = engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        else if (!isfinite(rbf_rippa(m, inv, var, m->loo))) {
            free(m->loo);
            m->loo = NULL; /* estimate_fit falls back to refits */
        }
    }
done:
    gsl_matrix_free(a), gsl_matrix_free(inv), gsl_permutation_free(p);
    free(var);
    return rc;
}

/* ---- neural network ---- */

/* Initial weights: a splitmix64 stream per (seed, restart, output), uniform in [-1, 1) (engine/rng.h). */
static double nn_uniform(uint64_t *s) { return rng_uniform(rng_splitmix64(s), -1.0, 1.0); }

typedef struct {
    int d, h1, h2, nw, n;
    const double *z, *t;                         /* inputs [n][d], targets [n] */
    double *jac, *e, *g, *dw, *wt, *h, *u, *eig; /* work */
    gsl_eigen_symm_workspace *ew;
    int big; /* 1: n < nw, work in the n x n form */
} nn_work;

/* Output and gradient row (d out / d w) of one input. */
static double nn_forward(const nn_work *k, const double *w, const double *z, double *grad)
{
    int d = k->d, h1 = k->h1, h2 = k->h2;
    double a1[64], a2[64], d2[64];
    const double *w1 = w, *w2 = w + h1 * (d + 1), *w3 = w2 + h2 * (h1 + 1);
    for (int i = 0; i < h1; i++) {
        double s = w1[i * (d + 1) + d];
        for (int j = 0; j < d; j++) s += w1[i * (d + 1) + j] * z[j];
        a1[i] = tanh(s);
    }
    double out = w3[h2];
    for (int i = 0; i < h2; i++) {
        double s = w2[i * (h1 + 1) + h1];
        for (int j = 0; j < h1; j++) s += w2[i * (h1 + 1) + j] * a1[j];
        a2[i] = tanh(s);
        out += w3[i] * a2[i];
    }
    if (!grad) return out;
    double *g1 = grad, *g2 = grad + h1 * (d + 1), *g3 = g2 + h2 * (h1 + 1);
    for (int i = 0; i < h2; i++) {
        g3[i] = a2[i];
        d2[i] = w3[i] * (1 - a2[i] * a2[i]);
        for (int j = 0; j < h1; j++) g2[i * (h1 + 1) + j] = d2[i] * a1[j];
        g2[i * (h1 + 1) + h1] = d2[i];
    }
    g3[h2] = 1;
    for (int j = 0; j < h1; j++) {
        double s = 0;
        for (int i = 0; i < h2; i++) s += d2[i] * w2[i * (h1 + 1) + j];
        s *= 1 - a1[j] * a1[j];
        for (int c = 0; c < d; c++) g1[j * (d + 1) + c] = s * z[c];
        g1[j * (d + 1) + d] = s;
    }
    return out;
}

/* Errors, Jacobian [n][nw], E_D = 1/2 sum e^2. */
static double nn_errors(nn_work *k, const double *w, int want_jac)
{
    double ed = 0;
    for (int i = 0; i < k->n; i++) {
        double o = nn_forward(k, w, k->z + (size_t)i * k->d, want_jac ? k->jac + (size_t)i * k->nw : NULL);
        k->e[i] = o - k->t[i];
        ed += 0.5 * k->e[i] * k->e[i];
    }
    return ed;
}

static double sumsq_half(const double *w, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += 0.5 * w[i] * w[i];
    return s;
}

/* h = J^T J (nw x nw) or J J^T (n x n, k->big), symmetric. */
static void nn_gram(nn_work *k)
{
    int n = k->n, nw = k->nw;
    gsl_matrix_view j = gsl_matrix_view_array(k->jac, (size_t)n, (size_t)nw);
    if (k->big) {
        gsl_matrix_view h = gsl_matrix_view_array(k->h, (size_t)n, (size_t)n);
        gsl_blas_dgemm(CblasNoTrans, CblasTrans, 1.0, &j.matrix, &j.matrix, 0.0, &h.matrix);
    } else {
        gsl_matrix_view h = gsl_matrix_view_array(k->h, (size_t)nw, (size_t)nw);
        gsl_blas_dgemm(CblasTrans, CblasNoTrans, 1.0, &j.matrix, &j.matrix, 0.0, &h.matrix);
    }
}

/* Eigenvalues of the Gram matrix into k->eig (count returned); k->h is destroyed. */
static int nn_eigen(nn_work *k)
{
    int m = k->big ? k->n : k->nw;
    gsl_matrix_view h = gsl_matrix_view_array(k->h, (size_t)m, (size_t)m);
    gsl_vector_view ev = gsl_vector_view_array(k->eig, (size_t)m);
    if (gsl_eigen_symm(&h.matrix, &ev.vector, k->ew) != GSL_SUCCESS) return -1;
    for (int i = 0; i < m; i++) k->eig[i] = k->eig[i] > 0 ? k->eig[i] : 0;
    return m;
}

/* LM step: (beta J^T J + c I) dw = -g, directly or by Woodbury
 * (1/c)(I - beta J^T (c I + beta J J^T)^-1 J). 0 on success. */
static int nn_step(nn_work *k, double beta, double c)
{
    int n = k->n, nw = k->nw;
    gsl_matrix_view j = gsl_matrix_view_array(k->jac, (size_t)n, (size_t)nw);
    gsl_vector_view g = gsl_vector_view_array(k->g, (size_t)nw), dw = gsl_vector_view_array(k->dw, (size_t)nw);
    if (!k->big) {
        gsl_matrix_view h = gsl_matrix_view_array(k->h, (size_t)nw, (size_t)nw);
        gsl_blas_dgemm(CblasTrans, CblasNoTrans, beta, &j.matrix, &j.matrix, 0.0, &h.matrix);
        for (int i = 0; i < nw; i++) k->h[(size_t)i * nw + i] += c;
        if (gsl_linalg_cholesky_decomp1(&h.matrix) != GSL_SUCCESS) return -1;
        if (gsl_linalg_cholesky_solve(&h.matrix, &g.vector, &dw.vector) != GSL_SUCCESS) return -1;
        gsl_vector_scale(&dw.vector, -1.0);
        return 0;
    }
    gsl_matrix_view h = gsl_matrix_view_array(k->h, (size_t)n, (size_t)n);
    gsl_vector_view u = gsl_vector_view_array(k->u, (size_t)n), r = gsl_vector_view_array(k->u + n, (size_t)n);
    gsl_blas_dgemm(CblasNoTrans, CblasTrans, beta, &j.matrix, &j.matrix, 0.0, &h.matrix);
    for (int i = 0; i < n; i++) k->h[(size_t)i * n + i] += c;
    gsl_blas_dgemv(CblasNoTrans, 1.0, &j.matrix, &g.vector, 0.0, &r.vector);
    if (gsl_linalg_cholesky_decomp1(&h.matrix) != GSL_SUCCESS) return -1;
    if (gsl_linalg_cholesky_solve(&h.matrix, &r.vector, &u.vector) != GSL_SUCCESS) return -1;
    gsl_vector_memcpy(&dw.vector, &g.vector);
    gsl_blas_dgemv(CblasTrans, -beta, &j.matrix, &u.vector, 1.0, &dw.vector);
    gsl_vector_scale(&dw.vector, -1.0 / c);
    return 0;
}

/* MacKay's re-estimation at w (Jacobian current); returns the log evidence. */
static double nn_mackay(nn_work *k, const double *w, double ed, double *alpha, double *beta, double *gamma, int update)
{
    nn_gram(k);
    int m = nn_eigen(k);
    if (m < 0) return -INFINITY;
    double a = *alpha, b = *beta, gm = 0, logdet = 0;
    for (int i = 0; i < m; i++) {
        gm += b * k->eig[i] / (b * k->eig[i] + a);
        logdet += log(b * k->eig[i] + a);
    }
    logdet += (k->nw - m) * log(a); /* the zero eigenvalues of J^T J */
    double ew = sumsq_half(w, k->nw);
    double logev =
        -b * ed - a * ew - 0.5 * logdet + 0.5 * k->nw * log(a) + 0.5 * k->n * log(b) - 0.5 * k->n * log(2 * M_PI);
    *gamma = gm;
    if (update) {
        double na = gm / (2 * ew > 1e-300 ? 2 * ew : 1e-300);
        double nres = k->n - gm > 1e-3 ? k->n - gm : 1e-3;
        double nb = nres / (2 * ed > 1e-300 ? 2 * ed : 1e-300);
        *alpha = fmin(fmax(na, 1e-10), 1e10);
        *beta = fmin(fmax(nb, 1e-6), 1e10);
    }
    return logev;
}

/* One restart: LM with evidence re-estimation from initial weights w. */
static double nn_train(nn_work *k, double *w, int epochs, double *alpha, double *beta, double *gamma)
{
    double a = 0.01, b = 1.0, mu = 0.005, gm = k->nw;
    double ed = nn_errors(k, w, 1);
    for (int ep = 0; ep < epochs && mu < 1e10; ep++) {
        double f = b * ed + a * sumsq_half(w, k->nw);
        for (int i = 0; i < k->nw; i++) { /* g = beta J^T e + alpha w */
            double s = 0;
            for (int r = 0; r < k->n; r++) s += k->jac[(size_t)r * k->nw + i] * k->e[r];
            k->g[i] = b * s + a * w[i];
        }
        int accepted = 0;
        while (mu < 1e10) {
            if (nn_step(k, b, a + mu) == 0) {
                for (int i = 0; i < k->nw; i++) k->wt[i] = w[i] + k->dw[i];
                double edt = nn_errors(k, k->wt, 0);
                if (b * edt + a * sumsq_half(k->wt, k->nw) < f) {
                    memcpy(w, k->wt, sizeof(double) * (size_t)k->nw);
                    mu *= 0.1;
                    accepted = 1;
                    break;
                }
            }
            mu *= 10;
        }
        ed = nn_errors(k, w, 1);
        if (!accepted) break;
        nn_mackay(k, w, ed, &a, &b, &gm, 1); /* keeps jac and e (only the Gram matrix is destroyed) */
    }
    double logev = nn_mackay(k, w, ed, &a, &b, &gm, 0);
    *alpha = a, *beta = b, *gamma = gm;
    return logev;
}

static int fit_nn(estimate_model *m, char *err, size_t errn)
{
    int n = m->n, d = m->d, nout = m->nout;
    int h1 = m->opt.nn_hidden1 > 0 ? m->opt.nn_hidden1 : 8, h2 = m->opt.nn_hidden2 > 0 ? m->opt.nn_hidden2 : 8;
    if (h1 > 64 || h2 > 64) return engine_error(err, errn, ENGINE_ELIMIT, "hidden layers are limited to 64 neurons");
    int nw = h1 * (d + 1) + h2 * (h1 + 1) + h2 + 1, big = n < nw, gm = big ? n : nw;
    int restarts = m->opt.nn_restarts > 0 ? m->opt.nn_restarts : 3;
    int epochs = m->opt.nn_epochs > 0 ? m->opt.nn_epochs : 300;
    nn_work k = {d, h1, h2, nw, n, m->z, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, big};
    double *t = malloc(sizeof(double) * (size_t)n), *wbest = malloc(sizeof(double) * (size_t)nw);
    k.jac = malloc(sizeof(double) * (size_t)n * (size_t)nw);
    k.e = malloc(sizeof(double) * (size_t)n);
    k.g = malloc(sizeof(double) * (size_t)nw);
    k.dw = malloc(sizeof(double) * (size_t)nw);
    k.wt = malloc(sizeof(double) * (size_t)nw);
    k.h = malloc(sizeof(double) * (size_t)gm * (size_t)gm);
    k.u = malloc(sizeof(double) * 2 * (size_t)n);
    k.eig = malloc(sizeof(double) * (size_t)gm);
    k.ew = gsl_eigen_symm_alloc((size_t)gm);
    m->nets = calloc((size_t)nout, sizeof *m->nets);
    m->ylo = calloc((size_t)nout, sizeof(double));
    m->yhalf = calloc((size_t)nout, sizeof(double));
    int rc = 0;
    if (!t || !wbest || !k.jac || !k.e || !k.g || !k.dw || !k.wt || !k.h || !k.u || !k.eig || !k.ew || !m->nets ||
        !m->ylo || !m->yhalf) {
        rc = engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
        goto done;
    }
    k.t = t;
    for (int o = 0; o < nout && !rc; o++) {
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < n; i++) {
            lo = fmin(lo, m->y[(size_t)i * nout + o]);
            hi = fmax(hi, m->y[(size_t)i * nout + o]);
        }
        m->ylo[o] = 0.5 * (lo + hi);
        m->yhalf[o] = 0.5 * (hi - lo);
        nn_net *net = &m->nets[o];
        net->h1 = h1, net->h2 = h2, net->nw = nw;
        net->gamma = net->alpha = net->beta = NAN;
        if (!(m->yhalf[o] > 1e-12 * fmax(fabs(m->ylo[o]), 1e-300))) continue; /* constant output */
        for (int i = 0; i < n; i++) t[i] = (m->y[(size_t)i * nout + o] - m->ylo[o]) / m->yhalf[o];
        net->w = malloc(sizeof(double) * (size_t)nw);
        if (!net->w) {
            rc = engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
            break;
        }
        double best = -INFINITY;
        for (int r = 0; r < restarts; r++) {
            uint64_t s = (uint64_t)m->opt.nn_seed * 1000003u + (uint64_t)r * 7919u + (uint64_t)o;
            double *w = net->w;
            /* fan-in scaled uniform initial weights (Nguyen-Widrow-like) */
            for (int i = 0; i < h1 * (d + 1); i++) w[i] = nn_uniform(&s) * 1.5 / sqrt(d + 1.0);
            for (int i = h1 * (d + 1); i < nw; i++) w[i] = nn_uniform(&s) / sqrt(h1 + 1.0);
            double a, b, g;
            double ev = nn_train(&k, w, epochs, &a, &b, &g);
            if (ev > best || r == 0) {
                best = ev;
                memcpy(wbest, w, sizeof(double) * (size_t)nw);
                net->alpha = a, net->beta = b, net->gamma = g;
            }
        }
        memcpy(net->w, wbest, sizeof(double) * (size_t)nw);
    }
done:
    free(t), free(wbest), free(k.jac), free(k.e), free(k.g), free(k.dw), free(k.wt), free(k.h), free(k.u), free(k.eig);
    if (k.ew) gsl_eigen_symm_free(k.ew);
    return rc;
}

static void eval_nn(const estimate_model *m, const double *z, double *y)
{
    for (int o = 0; o < m->nout; o++) {
        const nn_net *net = &m->nets[o];
        if (!net->w) {
            y[o] = m->ylo[o];
            continue;
        }
        nn_work k = {m->d, net->h1, net->h2, net->nw, 0,    NULL, NULL, NULL, NULL,
                     NULL, NULL,    NULL,    NULL,    NULL, NULL, NULL, 0};
        y[o] = m->ylo[o] + m->yhalf[o] * nn_forward(&k, net->w, z, NULL);
    }
}

/* ---------------------------------------------------------------- fit / eval */

static int eval_z(const estimate_model *m, const double *z, double *y)
{
    if (m->d == 0) { /* every point at one place: their mean */
        memcpy(y, m->ymean, sizeof(double) * (size_t)m->nout);
        return 0;
    }
    switch (m->method) {
    case ESTIMATE_NEAREST: eval_nearest(m, z, y); break;
    case ESTIMATE_LINEAR: eval_linear(m, z, y); break;
    case ESTIMATE_RBF: eval_rbf(m, z, y); break;
    case ESTIMATE_NEURAL: eval_nn(m, z, y); break;
    default: return -1;
    }
    return 0;
}

/* The point of the hull where the ray from the centroid (z = 0: the
 * subspace coordinates are centred) to z leaves it; z itself if inside. */
static void hull_boundary(const estimate_model *m, const double *z, double *zb)
{
    int d = m->d;
    if (d == 1) {
        zb[0] = z[0] < m->zmin ? m->zmin : z[0] > m->zmax ? m->zmax : z[0];
        return;
    }
    memcpy(zb, z, sizeof(double) * (size_t)d);
    if (inside_z(m, z, 0)) return;
    double lo = 0, hi = 1, t[ESTIMATE_MAX_DIM];
    for (int it = 0; it < 60 && hi - lo > 1e-13; it++) {
        double mid = 0.5 * (lo + hi);
        for (int k = 0; k < d; k++) t[k] = mid * z[k];
        if (inside_z(m, t, 0))
            lo = mid;
        else
            hi = mid;
    }
    for (int k = 0; k < d; k++) zb[k] = lo * z[k];
}

/* y at xq; outside the hull, outputs o with hold[o] set take their value at
 * the hull boundary (hold NULL: every output follows the trend). */
static int eval_mode(const estimate_model *m, const double *xq, double *y, int *extrapolated, const unsigned char *hold,
                     char *err, size_t errn)
{
    double z[ESTIMATE_MAX_DIM];
    for (int j = 0; j < m->dim; j++)
        if (!isfinite(xq[j])) return engine_error(err, errn, ENGINE_EINVAL, "query coordinate %d is not finite", j);
    double off = project(m, xq, z);
    int out = !inside_z(m, z, off);
    if (extrapolated) *extrapolated = out;
    if (eval_z(m, z, y)) return engine_error(err, errn, ENGINE_EINVAL, "unknown estimator");
    if (out && hold && m->d > 0 && m->method != ESTIMATE_NEAREST) {
        double zb[ESTIMATE_MAX_DIM], yb[ESTIMATE_MAX_OUTPUTS];
        hull_boundary(m, z, zb);
        eval_z(m, zb, yb);
        for (int o = 0; o < m->nout; o++)
            if (hold[o]) y[o] = yb[o];
    }
    for (int o = 0; o < m->nout; o++)
        if (!isfinite(y[o]))
            return engine_error(err, errn, ENGINE_EINVAL, "the estimate of output %d is not finite", o);
    return 0;
}

int estimate_eval(const estimate_model *m, const double *xq, double *y, int *extrapolated, char *err, size_t errn)
{
    return eval_mode(m, xq, y, extrapolated, m->hold, err, errn);
}

static estimate_model *fit_one(estimate_method method, const double *x, const double *y, int n, int dim, int nout,
                               const estimate_options *opt, char *err, size_t errn);

/* The points without point k into xs, ys. */
static void without_point(const estimate_model *m, int k, double *xs, double *ys)
{
    int dim = m->dim, nout = m->nout;
    for (int i = 0; i < m->n; i++) {
        if (i == k) continue;
        int r = i < k ? i : i - 1;
        memcpy(xs + (size_t)r * dim, m->x + (size_t)i * dim, sizeof(double) * (size_t)dim);
        memcpy(ys + (size_t)r * nout, m->y + (size_t)i * nout, sizeof(double) * (size_t)nout);
    }
}

/* The refits without each point, once for both uses:
 *  - the extrapolation choice (estimate.h): HOLD holds every output, TREND
 *    none; AUTO leaves out each hull vertex (up to
 *    ESTIMATE_EXTRAP_MAX_VALIDATE), extrapolates to it from the rest by
 *    trend and by hold, and holds the outputs whose hold error is the
 *    smaller (or equal);
 *  - leave-one-out by refitting (opt.loo, where the RBF closed form has not
 *    filled m->loo), each point estimated as this model would: trend or
 *    hold per output by the choice above. */
static int refit_pass(estimate_model *m, char *err, size_t errn)
{
    int n = m->n, dim = m->dim, nout = m->nout, mode = m->opt.extrap;
    if (mode < 0 || mode >= ESTIMATE_NEXTRAP)
        return engine_error(err, errn, ENGINE_EINVAL, "unknown extrapolation mode %d", mode);
    m->hold = malloc((size_t)nout);
    if (!m->hold) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    memset(m->hold, mode != ESTIMATE_EXTRAP_TREND, (size_t)nout);
    const unsigned char *given = m->opt.hold;
    m->opt.hold = NULL; /* the caller's memory: never kept, never passed to the refits */
    if (given)
        for (int c = 0; c < nout; c++) m->hold[c] = given[c] != 0;
    int want_ext = !given && mode == ESTIMATE_EXTRAP_AUTO && m->d > 0 && n >= 3 && m->method != ESTIMATE_NEAREST;
    int want_loo = m->opt.loo && !m->loo;
    if (!want_ext && !want_loo) return 0;
    int brute = want_loo && n >= 2 && n <= LOO_MAX_BRUTE;
    size_t rows = brute ? (size_t)n : 1;
    double *xs = malloc(sizeof(double) * (size_t)n * dim), *ys = malloc(sizeof(double) * (size_t)n * nout);
    double *yt = malloc(sizeof(double) * rows * nout), *yh = malloc(sizeof(double) * rows * nout);
    unsigned char *all = malloc((size_t)nout), *got = calloc(rows, 1);
    if (want_loo) m->loo = malloc(sizeof(double) * (size_t)n * (size_t)nout);
    if (want_ext) {
        m->ext_trend = calloc((size_t)nout, sizeof(double));
        m->ext_hold = calloc((size_t)nout, sizeof(double));
    }
    if (!xs || !ys || !yt || !yh || !all || !got || (want_loo && !m->loo) ||
        (want_ext && (!m->ext_trend || !m->ext_hold))) {
        free(xs), free(ys), free(yt), free(yh), free(all), free(got);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory");
    }
    memset(all, 1, (size_t)nout);
    int rc = 0;
    estimate_options o = m->opt;
    o.loo = 0;
    o.extrap = ESTIMATE_EXTRAP_TREND;
    for (int k = 0; k < n; k++) {
        const double *xk = m->x + (size_t)k * dim, *yk = m->y + (size_t)k * nout;
        int test = want_ext && m->n_validated < ESTIMATE_EXTRAP_MAX_VALIDATE;
        if (!brute && !test) continue;
        without_point(m, k, xs, ys);
        /* A refit may fail on its subset (degenerate, singular): that point is
         * skipped. Out of memory fails the whole fit (never a model with
         * errors silently missing). */
        char serr[64] = "";
        if (!brute) { /* a vertex only: the geometry first, the method's fit if it is one */
            estimate_model *geo = fit_one(ESTIMATE_NEAREST, xs, ys, n - 1, dim, nout, &o, serr, sizeof serr);
            int vertex = geo && !estimate_inside(geo, xk);
            estimate_free(geo);
            if (!geo && engine_error_is_enomem(serr)) {
                rc = ENGINE_ENOMEM;
                break;
            }
            if (!vertex) continue;
        }
        estimate_model *sub = fit_one(m->method, xs, ys, n - 1, dim, nout, &o, serr, sizeof serr);
        if (!sub && engine_error_is_enomem(serr)) {
            rc = ENGINE_ENOMEM;
            break;
        }
        double *t = yt + (brute ? (size_t)k * nout : 0), *h = yh + (brute ? (size_t)k * nout : 0);
        int ok =
            sub && eval_mode(sub, xk, t, NULL, NULL, NULL, 0) == 0 && eval_mode(sub, xk, h, NULL, all, NULL, 0) == 0;
        if (ok && brute) got[k] = 1;
        if (ok && test && !estimate_inside(sub, xk)) {
            for (int c = 0; c < nout; c++) {
                m->ext_trend[c] += (t[c] - yk[c]) * (t[c] - yk[c]);
                m->ext_hold[c] += (h[c] - yk[c]) * (h[c] - yk[c]);
            }
            m->n_validated++;
        }
        estimate_free(sub);
    }
    for (int c = 0; want_ext && c < nout; c++) {
        if (m->n_validated) {
            m->ext_trend[c] = sqrt(m->ext_trend[c] / m->n_validated);
            m->ext_hold[c] = sqrt(m->ext_hold[c] / m->n_validated);
            m->hold[c] = m->ext_hold[c] <= m->ext_trend[c];
        } else {
            m->ext_trend[c] = m->ext_hold[c] = NAN;
        }
    }
    for (int k = 0; want_loo && k < n; k++)
        for (int c = 0; c < nout; c++) {
            size_t i = (size_t)k * nout + c;
            m->loo[i] = brute && got[k] ? (m->hold[c] ? yh[i] : yt[i]) - m->y[i] : NAN;
        }
    free(xs), free(ys), free(yt), free(yh), free(all), free(got);
    return rc ? engine_error(err, errn, rc, "out of memory") : 0;
}

static estimate_model *fit_one(estimate_method method, const double *x, const double *y, int n, int dim, int nout,
                               const estimate_options *opt, char *err, size_t errn)
{
    if (method < 0 || method >= ESTIMATE_NMETHODS)
        return engine_error(err, errn, ENGINE_EINVAL, "unknown estimator"), NULL;
    if (n < 1 || n > ESTIMATE_MAX_POINTS)
        return engine_error(err, errn, n < 1 ? ENGINE_EINVAL : ENGINE_ELIMIT, "need 1 to %d points, got %d",
                            ESTIMATE_MAX_POINTS, n),
               NULL;
    if (dim < 1 || dim > ESTIMATE_MAX_DIM)
        return engine_error(err, errn, ENGINE_EINVAL, "dimension must be 1 to %d", ESTIMATE_MAX_DIM), NULL;
    if (nout < 1 || nout > ESTIMATE_MAX_OUTPUTS)
        return engine_error(err, errn, ENGINE_EINVAL, "need 1 to %d outputs", ESTIMATE_MAX_OUTPUTS), NULL;
    for (size_t i = 0; i < (size_t)n * dim; i++)
        if (!isfinite(x[i]))
            return engine_error(err, errn, ENGINE_EINVAL, "point %zu has a non-finite coordinate", i / (size_t)dim),
                   NULL;
    for (size_t i = 0; i < (size_t)n * nout; i++)
        if (!isfinite(y[i]))
            return engine_error(err, errn, ENGINE_EINVAL, "point %zu has a non-finite value", i / (size_t)nout), NULL;
    estimate_model *m = calloc(1, sizeof *m);
    if (!m) return engine_error(err, errn, ENGINE_ENOMEM, "out of memory"), NULL;
    m->method = method, m->n = n, m->dim = dim, m->nout = nout;
    if (opt)
        m->opt = *opt;
    else
        estimate_options_default(&m->opt);
    m->x = malloc(sizeof(double) * (size_t)n * dim);
    m->y = malloc(sizeof(double) * (size_t)n * nout);
    m->ymean = calloc((size_t)nout, sizeof(double));
    if (!m->x || !m->y || !m->ymean) {
        estimate_free(m);
        return engine_error(err, errn, ENGINE_ENOMEM, "out of memory"), NULL;
    }
    memcpy(m->x, x, sizeof(double) * (size_t)n * dim);
    memcpy(m->y, y, sizeof(double) * (size_t)n * nout);
    for (int i = 0; i < n; i++)
        for (int o = 0; o < nout; o++) m->ymean[o] += y[(size_t)i * nout + o] / n;
    set_scaling(m);
    int rc = merge_points(m, err, errn);
    if (!rc) rc = set_subspace(m, err, errn);
    if (!rc) rc = set_hull(m, err, errn);
    if (!rc && m->d > 0 && method == ESTIMATE_RBF) rc = fit_rbf(m, err, errn);
    if (!rc && m->d > 0 && method == ESTIMATE_NEURAL) rc = fit_nn(m, err, errn);
    if (!rc) rc = refit_pass(m, err, errn);
    if (rc) {
        estimate_free(m);
        return NULL;
    }
    return m;
}

estimate_model *estimate_fit(estimate_method method, const double *x, const double *y, int n, int dim, int nout,
                             const estimate_options *opt, char *err, size_t errn)
{
    return fit_one(method, x, y, n, dim, nout, opt, err, errn);
}

/* ---------------------------------------------------------------- accessors */

int estimate_npoints(const estimate_model *m) { return m->n; }
int estimate_point_index(const estimate_model *m, int i) { return i >= 0 && i < m->n_input ? m->merged[i] : -1; }
int estimate_nout(const estimate_model *m) { return m->nout; }
int estimate_subspace_dim(const estimate_model *m) { return m->d; }
estimate_method estimate_get_method(const estimate_model *m) { return m->method; }
double estimate_rbf_shape(const estimate_model *m) { return m->method == ESTIMATE_RBF ? m->eps : 0; }
const double *estimate_loo(const estimate_model *m) { return m->loo; }

int estimate_nn_hyper(const estimate_model *m, int k, double *gamma, double *alpha, double *beta)
{
    int ok = m->method == ESTIMATE_NEURAL && m->nets && k >= 0 && k < m->nout && m->nets[k].w;
    if (gamma) *gamma = ok ? m->nets[k].gamma : NAN;
    if (alpha) *alpha = ok ? m->nets[k].alpha : NAN;
    if (beta) *beta = ok ? m->nets[k].beta : NAN;
    return ok ? 0 : -1;
}

int estimate_extrap_hold(const estimate_model *m, int k) { return k >= 0 && k < m->nout && m->hold ? m->hold[k] : 0; }

int estimate_extrap_errors(const estimate_model *m, int k, double *trend_rms, double *hold_rms)
{
    int ok = k >= 0 && k < m->nout && m->ext_trend;
    if (trend_rms) *trend_rms = ok ? m->ext_trend[k] : NAN;
    if (hold_rms) *hold_rms = ok ? m->ext_hold[k] : NAN;
    return ok ? m->n_validated : 0;
}

double estimate_loo_rms(const estimate_model *m, int k)
{
    if (!m->loo || k < 0 || k >= m->nout) return NAN;
    double s = 0;
    int c = 0;
    for (int i = 0; i < m->n; i++) {
        double e = m->loo[(size_t)i * m->nout + k];
        if (isfinite(e)) s += e * e, c++;
    }
    return c ? sqrt(s / c) : NAN;
}
