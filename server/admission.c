/* admission: limits from accept on, and refusals in plain HTTP (see admission.h). */
#include "admission.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"

#include "av_proto.h"

#include <arpa/inet.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

_Static_assert(AVD_REFUSE_KINDS <= AVD_REFUSAL_KINDS_MAX, "metrics.h: room for every refusal");

/* An accepted socket's standing, by fd: noted at accept, read at its request. */
#define FD_OVER_RATE 1u
/* Past these, a socket is answered at accept and closed without a request. */
#define FLOOD_RATE_FACTOR 4
#define HTTP_HEADROOM 64 /* plain HTTP (/metrics, /healthz) still answers when full */

/* ==== Counting and logging ==== */

/* One info line per reason per second at most; the ones held back are
 * counted into the next line, so a flood costs the log one line a second. */
static void note_refusal(avd_admission *adm, avd_refusal r, const char *peer, const char *detail)
{
    atomic_fetch_add(&avd_stats.connections_refused, 1);
    atomic_fetch_add(&avd_stats.refused_by[r], 1);
    uint64_t second = avd_mono_us() / 1000000u;
    if (adm->log_second[r] == second && adm->log_second[r]) {
        adm->held_back[r]++;
        return;
    }
    unsigned held = adm->held_back[r];
    adm->log_second[r] = second;
    adm->held_back[r] = 0;
    if (held)
        avd_info("refused a connection from %s: %s: %s (and %u more for this reason in the "
                 "second before)", peer, avd_refusal_name(r), detail, held);
    else
        avd_info("refused a connection from %s: %s: %s", peer, avd_refusal_name(r), detail);
}

void avd_admission_socket(avd_admission *adm, int delta)
{
    adm->sockets += delta;
    atomic_store(&avd_stats.sockets, adm->sockets);
}

static void set_fd_state(avd_admission *adm, int fd, unsigned char state)
{
    if (fd < 0)
        return;
    if (fd >= adm->nfd_state) {
        int n = adm->nfd_state ? adm->nfd_state : 256;
        while (n <= fd)
            n *= 2;
        unsigned char *a = realloc(adm->fd_state, (size_t)n);
        if (!a)
            return;
        memset(a + adm->nfd_state, 0, (size_t)(n - adm->nfd_state));
        adm->fd_state = a;
        adm->nfd_state = n;
    }
    adm->fd_state[fd] = state;
}

static unsigned fd_state(const avd_admission *adm, int fd)
{
    return fd >= 0 && fd < adm->nfd_state ? adm->fd_state[fd] : 0;
}

/* ==== Answers ==== */

static int body_text(char *out, size_t cap, avd_refusal r, const char *detail)
{
    return snprintf(out, cap, "%s: %s\n", avd_refusal_name(r), detail);
}

/* A complete HTTP/1.1 answer on a socket lws has not read from yet (the
 * flood path): one non-blocking send, then lws closes the socket. */
static void answer_raw(int fd, avd_refusal r, const char *detail)
{
    char body[256], msg[512];
    int blen = body_text(body, sizeof body, r, detail);
    int n = snprintf(msg, sizeof msg, "HTTP/1.1 %u %s\r\nContent-Type: text/plain; charset=utf-8\r\n"
                     "Content-Length: %d\r\nRetry-After: 1\r\nConnection: close\r\n\r\n%s",
                     avd_refusal_status(r), r == AVD_REFUSE_RATE ? "Too Many Requests"
                                                              : "Service Unavailable",
                     blen, body);
    if (n > 0 && (size_t)n < sizeof msg && send(fd, msg, (size_t)n, MSG_DONTWAIT | MSG_NOSIGNAL) < 0)
        return; /* a peer that is gone or a full socket: the close says enough */
}

