/* rotor_match.h — whether a model may be applied to a dataset: both of the
 * same rotor. A model's dependent parameters are identified for one rotor
 * geometry (blade count, radius, chord: the non-dimensional wake and loads
 * scale with them), so comparing, diagnosing or re-identifying it against
 * another rotor's records gives numbers without meaning. */
#ifndef FRAME_API_ROTOR_MATCH_H
#define FRAME_API_ROTOR_MATCH_H

#include "api/api.h"

/* Relative differences of radius and chord up to these are the same rotor
 * (the same rotor stored twice, rounded differently). */
#define API_ROTOR_RADIUS_TOL 0.01
#define API_ROTOR_CHORD_TOL  0.02

/* 0 when model_id's rotor and dataset_id's rotor are the same (the same
 * rotor row, or the same blade count, radius and chord within the
 * tolerances); otherwise a 422 problem in res naming both rotors, with
 * "model_rotor" and "dataset_rotor" members (name, blades, radius_m,
 * chord_m), the field being `field`. Returns res->status then. A model or
 * dataset that is not there: 0 (the caller's own lookup says 404). */
int api_rotor_check(db_conn *c, int64_t model_id, int64_t dataset_id, const char *field, api_response *res);

#endif
