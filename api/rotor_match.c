/* rotor_match.c — see rotor_match.h. */
#include "api/rotor_match.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char name[128];
    int blades;
    double radius_m, chord_m; /* chord: NAN when given as sections only */
} rotor_id;

/* Rotor row rid as a rotor_id: 0, or -1 when it cannot be read. */
static int rotor_read(db_conn *c, int64_t rid, rotor_id *r)
{
    char *name = NULL, *doc = NULL;
    if (db_rotor_get(c, rid, &name, &doc) != DB_OK) return -1;
    json_t *j = doc ? json_loads(doc, 0, NULL) : NULL;
    const char *jn = json_string_value(json_object_get(j, "name"));
    snprintf(r->name, sizeof r->name, "%s", jn ? jn : name ? name : "");
    r->blades = (int)json_integer_value(json_object_get(j, "blades"));
    r->radius_m =
        json_is_number(json_object_get(j, "radius_m")) ? json_number_value(json_object_get(j, "radius_m")) : NAN;
    r->chord_m = json_is_number(json_object_get(j, "chord_m")) ? json_number_value(json_object_get(j, "chord_m")) : NAN;
    json_decref(j);
    free(name);
    free(doc);
    return 0;
}

static int near(double a, double b, double tol)
{
    if (isnan(a) || isnan(b)) return 1; /* not given on one side: not a difference we can see */
    return fabs(a - b) <= tol * fmax(fabs(a), fabs(b));
}

static json_t *rotor_json(const rotor_id *r)
{
    json_t *o = json_pack("{s:s,s:i}", "name", r->name, "blades", r->blades);
    json_object_set_new(o, "radius_m", isnan(r->radius_m) ? json_null() : json_real(r->radius_m));
    json_object_set_new(o, "chord_m", isnan(r->chord_m) ? json_null() : json_real(r->chord_m));
    return o;
}

static void describe(char *out, size_t n, const rotor_id *r)
{
    snprintf(out, n, "\"%s\" (%d blades, R %.3g m, c %.3g m)", r->name[0] ? r->name : "unnamed", r->blades, r->radius_m,
             r->chord_m);
}

int api_rotor_check(db_conn *c, int64_t model_id, int64_t dataset_id, const char *field, api_response *res)
{
    db_model_row m = {0};
    if (db_model_get(c, model_id, &m) != DB_OK) return 0;
    int64_t mr = m.rotor_id;
    db_model_clear(&m);
    int64_t dr = db_dataset_rotor(c, dataset_id);
    if (dr <= 0 || mr <= 0 || dr == mr) return 0;
    rotor_id a = {0}, b = {0};
    if (rotor_read(c, mr, &a) || rotor_read(c, dr, &b)) return 0; /* the callers read them again and say so */
    const char *what = a.blades != b.blades                                  ? "blade count"
                       : !near(a.radius_m, b.radius_m, API_ROTOR_RADIUS_TOL) ? "radius"
                       : !near(a.chord_m, b.chord_m, API_ROTOR_CHORD_TOL)    ? "chord"
                                                                             : NULL;
    if (!what) return 0;
    char da[256], db[256];
    describe(da, sizeof da, &a);
    describe(db, sizeof db, &b);
    api_problem(res, API_P_VALIDATION, field,
                "model %lld is of rotor %s and dataset %lld of rotor %s: different rotors (%s), so the model does "
                "not apply to this dataset; use a model identified for rotor \"%s\" (or identify one from the "
                "dataset)",
                (long long)model_id, da, (long long)dataset_id, db, what, b.name);
    if (res->json) {
        json_object_set_new(res->json, "model_rotor", rotor_json(&a));
        json_object_set_new(res->json, "dataset_rotor", rotor_json(&b));
    }
    return res->status;
}
