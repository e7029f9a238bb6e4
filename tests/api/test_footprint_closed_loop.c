/*
 * test_footprint_closed_loop.c — issue 17, "Verification", third bullet: the
 * footprint closes the loop with the measurement chain.
 *
 * A level pass of the flight-test simulator (tests/engine/flyover_sim.h, the
 * /process tests' 206B-like source: 40 m/s at 120 m, tip-path plane 4 deg
 * nose down) is recorded by two ground microphones over the whole reception
 * of the pass. From the recordings themselves: the A-weighted pressure (the
 * IEC 61672-1 weighting applied in the frequency domain, zero phase), SEL =
 * levels_sel_db of its square sample by sample, LAmax = levels_max_db of its
 * mean square over one main-rotor revolution (the footprint's quasi-steady
 * level is the mean square over a revolution). The same recordings go through
 * POST /process (a job) -> dataset -> POST /identify (a small swarm) ->
 * model_id, and POST /footprint with that model along the same trajectory,
 * free field, without absorption (the simulator has neither), at the same
 * microphones.
 *
 * The chain is computed step by step at the dataset's observers (R_ref = 30 m): the dataset against the
 * simulator's own main-rotor waveform W (the /process link) and the identified model's /predict at the dataset's
 * condition (the /identify link).
 *
 * A: the simulator's own synthetic source (blade-passage harmonics 1-5 and BVI pulses of chosen shapes, a
 *    tail-rotor tone). Asserted: /process's dataset is within 1 dB (unweighted) of W at every observer (0.35 dB;
 *    +0.7 / +1.0 dBA on average: the tail rotor and noise the revolution average leaves).
 *    Identified from the waveforms in Pa (a 6 x 3 swarm), the footprint is some 27-30 dB below the recordings,
 *    printed, not asserted: the waveform fit follows the harmonics 1-5 that carry the pressure, while W's A-weighted
 *    level is carried by its BVI pulses (width 0.012 blade passage, 12 Pa at 30 m: 85-87 dBA), whose amplitude a
 *    least-squares fit with mis-phased pulses drives to zero; and that model has no tail rotor (about 84 dBA at 30 m,
 *    as much A-weighted energy as the main rotor's).
 *    The footprint is an energy metric, so the model it needs must match the data's energy per direction, not its
 *    waveform: the processed dataset becomes a levels dataset (POST /datasets {"from_dataset", "as_levels": ["dba"]},
 *    api/dataset_derive.c: the engine's own metrics of each observer's revolution, plus the energy of the tail
 *    rotor's revolution /process separates and stores beside it), identified with the tail_rotor effect on (the
 *    rotor carries a 206B-like tail-rotor geometry geared as the simulator's; its thrust, drag and phase identified)
 *    and the BVI wake parameters free (a 16 x 8 swarm, seed 3, no refinement: about 10-25 s). Asserted: its footprint
 *    is within 1.5 dB SEL of the recordings at each microphone (+0.64 / -0.01; LAmax +1.28 / +2.50, printed; seeds 1-5
 *    gave SEL +0.18 .. +1.01 under the track, -1.49 .. +0.13 at the side). Not met, printed: the model reproduces the
 *    dataset's dBA at its observers on average per microphone (+1.3 / -0.2 dB; energy means +1.9 / +1.6 dB), not at
 *    every observer: at the side microphone it is 4-5 dB high 40-50 deg below the disk on the advancing side and
 *    5-7 dB low toward the rear (azimuth 20-40 deg), the simulator's directivity (an omnidirectional tail tone, BVI
 *    lobes of chosen shapes) being one the rotor model's (a real tail rotor's thickness and loading, the Beddoes wake's
 *    interactions) does not follow; along the pass these misses partly cancel in the SEL. An 8 x 4 swarm gave SEL
 *    -1.5 .. +1.75 over seeds 1-3 (not enough); a 12 x 6 swarm with the local refinement took 500 s and was no better
 *    (+5.6 / +4.1 with one seed). Fitting the one-third-octave bands as well (as_levels dba + bands_db) was not better
 *    for SEL with the small swarm.
 * B: the engine as the source: the model identified in A radiates its own /predict waveforms (one revolution,
 *    1024 samples, on a 10 x 5 deg hub-frame grid at R_ref, interpolated in direction at the rotor phase each grid
 *    azimuth sees, and in phase) at the condition the chain gave this flight (dataset A's: the tip-path plane at
 *    the simulator's -4 deg), through the simulator's exact retarded time and 1/r (rotor speed steady, 0.1 mPa of
 *    noise); those recordings go round the loop again. Asserted: the footprint of the model identified from them
 *    is within 1.5 dB SEL of the recordings at each microphone (+0.65 / +1.01; LAmax +0.31 / +0.08). The margin is
 *    the identification's: the model identified from B is +1.3 / +1.6 dBA above dataset B at its observers (fit in
 *    Pa, it matches the unweighted level to 0.2 dB). Two things had made the side microphone a near miss (-1.48 dB,
 *    passing by the cancellation of two errors of 2-3 dB): /footprint took the source at the trim's tip-path
 *    plane (-9.6 deg, lambda 0.040) while the trajectory gave pitch_deg -4 (the dataset's lambda 0.021: fixed in
 *    api/footprint.c, the source at the given plane), and the table was made at that trim condition too; and the
 *    footprint's default source radius (60 m) is not where the model was identified: the model is not 1/r between
 *    30 and 60 m on the starboard side (+0.5 dB there). The footprint here takes the source at R_ref (the radius
 *    the identified model reproduces the dataset at, /process having referred the recordings there by 1/r).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/api.h"
#include "api/footprint.h"
#include "api/identify.h"
#include "api/process.h"
#include "engine/propagation/levels.h"
#include "engine/signal/metrics.h"
#include "engine/signal/units.h"
#include "server/pool.h"
#include "tests/engine/flyover_sim.h"
#include "tests/support/store.h"

#define NMIC 2
static const double mics[NMIC][3] = {{0, 0, 1.2}, {10, -100, 1.2}};

static api_ctx ctx;
static pool *compute;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    int rc = ts_store_open(&ctx, dir, 0);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[128];
    compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err); /* NULL: serial */
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = cores > 0 ? (int)cores : 1;
    ctx.compute_threads = cores > 0 ? (int)cores : 1;
    return rc;
}

