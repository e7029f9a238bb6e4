/* test_signature.c — bands, direction classes, lines and projections
 * (engine/signal/signature.h) against hand-computed values. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "engine/signal/signature.h"

#define near(got, want, tol) assert_true(fabs((got) - (want)) <= (tol))

/* Blade-passage harmonic k = n / b: 1..5 lower, 6..40 BVI, above high;
 * rotor harmonics that are not multiples of b are "other". */
static void bands_of_harmonics(void **state)
{
    (void)state;
    assert_int_equal(signature_band_of(1, 2), SIGNATURE_OTHER);
    assert_int_equal(signature_band_of(2, 2), SIGNATURE_LOWER);
    assert_int_equal(signature_band_of(10, 2), SIGNATURE_LOWER); /* k = 5 */
    assert_int_equal(signature_band_of(12, 2), SIGNATURE_BVI);   /* k = 6 */
    assert_int_equal(signature_band_of(80, 2), SIGNATURE_BVI);   /* k = 40 */
    assert_int_equal(signature_band_of(82, 2), SIGNATURE_HIGH);  /* k = 41 */
    assert_int_equal(signature_band_of(81, 2), SIGNATURE_OTHER);
    assert_int_equal(signature_band_of(20, 4), SIGNATURE_LOWER); /* k = 5 */
    assert_int_equal(signature_band_of(7, 0), SIGNATURE_BVI);    /* b < 1 counts as 1 */
    assert_string_equal(signature_band_name(SIGNATURE_LOWER), "lower_harmonics");
    assert_string_equal(signature_band_name(SIGNATURE_OTHER), "non_blade_passage");
    assert_string_equal(signature_band_name(SIGNATURE_NBANDS), "?");
    assert_string_equal(signature_direction_name(SIGNATURE_AFT), "aft");
    assert_string_equal(signature_direction_name(-1), "?");
}

/* p_k = 3 + 2 cos(2 pi k/16) + 0.5 sin(6 pi k/16) + 0.25 (-1)^k: amplitudes
 * 3 (mean), 2 (n = 1), 0.5 (n = 3), and the Nyquist line's mean square
 * 0.0625 as amp^2 / 2, so amp[8] = 0.25 sqrt 2. Bands of the mean squares
 * (2^2/2 = 2, 0.5^2/2 = 0.125, 0.0625) sum to the variance. */
static void harmonics_and_bands(void **state)
{
    (void)state;
    const int N = 16;
    double p[16], amp[9], e[SIGNATURE_NBANDS];
    for (int k = 0; k < N; k++)
        p[k] = 3 + 2 * cos(2 * M_PI * k / N) + 0.5 * sin(6 * M_PI * k / N) + 0.25 * (k % 2 ? -1 : 1);
    signature_harmonics(p, N, amp);
    const double want[9] = {3, 2, 0, 0.5, 0, 0, 0, 0, 0.25 * sqrt(2.0)};
    for (int n = 0; n <= 8; n++) near(amp[n], want[n], 1e-13);
    double var = 0, mean = 0;
    for (int k = 0; k < N; k++) mean += p[k] / N;
    for (int k = 0; k < N; k++) var += (p[k] - mean) * (p[k] - mean) / N;
    near(var, 2 + 0.125 + 0.0625, 1e-13);
    /* one blade: n = 1, 3 lower, n = 8 BVI (k = 8) */
    signature_bands(amp, 9, 1, e);
    near(e[SIGNATURE_LOWER], 2.125, 1e-13);
    near(e[SIGNATURE_BVI], 0.0625, 1e-13);
    near(e[SIGNATURE_HIGH], 0, 0);
    near(e[SIGNATURE_OTHER], 0, 1e-28);
    /* two blades: n = 1, 3 are not blade passage, n = 8 is k = 4 (lower) */
    signature_bands(amp, 9, 2, e);
    near(e[SIGNATURE_OTHER], 2.125, 1e-13);
    near(e[SIGNATURE_LOWER], 0.0625, 1e-13);
    near(e[SIGNATURE_BVI] + e[SIGNATURE_HIGH], 0, 1e-28);
    near(e[0] + e[1] + e[2] + e[3], var, 1e-13);
    /* an odd length has no Nyquist line: n = 2 of N = 5 counts twice */
    double q[5], a5[3];
    for (int k = 0; k < 5; k++) q[k] = 1.5 * cos(4 * M_PI * k / 5);
    signature_harmonics(q, 5, a5);
    near(a5[0], 0, 1e-14);
    near(a5[1], 0, 1e-14);
    near(a5[2], 1.5, 1e-14);
}

/* Classes by hand: the plane |el| <= 15, below el > 15, above el < -15;
 * advancing 30 < az < 150, retreating 210 < az < 330, ahead 120 < az < 240,
 * aft az < 60 or az > 300; azimuth taken modulo 360. */
static void directions(void **state)
{
    (void)state;
    int in[SIGNATURE_NDIRS];
    const struct {
        double az, el;
        int want[SIGNATURE_NDIRS]; /* in_plane below above advancing retreating ahead aft */
    } cases[] = {
        {90, 0, {1, 0, 0, 1, 0, 0, 0}},   {-90, 30, {0, 1, 0, 0, 1, 0, 0}},  {180, -20, {0, 0, 1, 0, 0, 1, 0}},
        {0, 15, {1, 0, 0, 0, 0, 0, 1}},   {765, -15, {1, 0, 0, 1, 0, 0, 1}}, /* 765 = 45 */
        {130, 16, {0, 1, 0, 1, 0, 1, 0}}, {310, 0, {1, 0, 0, 0, 1, 0, 1}},   {150, 0, {1, 0, 0, 0, 0, 1, 0}},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        signature_directions(cases[c].az, cases[c].el, in);
        for (int d = 0; d < SIGNATURE_NDIRS; d++)
            if (in[d] != cases[c].want[d])
                fail_msg("az %g el %g: %s is %d", cases[c].az, cases[c].el, signature_direction_name(d), in[d]);
    }
}

