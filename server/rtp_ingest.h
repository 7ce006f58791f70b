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
 * its stream. The ingest knows a stream only as an avd_rtp_source (the
 * gateway's stream embeds one, gateway.h): its key, and what to call with
 * its packets and ticks, so the ingest does not depend on gateways. Undeclared, malformed and wrong-payload-type packets are
 * dropped and counted (/metrics, avatar_rtp_*). A 20 ms timer gives up
 * holes held too long and ends talk spurts whose packets stopped.
 */
#ifndef AVD_RTP_INGEST_H
#define AVD_RTP_INGEST_H

#include <stdint.h>
#include <sys/socket.h>
#include <uv.h>

#include "av_error.h"
#include "config.h"
#include "rtp_packet.h"

typedef struct avd_rtp_ingest avd_rtp_ingest;
typedef struct avd_rtp_source avd_rtp_source;

/* A declared (source, SSRC) as the ingest keeps it; set the key and the
 * calls before avd_rtp_ingest_add. */
struct avd_rtp_source {
    avd_rtp_source *hnext;              /* the ingest's table by (source, SSRC) */
    avd_rtp_source *prev, *next;        /* the ingest's list, for its timer */
    uint32_t ssrc;
    uint8_t payload_type;               /* others are dropped and counted */
    struct sockaddr_storage source;
    socklen_t source_len;
    /* A packet of it, its arrival on the server clock (now) and the monotonic one (mono). */
    void (*packet)(avd_rtp_source *src, const avd_rtp_packet *p, uint64_t now, uint64_t mono);
    /* Every 20 ms. */
    void (*tick)(avd_rtp_source *src, uint64_t now, uint64_t mono);
};

#define AVD_RTP_LISTEN_MAX 8

/* Binds cfg's rtp.listen addresses on loop; *out is NULL when there are
 * none. 0, or -1 with err naming the address. */
int avd_rtp_ingest_start(uv_loop_t *loop, const avd_config *cfg, avd_rtp_ingest **out,
                         av_error *err);
/* Stops reading (shutdown); the streams stay until their gateways close. */
void avd_rtp_ingest_stop(avd_rtp_ingest *in);
/* Frees it (after the loop has run its close callbacks). */
void avd_rtp_ingest_free(avd_rtp_ingest *in);

/* A declared stream's packets are taken from now on: 0, or -1 when its
 * (source, SSRC) is another stream's already. */
int avd_rtp_ingest_add(avd_rtp_ingest *in, avd_rtp_source *st);
/* No more (a stream never added is fine; in NULL too). */
void avd_rtp_ingest_remove(avd_rtp_ingest *in, avd_rtp_source *st);

#endif
