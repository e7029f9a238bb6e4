/* datasets.c — POST /datasets: a measurement dataset (CONTRACT.md), as JSON
 * or as CSV, validated in full before it is stored. A condition holds any
 * mix of observers with a time history (pressure_pa) and/or levels,
 * section_loads and vortices (CONTRACT.md, "Measurements beyond time
 * histories"); {"hemisphere_id", ...} makes a levels dataset of a stored
 * hemisphere (api/hemispheres.c). The summary counts each kind.
 *
 * CSV (one condition per file): metadata lines "# key: value" — name,
 * source, label, phase_reference, sample_rate_hz, rotor (JSON on one line),
 * condition (JSON on one line) — and one line per observer
 * "# observer: LABEL azimuth_deg=150 elevation_deg=45 radius_m=3.25 [noise_pa=1.5] [weight=1]";
 * then a header row naming the observer columns, then one row per sample. */
#include "api/datasets.h"
#include "api/dataset_derive.h"
#include "api/handlers.h"
#include "api/hemispheres.h"
#include "api/validate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const sources[] = {"wind_tunnel", "flight_test", "synthetic", "simulation", NULL};

static int one_of(const char *s, const char *const *list)
{
    for (int i = 0; s && list[i]; i++)
        if (strcmp(s, list[i]) == 0) return 1;
    return 0;
}

static int string_field(const json_t *o, const char *key, const char *path, int required, size_t maxlen,
                        const char **out, api_invalid *e)
{
    char f[160];
    snprintf(f, sizeof f, "%s%s%s", path, *path ? "." : "", key);
    json_t *v = json_object_get(o, key);
    if (!v) {
        *out = NULL;
        return required ? api_invalid_set(e, API_P_VALIDATION, f, "%s is required", f) : 0;
    }
    if (!json_is_string(v) || json_string_length(v) == 0 || json_string_length(v) > maxlen)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a string of 1..%zu characters", f, maxlen);
    *out = json_string_value(v);
    return 0;
}

/* A level in dB: a number in the sane range. */
static int level_ok(const json_t *v)
{
    double x = json_number_value(v);
    return json_is_number(v) && isfinite(x) && x >= DATASET_LEVEL_MIN_DB && x <= DATASET_LEVEL_MAX_DB;
}