/* The refusal as an HTTP response on wsi (headers and body in one write). */
static int answer(struct lws *wsi, avd_refusal r, const char *detail)
{
    unsigned char buf[LWS_PRE + 1024], *start = buf + LWS_PRE, *p = start,
                  *end = buf + sizeof buf - 1;
    char body[384];
    int blen = body_text(body, sizeof body, r, detail);
    if (lws_add_http_header_status(wsi, avd_refusal_status(r), &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CONTENT_TYPE,
                                     (const unsigned char *)"text/plain; charset=utf-8", 25, &p, end) ||
        lws_add_http_header_content_length(wsi, (lws_filepos_t)blen, &p, end) ||
        (avd_refusal_retry(r) &&
         lws_add_http_header_by_name(wsi, (const unsigned char *)"retry-after:",
                                     (const unsigned char *)"1", 1, &p, end)) ||
        lws_add_http_header_by_name(wsi, (const unsigned char *)"x-avatar-refusal:",
                                    (const unsigned char *)avd_refusal_name(r),
                                    (int)strlen(avd_refusal_name(r)), &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_CONNECTION, (const unsigned char *)"close",
                                     5, &p, end) ||
        lws_finalize_http_header(wsi, &p, end) || end - p < blen)
        return -1;
    memcpy(p, body, (size_t)blen);
    p += blen;
    lws_write(wsi, start, (size_t)(p - start), LWS_WRITE_HTTP);
    return -1; /* lws flushes what it could not write yet, then closes */
}

static void peer_of(struct lws *wsi, char *ip, size_t cap)
{
    if (!lws_get_peer_simple(wsi, ip, cap))
        snprintf(ip, cap, "?");
}

static int refuse(struct lws *wsi, avd_admission *adm, avd_refusal r, const char *detail)
{
    char ip[64];
    peer_of(wsi, ip, sizeof ip);
    note_refusal(adm, r, ip, detail);
    return answer(wsi, r, detail);
}

/* ==== The checks ==== */

/* A fixed table hashed by address: one slot per address per second. Two
 * addresses sharing a slot share its budget; with 256 slots that is rare,
 * and it errs on the side of refusing, never of letting a flood through.
 * Returns how many connections the address has made in this second
 * (monotonic), this one included (limits.connections_per_ip). */
static uint32_t rate_ip(avd_admission *adm, const char *ip)
{
    uint32_t h = 2166136261u;
    for (const char *p = ip; *p; p++)
        h = (h ^ (uint8_t)*p) * 16777619u;
    uint64_t second = avd_mono_us() / 1000000u;
    __typeof__(adm->ip_rate[0]) *slot = &adm->ip_rate[h % 256];
    if (slot->second != second || strcmp(slot->ip, ip) != 0) {
        slot->second = second;
        slot->count = 0;
        snprintf(slot->ip, sizeof slot->ip, "%s", ip);
    }
    return ++slot->count;
}


static void address_text(const struct sockaddr_storage *sa, char *ip, size_t cap)
{
    snprintf(ip, cap, "?");
    if (sa->ss_family == AF_INET)
        inet_ntop(AF_INET, &((const struct sockaddr_in *)sa)->sin_addr, ip, (socklen_t)cap);
    else if (sa->ss_family == AF_INET6)
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)sa)->sin6_addr, ip, (socklen_t)cap);
}

int avd_admission_accept(avd_admission *adm, const struct lws_filter_network_conn_args *a)
{
    char ip[64] = "?";
    if (a)
        address_text(&a->cli_addr, ip, sizeof ip);
    int fd = a ? (int)a->accept_fd : -1;
    uint32_t n = rate_ip(adm, ip);
    uint32_t limit = (uint32_t)adm->cfg->connections_per_ip;
    char detail[160];
    if (n > limit * FLOOD_RATE_FACTOR) {
        snprintf(detail, sizeof detail, "over %u new connections a second from this address "
                 "(limits.connections_per_ip)", limit);
        note_refusal(adm, AVD_REFUSE_RATE, ip, detail);
        answer_raw(fd, AVD_REFUSE_RATE, detail);
        return 1;
    }
    if (adm->sockets >= 2L * adm->cfg->max_connections + HTTP_HEADROOM) {
        snprintf(detail, sizeof detail, "the server holds its %d connections "
                 "(limits.max_connections)", adm->cfg->max_connections);
        note_refusal(adm, AVD_REFUSE_FULL, ip, detail);
        answer_raw(fd, AVD_REFUSE_FULL, detail);
        return 1;
    }
    set_fd_state(adm, fd, n > limit ? FD_OVER_RATE : 0);
    return 0;
}

