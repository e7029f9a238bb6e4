/*
 * measure.h — residuals of real measurement kinds against a model
 * evaluation (issue 14; CONTRACT.md "Measurements beyond time histories"):
 * levels at observers, blade 1's section loads against azimuth at one r/R,
 * and tip-vortex centres at a reference blade azimuth. The identification,
 * compare and diagnose code (api/) builds these structs from a dataset and
 * calls the residual functions after each engine_evaluate.
 *
 * Sign: every residual is model - measured (a negative level residual: the
 * model is too quiet; a negative dz: the model's vortex lies below the
 * measured centre). Normalised residuals divide by the uncertainty sigma.
 *
 * Objective (measure_objective): over the kinds present,
 *   J = sum_kind w_kind * (1 / N_kind) * sum_i (res_i / sigma_i)^2
 * with w_kind the user's kind weight (levels, section_loads, vortices; >= 0)
 * and N_kind the number of residuals of that kind (every measured metric and
 * band at every observer; every load sample; every vortex centre, its
 * residual the distance in R over sigma in R). A kind with no residuals
 * contributes nothing. So each kind counts as the mean of its squared
 * normalised misses, whatever its number of samples.
 *
 * Default uncertainties (a measured sigma overrides them):
 *   levels        MEASURE_DEFAULT_SIGMA_DB = 1 dB
 *   section loads MEASURE_DEFAULT_SIGMA_CN = 0.01 (C_n M^2; the airloads of a
 *                 model rotor in BVI are ~0.1, with BVI spikes ~0.02-0.05)
 *   vortices      MEASURE_DEFAULT_SIGMA_R  = 0.05 R
 *
 * Bands: the 31 bands of engine/signal/bands.h (IEC 61260-1 base 10, band
 * index k = 0..30, nominal 10 Hz ... 10 kHz, /hemisphere's bands format),
 * from the model's harmonic spectrum (engine_workspace_harmonics of the
 * total pressure, every rotor harmonic's mean square whole into its band);
 * a model band with no energy counts as BANDS_FLOOR_DB.
 *
 * Ownership and allocation: measure_workspace_alloc allocates every buffer
 * for sizes given once (observers, load samples, vortices) and the engine
 * workspace's wake shape; the residual functions allocate nothing and write
 * their results into the measure workspace (the result structs point into
 * it, valid until the next call of the same function or free). The data
 * structs are borrowed for each call. One workspace per thread.
 *
 * Errors: ENGINE_OK, ENGINE_EINVAL (bad data; the message names the field,
 * e.g. "section_loads.r_over_R"), ENGINE_ENOMEM (alloc), ENGINE_ESTATE (no
 * evaluation yet / no wake model), with err[n] written. The least squares
 * of the harmonics uses GSL's Cholesky (as engine/ident/screen.c): the
 * program is expected to have called gsl_set_error_handler_off().
 */
#ifndef FRAME_MEASURE_H
#define FRAME_MEASURE_H

#include <stddef.h>

#include "engine/engine.h"
#include "engine/signal/bands.h"

/* Level slots of one observer: the metrics, then the bands. */
enum {
    MEASURE_OASPL = 0,
    MEASURE_BVISPL,
    MEASURE_LFSPL,
    MEASURE_DBA,
    MEASURE_NMETRICS,
    MEASURE_BAND0 = MEASURE_NMETRICS, /* slot of band k: MEASURE_BAND0 + k */
    MEASURE_NSLOTS = MEASURE_NMETRICS + BANDS_N
};

#define MEASURE_DEFAULT_SIGMA_DB 1.0
#define MEASURE_DEFAULT_SIGMA_CN 0.01
#define MEASURE_DEFAULT_SIGMA_R  0.05
#define MEASURE_HARMONICS        10 /* load harmonics 1..10/rev reported */

/* "oaspl_db", "bvispl_db", "lfspl_db", "dba", "bands_db" (any band slot). */
const char *measure_slot_name(int slot);

