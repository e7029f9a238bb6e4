/* harness.c — see harness.h. */
#include "tests/support/harness.h"

#include <curl/curl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

const char *th_build(void)
{
    const char *b = getenv("FRAME_BUILD");
    return b && *b ? b : "build";
}

static int spawn(th_server *s, const char *const *extra)
{
    int out[2];
    if (pipe(out)) return -1;
    char bin[256];
    snprintf(bin, sizeof bin, "%s/frame-server", th_build());
    const char *argv[32] = {bin, "--port", "0", "--db", s->db, "--web", "web", "--quiet", "1"};
    int a = 9;
    for (int i = 0; extra && extra[i] && a < 30; i++) argv[a++] = extra[i];
    argv[a] = NULL;
    s->pid = fork();
    if (s->pid < 0) return -1;
    if (s->pid == 0) {
        dup2(out[1], STDOUT_FILENO);
        close(out[0]);
        close(out[1]);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    close(out[1]);
    FILE *f = fdopen(out[0], "r");
    char line[256] = "";
    int ok = f && fgets(line, sizeof line, f) && sscanf(line, "listening on http://%*[^:]:%d", &s->port) == 1;
    if (f) fclose(f);
    if (!ok) {
        th_server_stop(s);
        return -1;
    }
    snprintf(s->base, sizeof s->base, "http://127.0.0.1:%d", s->port);
    return 0;
}

int th_server_start(th_server *s, const char *const *extra)
{
    memset(s, 0, sizeof *s);
    snprintf(s->dir, sizeof s->dir, "/tmp/frame-test-XXXXXX");
    if (!mkdtemp(s->dir)) return -1;
    snprintf(s->db, sizeof s->db, "%s/frame.db", s->dir);
    return spawn(s, extra);
}

int th_server_kill9_restart(th_server *s, const char *const *extra)
{
    if (s->pid > 0) {
        kill(s->pid, SIGKILL);
        waitpid(s->pid, NULL, 0);
        s->pid = 0;
    }
    return spawn(s, extra);
}

int th_server_stop(th_server *s)
{
    int status = -1;
    if (s->pid > 0) {
        kill(s->pid, SIGTERM);
        for (int i = 0; i < 200; i++) { /* 20 s at most */
            if (waitpid(s->pid, &status, WNOHANG) == s->pid) break;
            struct timespec ts = {0, 100000000};
            nanosleep(&ts, NULL);
            if (i == 199) {
                kill(s->pid, SIGKILL);
                waitpid(s->pid, &status, 0);
                status = -1;
            }
        }
        s->pid = 0;
    }
    if (s->dir[0]) {
        char cmd[300];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", s->dir);
        if (system(cmd)) {}
    }
    return status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static size_t on_body(char *p, size_t sz, size_t n, void *ud)
{
    th_response *r = ud;
    size_t k = sz * n;
    char *b = realloc(r->body, r->len + k + 1);
    if (!b) return 0;
    memcpy(b + r->len, p, k);
    r->body = b;
    r->len += k;
    b[r->len] = 0;
    return k;
}

static size_t on_header(char *p, size_t sz, size_t n, void *ud)
{
    th_response *r = ud;
    size_t k = sz * n;
    struct {
        const char *name;
        char *dst;
        size_t cap;
    } hs[] = {{"content-type:", r->content_type, sizeof r->content_type},
              {"location:", r->location, sizeof r->location},
              {"allow:", r->allow, sizeof r->allow}};
    for (size_t i = 0; i < 3; i++) {
        size_t l = strlen(hs[i].name);
        if (k > l && strncasecmp(p, hs[i].name, l) == 0) {
            size_t s = l;
            while (s < k && p[s] == ' ') s++;
            size_t e = k;
            while (e > s && (p[e - 1] == '\r' || p[e - 1] == '\n')) e--;
            snprintf(hs[i].dst, hs[i].cap, "%.*s", (int)(e - s), p + s);
        }
    }
    return k;
}

int th_request(const th_server *s, const char *method, const char *path, const char *body, size_t len,
               const char *const *headers, th_response *r)
{
    memset(r, 0, sizeof *r);
    CURL *c = curl_easy_init();
    if (!c) return -1;
    char url[1024];
    snprintf(url, sizeof url, "%s%s", s->base, path);
    struct curl_slist *h = NULL;
    for (int i = 0; headers && headers[i]; i++) h = curl_slist_append(h, headers[i]);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(c, CURLOPT_PATH_AS_IS, 1L); /* keep ../ for the traversal tests */
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, r);
    curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(c, CURLOPT_HEADERDATA, r);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 120L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    if (body) {
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)len);
    }
    CURLcode rc = curl_easy_perform(c);
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &r->status);
    curl_slist_free_all(h);
    curl_easy_cleanup(c);
    if (!r->body) r->body = calloc(1, 1);
    return rc == CURLE_OK ? 0 : -1;
}

void th_response_free(th_response *r)
{
    free(r->body);
    memset(r, 0, sizeof *r);
}

int th_run(const char *cmd, const char *stdin_text, char **out)
{
    char tmpl[] = "/tmp/frame-in-XXXXXX";
    int fd = mkstemp(tmpl);
    if (fd < 0) return -1;
    if (stdin_text && write(fd, stdin_text, strlen(stdin_text)) < 0) {}
    close(fd);
    char full[2048];
    snprintf(full, sizeof full, "%s < %s", cmd, tmpl);
    FILE *p = popen(full, "r");
    if (!p) return -1;
    size_t cap = 65536, n = 0;
    char *b = malloc(cap);
    size_t k;
    while (b && (k = fread(b + n, 1, cap - n - 1, p)) > 0) {
        n += k;
        if (cap - n < 4096) {
            char *nb = realloc(b, cap *= 2);
            if (!nb) break;
            b = nb;
        }
    }
    if (b) b[n] = 0;
    int st = pclose(p);
    unlink(tmpl);
    *out = b;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
