/* pool.h — the one compute pool of the process, shared by HTTP requests and
 * jobs.
 *
 * A fixed set of threads started once. pool_run hands a batch of n
 * independent tasks to it: the calling thread works on the batch too, and
 * idle pool threads join in, each as one of at most nslots participants;
 * fn(arg, i, slot) runs once for every i < n, with slot < nslots naming the
 * participant (so a caller keeps one workspace per slot and allocates
 * nothing per task). Batches from several threads run side by side; a task
 * may itself call pool_run (the caller always makes progress, so nesting
 * never deadlocks). The pool never allocates per batch.
 *
 * Ownership: the pool is created and freed by its host (server/main.c); it
 * is reached from api/ through api_ctx.parallel (api/api.h). */
#ifndef FRAME_SERVER_POOL_H
#define FRAME_SERVER_POOL_H

#include <stdatomic.h>
#include <stddef.h>

typedef struct pool pool;
typedef void (*pool_task)(void *arg, int index, int slot);

/* threads: pool threads besides the callers (0 = every batch runs in its
 * caller alone). NULL on failure with err[n] filled. */
pool *pool_create(int threads, char *err, size_t n);
/* Stops and joins the threads; no batch may be running. */
void pool_free(pool *p);
int pool_threads(const pool *p);
/* Runs fn for i in [0, n); returns when every task has run and every
 * participant has left the batch. nslots >= 1. 0, or -1 for bad arguments. */
int pool_run(pool *p, int n, int nslots, pool_task fn, void *arg);
/* Cancellation (an HTTP request whose client left, or shutdown): the
 * calling thread's flags, either may be NULL. Batches this thread starts
 * from now on stop handing out tasks once either flag is nonzero (the tasks
 * already running finish; the rest are skipped), and so do batches those
 * tasks start. The flags must outlive the batches. */
void pool_set_cancel(const atomic_int *request, const atomic_int *global);
/* Whether a batch this thread started skipped tasks since the last call
 * (then its result is incomplete); resets the note. */
int pool_cancelled_take(void);
/* The api_ctx.parallel hook (p is the pool). */
int pool_parallel(void *p, int n, int nslots, pool_task fn, void *arg);

#endif
