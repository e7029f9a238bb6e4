/*
 * bvi.h — wake-induced (blade-vortex interaction) section loads.
 *
 * The trailed tip vortex of every blade follows the Beddoes prescribed wake
 * (wake.h, seed eqs. 2.23-2.31), discretised in straight segments with a
 * Vatistas n = 2 viscous core (vortex.h, eqs. 2.32-2.38). At every blade
 * section and azimuth the z velocity it induces (hub / TPP frame, +z up) is
 * summed over all segments of all blades' wakes (Biot-Savart), turned into an
 * angle-of-attack change and a lift per unit span:
 *
 *   dalpha = w / U_T,  U_T = r + mu sin(psi)                (Omega R units)
 *   dalpha_e = indicial response of dalpha (indicial.h)     (unsteady_aero)
 *   dL = 1/2 U_T^2 c a dalpha_e,  a = 2 pi                  (/beta if compressibility,
 *         beta = sqrt(1 - M^2), M = M_H |r + mu sin psi|, M capped at BVI_MACH_CAP)
 *
 * Non-dimensional throughout: lengths in R, velocities in Omega R, time in
 * 1/Omega, circulation in Omega R^2. dL is the lift per unit span divided by
 * rho (Omega R)^2 R, positive along +z (thrust direction); multiply by
 * rho (Omega R)^2 R to get N/m. An upwash (w > 0) raises the lift.
 *
 * Azimuth / blade convention: at time index j (0 <= j < nazi) blade 0 is at
 * psi_j = 2 pi j / nazi, blade k at psi_j + 2 pi k / blades (psi = 0 aft,
 * counter-clockwise seen from above; CONTRACT.md hub frame). The lift of blade
 * k at time index j is dL[(k * nazi + j) * nsec + i] for section i.
 *
 * Reversed flow: |U_T| is floored at BVI_UT_MIN in the division, so dL stays
 * bounded (it goes smoothly to 0 with U_T); reduced time uses |U_T|.
 * The blade's own near wake (its tip vortex younger than the near-wake age,
 * default BVI_NEAR_WAKE_DEG) is excluded: its steady downwash belongs to the
 * lower-harmonic loading model, and the vortex starting on the blade tip
 * would otherwise dominate the outboard sections.
 *
 * The whole chain is linear in the vortex strength: for a fixed geometry dL
 * is linear in (gamma0, gamma1c, gamma1s) and in C_T through Gamma0.
 *
 * Ownership: bvi_alloc copies r[] and chord[]; the caller owns the workspace
 * and releases it with bvi_free. bvi_section_loads and bvi_tip_vortex
 * allocate nothing; one workspace per thread (they write scratch in it).
 * Errors: 0 on success, negative on failure with a one-line message in err[n]
 * (err may be NULL).
 */
#ifndef FRAME_BVI_H
#define FRAME_BVI_H

#include <stddef.h>

#include "engine/effects.h"
#include "engine/wake.h"

#define BVI_MAX_BLADES        12
#define BVI_MAX_SECTIONS      256
#define BVI_MAX_AZIMUTHS      8192
#define BVI_MAX_WAKE_REVS     16
#define BVI_DEFAULT_WAKE_REVS 4
#define BVI_DEFAULT_STEP_DEG  5.0   /* wake segment length in wake age */
#define BVI_NEAR_WAKE_DEG     30.0  /* own-blade near wake left out */
#define BVI_UT_MIN            0.02  /* floor of |U_T| in dalpha = w/U_T */
#define BVI_MACH_CAP          0.95  /* Prandtl-Glauert Mach number cap */
#define BVI_MAX_FINE          1024  /* fine spanwise points near the vortices */
#define BVI_FINE_KAPPA        0.5   /* fine spacing over the interaction core radius */
#define BVI_FINE_RC_MIN       0.002 /* floor of that core radius, in R */
#define BVI_NEAR_CORES        4.0   /* near segments: within this many fine spacings (x refine) */
#define BVI_NEAR_MIN \
    1.5 /* ... and at least this many widest strips (3 / 1 fail
                                         test_engine's azimuth resolution: a segment switching
                                         between the two evaluations must be far enough) */

typedef struct {
    double mu;                       /* advance ratio */
    double mach_hover;               /* M_H = Omega R / a0 (compressibility only) */
    double ct;                       /* thrust coefficient (vortex strength, inflow) */
    double lambda;                   /* mean inflow ratio, + down (informative: the wake uses
                           lambda_i0 of eq. 2.25 from mu, alpha_tpp, ct) */
    double alpha_tpp;                /* tip-path-plane angle of attack, rad, + nose up (aft tilt) */
    double A, B, C;                  /* inflow distribution, eq. 2.28 */
    double D;                        /* wake contraction, eq. 2.31 */
    double rr;                       /* tip-vortex roll-up radius, in R */
    double r0;                       /* initial core radius, in R */
    double Cv;                       /* core growth constant, eq. 2.36 (phi in rad) */
    double gamma0, gamma1c, gamma1s; /* vortex strength harmonics, eq. 2.37 */
    int wake_contraction;            /* 0: r_v = rr */
    int core_growth;                 /* 0: r_c = r0 */
    int unsteady_aero;               /* 0: quasi-steady */
    int compressibility;             /* 0: incompressible lift slope 2 pi */
} bvi_input;

/* The prescribed wake's parameters (wake.h) of an input: its advance ratio,
 * thrust, tip-path-plane angle, A B C D, rr and the contraction switch. */
wake_params bvi_wake_params(const bvi_input *in);

typedef struct bvi_workspace bvi_workspace;