static int teardown(void **state)
{
    (void)state;
    pool_free(compute);
    return ts_store_close(&ctx, dir);
}

static sim_params pass(void)
{
    sim_params s = sim_default();
    s.x_start = -330;
    s.x_end = 330;
    s.fs = 5000;
    return s;
}

static json_t *array_of(const double *x, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(x[i]));
    return a;
}

/* the recording of microphone m over the reception of emissions 0 .. T: *t0 its start, *n its length */
static double *record(const sim_params *s, int m, double *t0, int *n)
{
    const double T = (s->x_end - s->x_start) / s->speed;
    double x0[3], x1[3];
    sim_source(s, 0, x0);
    sim_source(s, T, x1);
    double r0 = sqrt(pow(mics[m][0] - x0[0], 2) + pow(mics[m][1] - x0[1], 2) + pow(mics[m][2] - x0[2], 2));
    double r1 = sqrt(pow(mics[m][0] - x1[0], 2) + pow(mics[m][1] - x1[1], 2) + pow(mics[m][2] - x1[2], 2));
    *t0 = r0 / s->a0;
    *n = (int)((T + r1 / s->a0 - *t0) * s->fs);
    double *p = malloc(sizeof(double) * (size_t)*n);
    if (p) sim_record(s, mics[m], *t0, *n, (uint64_t)m + 1, p);
    return p;
}

/* SEL and LAmax of a recording: A-weighted in the frequency domain (zero-padded radix-2 FFT, each coefficient scaled
 * by the square root of the IEC 61672-1 mean-square gain), SEL from p_A^2 sample by sample, LAmax from the mean square
 * over one main-rotor revolution slid by 20 ms */
static void recording_levels(const sim_params *s, const double *p, int n, double *sel, double *lamax)
{
    size_t N = 1;
    while (N < (size_t)n) N <<= 1;
    double *a = calloc(N, sizeof(double)), *dt = malloc(sizeof(double) * (size_t)n);
    assert_true(a && dt);
    memcpy(a, p, sizeof(double) * (size_t)n);
    assert_int_equal(gsl_fft_real_radix2_transform(a, 1, N), 0);
    a[0] = 0; /* no weight at DC */
    for (size_t k = 1; k <= N / 2; k++) {
        double g = sqrt(metrics_a_weighting_gain((double)k * s->fs / (double)N));
        a[k] *= g;
        if (k < N / 2) a[N - k] *= g;
    }
    assert_int_equal(gsl_fft_halfcomplex_radix2_inverse(a, 1, N), 0);
    for (int i = 0; i < n; i++) dt[i] = 1.0 / s->fs, a[i] *= a[i];
    *sel = levels_sel_db(a, dt, n);
    int w = (int)lround(s->fs / s->f_main), hop = (int)lround(0.02 * s->fs), nk = (n - w) / hop + 1;
    double *t = malloc(sizeof(double) * (size_t)nk * 2), *l = t + nk;
    assert_non_null(t);
    for (int k = 0; k < nk; k++) {
        double e = 0;
        for (int i = k * hop; i < k * hop + w; i++) e += a[i];
        t[k] = (k * hop + 0.5 * w) / s->fs;
        l[k] = 10 * log10(e / w / (UNITS_PREF_PA * UNITS_PREF_PA));
    }
    *lamax = levels_max_db(t, l, nk, NULL);
    free(t);
    free(dt);
    free(a);
}

