/* interchange_read.c — reading AAM netCDF spheres and NORAH2 .hem tables
 * (for POST /hemispheres and the round-trip tests), their levels as JSON,
 * and a stored sphere resampled onto FRAME's grid (for method:
 * conventional). Every reader refuses a file whole, with the reason:
 * nothing half-read is stored. */
#include "api/formats/interchange.h"
#include "api/utf8.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <netcdf.h>
#include <netcdf_mem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int sphere_grid(fmt_sphere *s, int nphi, int ntheta, int nfreq, char *err, size_t n)
{
    if (nphi < 1 || ntheta < 1 || nfreq < 1 || (double)nphi * ntheta * nfreq > FMT_MAX_CELLS)
        return snprintf(err, n, "grid %d x %d x %d is empty or larger than %d cells", nphi, ntheta, nfreq,
                        FMT_MAX_CELLS),
               -1;
    s->nphi = nphi, s->ntheta = ntheta, s->nfreq = nfreq;
    s->phi = malloc(sizeof(double) * (size_t)(nphi + ntheta + nfreq));
    s->level_db = malloc(sizeof(double) * (size_t)nphi * (size_t)ntheta * (size_t)nfreq);
    if (!s->phi || !s->level_db) return snprintf(err, n, "out of memory"), -1;
    s->theta = s->phi + nphi;
    s->freq = s->theta + ntheta;
    for (size_t c = 0; c < (size_t)nphi * ntheta * nfreq; c++) s->level_db[c] = NAN;
    return 0;
}

/* Axes strictly increasing and in range; levels finite and plausible. */
static int check_axes(const fmt_sphere *s, char *err, size_t n)
{
    for (int i = 0; i < s->nphi; i++)
        if (!(s->phi[i] >= -180 && s->phi[i] <= 180) || (i && !(s->phi[i] > s->phi[i - 1])))
            return snprintf(err, n, "PHI must increase within -180..180 deg (value %d: %g)", i, s->phi[i]), -1;
    for (int j = 0; j < s->ntheta; j++)
        if (!(s->theta[j] >= 0 && s->theta[j] <= 180) || (j && !(s->theta[j] > s->theta[j - 1])))
            return snprintf(err, n, "THETA must increase within 0..180 deg (value %d: %g)", j, s->theta[j]), -1;
    for (int k = 0; k < s->nfreq; k++)
        if (!(s->freq[k] > 0 && s->freq[k] < 1e6) || (k && !(s->freq[k] > s->freq[k - 1])))
            return snprintf(err, n, "FREQUENCY must increase within 0..1e6 Hz (value %d: %g)", k, s->freq[k]), -1;
    if (!(s->radius_m > 0 && s->radius_m < 1e5)) return snprintf(err, n, "radius %g m is not usable", s->radius_m), -1;
    return 0;
}

/* Readers' missing convention (formats.md): NaN, <= -998 and > 1e34. */
static double level_or_nan(double v) { return (isnan(v) || v <= -998 || v > 1e34) ? NAN : v; }

static int check_levels(const fmt_sphere *s, char *err, size_t n)
{
    size_t nc = (size_t)s->nphi * s->ntheta * s->nfreq, have = 0;
    for (size_t c = 0; c < nc; c++) {
        double v = s->level_db[c];
        if (isnan(v)) continue;
        if (!(v > -200 && v < 250))
            return snprintf(err, n, "level %g dB at cell %zu is neither a level nor a missing value", v, c), -1;
        have++;
    }
    if (!have) return snprintf(err, n, "the file has no level at all"), -1;
    return 0;
}

/* ---- AAM netCDF ---- */

static const char *const aam_order[] = {"BB",
                                        "NB",
                                        "PT",
                                        "DOPPLER_SHIFT_REMOVED",
                                        "EMPTY_WEIGHT",
                                        "FUEL_WEIGHT",
                                        "LOAD_WEIGHT",
                                        "RADIUS",
                                        "FLIGHT_PATH_ANGLE",
                                        "PYLON_ANGLE",
                                        "SPEED",
                                        "XYZ",
                                        "PHI",
                                        "THETA",
                                        "FREQUENCY",
                                        "AMPLITUDE"};
