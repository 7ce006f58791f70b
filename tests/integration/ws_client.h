/* ws_client: real WebSocket clients for the integration tests, on
 * libwebsockets' client side with its own poll loop.
 *
 * Several clients share one context (wsc_world); a test queues messages with
 * wsc_send_*, then services the world until a condition holds or a deadline
 * passes (wsc_wait), so every wait is bounded. Received messages are kept in
 * order per client; the close code the server sent is recorded.
 */
#ifndef WS_CLIENT_H
#define WS_CLIENT_H

#include <libwebsockets.h>
#include "av_proto.h"
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define WSC_MAX_MSGS 100000
#define WSC_PING 2 /* wsc_send's `binary`: a WebSocket PING control frame */

typedef struct wsc_msg {
    int binary;
    size_t len;
    unsigned char *data; /* NUL-terminated for convenience */
    double at;           /* when it arrived (wsc_now) */
} wsc_msg;

typedef struct wsc_out {
    struct wsc_out *next;
    int binary;
    size_t len;
    unsigned char buf[];
} wsc_out;

typedef struct wsc_client {
    struct lws *wsi;
    int connected, closed, failed;
    int close_code;
    char close_reason[128];
    wsc_msg *msgs;
    int nmsgs, capmsgs;
    unsigned char *rx;
    size_t rx_len, rx_cap;
    wsc_out *out_head, *out_tail;
    int paused;             /* a slow client: stops reading */
} wsc_client;

typedef struct wsc_world {
    struct lws_context *ctx;
    int port;
    int tls;                     /* wss:// (self-signed certificates accepted) */
    const char *origin;          /* Origin header to send, NULL: none (not a browser) */
    lws_sorted_usec_list_t tick; /* wakes lws_service() so waits stay bounded */
} wsc_world;

static inline double wsc_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static inline void wsc_keep(wsc_client *c, int binary, const unsigned char *p, size_t n)
{
    if (c->nmsgs == c->capmsgs) {
        if (c->capmsgs >= WSC_MAX_MSGS)
            return;
        c->capmsgs = c->capmsgs ? c->capmsgs * 2 : 64;
        c->msgs = realloc(c->msgs, (size_t)c->capmsgs * sizeof *c->msgs);
    }
    wsc_msg *m = &c->msgs[c->nmsgs++];
    m->binary = binary;
    m->len = n;
    m->at = wsc_now();
    m->data = malloc(n + 1);
    memcpy(m->data, p, n);
    m->data[n] = '\0';
}

static inline int wsc_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                        size_t len)
{
    wsc_client *c = user;
    switch (reason) {
    case LWS_CALLBACK_CLIENT_ESTABLISHED:
        c->connected = 1;
        if (c->out_head)
            lws_callback_on_writable(wsi);
        break;
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        c->failed = 1;
        c->closed = 1;
        c->wsi = NULL;
        break;
    case LWS_CALLBACK_CLIENT_RECEIVE:
        if (lws_is_first_fragment(wsi))
            c->rx_len = 0;
        if (c->rx_len + len > c->rx_cap) {
            c->rx_cap = (c->rx_len + len) * 2;
            c->rx = realloc(c->rx, c->rx_cap);
        }
        memcpy(c->rx + c->rx_len, in, len);
        c->rx_len += len;
        if (lws_is_final_fragment(wsi) && !lws_remaining_packet_payload(wsi))
            wsc_keep(c, lws_frame_is_binary(wsi), c->rx, c->rx_len);
        break;
    case LWS_CALLBACK_WS_PEER_INITIATED_CLOSE:
        if (getenv("WSC_DEBUG")) fprintf(stderr, "peer close len %zu\n", len);
        if (len >= 2) {
            const unsigned char *p = in;
            c->close_code = p[0] << 8 | p[1];
            snprintf(c->close_reason, sizeof c->close_reason, "%.*s", (int)(len - 2),
                     (const char *)p + 2);
        }
        break;
    case LWS_CALLBACK_CLIENT_WRITEABLE:
        if (c->out_head) {
            wsc_out *o = c->out_head;
            if (lws_write(wsi, o->buf + LWS_PRE, o->len,
                          o->binary == WSC_PING ? LWS_WRITE_PING
                          : o->binary ? LWS_WRITE_BINARY : LWS_WRITE_TEXT) < (int)o->len)
                return -1;
            c->out_head = o->next;
            if (!c->out_head)
                c->out_tail = NULL;
            free(o);
            if (c->out_head)
                lws_callback_on_writable(wsi);
        }
        break;
    case LWS_CALLBACK_CLIENT_CLOSED:
        if (getenv("WSC_DEBUG")) fprintf(stderr, "client closed\n");
        c->closed = 1;
        c->wsi = NULL;
        break;
    default:
        break;
    }
    return 0;
}

