/* dataset_derive.c — a levels dataset derived from a stored dataset of time
 * histories (POST /datasets {"from_dataset": ID, "as_levels": [...]}).
 *
 * Why: a waveform fit in Pa follows what carries the pressure (the low
 * blade-passage harmonics) and lets narrow, mis-phased impulses go to zero,
 * while an energy metric (dBA, SEL along a flight path) is carried by them.
 * Identified on its levels, a model matches the data's energy per direction
 * and band, which is what a footprint needs (issue 17).
 *
 * Each observer's revolution gives its levels by the routines the engine
 * uses for its own output (one implementation): engine_metrics_compute_blades
 * for OASPL, BVISPL, LFSPL and dBA, engine_harmonics + bands_from_harmonics
 * for the one-third-octave bands (as engine/ident/measure.c does for the
 * model). An observer's tail-rotor revolution ("tail_rotor", which /process
 * stores beside the main rotor's) adds its energy: its lines lie at their own
 * frequencies, not at main-rotor harmonics, so over a recording they do not
 * interfere with the main rotor's and the mean squares add (OASPL, dBA and
 * the bands; LFSPL and BVISPL are main-rotor blade-passage metrics and stay
 * the main rotor's). A band is left out (null) when it holds no line, lies
 * above the record's Nyquist frequency, or is not 3 dB above the observer's
 * noise (noise_pa, white over the record: its share of the band's width). */
#include "api/dataset_derive.h"
#include "api/datasets.h"
#include "api/db_problem.h"
#include "api/handlers.h"
#include "engine/signal/bands.h"
#include "engine/signal/metrics.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { K_OASPL, K_BVISPL, K_LFSPL, K_DBA, K_BANDS, K_N };
static const char *const kind_key[K_N] = {"oaspl_db", "bvispl_db", "lfspl_db", "dba", "bands_db"};

static json_t *fail(api_response *res, api_problem_kind k, const char *field, const char *msg)
{
    api_problem(res, k, field, "%s", msg);
    return NULL;
}

/* p[n] from a JSON array; NULL out of memory or when not an array of numbers */
static double *samples_of(const json_t *a, int *n)
{
    *n = (int)json_array_size(a);
    if (*n < 2) return NULL;
    double *p = malloc(sizeof(double) * (size_t)*n);
    for (int k = 0; p && k < *n; k++) p[k] = json_number_value(json_array_get(a, (size_t)k));
    return p;
}

/* Harmonic amplitudes of one revolution p[n] of period_s into the band mean squares ms[] (added) and the
 * A-weighted and unweighted mean squares *msa, *ms_all (added); 0 or -1 */
static int add_energy(const double *p, int n, double period_s, double *ms, double *msa, double *ms_all)
{
    int nh = n / 2 + 1;
    double *amp = malloc(sizeof(double) * (size_t)nh), b[BANDS_N];
    if (!amp) return -1;
    int rc = engine_harmonics(p, n, amp, NULL) || bands_from_harmonics(amp, nh, 1.0 / period_s, n % 2 == 0, b, NULL);
    for (int k = 1; !rc && k < nh; k++) {
        double e = (n % 2 == 0 && k == nh - 1) ? amp[k] * amp[k] : 0.5 * amp[k] * amp[k];
        *msa += e * metrics_a_weighting_gain(k / period_s);
        *ms_all += e;
    }
    for (int q = 0; !rc && q < BANDS_N; q++) ms[q] += b[q];
    free(amp);
    return rc ? -1 : 0;
}

static double db_of(double ms) { return 10 * log10(ms / (UNITS_PREF_PA * UNITS_PREF_PA)); }

