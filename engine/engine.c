/*
 * engine.c — workspaces, the evaluation pipeline and validation.
 *
 * Non-dimensional inside: lengths in R, time in 1/Omega (blade 1 azimuth
 * psi = t), velocities in Omega R (sound speed 1/M_H), density rho0, forces
 * per span in rho0 (Omega R)^2 R, pressure in rho0 (Omega R)^2. Converted to
 * SI only when the result is written.
 *
 * Pipeline per observer (source-time dominant, see fwh.h): for each blade
 * strip, the compact F1A kernels on the azimuth grid give reception times
 * and kernel values; one resampling stencil per strip maps any source-time
 * signal of that strip onto the uniform observer grid. Blades are identical:
 * for sources that depend on azimuth only (thickness, harmonic or prescribed
 * loads) blade 1's signal is computed and the others are its copies shifted
 * by N/b samples (when N % b == 0; otherwise each blade gets its own
 * stencil). Wake-induced (bvi) loads differ per blade and are resampled per
 * blade with the shifted stencil.
 *
 * Caches (keyed on the condition; an identification varies only the
 * dependent parameters at a fixed condition, so these make its evaluations
 * cheap):
 *   - thickness per observer (and its ground image);
 *   - the condition-level geometry of the load strips (geo_*): for each
 *     observer set, observer and strip, the retarded-time solution as the
 *     resampling stencil and the F1A dipole kernels. For a fixed condition
 *     the blade kinematics and observers are fixed, so the wake-induced (bvi)
 *     pressure is a fixed linear map from the section loads and their
 *     azimuth derivatives: the warm path applies it without solving the
 *     retarded-time equation or evaluating kernels. Kept when it fits
 *     GEO_MAX_BYTES (identification workspaces; a 64-direction hemisphere
 *     chunk does not need it: one evaluation);
 *   - the unit-harmonic loading basis when it fits ENGINE_BASIS_MAX_BYTES,
 *     built by engine_loading_basis or at the second evaluation at a
 *     condition (a single evaluation radiates its one load set directly), so
 *     loading costs a 22-term linear combination;
 *   - the tail rotor's noise, keyed also on its own parameters.
 * The ground image set is invalidated separately (keyed also on the plane
 * height).
 *
 * Discretisation defaults (chosen by tests/engine/test_thickness.c,
 * test_fwh.c and test_engine.c): azimuth steps 1024 per revolution (at least
 * the number of samples), 4-point Lagrange resampling; 20 Gauss-Legendre load
 * strips; chordwise thickness on 10 strips x 3 thickness-weighted Gauss nodes
 * over 256 source steps, resampled by Fourier series; the wake-induced loads
 * at half the azimuth steps, Fourier-resampled (engine/effects/bvi_effect.c),
 * optionally with the wake segments near the blade line evaluated at fine
 * spanwise points (options.span_refinement 1, bvi.h; tests/engine/
 * test_fidelity.c; off by default, see DEF_SPAN_REFINE). The wake-induced
 * dipole is compact at the quarter chord unless options.bvi_chordwise spreads
 * it over the chord (bvi_chord.h, bvi_chord_strip; tests/engine/
 * test_chordwise.c).
 * See those tests for the observed convergence.
 */
#include "engine/engine.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/blade.h"
#include "engine/bvi.h"
#include "engine/bvi_chord.h"
#include "engine/effects.h"
#include "engine/fwh.h"
#include "engine/indicial.h"
#include "engine/loading.h"
#include "engine/signal/metrics.h"
#include "engine/tail.h"
#include "engine/vortex.h"

#define DEF_SAMPLES     1024
#define DEF_AZIMUTH     1024
#define DEF_SPANWISE    20  /* load strips (Gauss-Legendre): lower-harmonic and bvi loads */
#define DEF_TH_SPANWISE 10  /* chordwise-thickness strips (Gauss-Legendre) */
#define DEF_CHORDWISE   3   /* thickness-weighted Gauss nodes per strip */
#define DEF_TH_AZIMUTH  256 /* source steps and observer samples of chordwise thickness */
#define DEF_WAKE_REVS   4
#define TAIL_SPANWISE   8
#define TAIL_AZIMUTH    256
#define MAX_CHORDWISE   64
#define MAX_AZIMUTH     65536
#define NB              LOADING_NBASIS
#define NH              LOADING_NHALF
#ifndef DEF_SPAN_REFINE
#define DEF_SPAN_REFINE \
    0.0 /* spanwise refinement near the vortices (bvi.h): off by default —
                              on, tests/api/test_predict's seed claim and test_diagnose's unsteady_aero
                              separation fail (issue 16 report); options.span_refinement 1 turns it on */
#endif
#define GEO_NK        4           /* cached dipole kernels per strip: k1n, k2n, k1p, k2p - rate k1r */
#define GEO_MAX_BYTES (64u << 20) /* budget of the condition-level geometry cache */

struct engine_workspace {
    int acquired;          /* counted by effects_workspace_acquire */
    int neffects, nparams; /* the registry's counts at allocation (fixed while it lives) */
    int blades, N, np;
    double R;
    int chordwise;
    blade_geometry main, thg;  /* load strips; chordwise-thickness sources */
    int npth, Nth;             /* coarse thickness grid (source, observer) */
    double *csth, *snth, *thc; /* [npth], [npth], [Nth] */
    metrics_upsampler *up;     /* Nth -> N, NULL when Nth == N */
    /* tail rotor */
    int has_tail, tail_blades, npt;
    engine_tail_rotor tail;
    blade_geometry tailg;
    double *cst, *snt;
    /* observers: direct [3 nobs], image [3 nobs] (z set per evaluation) */
    int nobs;
    double *obs, *img;
    /* azimuth grid and harmonic tables */
    double *cs, *sn, *hc, *hs;
    double *bf, *bd;                          /* unit basis functions [NH][np] and derivatives */
    double *Nf, *Nd, *Df, *Dd, *ones, *zeros; /* [np]; ones, zeros [nk] (every rotor pass) */
    /* prescribed loads, SI per section */
    int has_loads;
    double *pl_n, *pl_d, *wn, *wd, *wb; /* [ns]; wb: basis weight per section */
    /* kernel scratch [nk + 3] */
    int nk;
    double *kt, *kq, *k1n, *k2n, *k1p, *k2p, *k1r, *src, *ld;
    int *idx;
    double *w;
    double *s1_th, *s1_ld, *s1_basis; /* blade-1 accumulators [N], [N], [NB N] */
    double *sc[4];                    /* per-observer scratch [N] */
    /* outputs */
    double *total, *comp[ENGINE_NCOMP];
    engine_metrics *metrics;
    /* caches */
    int key_ok;
    double key[5];
    double img_h, img_alpha;
    int ground_level; /* options.ground_level */
    int th_ok[2], basis_ok[2], has_basis;
    double *th_cache[2], *basis_cache[2], *basis_out;
    int key_evals;           /* evaluations at the current key (the basis is built from the 2nd) */
    int bout_ok, bout_nsets; /* basis_out holds the combined, mean-removed SI basis */
    double bout_scale;
    /* condition-level geometry of the load strips per observer set, observer
     * and strip (the retarded-time solution as stencil weights and the dipole
     * kernels): for a fixed condition only the loads change between
     * evaluations, so the bvi (and direct loading) pressure is these fixed
     * linear maps applied to the loads. Only when it fits GEO_MAX_BYTES. */
    int has_geo, geo_ok[2];
    int *geo_idx[2];  /* [nobs][ns][N] */
    double *geo_w[2]; /* [nobs][ns][4 N] */
    double *geo_k[2]; /* [nobs][ns][GEO_NK][np] */
    /* tail rotor noise per set, keyed on the condition and its parameters */
    int tail_ok[2];
    double tail_key[2][3];
    double *tail_cache[2]; /* [nobs][N] */
    int tail_place;        /* speed ratio x tail blades not an integer: see tail_observer */
    double *tail_rec;      /* [N] one tail (or source-stage rotor) revolution */
    double *tsum, *trest;  /* [nobs][N] the placed rotors, direct + image; [N] the rest of the total */
    unsigned char *tcoh;   /* [N/2 + 1] harmonics where a placed line is truly (metrics_compute_split) */
    metrics_placer *tplace;
    /* accessors: section loads of the last evaluation, tip-vortex scratch */
    int loads_ok;
    double *cn_m2; /* [np][ns] blade 1, C_n M^2 */
    int vtx_nodes; /* wake nodes per blade */
    double *vtx;   /* [5][blades * vtx_nodes] */
    /* wake-induced loads */
    double *dlift, *ddrag, *dlt; /* hooks' loads (normal, in-plane); transposed with derivatives */
    void **hook_state;
    /* the geometry and source stages of the hooks (effects.h, issue 15): which
     * stages any registered effect has (fixed while the workspace lives), the
     * stages' engine-owned buffers, and what this evaluation made of them */
    int has_stage[5];             /* blade, circulation, wake, core, source */
    double *bl_pitch;             /* [blades][np][ns] */
    double *bl_dz, *bl_slope;     /* [np][ns] each */
    double *bl_prev;              /* [2][np][ns]: dz, slope of the geometry in the caches */
    int moved, cache_moved;       /* this evaluation's blades move; the caches hold moved blades */
    double *mv;                   /* [ns][6][np]: z, z', z'', z''', slope, slope' per strip */
    double *thmv;                 /* [ns_th][6][npth] the same at the chordwise-thickness strips */
    int s_peak;                   /* strip of peak nominal bound circulation (pitch -> Gamma) */
    int bnaz, bnodes;             /* the bvi workspace's azimuths and wake nodes */
    double *g_mul, *g_add;        /* [bnaz] */
    double *w_dx, *w_dy, *w_dz;   /* [bnodes][bnaz] */
    double *w_age, *c_age, *c_rc; /* [bnodes], [bnodes - 1], [bnodes - 1] */
    double *t_ztip, *t_za, *t_zb; /* [bnaz] */
    effects_circulation circ;
    effects_source xsrc; /* the source stage's rotor (src.active) */
    metrics_workspace *mws;
    /* observers the workspace was allocated for (engine_workspace_observers swaps up to this many in) */
    int nobs_cap;
    /* The hooks' outputs (wake-induced loads, blade motion, source rotor) of
     * the last evaluation: the first evaluation after engine_workspace_observers
     * with the same condition, parameters and effect set reuses them (a
     * hemisphere evaluates one condition over many observer chunks on one
     * workspace: the trim, wake and wake-induced loads once, not per chunk).
     * Only then: a hook may hold state of its own (a plugin, a test's knob),
     * so an evaluation that is not the same one over new observers runs them. */
    int hk_ok, hk_reuse, hk_bvi_loads, hk_src_on;
    engine_condition hk_cond;
    double hk_params[EFFECTS_MAX_PARAMS];
    unsigned char hk_effects[EFFECTS_MAX_PARAMS];
    int bvi_nc;                                          /* options.bvi_chordwise: 0 compact */
    double bvi_cx[BVI_CHORD_MAX], bvi_cw[BVI_CHORD_MAX]; /* its chordwise rule (bvi_chord.h) */
    double *bvi_cl; /* [nc][blades][ns]{dL, dL', dD, dD'}[np]: the nodes' loads (as dlt) */
};

const char *engine_component_name(int comp)
{
    static const char *const names[ENGINE_NCOMP] = {"thickness", "loading", "bvi", "tail_rotor", "ground_reflection"};
    return (comp >= 0 && comp < ENGINE_NCOMP) ? names[comp] : NULL;
}

/* ---------------------------------------------------------------- validation */

#define CHECK(cond, msg)                                                    \
    do {                                                                    \
        if (!(cond)) return engine_error(err, n, ENGINE_EINVAL, "%s", msg); \
    } while (0)

static int finite_pos(double x) { return isfinite(x) && x > 0.0; }

static int validate_sections(const engine_rotor *r, char *err, size_t n)
{
    CHECK(r->nsections <= ENGINE_MAX_SECTIONS, "rotor.sections has more than 256 entries");
    CHECK(r->sec_r_m && r->sec_dr_m && r->sec_chord_m, "rotor.sections needs r_m, dr_m and chord_m");
    CHECK(r->sec_area_m2 || r->sec_thickness_ratio, "rotor.sections needs area_m2 or thickness_ratio");
    for (int i = 0; i < r->nsections; i++) {
        CHECK(finite_pos(r->sec_r_m[i]) && r->sec_r_m[i] <= 1.5 * r->radius_m,
              "rotor.sections.r_m must be positive and within the rotor radius");
        CHECK(finite_pos(r->sec_dr_m[i]), "rotor.sections.dr_m must be positive");
        CHECK(finite_pos(r->sec_chord_m[i]), "rotor.sections.chord_m must be positive");
        CHECK(!r->sec_twist_deg || isfinite(r->sec_twist_deg[i]), "rotor.sections.twist_deg must be finite");
        if (r->sec_area_m2)
            CHECK(isfinite(r->sec_area_m2[i]) && r->sec_area_m2[i] >= 0.0,
                  "rotor.sections.area_m2 must be non-negative");
        else
            CHECK(finite_pos(r->sec_thickness_ratio[i]) && r->sec_thickness_ratio[i] < 0.5,
                  "rotor.sections.thickness_ratio must be in (0, 0.5)");
        if (i > 0) CHECK(r->sec_r_m[i] > r->sec_r_m[i - 1], "rotor.sections.r_m must increase");
    }
    return 0;
}

static int validate_tail(const engine_tail_rotor *t, char *err, size_t n)
{
    CHECK(t->blades >= 1 && t->blades <= ENGINE_MAX_BLADES, "rotor.tail_rotor.blades must be 1..12");
    CHECK(finite_pos(t->radius_m), "rotor.tail_rotor.radius_m must be positive");
    CHECK(finite_pos(t->chord_m), "rotor.tail_rotor.chord_m must be positive");
    CHECK(finite_pos(t->thickness_ratio) && t->thickness_ratio < 0.5,
          "rotor.tail_rotor.thickness_ratio must be in (0, 0.5)");
    CHECK(isfinite(t->root_cutout) && t->root_cutout >= 0.0 && t->root_cutout < 1.0,
          "rotor.tail_rotor.root_cutout must be in [0, 1)");
    CHECK(finite_pos(t->speed_ratio) && t->speed_ratio < 50.0, "rotor.tail_rotor.speed_ratio must be in (0, 50)");
    CHECK(isfinite(t->x_m) && isfinite(t->y_m) && isfinite(t->z_m), "rotor.tail_rotor.x_m, y_m, z_m must be finite");
    double a = t->axis[0] * t->axis[0] + t->axis[1] * t->axis[1] + t->axis[2] * t->axis[2];
    CHECK(isfinite(a) && a > 1e-12, "rotor.tail_rotor.axis must be a direction");
    return 0;
}

