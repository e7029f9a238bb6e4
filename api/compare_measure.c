/* compare_measure.c — compare on levels, section loads and vortex centres
 * (compare_measure.h). */
#include "api/compare_measure.h"
#include "api/handlers.h"
#include "api/identify_measure.h"
#include "engine/effects.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

typedef struct {
    char label[128];
    double g[4];
    double *params;
} cm_point;

typedef struct {
    cm_point *pt;
    int n, bad;
} cm_points;

static int point_cb(const db_point_row *r, void *u)
{
    cm_points *P = u;
    cm_point *np = realloc(P->pt, sizeof *np * (size_t)(P->n + 1));
    if (!np) return P->bad = 1;
    P->pt = np;
    cm_point *d = &P->pt[P->n];
    snprintf(d->label, sizeof d->label, "%s", r->label ? r->label : "");
    d->g[0] = r->mu, d->g[1] = r->mach_hover, d->g[2] = r->ct, d->g[3] = r->lambda;
    d->params = malloc(sizeof(double) * (size_t)effects_param_count());
    if (!d->params) return P->bad = 1;
    P->n++;
    effects_defaults(d->params, NULL);
    json_t *j = r->params_json ? json_loads(r->params_json, 0, NULL) : NULL;
    api_invalid e; /* stored by the service: known and finite; the swarm's bounds are not the engine's */
    api_params_parse_stored_v(j, "params", d->params, &e);
    json_decref(j);
    return 0;
}

/* The point identified at the condition (same label and governing
 * parameters), else the nearest (the metric of api/diagnose.c). */
static int match(const cm_points *P, const identify_cond *C, double *dist)
{
    const double g[4] = {C->cond.mu, C->cond.mach_hover, C->cond.ct, C->cond.lambda};
    const double scale[4] = {0.1, 0.1, 0.002, 0.01};
    double best = 1e300;
    int bk = 0;
    for (int k = 0; k < P->n; k++) {
        double d = 0;
        for (int i = 0; i < 4; i++) d += pow((g[i] - P->pt[k].g[i]) / scale[i], 2);
        d = sqrt(d);
        if (d < 1e-9 && strcmp(P->pt[k].label, C->label)) d = 1e-12;
        if (d < best) best = d, bk = k;
    }
    *dist = best < 1e-9 ? 0 : best;
    return bk;
}

/* Whether the observers lie on a plane: the least-squares plane (smallest
 * eigenvector of their scatter) and the largest distance from it; on a plane
 * when that is below 2 % of the observers' extent. */
static json_t *plane_json(const identify_meas *m)
{
    if (m->nlev < 3) return json_pack("{s:b}", "on_plane", 0);
    double c[3] = {0}, S[9] = {0};
    for (int o = 0; o < m->nlev; o++) c[0] += m->xyz[o].x_m, c[1] += m->xyz[o].y_m, c[2] += m->xyz[o].z_m;
    for (int k = 0; k < 3; k++) c[k] /= m->nlev;
    double ext = 0;
    for (int o = 0; o < m->nlev; o++) {
        double d[3] = {m->xyz[o].x_m - c[0], m->xyz[o].y_m - c[1], m->xyz[o].z_m - c[2]};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) S[3 * i + j] += d[i] * d[j];
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (r > ext) ext = r;
    }
    gsl_matrix_view A = gsl_matrix_view_array(S, 3, 3);
    gsl_vector *ev = gsl_vector_alloc(3);
    gsl_matrix *V = gsl_matrix_alloc(3, 3);
    gsl_eigen_symmv_workspace *w = gsl_eigen_symmv_alloc(3);
    if (!ev || !V || !w || gsl_eigen_symmv(&A.matrix, ev, V, w)) {
        gsl_vector_free(ev), gsl_matrix_free(V), gsl_eigen_symmv_free(w);
        return json_pack("{s:b}", "on_plane", 0);
    }
    gsl_eigen_symmv_sort(ev, V, GSL_EIGEN_SORT_VAL_ASC);
    double nrm[3] = {gsl_matrix_get(V, 0, 0), gsl_matrix_get(V, 1, 0), gsl_matrix_get(V, 2, 0)};
    if (nrm[2] < 0)
        for (int k = 0; k < 3; k++) nrm[k] = -nrm[k];
    gsl_vector_free(ev), gsl_matrix_free(V), gsl_eigen_symmv_free(w);
    double dev = 0;
    for (int o = 0; o < m->nlev; o++) {
        double d =
            fabs((m->xyz[o].x_m - c[0]) * nrm[0] + (m->xyz[o].y_m - c[1]) * nrm[1] + (m->xyz[o].z_m - c[2]) * nrm[2]);
        if (d > dev) dev = d;
    }
    int on = ext > 0 && dev < 0.02 * ext;
    double tilt = acos(fabs(nrm[2]) > 1 ? 1 : fabs(nrm[2])) * 180 / M_PI;
    return json_pack("{s:b,s:[f,f,f],s:[f,f,f],s:f,s:f,s:f}", "on_plane", on, "normal", nrm[0], nrm[1], nrm[2],
                     "centroid_m", c[0], c[1], c[2], "max_deviation_m", dev, "tilt_from_tip_path_plane_deg", tilt,
                     "distance_below_hub_m", -(c[0] * nrm[0] + c[1] * nrm[1] + c[2] * nrm[2]));
}