/* The levels of observer o (a time history) as the object "levels"; NULL with a problem */
static json_t *observer_levels(const json_t *o, const char *f, int blades, const int *want, double sigma_db,
                               api_response *res)
{
    int n, nt = 0;
    double fs = json_number_value(json_object_get(o, "sample_rate_hz"));
    double *p = samples_of(json_object_get(o, "pressure_pa"), &n), *pt = NULL;
    if (!p || !(fs > 0)) {
        free(p);
        /* stored datasets were validated (at least 2 samples, a positive rate): only memory can fail here */
        return n >= 2 && fs > 0 ? fail(res, API_P_UNAVAILABLE, f, "out of memory for an observer's levels")
                                : fail(res, API_P_VALIDATION, f, "the observer's record is too short or has no rate");
    }
    const double period = n / fs;
    engine_metrics m;
    double ms[BANDS_N] = {0}, msa = 0, msall = 0;
    int rc = engine_metrics_compute_blades(p, n, period, blades, &m) || add_energy(p, n, period, ms, &msa, &msall);
    free(p);
    /* the tail rotor's revolution, when /process separated it */
    const json_t *tr = json_object_get(o, "tail_rotor");
    double tfs = json_number_value(json_object_get(tr, "sample_rate_hz"));
    if (!rc && tr && (pt = samples_of(json_object_get(tr, "pressure_pa"), &nt)) && tfs > 0)
        rc = add_energy(pt, nt, nt / tfs, ms, &msa, &msall);
    free(pt);
    if (rc) return fail(res, API_P_VALIDATION, f, "the observer's levels could not be computed from its record");
    json_t *L = json_object();
    if (!L) return fail(res, API_P_UNAVAILABLE, NULL, "out of memory");
    /* with a tail rotor, OASPL and dBA are the sums of both rotors' mean squares; else the engine's own figures */
    if (want[K_OASPL]) json_object_set_new(L, "oaspl_db", json_real(tr ? db_of(msall) : m.oaspl_db));
    if (want[K_DBA]) json_object_set_new(L, "dba", json_real(tr ? db_of(msa) : m.dba));
    if (want[K_BVISPL] && isfinite(m.bvispl_db)) json_object_set_new(L, "bvispl_db", json_real(m.bvispl_db));
    if (want[K_LFSPL] && isfinite(m.lfspl_db)) json_object_set_new(L, "lfspl_db", json_real(m.lfspl_db));
    if (want[K_BANDS]) {
        json_t *b = json_array();
        double noise = json_number_value(json_object_get(o, "noise_pa")), nyq = 0.5 * fs;
        for (int q = 0; b && q < BANDS_N; q++) {
            double lo, hi;
            bands_edges(q, &lo, &hi);
            double nb = noise > 0 && lo < nyq ? noise * noise * (fmin(hi, nyq) - lo) / nyq : 0;
            double l = bands_level_db(ms[q]);
            int ok = hi <= nyq && ms[q] > 2 * nb && l > DATASET_LEVEL_MIN_DB && l < DATASET_LEVEL_MAX_DB;
            json_array_append_new(b, ok ? json_real(l) : json_null());
        }
        if (!b) {
            json_decref(L);
            return fail(res, API_P_UNAVAILABLE, NULL, "out of memory");
        }
        json_object_set_new(L, "bands_db", b);
    }
    if (sigma_db > 0) json_object_set_new(L, "sigma_db", json_real(sigma_db));
    return L;
}

