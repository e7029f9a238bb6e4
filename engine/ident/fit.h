/*
 * fit.h — error metrics (seed eqs. 3.1-3.2), phase alignment, the linear
 * least-squares part of identification, per-observer reports and a bounded
 * local refinement.
 *
 * Ownership: fit_shift_alloc and fit_linear_alloc return workspaces the
 * caller frees with fit_shift_free / fit_linear_free; one per thread. Every
 * array argument is borrowed for the duration of the call only. No globals
 * except one static mutex guarding FFTW planning (FFTW's planner is not
 * thread-safe; fftw_execute_dft_r2c/c2r on distinct plans and arrays are), so
 * fit_shift_alloc/free are safe from any thread. NOTE: engine/metrics.c
 * guards its own plans with its own mutex; FFTW needs one lock for every
 * planner call in the process, so the two modules' allocs must not run
 * concurrently until the engine shares one lock.
 *
 * Errors: int functions return 0 on success, a negative value on bad input
 * or a numerical failure (writing a one-line reason into err[n] where there
 * is an err argument). GSL is called only with checked shapes; the caller
 * (the server's main) is expected to call gsl_set_error_handler_off() once
 * at start-up so that no GSL error can abort the process; this library
 * never changes the handler itself.
 */
#ifndef FRAME_FIT_H
#define FRAME_FIT_H

#include <stddef.h>

/* ---- eq. 3.1: time-domain error of one observer ----
 * The discrete, time-normalised generalised p-norm of d = model - meas over
 * one revolution of n uniform samples,
 *     ||e||_p = ( (1/n) sum_k |d_k|^p )^(1/p)          [Pa]
 * i.e. eq. 3.1 divided by T^(1/p) (rectangle rule, dt = T/n), so that p = 1
 * is the mean absolute error, p = 2 the RMS error and p = INFINITY the
 * maximum |d_k| (the limit p -> inf). Computed scaled by max|d| so large p
 * neither overflows nor underflows. p >= 1; NaN on bad arguments. */
double fit_pnorm(const double *model, const double *meas, int n, double p);

/* ---- eq. 3.2: multi-observer objective ----
 *     F = sum_k w_k ||e||_p^k
 * exactly as the seed writes it: a weighted sum of the per-observer norms,
 * the weights not normalised. w NULL = every weight 1. NaN on bad input. */
double fit_combined(const double *norms, const double *w, int nobs);

/* ---- phase alignment for phase_reference "unknown" ---- */
typedef struct fit_shift_workspace fit_shift_workspace;

fit_shift_workspace *fit_shift_alloc(int n, char *err, size_t errn); /* 4 <= n <= 1<<20 */
void fit_shift_free(fit_shift_workspace *ws);

/* The circular delay s (samples, in (-n/2, n/2]) of the model that best
 * matches the measurement: s maximises the circular cross-correlation
 *     c(s) = sum_k meas[k] model[k - s]
 * computed by FFTW (c = IDFT(MEAS conj(MODEL))). The integer peak is refined
 * by a parabola through the three samples around it, then polished by up to
 * 8 Newton steps on the band-limited (trigonometric) interpolant of c,
 * accepted only if they stay within one sample of the integer peak.
 * corr (may be NULL) receives Pearson's correlation coefficient between the
 * measurement and the model delayed by s. shifted (may be NULL) [n]
 * receives that delayed model (fit_shift_apply). */
int fit_best_shift(fit_shift_workspace *ws, const double *model, const double *meas, double *shift, double *corr,
                   double *shifted);

/* out[k] = in(k - s): circular delay by s samples (any real s), by the FFT
 * phase ramp exp(-2 pi i j s / n) (band-limited interpolation; the Nyquist
 * bin of even n is multiplied by cos(pi s) to keep the signal real, so a
 * delay by s then -s is the identity only for signals without Nyquist
 * content). out may equal in. */
int fit_shift_apply(fit_shift_workspace *ws, const double *in, double s, double *out);

