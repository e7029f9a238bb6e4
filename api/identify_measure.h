/* identify_measure.h — the measurement kinds beyond time histories (levels,
 * section loads, tip-vortex centres; CONTRACT.md "Measurements beyond time
 * histories") in the identification job (api/identify_run.c) and in
 * compare (api/compare_measure.c), on engine/ident/measure.h's residuals.
 *
 * Objective of a measurement problem (a dataset with any of these kinds):
 * per condition c
 *     J_c = w_pressure J_pressure + w_levels J_levels + w_loads J_loads + w_vortices J_vortices
 * each J_kind the mean over that kind's residuals of (residual / sigma)^2
 * (measure_objective; a kind absent contributes nothing), and the set's
 * objective is the sum over its conditions. The user's kind weights are
 * `kind_weights` of the /identify request (default 1 each); an observer's
 * weight w (per-observer `weights`, or the observer's own `weight`)
 * multiplies its squared normalised misses: for levels it divides the
 * observer's sigma_db by sqrt(w), w = 0 drops the observer.
 * J_pressure is over the time-history observers: sum_o w_o mean_k (r_ok /
 * sigma_o)^2 / sum_o w_o with sigma_o the observer's noise_pa, or, where not
 * given, IDENTIFY_PRESSURE_SIGMA_REL of the record's RMS. A dataset of time
 * histories only is not a measurement problem: its error stays eq. 3.2 in Pa.
 *
 * The loading harmonics stay solved linearly from the time histories where a
 * set has any (identify_run.c's solver), the other kinds then evaluated on
 * the solved vector; a set with none has T1c, T1s and D0 searched in their
 * registry bounds (one swarm particle starting at the registry defaults),
 * T0 held at 1 (the condition's C_T is the mean thrust) and the higher
 * harmonics at their defaults, or, with `"harmonics": "hold"`, all held.
 *
 * Ownership: an identify_mproblem borrows the job's conditions and rotor
 * (they outlive it) and owns its parsed data and its per-thread engine and
 * measure workspaces. Each thread t uses only its own workspaces. */
#ifndef FRAME_API_IDENTIFY_MEASURE_H
#define FRAME_API_IDENTIFY_MEASURE_H

#include "api/identify_core.h"
#include "api/validate.h"
#include "engine/ident/measure.h"

#define IDENTIFY_PRESSURE_SIGMA_REL 0.1

typedef struct {
    double pressure, levels, section_loads, vortices;
} identify_kind_weights;

/* One condition's measurements other than time histories. */
typedef struct {
    int nlev;
    engine_observer *xyz; /* [nlev] */
    measure_level *lv;    /* [nlev], sigma_db already divided by sqrt(weight) */
    double *w;            /* [nlev] */
    double *az, *el;      /* [nlev] direction (for reports) */
    char (*label)[64];    /* [nlev] */
    int has_loads;
    measure_section_loads sl;
    double *sl_buf; /* azimuth, cn, cm */
    int nvx;
    measure_vortex *vx;  /* [nvx] */
    char (*vside)[16];   /* [nvx] "advancing" / "retreating" / "" */
    char (*vlabel)[128]; /* [nvx] */
    int samples;         /* the engine's samples per revolution for the levels */
} identify_meas;

/* The measurements of dataset condition jc (as POST /datasets stored it),
 * weights the request's per-observer weights (may be NULL). 0, or an engine
 * status with the field and message (as identify_cond_read). */
int identify_meas_read(identify_meas *m, const json_t *jc, int blades, double period_s, const json_t *weights,
                       char *field, size_t fn, char *msg, size_t mn);
void identify_meas_free(identify_meas *m);
int identify_meas_any(const identify_meas *m);

/* One evaluation's workspaces for one condition's measurements. */
typedef struct identify_meas_eval identify_meas_eval;
identify_meas_eval *identify_meas_eval_alloc(const api_rotor *rotor, const identify_meas *m, char *err, size_t n);
void identify_meas_eval_free(identify_meas_eval *e);

typedef struct {
    double J, J_levels, J_loads, J_vortices;
    int n_levels, n_loads, n_vortices;
    const measure_levels_result *levels; /* NULL when the kind is absent; point into the evaluator */
    const measure_loads_result *loads;
    const measure_vortex_result *vortices;
    const engine_result *engine; /* the evaluation at the level observers */
} identify_meas_out;

/* Evaluates params (harmonics included) on cond and the residuals of every
 * kind present; kw NULL: all 1. 0 or an engine status with err. */
