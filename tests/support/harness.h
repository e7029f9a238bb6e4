/* harness.h — starting a frame-server for integration tests and talking to
 * it over loopback with libcurl. */
#ifndef FRAME_TEST_HARNESS_H
#define FRAME_TEST_HARNESS_H

#include <stddef.h>
#include <sys/types.h>

typedef struct {
    pid_t pid;
    int port;
    char base[64]; /* http://127.0.0.1:PORT */
    char dir[256]; /* temporary folder with the database */
    char db[300];
} th_server;

typedef struct {
    long status;
    char *body;
    size_t len;
    char content_type[128];
    char location[256];
    char allow[128];
} th_response;

/* Starts build/frame-server --port 0 with a temporary database; extra
 * arguments (NULL-terminated) are appended. 0 on success. */
int th_server_start(th_server *s, const char *const *extra);
/* kill -9 the server, then start it again on the same database. */
int th_server_kill9_restart(th_server *s, const char *const *extra);
/* SIGTERM and wait; returns the exit status (or -1). */
int th_server_stop(th_server *s);
/* One request; headers NULL-terminated "Name: value" strings. */
int th_request(const th_server *s, const char *method, const char *path, const char *body, size_t len,
               const char *const *headers, th_response *r);
void th_response_free(th_response *r);
/* The build folder (FRAME_BUILD or "build"). */
const char *th_build(void);
/* Runs a command line, feeding stdin_text, capturing stdout (malloc'd). */
int th_run(const char *cmd, const char *stdin_text, char **out);

#endif
