/* seed.c — the demo models a new store starts with, from the seed's own
 * published numbers, so the compute endpoints answer at once.
 *
 * Bell 206B3 main rotor (seed Table 5.3: R = 16.7 ft, c = 1.10 ft, t/c 11.3 %)
 * with the four identified points of Table 5.5 at the conditions of Table 5.4
 * (mu = 0.15, M_H = 0.626, C_T = 0.0033) for the -3, -6, -7.5 and -9 degree
 * descents, lambda from the trim equations 2.16, 2.17 and 2.19. The 1/7-scale
 * OLS rotor (Table 5.1: R = 3.14 ft, c = 0.341 ft, t/c 9.71 %) with the
 * points of Table 5.6, which the seed gives "for the same non-dimensional
 * operating conditions".
 *
 * Not in the seed, and chosen here (documented in README): two blades (both
 * rotors are two-bladed, §5), linear twist -10 deg, root cut-out 0.2 R, and
 * for the 206B3 an equivalent flat-plate area f_e = 3.16 m^2 with the hub
 * force lumped into it (cd0 = 0), as the seed advises at low speed
 * (§2.2.3.1): the airframe's 0.93 m^2 (10 ft^2, typical of the type) plus
 * the hub force of eq. 2.18 at 60 kt (mu = 0.15, C_T = 0.0033) with the
 * textbook cd0 = 0.008, H/W = 0.0935, as an area 2 A C_T H/W / mu^2 =
 * 2.23 m^2. Lumped, D/W stays constant at constant indicated airspeed, so
 * alpha_TPP does not change with altitude, as Appendix B assumes; and the
 * -7.5 deg descent has its wake below the rotor (lambda = +0.011), as
 * Appendix B states. (With the airframe's f_e alone the -7.5 deg wake is
 * above the disk, lambda = -0.003, and the altitude study comes out the
 * other way.) The loading harmonics are not
 * published: the points carry the registry defaults (T0 = 1, ...). */
#include "api/api.h"
#include "api/validate.h"
#include "engine/effects.h"
#include "engine/trim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FT 0.3048

static const double descent_deg[4] = {-3.0, -6.0, -7.5, -9.0};
static const char *const wake_names[10] = {"A", "B", "C", "D", "rr", "r0", "Cv", "gamma0", "gamma1c", "gamma1s"};

/* Table 5.5: Bell 206B3, columns -3, -6, -7.5, -9 degrees. */
static const double bell_params[10][4] = {{0.873, 0.860, 0.835, 0.811},         {-1.153, -1.237, -1.255, -1.128},
                                          {1.012, 1.021, 1.009, 1.017},         {0.748, 0.715, 0.728, 0.679},
                                          {0.986, 0.967, 0.942, 0.957},         {2.64e-4, 1.98e-4, 1.32e-4, 1.30e-4},
                                          {8.38e-5, 6.98e-5, 6.34e-5, 7.11e-5}, {1.001, 1.018, 1.003, 1.019},
                                          {-0.050, -0.018, -0.006, -0.031},     {0.519, 0.408, 0.001, 0.000}};
/* Table 5.6: OLS ANN model at the same conditions. */
static const double ols_params[10][4] = {{0.847, 0.842, 0.838, 0.835},         {-1.213, -1.244, -1.250, -1.255},
                                         {1.020, 1.010, 1.000, 1.009},         {0.849, 0.835, 0.838, 0.728},
                                         {0.971, 0.956, 0.947, 0.942},         {8.00e-3, 6.63e-3, 5.50e-3, 4.59e-3},
                                         {6.34e-5, 6.13e-5, 6.30e-5, 6.34e-5}, {1.020, 1.004, 1.003, 1.003},
                                         {-0.030, -0.011, -0.005, -0.006},     {0.522, 0.341, 0.016, 0.001}};

typedef struct {
    const char *model_name, *rotor_name;
    double radius_m, chord_m, tc, fe_m2;
    const double (*params)[4];
    const char *source;
} demo;

static const demo demos[] = {
    {"Bell 206B3 flight test (seed Table 5.5)", "Bell 206B3 main rotor", 16.7 * FT, 1.10 * FT, 0.113, 3.16, bell_params,
     "seed Tables 5.3-5.5"},
    {"OLS 1/7 scale ANN (seed Table 5.6)", "OLS 1/7 scale", 3.14 * FT, 0.341 * FT, 0.0971, 0.0, ols_params,
     "seed Tables 5.1, 5.6"},
};