static int64_t run_job(db_conn *c, const char *kind, const char *body)
{
    char err[256];
    int64_t id = db_job_create(c, kind, body, NULL, NULL, NULL, err, sizeof err);
    assert_true(id > 0);
    db_job_row row = {0};
    assert_true(db_job_claim(c, "test:1:0", 600, &row) == id);
    atomic_int stop = 0;
    api_job_env env = {.owner = "test:1:0", .stop = &stop, .lease_s = 600};
    if (!strcmp(kind, "process"))
        assert_int_equal(api_process_run(&ctx, c, &row, &env), 0);
    else
        assert_int_equal(api_identify_run(&ctx, c, &row, &env), 0);
    db_job_clear(&row);
    assert_int_equal(db_job_get(c, id, &row), 0);
    if (strcmp(row.state, "succeeded")) fail_msg("%s job %s: %s", kind, row.state, row.error ? row.error : "");
    if (getenv("FRAME_LOOP_VERBOSE")) printf("%s result: %.3000s\n", kind, row.result_json ? row.result_json : "-");
    int64_t out = !strcmp(kind, "process") ? row.dataset_id : row.model_id;
    db_job_clear(&row);
    return out;
}

/* the engine's source (the hub-frame waveform over one revolution at R_ref on a 10 x 5 deg direction grid, elevation
 * 0 .. 90 deg below the disk): what the microphones hear of it, with the simulator's exact retarded time and 1/r */
#define WAZ 36
#define WEL 19
typedef struct {
    int ns;
    double r_m; /* the radius the waveforms are computed at */
    int rot;    /* +-1: see table_at */
    double *p;  /* [(el * WAZ + az) * ns + k] */
} source_table;

/* Between grid azimuths the waveforms are interpolated at the rotor phase each corner's azimuth sees: a blade passes
 * azimuth az at psi + rot * az / 360 revolutions later (rot = +-1, the sense of rotation, found from the table), so
 * the blade-passage harmonics, whose phase turns by m B 10 deg per grid step, are not cancelled by the interpolation */
static double table_at(const source_table *w, double psi, double az, double el)
{
    el = el < 0 ? 0 : el > 90 ? 90 : el;
    double fa = az / 10.0, fe = el / 5.0;
    int ia = (int)floor(fa), ie = (int)floor(fe);
    if (ie >= WEL - 1) ie = WEL - 2;
    double ua = fa - ia, ue = fe - ie, v = 0;
    for (int a = 0; a < 2; a++) {
        double q = psi + w->rot * (10.0 * (ia + a) - az) / 360.0, fk = (q - floor(q)) * w->ns;
        int ik = (int)floor(fk);
        double uk = fk - ik;
        for (int e = 0; e < 2; e++)
            for (int k = 0; k < 2; k++) {
                double wgt = (a ? ua : 1 - ua) * (e ? ue : 1 - ue) * (k ? uk : 1 - uk);
                v += wgt * w->p[((size_t)(ie + e) * WAZ + (size_t)((ia + a) % WAZ)) * (size_t)w->ns +
                                (size_t)((ik + k) % w->ns)];
            }
    }
    return v;
}

/* the sense of rotation: the lag (+-10 deg of rotor phase) that best aligns neighbouring azimuths' waveforms */
static void table_rotation(source_table *w)
{
    double c[2] = {0, 0};
    int lag = (int)lround(w->ns / 36.0);
    for (int j = 0; j < WAZ; j++) {
        const double *a = w->p + ((size_t)6 * WAZ + (size_t)j) * (size_t)w->ns,
                     *b = w->p + ((size_t)6 * WAZ + (size_t)((j + 1) % WAZ)) * (size_t)w->ns;
        for (int k = 0; k < w->ns; k++) {
            c[0] += a[k] * b[(k + lag) % w->ns];
            c[1] += a[k] * b[(k - lag + w->ns) % w->ns];
        }
    }
    w->rot = c[0] >= c[1] ? 1 : -1;
    printf("   source table: rotation sense %+d (correlations %.3g, %.3g)\n", w->rot, c[0], c[1]);
}

static void record_engine(const sim_params *s, const source_table *w, const double mic[3], double t0, int n,
                          uint64_t noise_seed, double *p)
{
    uint64_t st = s->seed ^ (noise_seed * 0x2545F4914F6CDD1DULL) ^ 0x1234567ULL;
    for (int i = 0; i < n; i++) {
        double t = t0 + i / s->fs, tau = sim_emission(s, mic, t), x[3], az, el;
        sim_source(s, tau, x);
        double d[3] = {mic[0] - x[0], mic[1] - x[1], mic[2] - x[2]};
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        sim_direction(s, d, &az, &el);
        p[i] = table_at(w, sim_psi(s, tau), az, el) * w->r_m / r + s->noise_pa * sim_gauss(&st);
    }
}

