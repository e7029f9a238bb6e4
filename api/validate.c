/* validate.c — one parser/validator per request object (see validate.h). */
#include "api/validate.h"
#include "engine/effects.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int api_invalid_set(api_invalid *e, api_problem_kind kind, const char *field, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    /* e is written, never read, here: callers pass an unset api_invalid (cppcheck's whole-program check
     * takes the write for a read) */
    // cppcheck-suppress ctuuninitvar
    vsnprintf(e->detail, sizeof e->detail, fmt, ap);
    va_end(ap);
    snprintf(e->field, sizeof e->field, "%s", field ? field : "");
    e->kind = kind;
    return e->status = api_problem_status(kind);
}

int api_invalid_problem(api_response *res, const api_invalid *e)
{
    return api_problem(res, e->kind, e->field[0] ? e->field : NULL, "%s", e->detail);
}

const char *api_path(char *out, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(out, n, fmt, ap);
    va_end(ap);
    if (k >= 0 && (size_t)k >= n && n > 4) memcpy(out + n - 4, "...", 4); /* never a silently shorter name */
    return out;
}

static void join(char *out, size_t n, const char *path, const char *key)
{
    if (path && *path)
        api_path(out, n, "%s.%s", path, key);
    else
        api_path(out, n, "%s", key);
}

int api_only_keys_v(const json_t *obj, const char *path, const char *const *known, api_invalid *e)
{
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v)
    {
        int ok = 0;
        for (int i = 0; known[i]; i++)
            if (strcmp(known[i], key) == 0) ok = 1;
        if (!ok) {
            char f[160];
            join(f, sizeof f, path, key);
            return api_invalid_set(e, API_P_VALIDATION, f, "unknown field %s", f);
        }
    }
    return 0;
}

