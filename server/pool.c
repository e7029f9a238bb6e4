/* pool.c — fixed threads over a list of batches (pool.h). */
#include "server/pool.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>

typedef struct batch {
    struct batch *next_batch; /* the pool's list of batches with work left */
    pool_task fn;
    void *arg;
    int n, nslots;
    atomic_int next;             /* next task index to claim */
    int slots;                   /* participants that joined (under the pool mutex) */
    int active;                  /* participants still working (under the mutex) */
    int finished;                /* tasks done or skipped (under the mutex) */
    atomic_int cut;              /* tasks were skipped: a cancel flag was raised */
    const atomic_int *cancel[2]; /* the starting thread's cancel flags (pool_set_cancel) */
    pthread_cond_t done;
} batch;

/* The calling thread's cancel flags; a pool thread takes a batch's while it
 * works on it, so batches its tasks start inherit them. */
static _Thread_local const atomic_int *tl_cancel[2];
static _Thread_local int tl_cut;

void pool_set_cancel(const atomic_int *request, const atomic_int *global)
{
    tl_cancel[0] = request;
    tl_cancel[1] = global;
}

int pool_cancelled_take(void)
{
    int c = tl_cut;
    tl_cut = 0;
    return c;
}

static int cancelled(const atomic_int *const c[2])
{
    return (c[0] && atomic_load_explicit(c[0], memory_order_relaxed)) ||
           (c[1] && atomic_load_explicit(c[1], memory_order_relaxed));
}

struct pool {
    pthread_mutex_t mu;
    pthread_cond_t work;
    batch *head;
    int nthreads, stopping;
    pthread_t *threads;
};

/* Runs tasks of b until none is left; returns how many it ran or skipped.
 * Once a cancel flag is up the remaining indices are claimed and skipped, so
 * a cancelled batch ends after the tasks already running. */
static int drain(batch *b, int slot)
{
    int ran = 0;
    for (;;) {
        int i = atomic_fetch_add_explicit(&b->next, 1, memory_order_relaxed);
        if (i >= b->n) break;
        if (cancelled(b->cancel))
            atomic_store_explicit(&b->cut, 1, memory_order_relaxed);
        else
            b->fn(b->arg, i, slot);
        ran++;
    }
    return ran;
}

static void unlink_batch(pool *p, batch *b)
{
    for (batch **q = &p->head; *q; q = &(*q)->next_batch)
        if (*q == b) {
            *q = b->next_batch;
            return;
        }
}

/* Leaves b after running `ran` tasks (mutex held). */
static void leave(pool *p, batch *b, int ran)
{
    b->finished += ran;
    b->active--;
    if (atomic_load_explicit(&b->next, memory_order_relaxed) >= b->n) unlink_batch(p, b);
    if (b->active == 0 && b->finished >= b->n) pthread_cond_broadcast(&b->done);
}

static void *worker(void *arg)
{
    pool *p = arg;
    pthread_mutex_lock(&p->mu);
    while (!p->stopping) {
        batch *b = p->head;
        while (b && (b->slots >= b->nslots || atomic_load_explicit(&b->next, memory_order_relaxed) >= b->n))
            b = b->next_batch;
        if (!b) {
            pthread_cond_wait(&p->work, &p->mu);
            continue;
        }
        int slot = b->slots++;
        b->active++;
        pthread_mutex_unlock(&p->mu);
        tl_cancel[0] = b->cancel[0];
        tl_cancel[1] = b->cancel[1];
        int ran = drain(b, slot);
        tl_cancel[0] = tl_cancel[1] = NULL;
        pthread_mutex_lock(&p->mu);
        leave(p, b, ran);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

pool *pool_create(int threads, char *err, size_t n)
{
    pool *p = calloc(1, sizeof *p);
    if (threads < 0) threads = 0;
    if (!p || (threads && !(p->threads = calloc((size_t)threads, sizeof *p->threads)))) {
        free(p);
        snprintf(err, n, "out of memory for the compute pool");
        return NULL;
    }
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->work, NULL);
    for (int i = 0; i < threads; i++) {
        if (pthread_create(&p->threads[i], NULL, worker, p) != 0) {
            snprintf(err, n, "cannot start compute thread %d of %d", i + 1, threads);
            pool_free(p);
            return NULL;
        }
        p->nthreads++;
    }
    return p;
}

void pool_free(pool *p)
{
    if (!p) return;
    pthread_mutex_lock(&p->mu);
    p->stopping = 1;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nthreads; i++) pthread_join(p->threads[i], NULL);
    pthread_cond_destroy(&p->work);
    pthread_mutex_destroy(&p->mu);
    free(p->threads);
    free(p);
}

int pool_threads(const pool *p) { return p ? p->nthreads : 0; }

int pool_run(pool *p, int n, int nslots, pool_task fn, void *arg)
{
    if (n < 0 || nslots < 1 || !fn) return -1;
    if (n == 0) return 0;
    if (!p || p->nthreads == 0 || nslots == 1 || n == 1) {
        for (int i = 0; i < n; i++) {
            if (cancelled(tl_cancel)) {
                tl_cut = 1;
                break;
            }
            fn(arg, i, 0);
        }
        return 0;
    }
    batch b = {.fn = fn,
               .arg = arg,
               .n = n,
               .nslots = nslots,
               .slots = 1,
               .active = 1,
               .cancel = {tl_cancel[0], tl_cancel[1]}};
    atomic_init(&b.next, 0);
    atomic_init(&b.cut, 0);
    pthread_cond_init(&b.done, NULL);
    pthread_mutex_lock(&p->mu);
    b.next_batch = NULL;
    batch **tail = &p->head;
    while (*tail) tail = &(*tail)->next_batch;
    *tail = &b; /* oldest first: earlier batches get the idle threads first */
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->mu);

    int ran = drain(&b, 0);

    pthread_mutex_lock(&p->mu);
    leave(p, &b, ran);
    while (b.active > 0 || b.finished < b.n) pthread_cond_wait(&b.done, &p->mu);
    unlink_batch(p, &b); /* already unlinked when its last index was claimed; harmless */
    pthread_mutex_unlock(&p->mu);
    pthread_cond_destroy(&b.done);
    if (atomic_load_explicit(&b.cut, memory_order_relaxed)) tl_cut = 1;
    return 0;
}

int pool_parallel(void *p, int n, int nslots, pool_task fn, void *arg) { return pool_run(p, n, nslots, fn, arg); }
