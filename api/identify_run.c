/* identify_run.c — the identification job (seed Chapter 3.1-3.2).
 *
 * For each trial of the nonlinear ("searched") parameters the loading
 * harmonics T., D. are not searched: the engine gives the pressure without
 * them (p_rest) and the pressure of each unit harmonic (the basis), and the
 * harmonics follow by linear least squares (exact for p = 2, IRLS for other
 * p; engine/fit.h). The searched parameters come from a particle swarm
 * (engine/ident/pso.h, Trelea's weights, Sobol start, particle reset) whose
 * generations are evaluated on the process's compute pool (api_parallel,
 * one solver per pool slot), then Nelder-Mead refinements from the swarm's
 * distinct minima (engine/ident/search.h). mode per_condition identifies each
 * condition of the dataset in turn; shared identifies one parameter set (and
 * one set of loading harmonics) for all conditions.
 *
 * Between generations the job writes progress and a checkpoint (the swarm
 * state and the conditions done); the lease, a cancel and a shutdown are
 * api_job_run's (jobs.c), asked through id_aborted, and a stopped job leaves
 * the checkpoint for the next claim. The model and the job's final state are
 * written in one transaction; every other end is returned to api_job_run. */
#include "api/datasets.h"
#include "api/handlers.h"
#include "api/identify.h"
#include "api/identify_core.h"
#include "api/identify_measure.h"
#include "api/job_meter.h"
#include "api/validate.h"
#include "api/plugins.h"
#include "engine/effects.h"
#include "engine/ident/fit.h"
#include "engine/ident/pso.h"
#include "engine/ident/search.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define ID_MAX_THREADS 64
#define ID_CKPT_MAGIC  0x46524944u /* "FRID" */
#define ID_REFINE_ITER 600

typedef identify_cond id_cond; /* api/identify_core.h */

typedef struct {
    /* problem */
    api_rotor rotor;
    id_cond *conds;
    int ncond, shared, blades;
    double p;
    unsigned char *effects;
    double *base; /* full parameter vector: defaults + request params */
    int *search, nsearch;
    double *lo, *hi;         /* search-space bounds (log10 for logscale parameters) */
    unsigned char *logscale; /* [nsearch]: searched as log10 (positive, spanning decades: r0, Cv) */
    int nharm, harm0;        /* linear harmonics solved: params[harm0 .. harm0 + nharm) */
    /* per thread: one solver (api/identify_core.h) per set of conditions
     * identified together (per_condition: each condition; shared: all) */
    int nthreads, nsets;
    const api_ctx *ctx;     /* the compute pool (api_parallel); nthreads: the slots this job uses */
    identify_solver **solv; /* [nthreads * nsets] */
    double **params;        /* [nthreads] full vectors */
    long evaluations;
    api_job_env *env; /* the job's (set by api_identify_run): id_aborted asks it */
    /* Pareto front between two observer groups (seed §3.1.2) */
    int pareto_points;
    unsigned char **group; /* [ncond][nobs]: 1 group a, 2 group b, 0 neither */
    json_t **front;        /* [nsets]: the front of each identified set */
    /* progress: called after each Pareto point k of n (the runner's thread) */
    void (*pareto_step)(void *ud, int k, int n);
    void *pareto_ud;
    char dataset_name[128]; /* for the model's default name */
    int cond0;              /* a campaign child's first condition in the dataset (seeds its swarms as the whole job) */
    /* measurements beyond time histories (api/identify_measure.h): NULL for a
     * dataset of time histories only */
    identify_mproblem *meas;
    int search_harm; /* a set without time histories searches T1c, T1s, D0 */
    json_t **ident;  /* [nsets]: identifiability of each identified set */
    /* the coarse problem the swarm runs on (issue 14): a spread subset of at
     * most ID_COARSE_OBS observers and the BVI band's samples per condition;
     * csolv NULL (no coarse problem) when the data are that small already or
     * measurements of other kinds are fitted; coarse: trials use it now */
    id_cond *cconds;         /* [ncond]: shallow copies where ccown[c] is 0 */
    unsigned char *ccown;    /* [ncond] */
    identify_solver **csolv; /* [nthreads * nsets], NULL where a set has no coarse problem */
    int coarse;
    char err[256];
} id_problem;

/* The unit of the job's error: the pressure misfit of time histories in Pa,
 * or, with measurements of other kinds, the objective of
 * engine/ident/measure.h (mean squared misses over their uncertainties). */
static const char *id_error_unit(const id_problem *P) { return P->meas ? "normalised" : "Pa"; }

/* Whether the job must stop now (cancel, shutdown or a lost lease): the
 * numerics below ask only this. */
static int id_aborted(const id_problem *P) { return P->env && api_job_should_stop(P->env); }

/* The searched parameters: given, or every nonlinear parameter the enabled
 * effects use (wake parameters with bvi; D with wake_contraction; Cv with
 * core_growth; each enabled effect's own nonlinear parameters). */
static int choose_search(id_problem *P, const json_t *search)
{
    int np = effects_param_count();
    P->search = calloc((size_t)np, sizeof(int));
    P->lo = calloc((size_t)np * 2, sizeof(double));
    P->logscale = calloc((size_t)np, 1);
    if (!P->search || !P->lo || !P->logscale) return -1;
    P->hi = P->lo + np;
    int bvi = effects_find("bvi"), wc = effects_find("wake_contraction"), cg = effects_find("core_growth");
    for (int k = 0; k < np; k++) {
        const effects_param *d = effects_param_get(k);
        int take;
        if (search) {
            take = 0;
            size_t i;
            json_t *v;
            json_array_foreach(search, i, v) if (!strcmp(json_string_value(v), d->name)) take = 1;
            if (k >= P->harm0 && k < P->harm0 + P->nharm && P->search_harm && identify_mproblem_searched_harmonic(k))
                take = 1;
        } else if (k >= P->harm0 && k < P->harm0 + P->nharm) {
            take = P->search_harm && identify_mproblem_searched_harmonic(k);
        } else if (effects_param_owner(k) >= 0) {
            take = P->effects[effects_param_owner(k)] && !d->linear;
        } else if (k <= EFFECTS_P_GAMMA1S) {
            take = bvi >= 0 && P->effects[bvi];
            if (k == EFFECTS_P_D) take = take && wc >= 0 && P->effects[wc];
            if (k == EFFECTS_P_CV) take = take && cg >= 0 && P->effects[cg];
        } else {
            take = 0;
        }
        if (take && d->hi > d->lo) {
            /* a positive parameter spanning more than two decades is searched as
             * its logarithm, so the swarm spreads over its decades evenly */
            int lg = d->lo > 0 && d->hi / d->lo > 100;
            P->logscale[P->nsearch] = (unsigned char)lg;
            P->lo[P->nsearch] = lg ? log10(d->lo) : d->lo;
            P->hi[P->nsearch] = lg ? log10(d->hi) : d->hi;
            P->search[P->nsearch++] = k;
        }
    }
    return 0;
}

/* The coarse problem (id_problem.cconds, csolv): for time histories only,
 * where a condition has more than ID_COARSE_OBS observers or more samples than
 * the BVI band needs. 0, or -1 with err (out of memory, an engine failure). */