int api_number_v(const json_t *obj, const char *key, const char *path, int required, double def, double lo, double hi,
                 double *out, api_invalid *e)
{
    char f[160];
    join(f, sizeof f, path, key);
    json_t *v = json_object_get(obj, key);
    if (!v || json_is_null(v)) {
        if (required) return api_invalid_set(e, API_P_VALIDATION, f, "%s is required", f);
        *out = def;
        return 0;
    }
    if (!json_is_number(v)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a number", f);
    double x = json_number_value(v);
    if (!isfinite(x)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be finite", f);
    if (x < lo || x > hi) return api_invalid_set(e, API_P_VALIDATION, f, "%s = %g is outside [%g, %g]", f, x, lo, hi);
    *out = x;
    return 0;
}

int api_integer_v(const json_t *obj, const char *key, const char *path, int required, long def, long lo, long hi,
                  long *out, api_invalid *e)
{
    char f[160];
    join(f, sizeof f, path, key);
    json_t *v = json_object_get(obj, key);
    if (!v || json_is_null(v)) {
        if (required) return api_invalid_set(e, API_P_VALIDATION, f, "%s is required", f);
        *out = def;
        return 0;
    }
    if (!json_is_integer(v)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an integer", f);
    long x = (long)json_integer_value(v);
    if (x < lo || x > hi)
        return api_invalid_set(e, API_P_VALIDATION, f, "%s = %ld is outside [%ld, %ld]", f, x, lo, hi);
    *out = x;
    return 0;
}

static int need_object(const json_t *j, const char *path, api_invalid *e)
{
    if (!j) return api_invalid_set(e, API_P_VALIDATION, path, "%s is required", path);
    if (!json_is_object(j)) return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object", path);
    return 0;
}

/* A numeric array of exactly n (or, with n < 0, 1..max) finite entries. */
static int number_array(const json_t *obj, const char *key, const char *path, int n, int max, double *out, int *count,
                        api_invalid *e)
{
    char f[160];
    join(f, sizeof f, path, key);
    json_t *a = json_object_get(obj, key);
    if (!json_is_array(a)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be an array of numbers", f);
    int len = (int)json_array_size(a);
    if (n >= 0 && len != n) return api_invalid_set(e, API_P_VALIDATION, f, "%s has %d entries, expected %d", f, len, n);
    if (len < 1 || len > max) return api_invalid_set(e, API_P_VALIDATION, f, "%s must have 1..%d entries", f, max);
    for (int i = 0; i < len; i++) {
        json_t *v = json_array_get(a, (size_t)i);
        double x = json_is_number(v) ? json_number_value(v) : NAN;
        if (!isfinite(x)) return api_invalid_set(e, API_P_VALIDATION, f, "%s[%d] must be a finite number", f, i);
        if (out) out[i] = x;
    }
    if (count) *count = len;
    return 0;
}

static int tail_parse(const json_t *j, const char *path, engine_tail_rotor *t, api_invalid *e)
{
    static const char *const known[] = {"blades",      "radius_m",    "chord_m", "thickness_ratio",
                                        "root_cutout", "speed_ratio", "x_m",     "y_m",
                                        "z_m",         "axis",        NULL};
    if (need_object(j, path, e) || api_only_keys_v(j, path, known, e)) return e->status;
    long b;
    if (api_integer_v(j, "blades", path, 1, 0, 1, ENGINE_MAX_BLADES, &b, e) ||
        api_number_v(j, "radius_m", path, 1, 0, 1e-3, 100, &t->radius_m, e) ||
        api_number_v(j, "chord_m", path, 1, 0, 1e-4, 10, &t->chord_m, e) ||
        api_number_v(j, "thickness_ratio", path, 1, 0, 1e-3, 0.5, &t->thickness_ratio, e) ||
        api_number_v(j, "root_cutout", path, 0, 0.2, 0, 0.95, &t->root_cutout, e) ||
        api_number_v(j, "speed_ratio", path, 1, 0, 0.1, 50, &t->speed_ratio, e) ||
        api_number_v(j, "x_m", path, 1, 0, -1e3, 1e3, &t->x_m, e) ||
        api_number_v(j, "y_m", path, 0, 0, -1e3, 1e3, &t->y_m, e) ||
        api_number_v(j, "z_m", path, 0, 0, -1e3, 1e3, &t->z_m, e))
        return e->status;
    t->blades = (int)b;
    const char *axis = json_string_value(json_object_get(j, "axis"));
    if (!axis) axis = "+y";
    static const struct {
        const char *name;
        double v[3];
    } axes[] = {{"+x", {1, 0, 0}},  {"-x", {-1, 0, 0}}, {"+y", {0, 1, 0}},
                {"-y", {0, -1, 0}}, {"+z", {0, 0, 1}},  {"-z", {0, 0, -1}}};
    for (size_t i = 0; i < sizeof axes / sizeof axes[0]; i++)
        if (strcmp(axes[i].name, axis) == 0) {
            memcpy(t->axis, axes[i].v, sizeof t->axis);
            t->present = 1;
            return 0;
        }
    char f[160];
    join(f, sizeof f, path, "axis");
    return api_invalid_set(e, API_P_VALIDATION, f, "%s must be one of +x, -x, +y, -y, +z, -z", f);
}

static int sections_parse(const json_t *j, const char *path, api_rotor *out, api_invalid *e)
{
    static const char *const known[] = {"r_m", "dr_m", "chord_m", "twist_deg", "area_m2", "thickness_ratio", NULL};
    if (need_object(j, path, e) || api_only_keys_v(j, path, known, e)) return e->status;
    int n;
    if (number_array(j, "r_m", path, -1, ENGINE_MAX_SECTIONS, NULL, &n, e)) return e->status;
    out->sec = calloc((size_t)n * 6, sizeof(double));
    if (!out->sec) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    double *r = out->sec, *dr = r + n, *c = dr + n, *tw = c + n, *area = tw + n, *tc = area + n;
    int has_area = json_object_get(j, "area_m2") != NULL;
    int has_tc = json_object_get(j, "thickness_ratio") != NULL;
    if (number_array(j, "r_m", path, n, n, r, NULL, e) || number_array(j, "dr_m", path, n, n, dr, NULL, e) ||
        number_array(j, "chord_m", path, n, n, c, NULL, e) || number_array(j, "twist_deg", path, n, n, tw, NULL, e) ||
        (has_area && number_array(j, "area_m2", path, n, n, area, NULL, e)) ||
        (has_tc && number_array(j, "thickness_ratio", path, n, n, tc, NULL, e)))
        return e->status;
    if (!has_area && !has_tc) {
        char f[160];
        join(f, sizeof f, path, "area_m2");
        return api_invalid_set(e, API_P_VALIDATION, f, "%s or %s.thickness_ratio is required", f, path);
    }
    for (int i = 0; i < n; i++) {
        char f[160];
        if (r[i] <= 0 || r[i] > out->r.radius_m * 1.0001 || (i && r[i] <= r[i - 1])) {
            join(f, sizeof f, path, "r_m");
            return api_invalid_set(e, API_P_VALIDATION, f, "%s[%d] must increase and lie in (0, radius_m]", f, i);
        }
        if (dr[i] <= 0 || c[i] <= 0 || (has_area && area[i] < 0) || (has_tc && (tc[i] < 0 || tc[i] > 0.5))) {
            join(f, sizeof f, path,
                 dr[i] <= 0                ? "dr_m"
                 : c[i] <= 0               ? "chord_m"
                 : has_area && area[i] < 0 ? "area_m2"
                                           : "thickness_ratio");
            return api_invalid_set(e, API_P_VALIDATION, f, "%s[%d] is out of range (must be positive)", f, i);
        }
    }
    out->r.nsections = n;
    out->r.sec_r_m = r;
    out->r.sec_dr_m = dr;
    out->r.sec_chord_m = c;
    out->r.sec_twist_deg = tw;
    out->r.sec_area_m2 = has_area ? area : NULL;
    out->r.sec_thickness_ratio = has_tc ? tc : NULL;
    return 0;
}

int api_rotor_parse_v(const json_t *j, const char *path, api_rotor *out, api_invalid *e)
{
    static const char *const known[] = {"name",       "blades",      "radius_m",           "chord_m", "thickness_ratio",
                                        "twist_deg",  "root_cutout", "flat_plate_area_m2", "cd0",     "sections",
                                        "tail_rotor", NULL};
    memset(out, 0, sizeof *out);
    if (need_object(j, path, e) || api_only_keys_v(j, path, known, e)) return e->status;
    int has_sections = json_object_get(j, "sections") != NULL;
    long b;
    engine_rotor *r = &out->r;
    if (api_integer_v(j, "blades", path, 1, 0, 1, ENGINE_MAX_BLADES, &b, e) ||
        api_number_v(j, "radius_m", path, 1, 0, 0.01, 100, &r->radius_m, e) ||
        api_number_v(j, "chord_m", path, !has_sections, 0, 1e-4, 20, &r->chord_m, e) ||
        api_number_v(j, "thickness_ratio", path, !has_sections, 0, 1e-3, 0.5, &r->thickness_ratio, e) ||
        api_number_v(j, "twist_deg", path, 0, 0, -45, 45, &r->twist_deg, e) ||
        api_number_v(j, "root_cutout", path, 0, 0.2, 0, 0.95, &r->root_cutout, e) ||
        api_number_v(j, "flat_plate_area_m2", path, 0, 0, 0, 1e3, &r->flat_plate_area_m2, e) ||
        api_number_v(j, "cd0", path, 0, 0, 0, 0.2, &r->cd0, e))
        return e->status;
    r->blades = (int)b;
    const char *name = json_string_value(json_object_get(j, "name"));
    snprintf(out->name, sizeof out->name, "%s", name ? name : "unnamed rotor");
    char sub[160];
    if (has_sections) {
        join(sub, sizeof sub, path, "sections");
        if (sections_parse(json_object_get(j, "sections"), sub, out, e)) return e->status;
    }
    if (json_object_get(j, "tail_rotor")) {
        join(sub, sizeof sub, path, "tail_rotor");
        if (tail_parse(json_object_get(j, "tail_rotor"), sub, &r->tail, e)) return e->status;
    }
    char err[256];
    if (engine_rotor_validate(r, err, sizeof err)) return api_invalid_set(e, API_P_VALIDATION, path, "%s", err);
    return 0;
}

void api_rotor_free(api_rotor *r)
{
    free(r->sec);
    r->sec = NULL;
}

/* The known inputs' names, comma-separated, into out[n] ("none" when no
 * effect declares any). When they do not all fit, the effects that declare
 * inputs with their counts instead ("control_inputs (10), ..."), and for an
 * effect named by the key's prefix, its own inputs in full. */
static const char *inputs_known(const char *key, char *out, size_t n)
{
    size_t k = 0;
    int ni = effects_input_count(), fits = 1;
    out[0] = 0;
    for (int i = 0; i < ni && fits; i++) {
        int w = snprintf(out + k, n - k, "%s%s", i ? ", " : "", effects_input_get(i)->name);
        if (w < 0 || (size_t)w >= n - k)
            fits = 0;
        else
            k += (size_t)w;
    }
    if (ni == 0) snprintf(out, n, "none");
    if (fits) return out;
    const char *dot = strchr(key, '.');
    k = 0;
    out[0] = 0;
    for (int e = 0; e < effects_count(); e++) {
        const effects_effect *d = effects_get(e);
        if (d->ninputs == 0 || k >= n) continue;
        int own = dot && (size_t)(dot - key) == strlen(d->name) && strncmp(key, d->name, (size_t)(dot - key)) == 0;
        int w = snprintf(out + k, n - k, "%s%s (", k ? ", " : "", d->name);
        k += w > 0 ? (size_t)w : 0;
        for (int i = 0; i < d->ninputs && k < n; i++) {
            w = own ? snprintf(out + k, n - k, "%s%s", i ? ", " : "", d->inputs[i].name)
                    : (i == 0 ? snprintf(out + k, n - k, "%d", d->ninputs) : 0);
            k += w > 0 ? (size_t)w : 0;
        }
        if (k < n) k += (size_t)snprintf(out + k, n - k, ")");
    }
    return out;
}

int api_inputs_parse_v(const json_t *j, const char *path, engine_condition *c, api_invalid *e)
{
    if (!j) return 0;
    if (!json_is_object(j))
        return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object {\"effect.input\": number}", path);
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)j, key, v)
    {
        char f[160], names[640];
        join(f, sizeof f, path, key);
        int k = effects_input_index(key);
        if (k < 0)
            return api_invalid_set(e, API_P_VALIDATION, f,
                                   "%s is not an input of any effect; the known inputs are: %s (GET /effects)", f,
                                   inputs_known(key, names, sizeof names));
        if (!json_is_number(v) || !isfinite(json_number_value(v)))
            return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a finite number", f);
        c->inputs[k] = json_number_value(v);
        c->input_given[k] = 1;
    }
    return 0;
}

int api_inputs_given(const engine_condition *c)
{
    for (int i = 0; i < ENGINE_MAX_INPUTS; i++)
        if (c->input_given[i]) return 1;
    return 0;
}

json_t *api_inputs_json(const engine_condition *c)
{
    json_t *j = json_object();
    for (int i = 0, ni = effects_input_count(); j && i < ni && i < ENGINE_MAX_INPUTS; i++)
        if (c->input_given[i] && json_object_set_new(j, effects_input_get(i)->name, json_real(c->inputs[i]))) {
            json_decref(j);
            return NULL;
        }
    return j;
}

int api_condition_parse_v(const json_t *j, const char *path, engine_condition *c, api_invalid *e)
{
    static const char *const known[] = {
        "mu", "mach_hover", "ct", "lambda", "density_kg_m3", "sound_speed_m_s", "alpha_tpp_deg", "inputs", NULL};
    memset(c, 0, sizeof *c);
    if (need_object(j, path, e) || api_only_keys_v(j, path, known, e)) return e->status;
    if (api_number_v(j, "mu", path, 1, 0, 0, 0.999, &c->mu, e) ||
        api_number_v(j, "mach_hover", path, 1, 0, 1e-3, 0.999, &c->mach_hover, e) ||
        api_number_v(j, "ct", path, 1, 0, 0, 0.05, &c->ct, e) || /* 0: prescribed loads only */
        api_number_v(j, "lambda", path, 1, 0, -0.5, 0.5, &c->lambda, e) ||
        api_number_v(j, "density_kg_m3", path, 0, 1.225, 0.01, 5, &c->density_kg_m3, e) ||
        api_number_v(j, "sound_speed_m_s", path, 0, 340.294, 100, 600, &c->sound_speed_m_s, e))
        return e->status;
    if (json_object_get(j, "alpha_tpp_deg")) {
        if (api_number_v(j, "alpha_tpp_deg", path, 1, 0, -90, 90, &c->alpha_tpp_deg, e)) return e->status;
        c->has_alpha_tpp = 1;
    }
    char sub[160];
    join(sub, sizeof sub, path, "inputs");
    if (api_inputs_parse_v(json_object_get(j, "inputs"), sub, c, e)) return e->status;
    return api_condition_check_v(c, path, "", e);
}

int api_condition_check_v(const engine_condition *c, const char *path, const char *what, api_invalid *e)
{
    char err[256], sub[160];
    join(sub, sizeof sub, path, "inputs");
    if (engine_condition_validate(c, err, sizeof err)) {
        /* a range refusal names its input: the field is the input's path under this condition */
        const char *in = strncmp(err, "condition.inputs.", 17) == 0 ? err + 17 : NULL;
        if (in) {
            char name[128], f[200];
            size_t k = strcspn(in, " ");
            snprintf(name, sizeof name, "%.*s", (int)(k < sizeof name ? k : sizeof name - 1), in);
            api_path(f, sizeof f, "%s.%s", sub, name);
            size_t m = strlen(in + k); /* the engine's message ends in the unit, "" for a pure number */
            while (m > 0 && in[k + m - 1] == ' ') m--;
            int ix = effects_input_index(name);
            return api_invalid_set(e, API_P_VALIDATION, f, "%s%.*s (given %g)", f, (int)m, in + k,
                                   ix >= 0 ? c->inputs[ix] : NAN);
        }
        return api_invalid_set(e, API_P_VALIDATION, path, "%s%s", what, err);
    }
    return 0;
}

static int observer_position(const json_t *o, const char *f, api_observers *out, int i, api_invalid *e);

int api_observer_position_v(const json_t *o, const char *f, engine_observer *xyz, double *azimuth_deg,
                            double *elevation_deg, double *radius_m, api_invalid *e)
{
    /* the outputs are only stored here (written by observer_position); cppcheck's whole-program check takes
     * storing a pointer to an unset variable for reading it */
    // cppcheck-suppress ctuuninitvar
    api_observers one = {1, xyz, azimuth_deg, elevation_deg, radius_m, NULL};
    if (need_object(o, f, e)) return e->status;
    return observer_position(o, f, &one, 0, e);
}

static int observer_parse(const json_t *o, const char *f, api_observers *out, int i, api_invalid *e)
{
    static const char *const known[] = {"azimuth_deg", "elevation_deg", "radius_m", "x_m", "y_m", "z_m", "label", NULL};
    if (need_object(o, f, e) || api_only_keys_v(o, f, known, e)) return e->status;
    if (observer_position(o, f, out, i, e)) return e->status;
    const char *label = json_string_value(json_object_get(o, "label"));
    snprintf(out->label[i], sizeof out->label[i], "%s", label ? label : "");
    return 0;
}

static int observer_position(const json_t *o, const char *f, api_observers *out, int i, api_invalid *e)
{
    const double d2r = M_PI / 180.0;
    if (json_object_get(o, "x_m") || json_object_get(o, "y_m") || json_object_get(o, "z_m")) {
        double x, y, z;
        if (api_number_v(o, "x_m", f, 1, 0, -1e5, 1e5, &x, e) || api_number_v(o, "y_m", f, 1, 0, -1e5, 1e5, &y, e) ||
            api_number_v(o, "z_m", f, 1, 0, -1e5, 1e5, &z, e))
            return e->status;
        double r = sqrt(x * x + y * y + z * z);
        if (r < 1e-6) return api_invalid_set(e, API_P_VALIDATION, f, "%s is at the hub", f);
        out->xyz[i] = (engine_observer){x, y, z};
        out->radius_m[i] = r;
        out->elevation_deg[i] = asin(-z / r) / d2r;
        double az = atan2(y, x) / d2r;
        out->azimuth_deg[i] = az < 0 ? az + 360 : az;
    } else {
        double az, el, r;
        if (api_number_v(o, "azimuth_deg", f, 1, 0, -360, 720, &az, e) ||
            api_number_v(o, "elevation_deg", f, 1, 0, -90, 90, &el, e) ||
            api_number_v(o, "radius_m", f, 1, 0, 1e-3, 1e5, &r, e))
            return e->status;
        out->azimuth_deg[i] = az;
        out->elevation_deg[i] = el;
        out->radius_m[i] = r;
        out->xyz[i] =
            (engine_observer){r * cos(el * d2r) * cos(az * d2r), r * cos(el * d2r) * sin(az * d2r), -r * sin(el * d2r)};
    }
    return 0;
}

int api_observers_parse_v(const json_t *j, const char *path, api_observers *out, api_invalid *e)
{
    memset(out, 0, sizeof *out);
    if (!json_is_array(j) || json_array_size(j) == 0)
        return api_invalid_set(e, API_P_VALIDATION, path, "%s must be a non-empty array", path);
    size_t n = json_array_size(j);
    if (n > ENGINE_MAX_OBSERVERS)
        return api_invalid_set(e, API_P_VALIDATION, path, "%s has %zu entries; at most %d", path, n,
                               ENGINE_MAX_OBSERVERS);
    out->n = (int)n;
    out->xyz = calloc(n, sizeof *out->xyz);
    out->azimuth_deg = calloc(n * 3, sizeof(double));
    out->label = calloc(n, sizeof *out->label);
    if (!out->xyz || !out->azimuth_deg || !out->label)
        return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    out->elevation_deg = out->azimuth_deg + n;
    out->radius_m = out->azimuth_deg + 2 * n;
    for (size_t i = 0; i < n; i++) {
        char f[160];
        snprintf(f, sizeof f, "%s[%zu]", path, i);
        if (observer_parse(json_array_get(j, i), f, out, (int)i, e)) return e->status;
    }
    return 0;
}

void api_observers_free(api_observers *o)
{
    free(o->xyz);
    free(o->azimuth_deg);
    free(o->label);
    memset(o, 0, sizeof *o);
}

static int params_parse(const json_t *j, const char *path, double *params, int bounded, api_invalid *e)
{
    if (!j) return 0;
    if (!json_is_object(j)) return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object", path);
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)j, key, v)
    {
        char f[160];
        join(f, sizeof f, path, key);
        int k = effects_param_index(key);
        if (k < 0)
            return api_invalid_set(e, API_P_VALIDATION, f, "%s is not a parameter of any effect (see GET /effects)", f);
        if (!json_is_number(v) || !isfinite(json_number_value(v)))
            return api_invalid_set(e, API_P_VALIDATION, f, "%s must be a finite number", f);
        /* the bounds GET /effects publishes: outside them the engine's models are not valid (gamma0 1e308
         * overflowed the wake into an empty answer) */
        const effects_param *p = effects_param_get(k);
        double x = json_number_value(v);
        if (bounded && (x < p->lo || x > p->hi))
            return api_invalid_set(e, API_P_VALIDATION, f,
                                   "%s is %g; it must lie in [%g, %g] (the bounds of GET /effects)", f, x, p->lo,
                                   p->hi);
        params[k] = x;
    }
    return 0;
}

