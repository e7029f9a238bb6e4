/*
 * pso.c — particle swarm optimiser (seed §3.2.2, eq. 3.3). See pso.h.
 */
#include "engine/ident/pso.h"
#include "engine/engine.h"
#include "engine/rng.h"

#include <gsl/gsl_qrng.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct pso_workspace {
    int dim, np;
    pso_options opt;
    uint64_t rng[4]; /* xoshiro256** state */
    int gen, stall;
    long evals, resets;
    double gbest_err;
    /* one block: lo[dim] hi[dim] gb[dim] x[np dim] v[np dim] pb[np dim] pberr[np] */
    double *block;
    size_t nblock;
    double *lo, *hi, *gb, *x, *v, *pb, *pberr;
};

/* ---- PRNG: xoshiro256** seeded by splitmix64 (engine/rng.h) ---- */

static uint64_t rng_next(uint64_t s[4]) { return rng_xoshiro256ss(s); }

/* Uniform in [0, 1), 53 bits. */
static double rng_unit(uint64_t s[4]) { return rng_uniform(rng_xoshiro256ss(s), 0.0, 1.0); }

/* ---- options and sizes ---- */

void pso_options_default(pso_options *o)
{
    o->inertia = 0.6;
    o->c1 = 1.7;
    o->c2 = 1.7;
    o->vmax_frac = 0.5;
    o->reset_speed = 1e-7;
    o->ftol = 1e-9;
    o->ftol_abs = 0.0;
    o->stall_generations = 100;
    o->max_generations = 0;
    o->target_error = -INFINITY;
}

int pso_default_particles(int dim)
{
    int n = 10 * dim;
    return n < PSO_MIN_DEFAULT_PARTICLES ? PSO_MIN_DEFAULT_PARTICLES : n;
}

static int options_check(const pso_options *o, char *err, size_t n)
{
    if (!(isfinite(o->inertia) && o->inertia >= 0 && o->inertia < 1))
        return snprintf(err, n, "pso: inertia must be in [0, 1)"), -1;
    if (!(isfinite(o->c1) && o->c1 >= 0 && isfinite(o->c2) && o->c2 >= 0))
        return snprintf(err, n, "pso: c1 and c2 must be finite and >= 0"), -1;
    if (!(isfinite(o->vmax_frac) && o->vmax_frac > 0)) return snprintf(err, n, "pso: vmax_frac must be > 0"), -1;
    if (!(isfinite(o->reset_speed) && o->reset_speed >= 0))
        return snprintf(err, n, "pso: reset_speed must be >= 0"), -1;
    if (!(o->ftol >= 0 && o->ftol_abs >= 0 && o->stall_generations >= 0 && o->max_generations >= 0))
        return snprintf(err, n, "pso: tolerances and generation counts must be >= 0"), -1;
    if (isnan(o->target_error)) return snprintf(err, n, "pso: target_error is NaN"), -1;
    return 0;
}

static pso_workspace *ws_new(int dim, int np, char *err, size_t n)
{
    pso_workspace *ws = calloc(1, sizeof *ws);
    size_t nd = (size_t)dim, nb = 3 * nd + 3 * (size_t)np * nd + (size_t)np;
    if (ws) ws->block = malloc(nb * sizeof(double));
    if (!ws || !ws->block) {
        free(ws);
        snprintf(err, n, "pso: out of memory");
        return NULL;
    }
    ws->dim = dim;
    ws->np = np;
    ws->nblock = nb;
    ws->lo = ws->block;
    ws->hi = ws->lo + nd;
    ws->gb = ws->hi + nd;
    ws->x = ws->gb + nd;
    ws->v = ws->x + (size_t)np * nd;
    ws->pb = ws->v + (size_t)np * nd;
    ws->pberr = ws->pb + (size_t)np * nd;
    return ws;
}

void pso_free(pso_workspace *ws)
{
    if (!ws) return;
    free(ws->block);
    free(ws);
}

/* ---- initial swarm ---- */

/* Sobol (dim <= 40) digitally shifted, or Halton rotated; u in [0,1). The
 * Sobol sequence of GSL starts at index 1; index 0 (the origin) is put first
 * so the first 2^k points form a net. */
