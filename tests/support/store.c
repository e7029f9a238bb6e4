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

long long ts_post_dataset(api_ctx *ctx, const json_t *d)
{
    char *body = json_dumps(d, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (!body) return -1;
    api_request req = {.method = "POST",
                       .path = "/datasets",
                       .raw_body = body,
                       .raw_len = strlen(body),
                       .content_type = "application/json"};
    api_response res = {0};
    api_dispatch(ctx, &req, &res);
    free(body);
    long long id = res.status == 201 ? json_integer_value(json_object_get(res.json, "id")) : -1;
    if (id < 0)
        fprintf(stderr, "POST /datasets: %d %s\n", res.status,
                json_string_value(json_object_get(res.json, "detail"))
                    ? json_string_value(json_object_get(res.json, "detail"))
                    : "");
    api_response_clear(&res);
    return id;
}