/* The condition of one descent (Table 5.4 and the trim equations). */
static int descent_condition(const demo *d, double gamma_deg, double *lambda, double *alpha, char *err, size_t n)
{
    const double mu = 0.15, ct = 0.0033;
    double sigma = 2 * d->chord_m / (M_PI * d->radius_m);
    /* the descent conditions are those of the full-scale aircraft (f_e of the 206B3) */
    double fe_over_a = demos[0].fe_m2 / (M_PI * demos[0].radius_m * demos[0].radius_m);
    *alpha = trim_alpha_tpp(mu, ct, fe_over_a, sigma, 0.0, gamma_deg * M_PI / 180, 0.0, 1.0);
    return trim_inflow_ratio(mu, ct, *alpha, NAN, lambda, err, n);
}

static int seed_one(db_conn *c, const demo *d, char *err, size_t n)
{
    json_t *rotor = json_pack("{s:s,s:i,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "name", d->rotor_name, "blades", 2, "radius_m",
                              d->radius_m, "chord_m", d->chord_m, "thickness_ratio", d->tc, "twist_deg", -10.0,
                              "root_cutout", 0.2, "flat_plate_area_m2", d->fe_m2, "cd0", 0.0);
    char *rotor_s = json_dumps(rotor, JSON_COMPACT | JSON_REAL_PRECISION(10));
    json_decref(rotor);
    int64_t rid = db_rotor_put(c, d->rotor_name, rotor_s, err, n);
    free(rotor_s);
    if (rid <= 0) return -1;

    int np = effects_param_count(), ne = effects_count();
    double *defaults = calloc((size_t)np, sizeof(double));
    unsigned char *eff = calloc((size_t)ne, 1);
    if (!defaults || !eff) {
        free(defaults);
        free(eff);
        return -1;
    }
    effects_defaults(defaults, eff);
    json_t *effects = api_effects_json(eff);
    char *effects_s = json_dumps(effects, JSON_COMPACT);
    json_decref(effects);

    db_point_row pts[4];
    char labels[4][32];
    int rc = 0;
    memset(pts, 0, sizeof pts);
    for (int k = 0; k < 4 && !rc; k++) {
        double lambda, alpha;
        if (descent_condition(d, descent_deg[k], &lambda, &alpha, err, n)) {
            rc = -1;
            break;
        }
        double *p = malloc(sizeof(double) * (size_t)np);
        if (!p) {
            snprintf(err, n, "out of memory");
            rc = -1;
            break;
        }
        memcpy(p, defaults, sizeof(double) * (size_t)np);
        for (int i = 0; i < 10; i++) {
            int idx = effects_param_index(wake_names[i]);
            if (idx >= 0) p[idx] = d->params[i][k];
        }
        json_t *pj = api_params_json(p);
        free(p);
        snprintf(labels[k], sizeof labels[k], "%.1f deg descent", descent_deg[k]);
        json_t *fit = json_pack("{s:s,s:f,s:f}", "source", d->source, "flight_path_deg", descent_deg[k],
                                "alpha_tpp_deg", alpha * 180 / M_PI);
        pts[k] = (db_point_row){0,
                                0,
                                0.15,
                                0.626,
                                0.0033,
                                lambda,
                                labels[k],
                                json_dumps(pj, JSON_COMPACT | JSON_REAL_PRECISION(10)),
                                json_dumps(fit, JSON_COMPACT | JSON_REAL_PRECISION(10)),
                                0};
        json_decref(pj);
        json_decref(fit);
        if (!pts[k].params_json || !pts[k].fit_json) {
            snprintf(err, n, "out of memory");
            rc = -1;
        }
    }
    if (!rc && !effects_s) {
        snprintf(err, n, "out of memory");
        rc = -1;
    }
    if (!rc) {
        db_model_row m = {0};
        m.rotor_id = rid;
        m.name = (char *)d->model_name;
        m.mode = (char *)"per_condition";
        m.effects_json = effects_s;
        m.report_json = (char *)"{\"seeded\":true,\"note\":\"dependent parameters as published in the seed; loading "
                                "harmonics at the registry defaults\"}";
        rc = db_model_put_points(c, &m, pts, 4, err, n) > 0 ? 0 : -1;
    }
    for (int k = 0; k < 4; k++) {
        free(pts[k].params_json);
        free(pts[k].fit_json);
    }
    free(effects_s);
    free(defaults);
    free(eff);
    return rc;
}

static int count_cb(const db_model_row *m, void *ud)
{
    (void)m;
    ++*(int *)ud;
    return 1;
}

int api_seed_demo(api_ctx *ctx, char *err, size_t n)
{
    db_conn *c = ctx->store ? db_conn_get(ctx->store, err, n) : NULL;
    if (!c) return -1;
    int models = 0;
    db_model_list(c, 1, 0, count_cb, &models);
    if (models) return 0; /* not an empty store: leave it alone */
    for (size_t i = 0; i < sizeof demos / sizeof demos[0]; i++)
        if (seed_one(c, &demos[i], err, n)) return -1;
    return (int)(sizeof demos / sizeof demos[0]);
}