static struct lws_protocols wsc_protocols[] = {
    {"avatar.v1", wsc_callback, 0, 1 << 16, 0, NULL, 0}, {NULL, NULL, 0, 0, 0, NULL, 0}};

static inline int wsc_world_init_tls(wsc_world *w, int port, int tls)
{
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.port = CONTEXT_PORT_NO_LISTEN;
    info.options = tls ? LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT : 0;
    info.protocols = wsc_protocols;
    lws_set_log_level(0, NULL);
    memset(w, 0, sizeof *w);
    w->ctx = lws_create_context(&info);
    w->port = port;
    w->tls = tls;
    return w->ctx ? 0 : -1;
}

static inline int wsc_world_init(wsc_world *w, int port) { return wsc_world_init_tls(w, port, 0); }

static inline void wsc_world_free(wsc_world *w)
{
    lws_sul_cancel(&w->tick);
    lws_context_destroy(w->ctx);
}

static inline int wsc_connect(wsc_world *w, wsc_client *c, const char *protocol)
{
    memset(c, 0, sizeof *c);
    struct lws_client_connect_info ci;
    memset(&ci, 0, sizeof ci);
    ci.context = w->ctx;
    ci.address = "127.0.0.1";
    ci.port = w->port;
    ci.path = "/";
    ci.host = "127.0.0.1";
    ci.origin = w->origin;
    ci.protocol = protocol ? protocol : "avatar.v1";
    ci.local_protocol_name = "avatar.v1";
    ci.userdata = c;
    ci.pwsi = &c->wsi;
    if (w->tls)
        ci.ssl_connection = LCCSCF_USE_SSL | LCCSCF_ALLOW_SELFSIGNED |
                            LCCSCF_SKIP_SERVER_CERT_HOSTNAME_CHECK;
    return lws_client_connect_via_info(&ci) ? 0 : -1;
}

static inline void wsc_send(wsc_client *c, const void *data, size_t len, int binary)
{
    wsc_out *o = malloc(sizeof *o + LWS_PRE + len);
    o->next = NULL;
    o->binary = binary;
    o->len = len;
    memcpy(o->buf + LWS_PRE, data, len);
    if (c->out_tail)
        c->out_tail->next = o;
    else
        c->out_head = o;
    c->out_tail = o;
    if (c->wsi && c->connected)
        lws_callback_on_writable(c->wsi);
}

static inline void wsc_send_text(wsc_client *c, const char *text) { wsc_send(c, text, strlen(text), 0); }

/* One audio frame (PROTOCOL.md 0x01): an Opus packet of `duration` 48 kHz
 * samples, its sequence number, END_OF_TALK when eot. */
static inline void wsc_send_audio(wsc_client *c, const uint8_t *opus, size_t len, uint32_t seq,
                                  int eot, uint16_t duration)
{
    avp_audio a = {.flags = eot ? AVP_AUDIO_END_OF_TALK : 0, .duration = duration, .seq = seq,
                   .opus = opus, .opus_len = len};
    uint8_t buf[AVP_AUDIO_HEADER + AVP_OPUS_MAX];
    avp_error e;
    size_t n = avp_audio_encode(&a, buf, sizeof buf, &e);
    if (n)
        wsc_send(c, buf, n, 1);
}

static void wsc_tick(lws_sorted_usec_list_t *sul) { (void)sul; }

/* Services the world until cond(ud) is true or `seconds` pass; returns 1 if
 * the condition held. lws_service() waits for the next event or timer, so a
 * 10 ms timer is armed each time round. */
static inline int wsc_wait(wsc_world *w, double seconds, int (*cond)(void *), void *ud)
{
    double end = wsc_now() + seconds;
    while (wsc_now() < end) {
        if (cond && cond(ud))
            return 1;
        lws_sul_schedule(w->ctx, 0, &w->tick, wsc_tick, 10 * LWS_US_PER_MS);
        lws_service(w->ctx, 0);
    }
    return cond ? cond(ud) : 1;
}

static inline void wsc_close(wsc_client *c)
{
    if (c->wsi)
        lws_set_timeout(c->wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
}

static inline void wsc_client_free(wsc_client *c)
{
    for (int i = 0; i < c->nmsgs; i++)
        free(c->msgs[i].data);
    free(c->msgs);
    free(c->rx);
    while (c->out_head) {
        wsc_out *o = c->out_head;
        c->out_head = o->next;
        free(o);
    }
}

/* The first text message containing `needle`, from index `from`; -1 if none. */
static inline int wsc_find(const wsc_client *c, int from, const char *needle)
{
    for (int i = from; i < c->nmsgs; i++)
        if (!c->msgs[i].binary && strstr((const char *)c->msgs[i].data, needle))
            return i;
    return -1;
}

#endif