enum { AAM_NORDER = sizeof aam_order / sizeof *aam_order };

#define NCR(call, what)                                        \
    do {                                                       \
        int e_ = (call);                                       \
        if (e_ != NC_NOERR) {                                  \
            snprintf(err, n, "%s: %s", what, nc_strerror(e_)); \
            goto fail;                                         \
        }                                                      \
    } while (0)

static int aam_axis(int nc, const char *name, int *len, double **out, char *err, size_t n)
{
    int v, nd, dim;
    size_t l;
    if (nc_inq_varid(nc, name, &v) || nc_inq_varndims(nc, v, &nd) || nd != 1 || nc_inq_vardimid(nc, v, &dim) ||
        nc_inq_dimlen(nc, dim, &l) || l < 1 || l > 100000)
        return snprintf(err, n, "%s must be a one-dimensional variable", name), -1;
    *len = (int)l;
    *out = malloc(sizeof(double) * l);
    if (!*out || nc_get_var_double(nc, v, *out)) return snprintf(err, n, "cannot read %s", name), -1;
    return 0;
}

/* The scalars (every variable of one value) and global text attributes. */
static json_t *aam_meta(int nc)
{
    json_t *m = json_object(), *vars = json_object(), *atts = json_object(), *order = json_array();
    int nvars = 0, natts = 0;
    nc_inq_nvars(nc, &nvars);
    for (int v = 0; v < nvars; v++) {
        char name[NC_MAX_NAME + 1];
        int nd, dims[NC_MAX_VAR_DIMS];
        size_t total = 1, l;
        if (nc_inq_varname(nc, v, name)) continue;
        json_array_append_new(order, json_string(name));
        nc_inq_varndims(nc, v, &nd);
        nc_inq_vardimid(nc, v, dims);
        for (int d = 0; d < nd; d++) total *= nc_inq_dimlen(nc, dims[d], &l) ? 0 : l;
        double x;
        if (total == 1 && nc_get_var_double(nc, v, &x) == NC_NOERR && isfinite(x))
            json_object_set_new(vars, name, json_real(x));
    }
    nc_inq_natts(nc, &natts);
    for (int a = 0; a < natts; a++) {
        char name[NC_MAX_NAME + 1];
        nc_type t;
        size_t l;
        if (nc_inq_attname(nc, NC_GLOBAL, a, name) || nc_inq_att(nc, NC_GLOBAL, name, &t, &l) || t != NC_CHAR ||
            l > 1 << 20)
            continue;
        char *s = malloc(l + 1);
        if (s && nc_get_att_text(nc, NC_GLOBAL, name, s) == NC_NOERR) {
            s[l] = 0;
            api_utf8_sanitize(s); /* a Latin-1 title would be lost: jansson takes UTF-8 only */
            json_t *j = strcmp(name, "frame_metadata") == 0 ? json_loads(s, 0, NULL) : NULL;
            json_object_set_new(atts, name, j ? j : json_string(s));
        }
        free(s);
    }
    json_object_set_new(m, "variables", vars);
    json_object_set_new(m, "attributes", atts);
    json_object_set_new(m, "variable_order", order);
    return m;
}

/* AAM reads by position: the first variables must be these, in order. */
static int aam_check_order(int nc, char *err, size_t n)
{
    int nvars = 0;
    nc_inq_nvars(nc, &nvars);
    for (int v = 0, k = 0; k < AAM_NORDER; v++, k++) {
        char name[NC_MAX_NAME + 1] = "";
        if (v >= nvars || nc_inq_varname(nc, v, name) || strcmp(name, aam_order[k]))
            return snprintf(err, n, "variable %d is %s, where the AAM layout has %s", v + 1,
                            v < nvars ? name : "missing", aam_order[k]),
                   -1;
    }
    return 0;
}

