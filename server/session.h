/* session: one WebSocket client speaking avatar.v1 — its hello, its audio,
 * its bounded send queue — and the lws protocol callback that drives it.
 *
 * avd_session is the per-session struct lws allocates for the avatar.v1
 * protocol; it is owned by the loop thread. Slow clients: every message to a
 * client goes through its send queue; past `limits.send_queue_bytes` the
 * queued gesture events are replaced by one snapshot of the room (only the
 * latest event per avatar matters), and a client that stays over the limit
 * for a second is disconnected with close code 4023 (slow_consumer). So a
 * slow client never holds up the loop or anyone else.
 */
#ifndef AVD_SESSION_H
#define AVD_SESSION_H

#include <libwebsockets.h>
#include <stdint.h>

#include "av_proto.h"
#include "av_proto_msg.h"
#include "room.h"
#include "worker.h"

typedef struct avd_out {
    struct avd_out *next;
    int binary;
    int is_events;            /* may be coalesced into a room snapshot, or merged */
    unsigned nmsgs;           /* text to a batch client: messages held (2+: a JSON array) */
    size_t len, cap;          /* cap: room for the message (events and batch text get slack) */
    size_t charged;           /* what it counts in the session's q_bytes (batch text: cap) */
    uint64_t queued_us;       /* when it was queued, avd_mono_us (merged events: the first) */
    unsigned char buf[];      /* LWS_PRE bytes of headroom, then the message */
} avd_out;

struct avd_session {
    struct lws *wsi;
    struct avd_server *srv;
    avd_session *prev, *next;     /* room members */
    avd_session *lprev, *lnext;   /* room listeners */
    avd_session *map_next;        /* the server's speaker-key table */
    int all_index;                /* in the server's list of open sessions */
    avd_room *room;
    int lane;                     /* listeners: the room's flush lane (room.h) */
    avp_role role;
    int hello_done;
    int counted_listener;         /* counted in avatar_listeners (taken back at close) */
    int telemetry;
    int batch_text;               /* hello.batch: waiting text goes out as one array */
    char id[24];
    avp_error_reply reply;        /* what an error sent now answers (while a request is handled) */
    /* speaking */
    avd_avatar *avatar;
    uint32_t key;                 /* worker speaker key, 0 if none */
    avd_speaker *speaker;
    uint64_t next_audio_us;       /* server time the next packet continues at */
    uint64_t opened_us;           /* for the hello timeout (avd_mono_us, as every timeout) */
    uint64_t last_rx_us;          /* for the idle timeout (avd_mono_us) */
    int64_t token_expires;        /* Unix seconds; the session ends then (0: no token) */
    int64_t audio_ahead_us;       /* audio received minus time elapsed (rate limit) */
    uint64_t audio_clock_us;      /* when audio_ahead_us was last brought up to date (mono) */
    uint64_t last_rate_error_us;
    /* receiving */
    unsigned char *rx;
    size_t rx_len, rx_cap;
    int rx_overflow;
    /* sending */
    avd_out *q_head, *q_tail;
    size_t q_bytes;
    uint64_t over_since_us;
    uint64_t writable_asked_us;   /* a WRITEABLE callback is asked for since (avd_mono_us; 0: none) */
    int close_code;               /* close after the queue drains (0: open) */
    int close_sent;               /* our close frame is written */
    char close_reason[120];
    /* gateways (gateway.h, issue 20) */
    struct avd_rtp_stream *streams; /* a gateway's declared streams */
    avd_session *gateway;         /* a stream's avatar session: whose gateway its messages go to */
};

#define AVD_PROTOCOL_RX_CHUNK 4096

int avd_session_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                         void *in, size_t len);

/* The audio rate limit (limits.audio_burst_ms): whether a packet of
 * duration (48 kHz samples) arriving at now (avd_mono_us) is taken; the
 * WebSocket path and RTP streams (gateway.c) both. */
int avd_session_within_rate(avd_session *s, uint16_t duration, uint64_t now);

/* Queues a message (copied) for the session. */
void avd_session_send(avd_session *s, const void *data, size_t len, int binary, int is_events);
/* Queues like avd_session_send but leaves the writing to a later
 * avd_session_kick (a room's lane turn): announcements to a big room then
 * go out with its next events frame, joined, instead of in a burst each. */
void avd_session_queue(avd_session *s, const void *data, size_t len, int binary, int is_events);
/* Asks for a WRITEABLE callback if anything is queued. */
void avd_session_kick(avd_session *s);
/* Sends an error message; fatal codes close the session after it (4000 + code). */
void avd_session_error(avd_session *s, avp_code code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Closes after what is queued has gone out. */
void avd_session_close(avd_session *s, int code, const char *reason);
int avd_session_listens(const avd_session *s);
/* Sends the room's welcome again (its library changed on a reload). */
void avd_session_welcome(avd_session *s);
/* Housekeeping: the hello and idle timeouts, token expiry. */
void avd_session_check_timeouts(avd_session *s, uint64_t now);

#endif
