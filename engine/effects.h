/*
 * effects.h — the one registry of physical effects and their parameters.
 *
 * Read by /effects, identification, diagnostics and the engine itself. The
 * built-in effects are a const table; effects_register() (below) appends in a
 * setup phase only. Reading is thread-safe. The full parameter vector
 * of a model is the concatenation of the core dependent parameters of eq. 2.42
 * (A B C D rr r0 Cv gamma0 gamma1c gamma1s T0 T1c T1s ... D0 D1c D1s ...) and
 * every effect's own parameters, named "effect.param".
 *
 * Ownership: every returned pointer refers to static storage.
 *
 * Adding an effect: write engine/effects/<name>.c defining its parameter
 * table and (if it adds loads) a const effects_hooks, then add one line to
 * the registry table in engine/effects.c. Parameter indices follow: the core
 * parameters first, then each effect's parameters in registry order; the
 * built-in ones are the compile-time constants EFFECTS_P_* below (checked
 * against the table by effects.c), so the engine never looks a name up.
 * Alternatively a program (a test, a plug-in build) may hand a descriptor of
 * its own to effects_register() in a setup phase: while no engine workspace
 * exists (refused with ENGINE_ESTATE otherwise) and before any parameter
 * vector it will pass is sized; it joins the registry after the table
 * (README.md, "Adding a physical effect"). Registration takes a lock and
 * publishes the new entry atomically, so concurrent readers see the registry
 * before or after it, never half of it.
 */
#ifndef FRAME_EFFECTS_H
#define FRAME_EFFECTS_H

#include <stddef.h>

typedef struct {
    const char *name; /* "A", "gamma0", "T1c", "tail_rotor.thrust" */
    const char *unit; /* "" for non-dimensional, else SI unit */
    const char *description;
    double def, lo, hi; /* default and identification bounds */
    int linear;         /* 1: enters the pressure linearly (loading harmonics) */
} effects_param;

/* A known per-condition quantity an effect declares (issue 15, "inputs"):
 * given with the measurement like the governing parameters, never
 * identified (a higher-harmonic pitch input's amplitude and phase, a flap
 * schedule, a second rotor's speed). Named "effect.input" like parameters;
 * it travels in condition.inputs through datasets, /identify, /predict,
 * /timehistory, the estimator and the store. A condition that does not give
 * it takes def. */
typedef struct {
    const char *name; /* "control_inputs.theta2_deg" */
    const char *unit; /* "" for non-dimensional, else SI unit or "deg" */
    const char *description;
    double def, lo, hi; /* default when not given; the range a request may give */
} effects_input;
/* Size limit of the full input vector (built-in and registered effects). */
#define EFFECTS_MAX_INPUTS 32

/* Number of loading harmonics n = 1..EFFECTS_HARMONICS in the core vector
 * (T0 T1c T1s .. T5c T5s, D0 D1c D1s .. D5c D5s: 22 linear parameters). */
#define EFFECTS_HARMONICS 5

/* ---- Hooks: how an effect written as one file under engine/effects/ plugs
 * into the engine. An effect that only switches something inside another
 * effect's model (wake_contraction, core_growth, ...) has no hooks (why
 * each built-in is or is not written on them: the registry, effects.c). */

/* What a hook sees at each evaluation: the condition, non-dimensional. */
typedef struct {
    double mu, mach_hover, ct, lambda;
    double alpha_tpp_rad;         /* tip-path-plane angle of attack used */
    const double *params;         /* [effects_param_count()] */
    const unsigned char *effects; /* [effects_count()] switches */
    int param0;                   /* index of the hook's effect's first parameter in params
                                        (effects_param_first), set per hook */
    const double *inputs;         /* [effects_input_count()]: the condition's inputs, defaults
                                        filled in where the condition gives none */
    int input0;                   /* index of the hook's effect's first input (effects_input_first) */
} effects_context;

/* Section loads a hook adds to the blades (engine-owned buffer, zeroed
 * before the first hook of an evaluation). */