int api_params_parse_v(const json_t *j, const char *path, double *params, api_invalid *e)
{
    return params_parse(j, path, params, 1, e);
}

int api_params_parse_stored_v(const json_t *j, const char *path, double *params, api_invalid *e)
{
    return params_parse(j, path, params, 0, e);
}

int api_text_v(const char *s, const char *field, api_invalid *e)
{
    if (s && !api_utf8_valid(s, strlen(s)))
        return api_invalid_set(e, API_P_VALIDATION, field, "%s is not valid UTF-8 text", field);
    return 0;
}

int api_effects_parse_v(const json_t *j, const char *path, unsigned char *effects, api_invalid *e)
{
    if (!j) return 0;
    if (!json_is_object(j)) return api_invalid_set(e, API_P_VALIDATION, path, "%s must be an object of booleans", path);
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)j, key, v)
    {
        char f[160];
        join(f, sizeof f, path, key);
        int k = effects_find(key);
        if (k < 0) return api_invalid_set(e, API_P_VALIDATION, f, "%s is not a known effect (see GET /effects)", f);
        if (!json_is_boolean(v)) return api_invalid_set(e, API_P_VALIDATION, f, "%s must be true or false", f);
        effects[k] = json_is_true(v);
    }
    return 0;
}

int api_loads_parse_v(const json_t *j, const char *path, api_loads *out, api_invalid *e)
{
    static const char *const known[] = {"r_m", "normal_n_per_m", "inplane_n_per_m", NULL};
    memset(out, 0, sizeof *out);
    if (need_object(j, path, e) || api_only_keys_v(j, path, known, e)) return e->status;
    int n;
    if (number_array(j, "r_m", path, -1, ENGINE_MAX_SECTIONS, NULL, &n, e)) return e->status;
    out->store = calloc((size_t)n * 3, sizeof(double));
    if (!out->store) return api_invalid_set(e, API_P_UNAVAILABLE, NULL, "out of memory");
    if (number_array(j, "r_m", path, n, n, out->store, NULL, e) ||
        number_array(j, "normal_n_per_m", path, n, n, out->store + n, NULL, e) ||
        number_array(j, "inplane_n_per_m", path, n, n, out->store + 2 * n, NULL, e))
        return e->status;
    out->l = (engine_loads){n, out->store, out->store + n, out->store + 2 * n};
    return 0;
}

