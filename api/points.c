/* points.c — see points.h. */
#include "api/points.h"
#include "api/validate.h"
#include "engine/effects.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    api_point_set *s;
    int failed;
} load_ud;

/* Input k's value v as a feature: by its declared range (a zero range only centres). */
static double input_feature(int k, double v)
{
    const effects_input *d = effects_input_get(k);
    return d->hi > d->lo ? (v - d->lo) / (d->hi - d->lo) : v - d->lo;
}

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
        double(*in)[ENGINE_MAX_INPUTS] = realloc(s->in, sizeof *s->in * (size_t)cap);
        if (in) s->in = in;
        unsigned char(*g)[ENGINE_MAX_INPUTS] = realloc(s->given, sizeof *s->given * (size_t)cap);
        if (g) s->given = g;
        if (!x || !y || !id || !l || !in || !g) return ud->failed = 2; /* out of memory */
        s->cap = cap;
    }
    double *x = s->x + 4 * (size_t)s->n, *y = s->y + (size_t)s->np * (size_t)s->n;
    x[0] = p->mu, x[1] = p->mach_hover, x[2] = p->ct, x[3] = p->lambda;
    effects_defaults(y, NULL);
    json_t *pj = p->params_json ? json_loads(p->params_json, 0, NULL) : NULL;
    api_invalid e;
    if (api_params_parse_stored_v(pj, "params", y, &e)) ud->failed = e.kind == API_P_UNAVAILABLE ? 2 : 1;
    json_decref(pj);
    /* the inputs its condition gave (a stored name no effect declares now fails the set: the effect is missing) */
    engine_condition ic;
    memset(&ic, 0, sizeof ic);
    json_t *ij = p->inputs_json ? json_loads(p->inputs_json, 0, NULL) : NULL;
    if ((p->inputs_json && !ij) || api_inputs_parse_v(ij, "inputs", &ic, &e)) ud->failed = 1;
    json_decref(ij);
    effects_inputs_resolve(ic.inputs, ic.input_given, s->in[s->n]);
    memcpy(s->given[s->n], ic.input_given, sizeof s->given[s->n]);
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
    /* an input is a feature where the points disagree on it */
    for (int k = 0, ni = effects_input_count(); k < ni && s->n > 0; k++) {
        int varies = 0;
        for (int i = 1; i < s->n; i++) varies |= s->in[i][k] != s->in[0][k];
        if (varies) s->vary[s->nvary++] = k;
    }
    s->dim = 4 + s->nvary;
    s->xf = malloc(sizeof(double) * (size_t)s->dim * (size_t)(s->n > 0 ? s->n : 1));
    if (!s->xf) {
        api_point_set_free(s);
        return -2;
    }
    for (int i = 0; i < s->n; i++) {
        double *g = s->xf + (size_t)s->dim * (size_t)i;
        memcpy(g, s->x + 4 * (size_t)i, 4 * sizeof(double));
        for (int v = 0; v < s->nvary; v++) g[4 + v] = input_feature(s->vary[v], s->in[i][s->vary[v]]);
    }
    return 0;
}

void api_point_features(const engine_condition *c, const int *vary, int nvary, double *g)
{
    double in[ENGINE_MAX_INPUTS];
    effects_inputs_resolve(c->inputs, c->input_given, in);
    g[0] = c->mu, g[1] = c->mach_hover, g[2] = c->ct, g[3] = c->lambda;
    for (int v = 0; v < nvary; v++) g[4 + v] = input_feature(vary[v], in[vary[v]]);
}

void api_point_set_free(api_point_set *s)
{
    free(s->x), free(s->y), free(s->id), free(s->label), free(s->in), free(s->given), free(s->xf);
    memset(s, 0, sizeof *s);
}

/* ---- the nearest point, inputs included ---- */

typedef struct {
    const double *g, *scale, *fq; /* query: governing parameters, scales, input features */
    int ni, first;                /* input count; 1 while the first (governing-nearest) row is read */
    api_point_near *out;
    double best_d2;
} near_ud;

/* The point's full squared distance to the query. */
static double near_d2(const near_ud *u, const db_point_row *p)
{
    const double pg[4] = {p->mu, p->mach_hover, p->ct, p->lambda};
    double d2 = 0;
    for (int i = 0; i < 4; i++) d2 += ((u->g[i] - pg[i]) / u->scale[i]) * ((u->g[i] - pg[i]) / u->scale[i]);
    double val[ENGINE_MAX_INPUTS] = {0}, in[ENGINE_MAX_INPUTS];
    unsigned char given[ENGINE_MAX_INPUTS] = {0};
    json_t *ij = p->inputs_json ? json_loads(p->inputs_json, 0, NULL) : NULL;
    const char *key;
    json_t *v;
    json_object_foreach(ij, key, v)
    {
        int k = effects_input_index(key);
        if (k >= 0 && k < ENGINE_MAX_INPUTS && json_is_number(v)) val[k] = json_number_value(v), given[k] = 1;
    }
    json_decref(ij);
    effects_inputs_resolve(val, given, in);
    for (int k = 0; k < u->ni; k++) {
        double d = u->fq[k] - input_feature(k, in[k]);
        d2 += d * d;
    }
    return d2;
}

static int near_cb(const db_point_row *p, void *ud)
{
    near_ud *u = ud;
    double d2 = near_d2(u, p);
    if (!u->first && !(d2 < u->best_d2)) return 0; /* a tie keeps the earlier point */
    api_point_near *o = u->out;
    free(o->params_json), free(o->fit_json);
    o->found = 1;
    o->id = p->id;
    o->distance = sqrt(d2);
    o->params_json = p->params_json ? strdup(p->params_json) : NULL;
    o->fit_json = p->fit_json ? strdup(p->fit_json) : NULL;
    o->oom = (p->params_json && !o->params_json) || (p->fit_json && !o->fit_json);
    u->best_d2 = d2;
    u->first = 0;
    return o->oom;
}

int api_point_nearest(db_conn *c, long long model_id, const engine_condition *cond, const double scale[4],
                      api_point_near *out)
{
    memset(out, 0, sizeof *out);
    const double g[4] = {cond->mu, cond->mach_hover, cond->ct, cond->lambda};
    const int ni = effects_input_count() < ENGINE_MAX_INPUTS ? effects_input_count() : ENGINE_MAX_INPUTS;
    double in[ENGINE_MAX_INPUTS], fq[ENGINE_MAX_INPUTS];
    effects_inputs_resolve(cond->inputs, cond->input_given, in);
    for (int k = 0; k < ni; k++) fq[k] = input_feature(k, in[k]);
    near_ud u = {g, scale, fq, ni, 1, out, 0};
    int rc = db_point_nearest(c, model_id, g, scale, 1, near_cb, &u);
    if (rc != DB_OK || !out->found || out->oom || u.best_d2 == 0) return rc;
    /* a nearer point in the full metric lies within D of g in the governing parameters alone */
    const double r = sqrt(u.best_d2) * (1 + 1e-9);
    double lo[4], hi[4];
    for (int i = 0; i < 4; i++) lo[i] = g[i] - r * scale[i], hi[i] = g[i] + r * scale[i];
    return db_point_range(c, model_id, lo, hi, near_cb, &u);
}

void api_point_near_free(api_point_near *p)
{
    free(p->params_json), free(p->fit_json);
    memset(p, 0, sizeof *p);
}