typedef struct {
    int blades, nazimuth, nsections; /* blade b at azimuth psi = 2 pi i / nazimuth */
    const double *r, *chord;         /* [nsections], in R */
    double *dlift;                   /* [blades][nazimuth][nsections]: lift per unit span
                                        over rho (Omega R)^2 R, positive along +z (thrust) */
    double *ddrag;                   /* [blades][nazimuth][nsections]: in-plane force per unit span
                                        opposing the blade's motion, same units (zeroed like dlift) */
    const double *n0_span, *n0_azi;  /* the steady normal load (every blade at its own azimuth):
                                        n0_span[s] * n0_azi[i], same units; the engine gives the
                                        nominal one (T0 = 1 of eq. 2.22, n0_azi = 1), so that the
                                        pressure stays linear in the loading harmonics */
} effects_loads;

/* ---- The geometry and source hooks (issue 15). Every buffer below is
 * engine-owned, sized at engine_workspace_alloc and reused: a hook writes
 * into it in place and allocates nothing. Hooks of one stage run in registry
 * order, each seeing what the earlier ones left (so they compose: a
 * multiplier multiplies, an increment adds). The stages run in the order
 * blade, circulation, wake, core, loads (add_loads), source, once per
 * evaluation, for every effect that is switched on. A hook that fails
 * returns a negative engine_status with err[n] filled: engine_evaluate then
 * fails with that status and message. */

/* Blade stage: what each section of the blade does, against the blade's own
 * azimuth psi_i = 2 pi i / nazimuth (blade k at its psi_i; hub / tip-path-
 * plane frame of engine.h).
 *  - dpitch: section pitch increment, rad, + nose up (leading edge up). The
 *    engine turns it into the lift of thin-aerofoil theory (lift-curve slope
 *    2 pi) at the section's in-plane speed U = r + mu sin psi (Omega R):
 *        dlift = pi c U |U| dpitch        (rho (Omega R)^2 R)
 *    added to the wake-induced loads (radiated as the bvi component, so it
 *    needs bvi on, like add_loads), and into the released tip-vortex strength
 *    as the bound-circulation increment (Kutta-Joukowski, dlift = U dGamma)
 *    of blade 1 at the section of peak nominal bound circulation, by release
 *    azimuth (Omega R^2), added before the circulation stage.
 *  - dz, slope: displacement of the section's reference axis along +z (in
 *    R, + up) and its radial slope dz/dr, the same for every blade at its own
 *    azimuth (the rotor stays b-periodic). The FW-H sources (thickness and
 *    every load) move with dz: position, velocity, acceleration and jerk from
 *    dz(psi) (periodic differences in azimuth); the load's normal tilts by
 *    the slope (n = e3 - slope e_r, to first order). The BVI model sees the
 *    loaded blade on the straight line z = a + b r fitted to dz(r) at each
 *    azimuth (least squares: exact for a rigid blade hinged at the hub) and
 *    the tip vortex released at z = dz at the roll-up radius rr
 *    (extrapolated with the outer slope): every wake node moves with the
 *    release point of its vortex. First order in the displacement: the
 *    radial shortening r (1 - cos beta) is neglected.
 * Zeroed before the first blade hook of an evaluation. */
typedef struct {
    int blades, nazimuth, nsections;
    const double *r, *chord; /* [nsections], in R */
    double mu;               /* advance ratio (for U = r + mu sin psi) */
    double *dpitch;          /* [blades][nazimuth][nsections], rad */
    double *dz;              /* [nazimuth][nsections], in R, + up */
    double *slope;           /* [nazimuth][nsections], dz/dr */
} effects_blade;

