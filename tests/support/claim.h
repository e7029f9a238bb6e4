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

/* levels_db of res into h; -1 when the grid exceeds CLAIM_MAX_DIRECTIONS. */
int claim_hemi_of(const api_response *res, claim_hemi *h);
claim_errs claim_compare(const claim_hemi *truth, const double *est);
/* Share of the region where a's error is at most b's. */
double claim_share_better(const claim_hemi *truth, const double *a, const double *b);

#endif
