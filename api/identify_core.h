/* identify_core.h — the pieces of identification shared by the job
 * (api/identify_run.c: one solver per pool slot and set of conditions) and
 * diagnostics (api/diagnose.c):
 * a dataset condition read from its JSON into engine terms (observers,
 * measured revolutions resampled to the fit's sample count by
 * engine/signal/resample.h, weights, noise), and thin wrappers over the
 * engine's solver (engine/ident/solver.h), which evaluates a parameter
 * vector on a set of conditions with the loading harmonics solved by
 * linear least squares — the identification job's trial — and can re-fit
 * the nonlinear parameters by a short warm-started Nelder-Mead (the
 * confirmation re-fit of GET /models/{id}/diagnose).
 *
 * Ownership: identify_cond owns its arrays (identify_cond_free). An
 * identify_solver borrows the rotor and the conditions (they must outlive
 * it) and owns its engine workspaces and buffers (identify_solver_free).
 * Single-threaded: one solver per thread. */
#ifndef FRAME_API_IDENTIFY_CORE_H
#define FRAME_API_IDENTIFY_CORE_H

#include "api/validate.h"
#include "engine/ident/fit.h"
#include "engine/ident/solver.h"

#define IDENTIFY_DEFAULT_SAMPLES 512

typedef struct {
    engine_condition cond;
    char label[128];
    int nobs, samples, unknown_phase;
    double period_s;
    engine_observer *xyz;
    double *az, *el, *r, *meas, *w, *noise; /* meas [nobs * samples], mean removed */
    char (*olabel)[64];
} identify_cond;

/* One dataset condition (CONTRACT.md) at samples_req samples per revolution
 * (0: the records' length, at most IDENTIFY_DEFAULT_SAMPLES); weights maps
 * observer labels to weights (may be NULL). Records of another length are
 * resampled band-limited (engine/signal/resample.h). On failure returns
 * nonzero (an engine status: ENGINE_ENOMEM when out of memory) with the
 * offending field of the condition document ("condition.mu",
 * "observers[2]", ...; may be NULL) and a message written into field[fn] and
 * msg[mn]: the caller makes the problem or the job's error from them. The
 * condition must be freed (identify_cond_free) either way. */
int identify_cond_read(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                       int samples_req, char *field, size_t fn, char *msg, size_t mn);
/* identify_cond_read with the field and message joined into err[n]
 * ("dataset condition: ..."). */
int identify_cond_load(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                       int samples_req, char *err, size_t n);
/* The same reading a condition without time histories too (nobs = 0; its
 * levels, section loads and vortices are api/identify_measure.h's). */
int identify_cond_read_any(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                           int samples_req, char *field, size_t fn, char *msg, size_t mn);
int identify_cond_load_any(identify_cond *c, const json_t *jc, const api_rotor *rotor, const json_t *weights,
                           int samples_req, char *err, size_t n);
void identify_cond_free(identify_cond *c);

/* The coarse copy of c the identification's swarm runs on when c is large
 * (issue 14: the cost of a trial grows with observers x samples): at most
 * max_obs observers spread over the directions (farthest-point on the unit
 * sphere from the loudest record, zero-weight observers skipped) and the
 * records resampled band-limited to samples (chosen by the caller to keep the
 * BVI band). Returns 1 when out was made, 0 when c is already that small
 * (out untouched), an engine status (< 0) on failure. out owns its arrays
 * (identify_cond_free). */
int identify_cond_coarse(const identify_cond *c, int max_obs, int samples, identify_cond *out);
/* The samples per revolution that keep every blade-passage harmonic of the
 * BVI band (engine/signal/metrics.h) with a margin, never below floor. */
int identify_coarse_samples(int blades, int floor);

/* The solver is the engine's (engine/ident/solver.h); its fields (rows,
 * model, meas, basis, norms, shifts, off, obs_off, nharm) describe the last
 * evaluation. */
typedef ident_solver identify_solver;

/* Condition c in the engine solver's terms (pointers into c). */
ident_condition identify_cond_engine(const identify_cond *c);

/* A solver for conditions conds[0 .. ncond), nharm = 0 when the loading
 * effect is off. NULL with err filled on failure. */
identify_solver *identify_solver_alloc(const api_rotor *rotor, identify_cond *conds, int ncond, double p,
                                       const unsigned char *effects, char *err, size_t n);
void identify_solver_free(identify_solver *s);

/* The combined error sum_c sum_o w_o ||model - meas||_p of params on every
 * condition (the same error the identification job reports). solve = 1:
 * the loading harmonics are solved first (written into solved, which may be
 * NULL; solved may equal params); 0: params are used as given. Unknown-phase
 * records are aligned to the model (align = 1) or kept as last aligned.
 * The observer weights are read from the conditions at each call (a caller
 * may change them between calls, as the Pareto front does). s->model,
 * s->meas (aligned), s->norms and s->shifts hold the call's model,
 * measurement, per-observer norms and delays afterwards. NAN on an engine
 * failure. */
double identify_solver_error(identify_solver *s, const double *params, const unsigned char *effects, int solve,
                             int align, double *solved);

/* Warm-started Nelder-Mead over params[idx[0..nidx)] in [lo, hi] (harmonics
 * solved at each trial), at most max_iter iterations; params (in/out)
 * receives the best vector with its harmonics; returns its error. */
double identify_solver_refit(identify_solver *s, double *params, const unsigned char *effects, const int *idx, int nidx,
                             const double *lo, const double *hi, int max_iter);

#endif
