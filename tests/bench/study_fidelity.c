/* study_fidelity.c — the closing-note table of issue 16: for each item with a
 * switch, its effect with default parameters on the OLS baseline (mu 0.164,
 * M_H 0.62, C_T 0.0054, lambda 0.0135, observers at 3.25 m: BVISPL, OASPL,
 * LFSPL at a few directions) and on the HART II baseline map (BVISPL against
 * the 221 measured microphones: rms, mean, correlation, both hot spots;
 * C_n M^2 at 0.87 R), with the switch off and on.
 *
 * Run-time switches (engine_options): span_refinement (item 3), gust_response
 * (item 4), ground_level (item 6; with ground_reflection on, height its
 * default). Build-time switches of engine/effects/bvi_effect.c (items 1 and
 * 2): BVI_KEEP_LOW 1 keeps the wake loads' harmonics 0..5, BVI_INPLANE 0
 * radiates the normal force alone; the Makefile links the variants
 * study_fidelity_keep_low and study_fidelity_no_inplane (the same source over
 * a bvi_effect.o built with the switch), which this program runs with --raw
 * and reads back. Item 5 (bvi_chordwise, engine/bvi_chord.c) is the run-time
 * option 0 -> 4 chordwise nodes. Not here: item 6's tail-rotor record (the OLS and HART baselines have no
 * tail rotor), item 7 (bounds: no effect at default parameters).
 *
 * Build and run: make build/tests/bench/study_fidelity build/tests/bench/study_fidelity_keep_low
 * build/tests/bench/study_fidelity_no_inplane && build/tests/bench/study_fidelity (from the tree's root). */
#include <libgen.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "engine/effects.h"
#include "tests/support/hart2_fig.h"
#include "tests/support/ols_rotor.h"

#define NDIR 6
static const double dirs[NDIR][2] = {{180, 0}, {150, 0}, {180, 10}, {150, 30}, {120, 45}, {0, 90}};
static const char *const dir_name[NDIR] = {"in-plane ahead (az 180, el 0)",    "in-plane advancing (150, 0)",
                                           "10 deg below ahead (180, 10)",     "30 deg below advancing (150, 30)",
                                           "45 deg below advancing (120, 45)", "straight below (el 90)"};
#define NRAW (NDIR * 3 + 7)

typedef struct {
    double ols[NDIR][3]; /* BVISPL, OASPL, LFSPL */
    hart_fig H;
} figs;

static json_t *hart;

static int figures(const engine_options *o, int ground, figs *F)
{
    double p[256];
    unsigned char eff[64];
    effects_defaults(p, eff);
    if (ground) eff[effects_find("ground_reflection")] = 1;
    engine_rotor rot = ols_blade();
    engine_observer obs[NDIR];
    for (int k = 0; k < NDIR; k++) {
        double az = dirs[k][0] * M_PI / 180, el = dirs[k][1] * M_PI / 180, r = 3.25;
        obs[k] = (engine_observer){r * cos(el) * cos(az), r * cos(el) * sin(az), -r * sin(el)};
    }
    char err[256];
    engine_workspace *ws = engine_workspace_alloc(&rot, obs, NDIR, o, err, sizeof err);
    engine_condition c = {.mu = 0.164,
                          .mach_hover = 0.62,
                          .ct = 0.0054,
                          .lambda = 0.0135,
                          .density_kg_m3 = 1.225,
                          .sound_speed_m_s = 340.3};
    engine_result r;
    if (!ws || engine_evaluate(ws, &c, p, eff, &r, err, sizeof err)) {
        fprintf(stderr, "OLS: %s\n", err);
        engine_workspace_free(ws);
        return -1;
    }
    for (int k = 0; k < NDIR; k++)
        F->ols[k][0] = r.metrics[k].bvispl_db, F->ols[k][1] = r.metrics[k].oaspl_db,
        F->ols[k][2] = r.metrics[k].lfspl_db;
    engine_workspace_free(ws);
    if (hart_fig_run(hart, o, p, eff, &F->H, err, sizeof err)) return fprintf(stderr, "HART: %s\n", err), -1;
    return 0;
}

static void raw_of(const figs *F, double *v)
{
    int j = 0;
    for (int k = 0; k < NDIR; k++)
        for (int m = 0; m < 3; m++) v[j++] = F->ols[k][m];
    const hart_fig *H = &F->H;
    const double h[7] = {H->rms,    H->mean,      H->corr, H->hot_model_at_meas[0], H->hot_model_at_meas[1],
                         H->cn_rms, H->cn_bvi_err};
    for (int m = 0; m < 7; m++) v[j++] = h[m];
}

static void raw_to(const double *v, figs *F)
{
    int j = 0;
    for (int k = 0; k < NDIR; k++)
        for (int m = 0; m < 3; m++) F->ols[k][m] = v[j++];
    hart_fig *H = &F->H;
    H->rms = v[j++], H->mean = v[j++], H->corr = v[j++], H->hot_model_at_meas[0] = v[j++];
    H->hot_model_at_meas[1] = v[j++], H->cn_rms = v[j++], H->cn_bvi_err = v[j++];
}

