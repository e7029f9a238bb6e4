/*
 * effects.c — the registry of physical effects and of the parameter vector.
 *
 * One const table (Redis command-table style). The full parameter vector is
 * the core parameters of eq. 2.42 followed by every effect's own parameters
 * in registry order. Bounds are wide enough for identification: they bracket
 * the values of the seed's Tables 5.5/5.6 (Bell 206B3 and OLS models) with
 * margin.
 */
#include "engine/effects.h"

#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

#include "engine/engine.h"

#define H EFFECTS_HARMONICS

/* Core dependent parameters of eq. 2.42. */
static const effects_param core_params[EFFECTS_NCORE] = {
    {"A", "", "longitudinal inflow weight of the prescribed inflow, eq. 2.28", 0.85, 0.3, 1.5, 0},
    {"B", "", "lateral inflow weight, eq. 2.28", -1.2, -3.0, 1.0, 0},
    {"C", "", "mean inflow weight, eq. 2.28", 1.0, 0.6, 1.5, 0},
    {"D", "", "far-wake contraction ratio, eq. 2.31a", 0.8, 0.4, 1.0, 0},
    {"rr", "", "tip-vortex roll-up radius r_r over R, eq. 2.31a", 0.95, 0.8, 1.0, 0},
    {"r0", "", "initial vortex core radius over R, eq. 2.36", 0.005, 1e-5, 0.05, 0},
    {"Cv", "", "vortex core growth constant, eq. 2.36", 6.5e-5, 1e-6, 5e-4, 0},
    {"gamma0", "", "mean vortex strength over 2 pi C_T / b, eq. 2.37", 1.0, 0.3, 2.0, 0},
    {"gamma1c", "", "cos psi_v variation of vortex strength, eq. 2.37", 0.0, -1.0, 1.0, 0},
    {"gamma1s", "", "sin psi_v variation of vortex strength, eq. 2.37", 0.0, -1.0, 1.0, 0},
#define TC(n)                                                                                              \
    {"T" #n "c", "", "thrust harmonic cos " #n " psi over nominal thrust, eq. 2.22a", 0.0, -0.5, 0.5, 1},  \
    {                                                                                                      \
        "T" #n "s", "", "thrust harmonic sin " #n " psi over nominal thrust, eq. 2.22a", 0.0, -0.5, 0.5, 1 \
    }
#define DC(n)                                                                                                     \
    {"D" #n "c", "", "in-plane drag harmonic cos " #n " psi over nominal thrust, eq. 2.22b", 0.0, -0.2, 0.2, 1},  \
    {                                                                                                             \
        "D" #n "s", "", "in-plane drag harmonic sin " #n " psi over nominal thrust, eq. 2.22b", 0.0, -0.2, 0.2, 1 \
    }
    {"T0", "", "mean thrust over the nominal thrust C_T rho A (Omega R)^2, eq. 2.22a", 1.0, 0.0, 2.0, 1},
    TC(1),
    TC(2),
    TC(3),
    TC(4),
    TC(5),
    {"D0", "", "mean in-plane drag (opposing blade motion) over the nominal thrust, eq. 2.22b", 0.08, -0.2, 0.4, 1},
    DC(1),
    DC(2),
    DC(3),
    DC(4),
    DC(5),
#undef TC
#undef DC
};
_Static_assert(H == 5, "core_params lists harmonics 1..5: update it with EFFECTS_HARMONICS");

static const effects_param tail_params[] = {
    {"tail_rotor.thrust_ratio", "", "tail-rotor thrust over the main rotor's nominal thrust C_T rho A (Omega R)^2",
     0.08, 0.0, 0.5, 0},
    {"tail_rotor.drag_ratio", "", "tail-rotor mean in-plane blade drag over the tail-rotor thrust", 0.1, 0.0, 0.4, 0},
    {"tail_rotor.phase_deg", "deg", "azimuth of tail blade 1 (about its thrust axis) when main blade 1 is at psi = 0",
     0.0, 0.0, 360.0, 0},
};

static const effects_param ground_params[] = {
    {"ground_reflection.height_m", "m",
     "distance of the rigid reflecting plane below the hub (plane parallel to the tip-path plane)", 10.0, 0.05, 1000.0,
     0},
};

#define NP(a) (int)(sizeof(a) / sizeof((a)[0]))

/* The registry: one line per effect. */
extern const effects_hooks effects_bvi_hooks; /* engine/effects/bvi_effect.c */
#define BVI_HOOKS (&effects_bvi_hooks)
extern const effects_hooks effects_blade_motion_hooks; /* engine/effects/blade_motion.c */
extern const effects_param effects_blade_motion_params[EFFECTS_BLADE_MOTION_NPARAMS];
extern const effects_input effects_blade_motion_inputs[EFFECTS_BLADE_MOTION_NINPUTS];
extern const effects_hooks effects_control_inputs_hooks; /* engine/effects/control_inputs.c */
extern const effects_param effects_control_inputs_params[EFFECTS_CONTROL_INPUTS_NPARAMS];
extern const effects_input effects_control_inputs_inputs[EFFECTS_CONTROL_INPUTS_NINPUTS];

/* Which built-ins are hooks (issue 15: "the engine's own models move onto the same hooks where that makes
 * them simpler"). bvi, blade_motion and control_inputs are written on the hooks, as a user writes an effect.
 * The others stay switches read inside the models, because on the hooks they would be more code, not less,
 * or would change outputs:
 *  - core_growth (eq. 2.36): on the wake-induced loads it is exactly a core hook (tests/engine/test_hooks.c,
 *    core_growth_as_a_hook: a user-written eq. 2.36 with the switch off gives the switch's bvi pressure bit
 *    for bit). But the wake model also evaluates eq. 2.36 where the core stage does not reach: at the node
 *    ages of the reported tip vortex (engine_tip_vortex, bvi.c) and at age 2 pi / b for the spacing of the
 *    span refinement (fine_grid, bvi.c); the core stage holds segment mid-age values only (effects_core,
 *    part of the plug-in ABI). As a hook the switch would still be needed there (eq. 2.36 twice), or those
 *    outputs would change.
 *  - wake_contraction (eq. 2.31a): r_v(age) is not a displacement added to the prescribed wake: it enters
 *    eq. 2.29's z (mu_x phi / (2 r_v), |r_v sin psi_v|^3) and scales the extra trailed vortices' radii by
 *    release_r / rr. A wake hook would have to re-solve the wake model (lambda_i0 of eq. 2.25, chi) to
 *    give the same positions, and the extra vortices, which move with the tip vortex's displacement
 *    (effects_wake), would then no longer contract with it.
 *  - tail_rotor: the source stage has one extra rotor (effects_source), which a user's second rotor needs,
 *    and its hook sees no rotor.tail_rotor geometry (effects_context, effects_hooks.alloc: the main
 *    rotor's strips only); passing it would change the plug-in ABI.
 *  - ground_reflection: an image of every source (thickness, loading, bvi, tail), not an extra source.
 *  - unsteady_aero, compressibility: inside the section-lift response of bvi.c (no stage holds it). */
static const effects_effect registry[] = {
    {"thickness", "Thickness noise: displacement of the medium by the moving blades (FW-H monopole, Farassat 1A)",
     "a negative pulse once per blade passage, strongest in and near the tip-path plane and ahead of the rotor, "
     "growing steeply with advancing tip Mach number; independent of thrust",
     "thickness", 1, -1, NULL, 0, NULL},
    {"loading", "Lower-harmonic loading noise: FW-H dipole of the steady and low-harmonic blade loads (eq. 2.22)",
     "blade-passage harmonics 1-5 dominate; strongest below the rotor for thrust, in-plane for drag; scales with C_T",
     "loading", 1, -1, NULL, 0, NULL},
    {"bvi",
     "Blade-vortex interaction: loading noise of the loads induced by the prescribed Beddoes wake (eqs. 2.23-2.38)",
     "impulsive spikes a few times per blade passage, harmonics 6-40; strongest below the rotor toward the advancing "
     "side in shallow descent (small miss distance)",
     "bvi", 1, -1, NULL, 0, BVI_HOOKS},
    {"wake_contraction", "Contraction of the tip-vortex wake with age (Landgrebe, eq. 2.31)",
     "shifts the phase of late blade-vortex interactions relative to early ones", "bvi", 1, EFFECTS_BVI, NULL, 0, NULL},
    {"core_growth", "Viscous growth of the vortex core with age (Bhagwat-Leishman, eq. 2.36)",
     "weakens and broadens late interactions: lower BVI peaks, less energy at high harmonics", "bvi", 1, EFFECTS_BVI,
     NULL, 0, NULL},
    {"unsteady_aero",
     "Indicial (Leishman-Beddoes) lag of the section lift response to induced velocity (eqs. 2.39-2.41)",
     "reduces and delays BVI load peaks, lowering the highest harmonics", "bvi", 1, EFFECTS_BVI, NULL, 0, NULL},
    {"compressibility", "Compressibility (Prandtl-Glauert / compressible indicial) correction of the BVI loads",
     "raises BVI levels with advancing tip Mach number beyond the incompressible model", "bvi", 0, EFFECTS_BVI, NULL, 0,
     NULL},
    {"tail_rotor", "Tail rotor: thickness and steady loading noise of a second rotor (rotor.tail_rotor geometry)",
     "tones at harmonics of the tail-rotor blade-passage frequency (not harmonics of the main rotor in general), "
     "strongest near the tail-rotor plane",
     "tail_rotor", 0, -1, tail_params, NP(tail_params), NULL},
    {"ground_reflection", "Reflection of every source in a rigid plane below the hub (image source)",
     "a delayed copy of each pulse; comb-filter interference in the spectrum; +6 dB for an observer on the plane",
     "ground_reflection", 0, -1, ground_params, NP(ground_params), NULL},
    {"blade_motion", "Rigid blade flapping about an offset hinge with precone: coning and 1-5/rev flap harmonics",
     "moves the blades and the tip-vortex release points out of the tip-path plane: shifts and splits BVI pulses "
     "(miss distances change), small changes of thickness and loading arrival times",
     "thickness,loading,bvi", 0, -1, effects_blade_motion_params, EFFECTS_BLADE_MOTION_NPARAMS,
     &effects_blade_motion_hooks, effects_blade_motion_inputs, EFFECTS_BLADE_MOTION_NINPUTS, 1},
    {"control_inputs",
     "Higher-harmonic blade pitch inputs theta_n cos(n psi - phi_n), n = 2..6 (HHC / IBC), given per condition",
     "loads at the input harmonics and a changed tip-vortex strength round the azimuth: BVI levels move with the "
     "input's phase",
     "bvi", 0, EFFECTS_BVI, effects_control_inputs_params, EFFECTS_CONTROL_INPUTS_NPARAMS,
     &effects_control_inputs_hooks, effects_control_inputs_inputs, EFFECTS_CONTROL_INPUTS_NINPUTS, 1},
};

_Static_assert(NP(registry) == EFFECTS_NBUILTIN, "registry order must match the EFFECTS_* enum");
/* The EFFECTS_P_* constants of the built-in effects' parameters (effects.h):
 * tail_rotor's then ground_reflection's follow the core, nothing between. */
_Static_assert(EFFECTS_TAIL_ROTOR + 1 == EFFECTS_GROUND_REFLECTION &&
                   EFFECTS_GROUND_REFLECTION + 1 == EFFECTS_BLADE_MOTION &&
                   EFFECTS_BLADE_MOTION + 1 == EFFECTS_CONTROL_INPUTS && EFFECTS_CONTROL_INPUTS + 1 == EFFECTS_NBUILTIN,
               "tail_rotor, ground_reflection, blade_motion, control_inputs are the last built-in effects");
_Static_assert(NP(tail_params) == 3 && EFFECTS_P_TAIL_THRUST + 3 == EFFECTS_P_GROUND_HEIGHT && NP(ground_params) == 1 &&
                   EFFECTS_P_GROUND_HEIGHT + 1 == EFFECTS_P_BLADE_MOTION,
               "EFFECTS_P_TAIL_* / EFFECTS_P_GROUND_HEIGHT must match the parameter tables");
_Static_assert(EFFECTS_NBUILTIN_PARAMS <= EFFECTS_MAX_PARAMS, "EFFECTS_MAX_PARAMS");

/* Effects registered through effects_register (effects.h), after the table.
 * Writers hold reg_lock; an entry is stored before the count that publishes
 * it (release), readers load the count (acquire): lock-free reads of a
 * consistent prefix. live counts the engine workspaces (under reg_lock):
 * registration is refused while any exists, so a workspace's view of the
 * registry (its hook states, the parameter count it reads) never changes. */
_Static_assert(ENGINE_MAX_INPUTS == EFFECTS_MAX_INPUTS, "engine_condition carries the full input vector");

static const effects_effect *registered[EFFECTS_MAX_REGISTERED];
static atomic_int nregistered;
static pthread_mutex_t reg_lock = PTHREAD_MUTEX_INITIALIZER;
static long live;

void effects_workspace_acquire(void)
{
    pthread_mutex_lock(&reg_lock);
    live++;
    pthread_mutex_unlock(&reg_lock);
}

void effects_workspace_release(void)
{
    pthread_mutex_lock(&reg_lock);
    live--;
    pthread_mutex_unlock(&reg_lock);
}

static int nreg(void) { return atomic_load_explicit(&nregistered, memory_order_acquire); }

int effects_register(const effects_effect *e)
{
    if (!e || !e->name || !e->name[0] || e->nparams < 0 || (e->nparams > 0 && !e->params)) return ENGINE_EINVAL;
    for (int i = 0; i < e->nparams; i++)
        if (!e->params[i].name) return ENGINE_EINVAL;
    if (e->ninputs < 0 || (e->ninputs > 0 && !e->inputs)) return ENGINE_EINVAL;
    for (int i = 0; i < e->ninputs; i++)
        if (!e->inputs[i].name || !(e->inputs[i].lo <= e->inputs[i].def && e->inputs[i].def <= e->inputs[i].hi))
            return ENGINE_EINVAL;
    pthread_mutex_lock(&reg_lock);
    int rc, k = nreg();
    if (live > 0)
        rc = ENGINE_ESTATE;
    else if (effects_find(e->name) >= 0 || e->requires >= NP(registry) + k || e->requires < -1)
        rc = ENGINE_EINVAL;
    else if (k >= EFFECTS_MAX_REGISTERED || effects_param_count() + e->nparams > EFFECTS_MAX_PARAMS ||
             effects_input_count() + e->ninputs > EFFECTS_MAX_INPUTS)
        rc = ENGINE_ELIMIT;
    else {
        registered[k] = e;
        atomic_store_explicit(&nregistered, k + 1, memory_order_release);
        rc = NP(registry) + k;
    }
    pthread_mutex_unlock(&reg_lock);
    return rc;
}

int effects_count(void) { return NP(registry) + nreg(); }

const effects_effect *effects_get(int i)
{
    if (i >= 0 && i < NP(registry)) return &registry[i];
    return (i >= NP(registry) && i < effects_count()) ? registered[i - NP(registry)] : NULL;
}

int effects_find(const char *name)
{
    if (!name) return -1;
    for (int i = 0; i < effects_count(); i++)
        if (strcmp(effects_get(i)->name, name) == 0) return i;
    return -1;
}

int effects_param_count(void)
{
    int n = EFFECTS_NCORE;
    for (int i = 0; i < effects_count(); i++) n += effects_get(i)->nparams;
    return n;
}

/* Locate parameter i: owner effect (-1 = core) and index within it. */
static const effects_param *locate(int i, int *owner)
{
    if (i < 0) return NULL;
    if (i < EFFECTS_NCORE) {
        if (owner) *owner = -1;
        return &core_params[i];
    }
    i -= EFFECTS_NCORE;
    for (int e = 0; e < effects_count(); e++) {
        const effects_effect *d = effects_get(e);
        if (i < d->nparams) {
            if (owner) *owner = e;
            return &d->params[i];
        }
        i -= d->nparams;
    }
    return NULL;
}

const effects_param *effects_param_get(int i) { return locate(i, NULL); }

int effects_param_index(const char *name)
{
    if (!name) return -1;
    int n = effects_param_count();
    for (int i = 0; i < n; i++)
        if (strcmp(locate(i, NULL)->name, name) == 0) return i;
    return -1;
}

int effects_param_first(int e)
{
    if (e < 0 || e >= effects_count()) return -1;
    int k = EFFECTS_NCORE;
    for (int i = 0; i < e; i++) k += effects_get(i)->nparams;
    return k;
}

int effects_param_owner(int i)
{
    int owner = -1;
    return locate(i, &owner) ? owner : -1;
}

int effects_input_count(void)
{
    int n = 0;
    for (int i = 0; i < effects_count(); i++) n += effects_get(i)->ninputs;
    return n;
}

static const effects_input *locate_input(int i, int *owner)
{
    if (i < 0) return NULL;
    for (int e = 0; e < effects_count(); e++) {
        const effects_effect *d = effects_get(e);
        if (i < d->ninputs) {
            if (owner) *owner = e;
            return &d->inputs[i];
        }
        i -= d->ninputs;
    }
    return NULL;
}

const effects_input *effects_input_get(int i) { return locate_input(i, NULL); }

int effects_input_index(const char *name)
{
    if (!name) return -1;
    int n = effects_input_count();
    for (int i = 0; i < n; i++)
        if (strcmp(locate_input(i, NULL)->name, name) == 0) return i;
    return -1;
}

int effects_input_owner(int i)
{
    int owner = -1;
    return locate_input(i, &owner) ? owner : -1;
}

int effects_input_first(int e)
{
    if (e < 0 || e >= effects_count()) return -1;
    int k = 0;
    for (int i = 0; i < e; i++) k += effects_get(i)->ninputs;
    return k;
}

void effects_inputs_resolve(const double *value, const unsigned char *given, double *inputs)
{
    int n = effects_input_count();
    for (int i = 0; i < n; i++) inputs[i] = (value && given && given[i]) ? value[i] : locate_input(i, NULL)->def;
}

void effects_defaults(double *params, unsigned char *effects)
{
    if (params) {
        int n = effects_param_count();
        for (int i = 0; i < n; i++) params[i] = locate(i, NULL)->def;
    }
    if (effects)
        for (int e = 0; e < effects_count(); e++) effects[e] = (unsigned char)effects_get(e)->default_on;
}

/* Why each built-in parameter's bounds are where they are (GET /effects):
 * by name, so the table cannot drift from the order above. */
#define TH_REASON                                                                                         \
    "the lower-harmonic thrust variation of a trimmed rotor is a fraction of the mean (|T1c| up to ~0.3 " \
    "at the seed's conditions); +-0.5 keeps the blade loading of one sign"
#define DH_REASON "in-plane drag harmonics: a fraction of the drag, kept within +-0.2 of the thrust"
static const struct {
    const char *name, *why;
} bound_reasons[] = {
    {"A", "brackets the Glauert chi/2 .. chi and the van der Wall / Drees variants the seed quotes (eqs. 2.24-2.27) "
          "with margin; 0 would be no skew"},
    {"B", "Drees' lateral term (B = -1, eq. 2.27) with margin on both sides; beyond, the wake would cross the disk"},
    {"C", "momentum theory (1) to van der Wall's root cut-out correction (1.2) with margin; below 0.6 the wake rises "
          "into the disk"},
    {"D", "1 = no contraction; Landgrebe's measured far-wake radii are 0.75-0.85 R; below 0.4 the vortices leave the "
          "blades' span"},
    {"rr", "the tip vortex rolls up just inboard of the tip: 0.8 R (highly twisted) .. the tip"},
    {"r0", "up to about half a chord; toward 0 the vortex is inviscid and the miss distance sets the peak. With the "
           "spanwise refinement near the vortices (options.span_refinement 1, bvi.h) every corner of the r0 / Cv box "
           "is within 0.3 dB BVISPL of a 4x refined reference (test_fidelity); without it (the default) cores near "
           "0.01 R read 3-7 dB high"},
    {"Cv", "Cv = 1.2564 delta nu / (Omega R^2) (vortex.h): laminar viscosity on a model rotor is ~1e-7, so 1e-6 is a "
           "turbulent factor delta ~ 10; 5e-4 (delta ~ 5000) doubles the core within a quarter revolution; the seed's "
           "identified values are 6e-5 .. 8e-5"},
    {"gamma0", "the tip vortex carries 0.3 .. 2 times the bound circulation of the triangular loading (eq. 2.38)"},
    {"gamma1c", "|gamma1c| <= 1 keeps the strength of one sign round the azimuth with gamma0 = 1"},
    {"gamma1s", "|gamma1s| <= 1 keeps the strength of one sign round the azimuth with gamma0 = 1"},
    {"T0", "the rotor's mean thrust is C_T rho A (Omega R)^2 (T0 = 1; the wake-induced loads carry no mean): 0 .. 2 "
           "allows for a wrong C_T"},
    {"D0",
     "profile and induced drag of the blades are a few to ~30 % of the thrust; negative = propulsive (autorotation)"},
    {"tail_rotor.thrust_ratio", "anti-torque thrust of a conventional helicopter: a few to ~15 % of the main rotor's; "
                                "0.5 with margin"},
    {"tail_rotor.drag_ratio", "mean blade drag over thrust of a lightly loaded rotor, 0 .. 0.4"},
    {"tail_rotor.phase_deg", "a full turn: the phase is periodic"},
    {"ground_reflection.height_m", "from a wind-tunnel floor (a few cm) to a flyover at 1000 m"},
};

const char *effects_param_bound_reason(int i)
{
    const effects_param *p = effects_param_get(i);
    if (!p) return NULL;
    for (size_t k = 0; k < sizeof bound_reasons / sizeof bound_reasons[0]; k++)
        if (strcmp(bound_reasons[k].name, p->name) == 0) return bound_reasons[k].why;
    if (strcmp(p->name, "blade_motion.hinge_offset") == 0)
        return "articulated rotors have flap hinges at 2-6 % of the radius; 0.2 with margin (0 = hinged at the hub)";
    if (strcmp(p->name, "blade_motion.precone_deg") == 0)
        return "hingeless rotors are pre-coned by 2-4 deg; -5 .. 10 brackets the built values with margin";
    if (strcmp(p->name, "blade_motion.beta0_deg") == 0)
        return "coning of a lifting rotor is a few degrees (Lock number and thrust); -5 .. 15 with margin";
    if (strncmp(p->name, "blade_motion.beta1", 18) == 0)
        return "1/rev flapping relative to the frame's tip-path plane: within +-5 deg (a tilted tip path)";
    if (strncmp(p->name, "blade_motion.beta", 17) == 0)
        return "higher flap harmonics of a rigid blade are a fraction of a degree; +-2 deg with margin";
    if (strncmp(p->name, "control_inputs.gain", 19) == 0)
        return "the blade pitch's response to a commanded harmonic: 1 = followed exactly, 0 = filtered out, up to 3 "
               "for a torsional resonance";
    if (i >= EFFECTS_P_T0 && i < EFFECTS_P_D0) return TH_REASON;
    if (i > EFFECTS_P_D0 && i < EFFECTS_NCORE) return DH_REASON;
    return NULL;
}