static const char *const slot_key[MEASURE_NMETRICS] = {"oaspl_db", "bvispl_db", "lfspl_db", "dba"};

static json_t *levels_json(const identify_meas *m, const measure_levels_result *lr)
{
    json_t *obs = json_array();
    double s = 0, s2 = 0, sm = 0, sd = 0, smm = 0, sdd = 0, smd = 0;
    int n = 0, hm[2] = {-1, -1}, hd[2] = {-1, -1};
    for (int o = 0; o < m->nlev; o++) {
        const double *md = lr->model_db + (size_t)o * MEASURE_NSLOTS, *dd = lr->diff_db + (size_t)o * MEASURE_NSLOTS;
        json_t *me = json_object(), *mo = json_object(), *df = json_object();
        for (int q = 0; q < MEASURE_NMETRICS; q++)
            if (m->lv[o].has[q]) {
                json_object_set_new(me, slot_key[q], num(m->lv[o].db[q]));
                json_object_set_new(mo, slot_key[q], num(md[q]));
                json_object_set_new(df, slot_key[q], num(dd[q]));
            }
        int bands = 0;
        for (int q = 0; q < BANDS_N; q++) bands |= m->lv[o].has[MEASURE_BAND0 + q];
        if (bands) {
            json_t *a = json_array(), *b = json_array(), *c = json_array();
            for (int q = 0; q < BANDS_N; q++) {
                int h = m->lv[o].has[MEASURE_BAND0 + q];
                json_array_append_new(a, h ? num(m->lv[o].db[MEASURE_BAND0 + q]) : json_null());
                json_array_append_new(b, h ? num(md[MEASURE_BAND0 + q]) : json_null());
                json_array_append_new(c, h ? num(dd[MEASURE_BAND0 + q]) : json_null());
            }
            json_object_set_new(me, "bands_db", a), json_object_set_new(mo, "bands_db", b);
            json_object_set_new(df, "bands_db", c);
        }
        json_array_append_new(obs, json_pack("{s:s,s:f,s:f,s:f,s:o,s:o,s:o}", "label", m->label[o], "x_m",
                                             m->xyz[o].x_m, "y_m", m->xyz[o].y_m, "z_m", m->xyz[o].z_m, "measured", me,
                                             "model", mo, "difference", df));
        if (!m->lv[o].has[MEASURE_BVISPL]) continue;
        double a = m->lv[o].db[MEASURE_BVISPL], b = md[MEASURE_BVISPL];
        s += b - a, s2 += (b - a) * (b - a), sm += a, sd += b, smm += a * a, sdd += b * b, smd += a * b, n++;
        int side = m->xyz[o].y_m > 0 ? 0 : 1;
        if (hm[side] < 0 || a > m->lv[hm[side]].db[MEASURE_BVISPL]) hm[side] = o;
        if (hd[side] < 0 || b > lr->model_db[(size_t)hd[side] * MEASURE_NSLOTS + MEASURE_BVISPL]) hd[side] = o;
    }
    json_t *j = json_pack("{s:o,s:o}", "plane", plane_json(m), "observers", obs);
    if (n) {
        double cov = smd / n - (sm / n) * (sd / n), va = smm / n - pow(sm / n, 2), vb = sdd / n - pow(sd / n, 2);
        json_t *hs = json_array();
        const char *side[2] = {"advancing", "retreating"};
        for (int k = 0; k < 2; k++) {
            if (hm[k] < 0) continue;
            int a = hm[k], b = hd[k];
            json_array_append_new(
                hs, json_pack("{s:s,s:s,s:f,s:o,s:s,s:f,s:f}", "side", side[k], "measured_observer", m->label[a],
                              "measured_db", m->lv[a].db[MEASURE_BVISPL], "model_there_db",
                              num(lr->model_db[(size_t)a * MEASURE_NSLOTS + MEASURE_BVISPL]), "model_observer",
                              m->label[b], "model_db", lr->model_db[(size_t)b * MEASURE_NSLOTS + MEASURE_BVISPL],
                              "distance_m", hypot(m->xyz[a].x_m - m->xyz[b].x_m, m->xyz[a].y_m - m->xyz[b].y_m)));
        }
        json_object_set_new(j, "bvispl",
                            json_pack("{s:f,s:f,s:o,s:i,s:o}", "rms_db", sqrt(s2 / n), "mean_db", s / n, "correlation",
                                      num(va > 0 && vb > 0 ? cov / sqrt(va * vb) : NAN), "observers", n, "hot_spots",
                                      hs));
    }
    return j;
}