/* A variant build's default figures (--raw), next to this program. */
static int variant(const char *self, const char *name, figs *F)
{
    char path[1024], buf[8192];
    snprintf(buf, sizeof buf, "%s", self);
    snprintf(path, sizeof path, "%s/%s --raw", dirname(buf), name);
    FILE *f = popen(path, "r");
    if (!f) return -1;
    double v[NRAW];
    int got = 0;
    while (got < NRAW && fscanf(f, "%lf", &v[got]) == 1) got++;
    int st = pclose(f);
    if (got != NRAW || st) return fprintf(stderr, "%s: %d numbers, status %d\n", path, got, st), -1;
    raw_to(v, F);
    return 0;
}

static void table(const char *item, const char *off, const char *on, const figs *A, const figs *B)
{
    printf("\n== %s: off = %s, on = %s\n", item, off, on);
    printf("  OLS baseline, 3.25 m          BVISPL off -> on (delta)     OASPL off -> on (delta)      LFSPL off -> "
           "on (delta)\n");
    for (int k = 0; k < NDIR; k++) {
        printf("  %-34s", dir_name[k]);
        for (int m = 0; m < 3; m++)
            printf(" %6.1f -> %6.1f (%+5.2f)", A->ols[k][m], B->ols[k][m], B->ols[k][m] - A->ols[k][m]);
        printf("\n");
    }
    const hart_fig *a = &A->H, *b = &B->H;
    printf("  HART II map, default params:  BVISPL rms %.2f -> %.2f dB (%+.2f), mean %+.2f -> %+.2f dB, correlation "
           "%.3f -> %.3f\n",
           a->rms, b->rms, b->rms - a->rms, a->mean, b->mean, a->corr, b->corr);
    printf("  HART II hot spots (measured 113.5 advancing, 111.5 retreating): model %.1f -> %.1f dB (%+.2f), "
           "%.1f -> %.1f dB (%+.2f)\n",
           a->hot_model_at_meas[0], b->hot_model_at_meas[0], b->hot_model_at_meas[0] - a->hot_model_at_meas[0],
           a->hot_model_at_meas[1], b->hot_model_at_meas[1], b->hot_model_at_meas[1] - a->hot_model_at_meas[1]);
    printf("  HART II C_n M^2 at 0.87 R: rms error %.4f -> %.4f, BVI band (>= %d/rev) %.4f -> %.4f\n", a->cn_rms,
           b->cn_rms, HART_BVI_HARM, a->cn_bvi_err, b->cn_bvi_err);
}

int main(int argc, char **argv)
{
    hart = hart_fig_dataset();
    if (!hart) return fprintf(stderr, "tests/data/hart2/bl-dataset.json: run from the tree's root\n"), 2;
    figs D;
    engine_options o0 = {0};
    if (argc > 1 && !strcmp(argv[1], "--raw")) {
        if (figures(&o0, 0, &D)) return 1;
        double v[NRAW];
        raw_of(&D, v);
        for (int j = 0; j < NRAW; j++) printf("%.17g\n", v[j]);
        json_decref(hart);
        return 0;
    }
    if (figures(&o0, 0, &D)) return 1;
    printf("issue 16 study: each switch off and on, default parameters (this build: BVI_KEEP_LOW 0, BVI_INPLANE 1)\n");
    figs A, B;
    engine_options a = {.span_refinement = -1}, b = {.span_refinement = 1};
    if (figures(&a, 0, &A) || figures(&b, 0, &B)) return 1;
    table("item 3, span_refinement", "-1 (strip radii)", "1 (clustered near the vortices)", &A, &B);
    a = (engine_options){.gust_response = 0}, b = (engine_options){.gust_response = 1};
    if (figures(&a, 0, &A) || figures(&b, 0, &B)) return 1;
    table("item 4, gust_response", "0 (Wagner, the seed's)", "1 (Kuessner)", &A, &B);
    a = (engine_options){.bvi_chordwise = 0}, b = (engine_options){.bvi_chordwise = 4};
    if (figures(&a, 0, &A) || figures(&b, 0, &B)) return 1;
    table("item 5, bvi_chordwise", "0 (compact, quarter chord)", "4 (flat-plate loading at 4 chordwise nodes)", &A, &B);
    a = (engine_options){.ground_level = 0}, b = (engine_options){.ground_level = 1};
    if (figures(&a, 1, &A) || figures(&b, 1, &B)) return 1;
    table("item 6, ground_level (ground_reflection on, height 10 m)", "0 (plane parallel to the TPP)",
          "1 (level plane)", &A, &B);
    if (variant(argv[0], "study_fidelity_keep_low", &A))
        printf("\n== item 1: build study_fidelity_keep_low to measure it\n");
    else
        table("item 1, low-harmonic removal of the wake loads", "BVI_KEEP_LOW 1 (harmonics 0..5 kept)",
              "the model (removed)", &A, &D);
    if (variant(argv[0], "study_fidelity_no_inplane", &A))
        printf("\n== item 2: build study_fidelity_no_inplane to measure it\n");
    else
        table("item 2, in-plane BVI force", "BVI_INPLANE 0 (normal force alone)", "the model (lift tilted)", &A, &D);
    json_decref(hart);
    return 0;
}
