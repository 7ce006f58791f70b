/* daemon_harness: starting a real avatard on a loopback port for a test,
 * talking plain HTTP to it, and stopping it.
 *
 * The daemon is started with --port 0 (any free port) and the port is read
 * from the line it prints ("serving http://127.0.0.1:PORT/"). Every wait is
 * bounded, so a hung daemon fails the test instead of hanging it, and every
 * process a test starts dies with the test (harness_die_with_parent), so a
 * test that skips, fails or crashes midway leaves none behind.
 */
#ifndef DAEMON_HARNESS_H
#define DAEMON_HARNESS_H

#include "av_test.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

typedef struct daemon_proc {
    pid_t pid;
    int port;
    int out_fd; /* the daemon's stdout */
    int err_fd; /* its stderr */
} daemon_proc;

static inline double harness_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Reads from fd until `needle` appears or timeout; returns the buffer. */
static inline int read_until(int fd, char *buf, size_t cap, const char *needle, double timeout)
{
    size_t n = 0;
    double end = harness_now() + timeout;
    buf[0] = '\0';
    while (!strstr(buf, needle)) {
        int ms = (int)((end - harness_now()) * 1000);
        if (ms <= 0)
            return -1;
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, ms) <= 0)
            return -1;
        ssize_t r = read(fd, buf + n, cap - 1 - n);
        if (r <= 0)
            return -1;
        n += (size_t)r;
        buf[n] = '\0';
    }
    return 0;
}

/* In a forked child before exec: SIGKILL when the test process ends, however
 * it ends (a skip's exit, a failed CHECK's return, a crash, meson's timeout). */
static inline void harness_die_with_parent(pid_t parent)
{
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) /* the test ended before prctl */
        _exit(1);
}

/* A file meson builds for the tests ($AVATAR_FIXTURE_CONTROLLER, ...), or exits failing. */
static inline const char *daemon_fixture(const char *var)
{
    const char *v = getenv(var);
    if (!v || access(v, R_OK) != 0) {
        fprintf(stderr, "FAIL: fixture %s (%s) is missing; meson builds it\n", var, v ? v : "unset");
        exit(1);
    }
    return v;
}

/* argv: extra arguments after the binary (NULL-terminated). */
static inline int daemon_start(daemon_proc *d, const char *const *extra)
{
    const char *bin = getenv("AVATAR_BIN");
    char path[4096];
    snprintf(path, sizeof path, "%s/avatard", bin ? bin : "build/server");
    int out[2], errp[2];
    if (pipe(out) || pipe(errp))
        return -1;
    pid_t parent = getpid();
    d->pid = fork();
    if (d->pid == 0) {
        harness_die_with_parent(parent);
        dup2(out[1], 1);
        dup2(errp[1], 2);
        close(out[0]);
        close(errp[0]);
        const char *argv[64] = {path, "--port", "0"};
        int n = 3;
        for (int i = 0; extra && extra[i] && n < 62; i++)
            argv[n++] = extra[i];
        argv[n] = NULL;
        execv(path, (char *const *)argv);
        _exit(127);
    }
    close(out[1]);
    close(errp[1]);
    d->out_fd = out[0];
    d->err_fd = errp[0];
    char buf[4096];
    if (read_until(d->out_fd, buf, sizeof buf, "/\n", 20) != 0)
        return -1;
    const char *p = strstr(buf, "127.0.0.1:");
    d->port = p ? atoi(p + 10) : 0;
    return d->port > 0 ? 0 : -1;
}

