/* hart2_fig.h — the HART II baseline figures (tests/data/hart2: 221-microphone
 * BVISPL map, blade 1's C_n M^2 at 0.87 R, measured in the DNW) of one
 * engine configuration: engine options (span_refinement, gust_response, ...)
 * that api/identify_measure.c does not expose, so the engine workspace is
 * made here and the residuals come from engine/ident/measure.h as there.
 * Shared by tests/api/test_hart2_fidelity.c (asserted) and
 * tests/bench/study_fidelity.c (the closing note's table). Header-only:
 * static functions, included by one file of each program. */
#ifndef FRAME_TEST_HART2_FIG_H
#define FRAME_TEST_HART2_FIG_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "api/identify_core.h"
#include "api/identify_measure.h"
#include "api/validate.h"
#include "engine/engine.h"
#include "engine/ident/measure.h"

/* The BVI band of the 4-bladed rotor's airloads: harmonics of the rotor
 * frequency from 10/rev up (the lower ones are the trim's and the wake's
 * lower-harmonic loads). */
#define HART_BVI_HARM  10
#define HART_MAX_LOADS 4096

typedef struct {
    double rms, mean, corr;                                 /* BVISPL model - measured over the plane */
    double hot_meas[2], hot_model_at_meas[2], hot_model[2]; /* [0] advancing (+y), [1] retreating */
    double hot_dist_m[2];
    char hot_meas_mic[2][64], hot_model_mic[2][64];
    double cn_rms;                      /* C_n M^2 model - measured, rms over the measured azimuths */
    double cn_bvi_err;                  /* the same of the >= HART_BVI_HARM content */
    double cn_bvi_pp[2], cn_bvi_rms[2]; /* [0] model, [1] measured: BVI-band peak-to-peak and rms */
    double eval_s;
} hart_fig;

/* x minus its harmonics 0..HART_BVI_HARM-1 (uniform azimuths psi_deg[n] over a revolution) into hp. */
static inline void hart_highpass(const double *psi_deg, const double *x, int n, double *hp)
{
    double a[HART_BVI_HARM], b[HART_BVI_HARM];
    for (int h = 0; h < HART_BVI_HARM; h++) {
        a[h] = b[h] = 0;
        for (int k = 0; k < n; k++) {
            double p = h * psi_deg[k] * M_PI / 180;
            a[h] += x[k] * cos(p), b[h] += x[k] * sin(p);
        }
        a[h] *= (h ? 2.0 : 1.0) / n, b[h] *= 2.0 / n;
    }
    for (int k = 0; k < n; k++) {
        double v = x[k];
        for (int h = 0; h < HART_BVI_HARM; h++) {
            double p = h * psi_deg[k] * M_PI / 180;
            v -= a[h] * cos(p) + b[h] * sin(p);
        }
        hp[k] = v;
    }
}

/* The figures of (opt, params, effects) on the HART II baseline dataset ds
 * (as loaded from tests/data/hart2/bl-dataset.json). 0, or -1 with err. */