static int aam_amplitude(int nc, fmt_sphere *s, char *err, size_t n)
{
    int v, nd, dims[3], want[3];
    if (nc_inq_varid(nc, "AMPLITUDE", &v) || nc_inq_varndims(nc, v, &nd) || nd != 3 || nc_inq_vardimid(nc, v, dims))
        return snprintf(err, n, "AMPLITUDE must be (PHI, THETA, FREQUENCY)"), -1;
    int pv, tv, fv;
    nc_inq_varid(nc, "PHI", &pv);
    nc_inq_varid(nc, "THETA", &tv);
    nc_inq_varid(nc, "FREQUENCY", &fv);
    nc_inq_vardimid(nc, pv, &want[0]);
    nc_inq_vardimid(nc, tv, &want[1]);
    nc_inq_vardimid(nc, fv, &want[2]);
    if (dims[0] != want[0] || dims[1] != want[1] || dims[2] != want[2])
        return snprintf(err, n, "AMPLITUDE must be (PHI, THETA, FREQUENCY) in that order"), -1;
    if (nc_get_var_double(nc, v, s->level_db)) return snprintf(err, n, "cannot read AMPLITUDE"), -1;
    size_t nc_ = (size_t)s->nphi * s->ntheta * s->nfreq;
    for (size_t c = 0; c < nc_; c++) s->level_db[c] = level_or_nan(s->level_db[c]);
    return 0;
}

int fmt_read_aam(const void *buf, size_t len, fmt_sphere *s, char *err, size_t n)
{
    memset(s, 0, sizeof *s);
    s->format = "aam-netcdf";
    if (!buf || len < 4 || memcmp(buf, "CDF", 3) != 0)
        return snprintf(err, n, "not a netCDF classic file (no CDF signature)"), -1;
    void *copy = malloc(len);
    if (!copy) return snprintf(err, n, "out of memory"), -1;
    memcpy(copy, buf, len);
    int nc = -1;
    double *phi = NULL, *theta = NULL, *freq = NULL;
    int np, nt, nf, rv;
    NCR(nc_open_mem("upload.nc", NC_NOWRITE, len, copy, &nc), "cannot open the netCDF file");
    if (aam_check_order(nc, err, n) || aam_axis(nc, "PHI", &np, &phi, err, n) ||
        aam_axis(nc, "THETA", &nt, &theta, err, n) || aam_axis(nc, "FREQUENCY", &nf, &freq, err, n) ||
        sphere_grid(s, np, nt, nf, err, n))
        goto fail;
    memcpy(s->phi, phi, sizeof(double) * (size_t)np);
    memcpy(s->theta, theta, sizeof(double) * (size_t)nt);
    memcpy(s->freq, freq, sizeof(double) * (size_t)nf);
    double r_ft = NAN;
    if (nc_inq_varid(nc, "RADIUS", &rv) || nc_get_var_double(nc, rv, &r_ft) || !(r_ft > 0)) {
        snprintf(err, n, "RADIUS (feet) must be a positive scalar");
        goto fail;
    }
    s->radius_m = r_ft * 0.3048;
    if (aam_amplitude(nc, s, err, n) || check_axes(s, err, n) || check_levels(s, err, n)) goto fail;
    s->meta = aam_meta(nc);
    nc_close(nc);
    free(phi), free(theta), free(freq), free(copy);
    return 0;
fail:
    if (nc >= 0) nc_close(nc);
    free(phi), free(theta), free(freq), free(copy);
    fmt_sphere_free(s);
    return -1;
}

/* ---- NORAH2 .hem ---- */

#define HEM_LINE_MAX (1 << 16)
#define HEM_AXIS_MAX 1024

typedef struct {
    const char *p, *end;
    int line;
    char *buf; /* [HEM_LINE_MAX]: the current line */
} hem_cursor;

/* The next line into out[n] (without the newline); 0 at the end. Longer
 * lines are cut (and then fail to parse). */