#define ID_COARSE_OBS     9
#define ID_COARSE_SAMPLES 256
static int coarse_alloc(id_problem *P, char *err, size_t n)
{
    P->cconds = calloc((size_t)P->ncond, sizeof *P->cconds);
    P->ccown = calloc((size_t)P->ncond, 1);
    if (!P->cconds || !P->ccown) return snprintf(err, n, "out of memory"), -1;
    int ns = identify_coarse_samples(P->blades, ID_COARSE_SAMPLES), any = 0;
    for (int c = 0; c < P->ncond; c++) {
        int rc = identify_cond_coarse(&P->conds[c], ID_COARSE_OBS, ns, &P->cconds[c]);
        if (rc < 0) return snprintf(err, n, "out of memory for the coarse problem"), -1;
        if (rc == 0) P->cconds[c] = P->conds[c]; /* borrowed: small already */
        P->ccown[c] = (unsigned char)rc;
        any |= rc;
    }
    if (!any) return 0;
    P->csolv = calloc((size_t)P->nthreads * (size_t)P->nsets, sizeof *P->csolv);
    if (!P->csolv) return snprintf(err, n, "out of memory"), -1;
    for (int t = 0; t < P->nthreads; t++)
        for (int k = 0; k < P->nsets; k++) {
            int c0 = P->shared ? 0 : k, nc = P->shared ? P->ncond : 1, own = 0;
            for (int c = c0; c < c0 + nc; c++) own |= P->ccown[c];
            if (!own || identify_mproblem_set_unsolved(P->conds, c0, c0 + nc)) continue;
            identify_solver *sv = identify_solver_alloc(&P->rotor, P->cconds + c0, nc, P->p, P->effects, err, n);
            if (!sv) return -1;
            P->csolv[(size_t)t * (size_t)P->nsets + (size_t)k] = sv;
        }
    return 0;
}

static int solvers_alloc(id_problem *P, char *err, size_t n)
{
    size_t nt = (size_t)P->nthreads;
    P->nsets = P->shared ? 1 : P->ncond;
    P->solv = calloc(nt * (size_t)P->nsets, sizeof *P->solv);
    P->params = calloc(nt, sizeof *P->params);
    if (!P->solv || !P->params) return snprintf(err, n, "out of memory"), -1;
    for (size_t t = 0; t < nt; t++) {
        P->params[t] = malloc(sizeof(double) * (size_t)effects_param_count());
        if (!P->params[t]) return snprintf(err, n, "out of memory for the identification workspaces"), -1;
        for (int k = 0; k < P->nsets; k++) {
            int c0 = P->shared ? 0 : k, nc = P->shared ? P->ncond : 1;
            if (identify_mproblem_set_unsolved(P->conds, c0, c0 + nc)) continue; /* no time history: no solver */
            identify_solver *sv = identify_solver_alloc(&P->rotor, P->conds + c0, nc, P->p, P->effects, err, n);
            if (!sv) return -1;
            P->solv[t * (size_t)P->nsets + (size_t)k] = sv;
        }
    }
    if (P->meas) return identify_mproblem_threads(P->meas, P->nthreads, err, n);
    return coarse_alloc(P, err, n);
}

/* Thread t's solver for the set that starts at condition c0, and the set of condition c. */
static identify_solver *solver_of(const id_problem *P, int t, int c0)
{
    return P->solv[(size_t)t * (size_t)P->nsets + (size_t)(P->shared ? 0 : c0)];
}

/* Thread t's coarse solver for that set, NULL if it has none. */
static identify_solver *coarse_of(const id_problem *P, int t, int c0)
{
    return P->csolv ? P->csolv[(size_t)t * (size_t)P->nsets + (size_t)(P->shared ? 0 : c0)] : NULL;
}

static void problem_free(id_problem *P)
{
    size_t nt = (size_t)P->nthreads;
    for (size_t t = 0; t < nt; t++) {
        for (int k = 0; P->solv && k < P->nsets; k++) identify_solver_free(P->solv[t * (size_t)P->nsets + (size_t)k]);
        if (P->params) free(P->params[t]);
    }
    free(P->solv);
    free(P->params);
    for (size_t k = 0; P->csolv && k < nt * (size_t)P->nsets; k++) identify_solver_free(P->csolv[k]);
    free(P->csolv);
    for (int c = 0; P->cconds && c < P->ncond; c++)
        if (P->ccown[c]) identify_cond_free(&P->cconds[c]);
    free(P->cconds);
    free(P->ccown);
    identify_mproblem_free(P->meas);
    for (int c = 0; P->group && c < P->ncond; c++) free(P->group[c]);
    free(P->group);
    for (int c = 0; c < P->ncond; c++) identify_cond_free(&P->conds[c]);
    free(P->conds);
    free(P->effects);
    free(P->base);
    free(P->search);
    free(P->lo);
    free(P->logscale);
    api_rotor_free(&P->rotor);
}

/* Search coordinate i of x as the parameter's value, and back. */
static double to_param(const id_problem *P, int i, double x) { return P->logscale[i] ? pow(10, x) : x; }

static double to_search(const id_problem *P, int i, double v)
{
    if (!P->logscale[i]) return v;
    double lo = pow(10, P->lo[i]), hi = pow(10, P->hi[i]);
    return log10(v < lo ? lo : v > hi ? hi : v);
}

/* ---- one trial ---- */

/* Error of x on the active conditions [c0, c1) (one set): the full vector
 * from the base and the searched coordinates, the harmonics solved jointly
 * by thread t's solver (unknown-phase records aligned to the nominal model
 * first, then to the solved one); the solved vector into full (may be NULL).
 * Thread t's workspaces only. */
static double trial_error(id_problem *P, int t, int c0, int c1, const double *x, double *full)
{
    double *q = P->params[t];
    memcpy(q, P->base, sizeof(double) * (size_t)effects_param_count());
    for (int i = 0; i < P->nsearch; i++) q[P->search[i]] = to_param(P, i, x[i]);
    identify_solver *sv = P->coarse && coarse_of(P, t, c0) ? coarse_of(P, t, c0) : solver_of(P, t, c0);
    /* the solved harmonics into q; a set without time histories has no solver (its pressure part is 0) */
    double e = sv ? identify_solver_error(sv, q, P->effects, 1, 1, q) : 0;
    if (P->meas && isfinite(e)) e = identify_mproblem_error(P->meas, t, c0, c1, sv, q, P->effects);
    if (full) memcpy(full, q, sizeof(double) * (size_t)effects_param_count());
    __atomic_add_fetch(&P->evaluations, 1, __ATOMIC_RELAXED);
    return isfinite(e) ? e : 1e300;
}

/* ---- a generation on the compute pool ---- */

typedef struct {
    id_problem *P;
    int c0, c1;
    const double *x;
    double *err;
} gen_task;

/* Particle i on pool slot `slot` (its solvers and parameter vector). */
static void gen_one(void *arg, int i, int slot)
{
    const gen_task *g = arg;
    const double *xi = g->x + (size_t)i * (size_t)g->P->nsearch;
    g->err[i] = id_aborted(g->P) ? 1e300 : trial_error(g->P, slot, g->c0, g->c1, xi, NULL);
}

static void generation(id_problem *P, int c0, int c1, const double *x, int n, double *err)
{
    gen_task g = {P, c0, c1, x, err};
    api_parallel(P->ctx, n, P->nthreads, gen_one, &g);
}

/* ---- checkpoint: header, finished conditions' parameter vectors, swarm ---- */

typedef struct {
    unsigned magic, version;
    int cond_index, ndone, np, has_swarm;
    long evaluations;
    double elapsed_s;
} ckpt_header;

static void *ckpt_make(const id_problem *P, int cond_index, int ndone, const double *done, const pso_workspace *sw,
                       double elapsed, size_t *len)
{
    int np = effects_param_count();
    size_t ss = sw ? pso_state_size(sw) : 0;
    *len = sizeof(ckpt_header) + sizeof(double) * (size_t)ndone * (size_t)np + ss;
    unsigned char *b = malloc(*len);
    if (!b) return NULL;
    ckpt_header h = {ID_CKPT_MAGIC, 1, cond_index, ndone, np, sw != NULL, P->evaluations, elapsed};
    memcpy(b, &h, sizeof h);
    memcpy(b + sizeof h, done, sizeof(double) * (size_t)ndone * (size_t)np);
    if (sw && pso_save(sw, b + sizeof h + sizeof(double) * (size_t)ndone * (size_t)np, ss)) {
        free(b);
        return NULL;
    }
    return b;
}

/* ---- the fit report of one point ---- */

