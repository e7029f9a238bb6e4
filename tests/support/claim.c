/* claim.c — see claim.h. */
#include "tests/support/claim.h"

#include <math.h>

int claim_hemi_of(const api_response *res, claim_hemi *h)
{
    json_t *rows = json_object_get(res->json, "levels_db");
    h->nel = (int)json_array_size(rows);
    h->naz = (int)json_array_size(json_array_get(rows, 0));
    if (h->nel * h->naz > CLAIM_MAX_DIRECTIONS) return -1;
    for (int i = 0; i < h->nel; i++)
        for (int j = 0; j < h->naz; j++)
            h->lv[i * h->naz + j] = json_number_value(json_array_get(json_array_get(rows, (size_t)i), (size_t)j));
    return 0;
}

static int hot_index(const claim_hemi *t)
{
    int n = t->nel * t->naz, hot = 0;
    for (int i = 1; i < n; i++)
        if (t->lv[i] > t->lv[hot]) hot = i;
    return hot;
}

double claim_share_better(const claim_hemi *truth, const double *a, const double *b)
{
    int n = truth->nel * truth->naz, hot = hot_index(truth), c = 0, better = 0;
    for (int i = 0; i < n; i++)
        if (truth->lv[i] >= truth->lv[hot] - 10) {
            c++;
            better += fabs(a[i] - truth->lv[i]) <= fabs(b[i] - truth->lv[i]);
        }
    return c ? (double)better / c : 0;
}

claim_errs claim_compare(const claim_hemi *truth, const double *est)
{
    int n = truth->nel * truth->naz, hot = hot_index(truth);
    claim_errs e = {fabs(est[hot] - truth->lv[hot]), 0, 0, 0, est};
    for (int i = 0; i < n; i++)
        if (truth->lv[i] >= truth->lv[hot] - 10) {
            double d = fabs(est[i] - truth->lv[i]);
            e.region_rms += d * d, e.region_max = fmax(e.region_max, d), e.nregion++;
        }
    e.region_rms = e.nregion ? sqrt(e.region_rms / e.nregion) : 0;
    return e;
}
