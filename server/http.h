/* http.h — the HTTP face of FRAME on libmicrohttpd: routing through the api
 * route table, body limits, API key, static files, access log.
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
void http_quiesce(http_server *s); /* stop accepting new connections */
void http_stop(http_server *s);    /* finish in-flight requests, free */

#endif
