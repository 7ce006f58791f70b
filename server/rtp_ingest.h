/* rtp_ingest: the UDP listeners that take Opus over RTP from trusted
 * backends (issue 20; PROTOCOL.md, "Gateways and RTP").
 *
 * Off unless `rtp.listen` (or --rtp-listen) names addresses. Each socket is
 * watched with a uv_poll on the loop thread and read in batches with
 * recvmmsg (up to 64 datagrams a syscall, a few batches per wake-up so one
 * busy socket cannot starve the loop). Each datagram is parsed
 * (rtp_packet.h), looked up by (source address, SSRC) among the streams
 * gateways declared (gateway.h) — an SFU may send every stream from one
 * socket, so the SSRC, not the port, picks the stream, and the stream's
 * speaker, not the socket, picks the worker that decodes it — and handed to
 * its stream. Undeclared, malformed and wrong-payload-type packets are
 * dropped and counted (/metrics, avatar_rtp_*). A 20 ms timer gives up
 * holes held too long and ends talk spurts whose packets stopped.
 */
#ifndef AVD_RTP_INGEST_H
#define AVD_RTP_INGEST_H

#include "av_error.h"

struct avd_server;
struct avd_rtp_stream;

typedef struct avd_rtp_ingest avd_rtp_ingest;

#define AVD_RTP_LISTEN_MAX 8

/* Binds cfg's rtp.listen addresses on srv's loop; sets srv->rtp (NULL when
 * there are none). 0, or -1 with err naming the address. */
int avd_rtp_ingest_start(struct avd_server *srv, av_error *err);
/* Stops reading (shutdown); the streams stay until their gateways close. */
void avd_rtp_ingest_stop(avd_rtp_ingest *in);
/* Frees it (after the loop has run its close callbacks). */
void avd_rtp_ingest_free(avd_rtp_ingest *in);

/* A declared stream's packets are taken from now on: 0, or -1 when its
 * (source, SSRC) is another stream's already. */
int avd_rtp_ingest_add(avd_rtp_ingest *in, struct avd_rtp_stream *st);
/* No more (a stream never added is fine; in NULL too). */
void avd_rtp_ingest_remove(avd_rtp_ingest *in, struct avd_rtp_stream *st);

#endif