static int hem_line(hem_cursor *c, char *out, size_t n)
{
    if (c->p >= c->end) return 0;
    const char *e = memchr(c->p, '\n', (size_t)(c->end - c->p));
    size_t l = (size_t)((e ? e : c->end) - c->p);
    size_t k = l < n - 1 ? l : n - 1;
    memcpy(out, c->p, k);
    out[k] = 0;
    if (k && out[k - 1] == '\r') out[k - 1] = 0;
    c->p = e ? e + 1 : c->end;
    c->line++;
    return 1;
}

/* Whitespace-separated numbers of s into v[max]; the count, or -1 on a
 * token that is not a number. */
static int hem_numbers(const char *s, double *v, int max)
{
    int k = 0;
    while (*s) {
        while (isspace((unsigned char)*s)) s++;
        if (!*s) break;
        char *end;
        errno = 0;
        double x = strtod(s, &end);
        if (end == s || errno == ERANGE || (*end && !isspace((unsigned char)*end))) return -1;
        if (k < max) v[k] = x;
        k++;
        s = end;
    }
    return k;
}

static int hem_axis(hem_cursor *c, const char *name, double *v, int max, int *len, char *err, size_t n)
{
    char *line = c->buf;
    if (!hem_line(c, line, HEM_LINE_MAX)) return snprintf(err, n, "the file ends before the %s values", name), -1;
    int k = hem_numbers(line, v, max);
    if (k < 1 || k > max) return snprintf(err, n, "line %d: %s values must be 1..%d numbers", c->line, name, max), -1;
    *len = k;
    return 0;
}

static int hem_name_is(const char *line, const char *name)
{
    size_t l = strlen(name);
    return strncmp(line, name, l) == 0 && (line[l] == 0 || isspace((unsigned char)line[l]));
}

/* Header "NAME value" constants up to THETAOBSAC, then the three axes. */
static int hem_header(hem_cursor *c, json_t *consts, double (*ax)[HEM_AXIS_MAX], int len[3], char *err, size_t n)
{
    char *line = c->buf;
    int have = 0;
    while (hem_line(c, line, HEM_LINE_MAX)) {
        if (hem_name_is(line, "THETAOBSAC")) {
            if (hem_axis(c, "THETAOBSAC", ax[0], HEM_AXIS_MAX, &len[0], err, n)) return -1;
            have |= 1;
        } else if (hem_name_is(line, "PHIOBSAC") && !strchr(line, '=')) {
            if (hem_axis(c, "PHIOBSAC", ax[1], HEM_AXIS_MAX, &len[1], err, n)) return -1;
            have |= 2;
        } else if (hem_name_is(line, "NFREQ")) {
            if (hem_axis(c, "NFREQ", ax[2], HEM_AXIS_MAX, &len[2], err, n)) return -1;
            have |= 4;
            break;
        } else if (hem_name_is(line, "PHIOBSEC")) {
            return snprintf(err, n, "a one-axis (PHIOBSEC) ring table has no elevation axis to make a sphere from"), -1;
        } else if (!have) { /* "NAME value ...": a constant; other lines are comments */
            const char *p = line;
            char name[64];
            size_t k = 0;
            while (isspace((unsigned char)*p)) p++;
            while (p[k] && !isspace((unsigned char)p[k]) && k < sizeof name - 1) name[k] = p[k], k++;
            name[k] = 0;
            api_utf8_sanitize(name); /* a key jansson refuses would drop the constant */
            char *end;
            double v = strtod(p + k, &end);
            if (k && isalpha((unsigned char)name[0]) && end != p + k && isfinite(v))
                json_object_set_new(consts, name, json_real(v));
        }
    }
    if (have != 7)
        return snprintf(err, n, "the header lacks %s",
                        !(have & 1)   ? "THETAOBSAC"
                        : !(have & 2) ? "PHIOBSAC"
                                      : "NFREQ"),
               -1;
    return 0;
}

static int hem_const(const json_t *consts, const char *name, double lo, double hi, double *v, char *err, size_t n)
{
    json_t *j = json_object_get(consts, name);
    if (!j) return snprintf(err, n, "the header lacks the constant %s", name), -1;
    *v = json_real_value(j);
    if (!(*v >= lo && *v <= hi)) return snprintf(err, n, "%s = %g is outside %g..%g", name, *v, lo, hi), -1;
    return 0;
}

