/* bvi.c — wake-induced section loads (see bvi.h). */
#include "engine/bvi.h"
#include "engine/engine.h"
#include "engine/indicial.h"
#include "engine/vortex.h"
#include "engine/wake.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Sections padded to a multiple of the Biot-Savart kernel's vector width:
 * 8 doubles where the CPU has AVX-512 (no scalar tail: 10 % faster for the
 * default 20 sections), 4 otherwise. */
static int bvi_pad(void)
{
#if defined(__GNUC__) && defined(__x86_64__)
    return __builtin_cpu_supports("avx512f") ? 8 : 4;
#else
    return 4;
#endif
}

struct bvi_workspace {
    int b, nsec, npad, nazi, revs;
    int q;             /* azimuth steps per wake segment (youngest wake) */
    int coarsen;       /* step x2 in the second revolution of age, x4 beyond */
    int nodes;         /* wake nodes per blade */
    int *ages;         /* [maxnodes] node age in azimuth steps */
    int *amod;         /* [maxnodes] ages mod nazi */
    double near_deg;   /* own-blade near wake left out */
    int indicial;      /* INDICIAL_WAGNER (default) or INDICIAL_KUSSNER */
    double *r, *chord; /* [nsec] */
    double *px;        /* [npad] section radii, padded */
    double *cs, *sn;   /* [nazi] cos, sin of 2 pi j / nazi */
    int maxnodes;      /* revs * nazi + 1 */
    /* per wake-age node k (age ages[k] dpsi) */
    double *rv, *mxphi, *za, *zb, *zc, *zd, *rc4;
    /* one blade's chain in the rotating frame of the loaded blade */
    double *nx, *ny, *nz, *ng, *g4pi;
    double *w0;         /* [nazi][npad] z velocity of the blade being computed */
    double *lscr;       /* [npad] */
    double *alpha, *ds; /* [nazi] indicial scratch */
    double *w;          /* [b][nazi][nsec] last velocity */
    int have_w;
    /* spanwise refinement near the vortices (see bvi.h): strip edges, the
     * fine points of this evaluation and their strips */
    double *edge;      /* [nsec + 1] */
    double *fx;        /* [BVI_MAX_FINE + 8] fine points, padded */
    int *fs;           /* [BVI_MAX_FINE] strip of each fine point */
    double *fw;        /* [nsec] 1 / (fine points of the strip) */
    double *wf;        /* [BVI_MAX_FINE + 8] fine-point velocity scratch */
    int nf, nfpad;     /* fine points, padded count (0: refinement off) */
    double refine;     /* spacing divisor (1 default; 0 = off) */
    double near_dist;  /* segments nearer than this to the blade line use the fine points */
    unsigned char *nr; /* [maxnodes] segment is near */
    /* hook tables (bvi_set_tables): has_tab 0 = the model alone */
    int has_tab;
    bvi_tables tab;
    effects_vortex extra[EFFECTS_MAX_EXTRA_VORTICES];
    double *xrv[EFFECTS_MAX_EXTRA_VORTICES], *xza[EFFECTS_MAX_EXTRA_VORTICES]; /* [maxnodes] per extra vortex */
    double *xzd[EFFECTS_MAX_EXTRA_VORTICES], *xrc4[EFFECTS_MAX_EXTRA_VORTICES];
};

void bvi_free(bvi_workspace *ws)
{
    if (!ws) return;
    double **arr[] = {&ws->r,    &ws->chord, &ws->px,  &ws->cs, &ws->sn,   &ws->rv, &ws->mxphi, &ws->za,   &ws->zb,
                      &ws->zc,   &ws->zd,    &ws->rc4, &ws->nx, &ws->ny,   &ws->nz, &ws->ng,    &ws->g4pi, &ws->w0,
                      &ws->lscr, &ws->alpha, &ws->ds,  &ws->w,  &ws->edge, &ws->fx, &ws->fw,    &ws->wf};
    for (size_t k = 0; k < sizeof arr / sizeof arr[0]; k++) free(*arr[k]);
    for (int e = 0; e < EFFECTS_MAX_EXTRA_VORTICES; e++) {
        free(ws->xrv[e]);
        free(ws->xza[e]);
        free(ws->xzd[e]);
        free(ws->xrc4[e]);
    }
    free(ws->ages);
    free(ws->amod);
    free(ws->fs);
    free(ws->nr);
    free(ws);
}

