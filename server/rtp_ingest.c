/* rtp_ingest: UDP sockets, recvmmsg batches, the stream table (see rtp_ingest.h). */
#include "rtp_ingest.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"
#include "rtp_packet.h"

#include "av_proto_msg.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define BATCH 64                 /* datagrams per recvmmsg */
#define BATCHES_PER_WAKE 8       /* then the loop's other work gets its turn */
#define DATAGRAM_MAX 1500        /* an Opus RTP packet fits an Ethernet frame */
#define TABLE_BUCKETS 4096
#define TICK_MS 20
#define RCVBUF_BYTES (4 << 20)   /* a burst from 2,500 streams while the loop is busy */

typedef struct rtp_socket {
    uv_poll_t poll;
    int fd;
    char name[AVP_SOURCE_MAX + 1];
    struct avd_rtp_ingest *in;
} rtp_socket;

struct avd_rtp_ingest {
    int nsocks;
    rtp_socket socks[AVD_RTP_LISTEN_MAX];
    uv_timer_t timer;
    int stopped;
    avd_rtp_source *table[TABLE_BUCKETS];
    avd_rtp_source *all;         /* every stream, for the timer */
    /* one batch's buffers, reused (loop thread only) */
    struct mmsghdr msgs[BATCH];
    struct iovec iov[BATCH];
    struct sockaddr_storage from[BATCH];
    uint8_t buf[BATCH][DATAGRAM_MAX];
};

/* ==== The stream table ==== */

static uint16_t addr_port(const struct sockaddr_storage *a)
{
    return a->ss_family == AF_INET6 ? ((const struct sockaddr_in6 *)a)->sin6_port
                                    : ((const struct sockaddr_in *)a)->sin_port;
}

static int same_addr(const struct sockaddr_storage *a, const struct sockaddr_storage *b)
{
    if (a->ss_family != b->ss_family || addr_port(a) != addr_port(b))
        return 0;
    if (a->ss_family == AF_INET)
        return ((const struct sockaddr_in *)a)->sin_addr.s_addr ==
               ((const struct sockaddr_in *)b)->sin_addr.s_addr;
    return memcmp(&((const struct sockaddr_in6 *)a)->sin6_addr,
                  &((const struct sockaddr_in6 *)b)->sin6_addr, 16) == 0;
}

static unsigned bucket(uint32_t ssrc, const struct sockaddr_storage *a)
{
    return (ssrc * 2654435761u ^ addr_port(a)) % TABLE_BUCKETS;
}

static avd_rtp_source *lookup(avd_rtp_ingest *in, uint32_t ssrc, const struct sockaddr_storage *from)
{
    for (avd_rtp_source *st = in->table[bucket(ssrc, from)]; st; st = st->hnext)
        if (st->ssrc == ssrc && same_addr(&st->source, from))
            return st;
    return NULL;
}

int avd_rtp_ingest_add(avd_rtp_ingest *in, avd_rtp_source *st)
{
    if (!in || lookup(in, st->ssrc, &st->source))
        return -1;
    avd_rtp_source **b = &in->table[bucket(st->ssrc, &st->source)];
    st->hnext = *b;
    *b = st;
    st->prev = NULL;
    st->next = in->all;
    if (in->all)
        in->all->prev = st;
    in->all = st;
    return 0;
}

void avd_rtp_ingest_remove(avd_rtp_ingest *in, avd_rtp_source *st)
{
    if (!in)
        return;
    for (avd_rtp_source **p = &in->table[bucket(st->ssrc, &st->source)]; *p; p = &(*p)->hnext)
        if (*p == st) {
            *p = st->hnext;
            if (st->prev)
                st->prev->next = st->next;
            else
                in->all = st->next;
            if (st->next)
                st->next->prev = st->prev;
            st->hnext = st->prev = st->next = NULL;
            return;
        }
}

/* ==== Receiving ==== */

static void on_datagram(avd_rtp_ingest *in, const uint8_t *buf, size_t len,
                        const struct sockaddr_storage *from, uint64_t now, uint64_t mono)
{
    atomic_fetch_add(&avd_stats.rtp_packets, 1);
    avd_rtp_packet p;
    char why[160];
    if (avd_rtp_parse(buf, len, &p, why, sizeof why) != 0) {
        atomic_fetch_add(&avd_stats.rtp_malformed, 1);
        avd_debug("rtp: dropped: %s", why);
        return;
    }
    avd_rtp_source *st = lookup(in, p.ssrc, from);
    if (!st) {
        atomic_fetch_add(&avd_stats.rtp_undeclared, 1);
        return;
    }
    if (p.payload_type != st->payload_type) {
        atomic_fetch_add(&avd_stats.rtp_wrong_payload_type, 1);
        return;
    }
    st->packet(st, &p, now, mono);
}

