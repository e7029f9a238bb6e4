/*
 * bvi_effect.c — the bvi effect's hooks: wake-induced section lift from the
 * prescribed-wake BVI module (engine/bvi.h), added to the blades' normal
 * loads; the engine radiates it as the `bvi` component (FW-H dipole).
 *
 * The switches wake_contraction, core_growth, unsteady_aero and
 * compressibility are read from the effect flags; the wake parameters from
 * the core vector (eq. 2.42). bvi.h indexes its loads by time step (blade k
 * at psi_j + 2 pi k / b); effects_loads by each blade's own azimuth: the
 * conversion shifts blade k by k nazimuth / b steps, so the engine keeps its
 * azimuth grid a multiple of the blade count.
 */
#include <stdlib.h>

#include "engine/bvi.h"
#include "engine/effects.h"

typedef struct {
    bvi_workspace *bvi;
    int blades, nazi, nsec;
    double *dL; /* [blades * nazi * nsec], bvi.h layout */
} bvi_state;

static void *bvi_state_alloc(int blades, int nsec, const double *r, const double *chord, int nazi, int revs)
{
    if (nazi % blades) return NULL;
    bvi_state *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->blades = blades;
    s->nazi = nazi;
    s->nsec = nsec;
    s->bvi = bvi_alloc(blades, nsec, r, chord, nazi, revs, NULL, 0);
    s->dL = calloc((size_t)blades * nazi * nsec, sizeof *s->dL);
    if (!s->bvi || !s->dL) {
        bvi_free(s->bvi);
        free(s->dL);
        free(s);
        return NULL;
    }
    return s;
}

static void bvi_state_free(void *p)
{
    bvi_state *s = p;
    if (!s) return;
    bvi_free(s->bvi);
    free(s->dL);
    free(s);
}

void bvi_effect_input(const effects_context *c, bvi_input *in)
{
    const double *q = c->params;
    const unsigned char *on = c->effects;
    bvi_input v = {c->mu, c->mach_hover, c->ct, c->lambda, c->alpha_tpp_rad,
                   q[EFFECTS_P_A], q[EFFECTS_P_B], q[EFFECTS_P_C], q[EFFECTS_P_D], q[EFFECTS_P_RR],
                   q[EFFECTS_P_R0], q[EFFECTS_P_CV], q[EFFECTS_P_GAMMA0], q[EFFECTS_P_GAMMA1C],
                   q[EFFECTS_P_GAMMA1S], on[EFFECTS_WAKE_CONTRACTION] != 0, on[EFFECTS_CORE_GROWTH] != 0,
                   on[EFFECTS_UNSTEADY_AERO] != 0, on[EFFECTS_COMPRESSIBILITY] != 0};
    *in = v;
}

bvi_workspace *bvi_effect_workspace(void *state)
{
    return state ? ((bvi_state *)state)->bvi : NULL;
}

static int bvi_add_loads(void *p, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    bvi_state *s = p;
    bvi_input in;
    bvi_effect_input(c, &in);
    if (bvi_section_loads(s->bvi, &in, s->dL, err, n)) return -1;
    const int nz = s->nazi, ns = s->nsec, step = nz / s->blades;
    for (int k = 0; k < s->blades; k++)
        for (int i = 0; i < nz; i++) {
            int j = i - k * step;
            j += j < 0 ? nz : 0; /* time step at which blade k is at azimuth i */
            const double *src = s->dL + ((size_t)k * nz + j) * ns;
            double *dst = l->dlift + ((size_t)k * nz + i) * ns;
            for (int m = 0; m < ns; m++) dst[m] += src[m];
        }
    return 0;
}

const effects_hooks effects_bvi_hooks = {bvi_state_alloc, bvi_state_free, bvi_add_loads};
