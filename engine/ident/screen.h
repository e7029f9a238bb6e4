/*
 * screen.h — screening the physical effects a model lacks against its
 * residual (the numerics of GET /models/{id}/diagnose, api/diagnose.h).
 *
 * Per set of conditions sharing one parameter vector:
 *   r      the residual with the loading harmonics re-solved at the model's
 *          nonlinear parameters (so r is orthogonal to them);
 *   Z      the nuisance directions: the loading-harmonic basis and the
 *          derivative of the model with respect to each searched parameter
 *          (they would re-adjust in a re-fit, so what they can absorb is
 *          not credited to the candidate);
 *   D      the candidate's directions: the change of the model when the
 *          effect is switched on, at trial settings of its own parameters
 *          (defaults, then a Halton sequence over their bounds, logarithmic
 *          for bounds spanning two decades), refined by a fine grid and a
 *          golden-section search per parameter, keeping the setting that
 *          explains most with r leaning its way, plus the derivatives with
 *          respect to its parameters there;
 *   explained = ||P r||^2 with P the projection onto (I - P_Z) D.
 * Over all sets: share = explained / ||r||^2, the score explained / sigma^2
 * (a score / Lagrange-multiplier statistic, chi-squared with dof = the
 * directions kept when the effect is absent and the noise white with
 * variance sigma^2) and reduction = 1 - sqrt(1 - share). The leading
 * candidates are confirmed: a few Gauss-Newton steps on the candidate's
 * parameters (screen_gauss_newton), then the caller's re-fit.
 *
 * The model is the caller's: screen_model's eval evaluates a set at a
 * parameter vector (the identification solver in api/), so this module
 * knows nothing of datasets or stores. Parameter vectors and switches are
 * indexed as engine/effects.h's registry.
 *
 * Ownership: screen_run allocates the result's arrays (screen_result_free);
 * everything in screen_problem is borrowed for the call. Single-threaded:
 * the callbacks are called from the caller's thread.
 *
 * Errors: ENGINE_OK, ENGINE_ENOMEM, ENGINE_EINVAL (bad problem, or the
 * model cannot be evaluated at its own parameters), with err[n] filled.
 */
#ifndef FRAME_SCREEN_H
#define FRAME_SCREEN_H

#include "engine/signal/signature.h"

#include <stddef.h>

/* Defaults of screen_options. */
#define SCREEN_TRIALS        24   /* trial settings of an effect's parameters in the screening */
#define SCREEN_TRIALS_1D     96   /* ... of an effect with one parameter (log-spaced when it spans decades) */
#define SCREEN_FINE          24   /* fine grid per parameter within one coarse spacing */
#define SCREEN_GOLDEN        10   /* golden-section steps per parameter around the best trial */
#define SCREEN_GN_STEPS      4    /* linearised (Gauss-Newton) steps before a confirmation */
#define SCREEN_CONFIRM       2    /* candidates re-fitted */
#define SCREEN_CONFIRM_ITER  120  /* iterations of a confirmation re-fit */
#define SCREEN_SIGNIFICANCE  6.0  /* score above dof + this x sqrt(2 dof): beyond the noise floor */
#define SCREEN_MIN_SHARE     0.05 /* ... and at least this share of the residual above the noise */
#define SCREEN_CONFIRM_SHARE 0.01 /* a candidate explaining less is not confirmed */
#define SCREEN_LOW_BP        5    /* blade-passage harmonics 1..this in the coarse search's second key */

/* An effect's own parameters screened (those with a range), at most. */
#define SCREEN_MAX_PARAMS (SIGNATURE_MAX_DIRS - 1)
#define SCREEN_MAX_SEARCH 256 /* the model's searched parameters, at most */

typedef struct {
    int trials, trials_1d, fine, golden, gn_steps;
    int confirm, confirm_iterations;
    double significance, min_share, confirm_share;
    int low_bp;
} screen_options;

void screen_options_default(screen_options *o);

/* ---- the problem ---- */

/* What an evaluation leaves: pointers into the caller's buffers, valid
 * until its next evaluation of the same set. */
typedef struct {
    const double *model; /* [rows] the model */
    const double *meas;  /* [rows] the measurement (as aligned to the model) */
    const double *basis; /* [nbasis][rows] column-major: loading-harmonic basis of the last solve */
    int nbasis;
} screen_view;

typedef struct {
    void *ctx;
    /* Evaluates set `set` at params with the switches effects. solve = 1:
     * the loading harmonics are solved first (written into solved, which may
     * be NULL or equal params); 0: params as given. Fills *view (may be
     * NULL). Returns the error the model minimises; NAN on failure. */
    double (*eval)(void *ctx, int set, const double *params, const unsigned char *effects, int solve, double *solved,
                   screen_view *view);
    /* The confirmation re-fit of params[idx[0..n)] within [lo, hi], warm
     * started at params (in/out), at most iters iterations; its error. May
     * be NULL (no re-fit: the error after the Gauss-Newton steps counts). */
    double (*refit)(void *ctx, int set, double *params, const unsigned char *effects, const int *idx, int n,
                    const double *lo, const double *hi, int iters);
} screen_model;

/* One set: its records (ncond groups of nobs[c] records of samples[c]
 * samples, in row order) and the model's vector on it. */
