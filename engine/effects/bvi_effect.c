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
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
/* Build-time switches for measuring the two corrections of issue 16 one at a
 * time (the defaults are the model): BVI_KEEP_LOW 1 keeps the wake loads'
 * lower harmonics, BVI_INPLANE 0 radiates the normal force alone. */
#ifndef BVI_KEEP_LOW
#define BVI_KEEP_LOW 0
#endif
#ifndef BVI_INPLANE
#define BVI_INPLANE 1
#endif
/* BVI_INDUCED_DRAG 1 adds the steady lift's induced tilt (- L0 w / U_T),
 * quadratic in C_T; off by default: with it the bvi peak-to-peak is no longer
 * linear in thrust for a fixed geometry, which tests/engine/test_trends.c
 * pins (issue 16 report). */
#ifndef BVI_INDUCED_DRAG
#define BVI_INDUCED_DRAG 0
#endif

#define NLOW (1 + 2 * EFFECTS_HARMONICS) /* Fourier coefficients removed per strip */

typedef struct {
    bvi_workspace *bvi;
    int blades, nazi, nsec;
    int nb;                /* azimuth steps of the wake-induced loads (nazi / coarsening) */
    double *dL, *dD;       /* [blades * nazi * nsec], bvi.h layout: normal, in-plane */
    double *dLc, *dDc;     /* [blades * nb * nsec] at nb steps (== dL, dD when nb == nazi) */
    metrics_upsampler *up; /* nb -> nazi */
    double *lo, *hi;       /* [nb], [nazi] */
    double *tab;           /* [NLOW][nb]: 1/nb, 2 cos(h psi)/nb, 2 sin(h psi)/nb */
    double *acc;           /* [NLOW][nsec] */
} bvi_state;

