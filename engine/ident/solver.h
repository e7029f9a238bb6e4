/*
 * solver.h — identification's trial: the error of a parameter vector on a
 * set of measured conditions with the loading harmonics solved (seed
 * Chapter 3.1-3.2).
 *
 * The pressure is linear in the loading harmonics T., D. (engine.h,
 * engine_loading_basis): p = p_rest + sum_j c_j basis_j. For a trial of the
 * nonlinear parameters the solver evaluates p_rest and the unit-harmonic
 * basis on every condition and solves the harmonics c by weighted least
 * squares over all the set's rows (fit_linear_solve: one SVD for p = 2, IRLS
 * for p != 2), the row weights being the observer weights of eq. 3.2. A
 * record whose phase reference is unknown is first aligned (circular delay
 * maximising the cross-correlation, fit_best_shift) to the model with the
 * given harmonics, the harmonics solved, the record re-aligned to the solved
 * model and the harmonics solved again. The error is eq. 3.2,
 *     F = sum_conditions sum_o w_o ||model_o - meas_o||_p      (eq. 3.1 per observer).
 *
 * Ownership: ident_solver_alloc copies the condition descriptors but
 * borrows what they point to (condition, observers, measurement, weights)
 * and the rotor: they must outlive the solver. The solver owns its engine
 * workspaces and buffers (ident_solver_free). Single-threaded: one solver
 * per thread; allocation-free after ident_solver_alloc (ident_solver_refit
 * allocates its simplex per call).
 */
#ifndef FRAME_ENGINE_IDENT_SOLVER_H
#define FRAME_ENGINE_IDENT_SOLVER_H

#include "engine/engine.h"
#include "engine/ident/fit.h"

#include <stddef.h>

/* One measured condition in engine terms. */
typedef struct {
    const engine_condition *cond;
    int nobs, samples;          /* samples per revolution, as the engine computes them */
    int unknown_phase;          /* 1: records are aligned to the model (phase_reference "unknown") */
    const engine_observer *xyz; /* [nobs] */
    const double *meas;         /* [nobs * samples], one revolution each, mean removed */
    const double *w;            /* [nobs] observer weights of eq. 3.2, read at every evaluation */
} ident_condition;

/* Public so that callers can read the last evaluation; write none of it. */
typedef struct {
    const engine_rotor *rotor;
    ident_condition *conds; /* owned copy of the descriptors [ncond] */
    int ncond;
    double p;                    /* error norm (eq. 3.1) */
    int harm0, nharm;            /* loading harmonics solved: params[harm0 .. harm0 + nharm) */
    size_t rows;                 /* sum of nobs * samples */
    engine_workspace **ws;       /* [ncond] */
    fit_shift_workspace **shift; /* [ncond], NULL where the phase is known */
    fit_linear_workspace *lin;
    double *basis;         /* [nharm][rows] column-major, last solve */
    double *rest;          /* [rows] pressure without the loading harmonics, last solve */
    double *model;         /* [rows] the model of the last evaluation */
    double *meas;          /* [rows] the measurement (aligned for unknown phase) */
    double *roww, *target; /* scratch [rows] */
    double *norms;         /* [sum nobs] per-observer norms of the last evaluation */
    double *shifts;        /* [sum nobs] delays of the last alignment, samples (0: known phase) */
    size_t *off;           /* [ncond] first row of each condition */
    int *obs_off;          /* [ncond] first observer of each condition in norms, shifts */
    double *q;             /* [effects_param_count()] scratch parameter vector */
    long evaluations;      /* engine evaluations (one per ident_solver_error) */
} ident_solver;

/* A solver for conds[0 .. ncond) (a condition may have nobs = 0 — no time
 * history — when another has observers); the harmonics are solved only when the
 * loading effect is on in effects (nharm = 0 otherwise). NULL with err
 * filled and *status (may be NULL) set to the engine status on failure. */
ident_solver *ident_solver_alloc(const engine_rotor *rotor, const ident_condition *conds, int ncond, double p,
                                 const unsigned char *effects, int *status, char *err, size_t n);
void ident_solver_free(ident_solver *s);

/* The combined error F of params on every condition. solve = 1: the loading
 * harmonics are solved first (written into solved, which may be NULL and
 * may equal params); 0: params are used as given. align = 1: unknown-phase
 * records are aligned to the model; 0: kept as last aligned. s->model,
 * s->meas, s->norms and s->shifts describe the call afterwards. NAN on an
 * engine or solver failure. */
double ident_solver_error(ident_solver *s, const double *params, const unsigned char *effects, int solve, int align,
                          double *solved);

/* Warm-started bounded Nelder-Mead (fit_refine_nelder_mead) over
 * params[idx[0..nidx)] in [lo, hi], the harmonics solved at each trial, at
 * most max_iter iterations; params (in/out) receives the best vector with
 * its harmonics, and the solver holds its evaluation (aligned). Returns its
 * error. */
double ident_solver_refit(ident_solver *s, double *params, const unsigned char *effects, const int *idx, int nidx,
                          const double *lo, const double *hi, int max_iter);

#endif
