/* test_robust.c — frame-server under the conditions of issue 19: many event
 * streams, clients that leave while their request computes, SIGTERM during
 * a computation, idle connections filling the connection slots, uploads
 * beyond the server's budget, and IPv6 listening addresses. Each test starts
 * its own server; figures are printed, never compared with a speed.
 *
 * Raw sockets are used where a client must misbehave (open a connection and
 * send nothing, leave in the middle, upload half a body). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <arpa/inet.h>
#include <curl/curl.h>
#include <errno.h>
#include <jansson.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "tests/support/harness.h"

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* A TCP connection from source address src (NULL: any) to 127.0.0.1:port; -1 on failure. */
static int tcp_connect(const char *src, int port)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    if (src) {
        struct sockaddr_in a = {.sin_family = AF_INET};
        inet_pton(AF_INET, src, &a.sin_addr);
        if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
            close(fd);
            return -1;
        }
    }
    struct sockaddr_in d = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &d.sin_addr);
    if (connect(fd, (struct sockaddr *)&d, sizeof d) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

static int send_all(int fd, const char *p, size_t n)
{
    while (n) {
        ssize_t k = send(fd, p, n, MSG_NOSIGNAL);
        if (k <= 0) return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

/* Reads what arrives within timeout_s, until the peer closes or, when
 * head_only, the end of the response head; returns the bytes read (NUL-terminated). */
static size_t read_reply(int fd, char *buf, size_t cap, double timeout_s, int head_only)
{
    size_t n = 0;
    double end = now_s() + timeout_s;
    while (n + 1 < cap) {
        int left = (int)((end - now_s()) * 1e3);
        if (left <= 0) break;
        struct pollfd p = {.fd = fd, .events = POLLIN};
        if (poll(&p, 1, left) != 1) break;
        ssize_t k = recv(fd, buf + n, cap - 1 - n, 0);
        if (k <= 0) break;
        n += (size_t)k;
        buf[n] = 0;
        if (head_only && strstr(buf, "\r\n\r\n")) break;
    }
    buf[n] = 0;
    return n;
}

/* Seconds GET /health takes from a fresh connection, 99 when it got no 200 within 3 s. */
static double health_latency(const th_server *s)
{
    CURL *c = curl_easy_init();
    char url[128];
    snprintf(url, sizeof url, "%s/health", s->base);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, 3000L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_FRESH_CONNECT, 1L);
    FILE *devnull = fopen("/dev/null", "w");
    curl_easy_setopt(c, CURLOPT_WRITEDATA, devnull);
    double t0 = now_s();
    CURLcode rc = curl_easy_perform(c);
    double dt = now_s() - t0;
    long status = 0;
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    curl_easy_cleanup(c);
    fclose(devnull);
    return rc == CURLE_OK && status == 200 ? dt : 99;
}

/* CPU seconds the process has used (user + system), from /proc. */
static double cpu_seconds(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    const char *p = strrchr(buf, ')'); /* the command name may hold spaces */
    unsigned long ut = 0, st = 0;
    if (!p || sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2) return -1;
    return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

/* SIGTERM; seconds until the process exited (exit status in *code), or 99 after limit_s (then killed). */
static double stop_timed(th_server *s, double limit_s, int *code)
{
    kill(s->pid, SIGTERM);
    double t0 = now_s();
    int st = 0;
    *code = -1;
    while (now_s() - t0 < limit_s) {
        if (waitpid(s->pid, &st, WNOHANG) == s->pid) {
            *code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
            double dt = now_s() - t0;
            s->pid = 0;
            th_server_stop(s); /* removes the folder */
            return dt;
        }
        sleep_s(0.05);
    }
    kill(s->pid, SIGKILL);
    waitpid(s->pid, NULL, 0);
    s->pid = 0;
    th_server_stop(s);
    return 99;
}

static const char *HEMI_FMT = "{\"model_id\":1,\"condition\":{\"mu\":0.15,\"mach_hover\":0.626,\"ct\":0.0033,"
                              "\"lambda\":0.005},\"radius_m\":30,\"metric\":\"oaspl\",\"azimuth_step_deg\":%d,"
                              "\"elevation_step_deg\":%d,\"elevation_max_deg\":90,\"samples\":%d}";

/* Sends POST /hemisphere with step_deg grid steps on a new connection; the fd. */
static int post_hemisphere(const th_server *s, int step_deg, int samples)
{
    char body[512], req[1024];
    snprintf(body, sizeof body, HEMI_FMT, step_deg, step_deg, samples);
    snprintf(req, sizeof req,
             "POST /hemisphere HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\nConnection: close\r\n"
             "Content-Length: %zu\r\n\r\n%s",
             strlen(body), body);
    int fd = tcp_connect(NULL, s->port);
    assert_true(fd >= 0);
    assert_int_equal(send_all(fd, req, strlen(req)), 0);
    return fd;
}

/* A long hemisphere: 1 deg steps over the whole lower hemisphere (32851
 * directions) at 256 samples, tens of seconds of work on two cores, in
 * short tasks (64 directions each), so a cancel shows at once. */
#define LONG_STEP    1
#define LONG_SAMPLES 256

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        b = NULL;
    }
    fclose(f);
    if (b) b[n] = 0;
    *len = (size_t)n;
    return b;
}

/* Issue 19, probing 1: event streams of a queued job held the HTTP threads
 * (a reader sleeping up to 15 s in each). With one job worker, one running
 * and one queued job and 12 streams of the queued job on a 4-thread server,
 * /health still answers within a second. */
static void test_event_streams_leave_threads_free(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--workers", "1", "--threads", "4", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    size_t len = 0;
    char *ds = read_file("examples/dataset.json", &len);
    assert_non_null(ds);
    const char *h[] = {"Content-Type: application/json", NULL};
    th_response r;
    assert_int_equal(th_request(&s, "POST", "/datasets", ds, len, h, &r), 0);
    assert_int_equal(r.status, 201);
    th_response_free(&r);
    free(ds);
    for (int seed = 7; seed <= 8; seed++) {
        char body[64];
        snprintf(body, sizeof body, "{\"dataset_id\": 1, \"seed\": %d}", seed);
        assert_int_equal(th_request(&s, "POST", "/identify", body, strlen(body), h, &r), 0);
        assert_int_equal(r.status, 202);
        th_response_free(&r);
    }
    double before = health_latency(&s);
    enum { NSTREAMS = 12 };
    int fds[NSTREAMS];
    const char *get = "GET /jobs/2/events HTTP/1.1\r\nHost: t\r\nAccept: text/event-stream\r\n\r\n";
    for (int i = 0; i < NSTREAMS; i++) {
        fds[i] = tcp_connect(NULL, s.port);
        assert_true(fds[i] >= 0);
        assert_int_equal(send_all(fds[i], get, strlen(get)), 0);
        sleep_s(0.03); /* one at a time, so they spread over the HTTP threads */
    }
    sleep_s(0.5);
    double worst = 0;
    for (int k = 0; k < 3; k++) {
        double dt = health_latency(&s);
        if (dt > worst) worst = dt;
        sleep_s(0.2);
    }
    printf("    /health: %.1f ms without streams, worst of 3 with %d streams of a queued job: %.1f ms\n", before * 1e3,
           NSTREAMS, worst * 1e3);
    assert_true(worst < 1.0);
    /* and the streams stream: every one got its first event (the job queued) */
    for (int i = 0; i < NSTREAMS; i++) {
        char buf[4096];
        read_reply(fds[i], buf, sizeof buf, 2.0, 0);
        assert_non_null(strstr(buf, "text/event-stream"));
        assert_non_null(strstr(buf, "event: progress"));
        assert_non_null(strstr(buf, "\"queued\""));
        close(fds[i]);
    }
    const char *key[] = {NULL};
    assert_int_equal(th_request(&s, "DELETE", "/jobs/1", NULL, 0, key, &r), 0);
    th_response_free(&r);
    assert_int_equal(th_request(&s, "DELETE", "/jobs/2", NULL, 0, key, &r), 0);
    th_response_free(&r);
    int code;
    double dt = stop_timed(&s, 20, &code);
    assert_true(dt < 20);
    assert_int_equal(code, 0);
}

/* Issue 19, probing 2: a computation ran on after its client had left. A
 * client sends a long hemisphere and hangs up after a second; within a
 * second more the server stops computing (its CPU time stays flat over the
 * next 3 s) and SIGTERM then exits at once. */
static void test_client_leaving_cancels_compute(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--compute-threads", "2", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    int fd = post_hemisphere(&s, LONG_STEP, LONG_SAMPLES);
    sleep_s(1.0);
    double busy0 = cpu_seconds(s.pid);
    sleep_s(1.0);
    double busy = cpu_seconds(s.pid) - busy0; /* the computation is running */
    close(fd);
    sleep_s(1.5); /* the tasks running when it left finish */
    double c0 = cpu_seconds(s.pid);
    sleep_s(3.0);
    double after = cpu_seconds(s.pid) - c0;
    printf("    CPU while computing: %.2f s in 1 s; after the client left: %.2f s in 3 s\n", busy, after);
    assert_true(busy > 0.05); /* it did compute (else the test proves nothing) */
    assert_true(after < 0.1); /* and stopped: an idle server uses next to nothing, a computing one a core or two */
    double t = health_latency(&s);
    assert_true(t < 1.0);
    int code;
    double dt = stop_timed(&s, 20, &code);
    printf("    SIGTERM afterwards: exit %d after %.2f s\n", code, dt);
    assert_int_equal(code, 0);
    assert_true(dt < 5);
}

/* Issue 19, probing 2 (SIGTERM hangs): with --shutdown-grace 1, SIGTERM
 * during a long hemisphere exits within a few seconds, and the client gets
 * an answer (503, problem+json, Retry-After), not a reset. */
static void test_sigterm_interrupts_long_compute(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--shutdown-grace", "1", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    int fd = post_hemisphere(&s, LONG_STEP, LONG_SAMPLES);
    sleep_s(1.0);
    int code;
    double dt = stop_timed(&s, 20, &code);
    char buf[8192];
    read_reply(fd, buf, sizeof buf, 1.0, 0);
    close(fd);
    printf("    SIGTERM during a long hemisphere: exit %d after %.2f s; the client got: %.12s\n", code, dt, buf);
    assert_int_equal(code, 0);
    assert_true(dt < 6);
    assert_int_equal(strncmp(buf, "HTTP/1.1 503", 12), 0);
    assert_non_null(strcasestr(buf, "Retry-After:"));
    assert_non_null(strstr(buf, "application/problem+json"));
}

/* Issue 19, probing 5: SIGTERM threw away answers whose work had finished
 * ("200 ... (aborted)", 0 bytes). A hemisphere of about a second, SIGTERM
 * while it computes: the client gets the whole 200 answer (valid JSON of the
 * Content-Length it announced) and the server exits 0. */
static void test_sigterm_delivers_finished_answers(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--shutdown-grace", "60", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    int fd = post_hemisphere(&s, 10, 1024);
    sleep_s(0.3);
    int code;
    double dt = stop_timed(&s, 60, &code);
    static char buf[1 << 20];
    size_t n = read_reply(fd, buf, sizeof buf, 2.0, 0);
    close(fd);
    printf("    SIGTERM during a 10 deg hemisphere: exit %d after %.2f s, the client got %zu bytes\n", code, dt, n);
    assert_int_equal(code, 0);
    assert_int_equal(strncmp(buf, "HTTP/1.1 200", 12), 0);
    char *body = strstr(buf, "\r\n\r\n");
    assert_non_null(body);
    body += 4;
    const char *cl = strcasestr(buf, "Content-Length:");
    assert_non_null(cl);
    assert_int_equal((size_t)atol(cl + 15), strlen(body));
    json_t *j = json_loads(body, 0, NULL);
    assert_non_null(j);
    json_t *rows = json_object_get(j, "levels_db"); /* 0..90 deg by 10: 10 rows of 36 azimuths */
    assert_int_equal(json_array_size(rows), 10);
    assert_int_equal(json_array_size(json_array_get(rows, 9)), 36);
    json_decref(j);
}

/* Issue 19, probing 8: idle connections from other addresses used every
 * connection slot and a new client was reset for a minute. With 64 slots,
 * 128 idle connections attempted from 127.0.0.2-9 (16 each): a client on
 * 127.0.0.1 is served within 2 s of its first try. */
static void test_idle_connections_do_not_lock_out(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--max-connections", "64", "--per-ip-connections", "16", "--header-timeout", "60", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    enum { NIDLE = 128 };
    int fds[NIDLE], opened = 0;
    for (int i = 0; i < NIDLE; i++) {
        char src[32];
        snprintf(src, sizeof src, "127.0.0.%d", 2 + i / 16);
        fds[i] = tcp_connect(src, s.port);
        if (fds[i] >= 0) opened++;
    }
    sleep_s(1.2);
    double t0 = now_s(), dt = 99;
    while (now_s() - t0 < 5 && (dt = health_latency(&s)) >= 99) sleep_s(0.1);
    double served_after = now_s() - t0;
    printf("    %d idle connections opened; a new client was served after %.2f s\n", opened, served_after);
    assert_true(dt < 99);
    assert_true(served_after < 2.0);
    for (int i = 0; i < NIDLE; i++)
        if (fds[i] >= 0) close(fds[i]);
    int code;
    stop_timed(&s, 20, &code);
    assert_int_equal(code, 0);
}

/* Beyond the per-address limit a request gets an HTTP answer: 503 with
 * Retry-After (it was a reset with no answer). */
static void test_per_ip_limit_answers_503(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--per-ip-connections", "4", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    int fds[5];
    const char *get = "GET /health HTTP/1.1\r\nHost: t\r\n\r\n";
    char buf[4096];
    /* the first four are served once and stay open (keep-alive), so the
     * server has accepted all four before the fifth asks: connections
     * merely waiting in the kernel's accept queue are not yet the server's
     * (under ASan the fifth was accepted first and got 200) */
    for (int i = 0; i < 4; i++) {
        fds[i] = tcp_connect("127.0.0.10", s.port);
        assert_true(fds[i] >= 0);
        assert_int_equal(send_all(fds[i], get, strlen(get)), 0);
        read_reply(fds[i], buf, sizeof buf, 3.0, 1);
        assert_int_equal(strncmp(buf, "HTTP/1.1 200", 12), 0);
    }
    fds[4] = tcp_connect("127.0.0.10", s.port);
    assert_true(fds[4] >= 0);
    assert_int_equal(send_all(fds[4], get, strlen(get)), 0);
    read_reply(fds[4], buf, sizeof buf, 3.0, 0);
    printf("    the 5th connection of an address with a limit of 4 got: %.40s\n", buf);
    assert_int_equal(strncmp(buf, "HTTP/1.1 503", 12), 0);
    assert_non_null(strcasestr(buf, "Retry-After:"));
    assert_non_null(strstr(buf, "application/problem+json"));
    for (int i = 0; i < 5; i++) close(fds[i]);
    /* the others of the address are served once it is within its limit */
    sleep_s(0.3);
    assert_true(health_latency(&s) < 1.0);
    int code;
    stop_timed(&s, 20, &code);
    assert_int_equal(code, 0);
}

/* Issue 19, probing 3: unfinished uploads held hundreds of MB. With a
 * 1 MiB budget, an unfinished 900 kB upload holds it: a second one is refused
 * at once (503 problem+json, Retry-After) before it sends its body, and so is
 * a chunked one that grows past it; once the first connection is gone the
 * budget is free again. */
static void test_upload_budget(void **state)
{
    (void)state;
    th_server s;
    const char *extra[] = {"--upload-budget", "1048576", NULL};
    assert_int_equal(th_server_start(&s, extra), 0);
    const char *head = "POST /datasets HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
                       "Content-Length: 900000\r\n\r\n";
    char part[1000];
    memset(part, ' ', sizeof part);
    int a = tcp_connect(NULL, s.port);
    assert_true(a >= 0);
    assert_int_equal(send_all(a, head, strlen(head)), 0);
    assert_int_equal(send_all(a, part, sizeof part), 0);
    sleep_s(0.3);
    int b = tcp_connect(NULL, s.port);
    assert_true(b >= 0);
    assert_int_equal(send_all(b, head, strlen(head)), 0);
    char buf[4096];
    read_reply(b, buf, sizeof buf, 3.0, 1);
    printf("    a second 900 kB upload with 1 MiB budget held: %.12s\n", buf);
    assert_int_equal(strncmp(buf, "HTTP/1.1 503", 12), 0);
    assert_non_null(strcasestr(buf, "Retry-After:"));
    close(b);
    /* chunked: refused once it outgrows what is left */
    int c = tcp_connect(NULL, s.port);
    assert_true(c >= 0);
    const char *chead = "POST /datasets HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
                        "Transfer-Encoding: chunked\r\n\r\n";
    assert_int_equal(send_all(c, chead, strlen(chead)), 0);
    static char chunk[16384 + 16];
    int hl = snprintf(chunk, sizeof chunk, "4000\r\n");
    memset(chunk + hl, ' ', 16384);
    memcpy(chunk + hl + 16384, "\r\n", 2);
    int sent_ok = 1;
    for (int i = 0; i < 24 && sent_ok; i++) sent_ok = send_all(c, chunk, (size_t)hl + 16386) == 0;
    if (sent_ok) send_all(c, "0\r\n\r\n", 5);
    read_reply(c, buf, sizeof buf, 3.0, 1);
    printf("    a chunked 384 kB upload beside it: %.12s\n", buf);
    assert_int_equal(strncmp(buf, "HTTP/1.1 503", 12), 0);
    close(c);
    close(a);
    sleep_s(0.3);
    th_response r;
    const char *h[] = {"Content-Type: application/json", NULL};
    static char big[900000];
    memset(big, ' ', sizeof big);
    big[0] = '{';
    big[sizeof big - 1] = '}';
    assert_int_equal(th_request(&s, "POST", "/datasets", big, sizeof big, h, &r), 0);
    printf("    the same 900 kB once the first upload left: %ld\n", r.status);
    assert_int_not_equal(r.status, 503);
    th_response_free(&r);
    int code;
    stop_timed(&s, 20, &code);
    assert_int_equal(code, 0);
}

/* Starts frame-server on host (an IPv6 literal) and returns its port, 0 on failure. */
static int start_on(th_server *s, const char *host)
{
    memset(s, 0, sizeof *s);
    snprintf(s->dir, sizeof s->dir, "/tmp/frame-test-XXXXXX");
    if (!mkdtemp(s->dir)) return 0;
    snprintf(s->db, sizeof s->db, "%s/frame.db", s->dir);
    int out[2];
    if (pipe(out)) return 0;
    char bin[256];
    snprintf(bin, sizeof bin, "%s/frame-server", th_build());
    s->pid = fork();
    if (s->pid == 0) {
        dup2(out[1], STDOUT_FILENO);
        close(out[0]);
        close(out[1]);
        execl(bin, bin, "--host", host, "--port", "0", "--db", s->db, "--quiet", "1", (char *)NULL);
        _exit(127);
    }
    close(out[1]);
    FILE *f = fdopen(out[0], "r");
    char line[256] = "";
    int port = 0;
    if (f && fgets(line, sizeof line, f)) sscanf(line, "listening on http://[%*[^]]]:%d", &port);
    if (f) fclose(f);
    s->port = port;
    snprintf(s->base, sizeof s->base, "http://127.0.0.1:%d", port);
    return port;
}

static long get_status(const char *url)
{
    CURL *c = curl_easy_init();
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, 3000L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    FILE *devnull = fopen("/dev/null", "w");
    curl_easy_setopt(c, CURLOPT_WRITEDATA, devnull);
    long status = 0;
    if (curl_easy_perform(c) == CURLE_OK) curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    curl_easy_cleanup(c);
    fclose(devnull);
    return status;
}

/* Issue 19, probing 12: IPv4 only. --host ::1 serves IPv6 loopback clients;
 * --host :: serves IPv6 and IPv4 ones. */
static void test_ipv6_hosts(void **state)
{
    (void)state;
    th_server s;
    int code;
    int port = start_on(&s, "::1");
    assert_true(port > 0);
    char url[128];
    snprintf(url, sizeof url, "http://[::1]:%d/health", port);
    assert_int_equal(get_status(url), 200);
    stop_timed(&s, 20, &code);
    assert_int_equal(code, 0);
    port = start_on(&s, "::");
    assert_true(port > 0);
    snprintf(url, sizeof url, "http://[::1]:%d/health", port);
    assert_int_equal(get_status(url), 200);
    snprintf(url, sizeof url, "http://127.0.0.1:%d/health", port);
    assert_int_equal(get_status(url), 200);
    stop_timed(&s, 20, &code);
    assert_int_equal(code, 0);
}

static int setup(void **state)
{
    (void)state;
    signal(SIGPIPE, SIG_IGN);
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    curl_global_cleanup();
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_event_streams_leave_threads_free),
        cmocka_unit_test(test_client_leaving_cancels_compute),
        cmocka_unit_test(test_sigterm_interrupts_long_compute),
        cmocka_unit_test(test_sigterm_delivers_finished_answers),
        cmocka_unit_test(test_idle_connections_do_not_lock_out),
        cmocka_unit_test(test_per_ip_limit_answers_503),
        cmocka_unit_test(test_upload_budget),
        cmocka_unit_test(test_ipv6_hosts),
    };
    return cmocka_run_group_tests_name("server_robust", tests, setup, teardown);
}
