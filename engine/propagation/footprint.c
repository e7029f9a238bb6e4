/* footprint.c — one receiver along a flight path (see footprint.h). */
#include "engine/propagation/footprint.h"
#include "engine/flight/dedoppler.h"
#include "engine/signal/metrics.h"
#include "engine/signal/units.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct footprint_workspace {
    int nemit, max_tones;
    double *t, *la, *ms, *dt, *band; /* [nemit], band [nemit * BANDS_N] */
    int *order;                      /* reception order */
    double *tmp;                     /* [nemit * (BANDS_N + 4)] for sorting */
    double *tone_ms;                 /* [max_tones] */
    double lo[BANDS_N], hi[BANDS_N], fc[BANDS_N];
    double zsigma; /* sigma the impedances are for */
    double complex z[BANDS_N];
};

footprint_workspace *footprint_workspace_alloc(int nemit, int max_tones)
{
    if (nemit < 1 || max_tones < 1) return NULL;
    footprint_workspace *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->nemit = nemit, w->max_tones = max_tones;
    size_t n = (size_t)nemit;
    w->t = malloc(sizeof(double) * n * (4 + BANDS_N));
    w->tmp = malloc(sizeof(double) * n * (4 + BANDS_N));
    w->order = malloc(sizeof(int) * n);
    w->tone_ms = malloc(sizeof(double) * (size_t)max_tones);
    if (!w->t || !w->tmp || !w->order || !w->tone_ms) {
        footprint_workspace_free(w);
        return NULL;
    }
    w->la = w->t + n, w->ms = w->la + n, w->dt = w->ms + n, w->band = w->dt + n;
    for (int b = 0; b < BANDS_N; b++) bands_edges(b, &w->lo[b], &w->hi[b]), w->fc[b] = bands_center_hz(b);
    w->zsigma = NAN;
    return w;
}

void footprint_workspace_free(footprint_workspace *w)
{
    if (!w) return;
    free(w->t);
    free(w->tmp);
    free(w->order);
    free(w->tone_ms);
    free(w);
}

/* Bilinear weights of direction (az, el) on the source grid: corners c[4] (cell indices), weights g[4]. */
static void direction_weights(const footprint_source *s, double az, double el, int c[4], double g[4])
{
    double ast = 360.0 / s->naz, fa = az / ast;
    int j0 = (int)floor(fa);
    double ua = fa - j0;
    j0 %= s->naz;
    if (j0 < 0) j0 += s->naz;
    int j1 = (j0 + 1) % s->naz;
    double fe = (el - s->el0_deg) / s->el_step_deg;
    int i0;
    double ue;
    if (s->nel < 2 || fe <= 0) {
        i0 = 0, ue = 0;
    } else if (fe >= s->nel - 1) {
        i0 = s->nel - 2, ue = 1;
    } else {
        i0 = (int)floor(fe), ue = fe - i0;
    }
    int i1 = s->nel < 2 ? i0 : i0 + 1;
    c[0] = i0 * s->naz + j0, c[1] = i0 * s->naz + j1, c[2] = i1 * s->naz + j0, c[3] = i1 * s->naz + j1;
    g[0] = (1 - ue) * (1 - ua), g[1] = (1 - ue) * ua, g[2] = ue * (1 - ua), g[3] = ue * ua;
}

