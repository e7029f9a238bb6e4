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
 * effect's model (wake_contraction, core_growth, ...) has no hooks. */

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

typedef struct {
    /* Per-workspace state, allocated by engine_workspace_alloc into *state:
     * an engine_status; on failure err[n] filled (an allocation failure's
     * message starts with "out of memory", engine.h). */
    int (*alloc)(void **state, int blades, int nsections, const double *r, const double *chord, int nazimuth,
                 int wake_revolutions, char *err, size_t n);
    void (*free)(void *state);
    /* Add this effect's loads; 0 on success, negative with err[n] filled. Allocation-free. */
    int (*add_loads)(void *state, const effects_context *ctx, effects_loads *loads, char *err, size_t n);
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
 * parameters (tail_rotor and ground_reflection are the only built-in effects
 * with parameters, the last two of the table). Registered effects' parameters
 * follow from EFFECTS_NBUILTIN_PARAMS. */
enum {
    EFFECTS_P_TAIL_THRUST = EFFECTS_NCORE, /* tail_rotor.thrust_ratio */
    EFFECTS_P_TAIL_DRAG,                   /* tail_rotor.drag_ratio */
    EFFECTS_P_TAIL_PHASE,                  /* tail_rotor.phase_deg */
    EFFECTS_P_GROUND_HEIGHT,               /* ground_reflection.height_m */
    EFFECTS_NBUILTIN_PARAMS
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