void api_loads_free(api_loads *l)
{
    free(l->store);
    l->store = NULL;
}

json_t *api_params_json(const double *params)
{
    json_t *o = json_object();
    for (int k = 0; k < effects_param_count(); k++)
        json_object_set_new(o, effects_param_get(k)->name, json_real(params[k]));
    return o;
}

json_t *api_effects_json(const unsigned char *effects)
{
    json_t *o = json_object();
    for (int k = 0; k < effects_count(); k++) json_object_set_new(o, effects_get(k)->name, json_boolean(effects[k]));
    return o;
}

/* ---- the same answering a problem document (for the callers that have no
 * request struct yet) ---- */

#define API_V_WRAP(call)                                   \
    do {                                                   \
        api_invalid e_;                                    \
        return (call) ? api_invalid_problem(res, &e_) : 0; \
    } while (0)

int api_only_keys(const json_t *obj, const char *path, const char *const *known, api_response *res)
{
    API_V_WRAP(api_only_keys_v(obj, path, known, &e_));
}

int api_number(const json_t *obj, const char *key, const char *path, int required, double def, double lo, double hi,
               double *out, api_response *res)
{
    API_V_WRAP(api_number_v(obj, key, path, required, def, lo, hi, out, &e_));
}

int api_integer(const json_t *obj, const char *key, const char *path, int required, long def, long lo, long hi,
                long *out, api_response *res)
{
    API_V_WRAP(api_integer_v(obj, key, path, required, def, lo, hi, out, &e_));
}

