/* measure.c — residuals of levels, section loads and tip-vortex centres
 * against a model evaluation (see measure.h). */
#include "engine/ident/measure.h"
#include "engine/ident/screen.h"
#include "engine/signal/bands.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NP_MAX (2 * MEASURE_HARMONICS + 1) /* unknowns of the harmonic least squares */

struct measure_workspace {
    measure_sizes sz;
    int blades, nodes; /* wake shape (nodes 0 without vortices) */
    double R;          /* rotor radius, m */
    double *lv_model, *lv_diff, *lv_norm;
    double *amp; /* harmonic amplitudes of one pressure row */
    double *ld_model, *ld_diff, *ld_norm;
    double *vx, *vy, *vz, *vc, *va; /* [blades * nodes] the wake at one psi_ref */
    measure_vortex_miss *miss;
};

const char *measure_slot_name(int slot)
{
    static const char *const names[MEASURE_NMETRICS] = {"oaspl_db", "bvispl_db", "lfspl_db", "dba"};
    if (slot >= 0 && slot < MEASURE_NMETRICS) return names[slot];
    if (slot >= MEASURE_BAND0 && slot < MEASURE_NSLOTS) return "bands_db";
    return "unknown";
}

void measure_workspace_free(measure_workspace *w)
{
    if (!w) return;
    free(w->lv_model);
    free(w->amp);
    free(w->ld_model);
    free(w->vx);
    free(w->miss);
    free(w);
}

measure_workspace *measure_workspace_alloc(engine_workspace *ews, const engine_rotor *rotor, const measure_sizes *sz,
                                           char *err, size_t n)
{
    if (!ews || !rotor || !sz) {
        engine_error(err, n, ENGINE_EINVAL, "measure: engine workspace, rotor and sizes are required");
        return NULL;
    }
    if (sz->nobs < 0 || sz->nobs > ENGINE_MAX_OBSERVERS || sz->load_samples < 0 || sz->vortices < 0) {
        engine_error(err, n, ENGINE_EINVAL, "measure: sizes must be >= 0 (observers <= %d)", ENGINE_MAX_OBSERVERS);
        return NULL;
    }
    if (rotor->blades < 1 || rotor->blades > ENGINE_MAX_BLADES || !(rotor->radius_m > 0) ||
        !isfinite(rotor->radius_m)) {
        engine_error(err, n, ENGINE_EINVAL, "measure: rotor.blades and rotor.radius_m are required");
        return NULL;
    }
    int nodes = 0;
    if (sz->vortices > 0) {
        /* The wake's shape without a condition; the engine workspace must have
         * been made from this rotor (its last blade exists, one more does not). */
        char e2[160];
        int rc = engine_tip_vortex_at(ews, NULL, NULL, NULL, 0.0, rotor->blades - 1, 0, NULL, NULL, NULL, NULL, NULL,
                                      &nodes, err, n);
        if (rc) return NULL;
        int more = 0;
        if (rotor->blades < ENGINE_MAX_BLADES &&
            !engine_tip_vortex_at(ews, NULL, NULL, NULL, 0.0, rotor->blades, 0, NULL, NULL, NULL, NULL, NULL, &more, e2,
                                  sizeof e2)) {
            engine_error(err, n, ENGINE_EINVAL, "measure: rotor.blades differs from the engine workspace's");
            return NULL;
        }
        if (nodes < 2) {
            engine_error(err, n, ENGINE_EINVAL, "measure: the wake has fewer than 2 nodes");
            return NULL;
        }
    }
    measure_workspace *w = calloc(1, sizeof *w);
    if (!w) {
        engine_error(err, n, ENGINE_ENOMEM, ENGINE_ENOMEM_TEXT " (measure workspace)");
        return NULL;
    }
    w->sz = *sz;
    w->blades = rotor->blades;
    w->nodes = nodes;
    w->R = rotor->radius_m;
    const size_t nl = (size_t)sz->nobs * MEASURE_NSLOTS, nv = (size_t)rotor->blades * nodes;
    /* one block per kind (the first pointer of each owns it); sizes of 0 still allocate one element */
    w->lv_model = malloc(sizeof(double) * (3 * nl + 1));
    w->amp = malloc(sizeof(double) * (ENGINE_MAX_SAMPLES / 2 + 1));
    w->ld_model = malloc(sizeof(double) * (3 * (size_t)sz->load_samples + 1));
    w->vx = malloc(sizeof(double) * (5 * nv + 1));
    w->miss = malloc(sizeof(measure_vortex_miss) * ((size_t)sz->vortices + 1));
    if (!w->lv_model || !w->amp || !w->ld_model || !w->vx || !w->miss) {
        measure_workspace_free(w);
        engine_error(err, n, ENGINE_ENOMEM, ENGINE_ENOMEM_TEXT " (measure workspace buffers)");
        return NULL;
    }
    w->lv_diff = w->lv_model + nl;
    w->lv_norm = w->lv_diff + nl;
    w->ld_diff = w->ld_model + sz->load_samples;
    w->ld_norm = w->ld_diff + sz->load_samples;
    w->vy = w->vx + nv;
    w->vz = w->vy + nv;
    w->vc = w->vz + nv;
    w->va = w->vc + nv;
    return w;
}