/* Blocks "PHIOBSAC = p" then rows "THETA L1 ... Lnfreq"; every cell once. */
static int hem_blocks(hem_cursor *c, fmt_sphere *s, double novalue, json_t *meta, char *err, size_t n)
{
    char *line = c->buf;
    double v[HEM_AXIS_MAX + 2];
    int row = -1;
    unsigned char *seen = calloc((size_t)s->nphi * s->ntheta, 1);
    if (!seen) return snprintf(err, n, "out of memory"), -1;
    while (hem_line(c, line, HEM_LINE_MAX)) {
        const char *p = line;
        while (isspace((unsigned char)*p)) p++;
        if (!*p) continue;
        if (hem_name_is(p, "FRAMEMETA")) {
            json_t *j = json_loads(p + 9, 0, NULL);
            if (j) json_object_set_new(meta, "frame_metadata", j);
            continue;
        }
        if (hem_name_is(p, "PHIOBSAC")) {
            const char *eq = strchr(p, '=');
            double ph;
            if (!eq || hem_numbers(eq + 1, &ph, 1) != 1) goto bad;
            row = -1;
            for (int i = 0; i < s->nphi; i++)
                if (fabs(s->phi[i] - ph) < 1e-6) row = i;
            if (row < 0) {
                snprintf(err, n, "line %d: PHIOBSAC = %g is not on the PHIOBSAC axis", c->line, ph);
                goto fail;
            }
            continue;
        }
        int k = hem_numbers(p, v, HEM_AXIS_MAX + 2);
        if (row < 0 || k != s->nfreq + 1) goto bad;
        int col = -1;
        for (int j = 0; j < s->ntheta; j++)
            if (fabs(s->theta[j] - v[0]) < 1e-6) col = j;
        if (col < 0 || seen[(size_t)row * s->ntheta + col]) {
            snprintf(err, n, "line %d: THETA %g is not on the axis or given twice in its block", c->line, v[0]);
            goto fail;
        }
        seen[(size_t)row * s->ntheta + col] = 1;
        for (int f = 0; f < s->nfreq; f++) {
            double x = v[f + 1];
            s->level_db[((size_t)row * s->ntheta + col) * s->nfreq + f] =
                fabs(x - novalue) < 1e-6 ? NAN : level_or_nan(x);
        }
    }
    for (size_t q = 0; q < (size_t)s->nphi * s->ntheta; q++)
        if (!seen[q]) {
            snprintf(err, n, "the file ends before PHIOBSAC = %g, THETA %g", s->phi[q / (size_t)s->ntheta],
                     s->theta[q % (size_t)s->ntheta]);
            goto fail;
        }
    free(seen);
    return 0;
bad:
    snprintf(err, n, "line %d: expected \"PHIOBSAC = value\" or a THETA and %d band levels", c->line, s->nfreq);
fail:
    free(seen);
    return -1;
}

