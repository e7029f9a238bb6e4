/*
 * pso.h — particle swarm optimiser (seed §3.2.2, eq. 3.3), ask/tell.
 *
 * The caller owns the loop (GSL multimin's set/iterate/test shape): it reads
 * the points to evaluate with pso_positions(), evaluates them on its own
 * threads, hands the errors back with pso_tell() — which performs exactly one
 * generation and returns — and between generations may record progress,
 * checkpoint (pso_save / pso_load) or stop. The optimiser knows nothing about
 * jobs, threads or the objective.
 *
 * Algorithm (one pso_tell, synchronous swarm):
 *   1. personal bests, then the global best, from the errors just told
 *      (strict improvement; a NaN error counts as +inf);
 *   2. eq. 3.3a with per-component uniform R1, R2 in [0,1):
 *        v <- w v + c1 R1 (x_pb - x) + c2 R2 (x_gb - x),
 *      each component clamped to |v_d| <= vmax_frac (hi_d - lo_d);
 *   3. x <- x + v (the seed's eq. 3.3b prints v^t; the standard update and
 *      Trelea's stability analysis use the new velocity v^{t+1}, as here);
 *   4. bounds by reflection: a component that leaves [lo, hi] is mirrored
 *      back at the wall (then clamped if it would cross the far wall) and
 *      its velocity reversed, so no position is ever outside the box;
 *   5. particle reset (§3.2.2, ref. [45]): when a particle's normalised speed
 *      sqrt(mean_d (v_d / (hi_d - lo_d))^2) falls below reset_speed, it
 *      restarts at a uniformly random point of the box with zero velocity,
 *      keeping its personal best.
 *   Defaults are Trelea's second parameter set (w = 0.6, c1 = c2 = 1.7).
 *
 * Initial swarm: the first `particles` points of the Sobol sequence
 * (gsl_qrng_sobol, dim <= 40, starting at the origin point of the sequence
 * so that any first 2^k points form a (t,k,dim)-net), digitally shifted by a
 * seed-derived 32-bit XOR mask per dimension (a digital shift preserves the
 * net property: the first 2^k points of dim 2 still fill every dyadic
 * elementary cell once). For 40 < dim <= PSO_MAX_DIM the Halton sequence
 * (gsl_qrng_halton, up to 1229 dimensions; niederreiter_2 stops at 12) with a
 * seed-derived Cranley–Patterson rotation (shift modulo 1). Initial
 * velocities are uniform in +-vmax_frac/2 of the range.
 *
 * Randomness: a private xoshiro256** generator seeded through splitmix64 from
 * `seed`, held in the workspace and saved with it: same seed -> the same
 * trajectory; pso_load resumes bit-identically on the same architecture (the
 * checkpoint is native-endian doubles, checked by magic, version and an
 * FNV-1a checksum).
 *
 * Ownership: pso_alloc / pso_load return a workspace the caller frees with
 * pso_free; lo/hi/opt are copied. pso_positions() and pso_best() point into
 * the workspace: valid until the next pso_tell, pso_free. No globals, no I/O;
 * distinct workspaces may be used on distinct threads. The only allocation is
 * in pso_alloc / pso_load (GSL's qrng lives only inside pso_alloc).
 *
 * Errors: pso_alloc / pso_load return NULL and write a one-line reason into
 * err[n]; other int functions return a negative value on bad arguments.
 */
#ifndef FRAME_PSO_H
#define FRAME_PSO_H

#include <stddef.h>

#define PSO_MAX_DIM               1000
#define PSO_MAX_PARTICLES         100000
#define PSO_MIN_DEFAULT_PARTICLES 200 /* the seed's 200 particles (§3.2.2) */

typedef struct {
    double inertia;        /* w (the seed's a), default 0.6 (Trelea) */
    double c1, c2;         /* b1 (personal), b2 (global), default 1.7 (Trelea) */
    double vmax_frac;      /* velocity clamp, fraction of each range, default 0.5 */
    double reset_speed;    /* normalised speed below which a particle restarts,
                              default 1e-7 (finer than any physical
                              resolution; larger values cap the final
                              precision near that fraction of the range);
                              0 disables the reset rule */
    double ftol;           /* relative improvement of the best error that counts
                              as progress, default 1e-9 ... */
    double ftol_abs;       /* ... or absolute, default 0: progress when
                              old - new > ftol |old| + ftol_abs */
    int stall_generations; /* converged after this many generations without
                              progress, default 100; 0 disables */
    int max_generations;   /* converged at this generation count, 0 = no limit (default) */
    double target_error;   /* converged when best error <= this, default -inf */
} pso_options;

/* Why pso_converged says stop. */
enum { PSO_RUNNING = 0, PSO_STALLED = 1, PSO_MAX_GENERATIONS = 2, PSO_TARGET_REACHED = 3 };

typedef struct pso_workspace pso_workspace;

void pso_options_default(pso_options *opt);

/* 10 x dim with a floor of 200 (seed §3.2.2). */
int pso_default_particles(int dim);

/* lo, hi: [dim], finite, lo < hi. particles <= 0 selects pso_default_particles.
 * opt NULL selects the defaults. */
pso_workspace *pso_alloc(int dim, int particles, const double *lo, const double *hi, unsigned long seed,
                         const pso_options *opt, char *err, size_t n);
void pso_free(pso_workspace *ws);

/* [particles x dim] row-major: the points to evaluate now. */
const double *pso_positions(const pso_workspace *ws);
/* Before the first pso_tell: particle i starts at x (inside the bounds)
 * instead of its Sobol point — a known good start (the registry defaults)
 * is then one of the swarm's. ENGINE_OK, or ENGINE_EINVAL (after the first
 * generation, i out of range, x outside the bounds). */
int pso_place(pso_workspace *ws, int i, const double *x);

/* errors: [particles], one per row of pso_positions(). One generation;
 * returns the generation count (>= 1) or a negative value on bad arguments. */
int pso_tell(pso_workspace *ws, const double *errors);

/* Global best position [dim] (the first initial point before any tell) and
 * its error (+inf before any finite error). */
const double *pso_best(const pso_workspace *ws, double *best_error);
/* Personal best of particle i [dim] and its error. */
const double *pso_personal_best(const pso_workspace *ws, int i, double *error);

/* PSO_RUNNING or the reason to stop (see the options). */
int pso_converged(const pso_workspace *ws);

int pso_dim(const pso_workspace *ws);
int pso_particles(const pso_workspace *ws);
int pso_generation(const pso_workspace *ws);   /* pso_tell calls so far */
long pso_evaluations(const pso_workspace *ws); /* errors told so far */
long pso_resets(const pso_workspace *ws);      /* particle resets so far */
int pso_stall(const pso_workspace *ws);        /* generations since last progress */

/* Checkpoint: pso_state_size bytes; pso_save returns 0 or negative if n is too
 * small. pso_load resumes the exact sequence the saved workspace would have. */
size_t pso_state_size(const pso_workspace *ws);
int pso_save(const pso_workspace *ws, void *buf, size_t n);
pso_workspace *pso_load(const void *buf, size_t n, char *err, size_t errn);

#endif
