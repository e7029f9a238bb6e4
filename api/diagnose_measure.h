/* diagnose_measure.h — GET /models/{id}/diagnose on the measurement kinds
 * beyond time histories (issue 14): levels, blade-1 section loads and
 * tip-vortex centres.
 *
 * The residual is one vector over every kind, each entry normalised by its
 * own uncertainty as the identification does (api/identify_measure.h):
 * levels (model - measured) / sigma_db per measured metric or band, C_n M^2
 * (model - measured) / sigma, vortex centres the three components of
 * (nearest model point - measured) / (sigma_R R). Under "the model is
 * right" its entries are unit-variance noise, so ||r||^2 is chi-squared.
 *
 * Nuisance directions Z: the derivative of r with respect to each of the
 * model's searched parameters (report "searched", and T1c, T1s, D0 where a
 * condition has no time history: identification searches them there), per
 * condition unless the model is shared. Each candidate effect the model
 * lacks is switched on at trial settings of its own parameters; the
 * setting whose change d (off Z) explains most of r (leaning its way) is
 * kept with the derivatives there; explained = ||P r||^2 on those
 * directions, score = explained (already in units of the noise variance),
 * significant when score > dof + SCREEN_SIGNIFICANCE sqrt(2 dof) and the
 * share of the residual >= SCREEN_MIN_SHARE, as the pressure screening
 * (engine/ident/screen.h). The leading candidates are confirmed by a
 * damped Gauss-Newton re-fit of their parameters and the nuisance ones
 * (at most confirm_iterations evaluations); the residual left over is
 * "at the noise floor" unless ||r~||^2 - nu > SCREEN_SIGNIFICANCE sqrt(2 nu)
 * (nu = residuals - nuisance rank): for white unit noise a false alarm
 * rarer than 1e-8.
 *
 * api_diagnose_measure: 0 with *extra NULL when the dataset has no such
 * kind; 0 with *extra the measurement block for a dataset with time
 * histories too (api_diagnose_measure_merge adds it to the pressure
 * answer); else the whole answer into res and its status. */
#ifndef FRAME_API_DIAGNOSE_MEASURE_H
#define FRAME_API_DIAGNOSE_MEASURE_H

#include "api/api.h"

int api_diagnose_measure(api_ctx *ctx, const api_request *req, api_response *res, json_t **extra);

/* Adds the measurement block mx (stolen) to a time-history diagnosis
 * answer: "measurements", each candidate's measurement score beside its
 * own, and the candidates re-ranked by the summed score (independent data:
 * scores and dof add). */
void api_diagnose_measure_merge(json_t *answer, json_t *mx);

#endif