int engine_rotor_validate(const engine_rotor *r, char *err, size_t n)
{
    CHECK(r, "rotor is required");
    CHECK(r->blades >= 1 && r->blades <= ENGINE_MAX_BLADES, "rotor.blades must be 1..12");
    CHECK(finite_pos(r->radius_m), "rotor.radius_m must be positive");
    CHECK(isfinite(r->root_cutout) && r->root_cutout >= 0.0 && r->root_cutout < 1.0,
          "rotor.root_cutout must be in [0, 1)");
    CHECK(isfinite(r->flat_plate_area_m2) && r->flat_plate_area_m2 >= 0.0,
          "rotor.flat_plate_area_m2 must be non-negative");
    CHECK(isfinite(r->cd0) && r->cd0 >= 0.0, "rotor.cd0 must be non-negative");
    CHECK(r->nsections >= 0, "rotor.sections must not be negative in count");
    if (r->nsections > 0) {
        if (validate_sections(r, err, n)) return ENGINE_EINVAL;
    } else {
        CHECK(finite_pos(r->chord_m) && r->chord_m < r->radius_m, "rotor.chord_m must be positive and below radius_m");
        CHECK(finite_pos(r->thickness_ratio) && r->thickness_ratio < 0.5, "rotor.thickness_ratio must be in (0, 0.5)");
        CHECK(isfinite(r->twist_deg) && fabs(r->twist_deg) < 90.0, "rotor.twist_deg must be finite, |twist| < 90");
    }
    if (r->tail.present && validate_tail(&r->tail, err, n)) return ENGINE_EINVAL;
    return 0;
}

int engine_condition_validate(const engine_condition *c, char *err, size_t n)
{
    CHECK(c, "condition is required");
    CHECK(isfinite(c->mu) && c->mu >= 0.0 && c->mu < 1.0, "condition.mu must be in [0, 1)");
    CHECK(isfinite(c->mach_hover) && c->mach_hover > 0.0 && c->mach_hover < 1.0,
          "condition.mach_hover must be in (0, 1)");
    /* C_T = 0 is accepted: a condition whose loads are prescribed (the ANOPP2
     * anchors) carries no thrust coefficient. */
    CHECK(isfinite(c->ct) && c->ct >= 0.0 && c->ct < 0.05, "condition.ct must be in [0, 0.05)");
    CHECK(isfinite(c->lambda) && fabs(c->lambda) < 0.5, "condition.lambda must be in (-0.5, 0.5)");
    CHECK(finite_pos(c->density_kg_m3), "condition.density_kg_m3 must be positive");
    CHECK(finite_pos(c->sound_speed_m_s), "condition.sound_speed_m_s must be positive");
    if (c->has_alpha_tpp)
        CHECK(isfinite(c->alpha_tpp_deg) && fabs(c->alpha_tpp_deg) <= 90.0,
              "condition.alpha_tpp_deg must be in [-90, 90]");
    CHECK(c->mu * c->mach_hover < 1.0, "condition.mu * mach_hover (free-stream Mach number) must be below 1");
    CHECK(c->mach_hover * (1.0 + c->mu) < 1.0,
          "condition: advancing tip Mach number mach_hover (1 + mu) must be below 1");
    for (int i = 0, ni = effects_input_count(); i < ENGINE_MAX_INPUTS; i++) {
        if (!c->input_given[i]) continue;
        if (i >= ni) return engine_error(err, n, ENGINE_EINVAL, "condition.inputs: no effect declares input %d", i);
        const effects_input *d = effects_input_get(i);
        if (!(isfinite(c->inputs[i]) && c->inputs[i] >= d->lo && c->inputs[i] <= d->hi))
            return engine_error(err, n, ENGINE_EINVAL, "condition.inputs.%s must be in [%g, %g] %s", d->name, d->lo,
                                d->hi, d->unit);
    }
    return 0;
}

double engine_alpha_tpp_deg(const engine_condition *c)
{
    if (c->has_alpha_tpp) return c->alpha_tpp_deg;
    if (!(c->mu > 0.0)) return 0.0;
    /* eq. 2.19: lambda = -mu tan(alpha) + C_T / (2 sqrt(lambda^2 + mu^2)) */
    double ti = c->ct / (2.0 * sqrt(c->lambda * c->lambda + c->mu * c->mu));
    return atan((ti - c->lambda) / c->mu) * 180.0 / M_PI;
}

/* ---------------------------------------------------------------- allocation */

static void *xcalloc(size_t n, size_t size, int *bad)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) *bad = 1;
    return p;
}

static int build_blade(blade_geometry *gout, const engine_rotor *r, int ns, int nc)
{
    const double R = r->radius_m;
    if (r->nsections == 0)
        return blade_build_uniform(gout, ns, nc, r->root_cutout, r->chord_m / R, r->thickness_ratio,
                                   r->twist_deg * M_PI / 180.0);
    int m = r->nsections, bad = 0;
    double *a = xcalloc((size_t)m * 5, sizeof *a, &bad);
    if (bad) return ENGINE_ENOMEM;
    for (int i = 0; i < m; i++) {
        double c = r->sec_chord_m[i] / R;
        a[i] = r->sec_r_m[i] / R;
        a[m + i] = r->sec_dr_m[i] / R;
        a[2 * m + i] = c;
        a[3 * m + i] = r->sec_twist_deg ? r->sec_twist_deg[i] * M_PI / 180.0 : 0.0;
        a[4 * m + i] =
            r->sec_area_m2 ? r->sec_area_m2[i] / (R * R) : blade_naca_area(1.0) * r->sec_thickness_ratio[i] * c * c;
    }
    int rc = blade_build_sections(gout, m, nc, a, a + m, a + 2 * m, a + 3 * m, a + 4 * m);
    free(a);
    return rc;
}

/* Prescribed loads onto the strips: linear interpolation in r (held constant
 * beyond the ends), SI N/m kept until the condition fixes the scale. */
static void map_loads(engine_workspace *ws, const engine_loads *l, double R)
{
    const blade_geometry *g = &ws->main;
    for (int s = 0; s < g->ns; s++) {
        double r = g->r[s] * R, vn, vd;
        if (r <= l->r_m[0]) {
            vn = l->normal_n_per_m[0];
            vd = l->inplane_n_per_m[0];
        } else if (r >= l->r_m[l->n - 1]) {
            vn = l->normal_n_per_m[l->n - 1];
            vd = l->inplane_n_per_m[l->n - 1];
        } else {
            int j = 0;
            while (l->r_m[j + 1] < r) j++;
            double f = (r - l->r_m[j]) / (l->r_m[j + 1] - l->r_m[j]);
            vn = (1 - f) * l->normal_n_per_m[j] + f * l->normal_n_per_m[j + 1];
            vd = (1 - f) * l->inplane_n_per_m[j] + f * l->inplane_n_per_m[j + 1];
        }
        ws->pl_n[s] = vn;
        ws->pl_d[s] = vd;
    }
}

static int validate_options(const engine_options *o, const engine_observer *obs, int nobs, char *err, size_t n)
{
    CHECK(nobs >= 1 && nobs <= ENGINE_MAX_OBSERVERS, "observers must number 1..4096");
    CHECK(obs, "observers are required");
    for (int i = 0; i < nobs; i++)
        CHECK(isfinite(obs[i].x_m) && isfinite(obs[i].y_m) && isfinite(obs[i].z_m), "observers must be finite");
    if (!o) return 0;
    CHECK(o->samples == 0 || (o->samples >= 16 && o->samples <= ENGINE_MAX_SAMPLES), "samples must be 16..16384");
    CHECK(o->spanwise >= 0 && o->spanwise <= ENGINE_MAX_SECTIONS, "options.spanwise must be 0..256");
    CHECK(o->chordwise >= 0 && o->chordwise <= MAX_CHORDWISE, "options.chordwise must be 0..64");
    CHECK(o->azimuth_steps == 0 || (o->azimuth_steps >= 64 && o->azimuth_steps <= MAX_AZIMUTH),
          "options.azimuth_steps must be 64..65536");
    CHECK(o->thickness_steps == 0 || (o->thickness_steps >= 64 && o->thickness_steps <= MAX_AZIMUTH),
          "options.thickness_steps must be 64..65536");
    CHECK(o->wake_revolutions >= 0 && o->wake_revolutions <= 32, "options.wake_revolutions must be 0..32");
    CHECK(o->span_refinement >= -1 && o->span_refinement <= 16, "options.span_refinement must be -1..16");
    CHECK(o->ground_level == 0 || o->ground_level == 1, "options.ground_level must be 0 or 1");
    CHECK(o->gust_response == 0 || o->gust_response == 1, "options.gust_response must be 0 (wagner) or 1 (kussner)");
    CHECK(o->bvi_chordwise >= 0 && o->bvi_chordwise <= BVI_CHORD_MAX, "options.bvi_chordwise must be 0..16");
    CHECK(o->thickness_model == ENGINE_THICKNESS_CHORDWISE || o->thickness_model == ENGINE_THICKNESS_COMPACT,
          "options.thickness_model must be compact or chordwise");
    if (o->loads) {
        const engine_loads *l = o->loads;
        CHECK(l->n >= 1 && l->n <= ENGINE_MAX_SECTIONS, "loads.r_m must have 1..256 entries");
        CHECK(l->r_m && l->normal_n_per_m && l->inplane_n_per_m, "loads needs r_m, normal_n_per_m, inplane_n_per_m");
        for (int i = 0; i < l->n; i++) {
            CHECK(finite_pos(l->r_m[i]), "loads.r_m must be positive");
            CHECK(isfinite(l->normal_n_per_m[i]) && isfinite(l->inplane_n_per_m[i]), "loads must be finite");
            if (i > 0) CHECK(l->r_m[i] > l->r_m[i - 1], "loads.r_m must increase");
        }
    }
    return 0;
}

static int alloc_hooks(engine_workspace *ws, int wake_revs, char *err, size_t n)
{
    int bad = 0;
    ws->hook_state = xcalloc((size_t)ws->neffects, sizeof *ws->hook_state, &bad);
    if (bad) return engine_error(err, n, ENGINE_ENOMEM, "out of memory (metrics or effect state)");
    for (int e = 0; e < ws->neffects; e++) {
        const effects_hooks *h = effects_get(e)->hooks;
        if (!h || !h->alloc) continue;
        int rc = h->alloc(&ws->hook_state[e], ws->blades, ws->main.ns, ws->main.r, ws->main.chord, ws->np, wake_revs,
                          err, n);
        if (rc) return rc;
    }
    return 0;
}

static int alloc_arrays(engine_workspace *ws)
{
    const int N = ws->N, np = ws->np, ns = ws->main.ns, nobs = ws->nobs;
    int bad = 0;
    ws->nk = np > ws->npt ? np : ws->npt;
    ws->nk = ws->nk > ws->npth ? ws->nk : ws->npth;
    size_t nk3 = (size_t)ws->nk + 3;
    double **k[] = {&ws->kt, &ws->kq, &ws->k1n, &ws->k2n, &ws->k1p, &ws->k2p, &ws->k1r, &ws->src, &ws->ld};
    for (size_t i = 0; i < sizeof k / sizeof k[0]; i++) *k[i] = xcalloc(nk3, sizeof(double), &bad);
    int bmax = ws->blades > ws->tail_blades ? ws->blades : ws->tail_blades;
    if (ws->has_stage[4]) bmax = ENGINE_MAX_BLADES; /* a source stage's rotor: up to 12 blades */
    ws->idx = xcalloc((size_t)bmax * N, sizeof *ws->idx, &bad);
    ws->w = xcalloc((size_t)bmax * 4 * N, sizeof *ws->w, &bad);
    ws->s1_th = xcalloc((size_t)N, sizeof(double), &bad);
    for (int k = 0; k < 4; k++) ws->sc[k] = xcalloc((size_t)N, sizeof(double), &bad);
    ws->s1_ld = xcalloc((size_t)N, sizeof(double), &bad);
    ws->s1_basis = xcalloc((size_t)NB * N, sizeof(double), &bad);
    ws->cs = xcalloc((size_t)np, sizeof(double), &bad);
    ws->sn = xcalloc((size_t)np, sizeof(double), &bad);
    ws->hc = xcalloc((size_t)EFFECTS_HARMONICS * np, sizeof(double), &bad);
    ws->hs = xcalloc((size_t)EFFECTS_HARMONICS * np, sizeof(double), &bad);
    ws->bf = xcalloc((size_t)NH * np, sizeof(double), &bad);
    ws->bd = xcalloc((size_t)NH * np, sizeof(double), &bad);
    double **g[] = {&ws->Nf, &ws->Nd, &ws->Df, &ws->Dd};
    for (size_t i = 0; i < sizeof g / sizeof g[0]; i++) *g[i] = xcalloc((size_t)np, sizeof(double), &bad);
    /* ones / zeros serve every rotor pass: the tail's npt steps may exceed np */
    ws->ones = xcalloc((size_t)ws->nk, sizeof(double), &bad);
    ws->zeros = xcalloc((size_t)ws->nk, sizeof(double), &bad);
    double **sec[] = {&ws->pl_n, &ws->pl_d, &ws->wn, &ws->wd, &ws->wb};
    for (size_t i = 0; i < sizeof sec / sizeof sec[0]; i++) *sec[i] = xcalloc((size_t)ns, sizeof(double), &bad);
    ws->obs = xcalloc((size_t)3 * nobs, sizeof(double), &bad);
    ws->img = xcalloc((size_t)3 * nobs, sizeof(double), &bad);
    ws->total = xcalloc((size_t)nobs * N, sizeof(double), &bad);
    for (int c = 0; c < ENGINE_NCOMP; c++) ws->comp[c] = xcalloc((size_t)nobs * N, sizeof(double), &bad);
    ws->metrics = xcalloc((size_t)nobs, sizeof *ws->metrics, &bad);
    for (int s = 0; s < 2; s++) ws->th_cache[s] = xcalloc((size_t)nobs * N, sizeof(double), &bad);
    ws->dlift = xcalloc((size_t)ws->blades * np * ns, sizeof(double), &bad);
    ws->ddrag = xcalloc((size_t)ws->blades * np * ns, sizeof(double), &bad);
    ws->dlt = xcalloc((size_t)ws->blades * np * ns * 4, sizeof(double), &bad);
    if (ws->bvi_nc) ws->bvi_cl = xcalloc((size_t)ws->bvi_nc * ws->blades * np * ns * 4, sizeof(double), &bad);
    ws->cn_m2 = xcalloc((size_t)np * ns, sizeof(double), &bad);
    if (ws->chordwise) {
        ws->csth = xcalloc((size_t)ws->npth, sizeof(double), &bad);
        ws->snth = xcalloc((size_t)ws->npth, sizeof(double), &bad);
        ws->thc = xcalloc((size_t)ws->Nth, sizeof(double), &bad);
    }
    if (ws->has_tail) {
        ws->cst = xcalloc((size_t)ws->npt, sizeof(double), &bad);
        ws->snt = xcalloc((size_t)ws->npt, sizeof(double), &bad);
    }
    if (ws->has_tail)
        for (int s = 0; s < 2; s++) ws->tail_cache[s] = xcalloc((size_t)nobs * N, sizeof(double), &bad);
    if (ws->tail_place || ws->has_stage[4]) {
        ws->tail_rec = xcalloc((size_t)N, sizeof(double), &bad);
        ws->tsum = xcalloc((size_t)nobs * N, sizeof(double), &bad);
        ws->trest = xcalloc((size_t)N, sizeof(double), &bad);
        ws->tcoh = xcalloc((size_t)N / 2 + 1, 1, &bad);
    }
    size_t geo =
        (size_t)2 * nobs * ns * ((size_t)N * (sizeof(int) + 4 * sizeof(double)) + (size_t)GEO_NK * np * sizeof(double));
    if (N % ws->blades == 0 && geo <= GEO_MAX_BYTES) {
        ws->has_geo = 1;
        for (int s = 0; s < 2; s++) {
            ws->geo_idx[s] = xcalloc((size_t)nobs * ns * N, sizeof(int), &bad);
            ws->geo_w[s] = xcalloc((size_t)nobs * ns * 4 * N, sizeof(double), &bad);
            ws->geo_k[s] = xcalloc((size_t)nobs * ns * GEO_NK * np, sizeof(double), &bad);
        }
    }
    size_t bytes = (size_t)NB * nobs * N * sizeof(double);
    if (!ws->has_loads && 3 * bytes <= ENGINE_BASIS_MAX_BYTES) {
        ws->has_basis = 1;
        for (int s = 0; s < 2; s++) ws->basis_cache[s] = xcalloc((size_t)NB * nobs * N, sizeof(double), &bad);
        ws->basis_out = xcalloc((size_t)NB * nobs * N, sizeof(double), &bad);
    }
    return bad ? ENGINE_ENOMEM : 0;
}