static int alloc_validate(int blades, int nsec, const double *r, const double *chord, int nazi, int wake_revs,
                          char *err, size_t n)
{
    if (blades < 1 || blades > BVI_MAX_BLADES)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: blades must lie in [1, 12] (got %g)", (double)blades);
    if (nsec < 1 || nsec > BVI_MAX_SECTIONS || !r || !chord)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: need 1..256 sections with radii and chords (got %g)",
                            (double)nsec);
    if (nazi < 8 || nazi > BVI_MAX_AZIMUTHS)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: azimuth steps must lie in [8, 8192] (got %g)", (double)nazi);
    if (wake_revs > BVI_MAX_WAKE_REVS)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: wake revolutions must be <= 16 (got %g)", (double)wake_revs);
    for (int i = 0; i < nsec; i++) {
        if (!(r[i] > 0.0 && r[i] <= 1.5))
            return engine_error(err, n, ENGINE_EINVAL, "bvi: section radius must lie in (0, 1.5] R (got %g)", r[i]);
        if (!(chord[i] > 0.0 && chord[i] < 1.0))
            return engine_error(err, n, ENGINE_EINVAL, "bvi: section chord must lie in (0, 1) R (got %g)", chord[i]);
    }
    return 0;
}

bvi_workspace *bvi_alloc(int blades, int nsec, const double *r, const double *chord, int nazi, int wake_revs, char *err,
                         size_t n)
{
    if (alloc_validate(blades, nsec, r, chord, nazi, wake_revs, err, n) != 0) return NULL;
    bvi_workspace *ws = calloc(1, sizeof *ws);
    if (!ws) {
        engine_error(err, n, ENGINE_ENOMEM, "out of memory (bvi workspace)");
        return NULL;
    }
    ws->b = blades;
    ws->nsec = nsec;
    const int pad = bvi_pad();
    ws->npad = (nsec + pad - 1) / pad * pad;
    ws->nazi = nazi;
    ws->revs = wake_revs > 0 ? wake_revs : BVI_DEFAULT_WAKE_REVS;
    ws->maxnodes = ws->revs * nazi + 1;
    ws->near_deg = BVI_NEAR_WAKE_DEG;
    size_t mn = (size_t)ws->maxnodes, na = (size_t)nazi, np = (size_t)ws->npad;
    ws->r = malloc(sizeof(double) * nsec);
    ws->chord = malloc(sizeof(double) * nsec);
    ws->px = malloc(sizeof(double) * np);
    ws->cs = malloc(sizeof(double) * na);
    ws->sn = malloc(sizeof(double) * na);
    double **node[] = {&ws->rv,  &ws->mxphi, &ws->za, &ws->zb, &ws->zc, &ws->zd,
                       &ws->rc4, &ws->nx,    &ws->ny, &ws->nz, &ws->ng, &ws->g4pi};
    int ok = ws->r && ws->chord && ws->px && ws->cs && ws->sn;
    for (size_t k = 0; k < sizeof node / sizeof node[0]; k++) ok = (*node[k] = malloc(sizeof(double) * mn)) && ok;
    ws->ages = malloc(sizeof(int) * mn);
    ws->amod = malloc(sizeof(int) * mn);
    ws->coarsen = 1;
    ws->w0 = malloc(sizeof(double) * na * np);
    ws->lscr = malloc(sizeof(double) * (np > BVI_MAX_FINE + 8 ? np : BVI_MAX_FINE + 8)); /* fine points too */
    ws->alpha = malloc(sizeof(double) * na);
    ws->ds = malloc(sizeof(double) * na);
    ws->w = malloc(sizeof(double) * (size_t)blades * na * (size_t)nsec);
    ws->edge = malloc(sizeof(double) * (size_t)(nsec + 1));
    ws->fx = malloc(sizeof(double) * (BVI_MAX_FINE + 8));
    ws->wf = malloc(sizeof(double) * (BVI_MAX_FINE + 8));
    ws->fw = malloc(sizeof(double) * (size_t)nsec);
    ws->fs = malloc(sizeof(int) * BVI_MAX_FINE);
    ws->nr = malloc(mn);
    ws->refine = 0.0; /* off here (point values at the radii); the engine turns it on */
    ok = ok && ws->edge && ws->fx && ws->wf && ws->fw && ws->fs && ws->nr;
    for (int e = 0; e < EFFECTS_MAX_EXTRA_VORTICES; e++) {
        ok = (ws->xrv[e] = malloc(sizeof(double) * mn)) && ok;
        ok = (ws->xza[e] = malloc(sizeof(double) * mn)) && ok;
        ok = (ws->xzd[e] = malloc(sizeof(double) * mn)) && ok;
        ok = (ws->xrc4[e] = malloc(sizeof(double) * mn)) && ok;
    }
    if (!ok || !ws->ages || !ws->amod || !ws->w0 || !ws->lscr || !ws->alpha || !ws->ds || !ws->w) {
        bvi_free(ws);
        engine_error(err, n, ENGINE_ENOMEM, "out of memory (bvi workspace)");
        return NULL;
    }
    memcpy(ws->r, r, sizeof(double) * nsec);
    memcpy(ws->chord, chord, sizeof(double) * nsec);
    for (int i = 0; i < ws->npad; i++) ws->px[i] = r[i < nsec ? i : nsec - 1];
    /* strip edges: midpoints between the radii, the ends half a spacing out */
    for (int i = 1; i < nsec; i++) ws->edge[i] = 0.5 * (r[i - 1] + r[i]);
    ws->edge[0] = nsec > 1 ? r[0] - 0.5 * (r[1] - r[0]) : r[0] - 0.5 * chord[0];
    ws->edge[nsec] = nsec > 1 ? r[nsec - 1] + 0.5 * (r[nsec - 1] - r[nsec - 2]) : r[0] + 0.5 * chord[0];
    if (ws->edge[0] < 0.0) ws->edge[0] = 0.0;
    for (int j = 0; j < nazi; j++) {
        ws->cs[j] = cos(2.0 * M_PI * j / nazi);
        ws->sn[j] = sin(2.0 * M_PI * j / nazi);
    }
    if (bvi_set_wake_step(ws, BVI_DEFAULT_STEP_DEG, err, n) != 0) {
        bvi_free(ws);
        return NULL;
    }
    return ws;
}

