/* points.h — a model's identified points as arrays, for the estimators
 * (POST /predict) and the bias-factor fit (POST /models/combine): the
 * governing parameters x [n][4] (mu, mach_hover, ct, lambda) and the full
 * parameter vectors y [n][np] (registry defaults where a point's params_json
 * leaves a parameter out), with each point's id and label, and the known
 * inputs of its condition (inputs_json) as further features where they vary.
 *
 * Ownership: the set owns its arrays (api_point_set_free). */
#ifndef FRAME_API_POINTS_H
#define FRAME_API_POINTS_H

#include "api/api.h"
#include "engine/engine.h"

#define API_POINTS_MAX 2000 /* ESTIMATE_MAX_POINTS */

typedef struct {
    int n, cap, np;
    double *x, *y;
    long long *id;
    char (*label)[64];
    /* The known inputs of each point's condition (issue 15, effects_input):
     * in[i] the full input vector (defaults where the point gives none),
     * given[i] which ones its condition gave. */
    double (*in)[ENGINE_MAX_INPUTS];
    unsigned char (*given)[ENGINE_MAX_INPUTS];
    /* The estimators' features (api_point_set_load fills them): the four
     * governing parameters, then every input that varies across the points,
     * each as (value - lo) / (hi - lo) of its declared range; xf [n][dim],
     * dim = 4 + nvary. nvary may exceed what the estimators take
     * (ESTIMATE_MAX_DIM - 4): the caller refuses such a model. */
    int dim, nvary;
    int vary[ENGINE_MAX_INPUTS];
    double *xf;
} api_point_set;

/* The feature vector g[dim] of condition c for the features vary[nvary]
 * (api_point_set's): its governing parameters and inputs (defaults where c
 * gives none). */
void api_point_features(const engine_condition *c, const int *vary, int nvary, double *g);

/* Model model_id's points into s (zeroed first), at most API_POINTS_MAX:
 * 0, -2 (ENGINE_ENOMEM) when memory runs out, or -1 when the store cannot
 * be read or a point's parameters do not parse (the set is freed). */
int api_point_set_load(db_conn *c, long long model_id, api_point_set *s);
void api_point_set_free(api_point_set *s);

/* The identified point of model_id nearest condition c (issue 15: /timehistory with model_id), in
 *     d^2 = sum_i ((g_i - p_i) / scale_i)^2 + sum_k (f_k(c) - f_k(p))^2
 * over the four governing parameters g and every known input k, f_k its feature (value - lo) / (hi - lo)
 * as the estimators take it (api_point_set), defaults where a condition gives none (an input name the
 * registry no longer has counts as not given). Without inputs this is db_point_nearest's metric and
 * answer (a tie keeps db_point_nearest's point). Exact on the R*Tree: the governing-nearest point's full
 * distance D bounds the answer's, so only the points within D of g in the governing parameters
 * (db_point_range) are looked at. */
typedef struct {
    int found, oom;
    long long id;
    double distance;              /* d above */
    char *params_json, *fit_json; /* malloc'd copies (or NULL) */
} api_point_near;
/* DB_OK with out filled (out->found 0: the model has no points; out->oom: a copy failed), or a DB status. */
int api_point_nearest(db_conn *c, long long model_id, const engine_condition *cond, const double scale[4],
                      api_point_near *out);
void api_point_near_free(api_point_near *p);

#endif