/* the source table of model mid at the pass's flight (the /predict request /footprint makes for it) */
static void model_table(int64_t mid, const json_t *cond, source_table *w)
{
    json_t *obs = json_array();
    for (int i = 0; i < WEL; i++)
        for (int j = 0; j < WAZ; j++)
            json_array_append_new(
                obs, json_pack("{s:f,s:f,s:f}", "azimuth_deg", 10.0 * j, "elevation_deg", 5.0 * i, "radius_m", w->r_m));
    json_t *body = json_pack("{s:I,s:O,s:o,s:i}", "model_id", (json_int_t)mid, "condition", cond, "observers", obs,
                             "samples", 1024);
    assert_non_null(body);
    api_request req = {.method = "POST", .path = "/predict", .body = body, .content_type = "application/json"};
    api_response res = {0};
    int st = api_dispatch(&ctx, &req, &res);
    json_decref(body);
    if ((st ? st : res.status) != 200)
        fail_msg("/predict %d: %s", res.status, json_string_value(json_object_get(res.json, "detail")));
    json_t *o = json_object_get(res.json, "observers");
    assert_int_equal(json_array_size(o), WAZ * WEL);
    w->ns = (int)json_array_size(json_object_get(json_array_get(o, 0), "pressure_pa"));
    w->p = malloc(sizeof(double) * (size_t)w->ns * WAZ * WEL);
    assert_non_null(w->p);
    for (size_t q = 0; q < WAZ * WEL; q++) {
        json_t *pa = json_object_get(json_array_get(o, q), "pressure_pa");
        assert_int_equal(json_array_size(pa), (size_t)w->ns);
        for (int k = 0; k < w->ns; k++)
            w->p[q * (size_t)w->ns + (size_t)k] = json_number_value(json_array_get(pa, (size_t)k));
    }
    /* the model's own side-to-side difference (30 deg below the disk, starboard 90 / port 270 deg) at the table's
     * radius: printed, as the side microphone is where the loop has been least certain */
    printf("   the model's source 30 deg below the disk: %.2f dBA at azimuth 90 deg, %.2f dBA at 270 deg (/predict)\n",
           json_number_value(json_object_get(json_object_get(json_array_get(o, 6 * WAZ + 9), "metrics"), "dba")),
           json_number_value(json_object_get(json_object_get(json_array_get(o, 6 * WAZ + 27), "metrics"), "dba")));
    api_response_clear(&res);
}

/* the unweighted and A-weighted levels (dB re 20 uPa) of one revolution of n samples at fs: GSL's mixed-radix FFT */
static double wave_levels(const double *p, int n, double fs, double *db)
{
    double *x = malloc(sizeof(double) * (size_t)n), e = 0, ea = 0;
    gsl_fft_real_wavetable *wt = gsl_fft_real_wavetable_alloc((size_t)n);
    gsl_fft_real_workspace *wk = gsl_fft_real_workspace_alloc((size_t)n);
    assert_true(x && wt && wk);
    memcpy(x, p, sizeof(double) * (size_t)n);
    assert_int_equal(gsl_fft_real_transform(x, 1, (size_t)n, wt, wk), 0);
    for (int k = 1; k < (n + 1) / 2; k++) {
        double a2 = (x[2 * k - 1] * x[2 * k - 1] + x[2 * k] * x[2 * k]) * 2 / ((double)n * n);
        e += a2;
        ea += a2 * metrics_a_weighting_gain(k * fs / n);
    }
    gsl_fft_real_wavetable_free(wt);
    gsl_fft_real_workspace_free(wk);
    free(x);
    *db = 10 * log10(e / (UNITS_PREF_PA * UNITS_PREF_PA));
    return 10 * log10(ea / (UNITS_PREF_PA * UNITS_PREF_PA));
}

static json_t *dataset_get(int64_t did)
{
    char path[64], idb[32];
    snprintf(path, sizeof path, "/datasets/%lld", (long long)did);
    snprintf(idb, sizeof idb, "%lld", (long long)did);
    api_request req = {.method = "GET", .path = path, .id = idb};
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    assert_int_equal(res.status, 200);
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    return j;
}

/* The chain between the recordings and /footprint, step by step at the dataset's observers (its radius R_ref):
 * the processed dataset against the simulator's own main-rotor waveform W there (sim: the independent source; the
 * first link, /process) and the identified model's /predict there (the second link, /identify). Prints the means
 * and ranges per microphone; *ds_w_db receives the largest |dataset - W| in unweighted dB (sim only). */
