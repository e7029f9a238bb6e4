/*
 * search.c — multistart refinement and the Pareto front (search.h).
 */
#include "engine/ident/search.h"

#include "engine/engine.h"
#include "engine/ident/fit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ multistart */

struct search_multistart {
    int dim, max_cand, max_starts, ncand, nstarts;
    double sep;
    double *lo, *hi;     /* [dim] each */
    double *cand, *cerr; /* [max_cand * dim], [max_cand] */
    int *order;          /* [max_cand] */
    double *starts, *fx; /* [max_starts * dim], [max_starts] */
};

search_multistart *search_multistart_alloc(int dim, const double *lo, const double *hi, int max_cand, int max_starts,
                                           double sep, char *err, size_t n)
{
    if (dim < 1 || dim > FIT_NM_MAX_DIM || !lo || !hi || max_cand < 0 || max_starts < 1 || !(sep >= 0)) {
        engine_error(err, n, ENGINE_EINVAL, "multistart: bad dimensions or bounds");
        return NULL;
    }
    for (int i = 0; i < dim; i++)
        if (!(lo[i] < hi[i]) || !isfinite(lo[i]) || !isfinite(hi[i])) {
            engine_error(err, n, ENGINE_EINVAL, "multistart: bound %d is not a finite interval", i);
            return NULL;
        }
    search_multistart *ms = calloc(1, sizeof *ms);
    if (!ms) return engine_error(err, n, ENGINE_ENOMEM, "multistart: out of memory"), NULL;
    ms->dim = dim;
    ms->max_cand = max_cand;
    ms->max_starts = max_starts;
    ms->sep = sep;
    size_t d = (size_t)dim;
    ms->lo = malloc(sizeof(double) * 2 * d);
    ms->cand = malloc(sizeof(double) * ((size_t)max_cand * (d + 1) + 1));
    ms->order = malloc(sizeof(int) * ((size_t)max_cand + 1));
    ms->starts = malloc(sizeof(double) * (size_t)max_starts * (d + 1));
    if (!ms->lo || !ms->cand || !ms->order || !ms->starts) {
        search_multistart_free(ms);
        return engine_error(err, n, ENGINE_ENOMEM, "multistart: out of memory"), NULL;
    }
    ms->hi = ms->lo + d;
    memcpy(ms->lo, lo, sizeof(double) * d);
    memcpy(ms->hi, hi, sizeof(double) * d);
    ms->cerr = ms->cand + (size_t)max_cand * d;
    ms->fx = ms->starts + (size_t)max_starts * d;
    return ms;
}

void search_multistart_free(search_multistart *ms)
{
    if (!ms) return;
    free(ms->lo);
    free(ms->cand);
    free(ms->order);
    free(ms->starts);
    free(ms);
}

void search_multistart_reset(search_multistart *ms)
{
    if (ms) ms->ncand = ms->nstarts = 0;
}

int search_multistart_offer(search_multistart *ms, const double *x, double fx)
{
    if (!ms || !x) return ENGINE_EINVAL;
    if (ms->ncand >= ms->max_cand) return ENGINE_ELIMIT;
    memcpy(ms->cand + (size_t)ms->ncand * (size_t)ms->dim, x, sizeof(double) * (size_t)ms->dim);
    ms->cerr[ms->ncand++] = fx;
    return ENGINE_OK;
}

/* More than sep of the range apart in some coordinate. */
static int distinct(const search_multistart *ms, const double *a, const double *b)
{
    for (int i = 0; i < ms->dim; i++)
        if (fabs(a[i] - b[i]) > ms->sep * (ms->hi[i] - ms->lo[i])) return 1;
    return 0;
}

int search_multistart_set(search_multistart *ms, const double *x0)
{
    if (!ms || !x0) return ENGINE_EINVAL;
    size_t d = (size_t)ms->dim;
    memcpy(ms->starts, x0, sizeof(double) * d);
    ms->fx[0] = 1e300;
    int ns = 1, n = ms->ncand;
    for (int i = 0; i < n; i++) ms->order[i] = i;
    for (int i = 1; i < n; i++) /* insertion sort by error: stable, so equal errors keep the offer order */
        for (int j = i; j > 0 && ms->cerr[ms->order[j]] < ms->cerr[ms->order[j - 1]]; j--) {
            int t = ms->order[j];
            ms->order[j] = ms->order[j - 1];
            ms->order[j - 1] = t;
        }
    for (int k = 0; k < n && ns < ms->max_starts; k++) {
        const double *x = ms->cand + (size_t)ms->order[k] * d;
        int ok = 1;
        for (int j = 0; j < ns && ok; j++) ok = distinct(ms, x, ms->starts + (size_t)j * d);
        if (ok) {
            memcpy(ms->starts + (size_t)ns * d, x, sizeof(double) * d);
            ms->fx[ns++] = 1e300;
        }
    }
    ms->nstarts = ns;
    return ns;
}

int search_multistart_starts(const search_multistart *ms) { return ms ? ms->nstarts : 0; }

const double *search_multistart_start(const search_multistart *ms, int i)
{
    return ms && i >= 0 && i < ms->nstarts ? ms->starts + (size_t)i * (size_t)ms->dim : NULL;
}

