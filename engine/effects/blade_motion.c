/*
 * blade_motion.c — rigid flapping of the blades about an offset hinge with
 * precone (issue 15), written on the blade hook of effects.h.
 *
 * Model: the hub arm out to the flap hinge at r = e (hinge_offset, in R) is
 * pre-coned by beta_p (precone_deg); the blade outboard of the hinge is
 * rigid and flaps about it by beta(psi) measured from the precone line,
 *     beta(psi) = beta0 + sum_{n=1..5} (beta_nc cos n psi + beta_ns sin n psi),
 * the same function for every blade at its own azimuth psi (a rotor in
 * periodic flapping, seed §2.1's rigid-blade flap motion). Displacement of
 * the section's reference axis along +z of the hub / tip-path-plane frame:
 *     r <= e:  dz = r sin beta_p,                               slope = sin beta_p
 *     r >  e:  dz = e sin beta_p + (r - e) sin(beta_p + beta),  slope = sin(beta_p + beta)
 * (first order: the radial shortening r (1 - cos beta) is neglected). The
 * engine moves the FW-H sources with it and the BVI model's loaded blade and
 * tip-vortex release points (effects.h, blade stage), so the miss distances
 * change. 1/rev flapping relative to the frame's plane means the tip path
 * is not the x-y plane of the frame (a tilt the condition's alpha_tpp does
 * not include). Every parameter defaults to 0 (no motion): the effect is off
 * by default and changes nothing until identified.
 *
 * Measured motion (inputs, issue 15): when the blade motion was measured
 * (HART II's tip flap, tests/data/hart2/bl-blade-motion.json), the condition
 * gives blade_motion.measured = 1 and the tip's flap displacement relative
 * to the precone line in the anchor's own terms, % of R, + up,
 *     w(psi) = z0 + sum_{n=1..5} (z_nc cos n psi + z_ns sin n psi)   [% R],
 * which then replaces the identified coning and flap harmonics (beta0 ..
 * beta5s are not read; hinge_offset e and precone_deg beta_p still are).
 * Conversion to the hinge model above: the rigid blade outboard of the hinge
 * turns so that the TIP (r = 1) lies w above the precone line r sin beta_p,
 *     sin(beta_p + beta) = sin beta_p + w / (1 - e),
 *     dz = e sin beta_p + (r - e) (sin beta_p + w / (1 - e)),  slope = sin beta_p + w / (1 - e)
 * (r > e), i.e. the hinge angle beta = asin(sin beta_p + w/(1-e)) - beta_p
 * ~ w / ((1 - e) cos beta_p): the tip displacement is reproduced exactly
 * (linear in w, so w's harmonics are the tip's), whatever e; e only sets
 * how it spreads along the span (HART's equivalent flap hinge is at
 * 0.425 m = 0.2125 R, bl-blade-motion.json; the parameter's range stops at
 * 0.2 R). HART measures w along the precone line's normal; taking it along
 * +z neglects 1 - cos 2.5 deg = 0.1 % of it.
 */
#include <math.h>
#include <stdio.h>

#include "engine/effects.h"
#include "engine/engine.h"

#define D2R (M_PI / 180.0)