static void chain(int64_t did, int64_t mid, const sim_params *s, int sim, double *ds_w_db)
{
    json_t *ds = dataset_get(did), *c0 = json_array_get(json_object_get(ds, "conditions"), 0);
    json_t *obs = json_object_get(c0, "observers"), *pobs = json_array();
    size_t no = json_array_size(obs);
    assert_true(no > 0);
    for (size_t i = 0; i < no; i++) {
        json_t *o = json_array_get(obs, i);
        json_array_append_new(pobs, json_pack("{s:O,s:O,s:O}", "azimuth_deg", json_object_get(o, "azimuth_deg"),
                                              "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m",
                                              json_object_get(o, "radius_m")));
    }
    /* the model at the dataset's own condition (the one it was identified at) */
    json_t *body = json_pack("{s:I,s:O,s:o,s:i}", "model_id", (json_int_t)mid, "condition",
                             json_object_get(c0, "condition"), "observers", pobs, "samples", 1024);
    api_request preq = {.method = "POST", .path = "/predict", .body = body, .content_type = "application/json"};
    api_response pres = {0};
    api_dispatch(&ctx, &preq, &pres);
    assert_int_equal(pres.status, 200);
    json_t *po = json_object_get(pres.json, "observers");
    *ds_w_db = 0;
    for (int m = 0; m < NMIC; m++) {
        double dw[2] = {0, 0}, md[2] = {0, 0}, mdlo = INFINITY, mdhi = -INFINITY, dsa = 0;
        int cnt = 0;
        for (size_t i = 0; i < no; i++) {
            json_t *o = json_array_get(obs, i), *pa = json_object_get(o, "pressure_pa");
            if (strncmp(json_string_value(json_object_get(o, "label")), m ? "m2_" : "m1_", 3)) continue;
            int n = (int)json_array_size(pa);
            double *p = malloc(sizeof(double) * (size_t)(n > 1024 ? n : 1024)), db, dba, wdb, wdba;
            assert_non_null(p);
            for (int k = 0; k < n; k++) p[k] = json_number_value(json_array_get(pa, (size_t)k));
            dba = wave_levels(p, n, json_number_value(json_object_get(o, "sample_rate_hz")), &db);
            double az = json_number_value(json_object_get(o, "azimuth_deg")),
                   el = json_number_value(json_object_get(o, "elevation_deg"));
            for (int k = 0; k < 1024; k++) p[k] = sim_main_waveform(s, k / 1024.0, az, el);
            wdba = wave_levels(p, 1024, 1024 * s->f_main, &wdb);
            free(p);
            json_t *pm = json_object_get(json_array_get(po, i), "metrics");
            double mdb = json_number_value(json_object_get(pm, "oaspl_db")),
                   mdba = json_number_value(json_object_get(pm, "dba"));
            if (sim && fabs(db - wdb) > *ds_w_db) *ds_w_db = fabs(db - wdb);
            dw[0] += db - wdb, dw[1] += dba - wdba, md[0] += mdb - db, md[1] += mdba - dba, dsa += dba, cnt++;
            mdlo = fmin(mdlo, mdba - dba), mdhi = fmax(mdhi, mdba - dba);
        }
        assert_true(cnt > 0);
        if (sim)
            printf(
                "   chain, microphone %d (%d observers at R_ref): dataset %.1f dBA; dataset - simulator's W %+.2f dB, "
                "%+.2f dBA (mean)\n",
                m + 1, cnt, dsa / cnt, dw[0] / cnt, dw[1] / cnt);
        printf("   chain, microphone %d: identified model - dataset %+.2f dB, %+.2f dBA (mean; dBA %+.1f .. %+.1f)\n",
               m + 1, md[0] / cnt, md[1] / cnt, mdlo, mdhi);
    }
    json_decref(body);
    json_decref(ds);
    api_response_clear(&pres);
}

static double seconds(const struct timespec *a, const struct timespec *b)
{
    return (double)(b->tv_sec - a->tv_sec) + 1e-9 * (double)(b->tv_nsec - a->tv_nsec);
}

/* /footprint of model mid along the pass at the microphones: SEL and LAmax into sel[], lmax[] */
static void footprint_at(int64_t mid, const sim_params *s, double sel[NMIC], double lmax[NMIC])
{
    const double T = (s->x_end - s->x_start) / s->speed;
    char fp[2048];
    snprintf(fp, sizeof fp,
             "{\"model_id\":%lld,\"trajectory\":{\"time_s\":[0,%.6f],\"x_m\":[%.6f,%.6f],\"y_m\":[0,0],"
             "\"z_m\":[%.6f,%.6f],\"airspeed_m_s\":%.6f,\"flight_path_deg\":0,\"mass_kg\":1300,\"rotor_rpm\":%.6f,"
             "\"pitch_deg\":%.6f,\"roll_deg\":0},\"ground\":{\"type\":\"none\"},\"ambient\":{\"absorption\":false},"
             "\"receivers\":[{\"label\":\"m1\",\"x_m\":%g,\"y_m\":%g,\"z_m\":%g},{\"label\":\"m2\",\"x_m\":%g,"
             "\"y_m\":%g,\"z_m\":%g}],\"metrics\":[\"sel_dba\",\"lamax_dba\"],"
             "\"options\":{\"source_plane\":\"%s\",\"source_radius_m\":%.6f,\"emission_step_s\":0.25,"
             "\"samples\":1024,\"history\":false}}",
             (long long)mid, T, s->x_start, s->x_end, s->altitude, s->altitude, s->speed, s->f_main * 60, s->pitch_deg,
             mics[0][0], mics[0][1], mics[0][2], mics[1][0], mics[1][1], mics[1][2],
             getenv("FRAME_LOOP_PLANE") ? getenv("FRAME_LOOP_PLANE") : "given", s->rref);
    json_t *fb = json_loads(fp, 0, NULL), *doc = NULL;
    assert_non_null(fb);
    api_response res = {0};
    int st = api_footprint_compute(&ctx, fb, &doc, &res);
    if (st) fail_msg("footprint %d: %s", st, json_string_value(json_object_get(res.json, "detail")));
    json_decref(fb);
    json_t *rc = json_object_get(doc, "receivers");
    assert_int_equal(json_array_size(rc), NMIC);
    for (int m = 0; m < NMIC; m++) {
        json_t *r = json_array_get(rc, (size_t)m);
        sel[m] = json_number_value(json_object_get(r, "sel_dba"));
        lmax[m] = json_number_value(json_object_get(r, "lamax_dba"));
    }
    json_decref(doc);
}

