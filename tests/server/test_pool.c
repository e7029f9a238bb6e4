/* test_pool.c — the compute pool: every task runs exactly once, a slot is
 * never held by two participants at once, batches from several threads and
 * nested batches complete, and a pool without threads runs in the caller. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "server/pool.h"

#define N     20000
#define SLOTS 3

typedef struct {
    atomic_int count[N];
    atomic_int in_slot[SLOTS];
    atomic_int overlap, bad_slot;
    atomic_long sum;
} tally;

static void task(void *arg, int i, int slot)
{
    tally *t = arg;
    if (slot < 0 || slot >= SLOTS) {
        atomic_fetch_add(&t->bad_slot, 1);
        return;
    }
    if (atomic_fetch_add(&t->in_slot[slot], 1) != 0) atomic_fetch_add(&t->overlap, 1);
    atomic_fetch_add(&t->count[i], 1);
    atomic_fetch_add(&t->sum, i);
    volatile double x = 0; /* a little work so that participants overlap */
    for (int k = 0; k < 200; k++) x += k * 1e-9;
    atomic_fetch_sub(&t->in_slot[slot], 1);
}

static void check(tally *t)
{
    for (int i = 0; i < N; i++) assert_int_equal(atomic_load(&t->count[i]), 1);
    assert_int_equal(atomic_load(&t->sum), (long)N * (N - 1) / 2);
    assert_int_equal(atomic_load(&t->overlap), 0);
    assert_int_equal(atomic_load(&t->bad_slot), 0);
}

static void test_each_task_once(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(4, err, sizeof err);
    assert_non_null(p);
    assert_int_equal(pool_threads(p), 4);
    tally *t = calloc(1, sizeof *t);
    assert_int_equal(pool_run(p, N, SLOTS, task, t), 0);
    check(t);
    free(t);
    pool_free(p);
}

typedef struct {
    pool *p;
    tally *t;
} submitter;

static void *submit(void *arg)
{
    submitter *s = arg;
    pool_run(s->p, N, SLOTS, task, s->t);
    return NULL;
}

static void test_concurrent_batches(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(3, err, sizeof err);
    assert_non_null(p);
    enum { K = 4 };
    submitter s[K];
    pthread_t th[K];
    for (int k = 0; k < K; k++) {
        s[k] = (submitter){p, calloc(1, sizeof(tally))};
        assert_int_equal(pthread_create(&th[k], NULL, submit, &s[k]), 0);
    }
    for (int k = 0; k < K; k++) {
        pthread_join(th[k], NULL);
        check(s[k].t);
        free(s[k].t);
    }
    pool_free(p);
}

typedef struct {
    pool *p;
    atomic_long total;
} nest;

static void inner(void *arg, int i, int slot)
{
    (void)slot;
    atomic_fetch_add(&((nest *)arg)->total, i + 1);
}

static void outer(void *arg, int i, int slot)
{
    (void)i;
    (void)slot;
    nest *n = arg;
    pool_run(n->p, 100, 2, inner, n); /* 1 + ... + 100 = 5050 per outer task */
}

static void test_nested(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(2, err, sizeof err);
    assert_non_null(p);
    nest n = {p, 0};
    assert_int_equal(pool_run(p, 16, 3, outer, &n), 0);
    assert_int_equal(atomic_load(&n.total), 16L * 5050);
    pool_free(p);
}

static void test_no_threads_and_bad_arguments(void **state)
{
    (void)state;
    char err[128];
    pool *p = pool_create(0, err, sizeof err);
    assert_non_null(p);
    tally *t = calloc(1, sizeof *t);
    assert_int_equal(pool_run(p, N, SLOTS, task, t), 0);
    check(t);
    memset(t, 0, sizeof *t);
    assert_int_equal(pool_run(NULL, N, SLOTS, task, t), 0); /* no pool: the caller alone */
    check(t);
    assert_int_equal(pool_run(p, -1, 1, task, t), -1);
    assert_int_equal(pool_run(p, 10, 0, task, t), -1);
    assert_int_equal(pool_run(p, 10, 1, NULL, t), -1);
    assert_int_equal(pool_run(p, 0, 1, task, t), 0);
    free(t);
    pool_free(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_task_once),
        cmocka_unit_test(test_concurrent_batches),
        cmocka_unit_test(test_nested),
        cmocka_unit_test(test_no_threads_and_bad_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