/* From thread 0's solver after report_eval of condition c's set. */
static json_t *point_report(id_problem *P, int c, double err)
{
    id_cond *C = &P->conds[c];
    const identify_solver *sv = solver_of(P, 0, c);
    int ci = P->shared ? c : 0;
    const double *model = sv ? sv->model + sv->off[ci] : NULL, *meas = sv ? sv->meas + sv->off[ci] : NULL;
    const double *shifts = sv ? sv->shifts + sv->obs_off[ci] : NULL;
    json_t *obs = json_array();
    double floor2 = 0;
    int nfloor = 0;
    for (int o = 0; o < C->nobs; o++) {
        size_t k = (size_t)o * (size_t)C->samples;
        fit_report r;
        fit_observer_report_blades(model + k, meas + k, C->samples, C->period_s, P->blades, P->p, &r);
        json_t *j = json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "label", C->olabel[o], "azimuth_deg",
                              C->az[o], "elevation_deg", C->el[o], "pnorm_pa", r.pnorm, "d_oaspl_db", r.d_oaspl_db,
                              "d_bvispl_db", r.d_bvispl_db, "d_lfspl_db", r.d_lfspl_db, "d_peak_to_peak_pa",
                              r.d_peak_to_peak_pa, "d_dba", r.d_dba, "correlation", r.corr);
        if (C->unknown_phase) json_object_set_new(j, "shift_s", json_real(shifts[o] * C->period_s / C->samples));
        if (C->noise[o] > 0) {
            json_object_set_new(j, "noise_pa", json_real(C->noise[o]));
            floor2 += C->noise[o] * C->noise[o];
            nfloor++;
        }
        json_array_append_new(obs, j);
    }
    json_t *rep = json_pack("{s:s,s:f,s:f,s:o}", "label", C->label, "error", err, "p", P->p, "observers", obs);
    if (nfloor) json_object_set_new(rep, "noise_floor_pa", json_real(sqrt(floor2 / nfloor)));
    return rep;
}

/* The final parameters of the set [c0, c1) with their harmonics into full. */
static double final_eval(id_problem *P, int c0, int c1, const double *x, double *full)
{
    return trial_error(P, 0, c0, c1, x, full);
}

/* The full parameter vector evaluated as it is on condition c's set
 * (thread 0's solver), unknown-phase records aligned: the solver then holds
 * the set's model, aligned records and norms. 0, or -1 on an engine failure. */
static int report_eval(id_problem *P, int c, const double *full)
{
    if (!solver_of(P, 0, c)) return 0; /* no time history */
    return isfinite(identify_solver_error(solver_of(P, 0, c), full, P->effects, 0, 1, NULL)) ? 0 : -1;
}

/* Condition c's error from the last report_eval of its set. */
static double cond_error(const id_problem *P, int c)
{
    const identify_solver *sv = solver_of(P, 0, c);
    if (!sv || P->conds[c].nobs == 0) return 0;
    return fit_combined(sv->norms + sv->obs_off[P->shared ? c : 0], P->conds[c].w, P->conds[c].nobs);
}

typedef struct {
    id_problem *P;
    int c0, c1, t; /* t: the thread whose workspaces the refinement uses */
} nm_ud;

static double nm_f(const double *x, void *ud)
{
    nm_ud *u = ud;
    return id_aborted(u->P) ? 1e300 : trial_error(u->P, u->t, u->c0, u->c1, x, NULL);
}

/* ---- local refinement from several swarm minima, on the pool ----
 * The wake's objective has several basins (seed §3.2.1, Fig. 3.5): the
 * swarm's global best may sit in a slightly worse one than another
 * particle's personal best. Nelder-Mead runs from the ID_REFINE_STARTS best
 * distinct personal bests (distinct: more than ID_REFINE_SEP of the range
 * apart in some coordinate; engine/ident/search.h), one per pool slot at a
 * time, and the best result wins. */
#define ID_REFINE_STARTS 6
#define ID_REFINE_SEP    0.05

typedef struct {
    id_problem *P;
    search_multistart *ms;
    int c0, c1, max_iter;
} refine_task;

static void refine_one(void *arg, int i, int slot)
{
    const refine_task *r = arg;
    if (id_aborted(r->P)) return; /* the start keeps 1e300 */
    nm_ud u = {r->P, r->c0, r->c1, slot};
    search_multistart_run(r->ms, i, nm_f, &u, r->max_iter, 1e-6);
}

/* After a refinement on the coarse problem (P->coarse): the refinement on
 * every observer and sample, from the best coarse result and the next best
 * distinct ones, as many as the job has threads (one round on the pool).
 * best_x / best_e in: the coarse best; out: the full problem's best. */
static void refine_full(id_problem *P, const search_multistart *coarse, int c0, int c1, double *best_x, double *best_e)
{
    P->coarse = 0;
    int ns = search_multistart_starts(coarse), nt = P->nthreads < ns ? P->nthreads : ns;
    char err[128];
    search_multistart *ms =
        search_multistart_alloc(P->nsearch, P->lo, P->hi, ns, nt > 0 ? nt : 1, ID_REFINE_SEP, err, sizeof err);
    *best_e = 1e300;
    if (!ms) { /* out of memory: the coarse best, scored on everything */
        *best_e = trial_error(P, 0, c0, c1, best_x, NULL);
        return;
    }
    for (int i = 0; i < ns; i++)
        search_multistart_offer(ms, search_multistart_start(coarse, i), search_multistart_value(coarse, i));
    int n = search_multistart_set(ms, best_x);
    refine_task r = {P, ms, c0, c1, ID_REFINE_ITER};
    api_parallel(P->ctx, n, P->nthreads, refine_one, &r);
    search_multistart_best(ms, best_x, best_e);
    search_multistart_free(ms);
}

static void refine_multistart(id_problem *P, const pso_workspace *ps, int c0, int c1, double *best_x, double *best_e)
{
    int n = pso_particles(ps);
    char err[128];
    search_multistart *ms =
        search_multistart_alloc(P->nsearch, P->lo, P->hi, n, ID_REFINE_STARTS, ID_REFINE_SEP, err, sizeof err);
    if (!ms) return; /* out of memory: the swarm's best stands */
    for (int i = 0; i < n; i++) {
        double e;
        const double *x = pso_personal_best(ps, i, &e);
        search_multistart_offer(ms, x, e);
    }
    int ns = search_multistart_set(ms, best_x);
    refine_task r = {P, ms, c0, c1, ID_REFINE_ITER};
    api_parallel(P->ctx, ns, P->nthreads, refine_one, &r);
    search_multistart_best(ms, best_x, best_e);
    if (P->coarse && !id_aborted(P)) refine_full(P, ms, c0, c1, best_x, best_e);
    search_multistart_free(ms);
}

/* ---- Pareto front between two observer groups (seed §3.1.2) ----
 * For t = 0 .. 1 the group weights become t (group a) and 1 - t (group b)
 * (observers in neither keep theirs), and a Nelder-Mead search warm-started
 * from the best solution minimises that weighted error; each solution is
 * scored by the two groups' errors under the original weights, and the
 * dominated ones are dropped. The identified point stays the run's own
 * weighting; a query may ask for another trade-off (pareto_t). */