json_t *api_dataset_derive_levels(api_ctx *ctx, const json_t *body, api_response *res)
{
    static const char *const known[] = {"from_dataset", "as_levels", "keep_pressure", "sigma_db", "name", NULL};
    long id;
    double sigma = 0;
    if (api_only_keys(body, "", known, res) || api_integer(body, "from_dataset", "", 1, 0, 1, 1L << 62, &id, res) ||
        api_number(body, "sigma_db", "", 0, 0, 0.01, 20, &sigma, res))
        return NULL;
    const json_t *as = json_object_get(body, "as_levels"), *kp = json_object_get(body, "keep_pressure"),
                 *nm = json_object_get(body, "name");
    int want[K_N] = {0};
    if (!json_is_array(as) || json_array_size(as) == 0)
        return fail(res, API_P_VALIDATION, "as_levels",
                    "as_levels must be a non-empty array of oaspl_db, bvispl_db, lfspl_db, dba, bands_db");
    for (size_t i = 0; i < json_array_size(as); i++) {
        const char *s = json_string_value(json_array_get(as, i));
        int k = 0;
        while (k < K_N && !(s && !strcmp(s, kind_key[k]))) k++;
        if (k == K_N) {
            char f[48];
            snprintf(f, sizeof f, "as_levels[%zu]", i);
            return fail(res, API_P_VALIDATION, f, "as_levels lists oaspl_db, bvispl_db, lfspl_db, dba, bands_db");
        }
        want[k] = 1;
    }
    if (kp && !json_is_boolean(kp)) return fail(res, API_P_VALIDATION, "keep_pressure", "keep_pressure is a boolean");
    if (nm && (!json_is_string(nm) || json_string_length(nm) == 0 || json_string_length(nm) > 200))
        return fail(res, API_P_VALIDATION, "name", "name must be a string of 1..200 characters");
    db_conn *c = api_conn(ctx, res);
    if (!c) return NULL;
    char *text = NULL;
    int got = db_dataset_get(c, id, &text);
    if (got == DB_ENOTFOUND) {
        api_problem(res, API_P_NOT_FOUND, "from_dataset", "no dataset %ld", id);
        return NULL;
    }
    if (got != DB_OK) { /* a busy or failing store is not a missing dataset */
        api_db_problem(res, got, "from_dataset", "cannot read the dataset", NULL);
        return NULL;
    }
    json_t *src = json_loads(text, 0, NULL);
    free(text);
    if (!json_is_object(src)) {
        json_decref(src);
        return fail(res, API_P_UNAVAILABLE, NULL, "the stored dataset could not be read");
    }
    int blades = (int)json_integer_value(json_object_get(json_object_get(src, "rotor"), "blades"));
    json_t *doc = json_deep_copy(src), *conds = json_object_get(doc, "conditions");
    json_decref(src);
    if (!doc) return fail(res, API_P_UNAVAILABLE, NULL, "out of memory");
    json_object_del(doc, "id");
    int derived = 0;
    for (size_t ci = 0; ci < json_array_size(conds); ci++) {
        json_t *obs = json_object_get(json_array_get(conds, ci), "observers");
        for (size_t i = 0; i < json_array_size(obs); i++) {
            json_t *o = json_array_get(obs, i);
            if (!json_object_get(o, "pressure_pa")) continue;
            char f[96];
            snprintf(f, sizeof f, "conditions[%zu].observers[%zu]", ci, i);
            json_t *L = observer_levels(o, f, blades > 0 ? blades : 1, want, sigma, res);
            if (!L) {
                json_decref(doc);
                return NULL;
            }
            json_object_set_new(o, "levels", L);
            json_object_del(o, "tail_rotor");
            if (!json_is_true(kp)) {
                json_object_del(o, "pressure_pa");
                json_object_del(o, "sample_rate_hz");
                json_object_del(o, "noise_pa");
            }
            derived++;
        }
    }
    if (!derived) {
        json_decref(doc);
        return fail(res, API_P_VALIDATION, "from_dataset", "the dataset has no observer with a time history");
    }
    /* the provenance: the source object's free members */
    json_t *so = json_object_get(doc, "source");
    json_t *prov = json_is_object(so) ? json_incref(so) : json_pack("{s:s?}", "kind", json_string_value(so));
    if (prov) {
        json_object_set_new(prov, "derived_from",
                            json_pack("{s:I,s:O}", "dataset_id", (json_int_t)id, "as_levels", as));
        json_object_set_new(doc, "source", prov);
    }
    char name[256];
    if (nm)
        snprintf(name, sizeof name, "%s", json_string_value(nm));
    else
        snprintf(name, sizeof name, "%.180s (levels)", json_string_value(json_object_get(doc, "name")));
    json_object_set_new(doc, "name", json_string(name));
    return doc;
}