/* ---- linear least squares for the loading harmonics ----
 * Minimises over c[m]
 *     sum_i w_i |target_i - sum_j basis[j N + i] c_j|^p
 * (basis column-major: column j = the concatenated signals of all observers
 * for unit harmonic j, as engine_loading_basis returns it; row weights w_i
 * >= 0, NULL = 1; use fit_row_weights to spread per-observer weights).
 * p = 2: one SVD of W^(1/2) X (gsl_multifit_linear_svd) and the Tikhonov
 * solution (gsl_multifit_linear_solve) of
 *     min ||W^(1/2)(X c - y)||^2 + (reg sigma_max)^2 ||c||^2,
 * reg (fit_linear_set_regularization, default 0) relative to the largest
 * singular value so it is scale-free. reg = 0: plain least squares by
 * gsl_multifit_linear_tsvd (column-balanced SVD; singular values below
 * 1e-12 of the largest are dropped, so a rank-deficient basis still gives a
 * finite answer).
 * p != 2 (p >= 1): iteratively reweighted least squares from the p = 2
 * solution, weights w_i max(|r_i|, eps)^(p-2) with eps = 1e-6 of the RMS
 * target (so p = 1 stays bounded at zero residuals), at most
 * FIT_IRLS_MAX_ITER SVD solves, stopping when the coefficients change by
 * less than 1e-10 relative. Minimising the sum of p-th powers is eq. 3.2
 * raised to the p-th power per observer (identical minimiser for one
 * observer; for several it is the standard separable form).
 * residual_norm (may be NULL) = (sum_i w_i |r_i|^p / sum_i w_i)^(1/p), which
 * for unit weights is fit_pnorm over all N rows.
 * Allocation-free after fit_linear_alloc. N >= m >= 1. */
#define FIT_IRLS_MAX_ITER 50
typedef struct fit_linear_workspace fit_linear_workspace;

fit_linear_workspace *fit_linear_alloc(int N, int m);
void fit_linear_free(fit_linear_workspace *ws);
int fit_linear_set_regularization(fit_linear_workspace *ws, double reg); /* reg >= 0 */
int fit_linear_solve(fit_linear_workspace *ws, const double *basis, const double *target, const double *row_weights,
                     double p, double *coef, double *residual_norm);
/* IRLS iterations (SVD solves) of the last fit_linear_solve. */
int fit_linear_iterations(const fit_linear_workspace *ws);

/* row_w[k * samples + i] = obs_w[k] (obs_w NULL = 1). */
void fit_row_weights(const double *obs_w, int nobs, int samples, double *row_w);

/* ---- per-observer report (model - measured) ---- */
typedef struct {
    double pnorm; /* eq. 3.1 as fit_pnorm, Pa */
    double d_oaspl_db, d_bvispl_db, d_lfspl_db, d_dba;
    double d_peak_to_peak_pa;
    double corr; /* Pearson correlation coefficient (no shift) */
} fit_report;

/* Metrics by engine_metrics_compute_blades (harmonics of the blade passage
 * for `blades`; fit_observer_report counts rotor harmonics, blades = 1).
 * A level difference is NaN where a level is -inf (a silent band). */
int fit_observer_report(const double *model, const double *meas, int n, double period_s, double p, fit_report *rep);
int fit_observer_report_blades(const double *model, const double *meas, int n, double period_s, int blades, double p,
                               fit_report *rep);

/* ---- bounded local refinement (GSL nmsimplex2) ----
 * Minimises f over the box [lo, hi] from x (in/out, clamped into the box
 * first). The simplex works in unit coordinates u = (x - lo)/(hi - lo) with
 * an initial step FIT_NM_STEP (a fraction of each range). Bounds: f is
 * evaluated at the point clamped into the box, plus a penalty
 * (1 + |f|) 1e3 sum (u - clamp(u))^2 outside it, so the simplex is pushed
 * back and the answer always lies in the box; a non-finite f counts as
 * 1e300. Stops when the simplex size (gsl_multimin_fminimizer_size, in unit
 * coordinates) < tol, or when the best value has not decreased for
 * FIT_NM_STALL x dim iterations (a simplex on a floating-point-flat floor
 * cannot shrink further), or after max_iter iterations. Writes the best clamped
 * x and fx = f(x). Returns 0 when converged, 1 when max_iter was reached, a
 * negative value on bad input or failure. Allocates the GSL minimiser per
 * call (not for hot loops). dim <= FIT_NM_MAX_DIM. */
#define FIT_NM_STEP    0.1
#define FIT_NM_STALL   50
#define FIT_NM_MAX_DIM 256
int fit_refine_nelder_mead(int dim, double *x, const double *lo, const double *hi,
                           double (*f)(const double *x, void *ud), void *ud, int max_iter, double tol, double *fx);

#endif
