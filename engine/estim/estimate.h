/*
 * estimate.h — estimators of the dependent parameters from the governing
 * parameters (seed §3.3): nearest neighbour, N-dimensional linear
 * interpolation on a Delaunay triangulation (qhull), multiquadric radial
 * basis functions (eq. 3.6) with a linear polynomial tail, and a Bayesian-
 * regularised neural network (two tanh hidden layers, Levenberg-Marquardt,
 * MacKay's evidence framework, §3.3.3).
 *
 * Every estimator maps x in R^dim (dim <= ESTIMATE_MAX_DIM) to y in R^nout,
 * component-wise (each output is its own scalar function of x).
 *
 * Geometry common to all methods (estimate_fit):
 *   1. Inputs are normalised per dimension to [-1, 1] by the points' range
 *      (a dimension with zero spread keeps scale 1: it only centres).
 *   2. The normalised points' affine hull is found by SVD of the centred
 *      points: its dimension d is the number of singular values above
 *      ESTIMATE_RANK_TOL times the largest. A one-parameter sweep is a line
 *      (d = 1), n coincident points d = 0. Every method works on the d
 *      coordinates of the projection onto that subspace; a query's distance
 *      off the subspace makes it "extrapolated" (the data say nothing about
 *      that direction: every method is constant along it).
 *   3. The convex hull of the projected points: d = 1 an interval, d >= 2 a
 *      Delaunay triangulation (qhull "d Qt Qbb" + Qz/Qx), n = d + 1 the
 *      simplex itself. A query outside it is "extrapolated".
 *
 * Methods:
 *   NEAREST  the point nearest in normalised (full, unprojected) coordinates.
 *   LINEAR   barycentric interpolation on the simplex containing the query;
 *            outside the hull, linear extrapolation on the simplex whose
 *            smallest barycentric coordinate is largest (the nearest facet's
 *            simplex). d = 1: piecewise linear along the line, end segments
 *            extended. Exact on affine functions, inside and outside.
 *   RBF      f(z) = sum_i nu_i sqrt(1 + (eps r_i)^2) + c0 + c . z, with
 *            sum nu_i = 0 and sum nu_i z_i = 0 (the tail makes the system
 *            uniquely solvable for multiquadrics and makes extrapolation
 *            tend to a linear trend). eps chosen per model (shared by the
 *            outputs) by minimising Rippa's closed-form leave-one-out error
 *            e_k = a_k / (A^-1)_kk over a log grid ESTIMATE_RBF_EPS_MIN..MAX
 *            (in normalised units), summed over outputs each divided by its
 *            variance. Exact at the data sites.
 *   NEURAL   per output, a d-h1-h2-1 network (tanh, tanh, linear), outputs
 *            scaled to [-1, 1]; minimises beta E_D + alpha E_W (E_D = 1/2 sum
 *            of squared errors, E_W = 1/2 sum of squared weights) by
 *            Levenberg-Marquardt with the Gauss-Newton Hessian
 *            A = beta J^T J + alpha I; after every accepted step MacKay's
 *            re-estimation gamma = sum beta l_i / (beta l_i + alpha) over the
 *            eigenvalues l_i of J^T J, alpha = gamma / (2 E_W),
 *            beta = (N - gamma) / (2 E_D). Restarts from deterministic
 *            initial weights (seed + restart); the restart with the largest
 *            log evidence is kept. When N < W the LM step is solved in the
 *            N x N form (Woodbury).
 *
 * Outside the hull (every method but NEAREST), opt.extrap chooses:
 *   TREND    the method's own continuation (LINEAR's extended simplex, the
 *            RBF's linear tail, the network's tanh): the trend the points
 *            show, carried on.
 *   HOLD     each output takes the method's value at the hull's boundary:
 *            d = 1 the nearer end of the interval, d >= 2 the point where the
 *            ray from the points' centroid to the query leaves the hull
 *            (bisection). The governing parameters still change the
 *            physics; only the dependent parameters stop drifting.
 *   AUTO     per output, whichever of the two predicts the hull's own
 *            vertices better when each is left out and extrapolated to from
 *            the rest (squared error summed over up to
 *            ESTIMATE_EXTRAP_MAX_VALIDATE vertices; a tie, or fewer than 3
 *            points, where no trend can be tested, holds). The choice and
 *            both errors are reported (estimate_extrap_hold,
 *            estimate_extrap_errors).
 *
 * Leave-one-out (every method): with opt.loo set, estimate_fit stores the
 * error (estimate - value) at each point when the model is fitted without
 * it: for RBF by Rippa's closed form at the chosen eps; otherwise (and for
 * RBF where the closed form is undefined, n < d + 2) by refitting the whole
 * pipeline (normalisation, subspace, method) without the point, up to 400
 * points (NaN beyond), a point outside the others' hull extrapolated to as
 * opt.extrap decides for each output (the closed form is the RBF's trend);
 * the same refits serve AUTO's vertex test:
 * estimate_loo() gives them [n][nout], estimate_loo_rms() per output. A
 * point whose removal leaves nothing to fit from (n = 1) gets NaN.
 *
 * Ownership: estimate_fit copies x and y; the returned model is owned by the
 * caller (estimate_free). Pointers returned by the accessors live as long as
 * the model. A model is read-only after fit: estimate_eval on one model from
 * several threads is safe. No globals; qhull runs in a local qhT.
 *
 * Errors: NULL / negative return with a one-line message in err[n] (err may
 * be NULL). GSL return codes are checked (the caller turns GSL's abort
 * handler off).
 */