/* Measured levels at one observer (dB re 20 uPa). has[s] != 0: db[s] is
 * measured (must be finite); else db[s] is ignored (a null band). */
typedef struct {
    unsigned char has[MEASURE_NSLOTS];
    double db[MEASURE_NSLOTS];
    double sigma_db; /* > 0, or 0: MEASURE_DEFAULT_SIGMA_DB */
} measure_level;

typedef struct {
    int nobs;
    const measure_level *obs;
    const int *model_obs; /* [nobs] observer index in the engine result, or NULL: observer i */
} measure_levels;

/* Blade 1's measured section loads at one radial station. */
typedef struct {
    double r_over_R;
    int n;                     /* samples */
    const double *azimuth_deg; /* [n] strictly increasing, spanning less than 360 deg (any offset) */
    const double *cn_m2;       /* [n] C_n M^2 */
    const double *cm_m2;       /* [n] or NULL: carried for display; the engine models no pitching moment */
    double sigma;              /* > 0, or 0: MEASURE_DEFAULT_SIGMA_CN */
} measure_section_loads;

/* A measured tip-vortex centre in the hub frame (m), with blade 1's azimuth
 * when it was measured (blade k, 0-based, at psi_ref + 360 k / b). */
typedef struct {
    double psi_ref_deg;
    double x_m, y_m, z_m;
    double core_radius_m; /* > 0 if measured, else 0 */
    double sigma_R;       /* position uncertainty in R, > 0, or 0: MEASURE_DEFAULT_SIGMA_R */
    double max_age_deg;   /* age window: only wake of age in [0, max_age_deg] matches; 0: the whole wake */
} measure_vortex;

/* The age window of a measured vortex in forward flight (api/ uses it): the
 * oldest tip vortex that can still lie over the disc is one trailed at the
 * disc's leading edge and convected by the free stream (mu Omega R in the
 * tip-path plane) across the diameter, 2 / mu rad; at least one revolution,
 * and 0 (no window: the wake's length) in hover (mu < 0.01). HART II BL (mu
 * 0.151): 760 deg. */
double measure_vortex_age_window_deg(double mu);

/* Sizes the workspace serves (maxima over the data it will see). */
typedef struct {
    int nobs;         /* level observers */
    int load_samples; /* section-load samples */
    int vortices;     /* vortex centres (> 0 needs the engine workspace's wake model) */
} measure_sizes;

typedef struct measure_workspace measure_workspace;

/* ews and rotor: the engine workspace the residuals will be evaluated on and
 * the rotor it was made from (blades, radius). NULL on failure (message in
 * err; ENGINE_ENOMEM text for an allocation failure). */
measure_workspace *measure_workspace_alloc(engine_workspace *ews, const engine_rotor *rotor, const measure_sizes *sz,
                                           char *err, size_t n);
void measure_workspace_free(measure_workspace *w);

/* ---- levels */
typedef struct {
    int nobs;
    const double *model_db; /* [nobs * MEASURE_NSLOTS] the model's level in every measured slot (else NAN) */
    const double *diff_db;  /* [nobs * MEASURE_NSLOTS] model - measured, NAN where not measured */
    const double *norm;     /* [nobs * MEASURE_NSLOTS] diff_db / sigma_db, NAN where not measured */
    int count;              /* residuals (measured slots) */
    double mean_sq;         /* mean of norm^2 over them (0 when count = 0) */
} measure_levels_result;

/* r: the last engine_evaluate on ews (its metrics; its pressure rows for the
 * bands, whose harmonics use ews's transform: r must come from ews). ews may
 * be NULL when no band is measured. Allocation-free. */
int measure_levels_residual(measure_workspace *w, engine_workspace *ews, const engine_result *r,
                            const measure_levels *lv, measure_levels_result *out, char *err, size_t n);

