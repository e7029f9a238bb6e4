/* host.h — the store as a host process (frame-server, the frame CLI) opens,
 * closes and backs it up: server/ and cli/ reach db/ only through api/.
 *
 * Ownership: api_store_open fills ctx->store (and db_ready); api_store_close
 * releases it after every thread has stopped using it. A connection from
 * api_host_conn belongs to the calling thread (db.h); never pass it on. */
#ifndef FRAME_API_HOST_H
#define FRAME_API_HOST_H

#include "api/api.h"

/* Opens (creating the file, not its folder) and migrates the store at path
 * into ctx->store, db_ready 1: 0, or -1 with err (ctx->store NULL). */
int api_store_open(api_ctx *ctx, const char *path, char *err, size_t n);
/* Closes ctx->store (NULL: nothing) and clears it. */
void api_store_close(api_ctx *ctx);
/* Online backup of ctx's store into dest_path, a file that must not exist
 * yet: 0, or -1 with err. */
int api_backup(api_ctx *ctx, const char *dest_path, char *err, size_t n);
/* The calling thread's connection to ctx's store, or NULL with err. */
db_conn *api_host_conn(api_ctx *ctx, char *err, size_t n);

#endif