static int blade_motion_blade(void *state, const effects_context *c, effects_blade *b, char *err, size_t n)
{
    (void)state;
    const double *q = c->params + c->param0; /* hinge, precone, beta0, beta1c, beta1s, ... beta5s */
    /* measured, z0, z1c, z1s, ... z5s (% R); the engine always fills them, a bare context may not */
    const double *w = c->inputs ? c->inputs + c->input0 : NULL;
    const double e = q[0], bp = q[1] * D2R;
    const double sp = sin(bp);
    const int measured = w && w[0] != 0.0;
    if (measured && !(e < 1.0)) {
        snprintf(err, n, "blade_motion.measured: a hinge offset %g R leaves no blade to carry the tip motion", e);
        return ENGINE_EINVAL;
    }
    for (int i = 0; i < b->nazimuth; i++) {
        const double psi = 2.0 * M_PI * i / b->nazimuth;
        double so;
        if (measured) {
            double wt = w[1];
            for (int h = 1; h <= 5; h++) wt += w[2 * h] * cos(h * psi) + w[1 + 2 * h] * sin(h * psi);
            so = sp + 0.01 * wt / (1.0 - e);
        } else {
            double beta = q[2] * D2R;
            for (int h = 1; h <= 5; h++) beta += (q[1 + 2 * h] * cos(h * psi) + q[2 + 2 * h] * sin(h * psi)) * D2R;
            so = sin(bp + beta);
        }
        double *dz = b->dz + (size_t)i * b->nsections, *sl = b->slope + (size_t)i * b->nsections;
        for (int s = 0; s < b->nsections; s++) {
            const double r = b->r[s];
            if (r <= e) {
                dz[s] += r * sp;
                sl[s] += sp;
            } else {
                dz[s] += e * sp + (r - e) * so;
                sl[s] += so;
            }
        }
    }
    return 0;
}

const effects_hooks effects_blade_motion_hooks = {.blade = blade_motion_blade};

#define FH(k, lim)                                                                                               \
    {"blade_motion.beta" #k "c_deg",                                                                             \
     "deg",                                                                                                      \
     "flap harmonic cos " #k " psi relative to the precone line",                                                \
     0.0,                                                                                                        \
     -(lim),                                                                                                     \
     (lim),                                                                                                      \
     0},                                                                                                         \
    {                                                                                                            \
        "blade_motion.beta" #k "s_deg", "deg", "flap harmonic sin " #k " psi relative to the precone line", 0.0, \
            -(lim), (lim), 0                                                                                     \
    }
const effects_param effects_blade_motion_params[EFFECTS_BLADE_MOTION_NPARAMS] = {
    {"blade_motion.hinge_offset", "", "flap hinge offset over the rotor radius", 0.0, 0.0, 0.2, 0},
    {"blade_motion.precone_deg", "deg", "precone of the hub arm (and of the blade's reference line)", 0.0, -5.0, 10.0,
     0},
    {"blade_motion.beta0_deg", "deg", "coning: the mean flap angle about the hinge", 0.0, -5.0, 15.0, 0},
    FH(1, 5.0),
    FH(2, 2.0),
    FH(3, 2.0),
    FH(4, 2.0),
    FH(5, 2.0),
};
#undef FH
_Static_assert(sizeof effects_blade_motion_params / sizeof effects_blade_motion_params[0] ==
                   EFFECTS_BLADE_MOTION_NPARAMS,
               "EFFECTS_BLADE_MOTION_NPARAMS (effects.h)");

/* The measured tip motion (see the header comment): % R, + up, relative to the precone line. HART II's BL
 * point has |w| < 1.5 % R; the ranges leave room for other rotors and stay first order (slope < 0.2). */
#define ZH(k, lim)                                                                                               \
    {"blade_motion.z" #k "c", "%R", "measured tip flap displacement, cos " #k " psi term", 0.0, -(lim), (lim)},  \
    {                                                                                                            \
        "blade_motion.z" #k "s", "%R", "measured tip flap displacement, sin " #k " psi term", 0.0, -(lim), (lim) \
    }
const effects_input effects_blade_motion_inputs[EFFECTS_BLADE_MOTION_NINPUTS] = {
    {"blade_motion.measured", "",
     "1: the blade motion was measured: the z inputs (tip flap displacement relative to the precone line) replace "
     "the identified coning and flap harmonics; 0: identified",
     0.0, 0.0, 1.0},
    {"blade_motion.z0", "%R", "measured tip flap displacement relative to the precone line, mean", 0.0, -10.0, 10.0},
    ZH(1, 10.0),
    ZH(2, 5.0),
    ZH(3, 5.0),
    ZH(4, 5.0),
    ZH(5, 5.0),
};
#undef ZH
_Static_assert(sizeof effects_blade_motion_inputs / sizeof effects_blade_motion_inputs[0] ==
                   EFFECTS_BLADE_MOTION_NINPUTS,
               "EFFECTS_BLADE_MOTION_NINPUTS");
