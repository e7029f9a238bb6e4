/* points.h — a model's identified points as arrays, for the estimators
 * (POST /predict) and the bias-factor fit (POST /models/combine): the
 * governing parameters x [n][4] (mu, mach_hover, ct, lambda) and the full
 * parameter vectors y [n][np] (registry defaults where a point's params_json
 * leaves a parameter out), with each point's id and label.
 *
 * Ownership: the set owns its arrays (api_point_set_free). */
#ifndef FRAME_API_POINTS_H
#define FRAME_API_POINTS_H

#include "api/api.h"

#define API_POINTS_MAX 2000 /* ESTIMATE_MAX_POINTS */

typedef struct {
    int n, cap, np;
    double *x, *y;
    long long *id;
    char (*label)[64];
} api_point_set;

/* Model model_id's points into s (zeroed first), at most API_POINTS_MAX:
 * 0, -2 (ENGINE_ENOMEM) when memory runs out, or -1 when the store cannot
 * be read or a point's parameters do not parse (the set is freed). */
int api_point_set_load(db_conn *c, long long model_id, api_point_set *s);
void api_point_set_free(api_point_set *s);

#endif