static void fill_grids(engine_workspace *ws)
{
    for (int i = 0; i < ws->np; i++) {
        double a = 2.0 * M_PI * i / ws->np;
        ws->cs[i] = cos(a);
        ws->sn[i] = sin(a);
    }
    for (int i = 0; i < ws->nk; i++) ws->ones[i] = 1.0;
    for (int i = 0; ws->chordwise && i < ws->npth; i++) {
        ws->csth[i] = cos(2.0 * M_PI * i / ws->npth);
        ws->snth[i] = sin(2.0 * M_PI * i / ws->npth);
    }
    for (int i = 0; i < ws->npt; i++) {
        double a = 2.0 * M_PI * i / ws->npt;
        ws->cst[i] = cos(a);
        ws->snt[i] = sin(a);
    }
    loading_tables(ws->np, ws->hc, ws->hs);
    for (int j = 0; j < NH; j++)
        loading_basis(j, ws->np, ws->hc, ws->hs, ws->bf + (size_t)j * ws->np, ws->bd + (size_t)j * ws->np);
}

/* The buffers of the hook stages any registered effect has (none without
 * such effects: a workspace of the built-in model alone carries nothing). */
static int alloc_stages(engine_workspace *ws, bvi_workspace *bw)
{
    int bad = 0;
    const size_t np = (size_t)ws->np, ns = (size_t)ws->main.ns;
    if (ws->has_stage[0]) {
        ws->bl_pitch = xcalloc((size_t)ws->blades * np * ns, sizeof(double), &bad);
        ws->bl_dz = xcalloc(np * ns, sizeof(double), &bad);
        ws->bl_slope = xcalloc(np * ns, sizeof(double), &bad);
        ws->bl_prev = xcalloc(2 * np * ns, sizeof(double), &bad);
        ws->mv = xcalloc(ns * 6 * np, sizeof(double), &bad);
        if (ws->chordwise) ws->thmv = xcalloc((size_t)ws->thg.ns * 6 * ws->npth, sizeof(double), &bad);
        /* peak of the nominal (hover) bound circulation load_w / r */
        for (int s = 1; s < ws->main.ns; s++)
            if (ws->main.load_w[s] / ws->main.r[s] > ws->main.load_w[ws->s_peak] / ws->main.r[ws->s_peak])
                ws->s_peak = s;
    }
    if (bw && (ws->has_stage[0] || ws->has_stage[1] || ws->has_stage[2] || ws->has_stage[3])) {
        ws->bnaz = bvi_azimuths(bw);
        ws->bnodes = bvi_wake_nodes(bw);
        const size_t na = (size_t)ws->bnaz, nn = (size_t)ws->bnodes;
        double **a[] = {&ws->g_mul, &ws->g_add, &ws->t_ztip, &ws->t_za, &ws->t_zb};
        for (size_t k = 0; k < sizeof a / sizeof a[0]; k++) *a[k] = xcalloc(na, sizeof(double), &bad);
        ws->w_dx = xcalloc(nn * na, sizeof(double), &bad);
        ws->w_dy = xcalloc(nn * na, sizeof(double), &bad);
        ws->w_dz = xcalloc(nn * na, sizeof(double), &bad);
        ws->w_age = xcalloc(nn, sizeof(double), &bad);
        ws->c_age = xcalloc(nn, sizeof(double), &bad);
        ws->c_rc = xcalloc(nn, sizeof(double), &bad);
        for (int k = 0; !bad && k < ws->bnodes; k++) ws->w_age[k] = bvi_node_age(bw, k);
        for (int k = 0; !bad && k + 1 < ws->bnodes; k++) ws->c_age[k] = bvi_segment_age(bw, k);
    }
    return bad ? ENGINE_ENOMEM : 0;
}

engine_workspace *engine_workspace_alloc(const engine_rotor *rotor, const engine_observer *obs, int nobs,
                                         const engine_options *opt, char *err, size_t n)
{
    if (engine_rotor_validate(rotor, err, n) || validate_options(opt, obs, nobs, err, n)) return NULL;
    engine_options o = {0};
    if (opt) o = *opt;
    engine_workspace *ws = calloc(1, sizeof *ws);
    if (!ws) {
        engine_error(err, n, ENGINE_ENOMEM, "out of memory");
        return NULL;
    }
    /* From here no effect can be registered until the free: the counts stay. */
    effects_workspace_acquire();
    ws->acquired = 1;
    ws->neffects = effects_count();
    ws->nparams = effects_param_count();
    for (int e = 0; e < ws->neffects; e++) {
        const effects_hooks *h = effects_get(e)->hooks;
        if (!h) continue;
        ws->has_stage[0] |= h->blade != NULL;
        ws->has_stage[1] |= h->circulation != NULL;
        ws->has_stage[2] |= h->wake != NULL;
        ws->has_stage[3] |= h->core != NULL;
        ws->has_stage[4] |= h->source != NULL;
    }
    ws->blades = rotor->blades;
    ws->R = rotor->radius_m;
    ws->N = o.samples ? o.samples : DEF_SAMPLES;
    ws->np = o.azimuth_steps ? o.azimuth_steps : (ws->N > DEF_AZIMUTH ? ws->N : DEF_AZIMUTH);
    ws->np = (ws->np + ws->blades - 1) / ws->blades * ws->blades; /* a multiple of b (bvi.h) */
    ws->chordwise = o.thickness_model == ENGINE_THICKNESS_CHORDWISE;
    ws->nobs = ws->nobs_cap = nobs;
    ws->has_loads = o.loads != NULL;
    ws->ground_level = o.ground_level;
    ws->bvi_nc = o.bvi_chordwise;
    if (ws->bvi_nc) bvi_chord_rule(ws->bvi_nc, ws->bvi_cx, ws->bvi_cw);
    int ns = o.spanwise ? o.spanwise : DEF_SPANWISE, nc = o.chordwise ? o.chordwise : DEF_CHORDWISE;
    if (!ws->chordwise) nc = 1;
    int bad = build_blade(&ws->main, rotor, ns, 1) != 0;
    if (!bad && ws->chordwise) bad = build_blade(&ws->thg, rotor, o.spanwise ? o.spanwise : DEF_TH_SPANWISE, nc) != 0;
    int nth = o.thickness_steps ? o.thickness_steps : DEF_TH_AZIMUTH;
    ws->npth = nth;
    ws->Nth = nth > ws->N ? ws->N : nth;
    if (!bad && rotor->tail.present) {
        const engine_tail_rotor *t = &rotor->tail;
        ws->has_tail = 1;
        ws->tail = *t;
        ws->tail_blades = t->blades;
        ws->npt = TAIL_AZIMUTH;
        const double bpf = t->speed_ratio * t->blades; /* tail blade passages per main revolution */
        ws->tail_place = fabs(bpf - nearbyint(bpf)) > 1e-9 * bpf;
        bad = blade_build_uniform(&ws->tailg, TAIL_SPANWISE, 1, t->root_cutout, t->chord_m / t->radius_m,
                                  t->thickness_ratio, 0.0) != 0;
        if (!bad) blade_scale(&ws->tailg, t->radius_m / ws->R);
    }
    if (bad || alloc_arrays(ws)) {
        engine_workspace_free(ws);
        engine_error(err, n, ENGINE_ENOMEM, "out of memory");
        return NULL;
    }
    fill_grids(ws);
    for (int i = 0; i < nobs; i++) {
        ws->obs[3 * i] = obs[i].x_m / ws->R;
        ws->obs[3 * i + 1] = obs[i].y_m / ws->R;
        ws->obs[3 * i + 2] = obs[i].z_m / ws->R;
    }
    if (ws->has_loads) map_loads(ws, o.loads, ws->R);
    ws->mws = metrics_alloc(ws->N);
    if ((ws->tail_place || ws->has_stage[4]) && !(ws->tplace = metrics_placer_alloc(ws->N))) {
        engine_workspace_free(ws);
        engine_error(err, n, ENGINE_ENOMEM, "out of memory (tail rotor record)");
        return NULL;
    }
    if (ws->chordwise && ws->Nth < ws->N) ws->up = metrics_upsampler_alloc(ws->Nth, ws->N);
    if (!ws->mws || (ws->chordwise && ws->Nth < ws->N && !ws->up)) {
        engine_workspace_free(ws);
        engine_error(err, n, ENGINE_ENOMEM, "out of memory (metrics or effect state)");
        return NULL;
    }
    if (alloc_hooks(ws, o.wake_revolutions ? o.wake_revolutions : DEF_WAKE_REVS, err, n)) {
        engine_workspace_free(ws); /* the hook's message */
        return NULL;
    }
    bvi_workspace *bw = bvi_effect_workspace(ws->hook_state[EFFECTS_BVI]);
    double refine = o.span_refinement < 0 ? 0.0 : (o.span_refinement ? o.span_refinement : DEF_SPAN_REFINE);
    if (bw && (bvi_set_indicial(bw, o.gust_response ? INDICIAL_KUSSNER : INDICIAL_WAGNER, err, n) ||
               bvi_set_span_refinement(bw, refine, err, n))) {
        engine_workspace_free(ws);
        return NULL;
    }
    if (bw) {
        ws->vtx_nodes = bvi_wake_nodes(bw);
        ws->vtx = calloc((size_t)5 * ws->blades * ws->vtx_nodes, sizeof(double));
        if (!ws->vtx) {
            engine_workspace_free(ws);
            engine_error(err, n, ENGINE_ENOMEM, "out of memory (tip vortex)");
            return NULL;
        }
    }
    if (alloc_stages(ws, bw)) {
        engine_workspace_free(ws);
        engine_error(err, n, ENGINE_ENOMEM, "out of memory (effect hook buffers)");
        return NULL;
    }
    return ws;
}

void engine_workspace_free(engine_workspace *ws)
{
    if (!ws) return;
    if (ws->hook_state) {
        for (int e = 0; e < ws->neffects; e++) {
            const effects_hooks *h = effects_get(e)->hooks;
            if (h && h->free && ws->hook_state[e]) h->free(ws->hook_state[e]);
        }
        free(ws->hook_state);
    }
    metrics_free(ws->mws);
    metrics_placer_free(ws->tplace);
    metrics_upsampler_free(ws->up);
    blade_free(&ws->main);
    blade_free(&ws->thg);
    free(ws->csth);
    free(ws->snth);
    free(ws->thc);
    blade_free(&ws->tailg);
    void *p[] = {ws->cst,
                 ws->tail_rec,
                 ws->tsum,
                 ws->trest,
                 ws->tcoh,
                 ws->snt,
                 ws->obs,
                 ws->img,
                 ws->cs,
                 ws->sn,
                 ws->hc,
                 ws->hs,
                 ws->bf,
                 ws->bd,
                 ws->Nf,
                 ws->Nd,
                 ws->Df,
                 ws->Dd,
                 ws->ones,
                 ws->zeros,
                 ws->pl_n,
                 ws->pl_d,
                 ws->wn,
                 ws->wd,
                 ws->wb,
                 ws->kt,
                 ws->kq,
                 ws->k1n,
                 ws->k2n,
                 ws->k1p,
                 ws->k2p,
                 ws->k1r,
                 ws->src,
                 ws->ld,
                 ws->idx,
                 ws->w,
                 ws->s1_th,
                 ws->s1_ld,
                 ws->s1_basis,
                 ws->total,
                 ws->metrics,
                 ws->th_cache[0],
                 ws->th_cache[1],
                 ws->basis_cache[0],
                 ws->basis_cache[1],
                 ws->basis_out,
                 ws->dlift,
                 ws->ddrag,
                 ws->dlt,
                 ws->bvi_cl,
                 ws->geo_idx[0],
                 ws->geo_idx[1],
                 ws->geo_w[0],
                 ws->geo_w[1],
                 ws->geo_k[0],
                 ws->geo_k[1],
                 ws->tail_cache[0],
                 ws->tail_cache[1],
                 ws->cn_m2,
                 ws->vtx,
                 ws->bl_pitch,
                 ws->bl_dz,
                 ws->bl_slope,
                 ws->bl_prev,
                 ws->mv,
                 ws->thmv,
                 ws->g_mul,
                 ws->g_add,
                 ws->w_dx,
                 ws->w_dy,
                 ws->w_dz,
                 ws->w_age,
                 ws->c_age,
                 ws->c_rc,
                 ws->t_ztip,
                 ws->t_za,
                 ws->t_zb};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++) free(p[i]);
    for (int c = 0; c < ENGINE_NCOMP; c++) free(ws->comp[c]);
    for (int k = 0; k < 4; k++) free(ws->sc[k]);
    if (ws->acquired) effects_workspace_release();
    free(ws);
}

