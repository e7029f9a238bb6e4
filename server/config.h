/* config.h — the server's settings: one table read by the command line, the
 * environment (FRAME_<FLAG>) and /health. */
#ifndef FRAME_SERVER_CONFIG_H
#define FRAME_SERVER_CONFIG_H

#include <stddef.h>

typedef struct {
    char host[128];
    int port;
    char db[512];
    int workers;
    char web[512];
    char api_key[256];
    char openapi[512];
    char callback_hosts[1024]; /* hosts a job's callback_url may name */
    char effects_dir[512];     /* effect plug-ins (*.so) loaded at start-up, "" none */
    int threads;               /* HTTP thread pool */
    int compute_threads;       /* participants of the one compute pool (server/pool.h) */
    int max_connections;
    int per_ip_connections;
    int timeout_s;        /* idle connection timeout */
    int header_timeout_s; /* a connection that sent no request head is closed after it */
    int shutdown_grace_s; /* SIGTERM: in-flight requests may run this long, then their compute is cancelled */
    long upload_budget;   /* bytes of request bodies held at once, across connections */
    int job_lease_s;      /* lease of a claimed job */
    int max_queued;       /* queued jobs past which POST /identify and /process answer 503 */
    long memory_limit;    /* per-connection memory (bytes) */
    int seed;             /* seed an empty store with the demo models */
    int quiet;            /* no access log */
    char role[16];        /* "all", "api" (HTTP, no job workers) or "worker" (workers; HTTP only /health, /ready) */
} server_config;

/* Defaults, then environment, then argv. Returns 0, 1 for --help (usage
 * printed into msg), or -1 with the error in msg. */
int config_load(server_config *c, int argc, char **argv, char *msg, size_t n);

#endif