/* ---------------------------------------------------------------- levels */

static double model_metric(const engine_metrics *m, int slot)
{
    switch (slot) {
    case MEASURE_OASPL: return m->oaspl_db;
    case MEASURE_BVISPL: return m->bvispl_db;
    case MEASURE_LFSPL: return m->lfspl_db;
    default: return m->dba;
    }
}

int measure_levels_residual(measure_workspace *w, engine_workspace *ews, const engine_result *r,
                            const measure_levels *lv, measure_levels_result *out, char *err, size_t n)
{
    if (!w || !r || !lv || !out) return engine_error(err, n, ENGINE_EINVAL, "levels: missing argument");
    if (lv->nobs < 0 || lv->nobs > w->sz.nobs || (lv->nobs > 0 && !lv->obs))
        return engine_error(err, n, ENGINE_EINVAL, "levels: %d observers, the workspace serves %d", lv->nobs,
                            w->sz.nobs);
    if (!r->metrics || !r->pressure_pa)
        return engine_error(err, n, ENGINE_ESTATE, "levels: the result holds no evaluation");
    int count = 0;
    double ss = 0;
    for (int i = 0; i < lv->nobs; i++) {
        const measure_level *o = &lv->obs[i];
        const int mo = lv->model_obs ? lv->model_obs[i] : i;
        if (mo < 0 || mo >= r->nobs)
            return engine_error(err, n, ENGINE_EINVAL, "observers[%d]: model observer %d outside 0..%d", i, mo,
                                r->nobs - 1);
        if (!(o->sigma_db >= 0) || !isfinite(o->sigma_db))
            return engine_error(err, n, ENGINE_EINVAL, "observers[%d].levels.sigma_db must be > 0", i);
        const double sigma = o->sigma_db > 0 ? o->sigma_db : MEASURE_DEFAULT_SIGMA_DB;
        double *md = w->lv_model + (size_t)i * MEASURE_NSLOTS, *dd = w->lv_diff + (size_t)i * MEASURE_NSLOTS,
               *nd = w->lv_norm + (size_t)i * MEASURE_NSLOTS;
        int bands = 0;
        for (int s = 0; s < MEASURE_NSLOTS; s++) {
            md[s] = dd[s] = nd[s] = NAN;
            if (!o->has[s]) continue;
            if (!isfinite(o->db[s]))
                return engine_error(err, n, ENGINE_EINVAL, "observers[%d].levels.%s must be finite", i,
                                    measure_slot_name(s));
            if (s >= MEASURE_BAND0) bands = 1;
        }
        for (int s = 0; s < MEASURE_NMETRICS; s++)
            if (o->has[s]) md[s] = model_metric(&r->metrics[mo], s);
        if (bands) {
            if (!ews) return engine_error(err, n, ENGINE_EINVAL, "levels: bands need the engine workspace");
            const int N = r->samples;
            if (N < 2 || N > ENGINE_MAX_SAMPLES || !(r->period_s > 0))
                return engine_error(err, n, ENGINE_EINVAL, "levels: the result's samples or period are invalid");
            int rc = engine_workspace_harmonics(ews, r->pressure_pa + (size_t)mo * N, w->amp, NULL);
            if (rc) return engine_error(err, n, rc, "levels: harmonics of observer %d failed", mo);
            double ms[BANDS_N];
            if (bands_from_harmonics(w->amp, N / 2 + 1, 1.0 / r->period_s, N % 2 == 0, ms, NULL))
                return engine_error(err, n, ENGINE_EINVAL, "levels: band levels of observer %d failed", mo);
            for (int k = 0; k < BANDS_N; k++) {
                double l = bands_level_db(ms[k]); /* -INFINITY for an empty band: the floor instead */
                if (o->has[MEASURE_BAND0 + k]) md[MEASURE_BAND0 + k] = l > BANDS_FLOOR_DB ? l : BANDS_FLOOR_DB;
            }
        }
        for (int s = 0; s < MEASURE_NSLOTS; s++) {
            if (!o->has[s]) continue;
            dd[s] = md[s] - o->db[s];
            nd[s] = dd[s] / sigma;
            ss += nd[s] * nd[s];
            count++;
        }
    }
    out->nobs = lv->nobs;
    out->model_db = w->lv_model;
    out->diff_db = w->lv_diff;
    out->norm = w->lv_norm;
    out->count = count;
    out->mean_sq = count ? ss / count : 0.0;
    return ENGINE_OK;
}