/* ---------------------------------------------------------------- rotor pass */

/* One rotor's sources for an observer pass. */
typedef struct {
    const blade_geometry *g;
    int blades, np;
    const fwh_frame *f;
    const double *cs, *sn;
    int chordwise;
    const double *wn, *wd;           /* [ns] normal / drag force per span scale, or NULL */
    const double *Nf, *Nd, *Df, *Dd; /* [np] azimuth dependence and d/dphi */
    const double *wb;                /* [ns] unit-basis force scale, or NULL */
    const double *dlift;             /* [blades][ns]{dL, dL/dphi, dD, dD/dphi}[np] (prepare_dlift), or NULL */
    int nq;                          /* observer samples per revolution of the output */
    const double *mv;                /* [ns][6][np] section motion (blade hooks), or NULL: fixed blades */
    double span;                     /* observer time the nq samples cover; 0: one revolution (2 pi) */
    int bnc;                         /* chordwise points of the bvi dipole (0: compact; bvi_chord.h) */
    const double *bcx;               /* [bnc] its nodes (the weights are in bcl) */
    const double *bcl;               /* [bnc][blades][ns]{dL, dL', dD, dD'}[np] the nodes' loads */
} rotor_pass;

/* The kernels of strip s (motion of the blade hooks when rp->mv). */
static void strip_kernel(const rotor_pass *rp, const fwh_medium *med, const double x[3], int s, double xi, double zeta,
                         const fwh_kernel_out *out)
{
    const blade_geometry *g = rp->g;
    if (!rp->mv) {
        fwh_kernel(rp->f, med, x, g->r[s], xi, zeta, rp->cs, rp->sn, rp->np, 0.0, out);
        return;
    }
    const double *m = rp->mv + (size_t)s * 6 * rp->np;
    const size_t k = (size_t)rp->np;
    const fwh_motion mo = {m, m + k, m + 2 * k, m + 3 * k, m + 4 * k, m + 5 * k};
    fwh_kernel_moving(rp->f, med, x, g->r[s], xi, zeta, rp->cs, rp->sn, rp->np, 0.0, &mo, out);
}

/* The condition-level geometry of one observer's load strips (see
 * struct engine_workspace: geo_*): NULL = compute the kernels here. */
typedef struct {
    int *idx;  /* [ns][N] blade-1 stencil */
    double *w; /* [ns][4 N] */
    double *k; /* [ns][GEO_NK][np]: k1n, k2n, k1p, k2p - rate k1r */
    int ready; /* 1: read it; 0: fill it */
} geo_view;

typedef struct {
    double *th, *ld, *bvi, *basis; /* accumulate [N] ([NB][N] for basis); NULL = skip */
    geo_view geo;                  /* main rotor only; geo.idx NULL = none */
} pass_out;

/* Blade m's signal is blade 1's shifted by m nq / blades samples when the
 * nq samples span exactly one revolution of the rotor (the main rotor over
 * its revolution, or a placed tail rotor over its own: tail_observer). */
static int shift_mode(const engine_workspace *ws, const rotor_pass *rp)
{
    (void)ws;
    if (rp->nq % rp->blades) return 0;
    if (rp->span > 0.0) return fabs(rp->span * rp->f->rate - 2.0 * M_PI) <= 1e-12 * 2.0 * M_PI;
    return rp->f->rate == 1.0;
}

/* Stencils of one element (times t): blade 1 only (shift mode) or every blade. */
static void element_stencils(const rotor_pass *rp, int shift, const double *t, int *idx, double *w)
{
    const int N = rp->nq, nb = shift ? 1 : rp->blades;
    const double period = 2.0 * M_PI / rp->f->rate, span = rp->span > 0.0 ? rp->span : 2.0 * M_PI;
    for (int m = 0; m < nb; m++)
        fwh_stencil(t, rp->np, period, period * m / rp->blades, span / N, N, idx + (size_t)m * N,
                    w + (size_t)m * 4 * N);
}

/* A source that depends on azimuth only: into the blade-1 accumulator
 * (shift mode) or into acc for all blades. */
static void apply_sym(const rotor_pass *rp, int shift, const int *idx, const double *w, double *src, double *acc)
{
    const int N = rp->nq, nb = shift ? 1 : rp->blades;
    fwh_pad(src, rp->np);
    for (int m = 0; m < nb; m++) fwh_apply(idx + (size_t)m * N, w + (size_t)m * 4 * N, N, src, acc);
}

/* Blade m's own source into out. */
static void apply_blade(const rotor_pass *rp, int shift, int m, const int *idx, const double *w, double *src,
                        double *out)
{
    const int N = rp->nq;
    fwh_pad(src, rp->np);
    if (!shift) {
        fwh_apply(idx + (size_t)m * N, w + (size_t)m * 4 * N, N, src, out);
        return;
    }
    /* blade m at output sample k uses blade 1's stencil at k + off */
    const int off = m * (N / rp->blades);
    fwh_apply(idx + off, w + 4 * (size_t)off, N - off, src, out);
    if (off) fwh_apply(idx, w, off, src, out + (N - off));
}

static void fold(const engine_workspace *ws, const rotor_pass *rp, int shift, const double *s1, double *out)
{
    (void)ws;
    const int N = rp->nq, nb = shift ? rp->blades : 1, step = N / rp->blades;
    for (int m = 0; m < nb; m++) {
        int off = m * step;
        for (int k = 0; k < N - off; k++) out[k] += s1[k + off];
        for (int k = N - off; k < N; k++) out[k] += s1[k + off - N];
    }
}

/* Loading source of strip s from the loads' azimuth dependence; kernels k
 * = {k1n, k2n, k1p, k2p - rate k1r}. */
static void load_source(const rotor_pass *rp, double wn, double wd, double dr, const double *Nf, const double *Nd,
                        const double *Df, const double *Dd, const double *const *k, double *src)
{
    const double s = rp->f->rate;
    const double *k1n = k[0], *k2n = k[1], *k1p = k[2], *k2q = k[3];
    for (int i = 0; i < rp->np; i++) {
        double N = wn * Nf[i], Ndot = s * wn * Nd[i], D = wd * Df[i], Ddot = s * wd * Dd[i];
        /* l = -N e3 + D e_phi (on the fluid), dl/dtau = -N' e3 + D' e_phi - s D e_r */
        src[i] = dr * (-Ndot * k1n[i] - N * k2n[i] + Ddot * k1p[i] + D * k2q[i]);
    }
}

/* Wake-induced loads of blade m, strip s: l = -dL e3 + dD e_phi on the fluid
 * (dD the in-plane force opposing the blade's motion, as load_source's D).
 * dlt holds [blades][ns]{dL, dL', dD, dD'}[np] prepared once per evaluation;
 * k = {k1n, k2n, k1p, k2p - rate k1r}. */
static void bvi_source(const rotor_pass *rp, int m, int s, double dr, const double *const *k, double *src)
{
    const int np = rp->np;
    const double *L = rp->dlift + ((size_t)m * rp->g->ns + s) * 4 * np, *Ld = L + np, *D = Ld + np, *Dd = D + np;
    const double a = -dr * rp->f->rate, b = -dr, c = dr * rp->f->rate;
    const double *k1n = k[0], *k2n = k[1], *k1p = k[2], *k2q = k[3];
    for (int i = 0; i < np; i++)
        src[i] = a * Ld[i] * k1n[i] + b * L[i] * k2n[i] + c * Dd[i] * k1p[i] + dr * D[i] * k2q[i];
}

/* 4th-order periodic central difference in azimuth of L[np] into Ld. */
static void periodic_derivative(const double *L, int np, double *Ld)
{
    const double k = np / (2.0 * M_PI * 12.0);
    Ld[0] = k * (8.0 * (L[1] - L[np - 1]) - (L[2] - L[np - 2]));
    Ld[1] = k * (8.0 * (L[2] - L[0]) - (L[3] - L[np - 1]));
    for (int i = 2; i < np - 2; i++) Ld[i] = k * (8.0 * (L[i + 1] - L[i - 1]) - (L[i + 2] - L[i - 2]));
    Ld[np - 2] = k * (8.0 * (L[np - 1] - L[np - 3]) - (L[0] - L[np - 4]));
    Ld[np - 1] = k * (8.0 * (L[0] - L[np - 2]) - (L[1] - L[np - 3]));
}

/* Transpose the hooks' dlift and ddrag [blades][np][ns] into
 * [blades][ns]{dL, dL', dD, dD'}[np]. */
static void prepare_dlift(engine_workspace *ws)
{
    const int np = ws->np, ns = ws->main.ns;
    for (int m = 0; m < ws->blades; m++)
        for (int s = 0; s < ns; s++) {
            double *L = ws->dlt + ((size_t)m * ns + s) * 4 * np, *D = L + 2 * np;
            const double *src = ws->dlift + (size_t)m * np * ns + s, *srd = ws->ddrag + (size_t)m * np * ns + s;
            for (int i = 0; i < np; i++) {
                L[i] = src[(size_t)i * ns];
                D[i] = srd[(size_t)i * ns];
            }
            periodic_derivative(L, np, L + np);
            periodic_derivative(D, np, D + np);
        }
}

/* The chordwise nodes' loads (bvi_chord.h) from dlt, once per evaluation:
 * bvi_cl. ue1: the free stream along e1 (mu cos alpha); the air passes the
 * section at r - u . e_phi = r + ue1 sin psi (e_phi = -sin e1 + cos e2). */
static void prepare_chord(engine_workspace *ws, double ue1)
{
    const int np = ws->np, ns = ws->main.ns;
    const size_t blk = (size_t)4 * np;
    for (int c = 0; c < ws->bvi_nc; c++)
        for (int m = 0; m < ws->blades; m++)
            for (int s = 0; s < ns; s++) {
                const bvi_chord_node nd = {
                    bvi_chord_xi(ws->bvi_cx[c], ws->main.chord[s]), ws->main.r[s], 1.0, ue1, BVI_UT_MIN, ws->bvi_cw[c]};
                const size_t o = (size_t)m * ns + s;
                bvi_chord_loads(&nd, np, ws->cs, ws->sn, ws->dlt + o * blk,
                                ws->bvi_cl + ((size_t)c * ws->blades * ns + o) * blk);
            }
}

/* The wake-induced dipole of strip s distributed over the chord: each node's
 * loads (prepare_chord) through its kernels and stencils at its own chord
 * offset, into acc. Runs after the strip's other sources (it reuses the
 * kernel scratch). */
static void bvi_chord_strip(engine_workspace *ws, const rotor_pass *rp, const fwh_medium *med, const double x[3], int s,
                            int shift, double *acc)
{
    const int np = rp->np;
    double *kk[GEO_NK] = {ws->k1n, ws->k2n, ws->k1p, ws->k2p};
    const fwh_kernel_out full = {ws->kt, NULL, kk[0], kk[1], kk[2], kk[3], ws->k1r};
    const double rate = rp->f->rate;
    rotor_pass rn = *rp;
    for (int c = 0; c < rp->bnc; c++) {
        strip_kernel(rp, med, x, s, bvi_chord_xi(rp->bcx[c], rp->g->chord[s]), 0.0, &full);
        for (int i = 0; i < np; i++) kk[3][i] -= rate * ws->k1r[i];
        element_stencils(rp, shift, ws->kt, ws->idx, ws->w);
        rn.dlift = rp->bcl + (size_t)c * rp->blades * rp->g->ns * 4 * np;
        for (int m = 0; m < rp->blades; m++) {
            bvi_source(&rn, m, s, rp->g->dr[s], (const double *const *)kk, ws->src);
            apply_blade(rp, shift, m, ws->idx, ws->w, ws->src, acc);
        }
    }
}