static json_t *pareto_front(id_problem *P, int c0, int c1, const double *best_x)
{
    size_t nw = 0;
    for (int c = c0; c < c1; c++) nw += (size_t)P->conds[c].nobs;
    char err[128];
    search_pareto *sp = search_pareto_alloc(P->pareto_points, P->nsearch, P->lo, P->hi, err, sizeof err);
    double *w0 = malloc(sizeof(double) * nw), *x = malloc(sizeof(double) * (size_t)(P->nsearch + 1));
    double *full = malloc(sizeof(double) * (size_t)effects_param_count());
    unsigned char *group = malloc(nw + 1), *keep = malloc((size_t)P->pareto_points);
    json_t *pts = json_array(), *front = NULL;
    if (!sp || !w0 || !x || !full || !group || !keep || !pts) goto done;
    size_t off = 0; /* the set's observers in the solver's order: w0 and group flat */
    for (int c = c0; c < c1; c++) {
        memcpy(w0 + off, P->conds[c].w, sizeof(double) * (size_t)P->conds[c].nobs);
        memcpy(group + off, P->group[c], (size_t)P->conds[c].nobs);
        off += (size_t)P->conds[c].nobs;
    }
    const identify_solver *sv = solver_of(P, 0, c0);
    if (!sv) goto done; /* no time history: no groups */
    int n = search_pareto_points(sp);
    for (int k = 0; k < n && !id_aborted(P); k++) {
        double t = search_pareto_t(sp, k);
        off = 0;
        for (int c = c0; c < c1; c++) {
            search_pareto_weights(t, P->group[c], w0 + off, (size_t)P->conds[c].nobs, P->conds[c].w);
            off += (size_t)P->conds[c].nobs;
        }
        memcpy(x, best_x, sizeof(double) * (size_t)P->nsearch);
        nm_ud u = {P, c0, c1, 0};
        search_pareto_minimise(sp, k, x, nm_f, &u, ID_REFINE_ITER / 2, 1e-5);
        final_eval(P, c0, c1, x, full); /* solves the harmonics under the t weights */
        off = 0;
        for (int c = c0; c < c1; c++) { /* score under the original weights */
            memcpy(P->conds[c].w, w0 + off, sizeof(double) * (size_t)P->conds[c].nobs);
            off += (size_t)P->conds[c].nobs;
        }
        double ea, eb;
        report_eval(P, c0, full); /* the whole set at once */
        search_pareto_group_errors(sv->norms, w0, group, nw, &ea, &eb);
        search_pareto_tell(sp, k, ea, eb);
        json_array_append_new(
            pts, json_pack("{s:f,s:f,s:f,s:o}", "t", t, "error_a", ea, "error_b", eb, "params", api_params_json(full)));
        if (P->pareto_step) P->pareto_step(P->pareto_ud, k + 1, n);
    }
    /* keep the non-dominated points */
    search_pareto_front(sp, keep);
    front = json_array();
    for (size_t i = 0; front && i < json_array_size(pts); i++)
        if (keep[i]) json_array_append(front, json_array_get(pts, i));
done:
    if (w0) { /* the run's own weights back whatever happened */
        off = 0;
        for (int c = c0; c < c1; c++) {
            memcpy(P->conds[c].w, w0 + off, sizeof(double) * (size_t)P->conds[c].nobs);
            off += (size_t)P->conds[c].nobs;
        }
    }
    json_decref(pts);
    search_pareto_free(sp);
    free(w0);
    free(x);
    free(full);
    free(group);
    free(keep);
    return front;
}

static int pareto_groups(id_problem *P, const json_t *pareto)
{
    P->pareto_points =
        json_object_get(pareto, "points") ? (int)json_integer_value(json_object_get(pareto, "points")) : 11;
    P->group = calloc((size_t)P->ncond, sizeof *P->group);
    if (!P->group) return -1;
    for (int c = 0; c < P->ncond; c++) {
        P->group[c] = calloc((size_t)P->conds[c].nobs, 1);
        if (!P->group[c]) return -1;
        for (int o = 0; o < P->conds[c].nobs; o++) {
            const char *names[2] = {"group_a", "group_b"};
            for (int g = 0; g < 2; g++) {
                size_t i;
                json_t *v;
                json_array_foreach(json_object_get(pareto, names[g]), i,
                                   v) if (json_string_value(v) && !strcmp(json_string_value(v), P->conds[c].olabel[o]))
                    P->group[c][o] = (unsigned char)(g + 1);
            }
        }
    }
    return 0;
}

/* ---- the job ---- */

typedef struct {
    int particles, iterations, stall, refine;
    double tolerance, budget_s;
    unsigned long seed;
} id_swarm;

/* The measurement kinds of the dataset (api/identify_measure.h), and whether
 * a set without time histories searches its harmonics. 0 or -1 with err. */
static int measure_problem(id_problem *P, const json_t *conds, const json_t *rq, char *err, size_t n)
{
    P->meas = identify_mproblem_alloc(&P->rotor, conds, P->conds, P->ncond, rq, err, n);
    if (!P->meas && err[0]) return -1;
    int nsets = P->shared ? 1 : P->ncond;
    for (int k = 0; k < nsets; k++) {
        int c0 = P->shared ? 0 : k, c1 = P->shared ? P->ncond : k + 1;
        for (int c = c0; c < c1; c++) /* every condition must bring something to fit */
            if (P->conds[c].nobs == 0 && !identify_mproblem_cond_any(P->meas, c))
                return snprintf(err, n, "condition %s has no measurement to fit", P->conds[c].label), -1;
        if (!identify_mproblem_set_unsolved(P->conds, c0, c1)) continue;
        P->search_harm |= P->nharm > 0 && !identify_mproblem_hold(P->meas);
    }
    return 0;
}

static int load_problem(api_ctx *ctx, db_conn *c, const json_t *rq, id_problem *P, id_swarm *sw, int64_t *dataset_id,
                        int64_t *rotor_id, char *err, size_t n)
{
    P->ctx = ctx;
    *dataset_id = json_integer_value(json_object_get(rq, "dataset_id"));
    char *doc = NULL;
    if (db_dataset_get(c, *dataset_id, &doc) != DB_OK)
        return snprintf(err, n, "dataset %lld is gone", (long long)*dataset_id), -1;
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    if (!ds) return snprintf(err, n, "dataset %lld is unreadable", (long long)*dataset_id), -1;
    const char *dsn = json_string_value(json_object_get(ds, "name"));
    snprintf(P->dataset_name, sizeof P->dataset_name, "%s", dsn ? dsn : "");
    *rotor_id = 0;
    api_response res = {0};
    int rc = api_rotor_parse(json_object_get(ds, "rotor"), "rotor", &P->rotor, &res);
    api_response_clear(&res);
    if (rc) {
        json_decref(ds);
        return snprintf(err, n, "the dataset's rotor is invalid"), -1;
    }
    P->blades = P->rotor.r.blades;
    int np = effects_param_count();
    P->base = calloc((size_t)np, sizeof(double));
    P->effects = calloc((size_t)effects_count(), 1);
    effects_defaults(P->base, P->effects);
    api_effects_parse(json_object_get(rq, "effects"), "effects", P->effects, &res);
    api_params_parse(json_object_get(rq, "params"), "params", P->base, &res);
    api_response_clear(&res);
    const char *mode = json_string_value(json_object_get(rq, "mode"));
    P->shared = mode && !strcmp(mode, "shared");
    json_t *p = json_object_get(rq, "p");
    P->p = p ? json_number_value(p) : 2.0;
    P->harm0 = EFFECTS_P_T0;
    P->nharm = EFFECTS_NCORE - EFFECTS_P_T0;
    int loading = effects_find("loading");
    if (loading >= 0 && !P->effects[loading]) P->nharm = 0;
    json_t *conds = json_object_get(ds, "conditions");
    /* a campaign's child identifies only its conditions (api/campaign.h) */
    const json_t *pick = json_object_get(json_object_get(rq, "campaign_child"), "conditions");
    if (pick) {
        json_t *sub = json_array();
        size_t i;
        json_t *v;
        json_array_foreach(pick, i, v)
        {
            json_t *cj = json_array_get(conds, (size_t)json_integer_value(v));
            if (!cj) {
                json_decref(sub);
                json_decref(ds);
                return snprintf(err, n, "the campaign's condition %lld is not in the dataset",
                                (long long)json_integer_value(v)),
                       -1;
            }
            json_array_append(sub, cj);
            if (i == 0) P->cond0 = (int)json_integer_value(v);
        }
        json_object_set_new(ds, "conditions", sub);
        conds = sub;
    }
    P->ncond = (int)json_array_size(conds);
    P->conds = calloc((size_t)P->ncond, sizeof *P->conds);
    long samples = json_integer_value(json_object_get(rq, "samples"));
    for (int i = 0; i < P->ncond; i++)
        if (identify_cond_load_any(&P->conds[i], json_array_get(conds, (size_t)i), &P->rotor,
                                   json_object_get(rq, "weights"), (int)samples, err, n)) {
            json_decref(ds);
            return -1;
        }
    if (measure_problem(P, conds, rq, err, n)) {
        json_decref(ds);
        return -1;
    }
    json_decref(ds);
    if (choose_search(P, json_object_get(rq, "search"))) return snprintf(err, n, "out of memory"), -1;
    if (json_object_get(rq, "pareto") && pareto_groups(P, json_object_get(rq, "pareto")))
        return snprintf(err, n, "out of memory"), -1;
    if (P->nharm == 0 && P->nsearch == 0)
        return snprintf(err, n, "nothing to identify: no effect with free parameters is on"), -1;
    json_t *s = json_object_get(rq, "swarm");
    sw->particles = (int)json_integer_value(json_object_get(s, "particles"));
    sw->iterations = json_object_get(s, "iterations") ? (int)json_integer_value(json_object_get(s, "iterations"))
                                                      : IDENTIFY_DEFAULT_ITERATIONS;
    sw->stall =
        json_object_get(s, "stall_generations") ? (int)json_integer_value(json_object_get(s, "stall_generations")) : 25;
    sw->tolerance = json_object_get(s, "tolerance") ? json_number_value(json_object_get(s, "tolerance")) : 1e-4;
    sw->budget_s = json_number_value(json_object_get(s, "time_budget_s"));
    sw->refine = !json_is_false(json_object_get(s, "refine"));
    sw->seed = (unsigned long)json_integer_value(json_object_get(rq, "seed"));
    if (!json_object_get(rq, "seed")) sw->seed = 1;
    if (sw->particles <= 0 && P->nsearch > 0) sw->particles = pso_default_particles(P->nsearch);
    return 0;
}

