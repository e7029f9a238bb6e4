/* store.c — see store.h. */
#include "tests/support/store.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int ts_store_open(api_ctx *ctx, char *dir, int seed_demo)
{
    memset(ctx, 0, sizeof *ctx);
    snprintf(dir, 64, "/tmp/frame-api-XXXXXX");
    if (!mkdtemp(dir)) return -1;
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/frame.db", dir);
    ctx->store = db_store_open(path, err, sizeof err);
    if (!ctx->store) {
        fprintf(stderr, "%s: %s\n", path, err);
        return -1;
    }
    ctx->db_ready = 1;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    ctx->compute_threads = cores > 0 ? (int)cores : 1;
    ctx->workers = 1;
    ctx->openapi_path = "api/openapi.json";
    return seed_demo && api_seed_demo(ctx, err, sizeof err) < 0 ? -1 : 0;
}

int ts_store_close(api_ctx *ctx, const char *dir)
{
    db_store_close(ctx->store);
    ctx->store = NULL;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}
