/* identify_core.c — dataset conditions in engine terms and the
 * harmonics-solved evaluation shared by identification and diagnostics
 * (identify_core.h). */
#include "api/identify_core.h"
#include "api/datasets.h"
#include "api/validate.h"
#include "engine/effects.h"
#include "engine/signal/metrics.h"
#include "engine/signal/resample.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void remove_mean(double *x, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += x[i];
    s /= n;
    for (int i = 0; i < n; i++) x[i] -= s;
}

/* ---- loading the problem from the job's request and its dataset ---- */

static int cond_fail(int status, char *field, size_t fn, const char *f, char *msg, size_t mn, const char *fmt, ...)
    __attribute__((format(printf, 7, 8)));

static int cond_fail(int status, char *field, size_t fn, const char *f, char *msg, size_t mn, const char *fmt, ...)
{
    if (field && fn) snprintf(field, fn, "%s", f ? f : "");
    if (msg && mn) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, mn, fmt, ap);
        va_end(ap);
    }
    return status;
}

/* The flight condition of a stored dataset condition, by the validator of
 * the requests (api_condition_parse_v): a field and a message, no problem
 * document. */
static int condition_read(const json_t *j, engine_condition *c, char *field, size_t fn, char *msg, size_t mn)
{
    api_invalid e = {0};
    if (!api_condition_parse_v(j, "condition", c, &e)) return 0;
    return cond_fail(ENGINE_EINVAL, field, fn, e.field, msg, mn, "%s", e.detail);
}

static int identify_cond_observers(identify_cond *c, const json_t *obs, const api_rotor *rotor, const json_t *weights,
                                   int samples_req, char *field, size_t fn, char *msg, size_t mn);

static int cond_read(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights, int samples_req,
                     int any, char *field, size_t fn, char *msg, size_t mn)
{
    int rc = condition_read(json_object_get(jc, "condition"), &c->cond, field, fn, msg, mn);
    if (rc) return rc;
    snprintf(c->label, sizeof c->label, "%s", json_string_value(json_object_get(jc, "label")));
    const char *ph = json_string_value(json_object_get(jc, "phase_reference"));
    c->unknown_phase = ph && strcmp(ph, "unknown") == 0;
    if (!any && api_dataset_cond_no_time_history(jc, msg, mn))
        return cond_fail(ENGINE_EINVAL, field, fn, "observers", NULL, 0, "-");
    /* the time histories only: observers with levels alone are skipped (issue 14 uses them) */
    json_t *obs = json_object_get(jc, "observers");
    json_t *th = json_array();
    if (!th) return cond_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory");
    size_t oi;
    json_t *oj;
    json_array_foreach(obs, oi, oj) if (json_object_get(oj, "pressure_pa") && json_array_append(th, oj))
    {
        json_decref(th);
        return cond_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory");
    }
    rc = identify_cond_observers(c, th, rotor, weights, samples_req, field, fn, msg, mn);
    json_decref(th);
    return rc;
}

int identify_cond_read(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                       int samples_req, char *field, size_t fn, char *msg, size_t mn)
{
    return cond_read(c, jc, rotor, weights, samples_req, 0, field, fn, msg, mn);
}

int identify_cond_read_any(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                           int samples_req, char *field, size_t fn, char *msg, size_t mn)
{
    return cond_read(c, jc, rotor, weights, samples_req, 1, field, fn, msg, mn);
}

