/*
 * test_alloc.c — allocation-failure tests of the api, as SQLite tests them
 * (tests/support/alloc_inject.h; linked with --wrap=malloc,... by the
 * Makefile; jansson's allocations go through the api's allocator, api_init,
 * and so through the same counter): api_dispatch of POST /timehistory (every effect),
 * POST /hemisphere (30 deg steps) and GET /effects with the k-th allocation
 * failing, k = 1, 2, ... until a request completes with no failure
 * injected, followed by the serialisation of the answer (json_dumps, as the
 * server does). Each failing run must answer 503 (or 500) with a problem
 * document, or 200 with the very document of the run without injection
 * (the failure was absorbed), or fail only in the serialisation
 * (api_response_body NULL: the server must then answer 500 — server/http.c
 * sends the status with an empty body today): never 200 with missing data,
 * never another status, never a crash. Leaks are LeakSanitizer's
 * (`make test-asan`).
 *
 * The runs that misbehave are listed by allocation site (the first frame of
 * the failing allocation inside this program: addr2line -f -i -e
 * build/tests/api/test_alloc SITE names the file and line).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dlfcn.h>
#include <gsl/gsl_errno.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api.h"
#include "api/predict.h"
#include "tests/support/alloc_inject.h"
#include "tests/support/store.h"

static api_ctx ctx;
static char dir[64];

static int setup(void **state)
{
    (void)state;
    gsl_set_error_handler_off();
    if (ts_store_open(&ctx, dir, 1)) return -1; /* with the demo models, for /predict */
    ctx.compute_threads = 1;                    /* no pool: the chunks run in order, the count is reproducible */
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return ts_store_close(&ctx, dir);
}

#define ROTOR                                                                                                 \
    "{\"name\":\"OLS\",\"blades\":2,\"radius_m\":0.957,\"chord_m\":0.1039,\"thickness_ratio\":0.0971,"        \
    "\"twist_deg\":-10,\"root_cutout\":0.2,\"tail_rotor\":{\"blades\":2,\"radius_m\":0.18,\"chord_m\":0.03,"  \
    "\"thickness_ratio\":0.12,\"root_cutout\":0.2,\"speed_ratio\":5.5,\"x_m\":1.15,\"y_m\":0.0,\"z_m\":0.05," \
    "\"axis\":\"+y\"}}"
#define COND "{\"mu\":0.164,\"mach_hover\":0.62,\"ct\":0.0054,\"lambda\":0.0135}"
#define SMALL                                                                                             \
    "\"samples\":64,\"options\":{\"thickness_model\":\"compact\",\"spanwise\":6,\"wake_revolutions\":1}," \
    "\"effects\":{\"tail_rotor\":true,\"ground_reflection\":true},\"params\":{\"ground_reflection.height_m\":2.3}"

static const char *const timehistory_body =
    "{\"rotor\":" ROTOR ",\"condition\":" COND "," SMALL ",\"observers\":["
    "{\"label\":\"a\",\"azimuth_deg\":150,\"elevation_deg\":30,\"radius_m\":3.25},"
    "{\"azimuth_deg\":60,\"elevation_deg\":10,\"radius_m\":4}]}";
/* the demo Bell model's four points (seeded): the linear estimator with its
 * leave-one-out errors in dB, then one observer */
static const char *const predict_body =
    "{\"model_id\":1,\"estimator\":\"linear\",\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,"
    "\"lambda\":0.013},\"observers\":[{\"azimuth_deg\":180,\"elevation_deg\":30,\"radius_m\":30}],\"samples\":64}";
static const char *const hemisphere_body =
    "{\"rotor\":" ROTOR ",\"condition\":" COND "," SMALL ",\"azimuth_step_deg\":30,\"elevation_step_deg\":30}";

/* The allocation sites of the misbehaving runs: the first frame of the
 * failing allocation's stack inside this program (below the wrappers and
 * jansson), as an offset for addr2line, with what went wrong there. */
typedef struct {
    uintptr_t off;
    const char *why;
    int status;
    long n;
} site;
static site sites[256];
static int nsites;

static void note_site(const char *why, int status)
{
    Dl_info self, d;
    if (!dladdr((void *)note_site, &self)) return;
    uintptr_t off = 0;
    for (int i = 1; i < ai_depth; i++) {
        if (!dladdr(ai_stack[i], &d) || d.dli_fbase != self.dli_fbase) continue;
        if (d.dli_sname && (!strncmp(d.dli_sname, "__wrap_", 7) || !strncmp(d.dli_sname, "j_", 2))) continue;
        off = (uintptr_t)ai_stack[i] - (uintptr_t)self.dli_fbase - 1; /* the call, not the return address */
        break;
    }
    for (int i = 0; i < nsites; i++)
        if (sites[i].off == off && sites[i].why == why && sites[i].status == status) {
            sites[i].n++;
            return;
        }
    if (nsites < (int)(sizeof sites / sizeof sites[0])) sites[nsites++] = (site){off, why, status, 1};
}

