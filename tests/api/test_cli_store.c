/* test_cli_store.c — the offline CLI's store (issue 19): without FRAME_DB
 * or --db, `frame models 1` in a folder with no store answers from the
 * store frame-server (and so `make run`) uses by default, var/frame.db,
 * made and seeded with the demo models as the server makes it, and says so
 * on stderr (before: a new empty store, silently, and 404); the next call
 * opens that store without a word; a stateless endpoint makes no store. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "tests/support/harness.h"

static char tmp[64], frame[1024];

static int setup(void **state)
{
    (void)state;
    snprintf(tmp, sizeof tmp, "/tmp/frame-cli-XXXXXX");
    if (!mkdtemp(tmp)) return -1;
    char cwd[512];
    if (!getcwd(cwd, sizeof cwd)) return -1;
    const char *b = th_build();
    snprintf(frame, sizeof frame, "%s%s%s/frame", b[0] == '/' ? "" : cwd, b[0] == '/' ? "" : "/", b);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);
    return system(cmd) == 0 ? 0 : -1;
}

/* Runs frame ARGS in dir without FRAME_DB / FRAME_URL; stdout into *out, stderr into err. */
static int run_in(const char *dir, const char *args, char **out, char *err, size_t n)
{
    char cmd[2048], ef[128];
    snprintf(ef, sizeof ef, "%s/stderr.txt", tmp);
    snprintf(cmd, sizeof cmd, "cd %s && env -u FRAME_DB -u FRAME_URL %s %s 2>%s", dir, frame, args, ef);
    int rc = th_run(cmd, "", out);
    FILE *f = fopen(ef, "r");
    size_t k = f ? fread(err, 1, n - 1, f) : 0;
    err[k] = 0;
    if (f) fclose(f);
    return rc;
}

static void test_default_store_is_the_servers(void **state)
{
    (void)state;
    char dir[128], err[4096], db[160];
    snprintf(dir, sizeof dir, "%s/clone", tmp);
    mkdir(dir, 0775);
    char *out = NULL;
    int rc = run_in(dir, "models 1", &out, err, sizeof err);
    printf("   stderr: %s", err);
    json_t *m = json_loads(out ? out : "", 0, NULL);
    free(out);
    assert_int_equal(rc, 0);
    assert_non_null(m);
    /* the seeded demo model 1: the Bell 206B3 (seed Table 5.5) */
    assert_non_null(strstr(json_string_value(json_object_get(m, "name")), "Bell 206B3"));
    assert_int_equal(json_array_size(json_object_get(m, "points")), 4);
    json_decref(m);
    assert_non_null(strstr(err, "var/frame.db"));
    assert_non_null(strstr(err, "seeded"));
    struct stat sb;
    snprintf(db, sizeof db, "%s/var/frame.db", dir);
    assert_int_equal(stat(db, &sb), 0);
    /* the next call: the same store, nothing said */
    rc = run_in(dir, "models 2", &out, err, sizeof err);
    free(out);
    assert_int_equal(rc, 0);
    assert_string_equal(err, "");
}

static void test_stateless_makes_no_store(void **state)
{
    (void)state;
    char dir[128], err[4096], var[160];
    snprintf(dir, sizeof dir, "%s/stateless", tmp);
    mkdir(dir, 0775);
    char *out = NULL;
    assert_int_equal(run_in(dir, "effects", &out, err, sizeof err), 0);
    free(out);
    struct stat sb;
    snprintf(var, sizeof var, "%s/var", dir);
    assert_int_not_equal(stat(var, &sb), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_store_is_the_servers),
        cmocka_unit_test(test_stateless_makes_no_store),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