/* A running job that computes: not a campaign's parent, which waits for its
 * children (DB_CAMPAIGN_OWNER holds its lease) and takes no thread. */
static int computing_cb(const db_job_row *j, void *ud)
{
    *(int *)ud += !j->lease_owner || strcmp(j->lease_owner, DB_CAMPAIGN_OWNER);
    return 0;
}

static int threads_for_job(api_ctx *ctx, db_conn *c)
{
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int budget = ctx->compute_threads > 0 ? ctx->compute_threads : (int)(cores > 0 ? cores : 1);
    int running = 0;
    if (db_job_list(c, "running", 0, 0, computing_cb, &running) != DB_OK) running = db_job_count(c, "running");
    int t = budget / (running > 0 ? running : 1);
    t = t < 1 ? 1 : t > ID_MAX_THREADS ? ID_MAX_THREADS : t;
    return api_parallel_slots(ctx, t); /* no more participants than the compute pool gives a batch */
}

/* One claim of the job as identify_set sees it: the job and its env, the
 * connection for progress writes, the swarm options, the finished sets'
 * vectors (checkpointed with the swarm), and the clocks. */
typedef struct {
    id_problem *P;
    const id_swarm *sw;
    db_conn *c;
    const db_job_row *job;
    api_job_env *env;
    const double *done;   /* [nsets][np]: the parameter vectors of the sets identified */
    double t0;            /* api_now_s() when this claim started */
    double elapsed0;      /* seconds spent by earlier claims (from the checkpoint) */
    api_job_meter *meter; /* progress over every phase (api/job_meter.h) */
    double done_error;    /* the errors of the sets finished in this claim, summed */
    int ci;               /* the set under way (for the Pareto steps) */
} id_run;

/* The phases of one set, in order (api/job_meter.h). */
enum { PH_SWARM, PH_REFINE, PH_PARETO, PH_REPORTS, PH_COUNT };
static const char *const phase_names[PH_COUNT] = {"swarm", "refinement", "pareto", "reports"};

/* Evaluations a Nelder-Mead search from a good start takes in n dimensions
 * before its simplex is below tolerance: about 40 (n + 1) (a run to the
 * iteration limit, about 1.5 evaluations an iteration, is the exception). */
static double nm_evaluations(int n, int max_iter)
{
    double typical = 40.0 * (n + 1), most = 1.5 * max_iter;
    return typical < most ? typical : most;
}

/* Phase budgets in evaluations on one thread: the swarm's generations spread
 * over the job's threads, the refinement's starts likewise, the Pareto
 * points one after another (and the solve of each one's harmonics), the
 * reports one evaluation per condition. */
static void meter_init(api_job_meter *m, const id_problem *P, const id_swarm *sw, int nsets)
{
    double th = P->nthreads > 0 ? P->nthreads : 1;
    double b[PH_COUNT] = {0};
    if (P->nsearch > 0) {
        double par = sw->particles < th ? sw->particles : th;
        b[PH_SWARM] = (double)sw->particles * sw->iterations / (par > 0 ? par : 1);
        double starts = ID_REFINE_STARTS < th ? 1 : ID_REFINE_STARTS / th;
        b[PH_REFINE] = sw->refine ? starts * nm_evaluations(P->nsearch, ID_REFINE_ITER) : 0;
        b[PH_PARETO] = P->group ? P->pareto_points * (nm_evaluations(P->nsearch, ID_REFINE_ITER / 2) + 2) : 0;
    } else {
        b[PH_SWARM] = 1; /* one linear solve */
    }
    b[PH_REPORTS] = (double)P->ncond / nsets + 1;
    api_job_meter_init(m, nsets, PH_COUNT, phase_names, b);
}

/* A progress write at a phase boundary (or a Pareto step) of set ci: the
 * phase, the fraction over all phases, the error so far (finished sets plus
 * this set's best), no new checkpoint. step orders the write after the
 * set's generations (the event ids of /jobs/{id}/events increase). */
static int phase_write(const id_run *R, int ci, int phase, double frac, int step, double best)
{
    const id_problem *P = R->P;
    api_job_meter_at(R->meter, ci, phase, frac);
    double now = api_now_s(), elapsed = R->elapsed0 + now - R->t0, eta = api_job_meter_eta(R->meter, now);
    int nsets = P->shared ? 1 : P->ncond;
    json_t *pj =
        json_pack("{s:s,s:i,s:i,s:s,s:f,s:s,s:f,s:i}", "phase", api_job_meter_phase(R->meter), "condition_index", ci,
                  "conditions", nsets, "condition", P->shared ? "(all, shared)" : P->conds[ci].label, "best_error",
                  best, "error_unit", id_error_unit(P), "elapsed_s", elapsed, "threads", P->nthreads);
    if (pj && eta >= 0) json_object_set_new(pj, "eta_s", json_real(eta));
    char *txt = pj ? json_dumps(pj, JSON_COMPACT) : NULL;
    json_decref(pj);
    int64_t it = (int64_t)ci * 100000 + R->sw->iterations + step;
    if (it > (int64_t)ci * 100000 + 99999) it = (int64_t)ci * 100000 + 99999;
    int rc = api_job_progress(R->c, R->job, R->env, api_job_meter_progress(R->meter), it, P->evaluations,
                              R->done_error + best, txt, NULL, 0);
    free(txt);
    return rc;
}

/* The refinement runs on the pool and writes nothing: its live figures are
 * the monitor's (api_job_live), from the evaluations counter. */
static void live_begin(const id_run *R, int ci)
{
    api_job_live *L = &R->env->live;
    double p0 = api_job_meter_progress(R->meter);
    api_job_meter_at(R->meter, ci, PH_REFINE, 1);
    double p1 = api_job_meter_progress(R->meter);
    api_job_meter_at(R->meter, ci, PH_REFINE, 0);
    atomic_store(&L->e0, R->P->evaluations);
    atomic_store(&L->budget, ID_REFINE_STARTS * nm_evaluations(R->P->nsearch, ID_REFINE_ITER));
    atomic_store(&L->p0, p0);
    atomic_store(&L->p1, p1);
    atomic_store(&L->t0, api_now_s());
    atomic_store(&L->on, 1);
}

typedef struct {
    const id_run *R;
    double best;
} pareto_ud;