static int initial_points(pso_workspace *ws, double *u, char *err, size_t n)
{
    int d = ws->dim, sob = d <= 40;
    gsl_qrng *q = gsl_qrng_alloc(sob ? gsl_qrng_sobol : gsl_qrng_halton, (unsigned)d);
    if (!q) return snprintf(err, n, "pso: cannot allocate the quasi-random generator"), -1;
    uint64_t mask[PSO_MAX_DIM];
    double rot[PSO_MAX_DIM];
    for (int k = 0; k < d; k++) {
        mask[k] = rng_next(ws->rng) >> 32;
        rot[k] = rng_unit(ws->rng);
    }
    for (int i = 0; i < ws->np; i++) {
        double *p = u + (size_t)i * d;
        if (sob && i == 0)
            memset(p, 0, (size_t)d * sizeof *p);
        else if (gsl_qrng_get(q, p) != 0) {
            gsl_qrng_free(q);
            return snprintf(err, n, "pso: quasi-random sequence exhausted"), -1;
        }
        for (int k = 0; k < d; k++) {
            if (sob) {
                uint64_t b = (uint64_t)ldexp(p[k], 32); /* exact: GSL's Sobol has 30 bits */
                p[k] = ldexp((double)((b ^ mask[k]) & 0xffffffffULL), -32);
            } else {
                p[k] += rot[k];
                p[k] -= floor(p[k]);
            }
        }
    }
    gsl_qrng_free(q);
    return 0;
}

static int init_swarm(pso_workspace *ws, char *err, size_t n)
{
    int d = ws->dim;
    if (initial_points(ws, ws->x, err, n) != 0) return -1;
    for (int i = 0; i < ws->np; i++) {
        double *x = ws->x + (size_t)i * d, *v = ws->v + (size_t)i * d;
        for (int k = 0; k < d; k++) {
            double r = ws->hi[k] - ws->lo[k];
            x[k] = fmin(ws->lo[k] + x[k] * r, ws->hi[k]);
            v[k] = (rng_unit(ws->rng) - 0.5) * ws->opt.vmax_frac * r;
        }
        ws->pberr[i] = INFINITY;
    }
    memcpy(ws->pb, ws->x, (size_t)ws->np * d * sizeof(double));
    memcpy(ws->gb, ws->x, (size_t)d * sizeof(double));
    ws->gbest_err = INFINITY;
    return 0;
}

pso_workspace *pso_alloc(int dim, int particles, const double *lo, const double *hi, unsigned long seed,
                         const pso_options *opt, char *err, size_t n)
{
    pso_options o;
    if (opt)
        o = *opt;
    else
        pso_options_default(&o);
    if (dim < 1 || dim > PSO_MAX_DIM) return snprintf(err, n, "pso: dim must be in 1..%d", PSO_MAX_DIM), NULL;
    if (particles <= 0) particles = pso_default_particles(dim);
    if (particles > PSO_MAX_PARTICLES) return snprintf(err, n, "pso: particles must be <= %d", PSO_MAX_PARTICLES), NULL;
    if (!lo || !hi) return snprintf(err, n, "pso: bounds missing"), NULL;
    for (int k = 0; k < dim; k++)
        if (!(isfinite(lo[k]) && isfinite(hi[k]) && lo[k] < hi[k] && isfinite(hi[k] - lo[k])))
            return snprintf(err, n, "pso: bounds of dimension %d must be finite with lo < hi", k), NULL;
    if (options_check(&o, err, n) != 0) return NULL;
    pso_workspace *ws = ws_new(dim, particles, err, n);
    if (!ws) return NULL;
    ws->opt = o;
    uint64_t s = (uint64_t)seed;
    for (int k = 0; k < 4; k++) ws->rng[k] = rng_splitmix64(&s);
    memcpy(ws->lo, lo, (size_t)dim * sizeof *lo);
    memcpy(ws->hi, hi, (size_t)dim * sizeof *hi);
    if (init_swarm(ws, err, n) != 0) {
        pso_free(ws);
        return NULL;
    }
    return ws;
}

/* ---- one generation ---- */

static void update_bests(pso_workspace *ws, const double *errors)
{
    int d = ws->dim, ibest = -1;
    double old = ws->gbest_err, best = old;
    for (int i = 0; i < ws->np; i++) {
        double e = isnan(errors[i]) ? INFINITY : errors[i];
        if (e < ws->pberr[i]) {
            ws->pberr[i] = e;
            memcpy(ws->pb + (size_t)i * d, ws->x + (size_t)i * d, (size_t)d * sizeof(double));
        }
        if (e < best) {
            best = e;
            ibest = i;
        }
    }
    if (ibest >= 0) {
        ws->gbest_err = best;
        memcpy(ws->gb, ws->x + (size_t)ibest * d, (size_t)d * sizeof(double));
    }
    /* progress: old - new > ftol |old| + ftol_abs (any finite best after +inf) */
    if (ibest >= 0 && (isinf(old) || old - best > ws->opt.ftol * fabs(old) + ws->opt.ftol_abs))
        ws->stall = 0;
    else
        ws->stall++;
}

