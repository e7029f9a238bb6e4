/* claim.c — see claim.h. */
#include "tests/support/claim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int copy_cb(const db_point_row *r, void *u)
{
    claim_points *s = u;
    if (s->n < 8) {
        s->p[s->n] = *r;
        s->p[s->n].label = r->label ? strdup(r->label) : NULL;
        s->p[s->n].params_json = r->params_json ? strdup(r->params_json) : NULL;
        s->p[s->n].fit_json = r->fit_json ? strdup(r->fit_json) : NULL;
        s->n++;
    }
    return 0;
}

void claim_points_clear(claim_points *s)
{
    for (int i = 0; i < s->n; i++) db_point_clear(&s->p[i]);
    s->n = 0;
}

int claim_points_of(db_store *store, long long model_id, claim_points *s)
{
    char err[256];
    db_conn *c = db_conn_get(store, err, sizeof err);
    memset(s, 0, sizeof *s);
    return c && db_point_list(c, model_id, copy_cb, s) == DB_OK ? 0 : -1;
}

long long claim_model_with(db_store *store, long long model_id, const int *which, int k)
{
    char err[256];
    db_conn *c = db_conn_get(store, err, sizeof err);
    db_model_row m = {0};
    claim_points all;
    if (!c || k > 8 || db_model_get(c, model_id, &m) != DB_OK) return -1;
    if (claim_points_of(store, model_id, &all)) {
        db_model_clear(&m);
        return -1;
    }
    db_point_row sel[8];
    for (int i = 0; i < k; i++) sel[i] = all.p[which[i]];
    db_model_row nm = m;
    nm.id = 0;
    nm.name = (char *)"subset of a model (test)";
    long long id = db_model_put_points(c, &nm, sel, (size_t)k, err, sizeof err);
    db_model_clear(&m);
    claim_points_clear(&all);
    return id > 0 ? id : -1;
}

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
