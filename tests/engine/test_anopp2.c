/*
 * test_anopp2.c — the engine against NASA ANOPP2 (compact Farassat 1A) for
 * the ten CROTOR propeller cases of tests/data/anopp2 (see PROVENANCE.md).
 *
 * Each case runs exactly as the /timehistory request describes it: sections,
 * prescribed steady loads, compact thickness, alpha_tpp = -90 deg (medium
 * along -z), observer moving with the hub. Criterion (upstream's): max |dp|
 * over ANOPP2's peak-to-peak after the best circular time shift, below 1 %
 * (thickness) and 0.5 % (loading). The engine's signal is evaluated at
 * ANOPP2's sample times by its Fourier series (exact for the sampled
 * signal), the mean over those samples removed from both.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "engine/engine.h"

#define MAXS 64
#define MAXE 1024

typedef struct {
    char name[128];
    double rpm, R, mu, mh, alpha, rho, c0, az, el, robs;
    int blades, ns, ne;
    double r[MAXS], dr[MAXS], chord[MAXS], twist[MAXS], area[MAXS], fn[MAXS], fc[MAXS];
    double t[MAXE], pth[MAXE], pld[MAXE];
} anopp2_case;

static const char *data_dir(void)
{
    const char *d = getenv("FRAME_TEST_DATA");
    return d ? d : "tests/data";
}

static int read_case(const char *file, anopp2_case *c)
{
    char path[512];
    snprintf(path, sizeof path, "%s/anopp2/%s.txt", data_dir(), file);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    int ok =
        fscanf(f, " case %127s rpm %lf rotor %d %lf condition %lf %lf %lf %lf %lf observer %lf %lf %lf sections %d",
               c->name, &c->rpm, &c->blades, &c->R, &c->mu, &c->mh, &c->alpha, &c->rho, &c->c0, &c->az, &c->el,
               &c->robs, &c->ns) == 13 &&
        c->ns <= MAXS;
    for (int i = 0; ok && i < c->ns; i++)
        ok = fscanf(f, "%lf %lf %lf %lf %lf %lf %lf", &c->r[i], &c->dr[i], &c->chord[i], &c->twist[i], &c->area[i],
                    &c->fn[i], &c->fc[i]) == 7;
    ok = ok && fscanf(f, " expected %d", &c->ne) == 1 && c->ne <= MAXE;
    for (int i = 0; ok && i < c->ne; i++) ok = fscanf(f, "%lf %lf %lf", &c->t[i], &c->pth[i], &c->pld[i]) == 3;
    fclose(f);
    return ok ? 0 : -1;
}

/* Fourier coefficients of a periodic sampled signal p[n], evaluated at t / T. */
typedef struct {
    int n;
    double a[MAXE * 2], b[MAXE * 2];
} fourier;

static void fourier_fit(const double *p, int n, fourier *F)
{
    F->n = n;
    for (int h = 0; h <= n / 2; h++) {
        double a = 0, b = 0;
        for (int k = 0; k < n; k++) {
            double ph = 2.0 * M_PI * h * k / n;
            a += p[k] * cos(ph);
            b += p[k] * sin(ph);
        }
        double s = (h == 0 || 2 * h == n) ? 1.0 / n : 2.0 / n;
        F->a[h] = a * s;
        F->b[h] = b * s;
    }
}

static double fourier_eval(const fourier *F, double u)
{
    double v = 0.0;
    for (int h = 0; h <= F->n / 2; h++) {
        double ph = 2.0 * M_PI * h * u;
        v += F->a[h] * cos(ph) + F->b[h] * sin(ph);
    }
    return v;
}

/* max |dp| / peak-to-peak for time shift s (fraction of the period). */
static double shifted_error(const fourier *F, const anopp2_case *c, const double *ref, double period, double s)
{
    double m[MAXE], mm = 0.0, rm = 0.0, lo = ref[0], hi = ref[0], err = 0.0;
    for (int i = 0; i < c->ne; i++) {
        m[i] = fourier_eval(F, c->t[i] / period + s);
        mm += m[i];
        rm += ref[i];
        lo = fmin(lo, ref[i]);
        hi = fmax(hi, ref[i]);
    }
    mm /= c->ne;
    rm /= c->ne;
    for (int i = 0; i < c->ne; i++) err = fmax(err, fabs((m[i] - mm) - (ref[i] - rm)));
    return err / (hi - lo);
}