int api_rotor_parse(const json_t *j, const char *path, api_rotor *out, api_response *res)
{
    API_V_WRAP(api_rotor_parse_v(j, path, out, &e_));
}

int api_condition_parse(const json_t *j, const char *path, engine_condition *out, api_response *res)
{
    API_V_WRAP(api_condition_parse_v(j, path, out, &e_));
}

int api_observer_position(const json_t *o, const char *f, engine_observer *xyz, double *azimuth_deg,
                          double *elevation_deg, double *radius_m, api_response *res)
{
    API_V_WRAP(api_observer_position_v(o, f, xyz, azimuth_deg, elevation_deg, radius_m, &e_));
}

int api_params_parse(const json_t *j, const char *path, double *params, api_response *res)
{
    API_V_WRAP(api_params_parse_v(j, path, params, &e_));
}

int api_effects_parse(const json_t *j, const char *path, unsigned char *effects, api_response *res)
{
    API_V_WRAP(api_effects_parse_v(j, path, effects, &e_));
}

json_t *api_condition_json(const engine_condition *c)
{
    json_t *j = json_pack("{s:f,s:f,s:f,s:f,s:f,s:f}", "mu", c->mu, "mach_hover", c->mach_hover, "ct", c->ct, "lambda",
                          c->lambda, "density_kg_m3", c->density_kg_m3, "sound_speed_m_s", c->sound_speed_m_s);
    if (j && c->has_alpha_tpp) json_object_set_new(j, "alpha_tpp_deg", json_real(c->alpha_tpp_deg));
    /* only the inputs the condition gave: a condition without any keeps its old shape */
    if (j && api_inputs_given(c)) {
        json_t *in = api_inputs_json(c);
        if (!in || json_object_set_new(j, "inputs", in)) {
            json_decref(j);
            return NULL;
        }
    }
    return j;
}