static void footprint_print(const double sel_rec[NMIC], const double lmax_rec[NMIC], const double sel[NMIC],
                            const double lmax[NMIC])
{
    for (int m = 0; m < NMIC; m++)
        printf("   microphone (%g, %g, %g) m: SEL recording %.2f dBA, footprint %.2f (%+.2f); "
               "LAmax recording %.2f dBA, footprint %.2f (%+.2f)\n",
               mics[m][0], mics[m][1], mics[m][2], sel_rec[m], sel[m], sel[m] - sel_rec[m], lmax_rec[m], lmax[m],
               lmax[m] - lmax_rec[m]);
}

/* one pass of the loop: recordings (from the simulator's source, or from w) -> levels sel_rec, lmax_rec; /process ->
 * /identify -> /footprint sel, lmax at the microphones; returns the identified model, the dataset in *did_out */
static int64_t loop_once(const char *what, const sim_params *s, const source_table *w, double sel_rec[NMIC],
                         double lmax_rec[NMIC], double sel[NMIC], double lmax[NMIC], int64_t *did_out)
{
    const double T = (s->x_end - s->x_start) / s->speed;
    /* the /process request of tests/api/test_process.c, with the whole recordings; the rotor with the geometry of a
     * 206B-like tail rotor (geared as the simulator's) for the tail_rotor effect */
    json_t *tail =
        json_pack("{s:i,s:f,s:f,s:f,s:f,s:f,s:f,s:s}", "blades", s->tail_blades, "radius_m", 0.79, "chord_m", 0.12,
                  "thickness_ratio", 0.12, "speed_ratio", s->tail_ratio, "x_m", 6.0, "z_m", 0.5, "axis", "+y");
    int nt = (int)(T * 4) + 1;
    double *tr = malloc(sizeof(double) * (size_t)nt * 4), *x = tr + nt, *y = x + nt, *z = y + nt;
    assert_non_null(tr);
    for (int i = 0; i < nt; i++) {
        double q[3];
        tr[i] = 0.25 * i;
        sim_source(s, tr[i], q);
        x[i] = q[0], y[i] = q[1], z[i] = q[2];
    }
    json_t *req = json_pack(
        "{s:s,s:{s:s,s:i,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:o},s:i,s:{s:f,s:f},s:f,s:f,s:f,s:i,"
        "s:{s:o,s:o,s:o,s:o},s:{s:f,s:f},s:{s:f},s:[]}",
        "name", what, "rotor", "name", "206B", "blades", 2, "radius_m", 5.08, "chord_m", 0.33, "thickness_ratio", 0.12,
        "twist_deg", -10.0, "root_cutout", 0.2, "flat_plate_area_m2", 1.1, "cd0", 0.008, "tail_rotor", tail, "blades",
        2, "ambient", "sound_speed_m_s", s->a0, "density_kg_m3", 1.225, "main_rotor_hz", s->f_main, "tail_rotor_hz",
        s->f_main * s->tail_ratio, "hemisphere_radius_m", s->rref, "bin_deg", 5, "tracking", "time_s", array_of(tr, nt),
        "x_m", array_of(x, nt), "y_m", array_of(y, nt), "z_m", array_of(z, nt), "attitude", "tpp_pitch_deg",
        s->pitch_deg, "tpp_roll_deg", 0.0, "flight", "mass_kg", 1300.0, "microphones");
    free(tr);
    assert_non_null(req);
    for (int m = 0; m < NMIC; m++) {
        double t0;
        int n;
        double *p = record(s, m, &t0, &n);
        assert_non_null(p);
        if (w) record_engine(s, w, mics[m], t0, n, (uint64_t)m + 1, p);
        recording_levels(s, p, n, &sel_rec[m], &lmax_rec[m]);
        json_array_append_new(json_object_get(req, "microphones"),
                              json_pack("{s:s,s:f,s:f,s:f,s:f,s:f,s:o}", "label", m ? "m2" : "m1", "x_m", mics[m][0],
                                        "y_m", mics[m][1], "z_m", mics[m][2], "sample_rate_hz", s->fs, "start_time_s",
                                        t0, "pressure_pa", array_of(p, n)));
        free(p);
    }
    char err[256];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    struct timespec c0, c1, c2, c3;
    clock_gettime(CLOCK_MONOTONIC, &c0);
    char *body = json_dumps(req, JSON_COMPACT);
    json_decref(req);
    assert_non_null(body);
    int64_t did = run_job(c, "process", body);
    free(body);
    assert_true(did > 0);
    clock_gettime(CLOCK_MONOTONIC, &c1);
    /* a small swarm, to stay within the test suite's time */
    char idreq[256];
    snprintf(idreq, sizeof idreq,
             "{\"dataset_id\":%lld,\"seed\":3,\"swarm\":{\"particles\":6,\"iterations\":3,\"refine\":false},"
             "\"samples\":512}",
             (long long)did);
    int64_t mid = run_job(c, "identify", idreq);
    assert_true(mid > 0);
    if (did_out) *did_out = did;
    clock_gettime(CLOCK_MONOTONIC, &c2);
    footprint_at(mid, s, sel, lmax);
    clock_gettime(CLOCK_MONOTONIC, &c3);
    printf("%s:\n   /process %.1f s, /identify (6 x 3 swarm) %.1f s, /footprint %.1f s; dataset %lld, model %lld\n",
           what, seconds(&c0, &c1), seconds(&c1, &c2), seconds(&c2, &c3), (long long)did, (long long)mid);
    footprint_print(sel_rec, lmax_rec, sel, lmax);
    return mid;
}

