/* callback.h — POSTs a finished job's final state to its callback_url with
 * libcurl: connect and total timeouts, retries with exponential back-off,
 * only to hosts of the allow-list given at start (--callback-hosts). */
#ifndef FRAME_SERVER_CALLBACK_H
#define FRAME_SERVER_CALLBACK_H

#include <stdatomic.h>
#include "api/api.h"

#define CALLBACK_TRIES     4
#define CALLBACK_TIMEOUT_S 10L

/* Sends job id's final state if its request named a callback_url. Returns
 * the HTTP status of the last try, 0 when there was nothing to send, -1 on
 * failure after every retry (or a host outside the allow-list). stop, when
 * set, cuts the back-off short (shutdown). */
long callback_deliver(api_ctx *api, int64_t id, atomic_int *stop);

#endif