/* All of one rotor's contributions at observer x (accumulated into o). */
static void rotor_observer(engine_workspace *ws, const rotor_pass *rp, const fwh_medium *med, const double x[3],
                           const pass_out *o)
{
    const blade_geometry *g = rp->g;
    const int N = rp->nq, np = rp->np, shift = shift_mode(ws, rp);
    const int want_axis = o->ld || o->bvi || o->basis || (o->th && !rp->chordwise);
    const int compact_th = o->th && !rp->chordwise;
    const int use_geo = o->geo.idx != NULL && shift;
    memset(ws->s1_th, 0, sizeof(double) * N);
    memset(ws->s1_ld, 0, sizeof(double) * N);
    if (o->basis) memset(ws->s1_basis, 0, sizeof(double) * NB * N);
    fwh_kernel_out thin = {ws->kt, ws->kq, NULL, NULL, NULL, NULL, NULL};
    for (int s = 0; s < g->ns; s++) {
        const double dr = g->dr[s];
        if (want_axis) {
            const int *idx = ws->idx;
            const double *w = ws->w;
            double *kk[GEO_NK] = {ws->k1n, ws->k2n, ws->k1p, ws->k2p};
            if (use_geo) {
                idx = o->geo.idx + (size_t)s * N;
                w = o->geo.w + (size_t)s * 4 * N;
                for (int j = 0; j < GEO_NK; j++) kk[j] = o->geo.k + ((size_t)s * GEO_NK + j) * np;
            }
            if (!use_geo || !o->geo.ready) {
                fwh_kernel_out full = {ws->kt, compact_th ? ws->kq : NULL, kk[0], kk[1], kk[2], kk[3], ws->k1r};
                strip_kernel(rp, med, x, s, 0.0, 0.0, &full);
                const double rate = rp->f->rate;
                for (int i = 0; i < np; i++) kk[3][i] -= rate * ws->k1r[i];
                element_stencils(rp, shift, ws->kt, (int *)idx, (double *)w);
            } else if (compact_th) {
                strip_kernel(rp, med, x, s, 0.0, 0.0, &thin);
            }
            const double *const *kc = (const double *const *)kk;
            /* thickness and loading into one output (the tail rotor): one source, one resampling */
            const int merge = compact_th && o->th == o->ld && rp->wn;
            if (compact_th) {
                const double v = g->area[s] * dr;
                for (int i = 0; i < np; i++) ws->src[i] = v * ws->kq[i];
                if (!merge) apply_sym(rp, shift, idx, w, ws->src, ws->s1_th);
            }
            if (o->ld && rp->wn) {
                load_source(rp, rp->wn[s], rp->wd[s], dr, rp->Nf, rp->Nd, rp->Df, rp->Dd, kc, ws->ld);
                if (merge)
                    for (int i = 0; i < np; i++) ws->ld[i] += ws->src[i];
                apply_sym(rp, shift, idx, w, ws->ld, ws->s1_ld);
            }
            if (o->basis)
                for (int j = 0; j < NB; j++) {
                    const double *f = ws->bf + (size_t)(j % NH) * np, *fd = ws->bd + (size_t)(j % NH) * np;
                    if (j < NH)
                        load_source(rp, rp->wb[s], 0.0, dr, f, fd, ws->zeros, ws->zeros, kc, ws->src);
                    else
                        load_source(rp, 0.0, rp->wb[s], dr, ws->zeros, ws->zeros, f, fd, kc, ws->src);
                    apply_sym(rp, shift, idx, w, ws->src, ws->s1_basis + (size_t)j * N);
                }
            if (o->bvi && rp->dlift && rp->bnc)
                bvi_chord_strip(ws, rp, med, x, s, shift, o->bvi);
            else if (o->bvi && rp->dlift)
                for (int m = 0; m < rp->blades; m++) {
                    bvi_source(rp, m, s, dr, kc, ws->src);
                    apply_blade(rp, shift, m, idx, w, ws->src, o->bvi);
                }
        }
        if (o->th && rp->chordwise)
            for (int c = 0; c < g->nc; c++) {
                const int e = s * g->nc + c;
                strip_kernel(rp, med, x, s, g->cell_xi[e], g->cell_zeta[e], &thin);
                element_stencils(rp, shift, ws->kt, ws->idx, ws->w);
                const double v = g->cell_vol[e];
                for (int i = 0; i < np; i++) ws->src[i] = v * ws->kq[i];
                apply_sym(rp, shift, ws->idx, ws->w, ws->src, ws->s1_th);
            }
    }
    if (o->th) fold(ws, rp, shift, ws->s1_th, o->th);
    if (o->ld) fold(ws, rp, shift, ws->s1_ld, o->ld);
    if (o->basis)
        for (int j = 0; j < NB; j++) fold(ws, rp, shift, ws->s1_basis + (size_t)j * N, o->basis + (size_t)j * N);
}

/* ---------------------------------------------------------------- evaluation */

typedef struct {
    double mu, mh, ct, alpha, rho, a0, scale_p, scale_f;
    fwh_medium med;
    fwh_frame frame;
    int on[EFFECTS_NBUILTIN];
    const double *params;
    int bvi_loads;
    int src_on; /* the source stage added a rotor (effects.h) */
} eval_ctx;

static void setup_ctx(engine_workspace *ws, const engine_condition *c, const double *params,
                      const unsigned char *effects, eval_ctx *x)
{
    x->mu = c->mu;
    x->mh = c->mach_hover;
    x->ct = c->ct;
    x->alpha = engine_alpha_tpp_deg(c) * M_PI / 180.0;
    x->rho = c->density_kg_m3;
    x->a0 = c->sound_speed_m_s;
    double omr = x->mh * x->a0;
    x->scale_p = x->rho * omr * omr;
    x->scale_f = x->rho * omr * omr * ws->R;
    x->med.u[0] = x->mu * cos(x->alpha);
    x->med.u[1] = 0.0;
    x->med.u[2] = x->mu * sin(x->alpha);
    x->med.c = 1.0 / x->mh;
    fwh_frame f = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.0};
    x->frame = f;
    for (int e = 0; e < EFFECTS_NBUILTIN; e++) x->on[e] = effects[e] != 0;
    x->params = params;
    x->bvi_loads = 0;
    x->src_on = 0;
}

static void check_key(engine_workspace *ws, const eval_ctx *x, const engine_condition *c)
{
    double key[5] = {c->mu, c->mach_hover, c->ct, x->alpha, ws->has_loads ? x->scale_f : 0.0};
    if (ws->key_ok && memcmp(key, ws->key, sizeof key) == 0) return;
    memcpy(ws->key, key, sizeof key);
    ws->key_ok = 1;
    ws->key_evals = 0;
    ws->th_ok[0] = ws->th_ok[1] = 0;
    ws->basis_ok[0] = ws->basis_ok[1] = 0;
    ws->geo_ok[0] = ws->geo_ok[1] = 0;
    ws->tail_ok[0] = ws->tail_ok[1] = 0;
    ws->bout_ok = 0;
}

/* Section load scales and azimuth series for this evaluation. */
static void setup_loads(engine_workspace *ws, const eval_ctx *x)
{
    const blade_geometry *g = &ws->main;
    const double fnom = M_PI * x->ct / ws->blades; /* nominal thrust per blade, rho (Omega R)^2 R^2 */
    for (int s = 0; s < g->ns; s++) ws->wb[s] = fnom * g->load_w[s];
    if (ws->has_loads) {
        for (int s = 0; s < g->ns; s++) {
            ws->wn[s] = ws->pl_n[s] / x->scale_f;
            ws->wd[s] = ws->pl_d[s] / x->scale_f;
        }
        memcpy(ws->Nf, ws->ones, sizeof(double) * ws->np);
        memcpy(ws->Df, ws->ones, sizeof(double) * ws->np);
        memset(ws->Nd, 0, sizeof(double) * ws->np);
        memset(ws->Dd, 0, sizeof(double) * ws->np);
        return;
    }
    memcpy(ws->wn, ws->wb, sizeof(double) * g->ns);
    memcpy(ws->wd, ws->wb, sizeof(double) * g->ns);
    loading_series(x->params + EFFECTS_P_T0, ws->np, ws->hc, ws->hs, ws->Nf, ws->Nd);
    loading_series(x->params + EFFECTS_P_D0, ws->np, ws->hc, ws->hs, ws->Df, ws->Dd);
}

/* ---- the hook stages (effects.h, issue 15) ---- */

enum { ST_BLADE, ST_CIRC, ST_WAKE, ST_CORE, ST_SOURCE };

static int any_nonzero(const double *a, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (a[k] != 0.0) return 1;
    return 0;
}

/* Calls stage st's hook of every effect that is on, in registry order: the
 * number of hooks run (>= 0) or the first failure's status. */
static int stage(engine_workspace *ws, int st, effects_context *ctx, const unsigned char *effects, void *arg, char *err,
                 size_t n)
{
    if (!ws->has_stage[st]) return 0;
    int ran = 0;
    for (int e = 0, p0 = EFFECTS_NCORE; e < ws->neffects; p0 += effects_get(e)->nparams, e++) {
        const effects_hooks *h = effects_get(e)->hooks;
        if (!h || !effects[e]) continue;
        void *state = ws->hook_state[e];
        ctx->param0 = p0;
        ctx->input0 = effects_input_first(e);
        int rc = 0;
        switch (st) {
        case ST_BLADE:
            if (!h->blade) continue;
            rc = h->blade(state, ctx, arg, err, n);
            break;
        case ST_CIRC:
            if (!h->circulation) continue;
            rc = h->circulation(state, ctx, arg, err, n);
            break;
        case ST_WAKE:
            if (!h->wake) continue;
            rc = h->wake(state, ctx, arg, err, n);
            break;
        case ST_CORE:
            if (!h->core) continue;
            rc = h->core(state, ctx, arg, err, n);
            break;
        default:
            if (!h->source) continue;
            rc = h->source(state, ctx, arg, err, n);
            break;
        }
        if (rc) {
            if (!(err && n && err[0]))
                engine_error(err, n, ENGINE_EINVAL, "effect %s: a hook failed", effects_get(e)->name);
            return rc < 0 ? rc : ENGINE_EINVAL;
        }
        ran++;
    }
    return ran;
}

/* 1 when an effect that is on has stage st's hook (the stage's buffers are
 * then zeroed and its hooks run; otherwise the stage costs nothing). */
static int stage_on(const engine_workspace *ws, int st, const unsigned char *effects)
{
    if (!ws->has_stage[st]) return 0;
    for (int e = 0; e < ws->neffects; e++) {
        const effects_hooks *h = effects_get(e)->hooks;
        if (!h || !effects[e]) continue;
        if ((st == ST_BLADE && h->blade) || (st == ST_CIRC && h->circulation) || (st == ST_WAKE && h->wake) ||
            (st == ST_CORE && h->core) || (st == ST_SOURCE && h->source))
            return 1;
    }
    return 0;
}

/* Section speed U = r + mu sin psi at engine azimuth i, strip s. */
static double section_speed(const engine_workspace *ws, double mu, int i, int s)
{
    return ws->main.r[s] + mu * ws->sn[i];
}

/* The blade, circulation, wake and core stages, and the bvi tables they give
 * (bw: the bvi workspace when the wake model runs, else NULL). *pitch: the
 * blade stage gave pitch increments. */
static int geometry_stages(engine_workspace *ws, effects_context *ctx, const unsigned char *effects, bvi_workspace *bw,
                           int *pitch, char *err, size_t n)
{
    const size_t np = (size_t)ws->np, ns = (size_t)ws->main.ns;
    *pitch = 0;
    ws->moved = 0;
    if (stage_on(ws, ST_BLADE, effects)) {
        memset(ws->bl_pitch, 0, sizeof(double) * ws->blades * np * ns);
        memset(ws->bl_dz, 0, sizeof(double) * np * ns);
        memset(ws->bl_slope, 0, sizeof(double) * np * ns);
        effects_blade b = {ws->blades, ws->np,       ws->main.ns, ws->main.r,  ws->main.chord,
                           ctx->mu,    ws->bl_pitch, ws->bl_dz,   ws->bl_slope};
        int rc = stage(ws, ST_BLADE, ctx, effects, &b, err, n);
        if (rc < 0) return rc;
        if (rc > 0) {
            *pitch = any_nonzero(ws->bl_pitch, ws->blades * np * ns);
            ws->moved = any_nonzero(ws->bl_dz, np * ns) || any_nonzero(ws->bl_slope, np * ns);
            for (size_t k = 0; k < np * ns; k++)
                if (!isfinite(ws->bl_dz[k]) || !isfinite(ws->bl_slope[k]) || fabs(ws->bl_dz[k]) > 0.5)
                    return engine_error(err, n, ENGINE_EINVAL,
                                        "blade hook: dz must be finite and within 0.5 R, slope finite");
            for (size_t k = 0; *pitch && k < ws->blades * np * ns; k++)
                if (!isfinite(ws->bl_pitch[k]))
                    return engine_error(err, n, ENGINE_EINVAL, "blade hook: dpitch must be finite");
        }
    }
    if (!bw || !ws->g_mul) return 0;
    const int na = ws->bnaz, f = ws->np / na;
    int has_c = 0, has_w = 0, has_r = 0;
    bvi_tables t = {0};
    /* circulation: the model's multiplier 1, plus blade 1's bound-circulation increment */
    ws->circ = (effects_circulation){
        ws->blades, na, vortex_nominal_strength(ctx->ct, ws->blades), ws->g_mul, ws->g_add, 0, {{0}}};
    if (*pitch || stage_on(ws, ST_CIRC, effects)) {
        for (int j = 0; j < na; j++) {
            ws->g_mul[j] = 1.0;
            ws->g_add[j] = 0.0;
        }
        if (*pitch) {
            const int sp = ws->s_peak;
            for (int j = 0; j < na; j++) {
                const int i = j * f;
                ws->g_add[j] = M_PI * ws->main.chord[sp] * fabs(section_speed(ws, ctx->mu, i, sp)) *
                               ws->bl_pitch[(size_t)i * ns + sp]; /* dlift / U, Kutta-Joukowski */
            }
        }
        int rc = stage(ws, ST_CIRC, ctx, effects, &ws->circ, err, n);
        if (rc < 0) return rc;
        has_c = *pitch || rc > 0;
        if (ws->circ.nextra < 0 || ws->circ.nextra > EFFECTS_MAX_EXTRA_VORTICES)
            return engine_error(err, n, ENGINE_EINVAL, "circulation hook: nextra must be 0..%d",
                                EFFECTS_MAX_EXTRA_VORTICES);
    }
    if (stage_on(ws, ST_WAKE, effects)) {
        const size_t m = (size_t)ws->bnodes * na;
        memset(ws->w_dx, 0, sizeof(double) * m);
        memset(ws->w_dy, 0, sizeof(double) * m);
        memset(ws->w_dz, 0, sizeof(double) * m);
        effects_wake w = {ws->blades, na, ws->bnodes, ws->w_age, ws->w_dx, ws->w_dy, ws->w_dz};
        int rc = stage(ws, ST_WAKE, ctx, effects, &w, err, n);
        if (rc < 0) return rc;
        has_w = rc > 0;
    }
    if (stage_on(ws, ST_CORE, effects)) {
        bvi_input in;
        bvi_effect_input(ctx, &in);
        bvi_model_cores(bw, &in, ws->c_rc);
        effects_core c = {ws->bnodes - 1, ws->c_age, ws->c_rc};
        int rc = stage(ws, ST_CORE, ctx, effects, &c, err, n);
        if (rc < 0) return rc;
        has_r = rc > 0;
    }
    if (has_c) {
        t.gmul = ws->g_mul;
        t.gadd = ws->g_add;
        t.nextra = ws->circ.nextra;
        t.extra = ws->circ.extra;
    }
    if (has_w) {
        t.wdx = ws->w_dx;
        t.wdy = ws->w_dy;
        t.wdz = ws->w_dz;
    }
    if (has_r) t.rc = ws->c_rc;
    if (ws->moved) {
        /* release point at rr (extrapolated with the outer slope) and the loaded blade's fitted line */
        const int last = ws->main.ns - 1;
        const double rr = ctx->params[EFFECTS_P_RR];
        double mr = 0.0, mrr = 0.0;
        for (int s = 0; s <= last; s++) {
            mr += ws->main.r[s];
            mrr += ws->main.r[s] * ws->main.r[s];
        }
        mr /= ns;
        mrr /= ns;
        for (int j = 0; j < na; j++) {
            const double *z = ws->bl_dz + (size_t)j * f * ns, *sl = ws->bl_slope + (size_t)j * f * ns;
            ws->t_ztip[j] = z[last] + sl[last] * (rr - ws->main.r[last]);
            double mz = 0.0, mrz = 0.0;
            for (int s = 0; s <= last; s++) {
                mz += z[s];
                mrz += ws->main.r[s] * z[s];
            }
            mz /= ns;
            mrz /= ns;
            const double var = mrr - mr * mr, b = var > 0.0 ? (mrz - mr * mz) / var : 0.0;
            ws->t_zb[j] = b;
            ws->t_za[j] = mz - b * mr;
        }
        t.ztip = ws->t_ztip;
        t.za = ws->t_za;
        t.zb = ws->t_zb;
    }
    return bvi_set_tables(bw, (has_c || has_w || has_r || ws->moved) ? &t : NULL, err, n);
}

