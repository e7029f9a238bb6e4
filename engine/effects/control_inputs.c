/*
 * control_inputs.c — given higher-harmonic pitch inputs (issue 15): HHC / IBC
 * blade pitch theta(psi) = sum_{n=2..6} g_n theta_n cos(n psi - phi_n), the
 * same function of each blade's own azimuth psi, written on the blade hook
 * of effects.h (section pitch increments).
 *
 * theta_n and phi_n (deg) are known per-condition inputs (effects_input:
 * condition.inputs, given with the measurement, never identified); the
 * response gains g_n (default 1: the blade follows the command) are
 * identified parameters, for what the engine cannot predict (pitch-link and
 * torsional compliance). The engine turns the pitch into section lift by
 * thin-aerofoil theory, dL = pi c U |U| dtheta (hence the loads, radiated
 * with the wake-induced loads: the effect requires bvi), and into the
 * released tip-vortex strength (bound-circulation increment at the section
 * of peak circulation): effects.h, blade stage. With every input at its
 * default 0 nothing changes.
 */
#include <math.h>

#include "engine/effects.h"

#define D2R   (M_PI / 180.0)
#define NHARM 5 /* n = 2..6 */

static int control_inputs_blade(void *state, const effects_context *c, effects_blade *b, char *err, size_t n)
{
    (void)state;
    (void)err;
    (void)n;
    const double *in = c->inputs + c->input0; /* theta2, phi2, theta3, phi3, ... */
    const double *g = c->params + c->param0;  /* gain2 .. gain6 */
    double amp[NHARM], ph[NHARM];
    int any = 0;
    for (int k = 0; k < NHARM; k++) {
        amp[k] = g[k] * in[2 * k] * D2R;
        ph[k] = in[2 * k + 1] * D2R;
        any |= amp[k] != 0.0;
    }
    if (!any) return 0;
    const size_t per = (size_t)b->nazimuth * b->nsections;
    for (int i = 0; i < b->nazimuth; i++) {
        const double psi = 2.0 * M_PI * i / b->nazimuth;
        double th = 0.0;
        for (int k = 0; k < NHARM; k++) th += amp[k] * cos((k + 2) * psi - ph[k]);
        for (int bl = 0; bl < b->blades; bl++) {
            double *d = b->dpitch + bl * per + (size_t)i * b->nsections;
            for (int s = 0; s < b->nsections; s++) d[s] += th;
        }
    }
    return 0;
}

const effects_hooks effects_control_inputs_hooks = {.blade = control_inputs_blade};

#define CI(k)                                                                                                      \
    {"control_inputs.theta" #k "_deg", "deg", "amplitude of the " #k "/rev blade pitch input", 0.0, -6.0, 6.0},    \
    {                                                                                                              \
        "control_inputs.phi" #k "_deg", "deg", "phase of the " #k "/rev pitch input: theta cos(" #k " psi - phi)", \
            0.0, -360.0, 360.0                                                                                     \
    }
const effects_input effects_control_inputs_inputs[EFFECTS_CONTROL_INPUTS_NINPUTS] = {CI(2), CI(3), CI(4), CI(5), CI(6)};
#undef CI
_Static_assert(sizeof effects_control_inputs_inputs / sizeof effects_control_inputs_inputs[0] ==
                   EFFECTS_CONTROL_INPUTS_NINPUTS,
               "EFFECTS_CONTROL_INPUTS_NINPUTS (effects.h)");

#define GN(k)                                                                                                 \
    {                                                                                                         \
        "control_inputs.gain" #k, "", "response of the blade pitch to the " #k "/rev input", 1.0, 0.0, 3.0, 0 \
    }
const effects_param effects_control_inputs_params[EFFECTS_CONTROL_INPUTS_NPARAMS] = {GN(2), GN(3), GN(4), GN(5), GN(6)};
#undef GN
_Static_assert(sizeof effects_control_inputs_params / sizeof effects_control_inputs_params[0] ==
                   EFFECTS_CONTROL_INPUTS_NPARAMS,
               "EFFECTS_CONTROL_INPUTS_NPARAMS (effects.h)");