static void on_pareto_step(void *ud, int k, int n)
{
    const pareto_ud *u = ud;
    phase_write(u->R, u->R->ci, PH_PARETO, n > 0 ? (double)k / n : 1, 2 + k, u->best);
}

/* Progress and checkpoint after generation gen of set ci (the lease is the
 * monitor's, jobs.c). DB_OK, or the store's refusal (the lease is gone). */
static int progress_write(const id_run *R, int ci, int gen, double best, double elapsed, const pso_workspace *ps)
{
    const id_problem *P = R->P;
    const id_swarm *sw = R->sw;
    int nsets = P->shared ? 1 : P->ncond;
    api_job_meter_at(R->meter, ci, PH_SWARM, sw->iterations ? (double)gen / sw->iterations : 1);
    double frac = api_job_meter_progress(R->meter), eta = api_job_meter_eta(R->meter, api_now_s());
    json_t *pj = json_pack("{s:s,s:i,s:i,s:s,s:i,s:i,s:f,s:s,s:f,s:i}", "phase", "swarm", "condition_index", ci,
                           "conditions", nsets, "condition", P->shared ? "(all, shared)" : P->conds[ci].label,
                           "generation", gen, "generations", sw->iterations, "best_error", best, "error_unit",
                           id_error_unit(P), "elapsed_s", elapsed, "threads", P->nthreads);
    if (pj && eta >= 0) json_object_set_new(pj, "eta_s", json_real(eta));
    char *ps_txt = pj ? json_dumps(pj, JSON_COMPACT) : NULL;
    json_decref(pj);
    size_t len = 0;
    void *ck = ckpt_make(P, ci, P->shared ? 0 : ci, R->done, ps, elapsed, &len);
    /* without its checkpoint (out of memory) the write keeps the last one */
    int rc = api_job_progress(R->c, R->job, R->env, frac, (int64_t)ci * 100000 + gen, P->evaluations,
                              R->done_error + best, ps_txt, ck, ck ? len : 0);
    free(ps_txt);
    free(ck);
    return rc;
}

/* Identifies conditions [c0, c1) (set ci) jointly, from the saved swarm
 * *psp if there is one: API_JOB_DONE with best_x / best_e, API_JOB_FAILED
 * with P->err, or the outcome api_job_should_stop asked for (the last
 * checkpoint stands). */
static api_job_outcome identify_set(const id_run *R, int ci, int c0, int c1, pso_workspace **psp, double *best_x,
                                    double *best_e)
{
    id_problem *P = R->P;
    const id_swarm *sw = R->sw;
    if (P->nsearch == 0) { /* only the linear harmonics: one solve */
        *best_e = trial_error(P, 0, c0, c1, best_x, NULL);
        return API_JOB_DONE;
    }
    pso_workspace *ps = *psp;
    if (!ps) {
        pso_options o;
        pso_options_default(&o);
        o.max_generations = sw->iterations;
        o.stall_generations = sw->stall;
        o.ftol = sw->tolerance;
        ps = pso_alloc(P->nsearch, sw->particles, P->lo, P->hi, sw->seed + (unsigned long)(P->cond0 + c0), &o, P->err,
                       sizeof P->err);
        if (!ps) return API_JOB_FAILED;
        /* measurements beyond time histories: one particle starts at the
         * registry defaults (best_x on entry), a physical start the sparse
         * swarm need not find (ignored if outside the bounds) */
        if (P->meas) pso_place(ps, 0, best_x);
        *psp = ps;
    }
    double *err = malloc(sizeof(double) * (size_t)pso_particles(ps));
    if (!err) return snprintf(P->err, sizeof P->err, "out of memory for the swarm's errors"), API_JOB_FAILED;
    identify_mproblem_coarse(P->meas, 1); /* the swarm on a subset of many level observers */
    /* and on a subset of many long time histories, but only when a refinement on everything follows: the
     * coarse objective ranks the particles differently from the full one (a 9-observer subset sees little of
     * an arc of directions under a flight path), and without the refinement the coarse best is the answer,
     * never corrected on the data it was not chosen on (test_footprint_closed_loop's /process datasets of
     * 52 observers x 512 samples identified by a 6 x 3 swarm without refinement: the coarse swarm of route A
     * kept another particle, a source 15 dBA louder, which route B then radiates: +1.8 / +3.8 dB SEL against
     * +0.65 / +1.01 on everything; route B's own fit was the same either way). A swarm that small gains
     * nothing from the coarse problem anyway. */
    P->coarse = sw->refine && coarse_of(P, 0, c0) != NULL;
    while (!pso_converged(ps)) {
        generation(P, c0, c1, pso_positions(ps), pso_particles(ps), err);
        if (id_aborted(P)) break; /* the generation was cut short: the last checkpoint stands */
        pso_tell(ps, err);
        double be;
        pso_best(ps, &be);
        double elapsed = R->elapsed0 + api_now_s() - R->t0;
        progress_write(R, ci, pso_generation(ps), be, elapsed, ps); /* a refusal sets env->lost */
        if (api_job_should_stop(R->env)) break; /* after the checkpoint: a resume redoes no generation */
        if (sw->budget_s > 0 && elapsed > sw->budget_s) break;
    }
    free(err);
    identify_mproblem_coarse(P->meas, 0); /* refinement and the final point on every observer */
    if (api_job_should_stop(R->env)) return api_job_stop_outcome(R->env);
    const double *bx = pso_best(ps, best_e);
    memcpy(best_x, bx, sizeof(double) * (size_t)P->nsearch);
    if (sw->refine) {
        phase_write(R, ci, PH_REFINE, 0, 1, *best_e); /* the refinement may take far more than the swarm */
        live_begin(R, ci);
        refine_multistart(P, ps, c0, c1, best_x, best_e); /* coarse first, then on everything */
        atomic_store(&R->env->live.on, 0);
        if (id_aborted(P)) return api_job_stop_outcome(R->env);
    }
    P->coarse = 0; /* the final point is scored on everything by final_eval */
    return API_JOB_DONE;
}
static char *json_text(json_t *j)
{
    char *s = json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(12));
    json_decref(j);
    return s;
}

/* Reads the checkpoint of an earlier claim into done, *start, the
 * evaluations, *elapsed0 and the swarm *ps (none if it had none). */
static void ckpt_resume(const db_job_row *job, id_problem *P, int nsets, double *done, int *start, double *elapsed0,
                        pso_workspace **ps)
{
    int np = effects_param_count();
    if (!job->checkpoint || job->checkpoint_len < sizeof(ckpt_header)) return;
    ckpt_header h;
    memcpy(&h, job->checkpoint, sizeof h);
    if (h.magic != ID_CKPT_MAGIC || h.np != np || h.ndone < 0 || h.ndone > nsets) return;
    size_t need = sizeof h + sizeof(double) * (size_t)h.ndone * (size_t)np;
    if (job->checkpoint_len < need) return;
    memcpy(done, (const unsigned char *)job->checkpoint + sizeof h, sizeof(double) * (size_t)h.ndone * (size_t)np);
    *start = h.cond_index;
    P->evaluations = h.evaluations;
    *elapsed0 = h.elapsed_s;
    if (h.has_swarm) {
        char err[256];
        *ps = pso_load((const unsigned char *)job->checkpoint + need, job->checkpoint_len - need, err, sizeof err);
    }
}

/* How condition k's set came by its loading harmonics. */
static json_t *harmonics_json(const id_problem *P, int k)
{
    int c0 = P->shared ? 0 : k, c1 = P->shared ? P->ncond : k + 1;
    if (P->nharm == 0) return json_pack("{s:s}", "mode", "off (the loading effect is off)");
    if (!identify_mproblem_set_unsolved(P->conds, c0, c1))
        return json_pack("{s:s,s:s}", "mode", "solved", "reason",
                         "solved linearly (least squares) from the time histories");
    json_t *se = json_array(), *held = json_array();
    for (int j = P->harm0; j < P->harm0 + P->nharm; j++) {
        int s = 0;
        for (int i = 0; i < P->nsearch; i++) s |= P->search[i] == j;
        json_array_append_new(s ? se : held, json_string(effects_param_get(j)->name));
    }
    return json_pack("{s:s,s:o,s:o,s:s}", "mode", json_array_size(se) ? "searched" : "held", "searched", se, "held",
                     held, "reason",
                     "no time history: levels carry no phase, so the harmonics cannot be solved linearly; the "
                     "searched ones are in the swarm's vector within their bounds, the held ones keep their defaults");
}