int fmt_read_hem(const char *buf, size_t len, fmt_sphere *s, char *err, size_t n)
{
    memset(s, 0, sizeof *s);
    s->format = "norah2-hem";
    if (!buf || !len) return snprintf(err, n, "the .hem file is empty"), -1;
    if (memchr(buf, 0, len)) return snprintf(err, n, "a .hem file is text; this one has NUL bytes"), -1;
    double(*ax)[HEM_AXIS_MAX] = malloc(sizeof(double) * 3 * HEM_AXIS_MAX);
    int l[3] = {0};
    hem_cursor c = {buf, buf + len, 0, malloc(HEM_LINE_MAX)};
    if (!ax || !c.buf) {
        free(ax), free(c.buf);
        return snprintf(err, n, "out of memory"), -1;
    }
    json_t *consts = json_object();
    s->meta = json_pack("{s:o}", "constants", consts);
    double poldist, ff, t, rh, p, novalue = FMT_MISSING;
    if (hem_header(&c, consts, ax, l, err, n) || hem_const(consts, "POLDIST", 1, 1e4, &poldist, err, n) ||
        hem_const(consts, "FREEFIELD", 0, 2, &ff, err, n) || hem_const(consts, "TAMB", 200, 350, &t, err, n) ||
        hem_const(consts, "RELHUM", 0, 100, &rh, err, n) || hem_const(consts, "PAMB", 3e4, 1.1e5, &p, err, n))
        goto fail;
    if (ff != 0 && ff != 2) {
        snprintf(err, n, "FREEFIELD = %g is unknown (0: ground included, 2: free field)", ff);
        goto fail;
    }
    if (json_object_get(consts, "NOVALUE")) novalue = json_real_value(json_object_get(consts, "NOVALUE"));
    json_t *meta = s->meta;
    s->meta = NULL;
    if (sphere_grid(s, l[1], l[0], l[2], err, n)) {
        s->meta = meta;
        goto fail;
    }
    s->meta = meta;
    memcpy(s->theta, ax[0], sizeof(double) * (size_t)l[0]);
    memcpy(s->phi, ax[1], sizeof(double) * (size_t)l[1]);
    memcpy(s->freq, ax[2], sizeof(double) * (size_t)l[2]);
    s->radius_m = poldist;
    if (check_axes(s, err, n) || hem_blocks(&c, s, novalue, s->meta, err, n) || check_levels(s, err, n)) goto fail;
    free(ax), free(c.buf);
    return 0;
fail:
    free(ax), free(c.buf);
    fmt_sphere_free(s);
    return -1;
}

int fmt_absorption(const fmt_sphere *s, double *t_k, double *rh_pct, double *p_pa)
{
    *t_k = FMT_T_K, *rh_pct = FMT_RH_PCT, *p_pa = FMT_P_PA;
    if (strcmp(s->format, "norah2-hem") == 0) {
        json_t *c = json_object_get(s->meta, "constants");
        *t_k = json_real_value(json_object_get(c, "TAMB"));
        *rh_pct = json_real_value(json_object_get(c, "RELHUM"));
        *p_pa = json_real_value(json_object_get(c, "PAMB"));
        return 1; /* FREEFIELD 2 and 0 both include the absorption to POLDIST */
    }
    /* AAM: a FRAME-written sphere says; others are taken to keep the
     * absorption over their first radius, as measured spheres do (PANAM's
     * builds), in the ICAO reference atmosphere. */
    json_t *fm = json_object_get(json_object_get(s->meta, "attributes"), "frame_metadata");
    if (json_is_object(fm)) {
        *t_k = json_number_value(json_object_get(fm, "temperature_k"));
        *rh_pct = json_number_value(json_object_get(fm, "relative_humidity_pct"));
        *p_pa = json_number_value(json_object_get(fm, "pressure_pa"));
        return json_is_true(json_object_get(fm, "absorption"));
    }
    return 1;
}

/* ---- levels as JSON ---- */