int search_multistart_run(search_multistart *ms, int i, search_fn f, void *ud, int max_iter, double tol)
{
    if (!ms || !f || i < 0 || i >= ms->nstarts) return ENGINE_EINVAL;
    double fx = 1e300;
    int rc = fit_refine_nelder_mead(ms->dim, ms->starts + (size_t)i * (size_t)ms->dim, ms->lo, ms->hi, f, ud, max_iter,
                                    tol, &fx);
    ms->fx[i] = rc < 0 ? 1e300 : fx;
    return rc < 0 ? ENGINE_EINVAL : ENGINE_OK;
}

double search_multistart_value(const search_multistart *ms, int i)
{
    return ms && i >= 0 && i < ms->nstarts ? ms->fx[i] : NAN;
}

int search_multistart_best(const search_multistart *ms, double *x, double *fx)
{
    if (!ms || !x || !fx) return 0;
    int won = 0;
    for (int i = 0; i < ms->nstarts; i++)
        if (ms->fx[i] < *fx) {
            *fx = ms->fx[i];
            memcpy(x, ms->starts + (size_t)i * (size_t)ms->dim, sizeof(double) * (size_t)ms->dim);
            won = 1;
        }
    return won;
}

/* ------------------------------------------------------------ Pareto front */

struct search_pareto {
    int points, dim;
    double *lo, *hi;     /* [dim] each */
    double *ea, *eb;     /* [points] each */
    unsigned char *told; /* [points] */
};

search_pareto *search_pareto_alloc(int points, int dim, const double *lo, const double *hi, char *err, size_t n)
{
    if (points < 2 || dim < 0 || dim > FIT_NM_MAX_DIM || (dim > 0 && (!lo || !hi))) {
        engine_error(err, n, ENGINE_EINVAL, "pareto: needs at least 2 points and valid bounds");
        return NULL;
    }
    search_pareto *sp = calloc(1, sizeof *sp);
    if (!sp) return engine_error(err, n, ENGINE_ENOMEM, "pareto: out of memory"), NULL;
    sp->points = points;
    sp->dim = dim;
    sp->lo = malloc(sizeof(double) * (2 * (size_t)dim + 2 * (size_t)points));
    sp->told = calloc((size_t)points, 1);
    if (!sp->lo || !sp->told) {
        search_pareto_free(sp);
        return engine_error(err, n, ENGINE_ENOMEM, "pareto: out of memory"), NULL;
    }
    sp->hi = sp->lo + dim;
    sp->ea = sp->hi + dim;
    sp->eb = sp->ea + points;
    if (dim) {
        memcpy(sp->lo, lo, sizeof(double) * (size_t)dim);
        memcpy(sp->hi, hi, sizeof(double) * (size_t)dim);
    }
    return sp;
}

void search_pareto_free(search_pareto *sp)
{
    if (!sp) return;
    free(sp->lo);
    free(sp->told);
    free(sp);
}

int search_pareto_points(const search_pareto *sp) { return sp ? sp->points : 0; }

double search_pareto_t(const search_pareto *sp, int k) { return (double)k / (sp->points - 1); }

void search_pareto_weights(double t, const unsigned char *group, const double *w0, size_t n, double *w)
{
    for (size_t i = 0; i < n; i++) w[i] = group[i] == 1 ? t : group[i] == 2 ? 1 - t : w0[i];
}

void search_pareto_group_errors(const double *norms, const double *w0, const unsigned char *group, size_t n, double *ea,
                                double *eb)
{
    *ea = *eb = 0;
    for (size_t i = 0; i < n; i++) {
        double e = norms[i] * w0[i];
        if (group[i] == 1)
            *ea += e;
        else if (group[i] == 2)
            *eb += e;
    }
}

int search_pareto_minimise(search_pareto *sp, int k, double *x, search_fn f, void *ud, int max_iter, double tol)
{
    if (!sp || !x || !f || k < 0 || k >= sp->points) return ENGINE_EINVAL;
    if (!sp->dim) return 0;
    double fx;
    return fit_refine_nelder_mead(sp->dim, x, sp->lo, sp->hi, f, ud, max_iter, tol, &fx);
}

int search_pareto_tell(search_pareto *sp, int k, double ea, double eb)
{
    if (!sp || k < 0 || k >= sp->points) return ENGINE_EINVAL;
    sp->ea[k] = ea;
    sp->eb[k] = eb;
    sp->told[k] = 1;
    return ENGINE_OK;
}

int search_pareto_front(const search_pareto *sp, unsigned char *keep)
{
    if (!sp || !keep) return 0;
    int m = 0;
    for (int i = 0; i < sp->points; i++) {
        keep[i] = 0;
        if (!sp->told[i]) continue;
        double ai = sp->ea[i], bi = sp->eb[i];
        int dominated = 0;
        for (int j = 0; j < sp->points && !dominated; j++)
            dominated =
                j != i && sp->told[j] && sp->ea[j] <= ai && sp->eb[j] <= bi && (sp->ea[j] < ai || sp->eb[j] < bi);
        keep[i] = (unsigned char)!dominated;
        m += keep[i];
    }
    return m;
}