/* Node ages: step q up to one revolution of age, then 2q, then 4q (when
 * coarsening), the last node at exactly wake_revs revolutions. */
static void make_ages(bvi_workspace *ws)
{
    int na = ws->nazi, end = ws->revs * na, k = 0, a = 0;
    while (a < end && k < ws->maxnodes - 1) {
        ws->ages[k++] = a;
        int f = !ws->coarsen ? 1 : (a < na ? 1 : (a < 2 * na ? 2 : 4));
        a += ws->q * f;
    }
    ws->ages[k++] = end;
    ws->nodes = k;
    for (int m = 0; m < k; m++) ws->amod[m] = ws->ages[m] % na;
}

int bvi_set_wake_step(bvi_workspace *ws, double step_deg, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    if (!(step_deg > 0.0 && step_deg <= 45.0))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: wake step must lie in (0, 45] deg (got %g)", step_deg);
    int q = (int)lround(step_deg * ws->nazi / 360.0);
    ws->q = q < 1 ? 1 : q;
    make_ages(ws);
    return 0;
}

int bvi_set_wake_coarsening(bvi_workspace *ws, int on, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    ws->coarsen = on != 0;
    make_ages(ws);
    return 0;
}

int bvi_set_near_wake(bvi_workspace *ws, double near_deg, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    if (!(near_deg >= 0.0 && near_deg <= 360.0))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: near-wake age must lie in [0, 360] deg (got %g)", near_deg);
    ws->near_deg = near_deg;
    return 0;
}

int bvi_set_span_refinement(bvi_workspace *ws, double factor, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    if (!(factor >= 0.0 && factor <= 16.0))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: span refinement must lie in [0, 16] (got %g)", factor);
    ws->refine = factor;
    return 0;
}

int bvi_set_indicial(bvi_workspace *ws, int model, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    if (model != INDICIAL_WAGNER && model != INDICIAL_KUSSNER)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: indicial model must be wagner or kussner (got %g)",
                            (double)model);
    ws->indicial = model;
    return 0;
}

int bvi_wake_nodes(const bvi_workspace *ws) { return ws->nodes; }

const double *bvi_last_velocity(const bvi_workspace *ws) { return ws && ws->have_w ? ws->w : NULL; }

static int input_validate(const bvi_input *in, char *err, size_t n)
{
    if (!in) return engine_error(err, n, ENGINE_EINVAL, "bvi: no input (got %g)", 0.0);
    if (!(in->mach_hover > 0.0 && in->mach_hover < 1.5))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: mach_hover must lie in (0, 1.5) (got %g)", in->mach_hover);
    if (!(in->r0 >= 0.0 && in->r0 < 0.5))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: r0 must lie in [0, 0.5) R (got %g)", in->r0);
    if (!(in->Cv >= 0.0 && in->Cv < 0.1))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: Cv must lie in [0, 0.1) (got %g)", (double)(in->Cv));
    if (!isfinite(in->gamma0) || !isfinite(in->gamma1c) || !isfinite(in->gamma1s))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: gamma0, gamma1c, gamma1s must be finite (got %g)", in->gamma0);
    return 0;
}