typedef struct {
    size_t rows; /* sum over c of nobs[c] * samples[c] */
    int ncond;
    const int *nobs, *samples; /* [ncond] */
    const double *params;      /* [effects_param_count()] */
} screen_set;

typedef struct {
    int nsets;
    const screen_set *sets;       /* [nsets] */
    int blades;                   /* main-rotor blades (blade-passage harmonic k = rotor harmonic k b) */
    const unsigned char *effects; /* [effects_count()] the model's switches: candidates are those off */
    int has_tail;                 /* the rotor has tail-rotor geometry (else tail_rotor is not applicable) */
    const int *search;            /* [nsearch] the model's searched (nonlinear) parameters */
    int nsearch;
    double noise2; /* sum over all rows of the noise variance */
    int has_noise; /* 0: the noise is unknown (no score) */
    screen_model model;
} screen_problem;

/* ---- the result ---- */

typedef struct {
    int effect, applicable, nidx;
    char why[160];               /* why it is not applicable */
    int idx[SIGNATURE_MAX_DIRS]; /* its screened parameters (indices into the vector) */
    double lo[SIGNATURE_MAX_DIRS], hi[SIGNATURE_MAX_DIRS];
    int logscale[SIGNATURE_MAX_DIRS];
    double *best;      /* [nsets][nidx] best trial values */
    double *amplitude; /* [nsets] fitted scale of the switched-on change (1 = as predicted) */
    double explained, dof, score, share, above_noise, reduction;
    double *proj;             /* [rows] the part of the residual it explains, stacked over sets */
    double confirmed;         /* NAN: not confirmed; else the re-fit's error summed over sets */
    double *confirmed_params; /* [nidx] of the first set, after the confirmation */
    int significant;
} screen_candidate;

typedef struct {
    int ncand;
    screen_candidate *cand; /* applicable first, then by explained energy, descending */
    size_t rows;
    double *resid;          /* [rows] r stacked over sets */
    double residual_energy; /* ||r||^2 */
    double noise_energy;    /* the noise's expected share of it (nuisance directions removed) */
    double base_error;      /* the model's error with the harmonics re-solved, summed over sets */
} screen_result;

/* Screens every effect the model lacks and confirms the leading ones
 * (o: NULL for the defaults). */
int screen_run(const screen_problem *P, const screen_options *o, screen_result *out, char *err, size_t n);
void screen_result_free(screen_result *r);

/* ---- the numerical pieces, for tests and other callers ---- */

/* The first n points (index 1, 2, ...: the origin is skipped) of the
 * dim-dimensional Halton sequence (radical inverses in the first dim
 * primes; gsl_qrng_halton) into u[n][dim]. ENGINE_OK, ENGINE_EINVAL
 * (dim < 1 or > 1229, n < 0), ENGINE_ENOMEM. */
int screen_halton(int n, int dim, double *u);

/* Solves A x = b for a symmetric positive-definite n x n A (row-major,
 * overwritten by its Cholesky factor); b[n] receives x. ENGINE_OK, or
 * ENGINE_EINVAL when A is not positive definite or not finite. The caller
 * must have turned GSL's abort handler off (engine/ident/fit.h). */
int screen_spd_solve(double *A, double *b, int n);

/* Golden-section search for a maximum of f on [a, b] in units u: iters
 * steps, each evaluating both interior points afresh (f may be noisy, so
 * nothing is reused) and keeping the sub-interval of the larger. *fbest
 * (in/out) is the best value seen; whenever a point is strictly better,
 * *ubest and *fbest take it. Returns 1 when a point improved on the
 * incoming *fbest, else 0. */
int screen_golden_max(double (*f)(void *ctx, double u), void *ctx, double a, double b, int iters, double *ubest,
                      double *fbest);

/* Gauss-Newton on x[n] for min || (I - P_Z)(r - d(x)) ||^2 with Z the
 * orthonormal nuisance Q[nq][rows] (column-major) and d's Jacobian by
 * forward differences (step rel_step x_j where logscale[j], else
 * abs_step (hi_j - lo_j); backward at the upper bound). Each step solves
 * the normal equations (with 1e-9 of their largest diagonal added, so a
 * flat direction cannot blow up), clamps to [lo, hi], and is kept while
 * error(x) falls; at most steps steps. */
typedef struct {
    int n;
    const double *lo, *hi; /* [n] */
    const int *logscale;   /* [n] (may be NULL: all linear) */
    double rel_step, abs_step;
    const double *Q; /* [nq][rows] */
    int nq;
    const double *r; /* [rows] */
    size_t rows;
    /* d(x) into d[rows]; 0, or negative when it cannot be evaluated */
    int (*change)(void *ctx, const double *x, double *d);
    /* the error the steps must decrease; NAN on failure */
    double (*error)(void *ctx, const double *x);
    void *ctx;
    double *D, *scratch; /* workspaces [(n + 1) * rows] each */
} screen_gn_problem;

/* Returns the steps kept (>= 0); x (in/out) the last kept point, *err_out
 * (may be NULL) its error. */
int screen_gauss_newton(const screen_gn_problem *g, double *x, int steps, double *err_out);

#endif