static json_t *arr(const double *x, int n)
{
    json_t *a = json_array();
    for (int k = 0; k < n; k++) json_array_append_new(a, num(x[k]));
    return a;
}

static json_t *harm_json(double mean, const double *amp, const double *ph, int nh)
{
    json_t *a = json_array(), *p = json_array();
    for (int h = 1; h <= nh; h++) {
        json_array_append_new(a, num(amp[h]));
        json_array_append_new(p, num(ph[h] * 180 / M_PI));
    }
    return json_pack("{s:f,s:o,s:o}", "mean", mean, "amplitude", a, "phase_deg", p);
}

static json_t *loads_json(const identify_meas *m, const measure_loads_result *ld)
{
    double s2 = 0;
    for (int k = 0; k < ld->n; k++) s2 += ld->diff[k] * ld->diff[k];
    return json_pack("{s:f,s:o,s:o,s:o,s:o,s:f,s:s,s:{s:o,s:o}}", "r_over_R", m->sl.r_over_R, "azimuth_deg",
                     arr(m->sl.azimuth_deg, ld->n), "measured_cn_m2", arr(m->sl.cn_m2, ld->n), "model_cn_m2",
                     arr(ld->model, ld->n), "difference_cn_m2", arr(ld->diff, ld->n), "rms_cn_m2", sqrt(s2 / ld->n),
                     "harmonics_form", "mean + sum_h amplitude[h-1] cos(h psi + phase_deg[h-1]), h = 1..", "harmonics",
                     "measured", harm_json(ld->mean_measured, ld->amp_measured, ld->phase_measured, ld->nharm), "model",
                     harm_json(ld->mean_model, ld->amp_model, ld->phase_model, ld->nharm));
}

/* The age a measured centre would have if trailed at the disc's leading
 * half and convected by the free stream alone (a model-free expectation):
 * (x + sqrt(R^2 - y^2)) / (mu R) rad; NAN off the disc's span. */