/* Per-age tables: vortex radius, the four coefficients of eq. 2.29 in
 * (1, cos, sin, |sin|^3) and the segment cores (mid-age, eq. 2.36). */
static int age_tables(bvi_workspace *ws, const wake_model *wm, const bvi_input *in)
{
    int nodes = ws->nodes;
    double dpsi = 2.0 * M_PI / ws->nazi;
    double li = wm->lambda_i0, ac = in->A * wm->chi;
    for (int k = 0; k < nodes; k++) {
        double phi = ws->ages[k] * dpsi, rv = wake_vortex_radius(wm, phi);
        ws->rv[k] = rv;
        ws->mxphi[k] = wm->mux * phi;
        ws->za[k] = (wm->muz - li * (ac * wm->mux * phi / (2.0 * rv) + in->C)) * phi;
        ws->zb[k] = -li * ac * phi;
        ws->zc[k] = -li * 2.0 * in->B * wm->mux * phi;
        ws->zd[k] = li * ac * rv * rv * rv * phi;
        if (k + 1 < nodes) {
            double mid = 0.5 * (ws->ages[k] + ws->ages[k + 1]) * dpsi;
            double rc = vortex_core_radius(in->r0, in->Cv, mid, in->core_growth);
            if (ws->has_tab && ws->tab.rc) rc = ws->tab.rc[k] > VORTEX_RC_MIN ? ws->tab.rc[k] : VORTEX_RC_MIN;
            ws->rc4[k] = rc * rc * rc * rc;
        }
    }
    /* extra trailed vortices: the tip vortex's wake at radius rv release_r / rr */
    for (int e = 0; ws->has_tab && e < ws->tab.nextra; e++) {
        const effects_vortex *v = &ws->extra[e];
        const double f = v->release_r / in->rr, rc4 = v->core_r * v->core_r * v->core_r * v->core_r;
        for (int k = 0; k < nodes; k++) {
            double phi = ws->ages[k] * dpsi, rv = ws->rv[k] * f;
            ws->xrv[e][k] = rv;
            ws->xza[e][k] = (wm->muz - li * (ac * wm->mux * phi / (2.0 * rv) + in->C)) * phi;
            ws->xzd[e][k] = li * ac * rv * rv * rv * phi;
            ws->xrc4[e][k] = rc4;
        }
    }
    return nodes;
}

int bvi_set_tables(bvi_workspace *ws, const bvi_tables *t, char *err, size_t n)
{
    if (!ws) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace (got %g)", 0.0);
    if (!t) {
        ws->has_tab = 0;
        return 0;
    }
    if (ws->nazi % ws->b)
        return engine_error(err, n, ENGINE_EINVAL,
                            "bvi: hook tables need azimuth steps a multiple of the blades (got %g)", (double)ws->nazi);
    if (t->nextra < 0 || t->nextra > EFFECTS_MAX_EXTRA_VORTICES || (t->nextra > 0 && !t->extra))
        return engine_error(err, n, ENGINE_EINVAL, "bvi: extra vortices must number 0..%d (got %g)",
                            EFFECTS_MAX_EXTRA_VORTICES, (double)t->nextra);
    for (int e = 0; e < t->nextra; e++) {
        const effects_vortex *v = &t->extra[e];
        if (!(isfinite(v->ratio) && v->release_r > 0.0 && v->release_r <= 1.5 && v->core_r > 0.0 && v->core_r < 0.5))
            return engine_error(err, n, ENGINE_EINVAL,
                                "bvi: extra vortex %d needs a finite ratio, release_r in (0, 1.5] R and core_r in "
                                "(0, 0.5) R (got release_r %g)",
                                e, v->release_r);
        ws->extra[e] = *v;
    }
    ws->tab = *t;
    ws->has_tab = 1;
    return 0;
}

int bvi_azimuths(const bvi_workspace *ws) { return ws->nazi; }

double bvi_node_age(const bvi_workspace *ws, int k) { return ws->ages[k] * 2.0 * M_PI / ws->nazi; }

double bvi_segment_age(const bvi_workspace *ws, int k)
{
    return 0.5 * (ws->ages[k] + ws->ages[k + 1]) * 2.0 * M_PI / ws->nazi;
}