/* SIGTERM and wait; returns the exit status, and the seconds it took. */
static inline int daemon_stop(daemon_proc *d, double *seconds)
{
    double t0 = harness_now();
    kill(d->pid, SIGTERM);
    int st = -1;
    for (int i = 0; i < 500; i++) { /* at most 5 s */
        if (waitpid(d->pid, &st, WNOHANG) == d->pid)
            break;
        usleep(10000);
        if (i == 499) {
            kill(d->pid, SIGKILL);
            waitpid(d->pid, &st, 0);
            st = -1;
        }
    }
    if (seconds)
        *seconds = harness_now() - t0;
    close(d->out_fd);
    close(d->err_fd);
    return st >= 0 && WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* A TCP connection to 127.0.0.1:port; -1 if refused. */
static inline int harness_connect(int port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

/* Reads an answer from fd into buf (NUL-terminated) until done(buf, got)
 * says it is complete, the peer closes (*eof = 1) or `timeout` s pass.
 * Returns the bytes read. */
static inline size_t harness_read_answer(int fd, char *buf, size_t cap, double timeout,
                                         int (*done)(const char *buf, size_t got), int *eof)
{
    size_t got = 0;
    double end = harness_now() + timeout;
    buf[0] = '\0';
    if (eof)
        *eof = 0;
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        int ms = (int)((end - harness_now()) * 1000);
        if (ms <= 0 || poll(&p, 1, ms) <= 0)
            break;
        ssize_t r = read(fd, buf + got, cap - 1 - got);
        if (r <= 0) {
            if (eof)
                *eof = 1;
            break;
        }
        got += (size_t)r;
        buf[got] = '\0';
        if (done(buf, got))
            break;
    }
    return got;
}

static inline int harness_upgraded(const char *buf, size_t got)
{
    (void)got;
    return strstr(buf, " 101 ") && strstr(buf, "\r\n\r\n");
}

/* Done once the body is complete (servers may keep the connection). */
static inline int harness_body_complete(const char *buf, size_t got)
{
    const char *end = strstr(buf, "\r\n\r\n");
    const char *cl = strcasestr(buf, "\r\ncontent-length:");
    return end && cl && cl < end && got >= (size_t)(end + 4 - buf) + strtoul(cl + 17, NULL, 10);
}

/* A WebSocket upgrade written by hand on a fresh connection, with `headers`
 * (each ending in \r\n: "Sec-WebSocket-Protocol: avatar.v1\r\n", an Origin)
 * added. Reads the answer into buf: a 101's headers, or a refusal up to the
 * server's close (*closed = 1 when it closed within 3 s). Returns the HTTP
 * status (0: none); *fd_out, when given, keeps the socket open (else closed). */
static inline int harness_upgrade(int port, const char *headers, char *buf, size_t cap,
                                  int *closed, int *fd_out)
{
    buf[0] = '\0';
    if (closed)
        *closed = 0;
    if (fd_out)
        *fd_out = -1;
    int fd = harness_connect(port);
    if (fd < 0)
        return 0;
    char req[1024];
    int n = snprintf(req, sizeof req,
                     "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                     "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                     "Sec-WebSocket-Version: 13\r\n%s\r\n", headers ? headers : "");
    if (write(fd, req, (size_t)n) == n)
        harness_read_answer(fd, buf, cap, 3, harness_upgraded, closed);
    int status = strncmp(buf, "HTTP/1.", 7) == 0 ? atoi(buf + 9) : 0;
    if (fd_out && status == 101)
        *fd_out = fd;
    else
        close(fd);
    return status;
}

/* GET path over a fresh TCP connection; the whole response into buf. */
static inline int http_get(int port, const char *path, char *buf, size_t cap)
{
    int fd = harness_connect(port);
    if (fd < 0)
        return -1;
    char req[512];
    int n = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", path);
    if (write(fd, req, (size_t)n) != n) {
        close(fd);
        return -1;
    }
    size_t got = harness_read_answer(fd, buf, cap, 5, harness_body_complete, NULL);
    buf[got] = '\0';
    close(fd);
    return got > 0 ? atoi(buf + 9) : -1; /* "HTTP/1.1 200" */
}

/* One counter or gauge from the daemon's /metrics, or -1. */
static inline long daemon_metric(int port, const char *name)
{
    static char buf[1 << 17];
    if (http_get(port, "/metrics", buf, sizeof buf) != 200)
        return -1;
    char key[128];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = strstr(buf, key);
    return p ? atol(p + strlen(key)) : -1;
}

#endif
