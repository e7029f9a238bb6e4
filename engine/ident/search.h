/*
 * search.h — the local stages of identification's search (seed §3.2): a
 * multistart refinement from the swarm's distinct minima and the Pareto
 * front between two observer groups (§3.1.2).
 *
 * Both follow the ask/tell shape of pso.h: the engine picks the points and
 * keeps the bookkeeping, the caller evaluates (on its own threads, with its
 * own workspaces) and decides when to stop. The engine never starts threads
 * and holds no globals.
 *
 * Multistart. The objective of the wake parameters has several basins (seed
 * §3.2.1, Fig. 3.5): the swarm's global best may sit in a slightly worse one
 * than another particle's personal best.
 *   search_multistart_offer    hand over each candidate (a personal best and its error);
 *   search_multistart_set      the starts: the incumbent x0, then the best candidates
 *                              that are distinct from every start already taken
 *                              (more than sep of the range apart in some coordinate),
 *                              at most max_starts;
 *   search_multistart_run      a bounded Nelder-Mead (fit_refine_nelder_mead) from start i,
 *                              the caller's f; distinct i may run on distinct threads at once;
 *   search_multistart_best     the best of the runs if it beats the incumbent (strictly;
 *                              ties go to the lower start index).
 *
 * Pareto front. For k = 0 .. points-1, t_k = k / (points - 1) weights group
 * a by t and group b by 1 - t (search_pareto_weights; other observers keep
 * their weight); the caller minimises that weighted error
 * (search_pareto_minimise: Nelder-Mead warm-started from the identified
 * point), scores the minimiser by the two groups' errors under the original
 * weights (search_pareto_group_errors) and tells them (search_pareto_tell).
 * search_pareto_front marks the non-dominated points: a point is dominated
 * when another is no worse in both errors and better in one.
 *
 * Ownership: each workspace owns its buffers (search_*_free); lo/hi are
 * copied. Allocation only in the _alloc functions (fit_refine_nelder_mead
 * allocates its GSL simplex per run).
 *
 * Errors: _alloc return NULL with err filled (engine_error: ENGINE_EINVAL,
 * ENGINE_ENOMEM); int functions return an engine status.
 */
#ifndef FRAME_ENGINE_IDENT_SEARCH_H
#define FRAME_ENGINE_IDENT_SEARCH_H

#include <stddef.h>

typedef double (*search_fn)(const double *x, void *ud);

/* ---- multistart ---- */
typedef struct search_multistart search_multistart;

/* dim >= 1 coordinates in [lo, hi]; at most max_cand candidates, at most
 * max_starts starts (>= 1); sep: the distinctness fraction of each range. */
search_multistart *search_multistart_alloc(int dim, const double *lo, const double *hi, int max_cand, int max_starts,
                                           double sep, char *err, size_t n);
void search_multistart_free(search_multistart *ms);
/* Drops the candidates and starts (a new search on the same box). */
void search_multistart_reset(search_multistart *ms);
/* Copies x[dim] with its error fx (ordered by <: give NaN as +inf). ENGINE_ELIMIT past max_cand. */
int search_multistart_offer(search_multistart *ms, const double *x, double fx);
/* Chooses the starts from x0 and the candidates offered; returns their count (>= 1). */
int search_multistart_set(search_multistart *ms, const double *x0);
int search_multistart_starts(const search_multistart *ms);
/* Start i [dim] (after search_multistart_run: its minimiser). */
const double *search_multistart_start(const search_multistart *ms, int i);
/* Nelder-Mead from start i: at most max_iter iterations, simplex size tol
 * (unit coordinates). The result stays with start i (a failed run counts as
 * 1e300). Thread-safe for distinct i. */
int search_multistart_run(search_multistart *ms, int i, search_fn f, void *ud, int max_iter, double tol);
/* The result of start i (1e300 before its run). */
double search_multistart_value(const search_multistart *ms, int i);
/* If a run beat *fx (strictly), copies its minimiser into x[dim] and its
 * value into *fx and returns 1; else 0. */
int search_multistart_best(const search_multistart *ms, double *x, double *fx);

/* ---- Pareto front between two groups ---- */
typedef struct search_pareto search_pareto;

/* points >= 2 weights; dim >= 0 coordinates in [lo, hi] (dim 0: nothing to
 * search, each point is the warm start). */
search_pareto *search_pareto_alloc(int points, int dim, const double *lo, const double *hi, char *err, size_t n);
void search_pareto_free(search_pareto *sp);
int search_pareto_points(const search_pareto *sp);
/* t_k = k / (points - 1). */
double search_pareto_t(const search_pareto *sp, int k);
/* w[i] = t for group[i] == 1, 1 - t for group[i] == 2, w0[i] otherwise. */
void search_pareto_weights(double t, const unsigned char *group, const double *w0, size_t n, double *w);
/* *ea = sum over group 1 of w0[i] norm[i], *eb likewise over group 2 (eq. 3.2 restricted to a group). */
void search_pareto_group_errors(const double *norms, const double *w0, const unsigned char *group, size_t n, double *ea,
                                double *eb);
/* Point k's minimiser into x[dim] (in: the warm start) of the caller's f
 * (which weighs by t_k); at most max_iter iterations, simplex size tol.
 * Returns fit_refine_nelder_mead's code (dim 0: 0, x unchanged). */
int search_pareto_minimise(search_pareto *sp, int k, double *x, search_fn f, void *ud, int max_iter, double tol);
/* The two group errors of point k's minimiser. */
int search_pareto_tell(search_pareto *sp, int k, double ea, double eb);
/* keep[points]: 1 for the non-dominated points told; returns their count. */
int search_pareto_front(const search_pareto *sp, unsigned char *keep);

#endif