int footprint_receiver(footprint_workspace *w, const footprint_source *src, int nsrc, const footprint_emission *em,
                       int nemit, const footprint_options *o, const double rec[3], footprint_history *out)
{
    if (!w || nemit > w->nemit || nemit < 1 || !(o->sound_speed_m_s > 0)) return -1;
    const double c0 = o->sound_speed_m_s, p02 = UNITS_PREF_PA * UNITS_PREF_PA, ln10_10 = M_LN10 / 10.0;
    if (o->ground == FOOTPRINT_GROUND_SOFT && !(w->zsigma == o->flow_resistivity_pa_s_m2)) {
        for (int b = 0; b < BANDS_N; b++)
            w->z[b] = propagation_delany_bazley(w->fc[b], o->flow_resistivity_pa_s_m2, o->density_kg_m3);
        w->zsigma = o->flow_resistivity_pa_s_m2;
    }
    double gband[BANDS_N], bms[BANDS_N];
    for (int k = 0; k < nemit; k++) {
        const footprint_emission *e = &em[k];
        const footprint_source *s = &src[e->source < 0 || e->source >= nsrc ? 0 : e->source];
        double d[3] = {rec[0] - e->pos_m[0], rec[1] - e->pos_m[1], rec[2] - e->pos_m[2]};
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (r < 1.0) r = 1.0;
        double mr = (e->vel_m_s[0] * d[0] + e->vel_m_s[1] * d[1] + e->vel_m_s[2] * d[2]) / (r * c0);
        if (mr > 0.95) mr = 0.95; /* subsonic flight only; guards the Doppler factor */
        double dop = propagation_doppler(mr);
        w->t[k] = e->t_s + r / c0;
        w->dt[k] = (1 - mr) * e->weight_s;
        double az, el;
        dedoppler_direction(d, e->heading_deg, e->pitch_deg, e->roll_deg, &az, &el);
        int cc[4];
        double g[4];
        direction_weights(s, az, el, cc, g);
        int nt = s->ntone < w->max_tones ? s->ntone : w->max_tones;
        for (int n = 0; n < nt; n++) w->tone_ms[n] = 0;
        for (int q = 0; q < 4; q++) {
            if (g[q] == 0) continue;
            const double *m = s->ms_pa2 + (size_t)cc[q] * s->ntone;
            for (int n = 0; n < nt; n++) w->tone_ms[n] += g[q] * m[n];
        }
        /* ground geometry: image source below the plane */
        double r1 = r, zs = e->pos_m[2], zr = rec[2];
        double h2 = d[0] * d[0] + d[1] * d[1], r2 = sqrt(h2 + (zs + zr) * (zs + zr));
        double psi = r2 > 0 ? asin(fmin(1.0, (zs + zr) / r2)) : M_PI / 2;
        for (int b = 0; b < BANDS_N; b++) gband[b] = -1, bms[b] = 0; /* -1: not computed yet */
        double spread = s->r_ref_m * s->r_ref_m / (r * r), msa = 0;
        int b = 0;
        for (int n = 0; n < nt; n++) {
            double f = s->freq_hz[n] * dop, m = w->tone_ms[n];
            if (!(m > 0) || f < w->lo[0]) continue;
            while (b < BANDS_N && f >= w->hi[b]) b++;
            if (b >= BANDS_N) break;
            if (gband[b] < 0) {
                if (o->ground == FOOTPRINT_GROUND_NONE) {
                    gband[b] = 1;
                } else {
                    double fc = w->fc[b], k = 2 * M_PI * fc / c0;
                    double complex qq = o->ground == FOOTPRINT_GROUND_HARD
                                            ? 1.0
                                            : propagation_spherical_reflection(w->z[b], k, r2, psi);
                    gband[b] = propagation_ground_factor(qq, r1, r2, w->lo[b], w->hi[b], c0);
                }
            }
            double att = o->absorption ? exp(-propagation_alpha_db_m(&o->air, f) * r * ln10_10) : 1.0;
            double v = m * spread * att * gband[b];
            bms[b] += v;
            msa += v * metrics_a_weighting_gain(f);
        }
        w->ms[k] = msa;
        w->la[k] = msa > 0 ? 10 * log10(msa / p02) : -INFINITY;
        if (o->want_bands)
            for (int q = 0; q < BANDS_N; q++)
                w->band[(size_t)k * BANDS_N + q] = bms[q] > 0 ? 10 * log10(bms[q] / p02) : -INFINITY;
    }
    /* reception times are increasing for a subsonic source along a path sampled forward in time; sort if a
     * turn or a hover made them cross (insertion sort: nearly sorted input) */
    int sorted = 1;
    for (int k = 1; k < nemit; k++)
        if (w->t[k] < w->t[k - 1]) sorted = 0;
    if (!sorted) {
        for (int k = 0; k < nemit; k++) w->order[k] = k;
        for (int k = 1; k < nemit; k++) {
            int v = w->order[k], j = k - 1;
            while (j >= 0 && w->t[w->order[j]] > w->t[v]) w->order[j + 1] = w->order[j], j--;
            w->order[j + 1] = v;
        }
        size_t n = (size_t)nemit;
        memcpy(w->tmp, w->t, sizeof(double) * n * (4 + BANDS_N));
        double *ot = w->tmp, *ol = ot + n, *om = ol + n, *od = om + n, *ob = od + n;
        for (int k = 0; k < nemit; k++) {
            int s = w->order[k];
            w->t[k] = ot[s], w->la[k] = ol[s], w->ms[k] = om[s], w->dt[k] = od[s];
            if (o->want_bands)
                memcpy(w->band + (size_t)k * BANDS_N, ob + (size_t)s * BANDS_N, sizeof(double) * BANDS_N);
        }
    }
    out->n = nemit;
    out->t_s = w->t, out->la_db = w->la, out->ms_a = w->ms, out->dt_s = w->dt;
    out->band_db = o->want_bands ? w->band : NULL;
    return 0;
}