/* ---------------------------------------------------------------- section loads */

int measure_interp_weights(const double *g, int ng, double x, int *i, double *t)
{
    if (!g || ng < 1 || !i || !t || !isfinite(x)) return ENGINE_EINVAL;
    if (x < g[0] || x > g[ng - 1]) return ENGINE_EINVAL;
    if (ng == 1) {
        *i = 0;
        *t = 0.0;
        return ENGINE_OK;
    }
    int lo = 0, hi = ng - 1; /* g[lo] <= x <= g[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (g[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    *i = lo;
    *t = (x - g[lo]) / (g[hi] - g[lo]);
    return ENGINE_OK;
}

/* amp, phase of c cos(h psi) + s sin(h psi) = amp cos(h psi + phase) */
static void polar(double c, double s, double *amp, double *phase)
{
    *amp = hypot(c, s);
    *phase = atan2(-s, c);
}

int measure_harmonics(const double *psi_deg, const double *f, int n, int nharm, double *mean, double *amp,
                      double *phase, char *err, size_t errn)
{
    if (!psi_deg || !f || !mean || !amp || !phase || nharm < 0 || nharm > MEASURE_HARMONICS || n < 2 * nharm + 1)
        return engine_error(err, errn, ENGINE_EINVAL, "harmonics: %d samples cannot determine %d harmonics", n, nharm);
    /* normal equations of f ~ a0 + sum_h (c_h cos h psi + s_h sin h psi): on a
     * uniform grid A^T A is diagonal (n, n/2, ...), so squaring the condition
     * number costs nothing there and little on the near-uniform grids of
     * measured airloads */
    const int p = 2 * nharm + 1;
    double A[NP_MAX * NP_MAX] = {0}, b[NP_MAX] = {0}, phi[NP_MAX];
    for (int k = 0; k < n; k++) {
        const double psi = psi_deg[k] * M_PI / 180.0;
        phi[0] = 1.0;
        for (int h = 1; h <= nharm; h++) {
            phi[2 * h - 1] = cos(h * psi);
            phi[2 * h] = sin(h * psi);
        }
        for (int a = 0; a < p; a++) {
            b[a] += phi[a] * f[k];
            for (int c = 0; c <= a; c++) A[a * p + c] += phi[a] * phi[c];
        }
    }
    for (int a = 0; a < p; a++)
        for (int c = a + 1; c < p; c++) A[a * p + c] = A[c * p + a];
    if (screen_spd_solve(A, b, p))
        return engine_error(err, errn, ENGINE_EINVAL, "harmonics: the azimuths do not determine %d harmonics", nharm);
    *mean = b[0];
    amp[0] = phase[0] = 0.0;
    for (int h = 1; h <= nharm; h++) polar(b[2 * h - 1], b[2 * h], &amp[h], &phase[h]);
    return ENGINE_OK;
}

/* The model's C_n M^2 at strip weights (i, t), grid azimuth j. */
static double model_cn(const double *cn, int nsec, int i, double t, int j)
{
    const double *row = cn + (size_t)j * nsec;
    return t > 0 ? (1 - t) * row[i] + t * row[i + 1] : row[i];
}

int measure_section_loads_residual(measure_workspace *w, engine_workspace *ews, const measure_section_loads *sl,
                                   measure_loads_result *out, char *err, size_t n)
{
    if (!w || !ews || !sl || !out) return engine_error(err, n, ENGINE_EINVAL, "section_loads: missing argument");
    const int m = sl->n;
    if (m < 1 || m > w->sz.load_samples)
        return engine_error(err, n, ENGINE_EINVAL, "section_loads: %d samples, the workspace serves 1..%d", m,
                            w->sz.load_samples);
    if (!sl->azimuth_deg || !sl->cn_m2)
        return engine_error(err, n, ENGINE_EINVAL, "section_loads: azimuth_deg and cn_m2 are required");
    if (!(sl->sigma >= 0) || !isfinite(sl->sigma))
        return engine_error(err, n, ENGINE_EINVAL, "section_loads.sigma must be > 0");
    for (int k = 0; k < m; k++) {
        if (!isfinite(sl->azimuth_deg[k]) || !isfinite(sl->cn_m2[k]))
            return engine_error(err, n, ENGINE_EINVAL, "section_loads: azimuth_deg[%d] and cn_m2[%d] must be finite", k,
                                k);
        if (k && !(sl->azimuth_deg[k] > sl->azimuth_deg[k - 1]))
            return engine_error(err, n, ENGINE_EINVAL, "section_loads.azimuth_deg must be increasing (at %d)", k);
    }
    if (!(sl->azimuth_deg[m - 1] - sl->azimuth_deg[0] < 360.0))
        return engine_error(err, n, ENGINE_EINVAL, "section_loads.azimuth_deg must span less than 360 deg");
    int nsec, nazi;
    const double *rr, *cn;
    int rc = engine_section_loads(ews, &nsec, &nazi, &rr, &cn, err, n);
    if (rc) return rc;
    int i;
    double t;
    if (measure_interp_weights(rr, nsec, sl->r_over_R, &i, &t))
        return engine_error(err, n, ENGINE_EINVAL, "section_loads.r_over_R %g lies outside the load strips %g..%g",
                            sl->r_over_R, rr[0], rr[nsec - 1]);
    const double sigma = sl->sigma > 0 ? sl->sigma : MEASURE_DEFAULT_SIGMA_CN;
    double ss = 0;
    for (int k = 0; k < m; k++) {
        /* periodic position on the grid psi_j = 360 j / nazi; a measured
         * azimuth on a grid node (to rounding) takes the node's value */
        double u = fmod(sl->azimuth_deg[k] / 360.0, 1.0);
        if (u < 0) u += 1.0;
        double x = u * nazi, xr = nearbyint(x);
        if (fabs(x - xr) < 1e-9) x = xr;
        int j = (int)floor(x);
        double f = x - j;
        j %= nazi;
        double v = model_cn(cn, nsec, i, t, j);
        if (f > 0) v = (1 - f) * v + f * model_cn(cn, nsec, i, t, (j + 1) % nazi);
        w->ld_model[k] = v;
        w->ld_diff[k] = v - sl->cn_m2[k];
        w->ld_norm[k] = w->ld_diff[k] / sigma;
        ss += w->ld_norm[k] * w->ld_norm[k];
    }
    out->n = out->count = m;
    out->model = w->ld_model;
    out->diff = w->ld_diff;
    out->norm = w->ld_norm;
    out->mean_sq = ss / m;
    int h = (m - 1) / 2;
    if (h > MEASURE_HARMONICS) h = MEASURE_HARMONICS;
    if (h > (nazi - 1) / 2) h = (nazi - 1) / 2;
    out->nharm = h;
    rc = measure_harmonics(sl->azimuth_deg, sl->cn_m2, m, h, &out->mean_measured, out->amp_measured,
                           out->phase_measured, err, n);
    if (rc) return rc;
    /* the model's harmonics: a DFT of its uniform grid (= least squares there) */
    double a0 = 0, c[MEASURE_HARMONICS + 1] = {0}, s[MEASURE_HARMONICS + 1] = {0};
    for (int j = 0; j < nazi; j++) {
        const double v = model_cn(cn, nsec, i, t, j), psi = 2.0 * M_PI * j / nazi;
        a0 += v;
        for (int q = 1; q <= h; q++) {
            c[q] += v * cos(q * psi);
            s[q] += v * sin(q * psi);
        }
    }
    out->mean_model = a0 / nazi;
    out->amp_model[0] = out->phase_model[0] = 0;
    for (int q = 1; q <= h; q++) polar(2 * c[q] / nazi, 2 * s[q] / nazi, &out->amp_model[q], &out->phase_model[q]);
    for (int q = h + 1; q <= MEASURE_HARMONICS; q++)
        out->amp_measured[q] = out->phase_measured[q] = out->amp_model[q] = out->phase_model[q] = 0;
    return ENGINE_OK;
}

/* ---------------------------------------------------------------- vortices */

/* The wake at blade 1's azimuth psi_deg into w->v*. */
static int wake_at(measure_workspace *w, engine_workspace *ews, const engine_condition *cond, const double *params,
                   const unsigned char *effects, double psi_deg, char *err, size_t n)
{
    for (int k = 0; k < w->blades; k++) {
        const size_t o = (size_t)k * w->nodes;
        int got = 0;
        int rc = engine_tip_vortex_at(ews, cond, params, effects, psi_deg, k, w->nodes, w->vx + o, w->vy + o, w->vz + o,
                                      w->vc + o, w->va + o, &got, err, n);
        if (rc) return rc;
        if (got != w->nodes) return engine_error(err, n, ENGINE_ESTATE, "vortices: the wake changed shape");
    }
    return ENGINE_OK;
}

int measure_vortex_residual(measure_workspace *w, engine_workspace *ews, const engine_condition *cond,
                            const double *params, const unsigned char *effects, const measure_vortex *v, int nv,
                            measure_vortex_result *out, char *err, size_t n)
{
    if (!w || !ews || !cond || !out || (nv > 0 && !v))
        return engine_error(err, n, ENGINE_EINVAL, "vortices: missing argument");
    if (nv < 0 || nv > w->sz.vortices)
        return engine_error(err, n, ENGINE_EINVAL, "vortices: %d centres, the workspace serves %d", nv, w->sz.vortices);
    for (int q = 0; q < nv; q++)
        if (!isfinite(v[q].psi_ref_deg) || !isfinite(v[q].x_m) || !isfinite(v[q].y_m) || !isfinite(v[q].z_m) ||
            !(v[q].core_radius_m >= 0) || !isfinite(v[q].core_radius_m) || !(v[q].sigma_R >= 0) ||
            !isfinite(v[q].sigma_R) || !(v[q].max_age_deg >= 0))
            return engine_error(err, n, ENGINE_EINVAL,
                                "vortices[%d]: psi_ref_deg and x_m, y_m, z_m must be finite, core and sigma >= 0", q);
    double ss = 0, have_psi = NAN;
    for (int q = 0; q < nv; q++) {
        if (!(v[q].psi_ref_deg == have_psi)) { /* consecutive centres of one image share the wake */
            int rc = wake_at(w, ews, cond, params, effects, v[q].psi_ref_deg, err, n);
            if (rc) return rc;
            have_psi = v[q].psi_ref_deg;
        }
        const double px = v[q].x_m, py = v[q].y_m, pz = v[q].z_m;
        double best = INFINITY;
        measure_vortex_miss *mq = &w->miss[q];
        const double amax = v[q].max_age_deg > 0 ? v[q].max_age_deg : INFINITY;
        for (int k = 0; k < w->blades; k++)
            for (int s = 0; s + 1 < w->nodes; s++) {
                const size_t a = (size_t)k * w->nodes + s, b = a + 1;
                if (w->va[a] > amax) continue; /* older than the age window */
                /* the part of the segment within the window: t in [0, tmax] */
                const double tmax = w->va[b] > amax ? (amax - w->va[a]) / (w->va[b] - w->va[a]) : 1.0;
                const double ex = w->vx[b] - w->vx[a], ey = w->vy[b] - w->vy[a], ez = w->vz[b] - w->vz[a];
                const double l2 = ex * ex + ey * ey + ez * ez;
                double t = l2 > 0 ? ((px - w->vx[a]) * ex + (py - w->vy[a]) * ey + (pz - w->vz[a]) * ez) / l2 : 0;
                t = t < 0 ? 0 : (t > tmax ? tmax : t);
                const double dx = w->vx[a] + t * ex - px, dy = w->vy[a] + t * ey - py, dz = w->vz[a] + t * ez - pz;
                const double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 < best) {
                    best = d2;
                    mq->dx_m = dx;
                    mq->dy_m = dy;
                    mq->dz_m = dz;
                    mq->blade = k;
                    mq->age_deg = w->va[a] + t * (w->va[b] - w->va[a]);
                    mq->core_m = w->vc[a] + t * (w->vc[b] - w->vc[a]);
                }
            }
        mq->dist_m = sqrt(best);
        mq->dist_R = mq->dist_m / w->R;
        mq->core_diff_m = v[q].core_radius_m > 0 ? mq->core_m - v[q].core_radius_m : NAN;
        mq->norm = mq->dist_R / (v[q].sigma_R > 0 ? v[q].sigma_R : MEASURE_DEFAULT_SIGMA_R);
        ss += mq->norm * mq->norm;
    }
    out->n = out->count = nv;
    out->miss = w->miss;
    out->mean_sq = nv ? ss / nv : 0.0;
    return ENGINE_OK;
}