#ifndef FRAME_ESTIMATE_H
#define FRAME_ESTIMATE_H

#include <stddef.h>

#define ESTIMATE_MAX_DIM             8
#define ESTIMATE_MAX_POINTS          2000 /* RBF is O(n^3); linear keeps every simplex */
#define ESTIMATE_MAX_OUTPUTS         4096
#define ESTIMATE_RANK_TOL            1e-6 /* affine-hull rank: sigma_k > tol * sigma_max */
#define ESTIMATE_MERGE_TOL           1e-9 /* coincident points (normalised distance) are merged */
#define ESTIMATE_HULL_TOL            1e-9 /* barycentric / off-subspace tolerance (normalised units) */
#define ESTIMATE_RBF_EPS_MIN         0.02
#define ESTIMATE_RBF_EPS_MAX         20.0
#define ESTIMATE_RBF_EPS_GRID        41
#define ESTIMATE_EXTRAP_MAX_VALIDATE 32 /* hull vertices left out to choose AUTO's extrapolation */

typedef enum {
    ESTIMATE_NEAREST = 0,
    ESTIMATE_LINEAR,
    ESTIMATE_RBF,
    ESTIMATE_NEURAL,
    ESTIMATE_NMETHODS
} estimate_method;

typedef enum {
    ESTIMATE_EXTRAP_TREND = 0, /* the method's own continuation (the default of estimate_options_default) */
    ESTIMATE_EXTRAP_HOLD,
    ESTIMATE_EXTRAP_AUTO,
    ESTIMATE_NEXTRAP
} estimate_extrap;

const char *estimate_method_name(estimate_method m); /* "nearest", "linear", "rbf", "neural" */
const char *estimate_extrap_name(estimate_extrap e); /* "trend", "hold", "auto" */
int estimate_extrap_find(const char *name);          /* mode or -1 */
int estimate_method_find(const char *name);          /* method or -1 */

typedef struct {
    int loo;                    /* 1: compute leave-one-out errors at fit time */
    int extrap;                 /* estimate_extrap outside the hull (0 = TREND) */
    double rbf_eps;             /* > 0: fixed shape factor (normalised units); 0: by Rippa LOO */
    int nn_hidden1, nn_hidden2; /* 0: 8 and 8 */
    int nn_restarts;            /* 0: 3 */
    int nn_epochs;              /* 0: 300 LM iterations per restart */
    unsigned long nn_seed;      /* deterministic initial weights */
    /* [nout] or NULL: the outputs held outside the hull, as an earlier fit of
     * the same points chose them (estimate_extrap_hold). Given, AUTO's vertex
     * refits are skipped (the fit/evaluate split: a stored fit is rebuilt
     * with rbf_eps, hold and loo = 0 and evaluates bit for bit as the
     * original; estimate_extrap_errors then reports nothing). Read during
     * estimate_fit only. */
    const unsigned char *hold;
} estimate_options;

void estimate_options_default(estimate_options *o);

typedef struct estimate_model estimate_model;

/* x [n][dim], y [n][nout] row-major. opt NULL = defaults (no LOO). NULL on
 * failure with err[errn] filled: an allocation failure anywhere in the fit
 * (the refits for LOO and the extrapolation choice included) fails it with a
 * message starting with "out of memory" (engine_error_is_enomem, engine.h). */
estimate_model *estimate_fit(estimate_method m, const double *x, const double *y, int n, int dim, int nout,
                             const estimate_options *opt, char *err, size_t errn);
void estimate_free(estimate_model *m);

/* y[nout] at xq[dim]; *extrapolated (may be NULL) = 1 outside the convex hull
 * of the points (or off their affine subspace). ENGINE_EINVAL (engine.h) for a
 * non-finite query or estimate. Allocation-free. */
int estimate_eval(const estimate_model *m, const double *xq, double *y, int *extrapolated, char *err, size_t errn);

/* Whether xq lies in the convex hull of the model's points (1) or not (0). */
int estimate_inside(const estimate_model *m, const double *xq);

/* Points after merging coincident ones (values averaged), and the merged
 * index of input point i (LOO rows are per merged point). */
int estimate_npoints(const estimate_model *m);
int estimate_point_index(const estimate_model *m, int i);
int estimate_nout(const estimate_model *m);
int estimate_subspace_dim(const estimate_model *m); /* d, the affine-hull dimension */
estimate_method estimate_get_method(const estimate_model *m);
double estimate_rbf_shape(const estimate_model *m); /* eps used (RBF), else 0 */
/* The NN's effective number of parameters gamma and alpha, beta of output k (NaN if not NN or constant). */
int estimate_nn_hyper(const estimate_model *m, int k, double *gamma, double *alpha, double *beta);
/* [n][nout] leave-one-out errors (estimate minus value), or NULL without opt.loo. */
const double *estimate_loo(const estimate_model *m);
/* 1 if output k is held outside the hull (HOLD, or AUTO's choice), 0 if it
 * follows the trend. */
int estimate_extrap_hold(const estimate_model *m, int k);
/* AUTO: the number of hull vertices the choice was tested on, and output k's
 * RMS error at them extrapolated by trend and by hold (NaN without a test). */
int estimate_extrap_errors(const estimate_model *m, int k, double *trend_rms, double *hold_rms);
/* Root-mean-square of the LOO errors of output k over the points (NaN if none). */
double estimate_loo_rms(const estimate_model *m, int k);

#endif
