/* rtp_packet: one RTP packet (RFC 3550) carrying Opus (RFC 7587), parsed.
 *
 * A pure function on a buffer, no sockets: the UDP listener (rtp_ingest.h)
 * calls it for every datagram, the unit tests and tests/fuzz/fuzz_rtp.c call
 * it on anything. It checks every length before it reads: version 2, the
 * CSRC list, the header extension and the padding fit the datagram; RTCP
 * multiplexed on the same port (RFC 5761: second byte 192-223) is told apart
 * and refused; the payload must be one well-formed Opus packet of at most
 * 120 ms (opus_packet_get_nb_samples at 48 kHz, the RTP clock RFC 7587 fixes
 * for Opus whatever the codec's internal rate). A payload of at most two bytes
 * is a DTX or comfort-noise frame (libopus' DTX sends a bare TOC byte): it is
 * valid and flagged, since it ends a talk spurt as silence does.
 */
#ifndef AVD_RTP_PACKET_H
#define AVD_RTP_PACKET_H

#include <stddef.h>
#include <stdint.h>

#define AVD_RTP_HEADER 12
#define AVD_RTP_OPUS_RATE 48000     /* RFC 7587 §4.1: the RTP clock of Opus */
#define AVD_RTP_OPUS_MAX_SAMPLES 5760 /* 120 ms at 48 kHz */
#define AVD_RTP_DTX_BYTES 2          /* payloads this short carry no speech */

typedef struct avd_rtp_packet {
    int marker;                /* M bit: the first packet of a talk spurt (RFC 3551 §4.1) */
    uint8_t payload_type;
    uint16_t seq;
    uint32_t timestamp;        /* 48 kHz */
    uint32_t ssrc;
    const uint8_t *payload;    /* inside the buffer parsed */
    size_t payload_len;
    int samples;               /* 48 kHz samples the Opus packet decodes to */
    int dtx;                   /* payload_len <= AVD_RTP_DTX_BYTES */
} avd_rtp_packet;

/* 0 with *out filled, or -1 with why (a sentence naming the field). */
int avd_rtp_parse(const uint8_t *buf, size_t len, avd_rtp_packet *out, char *why, size_t whylen);

#endif
