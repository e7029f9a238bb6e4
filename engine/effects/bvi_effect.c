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
#include "engine/engine.h"
#include "engine/signal/metrics.h"

/* The wake-induced loads are computed at nazimuth / BVI_COARSEN steps (when
 * that leaves at least BVI_MIN_STEPS) and resampled to the engine's grid by
 * their Fourier series: the chain's geometry is the same at the coarse
 * steps (at the default 1024 -> 512 the wake ages are the same angles), the loads are
 * band-limited well inside 256 harmonics. Measured on the OLS baseline
 * (tests/engine/test_engine.c, 288 directions 10..70 deg below the plane,
 * mu 0.164 and 0.25): 512 vs 1024 steps changes the bvi pressure by at most
 * 0.3 % / 0.9 % of its peak-to-peak, the peak-to-peak by 0.08 % / 0.22 %,
 * BVISPL by 0.002 dB; 256 steps would cost 7-10 % (not used). */
#ifndef BVI_COARSEN
#define BVI_COARSEN 2
#endif
#define BVI_MIN_STEPS 512

typedef struct {
    bvi_workspace *bvi;
    int blades, nazi, nsec;
    int nb;                /* azimuth steps of the wake-induced loads (nazi / coarsening) */
    double *dL;            /* [blades * nazi * nsec], bvi.h layout */
    double *dLc;           /* [blades * nb * nsec] at nb steps, or NULL (nb == nazi) */
    metrics_upsampler *up; /* nb -> nazi */
    double *lo, *hi;       /* [nb], [nazi] */
} bvi_state;

static void bvi_state_free(void *p)
{
    bvi_state *s = p;
    if (!s) return;
    bvi_free(s->bvi);
    free(s->dL);
    free(s->dLc);
    metrics_upsampler_free(s->up);
    free(s->lo);
    free(s->hi);
    free(s);
}

static int bvi_state_alloc(void **state, int blades, int nsec, const double *r, const double *chord, int nazi, int revs,
                           char *err, size_t n)
{
    *state = NULL;
    if (nazi % blades)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: azimuth steps must be a multiple of the blades");
    bvi_state *s = calloc(1, sizeof *s);
    if (!s) return engine_error(err, n, ENGINE_ENOMEM, "out of memory (bvi state)");
    s->blades = blades;
    s->nazi = nazi;
    s->nsec = nsec;
    int f = BVI_COARSEN;
    s->nb = (nazi / f >= BVI_MIN_STEPS && nazi % (f * blades) == 0) ? nazi / f : nazi;
    s->bvi = bvi_alloc(blades, nsec, r, chord, s->nb, revs, err, n);
    if (!s->bvi) {
        bvi_state_free(s); /* bvi_alloc's message: invalid, or "out of memory" */
        return engine_error_is_enomem(err) ? ENGINE_ENOMEM : ENGINE_EINVAL;
    }
    s->dL = calloc((size_t)blades * nazi * nsec, sizeof *s->dL);
    int bad = !s->dL;
    if (!bad && s->nb < nazi) {
        s->dLc = calloc((size_t)blades * s->nb * nsec, sizeof *s->dLc);
        s->up = metrics_upsampler_alloc(s->nb, nazi);
        s->lo = calloc((size_t)s->nb, sizeof *s->lo);
        s->hi = calloc((size_t)nazi, sizeof *s->hi);
        bad = !s->dLc || !s->up || !s->lo || !s->hi;
    }
    if (bad) {
        bvi_state_free(s);
        return engine_error(err, n, ENGINE_ENOMEM, "out of memory (bvi state)");
    }
    *state = s;
    return ENGINE_OK;
}

void bvi_effect_input(const effects_context *c, bvi_input *in)
{
    const double *q = c->params;
    const unsigned char *on = c->effects;
    bvi_input v = {c->mu,
                   c->mach_hover,
                   c->ct,
                   c->lambda,
                   c->alpha_tpp_rad,
                   q[EFFECTS_P_A],
                   q[EFFECTS_P_B],
                   q[EFFECTS_P_C],
                   q[EFFECTS_P_D],
                   q[EFFECTS_P_RR],
                   q[EFFECTS_P_R0],
                   q[EFFECTS_P_CV],
                   q[EFFECTS_P_GAMMA0],
                   q[EFFECTS_P_GAMMA1C],
                   q[EFFECTS_P_GAMMA1S],
                   on[EFFECTS_WAKE_CONTRACTION] != 0,
                   on[EFFECTS_CORE_GROWTH] != 0,
                   on[EFFECTS_UNSTEADY_AERO] != 0,
                   on[EFFECTS_COMPRESSIBILITY] != 0};
    *in = v;
}

bvi_workspace *bvi_effect_workspace(void *state) { return state ? ((bvi_state *)state)->bvi : NULL; }

static int bvi_add_loads(void *p, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    bvi_state *s = p;
    bvi_input in;
    bvi_effect_input(c, &in);
    if (s->nb == s->nazi) {
        int rc = bvi_section_loads(s->bvi, &in, s->dL, err, n);
        if (rc) return rc;
    } else {
        /* the loads at nb steps, band-limited resampling to nazi */
        int rc = bvi_section_loads(s->bvi, &in, s->dLc, err, n);
        if (rc) return rc;
        const int nb = s->nb, na = s->nazi, ns = s->nsec;
        for (int k = 0; k < s->blades; k++)
            for (int i = 0; i < ns; i++) {
                const double *src = s->dLc + (size_t)k * nb * ns + i;
                for (int j = 0; j < nb; j++) s->lo[j] = src[(size_t)j * ns];
                metrics_upsample(s->up, s->lo, s->hi);
                double *dst = s->dL + (size_t)k * na * ns + i;
                for (int j = 0; j < na; j++) dst[(size_t)j * ns] = s->hi[j];
            }
    }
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