void bvi_model_cores(const bvi_workspace *ws, const bvi_input *in, double *rc)
{
    for (int k = 0; k + 1 < ws->nodes; k++)
        rc[k] = vortex_core_radius(in->r0, in->Cv, bvi_segment_age(ws, k), in->core_growth);
}

/* The fine spanwise points of this evaluation: spacing BVI_FINE_KAPPA times
 * the core radius the vortices have when they first reach another blade
 * (wake age 2 pi / b; floored at BVI_FINE_RC_MIN), divided by the
 * refinement factor; each strip split into equal parts, midpoints. Segments
 * nearer than BVI_NEAR_CORES such spacings (at least BVI_NEAR_MIN strip
 * widths) to the blade line are evaluated there; the strip's velocity is
 * their mean. Off (nf = 0) when no strip would be split. */
static void fine_grid(bvi_workspace *ws, const bvi_input *in)
{
    ws->nf = ws->nfpad = 0;
    if (!(ws->refine > 0.0)) return;
    double rc = vortex_core_radius(in->r0, in->Cv, 2.0 * M_PI / ws->b, in->core_growth);
    rc = rc > BVI_FINE_RC_MIN ? rc : BVI_FINE_RC_MIN;
    const double h = BVI_FINE_KAPPA * rc / ws->refine;
    int tot = 0, split = 0;
    double wmax = 0.0;
    for (int i = 0; i < ws->nsec; i++) {
        double wi = ws->edge[i + 1] - ws->edge[i];
        wmax = wi > wmax ? wi : wmax;
        int m = (int)ceil(wi / h);
        m = m < 1 ? 1 : m;
        split |= m > 1;
        tot += m;
    }
    double scale = tot > BVI_MAX_FINE ? (double)BVI_MAX_FINE / tot : 1.0; /* cap: coarser everywhere */
    int k = 0;
    for (int i = 0; i < ws->nsec; i++) {
        double a = ws->edge[i], wi = ws->edge[i + 1] - a;
        int m = (int)floor(ceil(wi / h) * scale);
        m = m < 1 ? 1 : m;
        if (k + m > BVI_MAX_FINE) m = BVI_MAX_FINE - k;
        for (int q = 0; q < m; q++, k++) {
            ws->fx[k] = a + (q + 0.5) * wi / m;
            ws->fs[k] = i;
        }
        ws->fw[i] = 1.0 / m;
    }
    if (!split) return;
    const int pad = bvi_pad();
    ws->nf = k;
    ws->nfpad = (k + pad - 1) / pad * pad;
    for (int q = k; q < ws->nfpad; q++) ws->fx[q] = ws->fx[k - 1];
    double d = BVI_NEAR_CORES * h * ws->refine;
    ws->near_dist = d > BVI_NEAR_MIN * wmax ? d : BVI_NEAR_MIN * wmax;
}

/* Flags the segments k -> k+1 of the chain (blade frame) that pass within
 * near_dist of the blade line [edge0, edge_n] x {0} x {0}. */
static void near_flags(bvi_workspace *ws, int s0, int nodes)
{
    const double d = ws->near_dist, d2 = d * d, x0 = ws->edge[0] - d, x1 = ws->edge[ws->nsec] + d;
    for (int k = s0; k + 1 < nodes; k++) {
        double ya = ws->ny[k], za = ws->nz[k], yb = ws->ny[k + 1], zb = ws->nz[k + 1];
        double xa = ws->nx[k], xb = ws->nx[k + 1];
        int nr = 0;
        if ((xa > x0 || xb > x0) && (xa < x1 || xb < x1)) {
            /* distance from the x axis of the segment's projection on the y-z plane */
            double dy = yb - ya, dz = zb - za, l2 = dy * dy + dz * dz, t = 0.0;
            if (l2 > 0.0) t = -(ya * dy + za * dz) / l2;
            t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
            double py = ya + t * dy, pz = za + t * dz;
            nr = py * py + pz * pz < d2;
        }
        ws->nr[k] = (unsigned char)nr;
    }
}

/* The chain's segments from s0: far runs at the strip radii into wj, near
 * runs at the fine points into ws->wf. */
static void chain_runs(bvi_workspace *ws, int s0, int nodes, const double *rc4, double *wj)
{
    int k = s0;
    while (k + 1 < nodes) {
        int nr = ws->nr[k], e = k;
        while (e + 1 < nodes && ws->nr[e] == nr) e++; /* segments k..e-1 alike: nodes k..e */
        int nn = e - k + 1;
        if (nr)
            vortex_chain_wz_xaxis(nn, ws->nx + k, ws->ny + k, ws->nz + k, ws->g4pi + k, rc4 + k, ws->nfpad, ws->fx,
                                  ws->wf, ws->lscr);
        else
            vortex_chain_wz_xaxis(nn, ws->nx + k, ws->ny + k, ws->nz + k, ws->g4pi + k, rc4 + k, ws->npad, ws->px, wj,
                                  ws->lscr);
        k = e;
    }
}