/* Periodic 4th-order derivatives of the section motion (d/dtau = rate d/dpsi). */
static void motion_series(const double *z, const double *sl, int np, double rate, double *m)
{
    memcpy(m, z, sizeof(double) * np);
    for (int d = 1; d < 4; d++) {
        periodic_derivative(m + (size_t)(d - 1) * np, np, m + (size_t)d * np);
        for (int i = 0; i < np; i++) m[(size_t)d * np + i] *= rate;
    }
    memcpy(m + 4 * (size_t)np, sl, sizeof(double) * np);
    periodic_derivative(m + 4 * (size_t)np, np, m + 5 * (size_t)np);
    for (int i = 0; i < np; i++) m[5 * (size_t)np + i] *= rate;
}

/* The FW-H motion of the strips (and of the chordwise-thickness strips) from
 * the blade stage; the geometry caches are dropped when it changed. */
static void blade_motion_tables(engine_workspace *ws)
{
    const int np = ws->np, ns = ws->main.ns;
    const size_t sz = (size_t)np * ns;
    int same = ws->cache_moved == ws->moved;
    if (same && ws->moved)
        same = memcmp(ws->bl_prev, ws->bl_dz, sizeof(double) * sz) == 0 &&
               memcmp(ws->bl_prev + sz, ws->bl_slope, sizeof(double) * sz) == 0;
    if (same) return;
    ws->th_ok[0] = ws->th_ok[1] = 0;
    ws->basis_ok[0] = ws->basis_ok[1] = 0;
    ws->geo_ok[0] = ws->geo_ok[1] = 0;
    ws->bout_ok = 0;
    ws->cache_moved = ws->moved;
    if (!ws->moved) return;
    memcpy(ws->bl_prev, ws->bl_dz, sizeof(double) * sz);
    memcpy(ws->bl_prev + sz, ws->bl_slope, sizeof(double) * sz);
    for (int s = 0; s < ns; s++) {
        double *z = ws->kt, *sl = ws->kq; /* [nk + 3] >= np */
        for (int i = 0; i < np; i++) {
            z[i] = ws->bl_dz[(size_t)i * ns + s];
            sl[i] = ws->bl_slope[(size_t)i * ns + s];
        }
        motion_series(z, sl, np, 1.0, ws->mv + (size_t)s * 6 * np);
    }
    if (!ws->thmv) return;
    const blade_geometry *g = &ws->thg;
    const int nt = ws->npth;
    for (int q = 0; q < g->ns; q++) {
        /* nearest load strip, then along its slope to the thickness strip's radius */
        int s0 = 0;
        for (int s = 1; s < ns; s++)
            if (fabs(ws->main.r[s] - g->r[q]) < fabs(ws->main.r[s0] - g->r[q])) s0 = s;
        double *z = ws->kt, *sl = ws->kq;
        for (int i = 0; i < nt; i++) {
            double u = (double)i * np / nt;
            int i0 = (int)u, i1 = (i0 + 1) % np;
            double fr = u - i0;
            const size_t a = (size_t)i0 * ns + s0, b = (size_t)i1 * ns + s0;
            double zz = (1 - fr) * ws->bl_dz[a] + fr * ws->bl_dz[b],
                   ss = (1 - fr) * ws->bl_slope[a] + fr * ws->bl_slope[b];
            z[i] = zz + ss * (g->r[q] - ws->main.r[s0]);
            sl[i] = ss;
        }
        motion_series(z, sl, nt, 1.0, ws->thmv + (size_t)q * 6 * nt);
    }
}

/* The source stage: the rotor it describes, checked and orthonormalised. */
static int source_stage(engine_workspace *ws, effects_context *ctx, const unsigned char *effects, char *err, size_t n)
{
    effects_source *q = &ws->xsrc;
    memset(q, 0, sizeof *q);
    q->main_blades = ws->blades;
    q->main_nsections = ws->main.ns;
    q->main_r = ws->main.r;
    q->main_dr = ws->main.dr;
    q->main_area = ws->main.area;
    int rc = stage(ws, ST_SOURCE, ctx, effects, q, err, n);
    if (rc < 0) return rc;
    if (!q->active) return 0;
    CHECK(q->blades >= 1 && q->blades <= ENGINE_MAX_BLADES, "source hook: blades must be 1..12");
    CHECK(q->nsections >= 1 && q->nsections <= EFFECTS_SOURCE_MAX_SECTIONS, "source hook: nsections must be 1..64");
    CHECK(isfinite(q->rate) && q->rate > 0.0 && q->rate < 50.0 && isfinite(q->phase),
          "source hook: rate must be in (0, 50), phase finite");
    for (int s = 0; s < q->nsections; s++)
        CHECK(finite_pos(q->r[s]) && finite_pos(q->dr[s]) && isfinite(q->area[s]) && q->area[s] >= 0.0 &&
                  isfinite(q->normal[s]) && isfinite(q->inplane[s]),
              "source hook: r, dr must be positive, area non-negative, loads finite");
    double *e1 = q->e1, *e2 = q->e2;
    double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    CHECK(isfinite(l1) && l1 > 1e-9 && isfinite(q->hub[0] + q->hub[1] + q->hub[2]),
          "source hook: e1 must be a direction, hub finite");
    for (int k = 0; k < 3; k++) e1[k] /= l1;
    double d = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
    for (int k = 0; k < 3; k++) e2[k] -= d * e1[k];
    double l2 = sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    CHECK(isfinite(l2) && l2 > 1e-9, "source hook: e2 must be a direction other than e1");
    for (int k = 0; k < 3; k++) e2[k] /= l2;
    return 0;
}

/* The source stage's rotor at observer i of set, into out (accumulated). */
static void source_observer(engine_workspace *ws, const eval_ctx *x, int set, int i, double *out)
{
    const effects_source *q = &ws->xsrc;
    const double *pos = (set ? ws->img : ws->obs) + 3 * i;
    fwh_frame f;
    const double c = cos(q->phase), sp = sin(q->phase);
    for (int k = 0; k < 3; k++) {
        f.h[k] = q->hub[k];
        f.e1[k] = c * q->e1[k] + sp * q->e2[k];
        f.e2[k] = -sp * q->e1[k] + c * q->e2[k];
    }
    f.e3[0] = q->e1[1] * q->e2[2] - q->e1[2] * q->e2[1];
    f.e3[1] = q->e1[2] * q->e2[0] - q->e1[0] * q->e2[2];
    f.e3[2] = q->e1[0] * q->e2[1] - q->e1[1] * q->e2[0];
    f.rate = q->rate;
    blade_geometry g = {0};
    g.ns = q->nsections;
    g.nc = 1;
    g.r = (double *)q->r;
    g.dr = (double *)q->dr;
    g.area = (double *)q->area;
    rotor_pass rp = {&g,         q->blades, ws->np,    &f,       ws->cs,    ws->sn, 0,    q->normal,
                     q->inplane, ws->ones,  ws->zeros, ws->ones, ws->zeros, NULL,   NULL, ws->N};
    const double bpf = q->rate * q->blades;
    if (fabs(bpf - nearbyint(bpf)) <= 1e-9 * bpf) {
        pass_out o = {out, out, NULL, NULL, {NULL, NULL, NULL, 0}};
        rotor_observer(ws, &rp, &x->med, pos, &o);
        return;
    }
    /* not periodic over the main revolution: as the tail rotor (tail_observer) */
    memset(ws->tail_rec, 0, sizeof(double) * ws->N);
    rp.span = 2.0 * M_PI / q->rate;
    pass_out o = {ws->tail_rec, ws->tail_rec, NULL, NULL, {NULL, NULL, NULL, 0}};
    rotor_observer(ws, &rp, &x->med, pos, &o);
    metrics_place(ws->tplace, ws->tail_rec, q->rate, out);
}

static int run_hooks(engine_workspace *ws, const engine_condition *c, eval_ctx *x, const unsigned char *effects,
                     char *err, size_t n)
{
    x->src_on = 0;
    const int bvi_on = x->on[EFFECTS_BVI] && !ws->has_loads;
    if (!bvi_on && !ws->has_stage[ST_BLADE] && !ws->has_stage[ST_SOURCE]) return 0;
    double inputs[ENGINE_MAX_INPUTS];
    effects_inputs_resolve(c->inputs, c->input_given, inputs);
    effects_context ctx = {c->mu, c->mach_hover, c->ct, c->lambda, x->alpha, x->params, effects, 0, inputs, 0};
    int pitch = 0;
    bvi_workspace *bw = bvi_on ? bvi_effect_workspace(ws->hook_state[EFFECTS_BVI]) : NULL;
    int rc = geometry_stages(ws, &ctx, effects, bw, &pitch, err, n);
    if (rc) return rc;
    if (ws->has_stage[ST_BLADE]) blade_motion_tables(ws);
    int zeroed = 0;
    if (bvi_on) {
        effects_loads el = {
            ws->blades, ws->np,    ws->main.ns, ws->main.r, ws->main.chord,
            ws->dlift,  ws->ddrag, ws->wb,      ws->ones}; /* nominal steady lift: linear in T (engine_loading_basis) */
        for (int e = 0, p0 = EFFECTS_NCORE; e < ws->neffects; p0 += effects_get(e)->nparams, e++) {
            const effects_hooks *h = effects_get(e)->hooks;
            if (!h || !h->add_loads || !effects[e]) continue;
            if (!zeroed) {
                memset(ws->dlift, 0, sizeof(double) * ws->blades * ws->np * ws->main.ns);
                memset(ws->ddrag, 0, sizeof(double) * ws->blades * ws->np * ws->main.ns);
            }
            zeroed = 1;
            ctx.param0 = p0;
            ctx.input0 = effects_input_first(e);
            rc = h->add_loads(ws->hook_state[e], &ctx, &el, err, n);
            if (rc) return rc;
        }
        if (pitch) {
            /* the blade stage's pitch: thin-aerofoil lift pi c U |U| dtheta (effects.h) */
            const int np = ws->np, ns = ws->main.ns;
            if (!zeroed) {
                memset(ws->dlift, 0, sizeof(double) * ws->blades * np * ns);
                memset(ws->ddrag, 0, sizeof(double) * ws->blades * np * ns);
            }
            zeroed = 1;
            for (int b = 0; b < ws->blades; b++)
                for (int i = 0; i < np; i++)
                    for (int s = 0; s < ns; s++) {
                        const size_t o = ((size_t)b * np + i) * ns + s;
                        const double u = section_speed(ws, x->mu, i, s);
                        ws->dlift[o] += M_PI * ws->main.chord[s] * u * fabs(u) * ws->bl_pitch[o];
                    }
        }
    }
    x->bvi_loads = zeroed;
    if (zeroed) prepare_dlift(ws);
    if (zeroed && ws->bvi_nc) prepare_chord(ws, x->med.u[0]);
    if (stage_on(ws, ST_SOURCE, effects)) {
        rc = source_stage(ws, &ctx, effects, err, n);
        if (rc) return rc;
        x->src_on = ws->xsrc.active;
    }
    return 0;
}

static rotor_pass main_pass(engine_workspace *ws, const eval_ctx *x)
{
    rotor_pass rp = {&ws->main,
                     ws->blades,
                     ws->np,
                     &x->frame,
                     ws->cs,
                     ws->sn,
                     0,
                     ws->wn,
                     ws->wd,
                     ws->Nf,
                     ws->Nd,
                     ws->Df,
                     ws->Dd,
                     ws->wb,
                     x->bvi_loads ? ws->dlt : NULL,
                     ws->N,
                     ws->moved ? ws->mv : NULL};
    rp.bnc = ws->bvi_nc;
    rp.bcx = ws->bvi_cx;
    rp.bcl = ws->bvi_cl;
    return rp;
}

/* Chordwise-resolved thickness at pos on the coarse grid, resampled to N
 * samples by its Fourier series (the thickness signal is band-limited well
 * inside Nth / 2 harmonics: test_thickness.c). */
static void thickness_chordwise(engine_workspace *ws, const eval_ctx *x, const double *pos, double *out)
{
    rotor_pass rp = {&ws->thg,
                     ws->blades,
                     ws->npth,
                     &x->frame,
                     ws->csth,
                     ws->snth,
                     1,
                     NULL,
                     NULL,
                     NULL,
                     NULL,
                     NULL,
                     NULL,
                     NULL,
                     NULL,
                     ws->Nth,
                     ws->moved ? ws->thmv : NULL};
    pass_out o = {ws->up ? ws->thc : out, NULL, NULL, NULL, {NULL, NULL, NULL, 0}};
    if (ws->up) memset(ws->thc, 0, sizeof(double) * ws->Nth);
    rotor_observer(ws, &rp, &x->med, pos, &o);
    if (ws->up) metrics_upsample(ws->up, ws->thc, out);
}

/* Main-rotor thickness (cached) and loading for observer set `set`
 * (0 direct, 1 image), observer i, into th / ld / bvi (each [N], zeroed). */