static double convected_age_deg(const measure_vortex *v, double R, double mu)
{
    if (!(mu > 0) || fabs(v->y_m) >= R) return NAN;
    return (v->x_m + sqrt(R * R - v->y_m * v->y_m)) / (mu * R) * 180 / M_PI;
}

static json_t *vortices_json(const identify_meas *m, const measure_vortex_result *vr, double R, double mu)
{
    json_t *a = json_array();
    double s2 = 0;
    for (int k = 0; k < vr->n; k++) {
        const measure_vortex *v = &m->vx[k];
        const measure_vortex_miss *q = &vr->miss[k];
        s2 += q->dist_R * q->dist_R;
        json_t *j = json_pack("{s:s,s:s,s:f,s:[f,f,f],s:[f,f,f],s:f,s:f,s:i,s:f,s:o,s:f,s:o}", "label", m->vlabel[k],
                              "side", m->vside[k], "psi_ref_deg", v->psi_ref_deg, "measured_m", v->x_m, v->y_m, v->z_m,
                              "model_m", v->x_m + q->dx_m, v->y_m + q->dy_m, v->z_m + q->dz_m, "distance_m", q->dist_m,
                              "distance_R", q->dist_R, "blade", q->blade + 1, "age_deg", q->age_deg,
                              "convected_age_deg", num(convected_age_deg(v, R, mu)), "model_core_m", q->core_m,
                              "core_difference_m", num(q->core_diff_m));
        json_array_append_new(a, j);
    }
    return json_pack("{s:f,s:f,s:s,s:o}", "rms_distance_R", vr->n ? sqrt(s2 / vr->n) : 0.0, "age_window_deg",
                     m->nvx ? m->vx[0].max_age_deg : 0.0, "age_rule",
                     "a measured centre matches the nearest point of any blade's tip vortex whose wake age is in [0, "
                     "age_window_deg], age_window_deg = max(360, 2 / mu rad): the oldest vortex that can still lie "
                     "over the disc (trailed at its leading edge, convected by the free stream across the diameter); "
                     "convected_age_deg is the age that convection alone gives the measured centre",
                     "centres", a);
}

static void points_free(cm_points *P)
{
    for (int k = 0; k < P->n; k++) free(P->pt[k].params);
    free(P->pt);
}