static json_t *axis_json(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

json_t *fmt_levels_json(const fmt_sphere *s)
{
    json_t *lv = json_array();
    for (int i = 0; i < s->nphi; i++) {
        json_t *row = json_array();
        for (int j = 0; j < s->ntheta; j++) {
            json_t *cell = json_array();
            const double *l = s->level_db + ((size_t)i * s->ntheta + j) * s->nfreq;
            for (int k = 0; k < s->nfreq; k++)
                json_array_append_new(cell, isnan(l[k]) ? json_null() : json_real(round(l[k] * 1e6) / 1e6));
            json_array_append_new(row, cell);
        }
        json_array_append_new(lv, row);
    }
    return json_pack("{s:o,s:o,s:o,s:o,s:f}", "phi_deg", axis_json(s->phi, s->nphi), "theta_deg",
                     axis_json(s->theta, s->ntheta), "frequency_hz", axis_json(s->freq, s->nfreq), "levels_db", lv,
                     "radius_m", s->radius_m);
}

static int axis_parse(const json_t *a, double *out, int n)
{
    if ((int)json_array_size(a) != n) return -1;
    for (int i = 0; i < n; i++) {
        json_t *v = json_array_get(a, (size_t)i);
        if (!json_is_number(v)) return -1;
        out[i] = json_number_value(v);
    }
    return 0;
}

int fmt_levels_parse(const json_t *j, fmt_sphere *s, char *err, size_t n)
{
    json_t *lv = json_object_get(j, "levels_db");
    int np = (int)json_array_size(json_object_get(j, "phi_deg")),
        nt = (int)json_array_size(json_object_get(j, "theta_deg"));
    int nf = (int)json_array_size(json_object_get(j, "frequency_hz"));
    json_t *meta = s->meta;
    const char *fmt = s->format;
    memset(s, 0, sizeof *s);
    s->meta = meta, s->format = fmt;
    if (sphere_grid(s, np, nt, nf, err, n) || axis_parse(json_object_get(j, "phi_deg"), s->phi, np) ||
        axis_parse(json_object_get(j, "theta_deg"), s->theta, nt) ||
        axis_parse(json_object_get(j, "frequency_hz"), s->freq, nf) || (int)json_array_size(lv) != np)
        goto bad;
    s->radius_m = json_number_value(json_object_get(j, "radius_m"));
    for (int i = 0; i < np; i++) {
        json_t *row = json_array_get(lv, (size_t)i);
        if ((int)json_array_size(row) != nt) goto bad;
        for (int t = 0; t < nt; t++) {
            json_t *cell = json_array_get(row, (size_t)t);
            if ((int)json_array_size(cell) != nf) goto bad;
            for (int k = 0; k < nf; k++) {
                json_t *v = json_array_get(cell, (size_t)k);
                s->level_db[((size_t)i * nt + t) * nf + k] = json_is_number(v) ? json_number_value(v) : NAN;
            }
        }
    }
    return 0;
bad:
    if (!err[0]) snprintf(err, n, "stored levels are malformed");
    fmt_sphere_free(s);
    return -1;
}

/* ---- a stored sphere on FRAME's grid ---- */

void fmt_band_grid_free(fmt_band_grid *g)
{
    free(g->az);
    free(g->level_db);
    memset(g, 0, sizeof *g);
}

/* Bilinear weights of (theta, phi) on the sphere's ART grid; -1 outside. */
static int art_weights(const fmt_sphere *s, double th, double ph, size_t idx[4], double w[4])
{
    int ia = -1, ja = -1;
    if (ph < s->phi[0] - 1e-6 || ph > s->phi[s->nphi - 1] + 1e-6) return -1;
    if (th < s->theta[0] - 1e-6 || th > s->theta[s->ntheta - 1] + 1e-6) return -1;
    for (int i = 0; i + 1 < s->nphi && ia < 0; i++)
        if (ph <= s->phi[i + 1] + 1e-9) ia = i;
    for (int j = 0; j + 1 < s->ntheta && ja < 0; j++)
        if (th <= s->theta[j + 1] + 1e-9) ja = j;
    double fp = 0, ft = 0;
    int ib = ia, jb = ja;
    if (ia < 0)
        ia = ib = 0; /* a single PHI */
    else
        fp = (ph - s->phi[ia]) / (s->phi[ia + 1] - s->phi[ia]), ib = ia + 1;
    if (ja < 0)
        ja = jb = 0;
    else
        ft = (th - s->theta[ja]) / (s->theta[ja + 1] - s->theta[ja]), jb = ja + 1;
    fp = fp < 0 ? 0 : fp > 1 ? 1 : fp;
    ft = ft < 0 ? 0 : ft > 1 ? 1 : ft;
    size_t nt = (size_t)s->ntheta;
    idx[0] = ia * nt + ja, idx[1] = ia * nt + jb, idx[2] = ib * nt + ja, idx[3] = ib * nt + jb;
    w[0] = (1 - fp) * (1 - ft), w[1] = (1 - fp) * ft, w[2] = fp * (1 - ft), w[3] = fp * ft;
    return 0;
}

/* The band of the file nearest band centre k (within 6 %), or -1. */
static int file_band(const fmt_sphere *s, int k)
{
    for (int f = 0; f < s->nfreq; f++)
        if (fabs(s->freq[f] / bands_nominal_hz(k) - 1) < 0.06) return f;
    return -1;
}

/* Whether ART cell c has any value (else: not measured, drops out). */
static int cell_measured(const fmt_sphere *s, size_t c)
{
    for (int f = 0; f < s->nfreq; f++)
        if (!isnan(s->level_db[c * (size_t)s->nfreq + (size_t)f])) return 1;
    return 0;
}

/* One FRAME direction's lossless band levels at the spec radius: energy
 * interpolation over the corners that were measured (weights renormalised,
 * as a blend drops an unmeasured cell); in a measured cell a missing band
 * is no energy (-inf), as readers of these files take it. NAN for every
 * band when no corner was measured; -INFINITY for a band with no energy. */
static void grid_direction(const fmt_sphere *s, double az, double el, const double *alpha, int absorbed,
                           double radius_m, double *l)
{
    double th, ph, w[4], wsum = 0;
    size_t idx[4];
    fmt_art_from_frame(az, el, &th, &ph);
    int ok = art_weights(s, th, ph, idx, w) == 0;
    for (int c = 0; ok && c < 4; c++) {
        if (w[c] > 0 && !cell_measured(s, idx[c])) w[c] = 0;
        wsum += w[c];
    }
    for (int k = 0; k < BANDS_N; k++) {
        int f = file_band(s, k);
        double e = 0;
        if (!ok || !(wsum > 1e-9)) {
            l[k] = NAN;
            continue;
        }
        for (int c = 0; f >= 0 && c < 4; c++) {
            double v = s->level_db[idx[c] * (size_t)s->nfreq + (size_t)f];
            if (w[c] > 0 && !isnan(v)) e += w[c] / wsum * pow(10.0, v / 10.0);
        }
        l[k] = e > 0 ? 10 * log10(e) + (absorbed ? alpha[k] * s->radius_m : 0) + 20 * log10(s->radius_m / radius_m)
                     : -INFINITY;
    }
}

int fmt_band_grid_from_sphere(const fmt_sphere *s, const fmt_grid_spec *spec, fmt_band_grid *g)
{
    memset(g, 0, sizeof *g);
    g->naz = (int)floor(360.0 / spec->az_step_deg + 1e-9);
    g->nel = (int)floor((spec->el_max_deg - spec->el_min_deg) / spec->el_step_deg + 1e-9) + 1;
    g->nband = BANDS_N;
    g->radius_m = spec->radius_m;
    size_t nd = (size_t)g->naz * (size_t)g->nel;
    g->az = malloc(sizeof(double) * (size_t)(g->naz + g->nel + BANDS_N));
    g->level_db = malloc(sizeof(double) * nd * (BANDS_N + 1));
    if (!g->az || !g->level_db) {
        fmt_band_grid_free(g);
        return -1;
    }
    g->el = g->az + g->naz, g->freq = g->el + g->nel, g->oaspl_db = g->level_db + nd * BANDS_N;
    for (int j = 0; j < g->naz; j++) g->az[j] = j * spec->az_step_deg;
    for (int i = 0; i < g->nel; i++) g->el[i] = spec->el_min_deg + i * spec->el_step_deg;
    double t, rh, p, alpha[BANDS_N];
    int absorbed = fmt_absorption(s, &t, &rh, &p);
    for (int k = 0; k < BANDS_N; k++) {
        g->freq[k] = bands_nominal_hz(k);
        alpha[k] = bands_absorption_db_m(bands_center_hz(k), t, rh, p);
    }
    for (int i = 0; i < g->nel; i++)
        for (int j = 0; j < g->naz; j++) {
            size_t d = (size_t)i * g->naz + j;
            double *l = g->level_db + d * BANDS_N;
            grid_direction(s, g->az[j], g->el[i], alpha, absorbed, spec->radius_m, l);
            g->oaspl_db[d] = isnan(l[0]) ? NAN : bands_sum_db(l, BANDS_N);
        }
    return 0;
}
