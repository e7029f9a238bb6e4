/*
 * engine.h — the public face of the FRAME rotor harmonic noise engine.
 *
 * Pure numerics: this module includes libc, libm, GSL and FFTW only; it never
 * touches SQLite, jansson, libmicrohttpd or files. Re-entrant. The one piece
 * of global state is the effect registry (effects.h): the built-in effects are
 * a const table; a program may append effects with effects_register() only
 * while no workspace exists (a setup phase; refused with ENGINE_ESTATE
 * otherwise, under a lock), so a workspace's view of the registry never
 * changes during its life.
 *
 * Units: SI at this interface (metres, seconds, pascals, kg/m^3, m/s,
 * degrees only where a field name says _deg). Inside, the engine works
 * non-dimensionally (lengths in R, time in 1/Omega) and converts here.
 *
 * Frames: the hub frame of CONTRACT.md — origin at the hub, x-y plane the
 * tip-path plane, +x aft (blade azimuth psi = 0), +y advancing side
 * (psi = 90 deg), +z up (thrust). Blades turn counter-clockwise seen from
 * above. The free stream flows toward +x. Observers move with the hub.
 *
 * Ownership: every pointer inside engine_rotor / engine_loads is borrowed by
 * engine_workspace_alloc, which copies what it needs; the caller may free
 * its arrays afterwards. An engine_workspace is owned by the caller and
 * released with engine_workspace_free. An engine_result's arrays point into
 * the workspace and live until the next engine_evaluate on that workspace or
 * its free. One workspace per thread: evaluations on distinct workspaces are
 * thread-safe.
 *
 * Errors: functions return ENGINE_OK (0) on success and a negative
 * engine_status on failure, writing a one-line message naming the offending
 * field into err[n]. Callers map the status once (api/: ENGINE_ENOMEM is
 * 503, the others 422). Bad input is ENGINE_EINVAL (-1, the value every
 * module returned before the codes). A function that returns a pointer
 * (engine_workspace_alloc, estimate_fit, bvi_alloc, ...) returns NULL on
 * failure with the message; the message of an allocation failure, and only
 * that, begins with ENGINE_ENOMEM_TEXT ("out of memory"):
 * engine_error_is_enomem(err) tells it (so err must be given, n >= 14).
 */
#ifndef FRAME_ENGINE_H
#define FRAME_ENGINE_H

#include <stddef.h>

/* Status codes of the engine, as GSL's: 0 success, negative failure. */
#define ENGINE_STATUSES(X)                                                         \
    X(OK, 0, "success")                                                            \
    X(EINVAL, -1, "invalid input") /* a field out of range, ... */                 \
    X(ENOMEM, -2, "out of memory")                                                 \
    X(ELIMIT, -3, "a size limit is exceeded")  /* too many observers x samples */  \
    X(ENOCONV, -4, "no convergence")           /* an iteration did not converge */ \
    X(ESTATE, -5, "called in the wrong state") /* e.g. loads before an evaluation */

typedef enum {
#define ENGINE_S_ENUM(name, code, text) ENGINE_##name = code,
    ENGINE_STATUSES(ENGINE_S_ENUM)
#undef ENGINE_S_ENUM
} engine_status;

/* "out of memory", ...; "unknown status" for other values. */
const char *engine_status_text(int status);
/* Writes the printf-style message into err[n] (when err) and returns status:
 * the one error helper of the engine's modules. */
