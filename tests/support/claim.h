/* claim.h — the comparison behind the seed's §5.2 claim, shared by
 * tests/api/test_predict.c (coarse grid, asserted) and
 * tests/bench/bench_predict.c (5 deg grid, reported): a BVISPL hemisphere
 * from a /hemisphere or /predict response, and an estimate's errors against
 * the truth at the truth's hot spot and over the region within 10 dB of its
 * maximum. */
#ifndef FRAME_TEST_CLAIM_H
#define FRAME_TEST_CLAIM_H

#include "api/api.h"

#define CLAIM_MAX_DIRECTIONS (19 * 72)

typedef struct {
    int nel, naz;
    double lv[CLAIM_MAX_DIRECTIONS];
} claim_hemi;

typedef struct {
    double hot, region_rms, region_max;
    int nregion;
    const double *err_at; /* not owned */
} claim_errs;

/* The identified points of a model, copied (owned; claim_points_clear). */
typedef struct {
    int n;
    db_point_row p[8];
} claim_points;

/* Model model_id's points in insertion order (at most 8); 0 or -1. */
int claim_points_of(db_store *store, long long model_id, claim_points *s);
void claim_points_clear(claim_points *s);
/* A new model with model_id's rotor and effects and the points which[0..k)
 * of it; the new id, or -1. */
long long claim_model_with(db_store *store, long long model_id, const int *which, int k);

/* The §5.2 claim on the demo Bell 206B3 model (id 1, points -3, -6, -7.5,
 * -9 deg; truth = the model at its own points): interpolation to -7.5 deg
 * from -3, -6, -9 and extrapolation to -3 deg from -6, -9, physics-based
 * (/predict) against the conventional energy interpolation. */
typedef struct {
    double truth_hot_db;
    int hot_az_deg, hot_el_deg;
    claim_errs interp_linear, interp_rbf, interp_conv; /* -7.5 from -3, -6, -9 */
    claim_errs extrap_auto, extrap_trend, extrap_conv; /* -3 from -6, -9 (linear estimator) */
    int interp_extrapolated, extrap_extrapolated;      /* /predict's flag (0, 1 expected) */
    int conv_interp_extrapolated, conv_extrap_extrapolated;
    double share_interp, share_extrap; /* region share where physics (linear; auto) <= conventional */
} claim_result;

/* Runs the comparison on a step_deg grid with samples per revolution and
 * prints the table; 0, or -1 with a message on stderr. */
int claim_seed_run(api_ctx *ctx, int step_deg, int samples, claim_result *r);

/* levels_db of res into h; -1 when the grid exceeds CLAIM_MAX_DIRECTIONS. */
int claim_hemi_of(const api_response *res, claim_hemi *h);
claim_errs claim_compare(const claim_hemi *truth, const double *est);
/* Share of the region where a's error is at most b's. */
double claim_share_better(const claim_hemi *truth, const double *a, const double *b);

#endif
