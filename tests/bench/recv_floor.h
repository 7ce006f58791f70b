/* recv_floor: what receiving one 20 ms voice packet costs a process before
 * any code of ours runs, for bench_capacity's "floor" line.
 *
 * n loopback TCP connections; a sender thread writes each of them, at its
 * own phase of the 20 ms cadence (1 ms ticks, as avatar loadtest paces its
 * speakers), a packet framed as the load tool frames it (a masked WebSocket
 * binary frame: 2 + 4 bytes, the 8-byte audio header, the Opus packet, its
 * size taken from the recordings); the calling thread receives with
 * epoll_wait + one recv per ready socket, as libwebsockets does under libuv.
 * The receiving thread's own CPU clock per packet is the floor that any
 * daemon taking each speaker's packets over its own TCP connection pays on
 * this machine (on loopback the receive path's softirq runs in the
 * sender's send(), as it runs in the load tool's for the daemon; the ACKs
 * the receiver sends are its own, as they are the daemon's).
 */
#ifndef RECV_FLOOR_H
#define RECV_FLOOR_H

#include "av_opus.h"
#include "fd_limit.h" /* server/fd_limit.c, linked in */

#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdatomic.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#define RECV_FLOOR_TICK_NS 1000000L /* the sender's pacing step: 1 ms */

typedef struct recv_floor_run {
    int n, packets;            /* connections; packets to send on each */
    int *tx;                   /* sending ends (non-blocking) */
    const av_opus_stream *rec; /* packet sizes */
    int nrec;
    long sent_bytes, sent_packets; /* what the sender got into the sockets */
    atomic_int done;               /* the sender has finished */
} recv_floor_run;

static double recv_floor_thread_cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static size_t recv_floor_frame(const recv_floor_run *r, int conn, int k, unsigned char *buf)
{
    const av_opus_stream *s = &r->rec[conn % r->nrec];
    size_t payload = 8 + (size_t)s->len[(conn * 97 + k) % s->npackets];
    if (payload > 125)
        payload = 125; /* a one-byte length, as for nearly every voice packet */
    buf[0] = 0x82;                            /* FIN, binary */
    buf[1] = (unsigned char)(0x80 | payload); /* masked */
    memset(buf + 2, 0x5a, 4 + payload);
    return 6 + payload;
}

static void *recv_floor_sender(void *arg)
{
    recv_floor_run *r = arg;
    unsigned char buf[256];
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (int tick = 0; tick < r->packets * 20; tick++) {
        for (int c = tick % 20; c < r->n; c += 20) {
            size_t len = recv_floor_frame(r, c, tick / 20, buf);
            ssize_t w = send(r->tx[c], buf, len, MSG_NOSIGNAL);
            r->sent_bytes += w > 0 ? w : 0;
            r->sent_packets += w == (ssize_t)len;
        }
        next.tv_nsec += RECV_FLOOR_TICK_NS;
        if (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            next.tv_sec++;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    }
    atomic_store(&r->done, 1);
    return NULL;
}

/* Connects n pairs over 127.0.0.1: tx[i] the sender's end, rx[i] ours
 * (both non-blocking); -1, with what is open in tx/rx, if any step fails. */
static int recv_floor_connect(int n, int *tx, int *rx)
{
    int ls = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0), one = 1, rc = -1;
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t al = sizeof a;
    if (ls < 0 || bind(ls, (struct sockaddr *)&a, sizeof a) || listen(ls, 1024) ||
        getsockname(ls, (struct sockaddr *)&a, &al))
        goto out;
    for (int i = 0; i < n; i++) {
        tx[i] = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
        if (tx[i] < 0 ||
            (connect(tx[i], (struct sockaddr *)&a, sizeof a) != 0 && errno != EINPROGRESS))
            goto out;
        struct pollfd p = {ls, POLLIN, 0};
        if (poll(&p, 1, 2000) != 1 || (rx[i] = accept4(ls, NULL, NULL, SOCK_NONBLOCK)) < 0)
            goto out;
        setsockopt(tx[i], IPPROTO_TCP, TCP_NODELAY, &one, sizeof one); /* as lws does */
        setsockopt(rx[i], IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    rc = 0;
out:
    if (rc)
        perror("recv_floor: connecting over loopback");
    if (ls >= 0)
        close(ls);
    return rc;
}

/* Receiving CPU per packet, in microseconds (NAN if the run failed). */
static double recv_floor_us(const av_opus_stream *rec, int nrec, int n, int packets)
{
    avd_fd_limit_raise((unsigned long)(2 * n + 64)); /* 2n sockets: past the usual 1024 */
    int *tx = malloc((size_t)n * sizeof *tx), *rx = malloc((size_t)n * sizeof *rx);
    int ep = epoll_create1(0);
    double us = NAN;
    for (int i = 0; tx && rx && i < n; i++)
        tx[i] = rx[i] = -1;
    if (!tx || !rx || ep < 0 || recv_floor_connect(n, tx, rx) != 0)
        goto out;
    for (int i = 0; i < n; i++) {
        struct epoll_event e = {.events = EPOLLIN, .data.u32 = (uint32_t)i};
        epoll_ctl(ep, EPOLL_CTL_ADD, rx[i], &e);
    }
    recv_floor_run r = {.n = n, .packets = packets, .tx = tx, .rec = rec, .nrec = nrec};
    pthread_t th;
    if (pthread_create(&th, NULL, recv_floor_sender, &r) != 0)
        goto out;
    long got = 0;
    unsigned char buf[65536];
    struct epoll_event ev[256];
    double cpu0 = recv_floor_thread_cpu_s();
    int idle = 0;
    while (idle < 3) { /* until the sender is done and then 3 quiet waits of 100 ms */
        int k = epoll_wait(ep, ev, 256, 100);
        idle = k > 0 || !atomic_load(&r.done) ? 0 : idle + 1;
        for (int i = 0; i < k; i++) {
            ssize_t m = recv(rx[ev[i].data.u32], buf, sizeof buf, 0);
            got += m > 0 ? m : 0;
        }
    }
    double cpu = recv_floor_thread_cpu_s() - cpu0; /* the quiet waits cost next to nothing */
    pthread_join(th, NULL);
    if (got == r.sent_bytes && r.sent_packets > 0)
        us = cpu / (double)r.sent_packets * 1e6;
    else
        fprintf(stderr, "recv_floor: received %ld of %ld bytes\n", got, r.sent_bytes);
out:
    for (int i = 0; tx && rx && i < n; i++) {
        if (tx[i] >= 0)
            close(tx[i]);
        if (rx[i] >= 0)
            close(rx[i]);
    }
    if (ep >= 0)
        close(ep);
    free(tx);
    free(rx);
    return us;
}

#endif
