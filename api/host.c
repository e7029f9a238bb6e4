/* host.c — see host.h. */
#include "api/host.h"

#include <stdio.h>

int api_store_open(api_ctx *ctx, const char *path, char *err, size_t n)
{
    ctx->store = db_store_open(path, err, n);
    ctx->db_ready = ctx->store != NULL;
    return ctx->store ? 0 : -1;
}

void api_store_close(api_ctx *ctx)
{
    db_store_close(ctx->store);
    ctx->store = NULL;
    ctx->db_ready = 0;
}

int api_backup(api_ctx *ctx, const char *dest_path, char *err, size_t n)
{
    db_conn *c = api_host_conn(ctx, err, n);
    return c && db_backup(c, dest_path, err, n) == DB_OK ? 0 : -1;
}

db_conn *api_host_conn(api_ctx *ctx, char *err, size_t n)
{
    if (!ctx || !ctx->store) {
        if (err && n) snprintf(err, n, "no store");
        return NULL;
    }
    return db_conn_get(ctx->store, err, n);
}