/* The observers of identify_cond_read (those with time histories) into c. */
static int identify_cond_observers(identify_cond *c, const json_t *obs, const api_rotor *rotor, const json_t *weights,
                                   int samples_req, char *field, size_t fn, char *msg, size_t mn)
{
    int rc;
    c->nobs = (int)json_array_size(obs);
    c->period_s = 2 * M_PI * rotor->r.radius_m / (c->cond.mach_hover * c->cond.sound_speed_m_s);
    int nmax = 0;
    for (int i = 0; i < c->nobs; i++) {
        int k = (int)json_array_size(json_object_get(json_array_get(obs, (size_t)i), "pressure_pa"));
        if (k > nmax) nmax = k;
    }
    c->samples = samples_req > 0 ? samples_req : (nmax < IDENTIFY_DEFAULT_SAMPLES ? nmax : IDENTIFY_DEFAULT_SAMPLES);
    if (c->samples % 2) c->samples++;
    if (c->samples < 2) c->samples = 2; /* no time history (levels, loads, vortices only): nothing is sampled */
    size_t no = (size_t)c->nobs, ns = (size_t)c->samples;
    c->xyz = calloc(no, sizeof *c->xyz);
    c->az = calloc(no * 6 + no * ns, sizeof(double));
    c->olabel = calloc(no, sizeof *c->olabel);
    double *x = malloc(sizeof(double) * (size_t)(nmax > 0 ? nmax : 1)); /* one record as read */
    if (!c->xyz || !c->az || !c->olabel || !x) {
        free(x);
        return cond_fail(ENGINE_ENOMEM, field, fn, NULL, msg, mn, "out of memory");
    }
    c->el = c->az + no;
    c->r = c->el + no;
    c->w = c->r + no;
    c->noise = c->w + no;
    c->meas = c->noise + 2 * no;
    resample_workspace *rs = NULL; /* for records of another length; remade when the length changes */
    rc = 0;
    for (int i = 0; i < c->nobs && !rc; i++) {
        json_t *o = json_array_get(obs, (size_t)i);
        char f[64];
        snprintf(f, sizeof f, "observers[%d]", i);
        api_response res = {0};
        if (api_observer_position(o, "observer", &c->xyz[i], &c->az[i], &c->el[i], &c->r[i], &res)) {
            api_response_clear(&res);
            rc = cond_fail(ENGINE_EINVAL, field, fn, f, msg, mn, "observer %d has no position", i);
            break;
        }
        const char *lab = json_string_value(json_object_get(o, "label"));
        snprintf(c->olabel[i], sizeof c->olabel[i], "%s", lab ? lab : "");
        json_t *pw = json_object_get(o, "weight");
        c->w[i] = pw ? json_number_value(pw) : 1.0;
        json_t *wl = lab ? json_object_get(weights, lab) : NULL;
        if (wl) c->w[i] = json_number_value(wl);
        c->noise[i] = json_number_value(json_object_get(o, "noise_pa"));
        json_t *pa = json_object_get(o, "pressure_pa");
        int k = (int)json_array_size(pa);
        for (int j = 0; j < k; j++) x[j] = json_number_value(json_array_get(pa, (size_t)j));
        double *y = c->meas + (size_t)i * ns;
        if (k == c->samples) {
            memcpy(y, x, sizeof(double) * (size_t)k);
        } else if (k < 1) {
            memset(y, 0, sizeof(double) * ns); /* no record: nothing to fit */
        } else {
            if (rs && resample_in_length(rs) != k) {
                resample_free(rs);
                rs = NULL;
            }
            char err[128];
            int st = ENGINE_OK;
            if (!rs && !(rs = resample_alloc(k, c->samples, &st, err, sizeof err))) {
                rc = cond_fail(st, field, fn, f, msg, mn, "%s", err);
                break;
            }
            resample_run(rs, x, y);
        }
        remove_mean(y, c->samples);
    }
    resample_free(rs);
    free(x);
    return rc;
}

static int cond_load(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights, int samples_req,
                     int any, char *err, size_t n)
{
    char field[64] = "", msg[256] = "";
    int rc = cond_read(c, jc, rotor, weights, samples_req, any, field, sizeof field, msg, sizeof msg);
    if (rc) {
        if (!strncmp(field, "condition", 9))
            snprintf(err, n, "dataset condition: %s", msg);
        else
            snprintf(err, n, "%s", msg);
    }
    return rc ? -1 : 0;
}

int identify_cond_load(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                       int samples_req, char *err, size_t n)
{
    return cond_load(c, jc, rotor, weights, samples_req, 0, err, n);
}

int identify_cond_load_any(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                           int samples_req, char *err, size_t n)
{
    return cond_load(c, jc, rotor, weights, samples_req, 1, err, n);
}

int identify_coarse_samples(int blades, int floor)
{
    /* rotor harmonic METRICS_BVI_HI * blades below Nyquist, rounded up to 64 */
    int need = 2 * METRICS_BVI_HI * (blades > 0 ? blades : 1) + 2;
    need = (need + 63) / 64 * 64;
    return need > floor ? need : floor;
}

/* a coarse problem is made only when the full one (observers x samples) is at least this many times larger */
#define COARSE_GAIN 2

