/* frame — the FRAME command-line tool.
 *
 *   frame [--db PATH] ENDPOINT [ARGS] < request.json     offline, in-process
 *       (the store: --db, FRAME_DB, else var/frame.db as frame-server; made
 *       and seeded as frame-server does when missing, said on stderr)
 *   frame --url URL [--api-key KEY] ENDPOINT [ARGS] ...  the same request to a server
 *   frame --url URL wait JOB_ID                          follow a job to its end
 *   frame backup [SRC] DEST                              online backup of a store
 *
 * Offline mode goes through exactly the api code the server runs
 * (api_dispatch), and prints the same bytes (api_response_body), so the two
 * modes print identical JSON for the same request. */
#include "api/api.h"
#include "api/host.h"
#include "api/plugins.h"
#include "server/pool.h"

#include <gsl/gsl_errno.h>

#include <curl/curl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define CLI_DEFAULT_DB "var/frame.db" /* frame-server's --db default (server/config.c) */

typedef struct {
    const char *url, *db, *api_key, *effects_dir;
} cli_opts;

typedef struct {
    char method[8];
    char path[1024];
    char *body;
    size_t len;
} cli_request;

static void usage(FILE *f)
{
    fputs("usage: frame [--db PATH | --url URL [--api-key KEY]] [--effects-dir DIR] ENDPOINT [ARGS] [< request.json]\n"
          "endpoints: health ready metrics openapi effects timehistory hemisphere predict\n"
          "           identify process datasets [ID] jobs [ID] cancel JOB models [ID]\n"
          "           compare MODEL DATASET  diagnose MODEL DATASET  history MODEL\n"
          "           hemispheres [ID]   GET|POST|DELETE /path\n"
          "           wait JOB (with --url)   backup [SRC] DEST\n"
          "A request body is read from standard input for the POST endpoints (and for\n"
          "datasets/hemispheres when input is piped and not empty).\n",
          f);
}

static char *read_all(FILE *f, size_t *len)
{
    size_t cap = 65536, n = 0;
    char *b = malloc(cap);
    if (!b) return NULL;
    for (;;) {
        if (n + 4096 > cap) {
            if (cap > API_MAX_BODY) {
                free(b);
                return NULL;
            }
            char *nb = realloc(b, cap *= 2);
            if (!nb) {
                free(b);
                return NULL;
            }
            b = nb;
        }
        size_t k = fread(b + n, 1, cap - n - 1, f);
        n += k;
        if (k == 0) break;
    }
    b[n] = 0;
    *len = n;
    return b;
}

static int stdin_body(cli_request *r)
{
    if (isatty(STDIN_FILENO)) return 0;
    r->body = read_all(stdin, &r->len);
    return r->body != NULL;
}

/* Maps ENDPOINT ARGS to a method and path (see usage). */
static int build_request(int argc, char **argv, cli_request *r)
{
    const char *ep = argv[0];
    const char *a1 = argc > 1 ? argv[1] : NULL, *a2 = argc > 2 ? argv[2] : NULL;
    if (!strcmp(ep, "GET") || !strcmp(ep, "POST") || !strcmp(ep, "DELETE")) {
        if (!a1) return -1;
        snprintf(r->method, sizeof r->method, "%s", ep);
        snprintf(r->path, sizeof r->path, "%s", a1);
        if (!strcmp(ep, "POST")) stdin_body(r);
        return 0;
    }
    static const char *posts[] = {"timehistory", "hemisphere", "predict", "identify", "process"};
    for (size_t i = 0; i < sizeof posts / sizeof posts[0]; i++)
        if (!strcmp(ep, posts[i])) {
            snprintf(r->method, sizeof r->method, "POST");
            snprintf(r->path, sizeof r->path, "/%s", ep);
            if (!stdin_body(r)) r->body = strdup("");
            return 0;
        }
    snprintf(r->method, sizeof r->method, "GET");
    if (!strcmp(ep, "openapi"))
        snprintf(r->path, sizeof r->path, "/openapi.json");
    else if (!strcmp(ep, "cancel") && a1) {
        snprintf(r->method, sizeof r->method, "DELETE");
        snprintf(r->path, sizeof r->path, "/jobs/%s", a1);
    } else if ((!strcmp(ep, "compare") || !strcmp(ep, "diagnose")) && a1 && a2)
        snprintf(r->path, sizeof r->path, "/models/%s/%s?dataset=%s", a1, ep, a2);
    else if (!strcmp(ep, "history") && a1)
        snprintf(r->path, sizeof r->path, "/models/%s/history", a1);
    else if (!strcmp(ep, "datasets") || !strcmp(ep, "hemispheres")) {
        if (a1)
            snprintf(r->path, sizeof r->path, "/%s/%s", ep, a1);
        else {
            snprintf(r->path, sizeof r->path, "/%s", ep);
            if (stdin_body(r) && r->len > 0) snprintf(r->method, sizeof r->method, "POST");
        }
    } else if (a1)
        snprintf(r->path, sizeof r->path, "/%s/%s", ep, a1);
    else
        snprintf(r->path, sizeof r->path, "/%s", ep);
    return 0;
}

