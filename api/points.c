/* points.c — see points.h. */
#include "api/points.h"
#include "api/validate.h"
#include "engine/effects.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    api_point_set *s;
    int failed;
} load_ud;

static int point_cb(const db_point_row *p, void *u)
{
    load_ud *ud = u;
    api_point_set *s = ud->s;
    if (s->n >= API_POINTS_MAX) return 1;
    if (s->n == s->cap) {
        int cap = s->cap ? 2 * s->cap : 16;
        double *x = realloc(s->x, sizeof(double) * 4 * (size_t)cap);
        if (x) s->x = x;
        double *y = realloc(s->y, sizeof(double) * (size_t)s->np * (size_t)cap);
        if (y) s->y = y;
        long long *id = realloc(s->id, sizeof(long long) * (size_t)cap);
        if (id) s->id = id;
        char(*l)[64] = realloc(s->label, sizeof *s->label * (size_t)cap);
        if (l) s->label = l;
        if (!x || !y || !id || !l) return ud->failed = 2; /* out of memory */
        s->cap = cap;
    }
    double *x = s->x + 4 * (size_t)s->n, *y = s->y + (size_t)s->np * (size_t)s->n;
    x[0] = p->mu, x[1] = p->mach_hover, x[2] = p->ct, x[3] = p->lambda;
    effects_defaults(y, NULL);
    json_t *pj = p->params_json ? json_loads(p->params_json, 0, NULL) : NULL;
    api_invalid e;
    if (api_params_parse_stored_v(pj, "params", y, &e)) ud->failed = e.kind == API_P_UNAVAILABLE ? 2 : 1;
    json_decref(pj);
    s->id[s->n] = p->id;
    snprintf(s->label[s->n], sizeof s->label[s->n], "%s", p->label ? p->label : "");
    s->n++;
    return ud->failed;
}

int api_point_set_load(db_conn *c, long long model_id, api_point_set *s)
{
    memset(s, 0, sizeof *s);
    s->np = effects_param_count();
    load_ud ud = {s, 0};
    if (db_point_list(c, model_id, point_cb, &ud) != DB_OK || ud.failed) {
        api_point_set_free(s);
        return ud.failed == 2 ? -2 : -1;
    }
    return 0;
}

void api_point_set_free(api_point_set *s)
{
    free(s->x), free(s->y), free(s->id), free(s->label);
    memset(s, 0, sizeof *s);
}
