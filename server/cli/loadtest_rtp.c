/* loadtest_rtp: queued RTP packets, sent with sendmmsg (see loadtest_rtp.h). */
#include "loadtest_rtp.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

int lt_rtp_open(lt_rtp *r, const char *target)
{
    memset(r, 0, sizeof *r);
    r->fd = -1;
    char host[64];
    const char *colon = strrchr(target, ':');
    int port = colon ? atoi(colon + 1) : 0;
    size_t n = colon ? (size_t)(colon - target) : 0;
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    if (!colon || n == 0 || n >= sizeof host || port <= 0 || port > 65535) {
        fprintf(stderr, "avatar loadtest: --rtp: '%s' is not IPv4:PORT\n", target);
        return -1;
    }
    memcpy(host, target, n);
    host[n] = 0;
    if (inet_pton(AF_INET, host, &to.sin_addr) != 1) {
        fprintf(stderr, "avatar loadtest: --rtp: '%s' is not an IPv4 address\n", host);
        return -1;
    }
    r->fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in me;
    socklen_t mlen = sizeof me;
    int sndbuf = 4 << 20;
    if (r->fd < 0 || connect(r->fd, (struct sockaddr *)&to, sizeof to) != 0 ||
        getsockname(r->fd, (struct sockaddr *)&me, &mlen) != 0) {
        fprintf(stderr, "avatar loadtest: --rtp %s: %s\n", target, strerror(errno));
        lt_rtp_close(r);
        return -1;
    }
    setsockopt(r->fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
    char ip[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &me.sin_addr, ip, sizeof ip);
    snprintf(r->source, sizeof r->source, "%s:%u", ip, ntohs(me.sin_port));
    return 0;
}

void lt_rtp_close(lt_rtp *r)
{
    if (r->fd >= 0)
        close(r->fd);
    r->fd = -1;
    free(r->q);
    r->q = NULL;
    r->n = r->cap = 0;
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24), p[1] = (uint8_t)(v >> 16), p[2] = (uint8_t)(v >> 8), p[3] = (uint8_t)v;
}

int lt_rtp_queue(lt_rtp *r, void *who, uint32_t ssrc, int pt, uint32_t seq, uint32_t ts,
                 int marker, const uint8_t *payload, size_t len)
{
    if (len > LT_RTP_PAYLOAD_MAX)
        return -1;
    if (r->n == r->cap) {
        int cap = r->cap ? 2 * r->cap : 256;
        lt_rtp_pkt *q = realloc(r->q, (size_t)cap * sizeof *q);
        if (!q)
            return -1;
        r->q = q;
        r->cap = cap;
    }
    lt_rtp_pkt *p = &r->q[r->n++];
    p->who = who;
    p->seq = seq;
    p->len = 12 + len;
    p->data[0] = 0x80;
    p->data[1] = (uint8_t)((marker ? 0x80 : 0) | (pt & 0x7f));
    p->data[2] = (uint8_t)(seq >> 8);
    p->data[3] = (uint8_t)seq;
    put32(p->data + 4, ts);
    put32(p->data + 8, ssrc);
    memcpy(p->data + 12, payload, len);
    return 0;
}

void lt_rtp_flush(lt_rtp *r, void (*sent)(void *who, uint32_t seq, void *ud), void *ud)
{
    struct mmsghdr msgs[LT_RTP_BATCH];
    struct iovec iov[LT_RTP_BATCH];
    int at = 0;
    while (at < r->n) {
        int k = r->n - at < LT_RTP_BATCH ? r->n - at : LT_RTP_BATCH;
        for (int i = 0; i < k; i++) {
            iov[i] = (struct iovec){.iov_base = r->q[at + i].data, .iov_len = r->q[at + i].len};
            msgs[i] = (struct mmsghdr){.msg_hdr = {.msg_iov = &iov[i], .msg_iovlen = 1}};
        }
        int got = sendmmsg(r->fd, msgs, (unsigned)k, 0);
        if (got <= 0) { /* the socket buffer is full (or the daemon refused): drop this tick's rest */
            r->failed += r->n - at;
            break;
        }
        for (int i = 0; i < got; i++)
            sent(r->q[at + i].who, r->q[at + i].seq, ud);
        r->sent += got;
        at += got;
    }
    r->n = 0;
}