/* Reflect component k of x back into [lo, hi], reversing its velocity. */
static void reflect(double *x, double *v, double lo, double hi)
{
    if (*x < lo) {
        *x = fmin(2 * lo - *x, hi);
        *v = -*v;
    } else if (*x > hi) {
        *x = fmax(2 * hi - *x, lo);
        *v = -*v;
    }
}

static void move_particle(pso_workspace *ws, int i)
{
    const pso_options *o = &ws->opt;
    int d = ws->dim;
    double *x = ws->x + (size_t)i * d, *v = ws->v + (size_t)i * d;
    const double *pb = ws->pb + (size_t)i * d;
    double speed2 = 0;
    for (int k = 0; k < d; k++) {
        double r = ws->hi[k] - ws->lo[k], vmax = o->vmax_frac * r;
        double r1 = rng_unit(ws->rng), r2 = rng_unit(ws->rng);
        double vk = o->inertia * v[k] + o->c1 * r1 * (pb[k] - x[k]) + o->c2 * r2 * (ws->gb[k] - x[k]);
        vk = fmax(-vmax, fmin(vmax, vk));
        x[k] += vk;
        reflect(&x[k], &vk, ws->lo[k], ws->hi[k]);
        v[k] = vk;
        speed2 += (vk / r) * (vk / r);
    }
    if (sqrt(speed2 / d) < o->reset_speed) { /* §3.2.2 particle reset */
        for (int k = 0; k < d; k++) {
            x[k] = fmin(ws->lo[k] + rng_unit(ws->rng) * (ws->hi[k] - ws->lo[k]), ws->hi[k]);
            v[k] = 0;
        }
        ws->resets++;
    }
}

int pso_tell(pso_workspace *ws, const double *errors)
{
    if (!ws || !errors) return -1;
    update_bests(ws, errors);
    for (int i = 0; i < ws->np; i++) move_particle(ws, i);
    ws->evals += ws->np;
    return ++ws->gen;
}

/* ---- queries ---- */

const double *pso_positions(const pso_workspace *ws) { return ws ? ws->x : NULL; }

const double *pso_best(const pso_workspace *ws, double *best_error)
{
    if (!ws) return NULL;
    if (best_error) *best_error = ws->gbest_err;
    return ws->gb;
}

const double *pso_personal_best(const pso_workspace *ws, int i, double *error)
{
    if (!ws || i < 0 || i >= ws->np) return NULL;
    if (error) *error = ws->pberr[i];
    return ws->pb + (size_t)i * ws->dim;
}

int pso_converged(const pso_workspace *ws)
{
    if (!ws) return -1;
    if (ws->gen > 0 && ws->gbest_err <= ws->opt.target_error) return PSO_TARGET_REACHED;
    if (ws->opt.max_generations > 0 && ws->gen >= ws->opt.max_generations) return PSO_MAX_GENERATIONS;
    if (ws->opt.stall_generations > 0 && ws->stall >= ws->opt.stall_generations) return PSO_STALLED;
    return PSO_RUNNING;
}

int pso_dim(const pso_workspace *ws) { return ws ? ws->dim : -1; }
int pso_particles(const pso_workspace *ws) { return ws ? ws->np : -1; }
int pso_generation(const pso_workspace *ws) { return ws ? ws->gen : -1; }
long pso_evaluations(const pso_workspace *ws) { return ws ? ws->evals : -1; }
long pso_resets(const pso_workspace *ws) { return ws ? ws->resets : -1; }
int pso_stall(const pso_workspace *ws) { return ws ? ws->stall : -1; }

/* ---- checkpoint ----
 * Layout (native endianness): magic "FRAMEPSO", u32 version, i32 dim, np,
 * gen, stall, stall_generations, max_generations, i64 evals, resets,
 * u64 rng[4], f64 gbest_err, inertia, c1, c2, vmax_frac, reset_speed, ftol,
 * ftol_abs, target_error, f64 block[nblock], u64 FNV-1a of everything before. */

#define PSO_MAGIC   "FRAMEPSO"
#define PSO_VERSION 1u
#define PSO_NINT    6
#define PSO_NREAL   9
#define PSO_HEADER  (8 + 4 + 4 * PSO_NINT + 8 * 2 + 8 * 4 + 8 * PSO_NREAL)

static size_t state_size(int dim, int np)
{
    return PSO_HEADER + (3 * (size_t)dim + 3 * (size_t)np * dim + (size_t)np) * 8 + 8;
}

size_t pso_state_size(const pso_workspace *ws) { return ws ? state_size(ws->dim, ws->np) : 0; }

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * 0x100000001b3ULL;
    return h;
}

