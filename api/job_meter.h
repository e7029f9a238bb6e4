/* job_meter.h — a job's progress over all its phases (issue 19).
 *
 * A job runs phases (identify: the swarm, the refinement, the Pareto front,
 * the reports), each with a budget: the wall-clock cost it may take, in
 * evaluations on one thread (a phase spread over k threads costs its
 * evaluations / k). The fraction done is the budget spent over the total;
 * the time to go is the budget left at the rate measured so far in this
 * claim (so a phase that needs many evaluations after a quick swarm is not
 * reported as "0.999, 0.2 s to go"). A phase that ends before its budget
 * (a converged search) simply jumps to the next phase's start.
 *
 * The meter is the runner's alone (one thread); nothing here writes the
 * store (the runner does, api_job_progress). */
#ifndef FRAME_API_JOB_METER_H
#define FRAME_API_JOB_METER_H

#define API_METER_MAX_PHASES 8

typedef struct {
    const char *name[API_METER_MAX_PHASES];
    double budget[API_METER_MAX_PHASES]; /* of one set */
    int nphases;
    int nsets; /* the phases repeat for each set (identify per_condition: each condition) */
    /* position */
    int set, phase;
    double frac;        /* into the current phase, 0..1 */
    double claim_start; /* budget done when this claim started (a resumed job) */
    double t0;          /* api_now_s() at the claim's start */
} api_job_meter;

/* nsets sets of nphases phases named names[] with budgets[] (>= 0). */
void api_job_meter_init(api_job_meter *m, int nsets, int nphases, const char *const *names, const double *budgets);
/* Sets the budget of phase k (e.g. the refinement's, once its starts are known). */
void api_job_meter_budget(api_job_meter *m, int k, double budget);
/* Moves to phase k of set `set`, frac into it (0..1). */
void api_job_meter_at(api_job_meter *m, int set, int k, double frac);
/* Marks the current position as where this claim started (after a resume). */
void api_job_meter_claim(api_job_meter *m, double now_s);
/* Fraction of the whole job done, in [0, 1). */
double api_job_meter_progress(const api_job_meter *m);
/* Seconds to go at the rate of this claim so far, or -1 before there is one. */
double api_job_meter_eta(const api_job_meter *m, double now_s);
/* The name of the current phase. */
const char *api_job_meter_phase(const api_job_meter *m);

#endif
