/*
 * alloc_inject.h — an injected failing allocator for the allocation-failure
 * tests (tests/engine/test_alloc.c, tests/api/test_alloc.c), as SQLite tests
 * it: the program is linked with
 *     -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup,--wrap=free
 * (Makefile), so every allocation made by the code linked statically into it
 * (the engine, api/, db/, the test) goes through the wrappers below; with
 * ai_arm(k) the k-th allocation after arming returns NULL (once: the later
 * ones succeed, "transient" failure). ai_fired() tells whether the failure
 * was injected: the loop k = 1, 2, ... ends at the first run that completed
 * without one. Allocations inside shared libraries (libc, GSL, FFTW, qhull,
 * SQLite) are not seen, except jansson's, which the api test routes here with
 * json_set_alloc_funcs.
 *
 * ai_live() counts the blocks allocated through the wrappers and not yet
 * freed through them (a leak check without the sanitizer; under
 * `make test-asan` LeakSanitizer checks as well). The frees of pointers that
 * a shared library allocated are counted too, so ai_live is exact only for
 * code that frees what it allocated itself (the engine).
 *
 * At the injected failure the call stack is kept (ai_print_site) so that a
 * run that misbehaves names the allocation site (addr2line -e the test).
 *
 * Header-only, one inclusion per program (it defines the wrappers).
 */
#ifndef FRAME_TEST_ALLOC_INJECT_H
#define FRAME_TEST_ALLOC_INJECT_H

#include <execinfo.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
char *__real_strdup(const char *s);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t k, size_t n);
void *__wrap_realloc(void *p, size_t n);
char *__wrap_strdup(const char *s);
void __wrap_free(void *p);

static atomic_long ai_count, ai_at, ai_hit, ai_nlive;
static void *ai_stack[32];
static int ai_depth;

/* Fail the k-th allocation from now (k >= 1); k = 0 disarms. */
static inline void ai_arm(long k)
{
    atomic_store(&ai_count, 0);
    atomic_store(&ai_hit, 0);
    atomic_store(&ai_at, k);
}

static inline void ai_disarm(void) { atomic_store(&ai_at, 0); }
static inline int ai_fired(void) { return atomic_load(&ai_hit) != 0; }
static inline long ai_allocations(void) { return atomic_load(&ai_count); }
static inline long ai_live(void) { return atomic_load(&ai_nlive); }

static inline void ai_print_site(FILE *f)
{
    fflush(f);
    if (ai_depth > 1) backtrace_symbols_fd(ai_stack + 1, ai_depth - 1, fileno(f));
}

/* 1: this allocation is the one to fail. */
static inline int ai_fail_now(void)
{
    long at = atomic_load(&ai_at);
    if (at <= 0) return 0;
    if (atomic_fetch_add(&ai_count, 1) + 1 != at) return 0;
    atomic_store(&ai_hit, 1);
    ai_depth = backtrace(ai_stack, 32);
    return 1;
}

void *__wrap_malloc(size_t n)
{
    if (ai_fail_now()) return NULL;
    void *p = __real_malloc(n);
    if (p) atomic_fetch_add(&ai_nlive, 1);
    return p;
}

void *__wrap_calloc(size_t k, size_t n)
{
    if (ai_fail_now()) return NULL;
    void *p = __real_calloc(k, n);
    if (p) atomic_fetch_add(&ai_nlive, 1);
    return p;
}

void *__wrap_realloc(void *p, size_t n)
{
    if (ai_fail_now()) return NULL; /* p stays valid, as with a real failure */
    void *q = __real_realloc(p, n);
    if (q && !p) atomic_fetch_add(&ai_nlive, 1);
    return q;
}

char *__wrap_strdup(const char *s)
{
    if (ai_fail_now()) return NULL;
    char *p = __real_strdup(s);
    if (p) atomic_fetch_add(&ai_nlive, 1);
    return p;
}

void __wrap_free(void *p)
{
    if (p) atomic_fetch_sub(&ai_nlive, 1);
    __real_free(p);
}

/* backtrace() loads libgcc on its first call (allocating): do it before any
 * arming. */
static inline void ai_init(void)
{
    void *b[2];
    (void)backtrace(b, 2);
}

#endif
