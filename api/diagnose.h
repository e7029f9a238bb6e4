/* diagnose.h — GET /models/{id}/compare and GET /models/{id}/diagnose
 * (issue 6): a stored model against a measurement dataset, where it fails,
 * and which catalogued physical effect it lacks.
 *
 * Compare evaluates the model's identified parameters (per condition: the
 * point identified at that condition, or the nearest one, flagged
 * `extrapolated`) at every observer of the dataset and reports both time
 * histories, the residual (measured - modelled), the p-norm of eq. 3.1,
 * each metric's difference (modelled - measured), the correlation, the
 * residual energy per band (engine/signature.h), and a summary: worst
 * observers, directions and bands, each metric's trend against each
 * governing parameter (and M_AT = M_H (1 + mu)) measured beside modelled
 * (slope, intercept at zero, mismatch; seed Figs. 5.6-5.7), and the drift
 * of per-condition identified parameters against the governing parameters.
 *
 * Diagnose screens every effect the model does not include: the signal
 * directions it opens (switched on at trial values of its parameters, then
 * the derivatives at the best trial), with the loading harmonics and the
 * model's searched parameters projected out (they would re-adjust), give
 * the share of the residual energy it explains; the score is that energy
 * over the noise variance (a score / Lagrange-multiplier statistic,
 * chi-squared with `dof` degrees of freedom under "the effect is absent").
 * The leading candidates are confirmed by a short warm-started re-fit with
 * the effect on (harmonics solved by least squares at every trial).
 *
 * Query: dataset=ID (required), samples=N (16..4096, default: the records'
 * length up to 512), confirm=K (0..5 candidates re-fitted, default 2),
 * confirm_iterations=N (0..2000, default 120). */
#ifndef FRAME_API_DIAGNOSE_H
#define FRAME_API_DIAGNOSE_H

#include "api/api.h"

#define DIAGNOSE_TRIALS 24           /* trial settings of an effect's parameters in the screening */
#define DIAGNOSE_TRIALS_1D 96        /* ... of an effect with one parameter (log-spaced when it spans decades) */
#define DIAGNOSE_FINE 24             /* fine grid per parameter within one coarse spacing */
#define DIAGNOSE_GOLDEN 10           /* golden-section steps per parameter around the best trial */
#define DIAGNOSE_GN_STEPS 4          /* linearised (Gauss-Newton) steps before a confirmation */
#define DIAGNOSE_CONFIRM 2           /* candidates re-fitted by default */
#define DIAGNOSE_CONFIRM_ITER 120    /* Nelder-Mead iterations of a confirmation, default */
#define DIAGNOSE_SIGNIFICANCE 6.0    /* score above dof + this x sqrt(2 dof): beyond the noise floor */
#define DIAGNOSE_MIN_SHARE 0.05      /* ... and at least this share of the residual above the noise */

#endif