/* Endpoints that compute from the request alone: no store is made for them. */
static int needs_store(const char *path)
{
    static const char *const stateless[] = {"/timehistory", "/hemisphere", "/effects", "/openapi.json", NULL};
    for (int i = 0; stateless[i]; i++)
        if (!strcmp(path, stateless[i])) return 0;
    return 1;
}

/* The store of an offline request: --db / FRAME_DB, else the server's
 * default (var/frame.db, the store `make run` serves). A store that is not
 * there yet is made as frame-server makes it, seeded with the demo models,
 * and stderr says so: an empty store answering 404 to everything is never
 * made silently. Returns the path opened (or NULL). */
static const char *open_store(const cli_opts *o, const char *path, api_ctx *ctx, char *err, size_t n)
{
    const char *db = o->db ? o->db : CLI_DEFAULT_DB;
    struct stat sb;
    int exists = stat(db, &sb) == 0;
    if (!exists && !needs_store(path)) return NULL;
    if (!exists && !o->db) mkdir("var", 0775); /* as frame-server makes the folder of its store */
    if (api_store_open(ctx, db, err, n)) return NULL;
    int seeded = exists ? 0 : api_seed_demo(ctx, err, n);
    if (!exists)
        fprintf(stderr,
                "frame: no store at %s: created it%s, as frame-server does (FRAME_DB or --db PATH for another)\n", db,
                seeded > 0 ? " and seeded it with the demo models" : "");
    return db;
}

static int run_offline(const cli_opts *o, cli_request *r)
{
    api_ctx ctx = {0};
    char err[512] = "";
    char path[sizeof r->path];
    snprintf(path, sizeof path, "%s", r->path);
    char *qm = strchr(path, '?');
    if (qm) *qm = 0;
    const char *db = open_store(o, path, &ctx, err, sizeof err);
    ctx.db_error = ctx.store ? NULL : (err[0] ? err : "no store (use --db PATH)");
    ctx.workers = 0;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    ctx.compute_threads = cores > 0 ? (int)cores : 1;
    pool *compute = pool_create(ctx.compute_threads - 1, err, sizeof err); /* NULL: serial */
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = ctx.compute_threads;
    ctx.openapi_path = "api/openapi.json";
    api_request req = {0};
    char *q = strchr(r->path, '?');
    if (q) *q++ = 0;
    req.method = r->method;
    req.path = r->path;
    req.query = q;
    req.raw_body = r->body;
    req.raw_len = r->len;
    req.content_type = "application/json";
    api_response res = {0};
    api_dispatch(&ctx, &req, &res);
    size_t len;
    char *out = api_response_body(&res, &len);
    if (out) fwrite(out, 1, len, stdout);
    free(out);
    int status = res.status;
    if (status == 404 && db) fprintf(stderr, "frame: (answered from the store %s)\n", db);
    api_response_clear(&res);
    api_store_close(&ctx);
    pool_free(compute);
    return status >= 400 ? 1 : 0;
}

typedef struct {
    char *buf;
    size_t len;
} membuf;

static size_t on_data(char *p, size_t sz, size_t n, void *ud)
{
    membuf *m = ud;
    size_t k = sz * n;
    char *nb = realloc(m->buf, m->len + k + 1);
    if (!nb) return 0;
    memcpy(nb + m->len, p, k);
    m->buf = nb;
    m->len += k;
    m->buf[m->len] = 0;
    return k;
}

/* One HTTP exchange; returns the status (or -1) and the body in *out. */
static long http_call(const cli_opts *o, const char *method, const char *path, const char *body, size_t len,
                      membuf *out)
{
    CURL *c = curl_easy_init();
    if (!c) return -1;
    char url[2048], auth[300];
    snprintf(url, sizeof url, "%s%s", o->url, path);
    struct curl_slist *h = curl_slist_append(NULL, "Content-Type: application/json");
    if (o->api_key) {
        snprintf(auth, sizeof auth, "Authorization: Bearer %s", o->api_key);
        h = curl_slist_append(h, auth);
    }
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT, 10L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    if (body) {
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)len);
    }
    long status = -1;
    CURLcode rc = curl_easy_perform(c);
    if (rc == CURLE_OK)
        curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    else
        fprintf(stderr, "frame: %s: %s\n", url, curl_easy_strerror(rc));
    curl_slist_free_all(h);
    curl_easy_cleanup(c);
    return status;
}

static int run_remote(const cli_opts *o, cli_request *r)
{
    membuf out = {0};
    long status = http_call(o, r->method, r->path, r->body, r->len, &out);
    if (out.buf) fwrite(out.buf, 1, out.len, stdout);
    free(out.buf);
    return status < 0 ? 2 : status >= 400 ? 1 : 0;
}