static int main_observer(engine_workspace *ws, const eval_ctx *x, int set, int i, double *th, double *ld, double *bvi,
                         int use_basis)
{
    const int N = ws->N;
    const double *pos = (set ? ws->img : ws->obs) + 3 * i;
    rotor_pass rp = main_pass(ws, x);
    double *thc = ws->th_cache[set] + (size_t)i * N;
    pass_out o = {NULL, NULL, NULL, NULL, {NULL, NULL, NULL, 0}};
    if (ws->has_geo) {
        const size_t per = (size_t)ws->main.ns;
        o.geo.idx = ws->geo_idx[set] + (size_t)i * per * N;
        o.geo.w = ws->geo_w[set] + (size_t)i * per * 4 * N;
        o.geo.k = ws->geo_k[set] + (size_t)i * per * GEO_NK * ws->np;
        o.geo.ready = ws->geo_ok[set];
    }
    if (th && !ws->th_ok[set]) {
        memset(thc, 0, sizeof(double) * N);
        if (ws->chordwise)
            thickness_chordwise(ws, x, pos, thc);
        else
            o.th = thc;
    }
    if (ld && !use_basis) o.ld = ld;
    if (ld && use_basis && !ws->basis_ok[set]) {
        o.basis = ws->basis_out; /* scratch [NB][N] */
        ws->bout_ok = 0;
        memset(o.basis, 0, sizeof(double) * NB * N);
    }
    if (bvi) o.bvi = bvi;
    const int axis = o.ld || o.basis || (o.bvi && rp.dlift) || (o.th && !ws->chordwise);
    if (o.th || axis) rotor_observer(ws, &rp, &x->med, pos, &o);
    if (o.basis) {
        double *bc = ws->basis_cache[set];
        for (int j = 0; j < NB; j++)
            memcpy(bc + ((size_t)j * ws->nobs + i) * N, o.basis + (size_t)j * N, sizeof(double) * N);
    }
    if (th) memcpy(th, thc, sizeof(double) * N);
    return axis && ws->has_geo; /* the geometry of (set, i) is filled */
}

static void combine_basis(const engine_workspace *ws, const eval_ctx *x, int set, int i, double *ld)
{
    const int N = ws->N;
    const double *bc = ws->basis_cache[set];
    for (int j = 0; j < NB; j++) {
        double p = x->params[EFFECTS_P_T0 + j];
        if (p == 0.0) continue;
        const double *b = bc + ((size_t)j * ws->nobs + i) * N;
        for (int k = 0; k < N; k++) ld[k] += p * b[k];
    }
}

/* Tail rotor noise of observer i of set into out (accumulated), cached per
 * set on the condition and the tail's own parameters. */
static int tail_observer(engine_workspace *ws, const eval_ctx *x, int set, int i, double *out)
{
    const double *P = x->params;
    const double *pos = (set ? ws->img : ws->obs) + 3 * i;
    double thrust = P[EFFECTS_P_TAIL_THRUST], drag = P[EFFECTS_P_TAIL_DRAG];
    double phase = P[EFFECTS_P_TAIL_PHASE] * M_PI / 180.0;
    double *tc = ws->tail_cache[set] + (size_t)i * ws->N;
    if (ws->tail_ok[set]) {
        for (int k = 0; k < ws->N; k++) out[k] += tc[k];
        return 0;
    }
    memset(tc, 0, sizeof(double) * ws->N);
    fwh_frame f;
    if (tail_frame(&ws->tail, ws->R, phase, &f)) return ENGINE_EINVAL;
    const blade_geometry *g = &ws->tailg;
    /* tail thrust per blade in rho (Omega R)^2 R^2 of the main rotor */
    double fb = thrust * M_PI * x->ct / ws->tail_blades;
    double wn[TAIL_SPANWISE], wd[TAIL_SPANWISE];
    for (int s = 0; s < g->ns; s++) {
        wn[s] = fb * g->load_w[s];
        wd[s] = drag * wn[s];
    }
    rotor_pass rp = {g,  ws->tail_blades, ws->npt,   &f,       ws->cst,   ws->snt, 0,    wn,
                     wd, ws->ones,        ws->zeros, ws->ones, ws->zeros, NULL,    NULL, ws->N};
    if (!ws->tail_place) {
        pass_out o = {tc, tc, NULL, NULL, {NULL, NULL, NULL, 0}};
        rotor_observer(ws, &rp, &x->med, pos, &o);
    } else {
        /* Not a whole number of tail blade passages per main revolution: one
         * main revolution of the true signal is not periodic and its DFT
         * leaks into every line and metric. The tail is evaluated over its
         * own revolution (periodic) and each of its harmonics is placed at
         * the nearest main-rotor harmonic with its amplitude and phase, so
         * the record is periodic and the tail's levels are those of its own
         * spectrum (metrics.h: metrics_place). */
        memset(ws->tail_rec, 0, sizeof(double) * ws->N);
        rp.span = 2.0 * M_PI / ws->tail.speed_ratio;
        pass_out o = {ws->tail_rec, ws->tail_rec, NULL, NULL, {NULL, NULL, NULL, 0}};
        rotor_observer(ws, &rp, &x->med, pos, &o);
        metrics_place(ws->tplace, ws->tail_rec, ws->tail.speed_ratio, tc);
    }
    for (int k = 0; k < ws->N; k++) out[k] += tc[k];
    return 0;
}

/* Mark in tcoh the rotor harmonics where a line of a rotor at this rate
 * (harmonics h rate of its revolution, folded as metrics_place) truly is. */
static void mark_true_lines(engine_workspace *ws, double rate)
{
    const int n = ws->N, nh = n / 2;
    for (int h = 1; h <= nh; h++) {
        const double f = h * rate;
        if (fabs(f - nearbyint(f)) > 1e-9 * f) continue;
        long m = lround(f) % n;
        if (m > nh) m = n - m;
        ws->tcoh[m] = 1;
    }
}

/* 1 if a rotor of the tail_rotor component was placed (metrics_place) this
 * evaluation, with tcoh marked for every rotor in the component. */
static int placed_lines(engine_workspace *ws, const eval_ctx *x)
{
    if (!ws->tsum) return 0;
    const int tail = x->on[EFFECTS_TAIL_ROTOR];
    const double sb = x->src_on ? ws->xsrc.rate * ws->xsrc.blades : 0.0;
    const int src_placed = x->src_on && fabs(sb - nearbyint(sb)) > 1e-9 * sb;
    if (!(tail && ws->tail_place) && !src_placed) return 0;
    memset(ws->tcoh, 0, (size_t)ws->N / 2 + 1);
    if (tail) mark_true_lines(ws, ws->tail.speed_ratio);
    if (x->src_on) mark_true_lines(ws, ws->xsrc.rate);
    return 1;
}

static int tail_key_same(const engine_workspace *ws, const eval_ctx *x, int set)
{
    _Static_assert(sizeof ws->tail_key[set] == 3 * sizeof(double) && EFFECTS_P_TAIL_DRAG == EFFECTS_P_TAIL_THRUST + 1 &&
                       EFFECTS_P_TAIL_PHASE == EFFECTS_P_TAIL_THRUST + 2,
                   "the tail key is the tail's three parameters");
    return ws->tail_ok[set] &&
           memcmp(ws->tail_key[set], x->params + EFFECTS_P_TAIL_THRUST, sizeof ws->tail_key[set]) == 0;
}

static void remove_mean(double *p, int n, double scale)
{
    double m = 0.0;
    for (int k = 0; k < n; k++) m += p[k];
    m /= n;
    for (int k = 0; k < n; k++) p[k] = (p[k] - m) * scale;
}

static int prepare(engine_workspace *ws, const engine_condition *cond, const double **params,
                   const unsigned char **effects, double *pbuf, unsigned char *ebuf, eval_ctx *x, char *err, size_t n)
{
    if (engine_condition_validate(cond, err, n)) return ENGINE_EINVAL;
    if (!*params || !*effects) {
        effects_defaults(pbuf, ebuf);
        if (!*params) *params = pbuf;
        if (!*effects) *effects = ebuf;
    }
    for (int i = 0; i < ws->nparams; i++)
        if (!isfinite((*params)[i]))
            return engine_error(err, n, ENGINE_EINVAL, "params.%s must be finite", effects_param_get(i)->name);
    setup_ctx(ws, cond, *params, *effects, x);
    if (x->on[EFFECTS_TAIL_ROTOR] && !ws->has_tail)
        return engine_error(err, n, ENGINE_EINVAL, "effect tail_rotor needs rotor.tail_rotor geometry");
    check_key(ws, x, cond);
    if (x->on[EFFECTS_GROUND_REFLECTION]) {
        double h = (*params)[EFFECTS_P_GROUND_HEIGHT] / ws->R;
        if (!(h > 0.0))
            return engine_error(err, n, ENGINE_EINVAL, "params.ground_reflection.height_m must be positive");
        const double a = ws->ground_level ? x->alpha : 0.0;
        if (h != ws->img_h || a != ws->img_alpha) {
            ws->img_h = h;
            ws->img_alpha = a;
            /* mirror in the plane n . p = -h, n = (-sin a, 0, cos a) the up normal */
            const double nx = -sin(a), nz = cos(a);
            ws->th_ok[1] = ws->basis_ok[1] = ws->geo_ok[1] = ws->tail_ok[1] = 0;
            ws->bout_ok = 0;
            for (int i = 0; i < ws->nobs; i++) {
                const double *q = ws->obs + 3 * i, d = nx * q[0] + nz * q[2] + h;
                ws->img[3 * i] = q[0] - 2.0 * d * nx;
                ws->img[3 * i + 1] = q[1];
                ws->img[3 * i + 2] = q[2] - 2.0 * d * nz;
            }
        }
    }
    setup_loads(ws, x);
    return 0;
}

/* Every component of observer i of set (0 direct, 1 ground image). The
 * image set's pieces all go into the ground_reflection component. */
static int observer_components(engine_workspace *ws, const eval_ctx *x, int set, int i, int use_basis, int *geo_filled)
{
    const int N = ws->N;
    const size_t o = (size_t)i * N;
    double *th = set ? ws->sc[0] : ws->comp[ENGINE_COMP_THICKNESS] + o;
    double *ld = set ? ws->sc[1] : ws->comp[ENGINE_COMP_LOADING] + o;
    double *bv = set ? ws->sc[2] : ws->comp[ENGINE_COMP_BVI] + o;
    double *tl = set ? ws->sc[3] : ws->comp[ENGINE_COMP_TAIL_ROTOR] + o;
    if (set)
        for (int k = 0; k < 4; k++) memset(ws->sc[k], 0, sizeof(double) * N);
    *geo_filled = main_observer(ws, x, set, i, x->on[EFFECTS_THICKNESS] ? th : NULL, x->on[EFFECTS_LOADING] ? ld : NULL,
                                x->on[EFFECTS_BVI] ? bv : NULL, use_basis);
    if (x->on[EFFECTS_LOADING] && use_basis) combine_basis(ws, x, set, i, ld);
    if (x->on[EFFECTS_TAIL_ROTOR] && tail_observer(ws, x, set, i, tl)) return ENGINE_EINVAL;
    if (x->src_on) source_observer(ws, x, set, i, tl);
    if (ws->tsum)
        for (int k = 0; k < N; k++) ws->tsum[o + k] += tl[k];
    if (set) {
        double *r = ws->comp[ENGINE_COMP_REFLECTION] + o;
        for (int k = 0; k < N; k++) r[k] += th[k] + ld[k] + bv[k] + tl[k];
    }
    return 0;
}

#define MAXP EFFECTS_MAX_PARAMS

/* Blade 1's total normal load as C_n M^2 = 2 M_H^2 l / c (l the force per
 * span in rho (Omega R)^2 R, c the chord in R) on the source azimuth grid. */
static void section_loads(engine_workspace *ws, const eval_ctx *x)
{
    const int np = ws->np, ns = ws->main.ns;
    const double k = 2.0 * x->mh * x->mh;
    const int ld = x->on[EFFECTS_LOADING];
    for (int i = 0; i < np; i++)
        for (int s = 0; s < ns; s++) {
            double l = ld ? ws->wn[s] * ws->Nf[i] : 0.0;
            if (x->bvi_loads) l += ws->dlift[(size_t)i * ns + s]; /* blade 0 at its azimuth i */
            ws->cn_m2[(size_t)i * ns + s] = k * l / ws->main.chord[s];
        }
    ws->loads_ok = 1;
}

static int same_condition(const engine_condition *a, const engine_condition *b)
{
    return a->mu == b->mu && a->mach_hover == b->mach_hover && a->ct == b->ct && a->lambda == b->lambda &&
           a->density_kg_m3 == b->density_kg_m3 && a->sound_speed_m_s == b->sound_speed_m_s &&
           a->has_alpha_tpp == b->has_alpha_tpp && a->alpha_tpp_deg == b->alpha_tpp_deg &&
           !memcmp(a->inputs, b->inputs, sizeof a->inputs) &&
           !memcmp(a->input_given, b->input_given, sizeof a->input_given);
}

/* run_hooks, or, on the first evaluation after an observer swap, the last
 * evaluation's hook outputs when its condition, parameters and effect set
 * are this one's (see struct engine_workspace: hk_*). */
static int hooks(engine_workspace *ws, const engine_condition *c, eval_ctx *x, const double *params,
                 const unsigned char *effects, char *err, size_t n)
{
    const int reuse = ws->hk_reuse;
    ws->hk_reuse = 0;
    if (reuse && ws->hk_ok && same_condition(c, &ws->hk_cond) &&
        !memcmp(params, ws->hk_params, sizeof(double) * (size_t)ws->nparams) &&
        !memcmp(effects, ws->hk_effects, (size_t)ws->neffects)) {
        x->bvi_loads = ws->hk_bvi_loads;
        x->src_on = ws->hk_src_on;
        return 0;
    }
    ws->hk_ok = 0;
    int rc = run_hooks(ws, c, x, effects, err, n);
    if (rc) return rc;
    ws->hk_cond = *c;
    memcpy(ws->hk_params, params, sizeof(double) * (size_t)ws->nparams);
    memcpy(ws->hk_effects, effects, (size_t)ws->neffects);
    ws->hk_bvi_loads = x->bvi_loads;
    ws->hk_src_on = x->src_on;
    ws->hk_ok = 1;
    return 0;
}