static inline int hart_fig_run(const json_t *ds, const engine_options *opt_in, const double *params,
                               const unsigned char *eff, hart_fig *F, char *err, size_t en)
{
    memset(F, 0, sizeof *F);
    api_rotor rot;
    api_response res = {0};
    if (api_rotor_parse(json_object_get(ds, "rotor"), "rotor", &rot, &res)) {
        api_response_clear(&res);
        return snprintf(err, en, "rotor"), -1;
    }
    const json_t *jc = json_array_get(json_object_get(ds, "conditions"), 0);
    identify_cond ic = {0};
    identify_meas m;
    char field[64];
    int rc = identify_cond_load_any(&ic, jc, &rot, NULL, 0, err, en);
    if (!rc) rc = identify_meas_read(&m, jc, rot.r.blades, ic.period_s, NULL, field, sizeof field, err, en);
    if (rc) {
        identify_cond_free(&ic);
        api_rotor_free(&rot);
        return -1;
    }
    engine_options opt = *opt_in;
    opt.samples = m.samples > 0 ? m.samples : 256; /* as identify_meas_eval_alloc */
    engine_workspace *ews = engine_workspace_alloc(&rot.r, m.xyz, m.nlev, &opt, err, en);
    measure_sizes sz = {m.nlev, m.has_loads ? m.sl.n : 0, 0};
    measure_workspace *mw = ews ? measure_workspace_alloc(ews, &rot.r, &sz, err, en) : NULL;
    engine_result r;
    measure_levels_result lr;
    measure_loads_result ld;
    measure_levels set = {m.nlev, m.lv, NULL};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    rc = !mw || engine_evaluate(ews, &ic.cond, params, eff, &r, err, en) ||
         measure_levels_residual(mw, ews, &r, &set, &lr, err, en) || !m.has_loads || m.sl.n > HART_MAX_LOADS ||
         measure_section_loads_residual(mw, ews, &m.sl, &ld, err, en);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    F->eval_s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    if (!rc) {
        double s = 0, s2 = 0, sm = 0, sd = 0, smm = 0, sdd = 0, smd = 0;
        int n = 0, hm[2] = {0, 0}, hd[2] = {0, 0};
        for (int side = 0; side < 2; side++) F->hot_meas[side] = F->hot_model[side] = -1e9;
        for (int o = 0; o < m.nlev; o++) {
            if (!m.lv[o].has[MEASURE_BVISPL]) continue;
            double me = m.lv[o].db[MEASURE_BVISPL], mo = lr.model_db[(size_t)o * MEASURE_NSLOTS + MEASURE_BVISPL];
            double d = mo - me;
            s += d, s2 += d * d, sm += me, sd += mo, smm += me * me, sdd += mo * mo, smd += me * mo, n++;
            int side = m.xyz[o].y_m > 0 ? 0 : 1; /* +y: advancing */
            if (me > F->hot_meas[side]) F->hot_meas[side] = me, hm[side] = o;
            if (mo > F->hot_model[side]) F->hot_model[side] = mo, hd[side] = o;
        }
        F->rms = sqrt(s2 / n);
        F->mean = s / n;
        double cov = smd / n - (sm / n) * (sd / n), vm = smm / n - pow(sm / n, 2), vd = sdd / n - pow(sd / n, 2);
        F->corr = vm > 0 && vd > 0 ? cov / sqrt(vm * vd) : NAN;
        for (int side = 0; side < 2; side++) {
            int a = hm[side], b = hd[side];
            F->hot_model_at_meas[side] = lr.model_db[(size_t)a * MEASURE_NSLOTS + MEASURE_BVISPL];
            F->hot_dist_m[side] = hypot(m.xyz[a].x_m - m.xyz[b].x_m, m.xyz[a].y_m - m.xyz[b].y_m);
            snprintf(F->hot_meas_mic[side], sizeof F->hot_meas_mic[side], "%s", m.label[a]);
            snprintf(F->hot_model_mic[side], sizeof F->hot_model_mic[side], "%s", m.label[b]);
        }
        /* C_n M^2: whole signal, and its BVI band (>= HART_BVI_HARM per rev) */
        static double meas[HART_MAX_LOADS], hpm[HART_MAX_LOADS], hpd[HART_MAX_LOADS], dif[HART_MAX_LOADS];
        const int nl = ld.n;
        double c2 = 0;
        for (int k = 0; k < nl; k++) c2 += ld.diff[k] * ld.diff[k], meas[k] = ld.model[k] - ld.diff[k];
        F->cn_rms = sqrt(c2 / nl);
        hart_highpass(m.sl.azimuth_deg, ld.model, nl, hpm);
        hart_highpass(m.sl.azimuth_deg, meas, nl, hpd);
        double e2 = 0, q[2] = {0, 0}, lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
        for (int k = 0; k < nl; k++) {
            dif[k] = hpm[k] - hpd[k];
            e2 += dif[k] * dif[k];
            const double v[2] = {hpm[k], hpd[k]};
            for (int j = 0; j < 2; j++) q[j] += v[j] * v[j], lo[j] = fmin(lo[j], v[j]), hi[j] = fmax(hi[j], v[j]);
        }
        F->cn_bvi_err = sqrt(e2 / nl);
        for (int j = 0; j < 2; j++) F->cn_bvi_pp[j] = hi[j] - lo[j], F->cn_bvi_rms[j] = sqrt(q[j] / nl);
    }
    measure_workspace_free(mw);
    engine_workspace_free(ews);
    identify_meas_free(&m);
    identify_cond_free(&ic);
    api_rotor_free(&rot);
    return rc ? -1 : 0;
}

static inline void hart_fig_print(const char *what, const hart_fig *F)
{
    printf("%s\n  BVISPL over the 221 microphones: rms %.2f dB, mean %+.2f dB, correlation %.3f (%.2f s)\n", what,
           F->rms, F->mean, F->corr, F->eval_s);
    const char *side[2] = {"advancing", "retreating"};
    for (int k = 0; k < 2; k++)
        printf("  %s hot spot: measured %.1f dB at %s; model there %.1f dB (%+.1f); model's own %.1f dB at %s, "
               "%.2f m away\n",
               side[k], F->hot_meas[k], F->hot_meas_mic[k], F->hot_model_at_meas[k],
               F->hot_model_at_meas[k] - F->hot_meas[k], F->hot_model[k], F->hot_model_mic[k], F->hot_dist_m[k]);
    printf("  C_n M^2 at 0.87 R: rms error %.4f; BVI band (>= %d/rev): rms error %.4f, peak-to-peak model %.4f / "
           "measured %.4f, rms model %.4f / measured %.4f\n",
           F->cn_rms, HART_BVI_HARM, F->cn_bvi_err, F->cn_bvi_pp[0], F->cn_bvi_pp[1], F->cn_bvi_rms[0],
           F->cn_bvi_rms[1]);
}

static inline json_t *hart_fig_dataset(void)
{
    json_error_t e;
    return json_load_file("tests/data/hart2/bl-dataset.json", 0, &e);
}

#endif
