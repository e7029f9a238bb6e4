/* http.h — the HTTP face of FRAME on libmicrohttpd: routing through the api
 * route table, body limits and the upload budget, API key, static files,
 * access log, connection limits, cancelling the compute of clients that left.
 *
 * Ownership: http_server borrows cfg and api for its lifetime. */
#ifndef FRAME_SERVER_HTTP_H
#define FRAME_SERVER_HTTP_H

#include <stddef.h>
#include "api/api.h"
#include "server/config.h"

typedef struct http_server http_server;

http_server *http_start(const server_config *cfg, api_ctx *api, char *err, size_t n);
int http_port(const http_server *s);
/* Shutdown begins: stop accepting new connections, end event streams,
 * answer with Connection: close from now on. */
void http_quiesce(http_server *s);
/* Lets in-flight requests finish and deliver their answers; what still
 * computes --shutdown-grace seconds after http_quiesce is cancelled (503);
 * then stops the daemon and frees. */
void http_stop(http_server *s);

#endif