/* Circulation stage: the strength of the tip vortex released at azimuth
 * psi_v = 2 pi j / nazimuth (each blade's own, every blade alike) is
 *     Gamma(psi_v) = Gamma0 (gamma0 + gamma1c cos psi_v + gamma1s sin psi_v) mul[j] + add[j]
 * (eq. 2.37, Gamma0 = 2 pi C_T / b, all in Omega R^2). mul starts at 1, add
 * at 0 (plus the blade stage's bound-circulation increment). Extra trailed
 * vortices (a second, counter-rotating tip vortex under negative tip loading,
 * a root vortex): up to EFFECTS_MAX_EXTRA_VORTICES, each following the
 * prescribed wake of the tip vortex at release radius release_r (its radius
 * scaled by release_r / rr with the contraction), with strength
 * ratio x Gamma(psi_v) (the sign of ratio is the vortex's sense: -1 counter-
 * rotating) and a constant core radius core_r (in R, > 0). nextra starts at 0. */
#define EFFECTS_MAX_EXTRA_VORTICES 4
typedef struct {
    double ratio;     /* strength over the tip vortex's Gamma(psi_v), signed */
    double release_r; /* release radius, in R (0 < r <= 1.5) */
    double core_r;    /* core radius, in R (> 0) */
} effects_vortex;
typedef struct {
    int blades, nazimuth;
    double gamma_nominal; /* Gamma0 = 2 pi C_T / b, Omega R^2 */
    double *mul, *add;    /* [nazimuth] */
    int nextra;
    effects_vortex extra[EFFECTS_MAX_EXTRA_VORTICES];
} effects_circulation;

/* Wake stage: displacement (hub frame, in R) added to the prescribed-wake
 * position (eqs. 2.29-2.30) of the node of age age[k] (rad) of the vortex
 * released at psi_v = 2 pi j / nazimuth, element [k * nazimuth + j]; every
 * blade's vortex alike; extra vortices move with it. Zeroed first. */
typedef struct {
    int blades, nazimuth, nages;
    const double *age;    /* [nages], rad, increasing from 0 */
    double *dx, *dy, *dz; /* [nages][nazimuth] */
} effects_wake;

/* Core stage: the core radius (in R) of the wake segment k between nodes k
 * and k + 1, at its mid age age[k] (rad): filled with the model's value
 * (r0, or eq. 2.36 with core_growth) before the first core hook, which may
 * overwrite it (values <= 0 are floored at VORTEX_RC_MIN). */
typedef struct {
    int nsegments;
    const double *age; /* [nsegments], rad */
    double *rc;        /* [nsegments], in R */
} effects_core;

/* Source stage: one extra compact FW-H source rotor (a second rotor), in the
 * main rotor's units: lengths in R, rate over Omega, loads per unit span in
 * rho (Omega R)^2 R (normal along the source's own axis e3 = e1 x e2, +
 * thrust; in-plane opposing the blade's motion). Blade k of the source is at
 * phase + 2 pi k / blades + rate t (t in 1/Omega, blade 1 of the main rotor
 * at psi = t). Radiated compactly (thickness from area, steady loads) into
 * the tail_rotor component (its component_pa is then non-NULL). The hook
 * sets active = 1 to add it (a zeroed struct: no source). */
#define EFFECTS_SOURCE_MAX_SECTIONS 64
typedef struct {
    int active;
    int blades;    /* 1..12 */
    int nsections; /* 1..EFFECTS_SOURCE_MAX_SECTIONS */
    double r[EFFECTS_SOURCE_MAX_SECTIONS], dr[EFFECTS_SOURCE_MAX_SECTIONS];
    double area[EFFECTS_SOURCE_MAX_SECTIONS];    /* cross-section area, R^2 */
    double normal[EFFECTS_SOURCE_MAX_SECTIONS];  /* steady normal load per span */
    double inplane[EFFECTS_SOURCE_MAX_SECTIONS]; /* steady in-plane load per span */
    double hub[3], e1[3], e2[3];                 /* hub (R) and in-plane unit axes, hub frame */
    double rate, phase;                          /* Omega_source / Omega (> 0), rad */
    /* the main rotor's load strips, for a source that copies them (read-only) */
    int main_blades, main_nsections;
    const double *main_r, *main_dr, *main_area;
} effects_source;