int engine_workspace_observers(engine_workspace *ws, const engine_observer *obs, int nobs, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "workspace is required");
    if (nobs < 1 || nobs > ws->nobs_cap)
        return engine_error(err, n, ENGINE_EINVAL, "observers must number 1..%d (the workspace's allocation)",
                            ws->nobs_cap);
    if (validate_options(NULL, obs, nobs, err, n)) return ENGINE_EINVAL;
    ws->nobs = nobs;
    for (int i = 0; i < nobs; i++) {
        ws->obs[3 * i] = obs[i].x_m / ws->R;
        ws->obs[3 * i + 1] = obs[i].y_m / ws->R;
        ws->obs[3 * i + 2] = obs[i].z_m / ws->R;
    }
    /* every per-observer cache goes; the condition's (key, hooks) stay. The
     * evaluation count restarts so that one evaluation per observer set
     * radiates its loads directly instead of building the loading basis. */
    ws->th_ok[0] = ws->th_ok[1] = 0;
    ws->basis_ok[0] = ws->basis_ok[1] = 0;
    ws->geo_ok[0] = ws->geo_ok[1] = 0;
    ws->tail_ok[0] = ws->tail_ok[1] = 0;
    ws->bout_ok = 0;
    ws->key_evals = 0;
    ws->img_h = NAN; /* the ground images are recomputed */
    ws->hk_reuse = 1;
    return 0;
}

int engine_evaluate(engine_workspace *ws, const engine_condition *cond, const double *params,
                    const unsigned char *effects, engine_result *out, char *err, size_t n)
{
    double pbuf[MAXP];
    unsigned char ebuf[MAXP];
    eval_ctx x;
    if (!ws || !out) return engine_error(err, n, ENGINE_EINVAL, "workspace and result are required");
    int rc = prepare(ws, cond, &params, &effects, pbuf, ebuf, &x, err, n);
    if (!rc) rc = hooks(ws, cond, &x, params, effects, err, n);
    if (rc) return rc;
    const int N = ws->N, nobs = ws->nobs, nsets = x.on[EFFECTS_GROUND_REFLECTION] ? 2 : 1;
    for (int c = 0; c < ENGINE_NCOMP; c++) memset(ws->comp[c], 0, sizeof(double) * nobs * N);
    if (ws->tsum) memset(ws->tsum, 0, sizeof(double) * nobs * N);
    for (int set = 0; set < nsets; set++) {
        /* Loading through the unit-harmonic basis once it is cached, or from
         * the second evaluation at a condition on (a single evaluation, e.g.
         * a hemisphere chunk, radiates its one load set directly). */
        const int use_basis = ws->has_basis && !ws->has_loads && (ws->basis_ok[set] || ws->key_evals >= 1);
        if (x.on[EFFECTS_TAIL_ROTOR] && !tail_key_same(ws, &x, set)) ws->tail_ok[set] = 0;
        int filled = 1;
        for (int i = 0; i < nobs; i++) {
            int f = 0;
            if (observer_components(ws, &x, set, i, use_basis, &f))
                return engine_error(err, n, ENGINE_EINVAL, "rotor.tail_rotor.axis must be a direction");
            filled &= f;
        }
        if (x.on[EFFECTS_THICKNESS]) ws->th_ok[set] = 1;
        if (x.on[EFFECTS_LOADING] && use_basis) ws->basis_ok[set] = 1;
        if (ws->has_geo && filled) ws->geo_ok[set] = 1;
        if (x.on[EFFECTS_TAIL_ROTOR]) {
            memcpy(ws->tail_key[set], x.params + EFFECTS_P_TAIL_THRUST, sizeof ws->tail_key[set]);
            ws->tail_ok[set] = 1;
        }
    }
    ws->key_evals++;
    section_loads(ws, &x);
    /* SI, mean removed, total */
    memset(ws->total, 0, sizeof(double) * nobs * N);
    for (int c = 0; c < ENGINE_NCOMP; c++)
        for (int i = 0; i < nobs; i++) {
            double *p = ws->comp[c] + (size_t)i * N;
            remove_mean(p, N, x.scale_p);
            for (int k = 0; k < N; k++) ws->total[(size_t)i * N + k] += p[k];
        }
    double period = 2.0 * M_PI * ws->R / (x.mh * x.a0);
    const int split = placed_lines(ws, &x);
    for (int i = 0; i < nobs; i++) {
        const double *p = ws->total + (size_t)i * N;
        if (!split) {
            metrics_compute(ws->mws, p, period, ws->blades, &ws->metrics[i], NULL, NULL);
            continue;
        }
        /* the placed rotors' lines do not interfere with the main rotor's but where they are truly at its lines */
        double *t = ws->tsum + (size_t)i * N;
        remove_mean(t, N, x.scale_p);
        for (int k = 0; k < N; k++) ws->trest[k] = p[k] - t[k];
        metrics_compute_split(ws->mws, ws->trest, t, ws->tcoh, period, ws->blades, &ws->metrics[i]);
    }
    out->nobs = nobs;
    out->samples = N;
    out->period_s = period;
    out->sample_rate_hz = N / period;
    out->pressure_pa = ws->total;
    out->metrics = ws->metrics;
    out->alpha_tpp_deg = x.alpha * 180.0 / M_PI;
    static const int eff_of[ENGINE_NCOMP] = {EFFECTS_THICKNESS, EFFECTS_LOADING, EFFECTS_BVI, EFFECTS_TAIL_ROTOR,
                                             EFFECTS_GROUND_REFLECTION};
    for (int c = 0; c < ENGINE_NCOMP; c++) out->component_pa[c] = x.on[eff_of[c]] ? ws->comp[c] : NULL;
    if (x.src_on) out->component_pa[ENGINE_COMP_TAIL_ROTOR] = ws->comp[ENGINE_COMP_TAIL_ROTOR];
    return 0;
}

int engine_loading_basis(engine_workspace *ws, const engine_condition *cond, const double *params,
                         const unsigned char *effects, const double **basis, int *nbasis, char *err, size_t n)
{
    double pbuf[MAXP];
    unsigned char ebuf[MAXP];
    eval_ctx x;
    if (!ws || !basis || !nbasis)
        return engine_error(err, n, ENGINE_EINVAL, "workspace, basis and nbasis are required");
    if (ws->has_loads)
        return engine_error(err, n, ENGINE_ESTATE, "loading basis: prescribed loads replace the loading model");
    if (!ws->has_basis)
        return engine_error(err, n, ENGINE_ELIMIT, "loading basis: too many observers x samples for the basis cache");
    int rc = prepare(ws, cond, &params, &effects, pbuf, ebuf, &x, err, n);
    if (rc) return rc;
    if (ws->has_stage[ST_BLADE]) {
        /* the blades where these parameters put them (the blade stage alone: no wake) */
        double inputs[ENGINE_MAX_INPUTS];
        effects_inputs_resolve(cond->inputs, cond->input_given, inputs);
        effects_context ctx = {cond->mu, cond->mach_hover, cond->ct, cond->lambda, x.alpha,
                               x.params, effects,          0,        inputs,       0};
        int pitch = 0;
        ws->hk_ok = 0; /* the geometry stages' buffers are rewritten */
        rc = geometry_stages(ws, &ctx, effects, NULL, &pitch, err, n);
        if (rc) return rc;
        blade_motion_tables(ws);
    }
    const int N = ws->N, nobs = ws->nobs, nsets = x.on[EFFECTS_GROUND_REFLECTION] ? 2 : 1;
    if (ws->bout_ok && ws->bout_nsets == nsets && ws->bout_scale == x.scale_p) {
        *basis = ws->basis_out; /* unchanged since the last call (same condition and image) */
        *nbasis = NB;
        return 0;
    }
    for (int set = 0; set < nsets; set++) {
        if (ws->basis_ok[set]) continue;
        int filled = 1;
        for (int i = 0; i < nobs; i++) filled &= main_observer(ws, &x, set, i, NULL, ws->sc[1], NULL, 1);
        ws->basis_ok[set] = 1;
        if (ws->has_geo && filled) ws->geo_ok[set] = 1;
    }
    double *b = ws->basis_out;
    memcpy(b, ws->basis_cache[0], sizeof(double) * NB * nobs * N);
    if (nsets == 2)
        for (size_t k = 0; k < (size_t)NB * nobs * N; k++) b[k] += ws->basis_cache[1][k];
    for (int j = 0; j < NB * nobs; j++) remove_mean(b + (size_t)j * N, N, x.scale_p);
    ws->bout_ok = 1;
    ws->bout_nsets = nsets;
    ws->bout_scale = x.scale_p;
    *basis = b;
    *nbasis = NB;
    return 0;
}

/* ---------------------------------------------------------------- metrics */

int engine_metrics_compute_blades(const double *p, int samples, double period_s, int blades, engine_metrics *m)
{
    if (!p || !m || samples < 2 || blades < 1 || !(period_s > 0.0)) return ENGINE_EINVAL;
    metrics_workspace *w = metrics_alloc(samples);
    if (!w) return ENGINE_ENOMEM;
    int rc = metrics_compute(w, p, period_s, blades, m, NULL, NULL);
    metrics_free(w);
    return rc;
}

int engine_metrics_compute(const double *p, int samples, double period_s, engine_metrics *m)
{
    return engine_metrics_compute_blades(p, samples, period_s, 1, m);
}

int engine_harmonics(const double *p, int samples, double *amp, double *phase)
{
    engine_metrics m;
    if (!p || samples < 2) return ENGINE_EINVAL;
    metrics_workspace *w = metrics_alloc(samples);
    if (!w) return ENGINE_ENOMEM;
    int rc = metrics_compute(w, p, 1.0, 1, &m, amp, phase);
    metrics_free(w);
    return rc;
}

int engine_workspace_harmonics(engine_workspace *ws, const double *p, double *amp, double *phase)
{
    engine_metrics m;
    if (!ws || !ws->mws || !p) return ENGINE_EINVAL;
    return metrics_compute(ws->mws, p, 1.0, 1, &m, amp, phase);
}

/* ---------------------------------------------------------------- accessors */

int engine_section_loads(engine_workspace *ws, int *nsec, int *nazi, const double **r_over_R, const double **cn_m2,
                         char *err, size_t n)
{
    if (!ws || !nsec || !nazi || !r_over_R || !cn_m2)
        return engine_error(err, n, ENGINE_EINVAL, "section loads: missing argument");
    if (!ws->loads_ok) return engine_error(err, n, ENGINE_ESTATE, "section loads: no evaluation on this workspace yet");
    *nsec = ws->main.ns;
    *nazi = ws->np;
    *r_over_R = ws->main.r;
    *cn_m2 = ws->cn_m2;
    return 0;
}

int engine_tip_vortex(engine_workspace *ws, const engine_condition *cond, const double *params,
                      const unsigned char *effects, int blade, int max_points, double *x_m, double *y_m, double *z_m,
                      double *core_m, double *age_deg, int *npoints, char *err, size_t n)
{
    return engine_tip_vortex_at(ws, cond, params, effects, 0.0, blade, max_points, x_m, y_m, z_m, core_m, age_deg,
                                npoints, err, n);
}

int engine_tip_vortex_at(engine_workspace *ws, const engine_condition *cond, const double *params,
                         const unsigned char *effects, double psi_ref_deg, int blade, int max_points, double *x_m,
                         double *y_m, double *z_m, double *core_m, double *age_deg, int *npoints, char *err, size_t n)
{
    double pbuf[MAXP];
    unsigned char ebuf[MAXP];
    if (!ws || !npoints) return engine_error(err, n, ENGINE_EINVAL, "tip vortex: workspace and npoints are required");
    bvi_workspace *bw = bvi_effect_workspace(ws->hook_state ? ws->hook_state[EFFECTS_BVI] : NULL);
    if (!bw || !ws->vtx) return engine_error(err, n, ENGINE_ESTATE, "tip vortex: the workspace has no wake model");
    if (blade < 0 || blade >= ws->blades)
        return engine_error(err, n, ENGINE_EINVAL, "tip vortex: blade must be 0..blades-1");
    if (max_points < 0 || (max_points > 0 && (!x_m || !y_m || !z_m || !core_m || !age_deg)))
        return engine_error(err, n, ENGINE_EINVAL, "tip vortex: output arrays are required for max_points > 0");
    if (!cond && max_points > 0) return engine_error(err, n, ENGINE_EINVAL, "tip vortex: a condition is required");
    if (!isfinite(psi_ref_deg)) return engine_error(err, n, ENGINE_EINVAL, "tip vortex: psi_ref_deg must be finite");
    if (cond && engine_condition_validate(cond, err, n)) return ENGINE_EINVAL; /* a given condition is checked */
    const int nodes = ws->vtx_nodes, tot = ws->blades * nodes;
    *npoints = nodes; /* the wake's shape: known without a condition */
    if (max_points == 0) return 0;
    if (!params || !effects) {
        effects_defaults(pbuf, ebuf);
        if (!params) params = pbuf;
        if (!effects) effects = ebuf;
    }
    for (int i = 0; i < ws->nparams; i++)
        if (!isfinite(params[i]))
            return engine_error(err, n, ENGINE_EINVAL, "params.%s must be finite", effects_param_get(i)->name);
    double inputs[ENGINE_MAX_INPUTS];
    effects_inputs_resolve(cond->inputs, cond->input_given, inputs);
    effects_context ctx = {
        cond->mu, cond->mach_hover, cond->ct, cond->lambda, engine_alpha_tpp_deg(cond) * M_PI / 180.0,
        params,   effects,          0,        inputs,       0};
    int pitch = 0;
    ws->hk_ok = 0;                                                   /* the geometry stages' buffers are rewritten */
    int rc = geometry_stages(ws, &ctx, effects, bw, &pitch, err, n); /* the hooks' wake, as the evaluation sees it */
    if (rc) return rc;
    bvi_input in;
    bvi_effect_input(&ctx, &in);
    double *vx = ws->vtx, *vy = vx + tot, *vz = vy + tot, *vr = vz + tot, *va = vr + tot;
    rc = bvi_tip_vortex(bw, &in, psi_ref_deg * M_PI / 180.0, vx, vy, vz, vr, va, err, n);
    if (rc) return rc;
    const int m = max_points < nodes ? max_points : nodes;
    const double R = ws->R;
    for (int k = 0; k < m; k++) {
        size_t o = (size_t)blade * nodes + k;
        x_m[k] = vx[o] * R;
        y_m[k] = vy[o] * R;
        z_m[k] = vz[o] * R;
        core_m[k] = vr[o] * R;
        age_deg[k] = va[o] * 180.0 / M_PI;
    }
    return 0;
}