int api_compare_measure(api_ctx *ctx, const api_request *req, api_response *res, json_t **extra)
{
    *extra = NULL;
    long long model_id = api_parse_id(req->id);
    char buf[32];
    if (!model_id || !api_arg(req, "dataset", buf, sizeof buf)) return 0; /* the caller's refusals */
    long long dataset_id = api_parse_id(buf);
    if (!dataset_id) return 0;
    db_conn *c = api_conn(ctx, res);
    if (!c) return res->status;
    char *doc = NULL;
    if (db_dataset_get(c, dataset_id, &doc) != DB_OK) return 0;
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    json_t *jconds = json_object_get(ds, "conditions");
    int any = 0, th = 0;
    size_t i, k;
    json_t *jc, *o;
    json_array_foreach(jconds, i, jc)
    {
        any |= json_object_get(jc, "section_loads") || json_array_size(json_object_get(jc, "vortices"));
        json_array_foreach(json_object_get(jc, "observers"), k, o)
        {
            any |= json_object_get(o, "levels") != NULL;
            th |= json_object_get(o, "pressure_pa") != NULL;
        }
    }
    if (!any) {
        json_decref(ds);
        return 0;
    }
    db_model_row m = {0};
    if (db_model_get(c, model_id, &m) != DB_OK) {
        json_decref(ds);
        return th ? 0 : api_problem(res, API_P_NOT_FOUND, "id", "no model %lld", model_id);
    }
    char *rname = NULL, *rjson = NULL;
    json_t *rotor = db_rotor_get(c, m.rotor_id, &rname, &rjson) == DB_OK ? json_loads(rjson, 0, NULL) : NULL;
    json_t *eff = m.effects_json ? json_loads(m.effects_json, 0, NULL) : NULL;
    char mode[32];
    snprintf(mode, sizeof mode, "%s", m.mode ? m.mode : "per_condition");
    free(rname);
    free(rjson);
    db_model_clear(&m);
    unsigned char *effects = calloc((size_t)effects_count(), 1);
    api_rotor rot = {0};
    cm_points pts = {0};
    int rc = 0, have_rotor = 0;
    if (!effects) rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    if (!rc && !rotor) rc = api_problem(res, API_P_INTERNAL, "id", "model %lld has no readable rotor", model_id);
    if (!rc) {
        effects_defaults(NULL, effects);
        rc = api_rotor_parse(rotor, "model.rotor", &rot, res) || api_effects_parse(eff, "model.effects", effects, res);
        have_rotor = !rc;
    }
    if (!rc && (db_point_list(c, model_id, point_cb, &pts) != DB_OK || pts.bad))
        rc = api_problem(res, API_P_INTERNAL, NULL, "cannot read the model's points");
    if (!rc && pts.n == 0)
        rc = api_problem(res, API_P_VALIDATION, "id", "model %lld has no identified points", model_id);
    json_t *out = rc ? NULL : json_array();
    for (i = 0; !rc && i < json_array_size(jconds); i++) {
        jc = json_array_get(jconds, i);
        identify_cond ic = {0};
        identify_meas mm = {0};
        char err[256] = "", field[64] = "", msg[256] = "";
        if (identify_cond_load_any(&ic, jc, &rot, NULL, 0, err, sizeof err) ||
            identify_meas_read(&mm, jc, rot.r.blades, ic.period_s, NULL, field, sizeof field, msg, sizeof msg)) {
            rc = api_problem(res, API_P_VALIDATION, "dataset", "dataset %lld: %s%s", dataset_id, err, msg);
        } else if (identify_meas_any(&mm)) {
            double dist;
            int pk = match(&pts, &ic, &dist);
            identify_meas_eval *ev = identify_meas_eval_alloc(&rot, &mm, err, sizeof err);
            identify_meas_out mo;
            if (!ev || identify_meas_eval_run(ev, &ic.cond, pts.pt[pk].params, effects, NULL, &mo, err, sizeof err)) {
                rc = api_problem(res, API_P_VALIDATION, "dataset", "cannot evaluate the model on condition %s: %s",
                                 ic.label, err);
            } else {
                json_t *cj = json_pack("{s:s,s:s,s:b,s:o,s:f}", "label", ic.label, "point_label", pts.pt[pk].label,
                                       "extrapolated", dist > 0, "point_distance", num(dist), "objective", mo.J);
                if (mo.levels) json_object_set_new(cj, "levels", levels_json(&mm, mo.levels));
                if (mo.loads) json_object_set_new(cj, "section_loads", loads_json(&mm, mo.loads));
                if (mo.vortices)
                    json_object_set_new(cj, "vortices", vortices_json(&mm, mo.vortices, rot.r.radius_m, ic.cond.mu));
                if (!cj) rc = api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
                json_array_append_new(out, cj);
            }
            identify_meas_eval_free(ev);
        }
        identify_meas_free(&mm);
        identify_cond_free(&ic);
    }
    json_decref(rotor);
    json_decref(eff);
    json_decref(ds);
    free(effects);
    points_free(&pts);
    if (have_rotor) api_rotor_free(&rot);
    if (rc) {
        json_decref(out);
        return res->status;
    }
    if (th) { /* the caller's time-history compare carries these */
        *extra = out;
        return 0;
    }
    res->json = json_pack("{s:I,s:I,s:s,s:o,s:s}", "model_id", (json_int_t)model_id, "dataset_id",
                          (json_int_t)dataset_id, "mode", mode, "conditions", out, "differences",
                          "model - measured (dB, C_n M^2, m); no time histories in this dataset");
    if (!res->json) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    res->status = 200;
    return 200;
}