/* POST with a JSON body through the dispatcher; the answer's json (a reference) */
static json_t *post(const char *path, json_t *body, int want)
{
    api_request req = {.method = "POST", .path = path, .body = body, .content_type = "application/json"};
    api_response res = {0};
    int st = api_dispatch(&ctx, &req, &res);
    if ((st ? st : res.status) != want)
        fail_msg("%s %d: %s", path, res.status, json_string_value(json_object_get(res.json, "detail")));
    json_t *j = json_incref(res.json);
    api_response_clear(&res);
    json_decref(body);
    return j;
}

/* A on its levels: the processed dataset did as a levels dataset (dBA and bands, main and tail rotor), identified
 * with the tail rotor; the model against the dataset's levels at its observers (*worst_dba: the largest |mean model -
 * dataset| dBA of a microphone), then its footprint sel, lmax; returns the model */
static int64_t levels_route(int64_t did, const sim_params *s, double sel[NMIC], double lmax[NMIC], double *worst_dba)
{
    struct timespec c0, c1, c2;
    clock_gettime(CLOCK_MONOTONIC, &c0);
    json_t *kinds = json_pack("[s]", "dba");
    if (getenv("FRAME_LOOP_BANDS")) json_array_append_new(kinds, json_string("bands_db"));
    if (getenv("FRAME_LOOP_OASPL")) json_array_append_new(kinds, json_string("oaspl_db"));
    json_t *a = post("/datasets", json_pack("{s:I,s:o}", "from_dataset", (json_int_t)did, "as_levels", kinds), 201);
    int64_t lid = json_integer_value(json_object_get(a, "id"));
    json_decref(a);
    char err[256], idreq[512];
    db_conn *c = db_conn_get(ctx.store, err, sizeof err);
    assert_non_null(c);
    /* FRAME_LOOP_SEED, _P, _I, _REFINE, _BANDS: the explorations the header reports (the defaults are asserted) */
    snprintf(idreq, sizeof idreq,
             "{\"dataset_id\":%lld,\"seed\":%d,\"effects\":{\"tail_rotor\":true},"
             "\"swarm\":{\"particles\":%d,\"iterations\":%d,\"refine\":%s}}",
             (long long)lid, getenv("FRAME_LOOP_SEED") ? atoi(getenv("FRAME_LOOP_SEED")) : 3,
             getenv("FRAME_LOOP_P") ? atoi(getenv("FRAME_LOOP_P")) : 16,
             getenv("FRAME_LOOP_I") ? atoi(getenv("FRAME_LOOP_I")) : 8, getenv("FRAME_LOOP_REFINE") ? "true" : "false");
    int64_t mid = run_job(c, "identify", idreq);
    clock_gettime(CLOCK_MONOTONIC, &c1);
    /* the model at the dataset's observers and condition */
    json_t *ds = dataset_get(lid), *c0j = json_array_get(json_object_get(ds, "conditions"), 0);
    json_t *obs = json_object_get(c0j, "observers"), *pobs = json_array();
    size_t no = json_array_size(obs);
    for (size_t i = 0; i < no; i++) {
        json_t *o = json_array_get(obs, i);
        json_array_append_new(pobs, json_pack("{s:O,s:O,s:O}", "azimuth_deg", json_object_get(o, "azimuth_deg"),
                                              "elevation_deg", json_object_get(o, "elevation_deg"), "radius_m",
                                              json_object_get(o, "radius_m")));
    }
    json_t *pr = post("/predict",
                      json_pack("{s:I,s:O,s:o,s:i}", "model_id", (json_int_t)mid, "condition",
                                json_object_get(c0j, "condition"), "observers", pobs, "samples", 1024),
                      200);
    json_t *po = json_object_get(pr, "observers");
    *worst_dba = 0;
    for (int m = 0; m < NMIC; m++) {
        double sd = 0, e_ds = 0, e_md = 0, lo = INFINITY, hi = -INFINITY;
        int cnt = 0;
        for (size_t i = 0; i < no; i++) {
            json_t *o = json_array_get(obs, i);
            if (strncmp(json_string_value(json_object_get(o, "label")), m ? "m2_" : "m1_", 3)) continue;
            double dd = json_number_value(json_object_get(json_object_get(o, "levels"), "dba")),
                   md = json_number_value(json_object_get(json_object_get(json_array_get(po, i), "metrics"), "dba"));
            if (getenv("FRAME_LOOP_VERBOSE"))
                printf("      %s az %6.1f el %5.1f: dataset %.1f dBA, model %+.1f\n",
                       json_string_value(json_object_get(o, "label")),
                       json_number_value(json_object_get(o, "azimuth_deg")),
                       json_number_value(json_object_get(o, "elevation_deg")), dd, md - dd);
            sd += md - dd, cnt++, lo = fmin(lo, md - dd), hi = fmax(hi, md - dd);
            e_ds += pow(10, dd / 10), e_md += pow(10, md / 10);
        }
        assert_true(cnt > 0);
        double d_energy = 10 * log10(e_md / e_ds);
        printf("   levels, microphone %d (%d observers): identified model - dataset %+.2f dBA (mean; %+.1f .. %+.1f; "
               "energy mean %+.2f)\n",
               m + 1, cnt, sd / cnt, lo, hi, d_energy);
        *worst_dba = fmax(*worst_dba, fabs(sd / cnt));
    }
    json_decref(pr);
    json_decref(ds);
    footprint_at(mid, s, sel, lmax);
    clock_gettime(CLOCK_MONOTONIC, &c2);
    printf("   levels dataset %lld; /identify on levels %.1f s, /footprint %.1f s; model %lld\n", (long long)lid,
           seconds(&c0, &c1), seconds(&c1, &c2), (long long)mid);
    return mid;
}