/* ---------------------------------------------------------------- objective */

int measure_objective(const measure_kind_weights *kw, const measure_levels_result *lv, const measure_loads_result *ld,
                      const measure_vortex_result *vx, double *J, char *err, size_t n)
{
    if (!J) return engine_error(err, n, ENGINE_EINVAL, "objective: J is required");
    const measure_kind_weights one = {1, 1, 1}, *k = kw ? kw : &one;
    if (!(k->levels >= 0) || !(k->section_loads >= 0) || !(k->vortices >= 0) || !isfinite(k->levels) ||
        !isfinite(k->section_loads) || !isfinite(k->vortices))
        return engine_error(err, n, ENGINE_EINVAL, "kind_weights: levels, section_loads, vortices must be >= 0");
    double s = 0;
    if (lv && lv->count > 0) s += k->levels * lv->mean_sq;
    if (ld && ld->count > 0) s += k->section_loads * ld->mean_sq;
    if (vx && vx->count > 0) s += k->vortices * vx->mean_sq;
    *J = s;
    return ENGINE_OK;
}

double measure_vortex_age_window_deg(double mu)
{
    if (!(mu >= 0.01) || !isfinite(mu)) return 0.0;
    double a = 2.0 / mu * 180.0 / M_PI;
    return a > 360.0 ? a : 360.0;
}