int identify_cond_coarse(const identify_cond *c, int max_obs, int samples, identify_cond *out)
{
    int live = 0;
    for (int o = 0; o < c->nobs; o++) live += c->w[o] > 0;
    if (samples % 2) samples++;
    if (samples > c->samples) samples = c->samples;
    if (max_obs < 1 || (live <= max_obs && samples >= c->samples) || live == 0) return 0;
    int k = live < max_obs ? live : max_obs;
    /* only where it pays: a coarse problem of more than half the full one saves less than the refinement on
     * everything costs again, and loses the information of what it drops */
    if ((double)k * samples * COARSE_GAIN > (double)live * c->samples) return 0;
    int *pick = malloc(sizeof(int) * (size_t)k);
    double *dmin = malloc(sizeof(double) * (size_t)c->nobs), (*u)[3] = malloc(sizeof *u * (size_t)c->nobs);
    memset(out, 0, sizeof *out);
    int rc = ENGINE_ENOMEM;
    if (!pick || !dmin || !u) goto done;
    /* the first: the loudest record (weighted); then the farthest in direction from those taken */
    int first = -1;
    double best = -1;
    for (int o = 0; o < c->nobs; o++) {
        const engine_observer *x = &c->xyz[o];
        double r = sqrt(x->x_m * x->x_m + x->y_m * x->y_m + x->z_m * x->z_m);
        u[o][0] = r > 0 ? x->x_m / r : 0, u[o][1] = r > 0 ? x->y_m / r : 0, u[o][2] = r > 0 ? x->z_m / r : 0;
        double e = 0;
        for (int i = 0; i < c->samples; i++)
            e += c->meas[(size_t)o * (size_t)c->samples + (size_t)i] *
                 c->meas[(size_t)o * (size_t)c->samples + (size_t)i];
        e *= c->w[o];
        dmin[o] = c->w[o] > 0 ? 1e300 : -1;
        if (c->w[o] > 0 && e > best) best = e, first = o;
    }
    for (int j = 0; j < k; j++) {
        int o = first;
        if (j > 0) {
            double far = -1;
            for (int q = 0; q < c->nobs; q++)
                if (dmin[q] > far) far = dmin[q], o = q;
        }
        pick[j] = o;
        for (int q = 0; q < c->nobs; q++) {
            if (dmin[q] < 0) continue;
            double d = 1 - (u[q][0] * u[o][0] + u[q][1] * u[o][1] + u[q][2] * u[o][2]);
            if (d < dmin[q]) dmin[q] = d;
        }
        dmin[o] = -1;
    }
    /* keep the dataset's order of the observers taken */
    for (int i = 1; i < k; i++)
        for (int j = i; j > 0 && pick[j] < pick[j - 1]; j--) {
            int t = pick[j];
            pick[j] = pick[j - 1];
            pick[j - 1] = t;
        }
    *out = *c;
    out->nobs = k;
    out->samples = samples;
    size_t no = (size_t)k, ns = (size_t)samples;
    out->xyz = calloc(no, sizeof *out->xyz);
    out->az = calloc(no * 6 + no * ns, sizeof(double));
    out->olabel = calloc(no, sizeof *out->olabel);
    if (!out->xyz || !out->az || !out->olabel) goto done;
    out->el = out->az + no;
    out->r = out->el + no;
    out->w = out->r + no;
    out->noise = out->w + no;
    out->meas = out->noise + 2 * no;
    resample_workspace *rs = NULL;
    char err[128];
    int st = ENGINE_OK;
    if (samples != c->samples && !(rs = resample_alloc(c->samples, samples, &st, err, sizeof err))) {
        rc = st < 0 ? st : ENGINE_ENOMEM;
        goto done;
    }
    for (int j = 0; j < k; j++) {
        int o = pick[j];
        out->xyz[j] = c->xyz[o];
        out->az[j] = c->az[o], out->el[j] = c->el[o], out->r[j] = c->r[o];
        out->w[j] = c->w[o], out->noise[j] = c->noise[o];
        memcpy(out->olabel[j], c->olabel[o], sizeof out->olabel[j]);
        const double *x = c->meas + (size_t)o * (size_t)c->samples;
        double *y = out->meas + (size_t)j * ns;
        if (rs)
            resample_run(rs, x, y);
        else
            memcpy(y, x, sizeof(double) * ns);
        remove_mean(y, samples);
    }
    resample_free(rs);
    rc = 1;
done:
    if (rc != 1 && out->xyz != c->xyz) identify_cond_free(out);
    if (rc != 1) memset(out, 0, sizeof *out);
    free(pick);
    free(dmin);
    free(u);
    return rc;
}

void identify_cond_free(identify_cond *c)
{
    free(c->xyz);
    free(c->az);
    free(c->olabel);
}

/* ---- the harmonics-solved evaluation: the engine's solver ---- */

ident_condition identify_cond_engine(const identify_cond *c)
{
    return (ident_condition){&c->cond, c->nobs, c->samples, c->unknown_phase, c->xyz, c->meas, c->w};
}

identify_solver *identify_solver_alloc(const api_rotor *rotor, identify_cond *conds, int ncond, double p,
                                       const unsigned char *effects, char *err, size_t n)
{
    ident_condition *ec = malloc(sizeof *ec * (size_t)(ncond > 0 ? ncond : 1));
    if (!ec) return snprintf(err, n, "out of memory for the solver"), NULL;
    for (int c = 0; c < ncond; c++) ec[c] = identify_cond_engine(&conds[c]);
    identify_solver *s = ident_solver_alloc(&rotor->r, ec, ncond, p, effects, NULL, err, n);
    free(ec); /* the solver keeps its own copy of the descriptors */
    return s;
}

void identify_solver_free(identify_solver *s) { ident_solver_free(s); }

double identify_solver_error(identify_solver *s, const double *params, const unsigned char *effects, int solve,
                             int align, double *solved)
{
    return ident_solver_error(s, params, effects, solve, align, solved);
}

double identify_solver_refit(identify_solver *s, double *params, const unsigned char *effects, const int *idx, int nidx,
                             const double *lo, const double *hi, int max_iter)
{
    return ident_solver_refit(s, params, effects, idx, nidx, lo, hi, max_iter);
}
