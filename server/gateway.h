/* gateway: a trusted backend's session that declares RTP streams, each an
 * avatar speaking (PROTOCOL.md, "Gateways and RTP"; issue 20).
 *
 * A virtual world's voice server (an SFU, Janus, GStreamer) already has its
 * users' Opus; it forwards it as RTP (rtp_ingest.h) and says, on a WebSocket
 * session with role `gateway`, whose voice each stream is. Each declared
 * stream owns an avd_session of its own with no socket (`vs`,
 * avd_session_open_stream): a member of the room, a speaker with a worker
 * key and an avatar, exactly what a speaking WebSocket session is to the
 * room, the workers and the results (joined/left/speaking, events,
 * keywords, reloads), so none of that code knows RTP. What vs would be sent
 * (an error about its audio) goes to its gateway (session.c). The ingest
 * knows a stream only as the avd_rtp_source it embeds, and a session
 * reaches this file only through its host's gateway hooks (host.h), which
 * the server plugs in. The gateway itself is a listener
 * of its room: it gets the room's events to forward. Its streams end when it
 * undeclares them or closes.
 *
 * Owned by the loop thread, as sessions are.
 */
#ifndef AVD_GATEWAY_H
#define AVD_GATEWAY_H

#include "av_proto_msg.h"
#include "host.h"
#include "session.h"

/* A declared stream (gateway.c's own). */
typedef struct avd_rtp_stream avd_rtp_stream;

/* A declare, an undeclare, or a style/gesture naming a stream (has_ssrc),
 * from session s (any role: a non-gateway is told bad_stream). */
void avd_gateway_message(avd_host *h, avd_session *s, const avp_msg *m);
/* The gateway session s is closing: its streams' avatars leave. */
void avd_gateway_closed(avd_host *h, avd_session *s);

#endif
