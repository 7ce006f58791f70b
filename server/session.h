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

/* avd_session is opaque: its room sees it as a member (member.h), its host
 * through the calls below. */

/* The size lws allocates per avatar.v1 session (per_session_data_size). */
size_t avd_session_size(void);
/* Its room (NULL before its hello and after it closed), its avatar (a
 * speaker's), its speaker on a worker (NULL: not speaking). */
avd_room *avd_session_room(const avd_session *s);
avd_avatar *avd_session_avatar(const avd_session *s);
avd_speaker *avd_session_speaker(const avd_session *s);
/* In a room as a listener (what avatar_listeners counts). */
int avd_session_listening(const avd_session *s);
/* Where the host keeps it in its list of open sessions. */
int avd_session_slot(const avd_session *s);
void avd_session_set_slot(avd_session *s, int slot);
/* Its host, its id (logs and errors), its role (after its hello). */
avd_host *avd_session_host(const avd_session *s);
const char *avd_session_id(const avd_session *s);
avp_role avd_session_role(const avd_session *s);
/* The error sent next answers the request `id` (NULL: none). */
void avd_session_answering(avd_session *s, const char *id);
/* Something arrived for it (its idle timeout starts again), at mono (avd_mono_us). */
void avd_session_touch(avd_session *s, uint64_t mono);
/* A style or gesture from it (or for it, from its gateway), answered as its own. */
void avd_session_input(avd_session *s, const avp_msg *m);

/* ==== Gateways' streams (gateway.h, issue 20) ==== */

/* A gateway's declared streams (gateway.c's list; the session only keeps it). */
struct avd_rtp_stream **avd_session_streams(avd_session *s);
/* A declared stream's avatar: a session with no socket that speaks as
 * `avatar` in the gateway g's room, exactly what a speaking WebSocket
 * session is to the room, the workers and the results. What it would be
 * sent (an error about its audio, "stream ID: ..."; events do not go to a
 * speaker) goes to g. id names it. NULL with err filled. */
avd_session *avd_session_open_stream(avd_session *g, const char *avatar, const char *id,
                                     av_error *err);
/* Its avatar leaves the room; it is freed. */
void avd_session_close_stream(avd_session *vs);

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