static void closed_loop(void **state)
{
    (void)state;
    sim_params s = pass();
    double rec_a[NMIC], fp_a[NMIC], la_a[NMIC], rec_b[NMIC], fp_b[NMIC], la_b[NMIC], dsw, dummy;
    int64_t d1, d2;
    /* A: the simulator's synthetic source (harmonics and BVI pulses of chosen shapes) */
    double lrec_a[NMIC], fl_sel[NMIC], fl_lmax[NMIC], lrec_b[NMIC], worst;
    int64_t m1 = loop_once("the simulator's synthetic source", &s, NULL, rec_a, lrec_a, fp_a, la_a, &d1);
    chain(d1, m1, &s, 1, &dsw);
    /* A on its levels: the energy per direction and band the footprint sums */
    printf("the simulator's synthetic source, identified on its levels (dBA; tail rotor on; 16 x 8 swarm):\n");
    levels_route(d1, &s, fl_sel, fl_lmax, &worst);
    footprint_print(rec_a, lrec_a, fl_sel, fl_lmax);
    printf("   the largest mean |model - dataset| of a microphone: %.2f dBA (printed, not asserted)\n", worst);
    /* B: the engine as the source: the model identified in A radiates its /predict waveforms at the condition the
     * measurement chain gave this flight (dataset A's: the tip-path plane at the simulator's -4 deg), the
     * recordings go round the loop again and the model identified from them is compared with the recordings */
    s.wander = 0;      /* the table is one revolution at the flight's rotor speed */
    s.noise_pa = 1e-4; /* the simulator's 0.05 Pa (about 66 dBA) would bury the model's 43 dBA LAmax */
    json_t *ds = dataset_get(d1);
    source_table w = {.r_m = s.rref}; /* at the dataset's hemisphere radius R_ref (/process's convention) */
    model_table(m1, json_object_get(json_array_get(json_object_get(ds, "conditions"), 0), "condition"), &w);
    json_decref(ds);
    table_rotation(&w);
    int64_t m2 = loop_once("the engine as the source (model identified in A)", &s, &w, rec_b, lrec_b, fp_b, la_b, &d2);
    free(w.p);
    chain(d2, m2, &s, 0, &dummy);
    for (int m = 0; m < NMIC; m++)
        printf("   microphone %d: the source model's own /footprint %.2f dBA SEL against the recordings it made %.2f "
               "(%+.2f)\n",
               m + 1, fp_a[m], rec_b[m], fp_a[m] - rec_b[m]);
    printf("   /process: the dataset within %.2f dB of the simulator's own source at every observer\n", dsw);
    assert_true(dsw < 1.0);
    for (int m = 0; m < NMIC; m++) assert_true(fabs(fp_b[m] - rec_b[m]) < 1.5);
    /* the 1.5 dB SEL with the independent source, the model identified on the dataset's levels */
    for (int m = 0; m < NMIC; m++) assert_true(fabs(fl_sel[m] - rec_a[m]) < 1.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(closed_loop)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