/* One recvmmsg batch; how many datagrams it brought (0: none waiting). */
static int read_batch(avd_rtp_ingest *in, int fd)
{
    for (int i = 0; i < BATCH; i++) {
        in->iov[i] = (struct iovec){.iov_base = in->buf[i], .iov_len = DATAGRAM_MAX};
        in->msgs[i].msg_hdr = (struct msghdr){.msg_name = &in->from[i],
                                              .msg_namelen = sizeof in->from[i],
                                              .msg_iov = &in->iov[i], .msg_iovlen = 1};
    }
    int n = recvmmsg(fd, in->msgs, BATCH, MSG_DONTWAIT, NULL);
    if (n <= 0)
        return 0;
    uint64_t now = avd_now_us(), mono = avd_mono_us();
    for (int i = 0; i < n; i++) {
        if (in->msgs[i].msg_hdr.msg_flags & MSG_TRUNC) {
            atomic_fetch_add(&avd_stats.rtp_malformed, 1);
            continue;
        }
        on_datagram(in, in->buf[i], in->msgs[i].msg_len, &in->from[i], now, mono);
    }
    atomic_fetch_add(&avd_stats.rtp_batches, 1);
    return n;
}

static void on_readable(uv_poll_t *h, int status, int events)
{
    rtp_socket *s = h->data;
    if (status < 0 || !(events & UV_READABLE))
        return;
    for (int b = 0; b < BATCHES_PER_WAKE && read_batch(s->in, s->fd) == BATCH; b++)
        ;
}

static void on_tick(uv_timer_t *t)
{
    avd_rtp_ingest *in = t->data;
    uint64_t now = avd_now_us(), mono = avd_mono_us();
    for (avd_rtp_source *st = in->all, *next; st; st = next) {
        next = st->next;
        st->tick(st, now, mono);
    }
}

/* ==== Sockets ==== */

static int open_socket(const char *spec, av_error *err)
{
    char host[AVP_SOURCE_MAX + 1];
    unsigned port;
    struct sockaddr_storage a = {0};
    socklen_t alen;
    if (avp_source_split(spec, host, sizeof host, &port) != 0)
        return av_error_set(err, "rtp.listen: '%s' is not HOST:PORT ([IPv6]:PORT), port 1 to "
                            "65535", spec);
    struct sockaddr_in *v4 = (struct sockaddr_in *)&a;
    struct sockaddr_in6 *v6 = (struct sockaddr_in6 *)&a;
    if (inet_pton(AF_INET, host, &v4->sin_addr) == 1) {
        v4->sin_family = AF_INET;
        v4->sin_port = htons((uint16_t)port);
        alen = sizeof *v4;
    } else if (inet_pton(AF_INET6, host, &v6->sin6_addr) == 1) {
        v6->sin6_family = AF_INET6;
        v6->sin6_port = htons((uint16_t)port);
        alen = sizeof *v6;
    } else {
        return av_error_set(err, "rtp.listen: '%s': '%s' is not an IP address", spec, host);
    }
    int fd = socket(a.ss_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0)
        return av_error_set(err, "rtp.listen: '%s': socket: %s", spec, strerror(errno));
    int rcvbuf = RCVBUF_BYTES;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf); /* capped by rmem_max */
    if (bind(fd, (struct sockaddr *)&a, alen) != 0) {
        int e = errno;
        close(fd);
        return av_error_set(err, "rtp.listen: cannot bind %s: %s", spec, strerror(e));
    }
    return fd;
}

int avd_rtp_ingest_start(uv_loop_t *loop, const avd_config *cfg, avd_rtp_ingest **out,
                         av_error *err)
{
    *out = NULL;
    if (!cfg->nrtp_listen)
        return 0;
    avd_rtp_ingest *in = calloc(1, sizeof *in);
    if (!in)
        return av_error_set(err, "rtp: out of memory");
    for (int i = 0; i < cfg->nrtp_listen && i < AVD_RTP_LISTEN_MAX; i++) {
        int fd = open_socket(cfg->rtp_listen[i], err);
        if (fd < 0) {
            for (int k = 0; k < in->nsocks; k++)
                close(in->socks[k].fd);
            free(in);
            return -1;
        }
        rtp_socket *s = &in->socks[in->nsocks++];
        s->fd = fd;
        s->in = in;
        snprintf(s->name, sizeof s->name, "%s", cfg->rtp_listen[i]);
    }
    for (int i = 0; i < in->nsocks; i++) {
        rtp_socket *s = &in->socks[i];
        /* foreign to the socket seam (socket_events.h: never registered as
         * owned): read-only, started once, so its event mask never changes */
        uv_poll_init(loop, &s->poll, s->fd);
        s->poll.data = s;
        uv_poll_start(&s->poll, UV_READABLE, on_readable);
        avd_info("rtp: listening on udp %s", s->name);
    }
    uv_timer_init(loop, &in->timer);
    in->timer.data = in;
    uv_timer_start(&in->timer, on_tick, TICK_MS, TICK_MS);
    *out = in;
    return 0;
}

static void close_cb(uv_handle_t *h) { (void)h; }

void avd_rtp_ingest_stop(avd_rtp_ingest *in)
{
    if (!in || in->stopped)
        return;
    in->stopped = 1;
    for (int i = 0; i < in->nsocks; i++) {
        uv_poll_stop(&in->socks[i].poll);
        uv_close((uv_handle_t *)&in->socks[i].poll, close_cb);
    }
    uv_timer_stop(&in->timer);
    uv_close((uv_handle_t *)&in->timer, close_cb);
}

void avd_rtp_ingest_free(avd_rtp_ingest *in)
{
    if (!in)
        return;
    for (int i = 0; i < in->nsocks; i++)
        close(in->socks[i].fd);
    free(in);
}