static void print_sites(void)
{
    for (int i = 0; i < nsites; i++)
        printf("     site 0x%lx: %ld run(s), %d, %s\n", (unsigned long)sites[i].off, sites[i].n, sites[i].status,
               sites[i].why);
    nsites = 0;
}

typedef struct {
    int status;
    json_t *doc;    /* the answer's document (a reference), or NULL */
    int serialised; /* api_response_body (the server's serialisation) succeeded */
    int problem_ok; /* a problem document whose status member is the status */
} outcome;

static void run(const char *method, const char *path, const char *body, long k, outcome *o)
{
    json_t *b = body ? json_loads(body, 0, NULL) : NULL;
    if (body && !b) fail_msg("bad test JSON");
    api_request req = {0};
    req.method = method;
    req.path = path;
    req.body = b;
    req.content_type = body ? "application/json" : NULL;
    api_response res;
    memset(&res, 0, sizeof res);
    /* every /predict run fits again (its fits are kept per model version) */
    if (strcmp(path, "/predict") == 0) assert_int_equal(api_predict_forget(&ctx, 1), 0);
    ai_arm(k);
    int st = api_dispatch(&ctx, &req, &res);
    size_t len;
    char *text = api_response_body(&res, &len);
    ai_disarm();
    o->status = st ? st : res.status;
    o->serialised = text != NULL;
    free(text);
    o->doc = json_incref(res.json);
    o->problem_ok = res.json && json_integer_value(json_object_get(res.json, "status")) == o->status;
    api_response_clear(&res);
    json_decref(b);
}

/* Every injection point (stride 1), or every stride-th one for a case whose
 * runs are long; FRAME_ALLOC_STRIDE=1 in the environment makes every case
 * exhaustive (about 4 min for /predict on 2 cores). */
static void alloc_case(const char *method, const char *path, const char *body, long stride)
{
    const char *env = getenv("FRAME_ALLOC_STRIDE");
    if (env && atol(env) >= 1) stride = atol(env);
    outcome ref;
    run(method, path, body, 0, &ref);
    if (ref.status != 200 || !ref.doc || !ref.serialised) fail_msg("%s %s: reference run %d", method, path, ref.status);
    long points = 0, reported = 0, absorbed = 0, serial = 0, bad = 0;
    long tried = 0;
    for (long k = 1; k < 1000000; k += stride, tried++) {
        outcome o;
        run(method, path, body, k, &o);
        if (!ai_fired()) {
            assert_int_equal(o.status, 200);
            assert_true(o.serialised && json_equal(o.doc, ref.doc));
            json_decref(o.doc);
            points = ai_allocations(); /* the run with nothing left to fail counted them all */
            break;
        }
        const char *why = NULL;
        if (o.status == 503 || o.status == 500) {
            if (o.doc && !o.problem_ok)
                why = "an error status without its problem document";
            else
                reported++;
        } else if (o.status == 200 || o.status == 201) {
            if (!o.doc || !json_equal(o.doc, ref.doc))
                why = "success with a document that differs from the reference (missing data)";
            else if (!o.serialised)
                serial++; /* the server answers 500 */
            else
                absorbed++;
        } else {
            why = "a status other than 503/500 for out of memory";
        }
        if (why) {
            if (bad < 3) {
                char *d = o.doc ? json_dumps(o.doc, JSON_COMPACT) : NULL;
                printf("   k = %ld: %d, %s: %.160s\n", k, o.status, why, d ? d : "(no document)");
                free(d);
            }
            note_site(why, o.status);
            bad++;
        }
        json_decref(o.doc);
    }
    json_decref(ref.doc);
    printf("   %s %-12s %5ld injection points, %ld tried (every %ld.): %ld answered 503/500, %ld absorbed, "
           "%ld failed in serialising, %ld wrong\n",
           method, path, points, tried, stride, reported, absorbed, serial, bad);
    if (bad) printf("   the wrong runs by allocation site (addr2line -f -i -e build/tests/api/test_alloc SITE):\n");
    print_sites();
    assert_true(points > 10);
    assert_int_equal(bad, 0);
}

static void timehistory(void **state)
{
    (void)state;
    alloc_case("POST", "/timehistory", timehistory_body, 1);
}

static void hemisphere(void **state)
{
    (void)state;
    alloc_case("POST", "/hemisphere", hemisphere_body, 1);
}

static void predict(void **state)
{
    (void)state;
    alloc_case("POST", "/predict", predict_body, 5); /* 2469 points (the fit each time): every 5th in make test */
}

static void effects(void **state)
{
    (void)state;
    alloc_case("GET", "/effects", NULL, 1);
}

int main(void)
{
    ai_init();
    api_init(); /* the api's jansson allocator, as the hosts install it: malloc (wrapped) noting failures */
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(effects),
        cmocka_unit_test(timehistory),
        cmocka_unit_test(hemisphere),
        cmocka_unit_test(predict),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