static unsigned char *put(unsigned char *p, const void *src, size_t n)
{
    memcpy(p, src, n);
    return p + n;
}

static const unsigned char *get(const unsigned char *p, void *dst, size_t n)
{
    memcpy(dst, p, n);
    return p + n;
}

int pso_save(const pso_workspace *ws, void *buf, size_t n)
{
    if (!ws || !buf || n < pso_state_size(ws)) return -1;
    const pso_options *o = &ws->opt;
    uint32_t ver = PSO_VERSION;
    int32_t iv[PSO_NINT] = {ws->dim, ws->np, ws->gen, ws->stall, o->stall_generations, o->max_generations};
    int64_t lv[2] = {ws->evals, ws->resets};
    double rv[PSO_NREAL] = {ws->gbest_err,  o->inertia, o->c1,       o->c2,          o->vmax_frac,
                            o->reset_speed, o->ftol,    o->ftol_abs, o->target_error};
    unsigned char *p = buf;
    p = put(p, PSO_MAGIC, 8);
    p = put(p, &ver, 4);
    p = put(p, iv, sizeof iv);
    p = put(p, lv, sizeof lv);
    p = put(p, ws->rng, sizeof ws->rng);
    p = put(p, rv, sizeof rv);
    p = put(p, ws->block, ws->nblock * sizeof(double));
    uint64_t h = fnv1a(buf, (size_t)(p - (unsigned char *)buf));
    put(p, &h, 8);
    return 0;
}

static int load_header(const unsigned char *b, size_t n, int32_t *iv, char *err, size_t errn)
{
    uint32_t ver;
    if (n < PSO_HEADER + 8 || memcmp(b, PSO_MAGIC, 8) != 0) return snprintf(err, errn, "pso: not a PSO checkpoint"), -1;
    memcpy(&ver, b + 8, 4);
    if (ver != PSO_VERSION) return snprintf(err, errn, "pso: checkpoint version %u, expected %u", ver, PSO_VERSION), -1;
    memcpy(iv, b + 12, 4 * PSO_NINT);
    if (iv[0] < 1 || iv[0] > PSO_MAX_DIM || iv[1] < 1 || iv[1] > PSO_MAX_PARTICLES)
        return snprintf(err, errn, "pso: checkpoint has a bad size"), -1;
    if (n != state_size(iv[0], iv[1]))
        return snprintf(err, errn, "pso: checkpoint is %zu bytes, expected %zu", n, state_size(iv[0], iv[1])), -1;
    uint64_t h;
    memcpy(&h, b + n - 8, 8);
    if (h != fnv1a(b, n - 8)) return snprintf(err, errn, "pso: checkpoint checksum mismatch"), -1;
    return 0;
}

pso_workspace *pso_load(const void *buf, size_t n, char *err, size_t errn)
{
    int32_t iv[PSO_NINT];
    if (!buf || load_header(buf, n, iv, err, errn) != 0)
        return buf ? NULL : (snprintf(err, errn, "pso: no checkpoint"), NULL);
    pso_workspace *ws = ws_new(iv[0], iv[1], err, errn);
    if (!ws) return NULL;
    int64_t lv[2];
    double rv[PSO_NREAL];
    const unsigned char *p = (const unsigned char *)buf + 12 + 4 * PSO_NINT;
    p = get(p, lv, sizeof lv);
    p = get(p, ws->rng, sizeof ws->rng);
    p = get(p, rv, sizeof rv);
    get(p, ws->block, ws->nblock * sizeof(double));
    ws->gen = iv[2];
    ws->stall = iv[3];
    ws->evals = (long)lv[0];
    ws->resets = (long)lv[1];
    ws->gbest_err = rv[0];
    pso_options *o = &ws->opt;
    o->stall_generations = iv[4];
    o->max_generations = iv[5];
    o->inertia = rv[1];
    o->c1 = rv[2];
    o->c2 = rv[3];
    o->vmax_frac = rv[4];
    o->reset_speed = rv[5];
    o->ftol = rv[6];
    o->ftol_abs = rv[7];
    o->target_error = rv[8];
    if (options_check(o, err, errn) != 0) {
        pso_free(ws);
        return NULL;
    }
    return ws;
}

int pso_place(pso_workspace *ws, int i, const double *x)
{
    if (!ws || !x || i < 0 || i >= ws->np || ws->gen != 0) return ENGINE_EINVAL;
    for (int d = 0; d < ws->dim; d++)
        if (!(x[d] >= ws->lo[d] && x[d] <= ws->hi[d])) return ENGINE_EINVAL;
    memcpy(ws->x + (size_t)i * ws->dim, x, sizeof(double) * (size_t)ws->dim);
    return ENGINE_OK;
}
