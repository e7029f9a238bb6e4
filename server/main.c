/* main.c — frame-server: configuration, store, HTTP, job workers, signals.
 * SIGTERM/SIGINT: stop accepting, finish in-flight requests and deliver
 * their answers (computations still running after --shutdown-grace are
 * cancelled and answered 503), checkpoint running jobs (the workers stop
 * between iterations), exit 0. */
#include "api/api.h"
#include "api/host.h"
#include "api/plugins.h"

#include <gsl/gsl_errno.h>
#include "server/config.h"
#include "server/http.h"
#include "server/jobq.h"
#include "server/pool.h"

#include <curl/curl.h>
#include <errno.h>
#include <libgen.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int mkdir_parent(const char *path)
{
    char tmp[512];
    snprintf(tmp, sizeof tmp, "%s", path);
    char *dir = dirname(tmp);
    if (strcmp(dir, ".") == 0 || strcmp(dir, "/") == 0) return 0;
    char p[512];
    size_t n = 0;
    for (const char *c = dir; *c && n + 1 < sizeof p; c++) {
        p[n++] = *c;
        p[n] = 0;
        if ((*c == '/' && n > 1) || c[1] == 0)
            if (mkdir(p, 0775) != 0 && errno != EEXIST) return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    server_config cfg;
    char msg[4096];
    int rc = config_load(&cfg, argc, argv, msg, sizeof msg);
    if (rc) {
        fprintf(rc > 0 ? stdout : stderr, "%s\n", msg);
        return rc > 0 ? 0 : 2;
    }
    /* effect plug-ins first: before any engine workspace exists (the demo
     * seeding evaluates models), and an operator's folder that cannot be
     * loaded whole stops the start rather than serving without its effects */
    if (api_plugins_load(cfg.effects_dir, msg, sizeof msg)) {
        fprintf(stderr, "frame-server: --effects-dir %s: %s\n", cfg.effects_dir, msg);
        return 2;
    }
    if (api_plugins_count())
        fprintf(stderr, "frame-server: %d effect(s) loaded from plug-ins in %s\n", api_plugins_count(),
                cfg.effects_dir);
    signal(SIGPIPE, SIG_IGN);
    gsl_set_error_handler_off();           /* the engine checks GSL's return codes itself */
    api_init();                            /* jansson allocator, before any thread */
    curl_global_init(CURL_GLOBAL_DEFAULT); /* before any thread: job callbacks */
    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGTERM);
    sigaddset(&sigs, SIGINT);
    pthread_sigmask(SIG_BLOCK, &sigs, NULL); /* every thread inherits the mask; main waits */

    api_ctx api = {0};
    api.workers = cfg.workers;
    api.compute_threads = cfg.compute_threads;
    api.openapi_path = cfg.openapi;
    api.callback_hosts = cfg.callback_hosts;
    api.job_lease_s = cfg.job_lease_s;
    api.max_queued = cfg.max_queued;
    char err[512] = "";
    /* one compute pool for hemisphere requests and identification jobs: its
     * threads and the calling thread make compute_threads participants */
    pool *compute = pool_create(cfg.compute_threads - 1, err, sizeof err);
    if (!compute) {
        fprintf(stderr, "frame-server: %s\n", err);
        return 1;
    }
    api.parallel = pool_parallel;
    api.pool = compute;
    api.pool_slots = cfg.compute_threads;
    if (!strstr(cfg.db, "://") && mkdir_parent(cfg.db) != 0) /* a URI names a server, not a file */
        fprintf(stderr, "frame-server: cannot create the folder of %s: %s\n", cfg.db, strerror(errno));
    if (api_store_open(&api, cfg.db, err, sizeof err)) {
        fprintf(stderr, "frame-server: database %s: %s (serving without it; /ready says 503)\n", cfg.db, err);
        api.db_error = strdup(err);
    } else {
        if (cfg.seed && api_seed_demo(&api, err, sizeof err) < 0)
            fprintf(stderr, "frame-server: seeding the demo models failed: %s\n", err);
    }
    /* --role api runs no workers: the jobs it accepts wait in the store for a worker replica */
    int run_workers = strcmp(cfg.role, "api") != 0;
    jobq *q = api.store && run_workers ? jobq_start(&api, cfg.workers, err, sizeof err) : NULL;
    if (api.store && run_workers && !q) fprintf(stderr, "frame-server: job workers: %s\n", err);
    http_server *http = http_start(&cfg, &api, err, sizeof err);
    if (!http) {
        fprintf(stderr, "frame-server: %s\n", err);
        jobq_stop(q);
        api_store_close(&api);
        return 1;
    }
    if (strchr(cfg.host, ':'))
        printf("listening on http://[%s]:%d\n", cfg.host, http_port(http)); /* an IPv6 address in a URL */
    else
        printf("listening on http://%s:%d\n", cfg.host, http_port(http));
    fflush(stdout);

    int sig = 0;
    sigwait(&sigs, &sig);
    fprintf(stderr, "frame-server: %s, shutting down\n", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    http_quiesce(http);
    jobq_stop(q);    /* workers checkpoint and release their jobs */
    http_stop(http); /* waits for in-flight requests */
    api_store_close(&api);
    pool_free(compute);
    free((char *)api.db_error);
    curl_global_cleanup();
    return 0;
}
