/*
 * effects.h — the one registry of physical effects and their parameters.
 *
 * Read by /effects, identification, diagnostics and the engine itself. The
 * registry is a const table: no state, thread-safe. The full parameter vector
 * of a model is the concatenation of the core dependent parameters of eq. 2.42
 * (A B C D rr r0 Cv gamma0 gamma1c gamma1s T0 T1c T1s ... D0 D1c D1s ...) and
 * every effect's own parameters, named "effect.param".
 *
 * Ownership: every returned pointer refers to static storage.
 */
#ifndef FRAME_EFFECTS_H
#define FRAME_EFFECTS_H

typedef struct {
    const char *name;        /* "A", "gamma0", "T1c", "tail_rotor.thrust" */
    const char *unit;        /* "" for non-dimensional, else SI unit */
    const char *description;
    double def, lo, hi;      /* default and identification bounds */
    int linear;              /* 1: enters the pressure linearly (loading harmonics) */
} effects_param;

typedef struct {
    const char *name;        /* "thickness", "loading", "bvi", ... */
    const char *description;
    const char *signature;   /* the signature it leaves in data, in words */
    const char *components;  /* comma-separated engine component names it touches */
    int default_on;          /* on in a model that does not say */
    int requires;            /* index of an effect this one needs, or -1 */
} effects_effect;

int effects_count(void);
const effects_effect *effects_get(int i);
int effects_find(const char *name);            /* index or -1 */

int effects_param_count(void);
const effects_param *effects_param_get(int i);
int effects_param_index(const char *name);     /* index or -1 */
/* The effect that owns parameter i (-1 for the core parameters of eq. 2.42). */
int effects_param_owner(int i);

/* Fill params[effects_param_count()] with defaults, effects[effects_count()]
 * with the default switches. */
void effects_defaults(double *params, unsigned char *effects);

#endif