/* An observer's levels: at least one metric, bands_db of exactly 31 bands. */
static int levels_check(const json_t *l, const char *f, api_invalid *e)
{
    static const char *const known[] = {"bvispl_db", "oaspl_db", "lfspl_db", "dba", "bands_db", "sigma_db", NULL};
    static const char *const metric[] = {"bvispl_db", "oaspl_db", "lfspl_db", "dba", NULL};
    if (!json_is_object(l)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
    if (api_only_keys_v(l, f, known, e)) return e->status;
    int have = 0;
    double x;
    for (int i = 0; metric[i]; i++) {
        if (!json_object_get(l, metric[i])) continue;
        if (api_number_v(l, metric[i], f, 1, 0, DATASET_LEVEL_MIN_DB, DATASET_LEVEL_MAX_DB, &x, e)) return e->status;
        have = 1;
    }
    json_t *b = json_object_get(l, "bands_db");
    char bf[200];
    api_path(bf, sizeof bf, "%s.bands_db", f);
    if (b) {
        if (!json_is_array(b))
            return api_invalid_set(e, API_P_VALIDATION, bf,
                                   "%s must be an array of %d levels (null where not measured)", bf, DATASET_BANDS);
        if (json_array_size(b) != DATASET_BANDS)
            return api_invalid_set(e, API_P_VALIDATION, bf, "%s has %zu values; %d are required", bf,
                                   json_array_size(b), DATASET_BANDS);
        int any = 0;
        for (size_t k = 0; k < DATASET_BANDS; k++) {
            json_t *v = json_array_get(b, k);
            if (json_is_null(v)) continue;
            if (!level_ok(v))
                return api_invalid_set(e, API_P_VALIDATION, bf, "%s[%zu] must be a level in [%g, %g] dB or null", bf, k,
                                       DATASET_LEVEL_MIN_DB, DATASET_LEVEL_MAX_DB);
            any = 1;
        }
        if (!any) return api_invalid_set(e, API_P_VALIDATION, bf, "%s has no value: every band is null", bf);
        have = 1;
    }
    if (!have)
        return api_invalid_set(e, API_P_VALIDATION, f,
                               "%s has no metric: give at least one of bvispl_db, oaspl_db, lfspl_db, dba, bands_db",
                               f);
    if (api_number_v(l, "sigma_db", f, 0, 1, 0, 100, &x, e)) return e->status;
    if (!(x > 0)) {
        api_path(bf, sizeof bf, "%s.sigma_db", f);
        return api_invalid_set(e, API_P_VALIDATION, bf, "%s must be above 0 dB", bf);
    }
    return 0;
}

/* A time history: samples consistent with the period. */
static int pressure_check(const json_t *o, const char *f, double fs_hz, double period_s, dataset_summary *sum,
                          api_invalid *e)
{
    char pf[200];
    api_path(pf, sizeof pf, "%s.pressure_pa", f);
    json_t *p = json_object_get(o, "pressure_pa");
    if (!json_is_array(p)) return api_invalid_set(e, API_P_VALIDATION, pf, "%s must be an array of numbers", pf);
    size_t n = json_array_size(p);
    if (n < DATASET_MIN_SAMPLES || n > DATASET_MAX_SAMPLES)
        return api_invalid_set(e, API_P_VALIDATION, pf, "%s has %zu samples; %d..%d are accepted", pf, n,
                               DATASET_MIN_SAMPLES, DATASET_MAX_SAMPLES);
    for (size_t k = 0; k < n; k++) {
        json_t *v = json_array_get(p, k);
        if (!json_is_number(v) || !isfinite(json_number_value(v)) || fabs(json_number_value(v)) > 1e6)
            return api_invalid_set(e, API_P_VALIDATION, pf, "%s[%zu] must be a finite pressure in pascals", pf, k);
    }
    double t = (double)n / fs_hz;
    if (fabs(t - period_s) > DATASET_PERIOD_TOL * period_s)
        return api_invalid_set(
            e, API_P_VALIDATION, pf,
            "%s holds %zu samples at %g Hz = %.6g s, but one revolution at this condition "
            "lasts %.6g s (M_H a0 / R); the record must cover exactly one revolution (within %.0f %%)",
            pf, n, fs_hz, t, period_s, DATASET_PERIOD_TOL * 100);
    sum->samples += (long)n;
    return 0;
}

/* One observer of a condition: position, and a time history (pressure_pa)
 * or levels or both; the sample rate and the one-revolution rule concern
 * the time history only. */
static int observer_check(const json_t *o, const char *f, double period_s, dataset_summary *sum, api_invalid *e)
{
    static const char *const known[] = {"label",  "azimuth_deg", "elevation_deg",  "radius_m",    "x_m",
                                        "y_m",    "z_m",         "sample_rate_hz", "pressure_pa", "noise_pa",
                                        "weight", "levels",      "tail_rotor",     NULL};
    if (!json_is_object(o)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
    if (api_only_keys_v(o, f, known, e)) return e->status;
    const char *label;
    if (string_field(o, "label", f, 1, 64, &label, e)) return e->status;
    engine_observer xyz;
    double az, el, r;
    if (api_observer_position_v(o, f, &xyz, &az, &el, &r, e)) return e->status;
    double fs_hz, noise, w;
    json_t *lv = json_object_get(o, "levels");
    int th = json_object_get(o, "pressure_pa") || !lv;
    if (api_number_v(o, "sample_rate_hz", f, th, 0, 100, 1e7, &fs_hz, e) ||
        api_number_v(o, "noise_pa", f, 0, 0, 0, 1e5, &noise, e) || api_number_v(o, "weight", f, 0, 1, 0, 1e6, &w, e))
        return e->status;
    if (th && pressure_check(o, f, fs_hz, period_s, sum, e)) return e->status;
    /* the tail rotor's revolution beside the main rotor's (/process separates it): one tail revolution */
    const json_t *tr = json_object_get(o, "tail_rotor");
    if (tr) {
        static const char *const tk[] = {"pressure_pa", "sample_rate_hz", NULL};
        char tf[200];
        api_path(tf, sizeof tf, "%s.tail_rotor", f);
        double tfs;
        if (!json_is_object(tr) || !th)
            return api_invalid_set(e, API_P_VALIDATION, tf, "%s must be an object beside a pressure_pa", tf);
        if (api_only_keys_v(tr, tf, tk, e) || api_number_v(tr, "sample_rate_hz", tf, 1, 0, 100, 1e7, &tfs, e))
            return e->status;
        if (pressure_check(tr, tf, tfs, json_array_size(json_object_get(tr, "pressure_pa")) / tfs, sum, e))
            return e->status;
    }
    if (lv) {
        char lf[200];
        api_path(lf, sizeof lf, "%s.levels", f);
        if (levels_check(lv, lf, e)) return e->status;
        sum->level_observers++;
    }
    sum->observers++;
    return 0;
}

/* An array member of o of the same length as azimuth_deg, finite numbers of at most lim. */
static int load_array(const json_t *o, const char *key, const char *f, size_t n, int required, api_invalid *e)
{
    char af[200];
    api_path(af, sizeof af, "%s.%s", f, key);
    json_t *a = json_object_get(o, key);
    if (!a) return required ? api_invalid_set(e, API_P_VALIDATION, af, "%s is required", af) : 0;
    if (!json_is_array(a)) return api_invalid_set(e, API_P_VALIDATION, af, "%s must be an array of numbers", af);
    if (json_array_size(a) != n)
        return api_invalid_set(e, API_P_VALIDATION, af, "%s has %zu values; azimuth_deg has %zu", af,
                               json_array_size(a), n);
    for (size_t k = 0; k < n; k++) {
        json_t *v = json_array_get(a, k);
        if (!json_is_number(v) || !isfinite(json_number_value(v)) || fabs(json_number_value(v)) > 100)
            return api_invalid_set(e, API_P_VALIDATION, af, "%s[%zu] must be a finite coefficient (|value| <= 100)", af,
                                   k);
    }
    return 0;
}

/* section_loads: blade 1's C_n M^2 (and C_m M^2) against azimuth at one radial station. */
static int section_loads_check(const json_t *s, const char *f, dataset_summary *sum, api_invalid *e)
{
    static const char *const known[] = {"r_over_R",    "azimuth_deg", "cn_m2", "cm_m2",
                                        "sigma_cn_m2", "sigma_cm_m2", NULL};
    if (!json_is_object(s)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
    if (api_only_keys_v(s, f, known, e)) return e->status;
    char af[200];
    double x;
    if (api_number_v(s, "r_over_R", f, 1, 0, 0, 1, &x, e)) return e->status;
    if (!(x > 0)) {
        api_path(af, sizeof af, "%s.r_over_R", f);
        return api_invalid_set(e, API_P_VALIDATION, af, "%s must be in (0, 1]", af);
    }
    static const char *const sig[] = {"sigma_cn_m2", "sigma_cm_m2"};
    for (int i = 0; i < 2; i++) {
        if (api_number_v(s, sig[i], f, 0, 1, 0, 100, &x, e)) return e->status;
        api_path(af, sizeof af, "%s.%s", f, sig[i]);
        if (!(x > 0)) return api_invalid_set(e, API_P_VALIDATION, af, "%s must be above 0", af);
    }
    api_path(af, sizeof af, "%s.azimuth_deg", f);
    json_t *a = json_object_get(s, "azimuth_deg");
    size_t n = json_array_size(a);
    if (!json_is_array(a) || n < DATASET_MIN_LOAD_SAMPLES || n > DATASET_MAX_SAMPLES)
        return api_invalid_set(e, API_P_VALIDATION, af, "%s must be an array of %d..%d azimuths in degrees", af,
                               DATASET_MIN_LOAD_SAMPLES, DATASET_MAX_SAMPLES);
    for (size_t k = 0; k < n; k++) {
        json_t *v = json_array_get(a, k);
        double p = json_number_value(v);
        if (!json_is_number(v) || !isfinite(p) || p < 0 || p >= 360)
            return api_invalid_set(e, API_P_VALIDATION, af, "%s[%zu] must be an azimuth in [0, 360) degrees", af, k);
        if (k && !(p > json_number_value(json_array_get(a, k - 1))))
            return api_invalid_set(e, API_P_VALIDATION, af, "%s[%zu] is not above the previous one", af, k);
    }
    if (load_array(s, "cn_m2", f, n, 1, e) || load_array(s, "cm_m2", f, n, 0, e)) return e->status;
    sum->section_load_samples += (long)n;
    return 0;
}

/* vortices[]: measured tip-vortex centres in the hub frame. */
static int vortices_check(const json_t *v, const char *f, dataset_summary *sum, api_invalid *e)
{
    static const char *const known[] = {"psi_ref_deg", "x_m", "y_m", "z_m", "core_radius_m", "side", "label", NULL};
    if (!json_is_array(v) || json_array_size(v) == 0 || json_array_size(v) > DATASET_MAX_VORTICES)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an array of 1..%d vortices", f,
                               DATASET_MAX_VORTICES);
    for (size_t i = 0; i < json_array_size(v); i++) {
        const json_t *o = json_array_get(v, i);
        char vf[200];
        api_path(vf, sizeof vf, "%s[%zu]", f, i);
        if (!json_is_object(o)) return api_invalid_set(e, API_P_VALIDATION, vf, "%s must be an object", vf);
        if (api_only_keys_v(o, vf, known, e)) return e->status;
        double x;
        const char *side, *label;
        if (api_number_v(o, "psi_ref_deg", vf, 1, 0, -360, 720, &x, e) ||
            api_number_v(o, "x_m", vf, 1, 0, -1e4, 1e4, &x, e) || api_number_v(o, "y_m", vf, 1, 0, -1e4, 1e4, &x, e) ||
            api_number_v(o, "z_m", vf, 1, 0, -1e4, 1e4, &x, e) ||
            api_number_v(o, "core_radius_m", vf, 0, 1, 0, 1e3, &x, e) || string_field(o, "side", vf, 0, 16, &side, e) ||
            string_field(o, "label", vf, 0, 128, &label, e))
            return e->status;
        char sf[220];
        api_path(sf, sizeof sf, "%s.core_radius_m", vf);
        if (!(x > 0)) return api_invalid_set(e, API_P_VALIDATION, sf, "%s must be above 0", sf);
        api_path(sf, sizeof sf, "%s.side", vf);
        if (side && strcmp(side, "advancing") && strcmp(side, "retreating"))
            return api_invalid_set(e, API_P_VALIDATION, sf, "%s must be \"advancing\" or \"retreating\"", sf);
    }
    sum->vortices += (int)json_array_size(v);
    return 0;
}

static int condition_check(const json_t *c, const char *f, const api_rotor *rotor, dataset_summary *sum, api_invalid *e)
{
    static const char *const known[] = {"label",         "condition", "phase_reference", "observers",
                                        "section_loads", "vortices",  "flight",          NULL};
    if (!json_is_object(c)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an object", f);
    if (api_only_keys_v(c, f, known, e)) return e->status;
    const char *label, *phase;
    char sub[200];
    if (string_field(c, "label", f, 1, 128, &label, e) || string_field(c, "phase_reference", f, 0, 32, &phase, e))
        return e->status;
    if (phase && strcmp(phase, "once_per_rev") && strcmp(phase, "unknown")) {
        snprintf(sub, sizeof sub, "%s.phase_reference", f);
        return api_invalid_set(e, API_P_VALIDATION, sub, "%s must be \"once_per_rev\" or \"unknown\"", sub);
    }
    engine_condition cond;
    snprintf(sub, sizeof sub, "%s.condition", f);
    if (api_condition_parse_v(json_object_get(c, "condition"), sub, &cond, e)) return e->status;
    double omega = cond.mach_hover * cond.sound_speed_m_s / rotor->r.radius_m;
    double period = 2 * M_PI / omega;
    json_t *obs = json_object_get(c, "observers");
    json_t *loads = json_object_get(c, "section_loads"), *vort = json_object_get(c, "vortices");
    snprintf(sub, sizeof sub, "%s.observers", f);
    size_t nth = 0, nobs = json_array_size(obs);
    for (size_t i = 0; i < nobs; i++) nth += json_object_get(json_array_get(obs, i), "pressure_pa") != NULL;
    /* observers may be left out when the condition has section loads or vortices */
    if ((obs || (!loads && !vort)) && (!json_is_array(obs) || nobs == 0 || nth > DATASET_MAX_OBSERVERS))
        return api_invalid_set(e, API_P_VALIDATION, sub, "%s must be an array of 1..%d observers", sub,
                               DATASET_MAX_OBSERVERS);
    if (nobs > DATASET_MAX_LEVEL_OBSERVERS)
        return api_invalid_set(e, API_P_VALIDATION, sub, "%s has %zu observers; at most %d (%d with pressure_pa)", sub,
                               nobs, DATASET_MAX_LEVEL_OBSERVERS, DATASET_MAX_OBSERVERS);
    for (size_t i = 0; i < json_array_size(obs); i++) {
        char of[200];
        api_path(of, sizeof of, "%s[%zu]", sub, i);
        if (observer_check(json_array_get(obs, i), of, period, sum, e)) return e->status;
        const char *li = json_string_value(json_object_get(json_array_get(obs, i), "label"));
        for (size_t k = 0; k < i; k++)
            if (!strcmp(li, json_string_value(json_object_get(json_array_get(obs, k), "label")))) {
                api_path(of, sizeof of, "%s[%zu].label", sub, i);
                return api_invalid_set(e, API_P_VALIDATION, of, "%s \"%s\" repeats observer %zu's label", of, li, k);
            }
    }
    snprintf(sub, sizeof sub, "%s.section_loads", f);
    if (loads && section_loads_check(loads, sub, sum, e)) return e->status;
    snprintf(sub, sizeof sub, "%s.vortices", f);
    if (vort && vortices_check(vort, sub, sum, e)) return e->status;
    sum->conditions++;
    return 0;
}

int api_dataset_validate_v(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_invalid *e)
{
    static const char *const known[] = {"name", "source", "rotor", "conditions", "description", "id", NULL};
    memset(sum, 0, sizeof *sum);
    memset(rotor, 0, sizeof *rotor);
    if (!json_is_object(d)) return api_invalid_set(e, API_P_VALIDATION, "body", "a dataset is a JSON object");
    if (api_only_keys_v(d, "", known, e)) return e->status;
    const char *name, *source = NULL;
    const json_t *so = json_object_get(d, "source");
    if (string_field(d, "name", "", 1, 200, &name, e) ||
        (!json_is_object(so) && string_field(d, "source", "", 0, 32, &source, e)))
        return e->status;
    if (source && !one_of(source, sources))
        return api_invalid_set(e, API_P_VALIDATION, "source",
                               "source must be one of wind_tunnel, flight_test, synthetic, simulation");
    /* a source object is the provenance (free members); its kind, if any, is one of the sources */
    if (json_is_object(so) && json_object_get(so, "kind") &&
        !one_of(json_string_value(json_object_get(so, "kind")), sources))
        return api_invalid_set(e, API_P_VALIDATION, "source.kind",
                               "source.kind must be one of wind_tunnel, flight_test, synthetic, simulation");
    if (api_rotor_parse_v(json_object_get(d, "rotor"), "rotor", rotor, e)) return e->status;
    json_t *conds = json_object_get(d, "conditions");
    if (!json_is_array(conds) || json_array_size(conds) == 0 || json_array_size(conds) > DATASET_MAX_CONDITIONS)
        return api_invalid_set(e, API_P_VALIDATION, "conditions", "conditions must be an array of 1..%d conditions",
                               DATASET_MAX_CONDITIONS);
    for (size_t i = 0; i < json_array_size(conds); i++) {
        char f[64];
        snprintf(f, sizeof f, "conditions[%zu]", i);
        if (condition_check(json_array_get(conds, i), f, rotor, sum, e)) return e->status;
        const char *li = json_string_value(json_object_get(json_array_get(conds, i), "label"));
        for (size_t k = 0; k < i; k++)
            if (!strcmp(li, json_string_value(json_object_get(json_array_get(conds, k), "label")))) {
                snprintf(f, sizeof f, "conditions[%zu].label", i);
                return api_invalid_set(e, API_P_VALIDATION, f, "%s \"%s\" repeats condition %zu's label", f, li, k);
            }
    }
    if (sum->samples > DATASET_MAX_TOTAL_SAMPLES)
        return api_invalid_set(e, API_P_VALIDATION, "conditions", "the dataset holds %ld samples; at most %d",
                               sum->samples, DATASET_MAX_TOTAL_SAMPLES);
    return 0;
}

void api_dataset_count(const json_t *d, dataset_summary *sum)
{
    memset(sum, 0, sizeof *sum);
    size_t i, k;
    json_t *c, *o;
    json_array_foreach(json_object_get(d, "conditions"), i, c)
    {
        sum->conditions++;
        json_array_foreach(json_object_get(c, "observers"), k, o)
        {
            sum->observers++;
            sum->samples += (long)json_array_size(json_object_get(o, "pressure_pa"));
            sum->level_observers += json_object_get(o, "levels") != NULL;
        }
        sum->section_load_samples +=
            (long)json_array_size(json_object_get(json_object_get(c, "section_loads"), "azimuth_deg"));
        sum->vortices += (int)json_array_size(json_object_get(c, "vortices"));
    }
}

void api_dataset_summary_set(json_t *o, const dataset_summary *sum)
{
    json_object_set_new(o, "level_observers", json_integer(sum->level_observers));
    json_object_set_new(o, "section_load_samples", json_integer((json_int_t)sum->section_load_samples));
    json_object_set_new(o, "vortices", json_integer(sum->vortices));
}

int api_dataset_cond_no_time_history(const json_t *jc, char *msg, size_t n)
{
    size_t i;
    json_t *o;
    int levels = 0;
    json_array_foreach(json_object_get(jc, "observers"), i, o)
    {
        if (json_object_get(o, "pressure_pa")) return 0;
        levels |= json_object_get(o, "levels") != NULL;
    }
    const char *kind[3];
    int nk = 0;
    if (levels) kind[nk++] = "levels";
    if (json_object_get(jc, "section_loads")) kind[nk++] = "section loads";
    if (json_object_get(jc, "vortices")) kind[nk++] = "vortices";
    char what[64] = "no measurement";
    if (nk == 1) snprintf(what, sizeof what, "%s", kind[0]);
    if (nk == 2) snprintf(what, sizeof what, "%s and %s", kind[0], kind[1]);
    if (nk == 3) snprintf(what, sizeof what, "%s, %s and %s", kind[0], kind[1], kind[2]);
    const char *label = json_string_value(json_object_get(jc, "label"));
    snprintf(msg, n,
             "condition %s has %s but no pressure time histories; identification from these arrives with issue 14",
             label ? label : "?", what);
    return 1;
}

/* ---- CSV ---- */

int api_dataset_validate(const json_t *d, api_rotor *rotor, dataset_summary *sum, api_response *res)
{
    api_invalid e = {0};
    return api_dataset_validate_v(d, rotor, sum, &e) ? api_invalid_problem(res, &e) : 0;
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\r' || s[n - 1] == '\t')) s[--n] = 0;
    return s;
}

static int csv_observer(char *v, json_t *observers, int line, api_response *res)
{
    char *save = NULL, *label = strtok_r(v, " \t", &save);
    if (!label) return api_problem(res, API_P_VALIDATION, "csv", "line %d: an observer needs a label", line);
    json_t *o = json_pack("{s:s}", "label", label);
    for (char *kv = strtok_r(NULL, " \t", &save); kv; kv = strtok_r(NULL, " \t", &save)) {
        char *eq = strchr(kv, '=');
        char *end = NULL;
        double x = eq ? strtod(eq + 1, &end) : NAN;
        if (!eq || end == eq + 1 || *end) {
            json_decref(o);
            return api_problem(res, API_P_VALIDATION, "csv", "line %d: \"%s\" is not key=number", line, kv);
        }
        *eq = 0;
        json_object_set_new(o, kv, json_real(x));
    }
    json_object_set_new(o, "pressure_pa", json_array());
    json_array_append_new(observers, o);
    return 0;
}

static int csv_meta(json_t *d, json_t *cond, json_t *observers, char *line, int ln, double *fs, api_response *res)
{
    char *colon = strchr(line, ':');
    if (!colon) return 0; /* a comment */
    *colon = 0;
    char *k = trim(line + 1), *v = trim(colon + 1);
    if (!strcmp(k, "name") || !strcmp(k, "source"))
        json_object_set_new(d, k, json_string(v));
    else if (!strcmp(k, "label") || !strcmp(k, "phase_reference"))
        json_object_set_new(cond, k, json_string(v));
    else if (!strcmp(k, "rotor") || !strcmp(k, "condition")) {
        json_error_t e;
        json_t *j = json_loads(v, JSON_REJECT_DUPLICATES, &e);
        if (!j) return api_problem(res, API_P_VALIDATION, "csv", "line %d: %s is not JSON: %s", ln, k, e.text);
        json_object_set_new(!strcmp(k, "rotor") ? d : cond, k, j);
    } else if (!strcmp(k, "sample_rate_hz")) {
        char *end;
        *fs = strtod(v, &end);
        if (end == v || *end)
            return api_problem(res, API_P_VALIDATION, "csv", "line %d: sample_rate_hz is not a number", ln);
    } else if (!strcmp(k, "observer")) {
        return csv_observer(v, observers, ln, res);
    }
    return 0;
}

static int csv_row(char *line, json_t *observers, int ln, api_response *res)
{
    size_t col = 0, nobs = json_array_size(observers);
    /* every comma separates two fields (strtok_r took ",," for one and shifted the columns) */
    for (char *t = line, *next; t; t = next, col++) {
        char *comma = strchr(t, ',');
        next = comma ? comma + 1 : NULL;
        if (comma) *comma = 0;
        char *end;
        t = trim(t);
        if (col >= nobs)
            return api_problem(res, API_P_VALIDATION, "csv", "line %d, column %zu: more columns than observers (%zu)",
                               ln, col + 1, nobs);
        if (!*t) return api_problem(res, API_P_VALIDATION, "csv", "line %d, column %zu: empty field", ln, col + 1);
        double x = strtod(t, &end);
        if (end == t || *end || !isfinite(x))
            return api_problem(res, API_P_VALIDATION, "csv", "line %d, column %zu: \"%s\" is not a number", ln, col + 1,
                               t);
        json_array_append_new(json_object_get(json_array_get(observers, col), "pressure_pa"), json_real(x));
    }
    if (col != nobs)
        return api_problem(res, API_P_VALIDATION, "csv", "line %d has %zu columns, expected %zu", ln, col, nobs);
    return 0;
}

json_t *api_dataset_from_csv(const char *text, size_t len, api_response *res)
{
    char *buf = malloc(len + 1);
    json_t *d = json_object(), *cond = json_object(), *observers = json_array();
    if (!buf || !d || !cond || !observers) {
        free(buf);
        json_decref(d), json_decref(cond), json_decref(observers);
        api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
        return NULL;
    }
    memcpy(buf, text, len);
    buf[len] = 0;
    double fs = 0;
    int ln = 0, header = 0, rc = 0;
    /* text: UTF-8 without NUL (names and labels become JSON strings; a NUL would cut the text short) */
    for (size_t i = 0, start = 0, l = 1; i <= len && !rc; i++)
        if (i == len || buf[i] == '\n') {
            if (!api_utf8_valid(buf + start, i - start))
                rc = api_problem(res, API_P_VALIDATION, "csv", "line %zu is not valid UTF-8 text (or holds a NUL)", l);
            start = i + 1, l++;
        }
    /* line by line, blank lines counted (strtok_r skipped them and the line numbers of errors were wrong) */
    for (char *line = buf, *next; line && !rc; line = next) {
        char *nl = strchr(line, '\n');
        next = nl ? nl + 1 : NULL;
        if (nl) *nl = 0;
        ln++;
        char *t = trim(line);
        if (!*t) continue;
        if (*t == '#')
            rc = csv_meta(d, cond, observers, t, ln, &fs, res);
        else if (!header)
            header = 1; /* the column names: observers were declared above */
        else
            rc = csv_row(t, observers, ln, res);
    }
    free(buf);
    if (!rc && json_array_size(observers) == 0)
        rc = api_problem(res, API_P_VALIDATION, "csv", "no \"# observer:\" lines: declare each column's position");
    if (rc) {
        json_decref(d);
        json_decref(cond);
        json_decref(observers);
        return NULL;
    }
    size_t i;
    json_t *o;
    json_array_foreach(observers, i, o) json_object_set_new(o, "sample_rate_hz", json_real(fs));
    json_object_set_new(cond, "observers", observers);
    json_object_set_new(d, "conditions", json_pack("[o]", cond));
    return d;
}

int api_datasets_create(api_ctx *ctx, const api_request *req, api_response *res)
{
    json_t *doc = NULL;
    int csv = req->content_type && strncmp(req->content_type, "text/csv", 8) == 0;
    if (csv) {
        doc = api_dataset_from_csv(req->raw_body ? req->raw_body : "", req->raw_len, res);
        if (!doc) return res->status ? res->status : api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    } else if (json_object_get(req->body, "hemisphere_id")) {
        if (!(doc = api_dataset_from_hemisphere(ctx, req->body, res))) return res->status;
    } else if (json_object_get(req->body, "from_dataset")) {
        /* a levels dataset of a stored one's time histories (api/dataset_derive.c) */
        if (!(doc = api_dataset_derive_levels(ctx, req->body, res))) return res->status;
    } else if (req->body) {
        doc = json_incref(req->body);
    } else {
        return api_problem(res, API_P_MEDIA_TYPE, "Content-Type", "send the dataset as application/json or text/csv");
    }
    api_rotor rotor;
    dataset_summary sum;
    int rc = api_dataset_validate(doc, &rotor, &sum, res);
    api_rotor_free(&rotor);
    db_conn *c = rc ? NULL : api_conn(ctx, res);
    if (!c) {
        json_decref(doc);
        return res->status;
    }
    json_object_del(doc, "id");
    char *rotor_s = json_dumps(json_object_get(doc, "rotor"), JSON_COMPACT | JSON_REAL_PRECISION(17));
    char *doc_s = json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(17));
    const char *name = json_string_value(json_object_get(doc, "name"));
    const json_t *so = json_object_get(doc, "source");
    /* a source object is stored whole in the document; the row keeps its kind */
    const char *source = json_is_object(so) ? json_string_value(json_object_get(so, "kind")) : json_string_value(so);
    const char *rname = json_string_value(json_object_get(json_object_get(doc, "rotor"), "name"));
    char err[256] = "";
    int64_t rid = rotor_s ? db_rotor_put(c, rname ? rname : name, rotor_s, err, sizeof err) : -1;
    if (!source && !json_is_object(so)) source = "wind_tunnel";
    int64_t id = rid > 0 && doc_s
                     ? db_dataset_put(c, name, source, rid, doc_s, sum.conditions, sum.observers, err, sizeof err)
                     : -1;
    free(rotor_s);
    free(doc_s);
    json_decref(doc);
    if (id <= 0) return api_problem(res, API_P_INTERNAL, NULL, "cannot store the dataset: %s", err);
    res->status = 201;
    snprintf(res->location, sizeof res->location, "/datasets/%lld", (long long)id);
    res->json = json_pack("{s:I,s:I,s:i,s:i,s:I}", "id", (json_int_t)id, "rotor_id", (json_int_t)rid, "conditions",
                          sum.conditions, "observers", sum.observers, "samples", (json_int_t)sum.samples);
    if (!res->json) return api_problem(res, API_P_UNAVAILABLE, NULL, "out of memory");
    api_dataset_summary_set(res->json, &sum);
    return 201;
}
