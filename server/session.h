/* session: one WebSocket client speaking avatar.v1 — its hello, its audio,
 * its bounded send queue — and the lws protocol callback that drives it.
 *
 * avd_session is the per-session struct lws allocates for the avatar.v1
 * protocol; it is owned by the loop thread. Its room reaches it only as a
 * member (member.h: queue, kick, listens), and it reaches the daemon only
 * through its host (host.h). Slow clients: every message to a client goes
 * through its send queue (send_queue.h); past `limits.send_queue_bytes` the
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
#include "send_queue.h"
#include "host.h"
#include "worker.h"

struct avd_session {
    avd_member member;            /* how its room reaches it (member.h) */
    struct lws *wsi;
    struct avd_host *host;       /* the daemon that holds it (host.h) */
    avd_session *map_next;        /* the server's speaker-key table */
    int all_index;                /* in the server's list of open sessions */
    avd_room *room;
    avp_role role;
    int hello_done;
    int counted_listener;         /* counted in avatar_listeners (taken back at close) */
    int telemetry;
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
    avd_send_queue q;             /* what waits to be written (send_queue.h) */
    uint64_t writable_asked_us;   /* a WRITEABLE callback is asked for since (avd_mono_us; 0: none) */
    int close_code;               /* close after the queue drains (0: open) */
    int close_sent;               /* our close frame is written */
    char close_reason[120];
};

#define AVD_PROTOCOL_RX_CHUNK 4096

int avd_session_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                         void *in, size_t len);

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