/* The chain of blade m's tip vortex at time j, seen from the loaded blade at
 * azimuth psi (cp, sp): nodes rotated by -psi so the loaded blade lies on +x.
 * (cm, sm): rotation of blade m relative to blade 0. */
static void chain(bvi_workspace *ws, int nodes, int j, double cm, double sm, double cp, double sp, double gnom,
                  const bvi_input *in)
{
    int na = ws->nazi;
    for (int k = 0; k < nodes; k++) {
        int idx = j - ws->amod[k];
        idx += idx < 0 ? na : 0; /* idx = (j - age_k) mod nazi */
        double c0 = ws->cs[idx], s0 = ws->sn[idx];
        double c = c0 * cm - s0 * sm, s = s0 * cm + c0 * sm; /* psi_v = psi_j + beta_m - phi_k */
        double as = fabs(s);
        double x = ws->rv[k] * c + ws->mxphi[k];                                          /* eq. 2.30a */
        double y = ws->rv[k] * s;                                                         /* eq. 2.30b */
        ws->nz[k] = ws->za[k] + ws->zb[k] * c + ws->zc[k] * s + ws->zd[k] * as * as * as; /* 2.29 */
        ws->nx[k] = x * cp + y * sp;
        ws->ny[k] = -x * sp + y * cp;
        ws->ng[k] = gnom * (in->gamma0 + in->gamma1s * s + in->gamma1c * c); /* eq. 2.37 */
    }
    for (int k = 0; k + 1 < nodes; k++) ws->g4pi[k] = 0.25 / M_PI * 0.5 * (ws->ng[k] + ws->ng[k + 1]);
}

/* chain() with the hook tables: vortex e (-1 the tip vortex, else extra
 * vortex e) of blade m (release index offset moff = m nazi / b), seen from
 * the loaded blade at index jb (azimuth (cp, sp)) on the line z = za + zb x. */
static void chain_tab(bvi_workspace *ws, int nodes, int j, int moff, int jb, double cm, double sm, double cp, double sp,
                      double gnom, const bvi_input *in, int e)
{
    const int na = ws->nazi;
    const bvi_tables *t = &ws->tab;
    const double *rv = e < 0 ? ws->rv : ws->xrv[e], *za = e < 0 ? ws->za : ws->xza[e];
    const double *zd = e < 0 ? ws->zd : ws->xzd[e], ratio = e < 0 ? 1.0 : ws->extra[e].ratio;
    const double la = t->za ? t->za[jb] : 0.0, lb = t->zb ? t->zb[jb] : 0.0;
    for (int k = 0; k < nodes; k++) {
        int idx = j - ws->amod[k];
        idx += idx < 0 ? na : 0;
        int iv = idx + moff;
        iv -= iv >= na ? na : 0; /* release azimuth index of this node */
        double c0 = ws->cs[idx], s0 = ws->sn[idx];
        double c = c0 * cm - s0 * sm, s = s0 * cm + c0 * sm;
        double as = fabs(s);
        double x = rv[k] * c + ws->mxphi[k], y = rv[k] * s;
        double z = za[k] + ws->zb[k] * c + ws->zc[k] * s + zd[k] * as * as * as;
        const size_t o = (size_t)k * na + iv;
        if (t->wdx) x += t->wdx[o];
        if (t->wdy) y += t->wdy[o];
        if (t->wdz) z += t->wdz[o];
        if (t->ztip) z += t->ztip[iv];
        double g = gnom * (in->gamma0 + in->gamma1s * s + in->gamma1c * c);
        if (t->gmul) g *= t->gmul[iv];
        if (t->gadd) g += t->gadd[iv];
        ws->nx[k] = x * cp + y * sp;
        ws->ny[k] = -x * sp + y * cp;
        ws->nz[k] = z - la - lb * ws->nx[k]; /* the loaded blade's line onto the x axis (first order) */
        ws->ng[k] = ratio * g;
    }
    for (int k = 0; k + 1 < nodes; k++) ws->g4pi[k] = 0.25 / M_PI * 0.5 * (ws->ng[k] + ws->ng[k + 1]);
}

