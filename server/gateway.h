/* gateway: a trusted backend's session that declares RTP streams, each an
 * avatar speaking (PROTOCOL.md, "Gateways and RTP"; issue 20).
 *
 * A virtual world's voice server (an SFU, Janus, GStreamer) already has its
 * users' Opus; it forwards it as RTP (rtp_ingest.h) and says, on a WebSocket
 * session with role `gateway`, whose voice each stream is. Each declared
 * stream owns an avd_session of its own with no socket (`vs`): a member of
 * the room, a speaker with a worker key and an avatar, exactly what a
 * speaking WebSocket session is to the room, the workers and the results
 * (joined/left/speaking, events, keywords, reloads), so none of that code
 * knows RTP. What vs would be sent (an error about its audio) goes to its
 * gateway (session.c, avd_session_queue). The gateway itself is a listener
 * of its room: it gets the room's events to forward. Its streams end when it
 * undeclares them or closes.
 *
 * Owned by the loop thread, as sessions are.
 */
#ifndef AVD_GATEWAY_H
#define AVD_GATEWAY_H

#include <stdint.h>
#include <sys/socket.h>

#include "av_proto_msg.h"
#include "rtp_jitter.h"
#include "session.h"

typedef struct avd_rtp_stream avd_rtp_stream;

struct avd_rtp_stream {
    avd_rtp_stream *hnext;              /* rtp_ingest's table by (source, SSRC) */
    avd_rtp_stream *prev, *next;        /* rtp_ingest's list, for its timer */
    avd_rtp_stream *gnext;              /* the gateway's streams */
    avd_session *gateway;
    avd_session vs;                     /* the avatar's session: no socket */
    uint32_t ssrc;
    uint8_t payload_type;
    struct sockaddr_storage source;
    socklen_t source_len;
    avd_jitter jitter;
    avd_rtp_clock clock;
    int in_spurt;                       /* packets since the last end of talk */
    uint64_t last_packet_mono_us;       /* avd_mono_us of the last packet taken */
    uint32_t last_seq;                  /* extended: the audio_seq of its events */
};

/* A declare, an undeclare, or a style/gesture naming a stream (has_ssrc),
 * from session s (any role: a non-gateway is told bad_stream). */
void avd_gateway_message(avd_session *s, const avp_msg *m);
/* The gateway session s is closing: its streams' avatars leave. */
void avd_gateway_closed(avd_session *s);
/* One packet of a declared stream (rtp_ingest.c), its arrival on the
 * server clock (now) and the monotonic one (mono). */
void avd_gateway_packet(avd_rtp_stream *st, const avd_rtp_packet *p, uint64_t now,
                        uint64_t mono);
/* Every 20 ms (rtp_ingest.c): holes held too long given up, a talk spurt
 * whose packets stopped ended. */
void avd_gateway_tick(avd_rtp_stream *st, uint64_t now, uint64_t mono);

#endif
