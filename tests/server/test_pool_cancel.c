/* test_pool_cancel.c — cancelling a batch of the compute pool (pool.h):
 * once the caller's cancel flag is up no further task starts, the batch
 * still returns (every participant leaves), pool_cancelled_take reports the
 * cut once, nested batches inherit the flag, and a batch without a raised
 * flag runs every task and reports nothing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdatomic.h>
#include <stdlib.h>

#include "server/pool.h"

#define N 4000

typedef struct {
    pool *p;
    atomic_int ran, leaves;
    atomic_int *flag;
    int raise_at;      /* the task that raises the flag (-1: none) */
    int leaf_raise_at; /* the nested task that raises it (-1: none) */
    int nested;
} job;

static void leaf(void *arg, int i, int slot)
{
    (void)i;
    (void)slot;
    job *j = arg;
    int k = atomic_fetch_add(&j->leaves, 1);
    if (k == j->leaf_raise_at) atomic_store(j->flag, 1);
    volatile double x = 0;
    for (int m = 0; m < 2000; m++) x += m * 1e-9;
}

static void task(void *arg, int i, int slot)
{
    (void)slot;
    job *j = arg;
    int k = atomic_fetch_add(&j->ran, 1);
    if (k == j->raise_at) atomic_store(j->flag, 1); /* the client leaves while this task runs */
    if (j->nested) pool_run(j->p, 50, 3, leaf, j);
    volatile double x = 0;
    for (int m = 0; m < 2000; m++) x += m * 1e-9 * i;
}

static void test_cancel_stops_the_batch(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(3, err, sizeof err);
    assert_non_null(p);
    atomic_int flag;
    atomic_init(&flag, 0);
    job j = {.p = p, .flag = &flag, .raise_at = 100, .leaf_raise_at = -1};
    atomic_init(&j.ran, 0);
    atomic_init(&j.leaves, 0);
    pool_set_cancel(&flag, NULL);
    assert_int_equal(pool_run(p, N, 4, task, &j), 0);
    pool_set_cancel(NULL, NULL);
    int ran = atomic_load(&j.ran);
    /* the 101 up to the one that raised it, and at most one already claimed by each of the other 3 participants */
    assert_true(ran >= 101);
    assert_true(ran <= 101 + 3);
    assert_int_equal(pool_cancelled_take(), 1);
    assert_int_equal(pool_cancelled_take(), 0); /* reported once */
    pool_free(p);
}

static void test_global_flag_and_nesting(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(3, err, sizeof err);
    assert_non_null(p);
    atomic_int req, global;
    atomic_init(&req, 0);
    atomic_init(&global, 1); /* shutdown: raised before the batch */
    job j = {.p = p, .flag = &req, .raise_at = -1, .leaf_raise_at = -1, .nested = 1};
    atomic_init(&j.ran, 0);
    atomic_init(&j.leaves, 0);
    pool_set_cancel(&req, &global);
    assert_int_equal(pool_run(p, N, 4, task, &j), 0);
    assert_int_equal(atomic_load(&j.ran), 0);
    assert_int_equal(pool_cancelled_take(), 1);
    /* a nested batch (started by a task, on whichever thread runs it)
     * inherits the flags: a nested task raising the request's flag stops
     * the nested batch and the outer one */
    atomic_store(&global, 0);
    j.leaf_raise_at = 5;
    assert_int_equal(pool_run(p, N, 4, task, &j), 0);
    int ran = atomic_load(&j.ran), leaves = atomic_load(&j.leaves);
    assert_true(ran >= 1 && ran <= 4);               /* outer tasks: one per participant at most */
    assert_true(leaves >= 6 && leaves <= 6 + 4 * 3); /* the nested ones claimed when it rose, a few */
    assert_int_equal(pool_cancelled_take(), 1);
    pool_set_cancel(NULL, NULL);
    pool_free(p);
}

static void test_no_flag_runs_all(void **state)
{
    (void)state;
    char err[128];
    for (int threads = 0; threads <= 2; threads += 2) { /* with threads and in the caller alone */
        pool *p = pool_create(threads, err, sizeof err);
        assert_non_null(p);
        atomic_int flag;
        atomic_init(&flag, 0);
        job j = {.p = p, .flag = &flag, .raise_at = -1, .leaf_raise_at = -1};
        atomic_init(&j.ran, 0);
        atomic_init(&j.leaves, 0);
        pool_set_cancel(&flag, NULL);
        assert_int_equal(pool_run(p, N, 3, task, &j), 0);
        assert_int_equal(atomic_load(&j.ran), N);
        assert_int_equal(pool_cancelled_take(), 0);
        /* one participant (the caller alone) honours the flag too */
        j.raise_at = N + 10;
        atomic_store(&j.ran, 0);
        atomic_store(&flag, 1);
        assert_int_equal(pool_run(p, N, 1, task, &j), 0);
        assert_int_equal(atomic_load(&j.ran), 0);
        assert_int_equal(pool_cancelled_take(), 1);
        pool_set_cancel(NULL, NULL);
        pool_free(p);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cancel_stops_the_batch),
        cmocka_unit_test(test_global_flag_and_nesting),
        cmocka_unit_test(test_no_flag_runs_all),
    };
    return cmocka_run_group_tests_name("server_pool_cancel", tests, NULL, NULL);
}