/* ---- section loads */
typedef struct {
    int n;
    const double *model; /* [n] the model's C_n M^2 at the measured azimuths */
    const double *diff;  /* [n] model - measured */
    const double *norm;  /* [n] diff / sigma */
    int count;           /* n */
    double mean_sq;
    /* f(psi) = mean + sum_h amp[h] cos(h psi + phase[h]), h = 1..nharm (index 0 unused) */
    int nharm; /* min(MEASURE_HARMONICS, (n - 1) / 2) */
    double mean_measured, mean_model;
    double amp_measured[MEASURE_HARMONICS + 1], phase_measured[MEASURE_HARMONICS + 1];
    double amp_model[MEASURE_HARMONICS + 1], phase_model[MEASURE_HARMONICS + 1];
} measure_loads_result;

/* The model's C_n M^2 (engine_section_loads of the last evaluation on ews)
 * linear in r between the load strips (r_over_R outside the strips:
 * ENGINE_EINVAL naming section_loads.r_over_R) and linear, periodically, in
 * azimuth between the model's grid azimuths. Linear rather than
 * trigonometric in azimuth: the grid is fine (>= the samples per revolution)
 * and BVI loads are impulsive, so a trigonometric interpolant would ring
 * around the spikes; the linear one is exact at the grid and never
 * overshoots. The model's harmonics come from its whole uniform grid (a DFT),
 * the measured ones from a least-squares fit over the measured azimuths
 * (exact for a trigonometric polynomial of degree <= nharm on any grid).
 * Allocation-free. */
int measure_section_loads_residual(measure_workspace *w, engine_workspace *ews, const measure_section_loads *sl,
                                   measure_loads_result *out, char *err, size_t n);

/* Least-squares mean and harmonics 1..nharm (nharm <= MEASURE_HARMONICS,
 * n >= 2 nharm + 1) of f[n] at azimuths psi_deg[n]: f ~ mean +
 * sum amp[h] cos(h psi + phase[h]), amp/phase [nharm + 1] (index 0 unused).
 * Allocation-free. */
int measure_harmonics(const double *psi_deg, const double *f, int n, int nharm, double *mean, double *amp,
                      double *phase, char *err, size_t errn);

/* Linear interpolation weights of x on the increasing grid g[ng]: value =
 * (1 - t) v[*i] + t v[*i + 1] (i = ng - 2, t = 1 at the last node; ng = 1:
 * i = 0, t = 0 at the node). ENGINE_EINVAL outside [g[0], g[ng-1]]. */
int measure_interp_weights(const double *g, int ng, double x, int *i, double *t);

/* ---- vortices */
typedef struct {
    double dist_m, dist_R;   /* to the nearest point of any blade's tip vortex */
    double dx_m, dy_m, dz_m; /* nearest model point - measured centre, hub frame */
    int blade;               /* 0-based blade whose vortex is nearest */
    double age_deg;          /* wake age at the nearest point (linear between nodes) */
    double core_m;           /* model core radius there */
    double core_diff_m;      /* model - measured core radius, NAN if not measured */
    double norm;             /* dist_R / sigma_R */
} measure_vortex_miss;

typedef struct {
    int n;
    const measure_vortex_miss *miss; /* [n] */
    int count;                       /* n */
    double mean_sq;                  /* mean of norm^2 */
} measure_vortex_result;

/* For each centre, the nearest point (point-to-segment distance on the
 * polyline of nodes) over all blades' tip vortices of the prescribed wake at
 * blade 1's azimuth psi_ref_deg (engine_tip_vortex_at) for cond, params,
 * effects (NULL: defaults). Allocation-free. */
int measure_vortex_residual(measure_workspace *w, engine_workspace *ews, const engine_condition *cond,
                            const double *params, const unsigned char *effects, const measure_vortex *v, int nv,
                            measure_vortex_result *out, char *err, size_t n);

/* ---- objective */
typedef struct {
    double levels, section_loads, vortices; /* >= 0 */
} measure_kind_weights;

/* J of the header comment from the results present (any may be NULL);
 * weights NULL: all 1. */
int measure_objective(const measure_kind_weights *kw, const measure_levels_result *lv, const measure_loads_result *ld,
                      const measure_vortex_result *vx, double *J, char *err, size_t n);

#endif