typedef struct {
    /* Per-workspace state, allocated by engine_workspace_alloc into *state:
     * an engine_status; on failure err[n] filled (an allocation failure's
     * message starts with "out of memory", engine.h). */
    int (*alloc)(void **state, int blades, int nsections, const double *r, const double *chord, int nazimuth,
                 int wake_revolutions, char *err, size_t n);
    void (*free)(void *state);
    /* Add this effect's loads; 0 on success, negative with err[n] filled. Allocation-free. */
    int (*add_loads)(void *state, const effects_context *ctx, effects_loads *loads, char *err, size_t n);
    /* The geometry and source stages (above); any may be NULL. Allocation-free. */
    int (*blade)(void *state, const effects_context *ctx, effects_blade *b, char *err, size_t n);
    int (*circulation)(void *state, const effects_context *ctx, effects_circulation *c, char *err, size_t n);
    int (*wake)(void *state, const effects_context *ctx, effects_wake *w, char *err, size_t n);
    int (*core)(void *state, const effects_context *ctx, effects_core *c, char *err, size_t n);
    int (*source)(void *state, const effects_context *ctx, effects_source *s, char *err, size_t n);
} effects_hooks;

typedef struct {
    const char *name; /* "thickness", "loading", "bvi", ... */
    const char *description;
    const char *signature;       /* the signature it leaves in data, in words */
    const char *components;      /* comma-separated engine component names it touches */
    int default_on;              /* on in a model that does not say */
    int requires;                /* index of an effect this one needs, or -1 */
    const effects_param *params; /* this effect's own parameters ("effect.param") */
    int nparams;
    const effects_hooks *hooks;  /* NULL: handled inside the engine or a switch only */
    const effects_input *inputs; /* known per-condition inputs it reads (may be NULL) */
    int ninputs;
    int no_screen; /* 1: diagnose (engine/ident/screen.h) does not screen it as a candidate: an effect with
                      many free parameters (blade_motion) would absorb the residual of the others; it is
                      switched on by name. 0 (a zeroed descriptor): screened */
} effects_effect;

/* Built-in effects, in registry order (further effects follow them). */
enum {
    EFFECTS_THICKNESS = 0,
    EFFECTS_LOADING,
    EFFECTS_BVI,
    EFFECTS_WAKE_CONTRACTION,
    EFFECTS_CORE_GROWTH,
    EFFECTS_UNSTEADY_AERO,
    EFFECTS_COMPRESSIBILITY,
    EFFECTS_TAIL_ROTOR,
    EFFECTS_GROUND_REFLECTION,
    EFFECTS_BLADE_MOTION,   /* engine/effects/blade_motion.c (blade hook) */
    EFFECTS_CONTROL_INPUTS, /* engine/effects/control_inputs.c (blade hook, inputs) */
    EFFECTS_NBUILTIN
};

/* Indices of the core parameters (eq. 2.42) in the full vector. */
enum {
    EFFECTS_P_A = 0,
    EFFECTS_P_B,
    EFFECTS_P_C,
    EFFECTS_P_D,
    EFFECTS_P_RR,
    EFFECTS_P_R0,
    EFFECTS_P_CV,
    EFFECTS_P_GAMMA0,
    EFFECTS_P_GAMMA1C,
    EFFECTS_P_GAMMA1S,
    EFFECTS_P_T0,                                            /* T0, then T1c T1s ... */
    EFFECTS_P_D0 = EFFECTS_P_T0 + 1 + 2 * EFFECTS_HARMONICS, /* D0, then D1c D1s ... */
    EFFECTS_NCORE = EFFECTS_P_D0 + 1 + 2 * EFFECTS_HARMONICS
};
/* Indices of the built-in effects' own parameters: they follow the core
 * parameters (tail_rotor, ground_reflection, blade_motion and control_inputs
 * are the built-in effects with parameters, the last four of the table).
 * Registered effects' parameters follow from EFFECTS_NBUILTIN_PARAMS. */
