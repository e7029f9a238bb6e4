/* config.c — one table of settings: flag, environment variable, default, help. */
#include "server/config.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef enum { T_STR, T_INT, T_LONG, T_BOOL } ctype;

typedef struct {
    const char *flag; /* "--port"; env is FRAME_PORT */
    ctype type;
    size_t off, size;
    const char *def;
    long lo, hi;
    const char *help;
} setting;

#define S(f, field, def, help)                                                                         \
    {                                                                                                  \
        f, T_STR, offsetof(server_config, field), sizeof(((server_config *)0)->field), def, 0, 0, help \
    }
#define I(f, field, def, lo, hi, help)                                 \
    {                                                                  \
        f, T_INT, offsetof(server_config, field), 0, def, lo, hi, help \
    }
#define L(f, field, def, lo, hi, help)                                  \
    {                                                                   \
        f, T_LONG, offsetof(server_config, field), 0, def, lo, hi, help \
    }
#define B(f, field, def, help)                                        \
    {                                                                 \
        f, T_BOOL, offsetof(server_config, field), 0, def, 0, 1, help \
    }

static const setting table[] = {
    S("--host", host, "127.0.0.1", "address to listen on: IPv4, or IPv6 (:: takes IPv6 and IPv4 clients)"),
    I("--port", port, "8080", 0, 65535, "TCP port (0 = pick a free one and print it)"),
    S("--db", db, "var/frame.db", "the store: a SQLite file, or a postgresql:// URI (libpq)"),
    I("--workers", workers, "0", 0, 256, "identification worker threads (0 = number of cores)"),
    S("--web", web, "web", "directory of the browser UI served at /"),
    S("--api-key", api_key, "", "when set, writing routes need Authorization: Bearer KEY"),
    S("--openapi", openapi, "api/openapi.json", "the OpenAPI document served at /openapi.json"),
    S("--effects-dir", effects_dir, "",
      "folder of effect plug-ins (*.so, engine/effect_plugin.h) loaded at start-up in name order (empty: none)"),
    S("--callback-hosts", callback_hosts, "",
      "comma-separated host[:port] a job's callback_url may name; a bare host: its scheme's default port only, "
      "host:* any port (empty: none)"),
    I("--threads", threads, "0", 0, 256,
      "HTTP thread pool size (0 = 4 per core, at least 8: a long hemisphere holds its thread)"),
    I("--compute-threads", compute_threads, "0", 0, 256,
      "size of the compute pool shared by requests and jobs (0 = cores)"),
    I("--max-connections", max_connections, "256", 1, 65535, "concurrent connections"),
    I("--per-ip-connections", per_ip_connections, "64", 1, 65535, "concurrent connections per client address"),
    I("--timeout", timeout_s, "60", 1, 86400, "idle connection timeout, seconds"),
    I("--header-timeout", header_timeout_s, "10", 1, 86400,
      "seconds a new connection may take to send its request head (also: idle ones are closed early when "
      "connections run short)"),
    I("--shutdown-grace", shutdown_grace_s, "5", 0, 3600,
      "on SIGTERM, seconds in-flight requests may still compute before they are cancelled (503)"),
    L("--upload-budget", upload_budget, "134217728", 65536, 1L << 40,
      "bytes of request bodies held at once across connections (beyond: 503 with Retry-After)"),
    I("--job-lease", job_lease_s, "30", 1, 3600,
      "seconds a crashed worker's job stays leased before another takes it up"),
    I("--max-queued", max_queued, "1000", 1, 10000000, "queued jobs past which a new job is refused (503)"),
    L("--memory-limit", memory_limit, "262144", 16384, 67108864, "per-connection memory for headers, bytes"),
    B("--seed", seed, "1", "seed an empty store with the demo models (0 or 1)"),
    B("--quiet", quiet, "0", "no access log (0 or 1)"),
    S("--role", role, "all",
      "all | api (serve HTTP, run no job workers) | worker (run job workers, serve only /health and /ready)"),
};
#define NSET ((int)(sizeof table / sizeof table[0]))

static int set(server_config *c, const setting *s, const char *v, char *msg, size_t n)
{
    char *p = (char *)c + s->off;
    if (s->type == T_STR) {
        if (strlen(v) >= s->size) {
            snprintf(msg, n, "%s: value too long", s->flag);
            return -1;
        }
        memcpy(p, v, strlen(v) + 1);
        return 0;
    }
    char *end;
    errno = 0;
    long x = strtol(v, &end, 10);
    if (errno || end == v || *end || x < s->lo || x > s->hi) {
        snprintf(msg, n, "%s: expected an integer in %ld..%ld, got \"%s\"", s->flag, s->lo, s->hi, v);
        return -1;
    }
    if (s->type == T_LONG)
        *(long *)p = x;
    else
        *(int *)p = (int)x;
    return 0;
}

static void usage(char *msg, size_t n)
{
    size_t k = (size_t)snprintf(msg, n, "usage: frame-server [options]\n");
    for (int i = 0; i < NSET && k < n; i++) {
        char env[64] = "FRAME_";
        size_t e = 6;
        for (const char *f = table[i].flag + 2; *f && e + 1 < sizeof env; f++)
            env[e++] = *f == '-' ? '_' : (char)(*f >= 'a' && *f <= 'z' ? *f - 32 : *f);
        env[e] = 0;
        k += (size_t)snprintf(msg + k, n - k, "  %-22s %s (env %s, default \"%s\")\n", table[i].flag, table[i].help,
                              env, table[i].def);
    }
}

int config_load(server_config *c, int argc, char **argv, char *msg, size_t n)
{
    memset(c, 0, sizeof *c);
    for (int i = 0; i < NSET; i++) {
        char env[64] = "FRAME_";
        size_t e = 6;
        for (const char *f = table[i].flag + 2; *f && e + 1 < sizeof env; f++)
            env[e++] = *f == '-' ? '_' : (char)(*f >= 'a' && *f <= 'z' ? *f - 32 : *f);
        env[e] = 0;
        const char *v = getenv(env);
        if (set(c, &table[i], table[i].def, msg, n)) return -1;
        if (v && set(c, &table[i], v, msg, n)) return -1;
    }
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--help") == 0 || strcmp(argv[a], "-h") == 0) {
            usage(msg, n);
            return 1;
        }
        const char *arg = argv[a], *val = NULL;
        const char *eq = strchr(arg, '=');
        size_t flen = eq ? (size_t)(eq - arg) : strlen(arg);
        int hit = -1;
        for (int i = 0; i < NSET; i++)
            if (strlen(table[i].flag) == flen && strncmp(table[i].flag, arg, flen) == 0) hit = i;
        if (hit < 0) {
            snprintf(msg, n, "unknown option %s (try --help)", arg);
            return -1;
        }
        if (eq)
            val = eq + 1;
        else if (a + 1 < argc)
            val = argv[++a];
        else {
            snprintf(msg, n, "%s needs a value", arg);
            return -1;
        }
        if (set(c, &table[hit], val, msg, n)) return -1;
    }
    if (strcmp(c->role, "all") != 0 && strcmp(c->role, "api") != 0 && strcmp(c->role, "worker") != 0) {
        snprintf(msg, n, "--role: expected all, api or worker, got \"%s\"", c->role);
        return -1;
    }
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    if (cores < 1) cores = 1;
    if (!c->workers) c->workers = (int)cores;
    if (!c->threads) c->threads = cores * 4 < 8 ? 8 : (int)cores * 4;
    if (!c->compute_threads) c->compute_threads = (int)cores;
    return 0;
}