/* w0[j][i]: z velocity at blade kb's sections over its revolution. */
static void blade_velocity(bvi_workspace *ws, int nodes, int kb, double gnom, const bvi_input *in)
{
    int na = ws->nazi, np = ws->npad;
    double dpsi_deg = 360.0 / na;
    int k0 = 0;
    while (k0 < nodes && ws->ages[k0] * dpsi_deg < ws->near_deg - 1e-9) k0++;
    double bk = 2.0 * M_PI * kb / ws->b, ck = cos(bk), sk = sin(bk);
    memset(ws->w0, 0, sizeof(double) * (size_t)na * np);
    for (int j = 0; j < na; j++) {
        double cp = ws->cs[j] * ck - ws->sn[j] * sk, sp = ws->sn[j] * ck + ws->cs[j] * sk;
        double *wj = ws->w0 + (size_t)j * np;
        if (ws->nf) memset(ws->wf, 0, sizeof(double) * ws->nfpad);
        const int jb = ws->has_tab ? (j + kb * (na / ws->b)) % na : 0;
        for (int m = 0; m < ws->b; m++) {
            double bm = 2.0 * M_PI * m / ws->b;
            int s0 = (m == kb) ? k0 : 0;
            for (int e = -1; e < (ws->has_tab ? ws->tab.nextra : 0); e++) {
                if (ws->has_tab)
                    chain_tab(ws, nodes, j, m * (na / ws->b), jb, cos(bm), sin(bm), cp, sp, gnom, in, e);
                else
                    chain(ws, nodes, j, cos(bm), sin(bm), cp, sp, gnom, in);
                if (nodes - s0 < 2) continue;
                const double *rc4 = e < 0 ? ws->rc4 : ws->xrc4[e];
                if (ws->nf) {
                    near_flags(ws, s0, nodes);
                    chain_runs(ws, s0, nodes, rc4, wj);
                } else {
                    vortex_chain_wz_xaxis(nodes - s0, ws->nx + s0, ws->ny + s0, ws->nz + s0, ws->g4pi + s0, rc4 + s0,
                                          np, ws->px, wj, ws->lscr);
                }
            }
        }
        for (int q = 0; q < ws->nf; q++) wj[ws->fs[q]] += ws->fw[ws->fs[q]] * ws->wf[q];
    }
}

/* Lift of blade kb (azimuth psi_j + beta_k) from w0: out[j * nsec + i]. */
static int blade_lift(bvi_workspace *ws, int kb, const bvi_input *in, double *out)
{
    int na = ws->nazi, np = ws->npad, ns = ws->nsec;
    double dpsi = 2.0 * M_PI / na, bk = 2.0 * M_PI * kb / ws->b;
    const double a0 = 2.0 * M_PI;
    double mcap2 = BVI_MACH_CAP * BVI_MACH_CAP;
    for (int i = 0; i < ns; i++) {
        double r = ws->r[i], c = ws->chord[i];
        double utp = 0.0;
        for (int j = -1; j < na; j++) {
            int jj = j < 0 ? na - 1 : j;
            double ut = r + in->mu * sin(jj * dpsi + bk), au = fabs(ut);
            double m2 = in->compressibility ? in->mach_hover * in->mach_hover * ut * ut : 0.0;
            double beta2 = 1.0 - (m2 < mcap2 ? m2 : mcap2);
            if (j >= 0) {
                ws->alpha[j] = ws->w0[(size_t)j * np + i] / (au > BVI_UT_MIN ? au : BVI_UT_MIN);
                ws->ds[j] = 2.0 / c * 0.5 * (au + utp) * dpsi * beta2;          /* eq. 2.41, b_i beta^2 */
                out[(size_t)j * ns + i] = 0.5 * ut * ut * c * a0 / sqrt(beta2); /* lift per alpha */
            }
            utp = au;
        }
        if (in->unsteady_aero &&
            indicial_response_model(ws->indicial, na, ws->alpha, 1, ws->ds, 1.0, 1, ws->alpha) != 0)
            return ENGINE_EINVAL;
        for (int j = 0; j < na; j++) out[(size_t)j * ns + i] *= ws->alpha[j];
    }
    return 0;
}

static void copy_velocity(bvi_workspace *ws, int kb, int shift)
{
    int na = ws->nazi, ns = ws->nsec, np = ws->npad;
    for (int j = 0; j < na; j++) {
        const double *src = ws->w0 + (size_t)((j + shift) % na) * np;
        memcpy(ws->w + ((size_t)kb * na + j) * ns, src, sizeof(double) * ns);
    }
}