/* The first of our protocols the client offers must be avatar.v1 (lws
 * would pick whichever comes first, and a socket on the HTTP protocol
 * would then sit outside every limit). */
static int offers_avatar_v1(struct lws *wsi)
{
    char list[512];
    if (lws_hdr_copy(wsi, list, sizeof list, WSI_TOKEN_PROTOCOL) <= 0)
        return 0;
    for (char *save = NULL, *t = strtok_r(list, ", \t", &save); t; t = strtok_r(NULL, ", \t", &save)) {
        if (strcmp(t, AVP_SUBPROTOCOL) == 0)
            return 1;
        if (strcmp(t, "http") == 0 || strcmp(t, "avatar-http") == 0)
            return 0;
    }
    return 0;
}

static int origin_allowed(const avd_config *cfg, struct lws *wsi, char *origin, size_t cap)
{
    origin[0] = '\0';
    if (!cfg->norigins || lws_hdr_total_length(wsi, WSI_TOKEN_ORIGIN) <= 0)
        return 1; /* not a browser: no Origin to check */
    if (lws_hdr_copy(wsi, origin, (int)cap, WSI_TOKEN_ORIGIN) < 0)
        return 0;
    for (int i = 0; i < cfg->norigins; i++)
        if (strcmp(origin, cfg->origins[i]) == 0)
            return 1;
    return 0;
}

/* Refusals common to WebSockets and plain HTTP: stopping, rate, full.
 * `room` is how many sockets past max_connections this kind may use. */
static int common_checks(struct lws *wsi, avd_admission *adm, long room)
{
    char detail[160];
    if (adm->stopping)
        return refuse(wsi, adm, AVD_REFUSE_STOPPING, "the server is stopping");
    if (fd_state(adm, (int)lws_get_socket_fd(wsi)) & FD_OVER_RATE) {
        snprintf(detail, sizeof detail, "over %d new connections a second from this address "
                 "(limits.connections_per_ip)", adm->cfg->connections_per_ip);
        return refuse(wsi, adm, AVD_REFUSE_RATE, detail);
    }
    /* this socket is one of adm.sockets already */
    if (adm->sockets > (long)adm->cfg->max_connections + room) {
        snprintf(detail, sizeof detail, "the server holds its %d connections "
                 "(limits.max_connections)", adm->cfg->max_connections);
        return refuse(wsi, adm, AVD_REFUSE_FULL, detail);
    }
    return 0;
}

int avd_admission_upgrade(avd_admission *adm, struct lws *wsi)
{
    char detail[400], origin[256];
    if (!offers_avatar_v1(wsi)) {
        snprintf(detail, sizeof detail, "offer the subprotocol %s (Sec-WebSocket-Protocol: %s)",
                 AVP_SUBPROTOCOL, AVP_SUBPROTOCOL);
        return refuse(wsi, adm, AVD_REFUSE_SUBPROTOCOL, detail);
    }
    if (!origin_allowed(adm->cfg, wsi, origin, sizeof origin)) {
        snprintf(detail, sizeof detail, "origin '%.200s' is not in allowed_origins", origin);
        return refuse(wsi, adm, AVD_REFUSE_ORIGIN, detail);
    }
    return common_checks(wsi, adm, 0);
}

int avd_admission_http(avd_admission *adm, struct lws *wsi)
{
    return common_checks(wsi, adm, HTTP_HEADROOM) ? 1 : 0;
}
