/* store.h — a temporary store for the api tests: a fresh SQLite file in a
 * new folder under /tmp, opened into an api_ctx (optionally seeded with the
 * demo models), and removed afterwards. */
#ifndef FRAME_TEST_STORE_H
#define FRAME_TEST_STORE_H

#include "api/api.h"

/* 0 on success; dir (at least 64 bytes) receives the folder. */
int ts_store_open(api_ctx *ctx, char *dir, int seed_demo);
/* Closes the store and removes the folder; 0 on success. */
int ts_store_close(api_ctx *ctx, const char *dir);

/* POST /datasets with body d (not stolen): the new dataset's id, or -1 with the status and problem's detail on
 * stderr. */
long long ts_post_dataset(api_ctx *ctx, const json_t *d);

/* The group fixture of a test file with one store: static ctx and dir, and
 * setup / teardown for cmocka_run_group_tests (seeded with the demo models
 * when seed_demo). */
#define TS_STORE_FIXTURE(seed_demo)                 \
    static api_ctx ctx;                             \
    static char dir[64];                            \
    static int setup(void **state)                  \
    {                                               \
        (void)state;                                \
        return ts_store_open(&ctx, dir, seed_demo); \
    }                                               \
    static int teardown(void **state)               \
    {                                               \
        (void)state;                                \
        return ts_store_close(&ctx, dir);           \
    }

#endif
