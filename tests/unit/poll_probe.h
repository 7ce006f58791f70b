/* poll_probe.h: a uv_poll_t on one end of a non-blocking socketpair, for
 * the tests of server/net/poll_modify.c and write_first.c (which watch
 * real sockets with real epoll). The probe's socket is owned by the seam
 * (socket_events.h), as the daemon's WebSocket sockets are. */
#ifndef POLL_PROBE_H
#define POLL_PROBE_H

#include "av_test.h"
#include "socket_events.h"

#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <uv.h>

/* *fd is watched by h (h->data = data), *peer is the other end. */
static inline void poll_probe_open(uv_loop_t *loop, uv_poll_t *h, void *data, int *fd, int *peer)
{
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK, 0, sv) != 0) {
        perror("socketpair");
        exit(1);
    }
    *fd = sv[0];
    *peer = sv[1];
    CHECK(uv_poll_init(loop, h, *fd) == 0, "uv_poll_init");
    h->data = data;
    avd_sockev_own(data);
}

#endif