#define EFFECTS_BLADE_MOTION_NPARAMS   13 /* hinge_offset precone_deg beta0_deg beta1c_deg .. beta5s_deg */
#define EFFECTS_BLADE_MOTION_NINPUTS   12 /* measured z0 z1c .. z5s (tip flap, % R) */
#define EFFECTS_CONTROL_INPUTS_NPARAMS 5  /* gain2 .. gain6 */
#define EFFECTS_CONTROL_INPUTS_NINPUTS 10 /* theta2_deg phi2_deg .. theta6_deg phi6_deg */
enum {
    EFFECTS_P_TAIL_THRUST = EFFECTS_NCORE, /* tail_rotor.thrust_ratio */
    EFFECTS_P_TAIL_DRAG,                   /* tail_rotor.drag_ratio */
    EFFECTS_P_TAIL_PHASE,                  /* tail_rotor.phase_deg */
    EFFECTS_P_GROUND_HEIGHT,               /* ground_reflection.height_m */
    EFFECTS_P_BLADE_MOTION,                /* blade_motion.hinge_offset, then the others */
    EFFECTS_P_CONTROL_GAIN = EFFECTS_P_BLADE_MOTION + EFFECTS_BLADE_MOTION_NPARAMS, /* control_inputs.gain2 .. */
    EFFECTS_NBUILTIN_PARAMS = EFFECTS_P_CONTROL_GAIN + EFFECTS_CONTROL_INPUTS_NPARAMS
};
/* Size limit of the full parameter vector (built-in and registered). */
#define EFFECTS_MAX_PARAMS 256
#define EFFECTS_P_TNC(n)   (EFFECTS_P_T0 + 2 * (n)-1)
#define EFFECTS_P_TNS(n)   (EFFECTS_P_T0 + 2 * (n))
#define EFFECTS_P_DNC(n)   (EFFECTS_P_D0 + 2 * (n)-1)
#define EFFECTS_P_DNS(n)   (EFFECTS_P_D0 + 2 * (n))

/* Registers an effect defined outside the table (static storage, owned by
 * the caller for the life of the process). Only in a setup phase: while no
 * engine workspace exists, and before any parameter vector the caller will
 * pass is sized (the parameter count grows by e->nparams). Returns the new
 * effect's index (>= 0), or a negative engine_status (engine.h):
 * ENGINE_EINVAL (NULL, no name, duplicate name, bad parameter table or
 * `requires`), ENGINE_ELIMIT (EFFECTS_MAX_REGISTERED effects or
 * EFFECTS_MAX_PARAMS parameters reached), ENGINE_ESTATE (a workspace exists).
 * Thread-safe. */
#define EFFECTS_MAX_REGISTERED 8
int effects_register(const effects_effect *e);

/* Engine-internal: engine_workspace_alloc / _free count the live workspaces
 * (effects_register refuses while there are any). */
void effects_workspace_acquire(void);
void effects_workspace_release(void);

int effects_count(void);
const effects_effect *effects_get(int i);
int effects_find(const char *name); /* index or -1 */

int effects_param_count(void);
const effects_param *effects_param_get(int i);
int effects_param_index(const char *name); /* index or -1 */
/* Why parameter i's identification bounds are where they are (a sentence,
 * static storage; GET /effects prints it), or NULL (registered effects). */
const char *effects_param_bound_reason(int i);
/* The effect that owns parameter i (-1 for the core parameters of eq. 2.42). */
int effects_param_owner(int i);
/* Index of effect e's first parameter in the full vector, or -1 (e invalid). */
int effects_param_first(int e);

/* The inputs (effects_input) of every effect, in registry order: the full
 * input vector a condition carries (engine_condition.inputs). */
int effects_input_count(void);
const effects_input *effects_input_get(int i);
int effects_input_index(const char *name); /* index or -1 */
int effects_input_owner(int i);            /* owning effect, or -1 (i invalid) */
int effects_input_first(int e);            /* index of effect e's first input, or -1 (e invalid) */
/* Fill inputs[effects_input_count()] from a condition's (given[i] != 0:
 * value[i], else the input's default); value/given may be NULL. */
void effects_inputs_resolve(const double *value, const unsigned char *given, double *inputs);

/* Fill params[effects_param_count()] with defaults, effects[effects_count()]
 * with the default switches. */
void effects_defaults(double *params, unsigned char *effects);

#endif