int identify_meas_eval_run(identify_meas_eval *e, const engine_condition *cond, const double *params,
                           const unsigned char *effects, const identify_kind_weights *kw, identify_meas_out *out,
                           char *err, size_t n);

/* kind_weights of an /identify request: an object of known kinds with
 * non-negative numbers (NULL: all 1). A 422 naming the field into res. */
int identify_kind_weights_parse(const json_t *j, identify_kind_weights *kw, api_response *res);

/* ---- the job's measurement problem ---- */
typedef struct identify_mproblem identify_mproblem;

/* The measurement problem of a dataset's conditions (jconds), or NULL with
 * err[0] = 0 when none carries a kind beyond time histories (NULL with err
 * written on a failure). conds: the job's conditions (borrowed). */
identify_mproblem *identify_mproblem_alloc(const api_rotor *rotor, const json_t *jconds, identify_cond *conds,
                                           int ncond, const json_t *rq, char *err, size_t n);
/* Workspaces for nthreads threads. 0 or -1 with err. */
int identify_mproblem_threads(identify_mproblem *M, int nthreads, char *err, size_t n);
void identify_mproblem_free(identify_mproblem *M);

/* Whether set [c0, c1) has no time-history observer (its harmonics cannot be
 * solved linearly). */
int identify_mproblem_set_unsolved(const identify_cond *conds, int c0, int c1);
/* The swarm's coarse objective (speed, issue 14): with on = 1 a condition
 * with more than IDENTIFY_COARSE_LEVELS level observers is evaluated on a
 * spread subset of them (every ceil(n / IDENTIFY_COARSE_LEVELS)-th, in the
 * dataset's order: a traverse map's rows), its loads and vortices whole;
 * the refinement, the final point, its report and the identifiability use
 * every observer (on = 0). Set between generations, never during one. */
#define IDENTIFY_COARSE_LEVELS 64
void identify_mproblem_coarse(identify_mproblem *M, int on);
/* Whether condition c has levels, section loads or vortices (M may be NULL: no). */
int identify_mproblem_cond_any(const identify_mproblem *M, int c);
/* "search" (default) or "hold": how unsolved sets treat the harmonics. */
int identify_mproblem_hold(const identify_mproblem *M);
/* Whether harmonic parameter k is one a set without time histories searches (T1c, T1s, D0). */
int identify_mproblem_searched_harmonic(int k);

/* The objective of the set [c0, c1) with thread t's workspaces, the solver
 * sv of the set having just evaluated full (solved harmonics inside full).
 * NAN on an engine failure. */
double identify_mproblem_error(identify_mproblem *M, int t, int c0, int c1, const identify_solver *sv,
                               const double *full, const unsigned char *effects);

/* Condition c's part of the objective with its breakdown and residual
 * summaries into rep (thread 0; sv the set's solver after evaluating full);
 * returns J_c (NAN on failure). */
double identify_mproblem_report(identify_mproblem *M, int c, int shared, const identify_solver *sv, const double *full,
                                const unsigned char *effects, json_t *rep);

#endif

/* ---- identifiability (the job's result) ----
 * For each searched coordinate i of the optimum x (search coordinates, bounds
 * lo..hi): the curvature of the objective by second differences of step
 * IDENTIFY_IDENT_STEP of the bound width (central, or one-sided into the box
 * at a bound), normalised to the bound width: c_u = d2F/du2, u = (x - lo) /
 * (hi - lo). With crit the rise of the objective that a one-sigma change
 * makes (for a mean of squared normalised residuals J: J0 / N, N the
 * residuals; for eq. 3.2's Pa norm F: F0 / (2 N)), the standard deviation in
 * bound widths is std_u = sqrt(2 crit / c_u), and the data determine the
 * parameter when std_u < IDENTIFY_IDENT_DETERMINED. A flat or concave
 * direction (c_u <= 0) is undetermined. */
#define IDENTIFY_IDENT_STEP       0.05
#define IDENTIFY_IDENT_DETERMINED 0.1

/* The 2 n probe points [2n][n] around x. */
void identify_ident_points(int n, const double *x, const double *lo, const double *hi, double *pts);
/* The identifiability object {name: {determined, std, std_fraction_of_bounds,
 * curvature, reason}} from the probes' objective values f[2n], f0 at x.
 * names[i], logscale[i]: parameter i (searched as log10 when set). */
json_t *identify_ident_json(int n, const double *x, const double *lo, const double *hi, const double *f, double f0,
                            double crit, const char *const *names, const unsigned char *logscale);
/* The residual count of conditions [c0, c1)'s measurement kinds (M may be NULL). */
long identify_mproblem_residuals(const identify_mproblem *M, int c0, int c1);