/* Identifiability of set [c0, c1) at its optimum x (error e0): the
 * curvature probes (api/identify_measure.h) evaluated as one generation. */
static json_t *identifiability(id_problem *P, int c0, int c1, const double *x, double e0)
{
    int ns = P->nsearch;
    if (ns == 0) return json_object();
    double *pts = malloc(sizeof(double) * (size_t)(2 * ns) * (size_t)ns), *f = malloc(sizeof(double) * 2 * ns);
    const char **names = malloc(sizeof(char *) * (size_t)ns);
    json_t *o = NULL;
    if (pts && f && names) {
        identify_ident_points(ns, x, P->lo, P->hi, pts);
        generation(P, c0, c1, pts, 2 * ns, f);
        long N = identify_mproblem_residuals(P->meas, c0, c1);
        for (int c = c0; c < c1; c++) N += (long)P->conds[c].nobs * P->conds[c].samples;
        /* a mean of squared normalised residuals rises by J0 / N for one sigma; eq. 3.2's norm by F0 / (2 N) */
        double crit = N > 0 ? (P->meas ? e0 / (double)N : e0 / (2.0 * (double)N)) : 0;
        for (int i = 0; i < ns; i++) names[i] = effects_param_get(P->search[i])->name;
        o = identify_ident_json(ns, x, P->lo, P->hi, f, e0, crit, names, P->logscale);
    }
    free(pts);
    free(f);
    free(names);
    return o;
}

/* A campaign child's end: its points, reports and figures into its result
 * (the parent's model is written from them when the last child succeeds). */
