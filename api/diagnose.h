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

/* The screening's numerics and their defaults (trials, fine grid,
 * golden-section and Gauss-Newton steps, significance; confirm and
 * confirm_iterations default to SCREEN_CONFIRM and SCREEN_CONFIRM_ITER)
 * are engine/ident/screen.h's. */

#endif