static double best_shift_error(const double *p, int n, const anopp2_case *c, const double *ref, double period)
{
    static fourier F;
    fourier_fit(p, n, &F);
    /* coarse scan, then golden section around the best */
    const int nc = 256;
    double best = 1e300, sb = 0.0;
    for (int k = 0; k < nc; k++) {
        double e = shifted_error(&F, c, ref, period, (double)k / nc);
        if (e < best) best = e, sb = (double)k / nc;
    }
    double a = sb - 1.0 / nc, b = sb + 1.0 / nc, g = 0.5 * (sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = shifted_error(&F, c, ref, period, x1), f2 = shifted_error(&F, c, ref, period, x2);
    for (int it = 0; it < 40; it++) {
        if (f1 < f2) {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = shifted_error(&F, c, ref, period, x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = shifted_error(&F, c, ref, period, x2);
        }
    }
    return fmin(best, fmin(f1, f2));
}

/* Run one case through the engine; errors of thickness and loading. */
static void run_case(const char *file, double *eth, double *eld)
{
    static anopp2_case c;
    assert_int_equal(read_case(file, &c), 0);
    engine_rotor rot = {0};
    rot.blades = c.blades;
    rot.radius_m = c.R;
    rot.root_cutout = (c.r[0] - 0.5 * c.dr[0]) / c.R;
    rot.nsections = c.ns;
    rot.sec_r_m = c.r;
    rot.sec_dr_m = c.dr;
    rot.sec_chord_m = c.chord;
    rot.sec_twist_deg = c.twist;
    rot.sec_area_m2 = c.area;
    engine_loads loads = {c.ns, c.r, c.fn, c.fc};
    engine_options opt = {0};
    opt.samples = 1024;
    opt.thickness_model = ENGINE_THICKNESS_COMPACT;
    opt.loads = &loads;
    double az = c.az * M_PI / 180.0, el = c.el * M_PI / 180.0;
    engine_observer ob = {c.robs * cos(el) * cos(az), c.robs * cos(el) * sin(az), -c.robs * sin(el)};
    char err[256] = "";
    engine_workspace *ws = engine_workspace_alloc(&rot, &ob, 1, &opt, err, sizeof err);
    if (!ws) fail_msg("alloc: %s", err);
    engine_condition cond = {c.mu, c.mh, 0.0, 0.0, c.rho, c.c0, 1, c.alpha};
    double params[256];
    unsigned char eff[64];
    effects_defaults(params, eff);
    engine_result res;
    if (engine_evaluate(ws, &cond, params, eff, &res, err, sizeof err)) fail_msg("evaluate: %s", err);
    assert_non_null(res.component_pa[ENGINE_COMP_THICKNESS]);
    assert_non_null(res.component_pa[ENGINE_COMP_LOADING]);
    double period = 60.0 / c.rpm;
    assert_true(fabs(res.period_s - period) < 1e-9 * period);
    *eth = best_shift_error(res.component_pa[ENGINE_COMP_THICKNESS], res.samples, &c, c.pth, period);
    *eld = best_shift_error(res.component_pa[ENGINE_COMP_LOADING], res.samples, &c, c.pld, period);
    printf("   %-40s rpm %5.0f  thickness %.4f %%  loading %.4f %%\n", c.name, c.rpm, 100 * *eth, 100 * *eld);
    engine_workspace_free(ws);
}

static void check(const char *file)
{
    double eth, eld;
    run_case(file, &eth, &eld);
    assert_true(eth < 0.01);
    assert_true(eld < 0.005);
}

#define CASE(fn, file)           \
    static void fn(void **state) \
    {                            \
        (void)state;             \
        check(file);             \
    }
CASE(omega02, "anopp2_const_vel_omega02")
CASE(omega02_45, "anopp2_const_vel_omega02_theta-45")
CASE(omega04, "anopp2_const_vel_omega04")
CASE(omega04_45, "anopp2_const_vel_omega04_theta-45")
CASE(omega06, "anopp2_const_vel_omega06")
CASE(omega06_45, "anopp2_const_vel_omega06_theta-45")
CASE(omega08, "anopp2_const_vel_omega08")
CASE(omega08_45, "anopp2_const_vel_omega08_theta-45")
CASE(omega10, "anopp2_const_vel_omega10")
CASE(omega10_45, "anopp2_const_vel_omega10_theta-45")

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(omega02),    cmocka_unit_test(omega02_45), cmocka_unit_test(omega04),
        cmocka_unit_test(omega04_45), cmocka_unit_test(omega06),    cmocka_unit_test(omega06_45),
        cmocka_unit_test(omega08),    cmocka_unit_test(omega08_45), cmocka_unit_test(omega10),
        cmocka_unit_test(omega10_45),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