wake_params bvi_wake_params(const bvi_input *in)
{
    return (wake_params){.mu = in->mu,
                         .ct = in->ct,
                         .alpha_tpp = in->alpha_tpp,
                         .A = in->A,
                         .B = in->B,
                         .C = in->C,
                         .D = in->D,
                         .rr = in->rr,
                         .contraction = in->wake_contraction};
}

/* The input checked and its prescribed wake (eqs. 2.28-2.31). */
static int wake_of(const bvi_input *in, wake_model *wm, char *err, size_t n)
{
    int rc = input_validate(in, err, n);
    if (rc) return rc;
    wake_params wp = bvi_wake_params(in);
    return wake_init(wm, &wp, err, n);
}

int bvi_section_loads(bvi_workspace *ws, const bvi_input *in, double *dL, char *err, size_t n)
{
    if (!ws || !dL) return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace or output (got %g)", 0.0);
    wake_model wm;
    int rc = wake_of(in, &wm, err, n);
    if (rc) return rc;
    ws->have_w = 0;
    int nodes = age_tables(ws, &wm, in);
    fine_grid(ws, in);
    double gnom = vortex_nominal_strength(in->ct, ws->b);
    int na = ws->nazi, ns = ws->nsec;
    size_t blade = (size_t)na * ns;
    /* All blades and their wakes are alike: blade k at time j sees what blade 0
     * sees at azimuth psi_j + 2 pi k / b, so with nazi a multiple of b blade 0
     * alone is computed and the others are its shifted copies. */
    int shared = (na % ws->b) == 0;
    for (int kb = 0; kb < (shared ? 1 : ws->b); kb++) {
        blade_velocity(ws, nodes, kb, gnom, in);
        if (blade_lift(ws, kb, in, dL + kb * blade) != 0)
            return engine_error(err, n, ENGINE_EINVAL, "bvi: indicial response failed (got %g)", (double)kb);
        copy_velocity(ws, kb, 0);
    }
    if (shared) {
        for (int kb = 1; kb < ws->b; kb++) {
            int sh = kb * na / ws->b;
            for (int j = 0; j < na; j++)
                memcpy(dL + kb * blade + (size_t)j * ns, dL + (size_t)((j + sh) % na) * ns, sizeof(double) * ns);
            copy_velocity(ws, kb, sh);
        }
    }
    ws->have_w = 1;
    return 0;
}

int bvi_tip_vortex(const bvi_workspace *ws, const bvi_input *in, double psi1, double *x, double *y, double *z,
                   double *rc, double *age, char *err, size_t n)
{
    if (!ws || !x || !y || !z || !rc)
        return engine_error(err, n, ENGINE_EINVAL, "bvi: no workspace or output (got %g)", 0.0);
    wake_model wm;
    int st = wake_of(in, &wm, err, n);
    if (st) return st;
    int nodes = ws->nodes;
    double dpsi = 2.0 * M_PI / ws->nazi;
    for (int k = 0; k < ws->b; k++) {
        for (int m = 0; m < nodes; m++) {
            double phi = ws->ages[m] * dpsi;
            size_t o = (size_t)k * nodes + m;
            const double psiv = psi1 + 2.0 * M_PI * k / ws->b - phi;
            wake_position(&wm, psiv, phi, x + o, y + o, z + o);
            rc[o] = vortex_core_radius(in->r0, in->Cv, phi, in->core_growth);
            if (ws->has_tab) {
                /* the hooks' tables at the release azimuth, linear between grid azimuths */
                const bvi_tables *t = &ws->tab;
                double u = psiv / (2.0 * M_PI) * ws->nazi;
                u -= floor(u / ws->nazi) * ws->nazi;
                int j0 = (int)floor(u), j1;
                j0 = j0 >= ws->nazi ? 0 : j0;
                j1 = j0 + 1 == ws->nazi ? 0 : j0 + 1;
                const double f = u - j0;
                const size_t a = (size_t)m * ws->nazi + j0, b = (size_t)m * ws->nazi + j1;
                if (t->wdx) x[o] += (1 - f) * t->wdx[a] + f * t->wdx[b];
                if (t->wdy) y[o] += (1 - f) * t->wdy[a] + f * t->wdy[b];
                if (t->wdz) z[o] += (1 - f) * t->wdz[a] + f * t->wdz[b];
                if (t->ztip) z[o] += (1 - f) * t->ztip[j0] + f * t->ztip[j1];
                if (t->rc) rc[o] = t->rc[m + 1 < nodes ? m : m - 1];
            }
            if (age) age[o] = phi;
        }
    }
    return 0;
}