static api_job_outcome child_finish(api_job_env *env, db_conn *c, const db_job_row *job, const id_problem *P,
                                    const db_point_row *pts, const json_t *report, const char *res_s, const char *eff,
                                    int64_t dataset_id)
{
    json_t *cp = json_array(), *r = json_loads(res_s, 0, NULL);
    for (int k = 0; cp && k < P->ncond; k++)
        json_array_append_new(cp, json_pack("{s:s,s:f,s:f,s:f,s:f,s:o?,s:o?}", "label", pts[k].label, "mu", pts[k].mu,
                                            "mach_hover", pts[k].mach_hover, "ct", pts[k].ct, "lambda", pts[k].lambda,
                                            "params", json_loads(pts[k].params_json, 0, NULL), "fit",
                                            json_loads(pts[k].fit_json, 0, NULL)));
    if (r && cp) {
        json_object_set_new(r, "campaign_points", cp);
        cp = NULL;
        json_object_set_new(r, "effects", json_loads(eff, 0, NULL));
        static const char *const keep[] = {"searched", "threads", "particles", "p", "plugins", NULL};
        for (int i = 0; keep[i]; i++)
            if (json_object_get(report, keep[i])) json_object_set(r, keep[i], json_object_get(report, keep[i]));
    }
    json_decref(cp);
    char *s = r ? json_dumps(r, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    json_decref(r);
    if (!s) return api_job_fail(env, "out of memory for the campaign child's result");
    int rc = db_job_finish_ids(c, job->id, env->owner, "succeeded", s, NULL, 0, dataset_id);
    free(s);
    if (rc == DB_ECONFLICT) return API_JOB_LOST;
    return rc < 0 ? api_job_fail(env, "cannot store the campaign child's result: %s", db_strerror(rc)) : API_JOB_DONE;
}

/* The model of the identified sets (done) with the job's end, in one
 * transaction: API_JOB_DONE, API_JOB_LOST, or API_JOB_FAILED. */
static api_job_outcome store_model(api_job_env *env, db_conn *c, const db_job_row *job, id_problem *P,
                                   const id_swarm *sw, const json_t *rq, const double *done, int64_t dataset_id)
{
    int np = effects_param_count();
    /* the model: one point per condition (shared: every condition with the same parameters) */
    json_t *reports = json_array();
    db_point_row *pts = calloc((size_t)P->ncond, sizeof *pts);
    if (!reports || !pts) {
        json_decref(reports);
        free(pts);
        return api_job_fail(env, "out of memory for the model's points");
    }
    double total = 0;
    int evaluated = 0, oom = 0;
    const json_t *pareto = json_object_get(rq, "pareto");
    for (int k = 0; k < P->ncond; k++) {
        const double *full = done + (size_t)(P->shared ? 0 : k) * (size_t)np;
        if (!P->shared || k == 0) evaluated = report_eval(P, k, full) == 0; /* shared: one set, once */
        double e = evaluated ? cond_error(P, k) : NAN;
        json_t *rep = point_report(P, k, P->meas && evaluated ? 0 : e); /* measurement problems: J below */
        if (P->meas && evaluated)
            e = identify_mproblem_report(P->meas, k, P->shared, solver_of(P, 0, k), full, P->effects, rep);
        if (rep) json_object_set_new(rep, "harmonics", harmonics_json(P, k));
        if (rep && P->ident && P->ident[P->shared ? 0 : k])
            json_object_set(rep, "identifiability", P->ident[P->shared ? 0 : k]);
        if (rep && P->front && P->front[P->shared ? 0 : k])
            json_object_set_new(rep, "pareto",
                                json_pack("{s:O,s:O,s:O}", "group_a", json_object_get(pareto, "group_a"), "group_b",
                                          json_object_get(pareto, "group_b"), "front", P->front[P->shared ? 0 : k]));
        total += e;
        id_cond *C = &P->conds[k];
        pts[k] = (db_point_row){0,
                                0,
                                C->cond.mu,
                                C->cond.mach_hover,
                                C->cond.ct,
                                C->cond.lambda,
                                C->label,
                                json_text(api_params_json(full)),
                                rep ? json_dumps(rep, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL,
                                0};
        oom |= !rep || !pts[k].params_json || !pts[k].fit_json;
        if (api_inputs_given(&C->cond)) { /* the point remembers its condition's known inputs, exactly (issue 15) */
            json_t *ij = api_inputs_json(&C->cond);
            oom |= !(pts[k].inputs_json = ij ? json_dumps(ij, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL);
            json_decref(ij);
        }
        json_array_append_new(reports, rep);
    }
    json_t *searched = json_array();
    for (int i = 0; i < P->nsearch; i++)
        json_array_append_new(searched, json_string(effects_param_get(P->search[i])->name));
    json_t *report =
        json_pack("{s:f,s:f,s:I,s:o,s:i,s:o,s:i}", "error", total, "p", P->p, "evaluations", (json_int_t)P->evaluations,
                  "searched", searched, "threads", P->nthreads, "conditions", reports, "particles", sw->particles);
    identify_kind_weights kw; /* the weights of the kinds it was fitted with: diagnose's default */
    api_response kres = {0};
    if (report && P->meas && !identify_kind_weights_parse(json_object_get(rq, "kind_weights"), &kw, &kres))
        json_object_set_new(report, "kind_weights",
                            json_pack("{s:f,s:f,s:f,s:f}", "pressure", kw.pressure, "levels", kw.levels,
                                      "section_loads", kw.section_loads, "vortices", kw.vortices));
    api_response_clear(&kres);
    json_t *used = api_plugins_used_json(P->effects); /* the plug-ins (file, version, sha256) it needs */
    if (report && used) json_object_set_new(report, "plugins", used);
    db_model_row m = {0};
    const char *nm = json_string_value(json_object_get(rq, "name"));
    char name[256];
    if (nm)
        snprintf(name, sizeof name, "%s", nm);
    else /* a name that tells models apart: the dataset, the mode, the job and the day */
        snprintf(name, sizeof name, "%.160s (%s, job %lld, %.10s)", P->dataset_name[0] ? P->dataset_name : "dataset",
                 P->shared ? "shared" : "per condition", (long long)job->id, job->created_at ? job->created_at : "");
    m.name = name;
    m.mode = (char *)(P->shared ? "shared" : "per_condition");
    m.dataset_id = dataset_id;
    m.parent_id = json_integer_value(json_object_get(rq, "parent_model_id"));
    char *eff = json_text(api_effects_json(P->effects));
    char *rep = report ? json_dumps(report, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;
    m.effects_json = eff;
    m.report_json = rep;
    m.rotor_id = db_dataset_rotor(c, dataset_id); /* the dataset's rotor row */
    json_t *resj = json_pack("{s:f,s:s,s:I}", "error", total, "error_unit", id_error_unit(P), "evaluations",
                             (json_int_t)P->evaluations);
    if (P->ident) { /* which parameters the data determine, per identified set */
        json_t *ia = json_array();
        for (int k = 0; k < (P->shared ? 1 : P->ncond); k++)
            json_array_append_new(ia, json_pack("{s:s,s:O?}", "set", P->shared ? "(all, shared)" : P->conds[k].label,
                                                "identifiability", P->ident[k]));
        if (report) json_object_set(report, "identifiability", ia);
        if (resj) json_object_set(resj, "identifiability", ia);
        json_decref(ia);
    }
    if (P->meas && report)
        json_object_set_new(report, "objective", json_string("measurement kinds (api/identify_measure.h)"));
    char *res_s = json_text(resj);
    char err[256] = "";
    api_job_outcome out = API_JOB_DONE;
    /* the row's figures end at the result's: its error and every evaluation of every phase */
    char *fin = json_text(json_pack("{s:s,s:f,s:s,s:I}", "phase", "done", "best_error", total, "error_unit",
                                    id_error_unit(P), "evaluations", (json_int_t)P->evaluations));
    if (!oom && isfinite(total))
        api_job_progress(c, job, env, 0.999, (int64_t)((P->shared ? 1 : P->ncond) - 1) * 100000 + 99999, P->evaluations,
                         total, fin, NULL, 0);
    free(fin);
    if (oom || !eff || !rep || !res_s) {
        out = api_job_fail(env, "out of memory for the model");
    } else if (job->parent_id) { /* a campaign's child: its points go to the parent's model (api/campaign.c) */
        out = child_finish(env, c, job, P, pts, report, res_s, eff, dataset_id);
    } else {
        int64_t mid = m.rotor_id > 0 ? db_job_succeed_with_model(c, job->id, env->owner, &m, pts, (size_t)P->ncond,
                                                                 res_s, err, sizeof err)
                                     : DB_ENOTFOUND;
        if (mid == DB_ECONFLICT)
            out = API_JOB_LOST;
        else if (mid < 0)
            out = api_job_fail(env, "%s", err[0] ? err : "cannot store the model");
    }
    free(res_s);
    free(eff);
    free(rep);
    json_decref(report);
    for (int k = 0; k < P->ncond; k++) {
        free(pts[k].params_json);
        free(pts[k].fit_json);
        free(pts[k].inputs_json);
    }
    free(pts);
    return out;
}

api_job_outcome api_identify_run(api_ctx *ctx, db_conn *c, const db_job_row *job, api_job_env *env)
{
    id_problem P = {0};
    P.env = env; /* id_aborted asks it from here on */
    id_swarm sw = {0};
    int64_t dataset_id = 0, rotor_id = 0;
    char err[256] = "";
    json_t *rq = json_loads(job->request_json ? job->request_json : "", 0, NULL);
    int rc = rq ? load_problem(ctx, c, rq, &P, &sw, &dataset_id, &rotor_id, err, sizeof err) : -1;
    if (!rq) snprintf(err, sizeof err, "the job's request is unreadable");
    env->dataset_id = dataset_id; /* linked also when the job fails */
    if (!rc) {
        P.nthreads = threads_for_job(ctx, c);
        rc = solvers_alloc(&P, err, sizeof err);
        /* a plug-in hook that fails: the swarm would score every trial as infinitely bad and lose the
         * message, so the starting point is evaluated once and its hook's message fails the job */
        if (!rc && api_plugins_count() && api_plugins_hook_error(NULL, 0) >= 0 && report_eval(&P, 0, P.base) &&
            api_plugins_hook_error(err, sizeof err))
            rc = -1;
    }
    int np = effects_param_count();
    int nsets = P.shared ? 1 : P.ncond;
    double *done = NULL, *errs = NULL, *x = NULL;
    if (!rc) {
        done = calloc((size_t)nsets * (size_t)np, sizeof(double));
        errs = calloc((size_t)nsets, sizeof(double));
        x = calloc((size_t)(P.nsearch ? P.nsearch : 1), sizeof(double));
        if (!done || !errs || !x) rc = -1, snprintf(err, sizeof err, "out of memory for the identification");
    }
    api_job_outcome out = rc ? api_job_fail(env, "%s", err[0] ? err : "identification failed") : API_JOB_DONE;
    int start = 0;
    double elapsed0 = 0;
    pso_workspace *ps = NULL;
    if (out == API_JOB_DONE) ckpt_resume(job, &P, nsets, done, &start, &elapsed0, &ps);
    api_job_meter meter;
    meter_init(&meter, &P, &sw, nsets);
    api_job_meter_at(&meter, start, PH_SWARM, ps && sw.iterations ? (double)pso_generation(ps) / sw.iterations : 0);
    api_job_meter_claim(&meter, api_now_s());
    id_run R = {&P, &sw, c, job, env, done, api_now_s(), elapsed0, &meter, 0, start};
    pareto_ud pu = {&R, 0};
    P.pareto_step = on_pareto_step;
    P.pareto_ud = &pu;
    env->live.evaluations = &P.evaluations; /* once, before any live phase (api_job_live) */
    for (int ci = start; ci < nsets && out == API_JOB_DONE; ci++) {
        R.ci = ci;
        int c0 = P.shared ? 0 : ci, c1 = P.shared ? P.ncond : ci + 1;
        for (int i = 0; i < P.nsearch; i++) x[i] = to_search(&P, i, P.base[P.search[i]]);
        out = identify_set(&R, ci, c0, c1, &ps, x, &errs[ci]);
        if (out == API_JOB_FAILED) api_job_fail(env, "%s", P.err[0] ? P.err : "identification failed");
        if (out != API_JOB_DONE) break;
        errs[ci] = final_eval(&P, c0, c1, x, done + (size_t)ci * (size_t)np);
        if (!P.ident) P.ident = calloc((size_t)nsets, sizeof *P.ident);
        if (P.ident && !id_aborted(&P)) P.ident[ci] = identifiability(&P, c0, c1, x, errs[ci]);
        if (P.group && !id_aborted(&P)) {
            pu.best = errs[ci];
            phase_write(&R, ci, PH_PARETO, 0, 2, errs[ci]);
            if (!P.front) P.front = calloc((size_t)nsets, sizeof *P.front);
            if (P.front) P.front[ci] = pareto_front(&P, c0, c1, x);
        }
        pso_free(ps);
        ps = NULL;
        /* a front cut short would be stored as if whole: stop instead */
        if (id_aborted(&P)) out = api_job_stop_outcome(env);
        R.done_error += errs[ci];
        if (out == API_JOB_DONE && ci + 1 == nsets) phase_write(&R, ci, PH_REPORTS, 0, 2 + P.pareto_points + 1, 0);
        /* reports of the finished conditions are rebuilt at the end from the stored vectors */
    }
    pso_free(ps);
    if (out == API_JOB_DONE) out = store_model(env, c, job, &P, &sw, rq, done, dataset_id);
    for (int k = 0; P.front && k < nsets; k++) json_decref(P.front[k]);
    free(P.front);
    for (int k = 0; P.ident && k < nsets; k++) json_decref(P.ident[k]);
    free(P.ident);
    free(done);
    free(errs);
    free(x);
    json_decref(rq);
    problem_free(&P);
    return out;
}