int engine_error(char *err, size_t n, int status, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
/* The first words of every allocation-failure message (see Errors above). */
#define ENGINE_ENOMEM_TEXT "out of memory"
/* 1 when err (written by a failing engine function) reports an allocation failure. */
int engine_error_is_enomem(const char *err);
/* The status of a NULL returned by an allocating engine function (a
 * workspace, an estimator) with its message err: ENGINE_ENOMEM for an
 * allocation failure (or no message at all), ENGINE_EINVAL for a refusal. */
int engine_null_status(const char *err);

#define ENGINE_MAX_BLADES    12
#define ENGINE_MAX_SECTIONS  256
#define ENGINE_MAX_OBSERVERS 4096
#define ENGINE_MAX_SAMPLES   16384
#define ENGINE_MAX_HARMONICS 8 /* loading harmonics n = 1..ENGINE_MAX_HARMONICS */

/* Tail rotor geometry (CONTRACT.md rotor.tail_rotor). */
typedef struct {
    int present;
    int blades;
    double radius_m, chord_m, thickness_ratio, root_cutout;
    double speed_ratio;   /* Omega_tail / Omega_main */
    double x_m, y_m, z_m; /* tail hub in the main hub frame */
    double axis[3];       /* unit thrust direction in the hub frame, e.g. +y = {0,1,0} */
} engine_tail_rotor;

/* Rotor geometry. Either the uniform blade (chord, thickness_ratio, twist,
 * root_cutout) or nsections > 0 tables over radius. */
typedef struct {
    int blades;
    double radius_m;
    double chord_m;
    double thickness_ratio;    /* NACA 00xx t/c */
    double twist_deg;          /* linear, root to tip (negative = washout) */
    double root_cutout;        /* r/R where the blade starts */
    double flat_plate_area_m2; /* f_e, trim eq. 2.17 */
    double cd0;                /* profile drag coefficient, hub force eq. 2.18 */
    int nsections;             /* 0: uniform blade */
    const double *sec_r_m, *sec_dr_m, *sec_chord_m, *sec_twist_deg;
    const double *sec_area_m2;         /* section cross-section area, or NULL */
    const double *sec_thickness_ratio; /* or NULL (one of area / t/c given) */
    engine_tail_rotor tail;
} engine_rotor;

/* Size of engine_condition's input vector: EFFECTS_MAX_INPUTS (effects.h). */
#define ENGINE_MAX_INPUTS 32

/* Operating condition: the four governing parameters plus ambient. */
typedef struct {
    double mu, mach_hover, ct, lambda;
    double density_kg_m3, sound_speed_m_s;
    int has_alpha_tpp;
    double alpha_tpp_deg; /* if has_alpha_tpp; else from eq. 2.19 */
    /* Known per-condition inputs of the effects (effects.h, effects_input),
     * by index in the full input vector: input_given[i] != 0 gives inputs[i],
     * otherwise the input's default applies (a zeroed condition gives none). */
    double inputs[ENGINE_MAX_INPUTS];
    unsigned char input_given[ENGINE_MAX_INPUTS];
} engine_condition;

/* Prescribed steady section loads (force per unit span on the blade):
 * normal along the thrust axis, inplane opposing the blade's motion. */
typedef struct {
    int n;
    const double *r_m, *normal_n_per_m, *inplane_n_per_m;
} engine_loads;

typedef enum { ENGINE_THICKNESS_CHORDWISE = 0, ENGINE_THICKNESS_COMPACT = 1 } engine_thickness_model;

typedef struct {
    int samples; /* observer-time samples over one revolution (default 1024) */
    engine_thickness_model thickness_model;
    int spanwise;              /* 0 = engine default discretisation */
    int chordwise;             /* 0 = engine default */
    int wake_revolutions;      /* 0 = engine default */
    const engine_loads *loads; /* NULL = loading model of eq. 2.22 + effects */
    int azimuth_steps;         /* source-time steps per revolution, 0 = engine default */
    int thickness_steps;       /* chordwise thickness: source steps and observer samples per
                                    revolution, resampled to `samples` by Fourier series (0 = 256) */
    int span_refinement;       /* wake-induced loads near the vortices (bvi.h): 0 = default (off,
                                  DEF_SPAN_REFINE in engine.c), -1 = off (strip radii only), 1 = on:
                                  within 0.3 dB BVISPL of 4x refined at the r0 / Cv bound corners,
                                  k = k times finer */
    int ground_level;          /* ground_reflection's plane: 0 = parallel to the tip-path plane at
                                  height_m below the hub (default, as before); 1 = level, i.e.
                                  parallel to the free stream (wind-tunnel floor, level flight):
                                  normal (-sin a, 0, cos a) in the hub frame, a = alpha_tpp; the
                                  image is then exact for the uniform flow, which it mirrors */
    int gust_response;         /* unsteady_aero's indicial function: 0 = Wagner (the seed's eqs.
                                  2.39-2.41, default), 1 = Kuessner (a convecting vortex as a
                                  travelling gust: the lift starts from zero; indicial.h) */
    int bvi_chordwise;         /* chordwise points of the wake-induced (bvi) dipole per strip
                                  (bvi_chord.h, issue 16 item 5): 0 = compact at the quarter chord
                                  (default, as before); n = 1..16 the flat-plate load shape
                                  sqrt((1-x)/(1+x)) at n Gauss nodes, each radiating from its own
                                  chord position with the velocity of the frozen vortex field there */
} engine_options;

/* Observer in the hub frame, metres. */
typedef struct {
    double x_m, y_m, z_m;
} engine_observer;

/* Output components (one time history each, per observer). */
typedef enum {
    ENGINE_COMP_THICKNESS = 0,
    ENGINE_COMP_LOADING,    /* lower-harmonic (and prescribed) loading */
    ENGINE_COMP_BVI,        /* loading noise of the wake-induced loads */
    ENGINE_COMP_TAIL_ROTOR, /* also the source hook's extra rotor (effects.h), when one is added */
    ENGINE_COMP_REFLECTION, /* image-source contribution */
    ENGINE_NCOMP
} engine_component;

const char *engine_component_name(int comp); /* "thickness", "loading", "bvi", "tail_rotor", "ground_reflection" */

typedef struct {
    double oaspl_db, bvispl_db, lfspl_db, peak_to_peak_pa, dba;
} engine_metrics;

typedef struct {
    int nobs, samples;
    double period_s, sample_rate_hz;
    const double *pressure_pa;                /* [nobs * samples], total */
    const double *component_pa[ENGINE_NCOMP]; /* each [nobs * samples]; NULL if not computed */
    const engine_metrics *metrics;            /* [nobs], of the total */
    double alpha_tpp_deg;                     /* tip-path-plane angle used (given or eq. 2.19) */
} engine_result;

typedef struct engine_workspace engine_workspace;

/* NULL on failure: invalid rotor, observers or options (message names the
 * field), or out of memory (engine_error_is_enomem(err)). Counts as a live
 * workspace for effects_register until engine_workspace_free. */
engine_workspace *engine_workspace_alloc(const engine_rotor *rotor, const engine_observer *obs, int nobs,
                                         const engine_options *opt, char *err, size_t n);
void engine_workspace_free(engine_workspace *ws);

/* Replace the workspace's observers by obs[0..nobs-1], nobs at most the
 * count it was allocated with. The per-observer caches go; what belongs to
 * the condition stays, so a run of evaluations at one condition over many
 * observer sets (a hemisphere in chunks) computes the trim, the wake and the
 * wake-induced loads once: the next evaluation, if its condition, parameters
 * and effects equal the last one's, reuses the effect hooks' outputs instead
 * of running them again (the same evaluation over other observers).
 * Allocates nothing. ENGINE_EINVAL for a bad count or a non-finite observer. */
int engine_workspace_observers(engine_workspace *ws, const engine_observer *obs, int nobs, char *err, size_t n);

/* params: the full parameter vector of the registry (effects.h), indexed by
 * the EFFECTS_P_* constants or effects_param_index(); effects: one flag per
 * registry effect (effects.h), nonzero = on; either NULL = defaults. Allocates
 * nothing. ENGINE_EINVAL for a bad condition, parameter or effect set. */
int engine_evaluate(engine_workspace *ws, const engine_condition *cond, const double *params,
                    const unsigned char *effects, engine_result *out, char *err, size_t n);

/* Metrics of one revolution of a pressure signal (mean removed inside).
 * Without a blade count the harmonics are counted as harmonics of 1/period_s
 * (a one-bladed rotor); use engine_metrics_compute_blades for a b-bladed
 * rotor (BVISPL = harmonics 6..40 of b Omega, LFSPL = 1..5). Allocates
 * (an FFTW plan) per call: use the workspace's metrics in hot loops. */
int engine_metrics_compute(const double *p, int samples, double period_s, engine_metrics *m);
int engine_metrics_compute_blades(const double *p, int samples, double period_s, int blades, engine_metrics *m);
/* Harmonic amplitudes (Pa) and phases (rad, of cos(n Omega t + phase)) of
 * rotor harmonics 0..samples/2; amp/phase each [samples/2 + 1] (either NULL). */
int engine_harmonics(const double *p, int samples, double *amp, double *phase);
/* The same on the workspace's own transform (p has the workspace's samples,
 * e.g. a row of its last result): allocation-free, for loops over directions. */
int engine_workspace_harmonics(engine_workspace *ws, const double *p, double *amp, double *phase);

/* The unit-harmonic loading basis for identification by linear least
 * squares: the pressure is linear in the loading harmonics,
 *   p = p_rest + sum_j params[EFFECTS_P_T0 + j] * basis[j],  j < *nbasis,
 * where p_rest is engine_evaluate's total with every loading harmonic set to
 * zero (thickness, bvi with the given wake parameters, tail rotor). basis is
 * [nbasis][nobs][samples] in Pa, mean removed, including the ground image
 * when ground_reflection is on. Points into the workspace (valid until the
 * next call on it); cached per condition. Allocation-free. Fails when
 * prescribed loads replace the loading model or the basis would exceed
 * ENGINE_BASIS_MAX_BYTES (too many observers x samples: ENGINE_ELIMIT). */
#define ENGINE_BASIS_MAX_BYTES (96u << 20)
int engine_loading_basis(engine_workspace *ws, const engine_condition *cond, const double *params,
                         const unsigned char *effects, const double **basis, int *nbasis, char *err, size_t n);

/* Section loads of the last engine_evaluate on ws (for `include` on
 * /timehistory): blade 1's total normal load (lower-harmonic or prescribed
 * loading when `loading` is on, plus the wake-induced bvi lift when `bvi` is
 * on), as C_n M^2 = N' / (1/2 rho a0^2 c) (N' the normal force per unit span
 * along the thrust axis, c the local chord: comparable with measured
 * airloads), at the load strips r_over_R[nsec] (increasing) and the blade
 * azimuths psi_j = 360 j / nazi deg, j < nazi: cn_m2[j * nsec + i]. The
 * arrays point into the workspace and live until the next engine_evaluate
 * or free. Fails with ENGINE_ESTATE before the first successful evaluation.
 * Allocation-free. */
int engine_section_loads(engine_workspace *ws, int *nsec, int *nazi, const double **r_over_R,
                         const double **cn_m2 /* [nazi][nsec] blade 1, total normal load incl. BVI as C_n M^2 */,
                         char *err, size_t n);

/* Tip-vortex geometry of the prescribed wake (bvi.h, wake.h; with the
 * blade-stage release points, the wake hooks' displacements and the core
 * hooks' segment cores of the effects that are on, effects.h) for a
 * condition and parameters, at the instant blade 1 is at psi = 0: the vortex
 * trailed by blade `blade` (0-based: 0 = blade 1) from its tip (wake age 0,
 * at radius rr R) to the wake's full age, in the hub frame, metres: x_m,
 * y_m, z_m, its core radius core_m (m) and wake age age_deg (deg) at
 * *npoints nodes, youngest first. *npoints is the number of nodes of the
 * wake; at most max_points are written (the youngest); with max_points = 0
 * the arrays may be NULL and only *npoints is set. Needs C_T > 0.
 * Allocation-free; params and effects may be NULL (defaults). */
int engine_tip_vortex(engine_workspace *ws, const engine_condition *cond, const double *params,
                      const unsigned char *effects, int blade, int max_points, double *x_m, double *y_m, double *z_m,
                      double *core_m, double *age_deg, int *npoints, char *err, size_t n);

/* The same at the instant blade 1 is at psi = psi_ref_deg (blade k, 0-based,
 * at psi_ref + 360 k / blades): the node of age phi of blade k's vortex was
 * trailed at psi_v = psi_ref + 360 k / b - phi and sits where the prescribed
 * wake puts an element of that psi_v and age (wake.h). In forward flight
 * this is NOT the psi = 0 picture rotated by psi_ref (the free stream and
 * the skewed inflow fix the wake's shape in the hub frame); the picture is
 * periodic in psi_ref with period 360 / b deg (blade k at psi_ref + 360 / b
 * is blade k + 1 at psi_ref). In hover it is the psi = 0 picture rotated by
 * psi_ref. engine_tip_vortex is this at psi_ref_deg = 0. With max_points = 0
 * only *npoints is set (after the blade and a given condition are checked)
 * and cond may be NULL: the wake's shape (blades, nodes) needs no condition.
 * Allocation-free. */
int engine_tip_vortex_at(engine_workspace *ws, const engine_condition *cond, const double *params,
                         const unsigned char *effects, double psi_ref_deg, int blade, int max_points, double *x_m,
                         double *y_m, double *z_m, double *core_m, double *age_deg, int *npoints, char *err, size_t n);

/* Tip-path-plane angle of attack (deg) the engine uses for a condition:
 * alpha_tpp_deg if given, else eq. 2.19 solved for alpha from lambda, mu, C_T
 * (0 in hover). */
double engine_alpha_tpp_deg(const engine_condition *c);

/* Validation of the interface objects (names the offending field). */
int engine_rotor_validate(const engine_rotor *r, char *err, size_t n);
int engine_condition_validate(const engine_condition *c, char *err, size_t n);

#endif