static void bvi_state_free(void *p)
{
    bvi_state *s = p;
    if (!s) return;
    bvi_free(s->bvi);
    if (s->dLc != s->dL) free(s->dLc);
    if (s->dDc != s->dD) free(s->dDc);
    free(s->dL);
    free(s->dD);
    free(s->tab);
    free(s->acc);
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
    s->dD = calloc((size_t)blades * nazi * nsec, sizeof *s->dD);
    s->tab = calloc((size_t)NLOW * s->nb, sizeof *s->tab);
    s->acc = calloc((size_t)NLOW * nsec, sizeof *s->acc);
    int bad = !s->dL || !s->dD || !s->tab || !s->acc;
    s->dLc = s->dL;
    s->dDc = s->dD;
    if (!bad && s->nb < nazi) {
        s->dLc = calloc((size_t)blades * s->nb * nsec, sizeof *s->dLc);
        s->dDc = calloc((size_t)blades * s->nb * nsec, sizeof *s->dDc);
        s->up = metrics_upsampler_alloc(s->nb, nazi);
        s->lo = calloc((size_t)s->nb, sizeof *s->lo);
        s->hi = calloc((size_t)nazi, sizeof *s->hi);
        bad = !s->dLc || !s->dDc || !s->up || !s->lo || !s->hi;
    }
    for (int j = 0; !bad && j < s->nb; j++) {
        s->tab[j] = 1.0 / s->nb;
        for (int h = 1; h <= EFFECTS_HARMONICS; h++) {
            double a = 2.0 * M_PI * (double)((long)h * j % s->nb) / s->nb;
            s->tab[(size_t)(2 * h - 1) * s->nb + j] = 2.0 * cos(a) / s->nb;
            s->tab[(size_t)(2 * h) * s->nb + j] = 2.0 * sin(a) / s->nb;
        }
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

/* Removes the Fourier harmonics 0..EFFECTS_HARMONICS over the nb azimuth
 * steps from every strip of one blade's loads x[nb][nsec]. */
static void remove_low(bvi_state *s, double *x)
{
    const int nb = s->nb, ns = s->nsec;
    memset(s->acc, 0, sizeof(double) * NLOW * ns);
    for (int j = 0; j < nb; j++) {
        const double *row = x + (size_t)j * ns;
        for (int h = 0; h < NLOW; h++) {
            const double t = s->tab[(size_t)h * nb + j];
            double *a = s->acc + (size_t)h * ns;
            for (int i = 0; i < ns; i++) a[i] += t * row[i];
        }
    }
    /* the basis (1, cos h psi, sin h psi) with weights 1/nb, 2/nb: its
     * reconstruction is the same tables times nb / (1 or 2) */
    for (int j = 0; j < nb; j++) {
        double *row = x + (size_t)j * ns;
        for (int h = 0; h < NLOW; h++) {
            const double t = s->tab[(size_t)h * nb + j] * nb * (h ? 0.5 : 1.0);
            const double *a = s->acc + (size_t)h * ns;
            for (int i = 0; i < ns; i++) row[i] -= t * a[i];
        }
    }
}

/* The in-plane force of the coarse loads (see the header): blade k at time j
 * is at azimuth psi_j + 2 pi k / b; the steady lift L0 at that azimuth from
 * the engine's grid (nazi steps, a multiple of nb and of b). */
static void inplane(bvi_state *s, int nbl, const bvi_input *in, const effects_loads *l)
{
    const int nb = s->nb, ns = s->nsec, na = s->nazi, f = na / nb;
    const double *w = bvi_last_velocity(s->bvi);
    for (int k = 0; k < nbl; k++)
        for (int j = 0; j < nb; j++) {
            const int ia = (j * f + k * (na / s->blades)) % na;
            const double psi = 2.0 * M_PI * ia / na, sp = sin(psi);
            const size_t o = ((size_t)k * nb + j) * ns;
            const double n0 = l->n0_azi ? l->n0_azi[ia] : 0.0;
            for (int i = 0; i < ns; i++) {
                double ut = fabs(l->r[i] + in->mu * sp);
                ut = ut > BVI_UT_MIN ? ut : BVI_UT_MIN;
                double L0 = BVI_INDUCED_DRAG && l->n0_span ? l->n0_span[i] * n0 : 0.0;
                s->dDc[o + i] = (s->dLc[o + i] * in->lambda - L0 * w[o + i]) / ut;
            }
        }
}

static void upsample(bvi_state *s, int nbl, const double *lo, double *hi)
{
    const int nb = s->nb, na = s->nazi, ns = s->nsec;
    for (int k = 0; k < nbl; k++)
        for (int i = 0; i < ns; i++) {
            const double *src = lo + (size_t)k * nb * ns + i;
            for (int j = 0; j < nb; j++) s->lo[j] = src[(size_t)j * ns];
            metrics_upsample(s->up, s->lo, s->hi);
            double *dst = hi + (size_t)k * na * ns + i;
            for (int j = 0; j < na; j++) dst[(size_t)j * ns] = s->hi[j];
        }
}

static int bvi_add_loads(void *p, const effects_context *c, effects_loads *l, char *err, size_t n)
{
    bvi_state *s = p;
    bvi_input in;
    bvi_effect_input(c, &in);
    int rc = bvi_section_loads(s->bvi, &in, s->dLc, err, n);
    if (rc) return rc;
    /* Blades alike (bvi.h: nb a multiple of b): blade k at its own azimuth i
     * sees what blade 0 sees at its azimuth i, so blade 0's loads serve all. */
    const int nbl = (s->nb % s->blades) == 0 ? 1 : s->blades;
    if (BVI_INPLANE) inplane(s, nbl, &in, l);
    const int nb = s->nb, ns = s->nsec;
    for (int k = 0; k < nbl && !BVI_KEEP_LOW; k++) {
        remove_low(s, s->dLc + (size_t)k * nb * ns);
        remove_low(s, s->dDc + (size_t)k * nb * ns);
    }
    if (s->nb < s->nazi) {
        /* band-limited resampling of the loads at nb steps to nazi */
        upsample(s, nbl, s->dLc, s->dL);
        upsample(s, nbl, s->dDc, s->dD);
    }
    const int nz = s->nazi, step = nz / s->blades;
    for (int k = 0; k < s->blades; k++)
        for (int i = 0; i < nz; i++) {
            int kk = nbl == 1 ? 0 : k, j = i - kk * step;
            j += j < 0 ? nz : 0; /* time step at which blade kk is at azimuth i */
            const size_t so = ((size_t)kk * nz + j) * ns, d = ((size_t)k * nz + i) * ns;
            for (int m = 0; m < ns; m++) {
                l->dlift[d + m] += s->dL[so + m];
                if (l->ddrag) l->ddrag[d + m] += s->dD[so + m];
            }
        }
    return 0;
}

const effects_hooks effects_bvi_hooks = {bvi_state_alloc, bvi_state_free, bvi_add_loads};