/* blades 1..BVI_MAX_BLADES; nsec sections at radii r[] (in R, 0 < r <= 1.5)
 * with chords chord[] (in R, > 0); nazi azimuth steps per revolution
 * (8..BVI_MAX_AZIMUTHS); wake_revs revolutions of trailed wake (<= 0: the
 * default BVI_DEFAULT_WAKE_REVS). nazi a multiple of blades is fastest. */
bvi_workspace *bvi_alloc(int blades, int nsec, const double *r, const double *chord, int nazi, int wake_revs, char *err,
                         size_t n);
void bvi_free(bvi_workspace *ws);

/* Wake segment length in degrees of wake age (rounded to a whole number of
 * azimuth steps, at least one) and the own-blade near-wake age left out
 * (degrees, >= 0). Allocation-free. */
int bvi_set_wake_step(bvi_workspace *ws, double step_deg, char *err, size_t n);
int bvi_set_near_wake(bvi_workspace *ws, double near_deg, char *err, size_t n);

/* Spanwise refinement (issue 16, item 3): the wake segments that pass near
 * the blade line are evaluated at fine points (spacing BVI_FINE_KAPPA x the
 * core radius at wake age 2 pi / b, over factor) and the strip takes their
 * mean; the others at the strip radii. factor 0 off (the strip radii only:
 * the default of a bare workspace, whose velocities are point values, and of
 * the engine), 1 the refined model, 4 a four times finer reference. Strip edges: midpoints
 * between the radii, the ends half a spacing out. Allocation-free. */
int bvi_set_span_refinement(bvi_workspace *ws, double factor, char *err, size_t n);

/* The indicial response of unsteady_aero: INDICIAL_WAGNER (the seed's
 * eqs. 2.39-2.41, default) or INDICIAL_KUSSNER (the gust response of a
 * convecting vortex, indicial.h). Allocation-free. */
int bvi_set_indicial(bvi_workspace *ws, int model, char *err, size_t n);

/* Coarsening of the older wake (default on): the segment length doubles for
 * ages in the second revolution and is four times the step beyond. */
int bvi_set_wake_coarsening(bvi_workspace *ws, int on, char *err, size_t n);

/* dL[blades * nazi * nsec] (layout above). */
int bvi_section_loads(bvi_workspace *ws, const bvi_input *in, double *dL, char *err, size_t n);

/* The wake-induced z velocity (Omega R, + up) of the last successful
 * bvi_section_loads, same layout as dL; valid until the next call or free. */
const double *bvi_last_velocity(const bvi_workspace *ws);

/* Nodes per blade of the trailed tip vortex (wake_revs * 360 / step + 1
 * without coarsening). */
int bvi_wake_nodes(const bvi_workspace *ws);

/* Tip-vortex geometry for display at the instant blade 0 is at psi1 (rad):
 * for blade k and node m (wake age age[m], rad), position in the hub frame
 * (in R) x/y/z[k * nodes + m] and core radius rc[k * nodes + m] (in R);
 * age may be NULL. Arrays hold blades * bvi_wake_nodes(ws) values. */
int bvi_tip_vortex(const bvi_workspace *ws, const bvi_input *in, double psi1, double *x, double *y, double *z,
                   double *rc, double *age, char *err, size_t n);

/* Tables of the effect hooks (effects.h: blade, circulation, wake, core
 * stages) on this workspace's grid: release / loaded-blade azimuth
 * psi_j = 2 pi j / nazi, wake node k (age bvi_node_age), segment k (k to
 * k + 1). Borrowed (the caller keeps them alive and unchanged while set);
 * any pointer NULL = the model's own value; NULL tables = none at all (the
 * default, and the speed of the model without hooks).
 *   gmul, gadd [nazi]: Gamma(psi_v) = Gamma_model(psi_v) gmul + gadd
 *   wdx, wdy, wdz [nodes][nazi]: node displacement, hub frame, in R
 *   rc [nodes - 1]: segment core radius, in R (replaces eq. 2.36)
 *   ztip [nazi]: z of the release point of the vortex released at psi_j
 *   za, zb [nazi]: the loaded blade's sections at z = za + zb r at psi_j
 *   extra [nextra]: further trailed vortices (effects_vortex) */
typedef struct {
    const double *gmul, *gadd;
    const double *wdx, *wdy, *wdz;
    const double *rc;
    const double *ztip;
    const double *za, *zb;
    int nextra;
    const effects_vortex *extra;
} bvi_tables;
/* Sets (t != NULL, copied; its arrays borrowed) or clears (NULL) the tables:
 * ENGINE_EINVAL for nextra out of 0..EFFECTS_MAX_EXTRA_VORTICES or a bad
 * extra vortex. Allocation-free. */
int bvi_set_tables(bvi_workspace *ws, const bvi_tables *t, char *err, size_t n);
/* The workspace's azimuth steps, and the age (rad) of wake node k / the mid
 * age of segment k (k < bvi_wake_nodes, < bvi_wake_nodes - 1). */
int bvi_azimuths(const bvi_workspace *ws);
double bvi_node_age(const bvi_workspace *ws, int k);
double bvi_segment_age(const bvi_workspace *ws, int k);
/* The segment cores the model gives (r0 or eq. 2.36) for an input, into
 * rc[bvi_wake_nodes - 1]. */
void bvi_model_cores(const bvi_workspace *ws, const bvi_input *in, double *rc);

/* The bvi effect's hooks (engine/effects/bvi_effect.c): its per-workspace
 * state's BVI workspace, and the bvi_input of an evaluation context
 * (effects.h; wake parameters from the core vector, sub-effect switches from
 * the flags). */
bvi_workspace *bvi_effect_workspace(void *hook_state);
void bvi_effect_input(const effects_context *ctx, bvi_input *in);

#endif