/* Least-squares lines computed by hand. */
static void lines(void **state)
{
    (void)state;
    signature_line L;
    const double x[4] = {0, 1, 2, 3};
    const double exact[4] = {1, 3, 5, 7};
    assert_int_equal(signature_fit_line(x, exact, 4, &L), 0);
    near(L.slope, 2, 1e-15);
    near(L.intercept, 1, 1e-15);
    near(L.r2, 1, 1e-15);
    /* x = 0..3, y = 1 3 2 5: mean x 1.5, mean y 2.75, Sxx 5, Sxy 5.5, Syy 8.75:
     * slope 1.1, intercept 1.1, r2 = 5.5^2 / (5 * 8.75) = 0.6914285714... */
    const double y[4] = {1, 3, 2, 5};
    assert_int_equal(signature_fit_line(x, y, 4, &L), 0);
    near(L.slope, 1.1, 1e-14);
    near(L.intercept, 1.1, 1e-14);
    near(L.r2, 30.25 / 43.75, 1e-14);
    /* a symmetric bump has no trend: slope 0, r2 0 */
    const double bx[3] = {0, 1, 2}, by[3] = {0, 1, 0};
    assert_int_equal(signature_fit_line(bx, by, 3, &L), 0);
    near(L.slope, 0, 1e-15);
    near(L.intercept, 1.0 / 3.0, 1e-15);
    near(L.r2, 0, 1e-15);
    /* constant y is fitted exactly (r2 1); x that does not vary, or one point, is refused */
    const double cy[3] = {4, 4, 4}, cx[3] = {2, 2, 2};
    assert_int_equal(signature_fit_line(bx, cy, 3, &L), 0);
    near(L.slope, 0, 0);
    near(L.r2, 1, 0);
    assert_int_equal(signature_fit_line(cx, by, 3, &L), -1);
    assert_int_equal(signature_fit_line(x, y, 1, &L), -1);
}

/* In R^3 with r = (3, 4, 5) and the nuisance Z = e1: the direction (1, 1, 0)
 * is e2 once e1 is projected out (explained 4^2 = 16, proj (0, 4, 0)); a
 * direction inside span Z vanishes (rank 0); two directions spanning
 * {e2, e3} explain 16 + 25 = 41; without nuisance (1, 1, 1) explains
 * (3 + 4 + 5)^2 / 3 = 48. */
static void projections(void **state)
{
    (void)state;
    const double r[3] = {3, 4, 5}, Z[3] = {1, 0, 0};
    const double D1[3] = {1, 1, 0}, Din[3] = {-2, 0, 0}, D2[6] = {1, 1, 0, 0, 1, 1}, D3[3] = {1, 1, 1};
    double ex, proj[3];
    int rank;
    assert_int_equal(signature_project(Z, 1, D1, 1, 3, r, &ex, proj, &rank), 0);
    near(ex, 16, 1e-12);
    near(proj[0], 0, 1e-12);
    near(proj[1], 4, 1e-12);
    near(proj[2], 0, 1e-12);
    assert_int_equal(rank, 1);
    assert_int_equal(signature_project(Z, 1, Din, 1, 3, r, &ex, NULL, &rank), 0);
    near(ex, 0, 0);
    assert_int_equal(rank, 0);
    assert_int_equal(signature_project(Z, 1, D2, 2, 3, r, &ex, proj, &rank), 0);
    near(ex, 41, 1e-12);
    assert_int_equal(rank, 2);
    near(proj[1], 4, 1e-12);
    near(proj[2], 5, 1e-12);
    assert_int_equal(signature_project(NULL, 0, D3, 1, 3, r, &ex, NULL, NULL), 0);
    near(ex, 48, 1e-12);

    /* two steps: the nuisance (1,0,0), (2,0,0), (1,1,0) has rank 2: e1, e2 */
    double Q[9] = {1, 0, 0, 2, 0, 0, 1, 1, 0};
    int k = signature_orthonormalise(Q, 3, 3);
    assert_int_equal(k, 2);
    near(Q[0], 1, 1e-15);
    near(Q[1], 0, 1e-15);
    near(Q[3], 0, 1e-15);
    near(Q[4], 1, 1e-15);
    /* against Q = {e1}: directions (-1, -1, 0) and (0, 1, 1) become -e2 and e3;
     * r's components along them are -4 and 5 (the sign tells the lean) */
    double Q1[3] = {1, 0, 0}, scratch[6], coef[2];
    const double Dm[6] = {-1, -1, 0, 0, 1, 1};
    signature_explain(Q1, 1, Dm, 2, 3, r, scratch, &ex, proj, &rank, coef);
    near(ex, 41, 1e-12);
    assert_int_equal(rank, 2);
    near(coef[0], -4, 1e-12);
    near(coef[1], 5, 1e-12);
    near(proj[0], 0, 1e-12);
    near(proj[1], 4, 1e-12);
    near(proj[2], 5, 1e-12);
    /* against Q = {e1, e2} only e3 is left: explained 25, one direction kept */
    signature_explain(Q, 2, Dm, 2, 3, r, scratch, &ex, NULL, &rank, coef);
    near(ex, 25, 1e-12);
    assert_int_equal(rank, 1);
    near(coef[0], 0, 0);
    near(coef[1], 5, 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bands_of_harmonics), cmocka_unit_test(harmonics_and_bands),
        cmocka_unit_test(directions),         cmocka_unit_test(lines),
        cmocka_unit_test(projections),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