/* Follows a job with a progress bar on stderr; prints its final JSON. */
static int run_wait(const cli_opts *o, const char *job)
{
    char path[128];
    snprintf(path, sizeof path, "/jobs/%s", job);
    for (;;) {
        membuf out = {0};
        long status = http_call(o, "GET", path, NULL, 0, &out);
        json_t *j = out.buf ? json_loads(out.buf, 0, NULL) : NULL;
        if (status != 200 || !j) {
            if (out.buf) fwrite(out.buf, 1, out.len, stdout);
            free(out.buf);
            json_decref(j);
            return status < 0 ? 2 : 1;
        }
        const char *state = json_string_value(json_object_get(j, "state"));
        double p = json_number_value(json_object_get(j, "progress"));
        int w = (int)(p * 40 + 0.5);
        char figs[160] = "";
        const char *phase = json_string_value(json_object_get(j, "phase"));
        const char *unit = json_string_value(json_object_get(j, "error_unit"));
        json_t *best = json_object_get(j, "best_error"), *eta = json_object_get(json_object_get(j, "detail"), "eta_s");
        size_t k = 0;
        if (phase) k += (size_t)snprintf(figs + k, sizeof figs - k, " %s", phase);
        if (best && k < sizeof figs)
            k += (size_t)snprintf(figs + k, sizeof figs - k, ", best error %.4g %s", json_number_value(best),
                                  unit ? unit : "Pa");
        if (k < sizeof figs)
            k += (size_t)snprintf(figs + k, sizeof figs - k, ", %lld evaluations",
                                  (long long)json_integer_value(json_object_get(j, "evaluations")));
        if (eta && state && !strcmp(state, "running") && k < sizeof figs)
            k += (size_t)snprintf(figs + k, sizeof figs - k, ", ~%.0f s to go", json_number_value(eta));
        if (json_is_true(json_object_get(j, "stale")) && k < sizeof figs)
            snprintf(figs + k, sizeof figs - k, " (lease %s: not live)",
                     json_string_value(json_object_get(j, "lease")));
        fprintf(stderr, "\r[%.*s%*s] %3.0f%% %-9s%-70s", w, "########################################", 40 - w, "",
                p * 100, state ? state : "?", figs);
        int done = state && strcmp(state, "queued") && strcmp(state, "running");
        if (done) {
            fputc('\n', stderr);
            fwrite(out.buf, 1, out.len, stdout);
            int ok = !strcmp(state, "succeeded");
            free(out.buf);
            json_decref(j);
            return ok ? 0 : 1;
        }
        free(out.buf);
        json_decref(j);
        struct timespec ts = {0, 500000000};
        nanosleep(&ts, NULL);
    }
}

static int run_backup(int argc, char **argv, const cli_opts *o)
{
    const char *src = argc > 2 ? argv[1] : (o->db ? o->db : CLI_DEFAULT_DB);
    const char *dst = argc > 2 ? argv[2] : argc > 1 ? argv[1] : NULL;
    if (!dst) {
        fprintf(stderr, "frame backup: give the destination file\n");
        return 2;
    }
    char err[512];
    api_ctx ctx = {0};
    int rc = api_store_open(&ctx, src, err, sizeof err) ? -1 : api_backup(&ctx, dst, err, sizeof err);
    if (rc)
        fprintf(stderr, "frame backup: %s\n", err);
    else
        printf("backed up %s to %s\n", src, dst);
    api_store_close(&ctx);
    return rc ? 1 : 0;
}

int main(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* the engine checks GSL's return codes itself */
    cli_opts o = {getenv("FRAME_URL"), getenv("FRAME_DB"), getenv("FRAME_API_KEY"), getenv("FRAME_EFFECTS_DIR")};
    int a = 1;
    for (; a < argc && argv[a][0] == '-' && argv[a][1] == '-'; a++) {
        if (!strcmp(argv[a], "--help")) {
            usage(stdout);
            return 0;
        }
        if (a + 1 >= argc) {
            usage(stderr);
            return 2;
        }
        if (!strcmp(argv[a], "--url"))
            o.url = argv[++a];
        else if (!strcmp(argv[a], "--db"))
            o.db = argv[++a];
        else if (!strcmp(argv[a], "--api-key"))
            o.api_key = argv[++a];
        else if (!strcmp(argv[a], "--effects-dir"))
            o.effects_dir = argv[++a];
        else {
            fprintf(stderr, "frame: unknown option %s\n", argv[a]);
            usage(stderr);
            return 2;
        }
    }
    if (a >= argc) {
        usage(stderr);
        return 2;
    }
    if (!strcmp(argv[a], "backup")) return run_backup(argc - a, argv + a, &o);
    char perr[1024];
    /* offline, the plug-ins join this process's registry (a server loads its own) */
    if (!o.url && api_plugins_load(o.effects_dir, perr, sizeof perr)) {
        fprintf(stderr, "frame: --effects-dir %s: %s\n", o.effects_dir, perr);
        return 2;
    }
    api_init();
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc;
    if (!strcmp(argv[a], "wait")) {
        if (!o.url || a + 1 >= argc) {
            fprintf(stderr, "frame wait: needs --url URL and a job id\n");
            return 2;
        }
        rc = run_wait(&o, argv[a + 1]);
    } else {
        cli_request r = {0};
        if (build_request(argc - a, argv + a, &r)) {
            usage(stderr);
            return 2;
        }
        rc = o.url ? run_remote(&o, &r) : run_offline(&o, &r);
        free(r.body);
    }
    curl_global_cleanup();
    return rc;
}
