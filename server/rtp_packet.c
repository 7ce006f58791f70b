/* rtp_packet: RTP + Opus payload parsing (see rtp_packet.h). */
#include "rtp_packet.h"

#include <opus.h>
#include <stdarg.h>
#include <stdio.h>

static int fail(char *why, size_t whylen, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static int fail(char *why, size_t whylen, const char *fmt, ...)
{
    if (why && whylen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(why, whylen, fmt, ap);
        va_end(ap);
    }
    return -1;
}

static uint16_t be16(const uint8_t *p) { return (uint16_t)(p[0] << 8 | p[1]); }

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* Where the payload starts: after the CSRC list and the extension. */
static int header_end(const uint8_t *buf, size_t len, size_t *end, char *why, size_t whylen)
{
    size_t n = AVD_RTP_HEADER + 4u * (buf[0] & 0x0f);
    if (n > len)
        return fail(why, whylen, "RTP: %u CSRCs do not fit a %zu-byte packet", buf[0] & 0x0f, len);
    if (buf[0] & 0x10) { /* X: a 4-byte extension header, then its length in 32-bit words */
        if (n + 4 > len)
            return fail(why, whylen, "RTP: the header extension does not fit a %zu-byte packet", len);
        n += 4 + 4u * be16(buf + n + 2);
        if (n > len)
            return fail(why, whylen, "RTP: the header extension's length runs past the %zu-byte "
                        "packet", len);
    }
    *end = n;
    return 0;
}

static int opus_payload(avd_rtp_packet *p, char *why, size_t whylen)
{
    p->dtx = p->payload_len <= AVD_RTP_DTX_BYTES;
    if (!p->payload_len)
        return fail(why, whylen, "RTP: packet %u has an empty payload (RFC 7587 wants one Opus "
                    "packet)", p->seq);
    int n = opus_packet_get_nb_samples(p->payload, (opus_int32)p->payload_len, AVD_RTP_OPUS_RATE);
    if (n <= 0)
        return fail(why, whylen, "RTP: packet %u's payload is not an Opus packet: %s", p->seq,
                    n < 0 ? opus_strerror(n) : "no samples");
    if (n > AVD_RTP_OPUS_MAX_SAMPLES)
        return fail(why, whylen, "RTP: packet %u's Opus payload lasts %d samples, more than "
                    "120 ms", p->seq, n);
    p->samples = n;
    return 0;
}

int avd_rtp_parse(const uint8_t *buf, size_t len, avd_rtp_packet *out, char *why, size_t whylen)
{
    if (len < AVD_RTP_HEADER)
        return fail(why, whylen, "RTP: %zu bytes, shorter than the 12-byte header", len);
    if (buf[0] >> 6 != 2)
        return fail(why, whylen, "RTP: version %u, not 2", buf[0] >> 6);
    if (buf[1] >= 192 && buf[1] <= 223)
        return fail(why, whylen, "RTP: an RTCP packet (type %u), not RTP", buf[1]);
    size_t start = AVD_RTP_HEADER, end = len;
    if (header_end(buf, len, &start, why, whylen) != 0)
        return -1;
    if (buf[0] & 0x20) { /* P: the last byte counts the padding, itself included */
        unsigned pad = buf[len - 1];
        if (pad == 0 || pad > len - start)
            return fail(why, whylen, "RTP: padding of %u bytes in a %zu-byte payload", pad,
                        len - start);
        end = len - pad;
    }
    *out = (avd_rtp_packet){.marker = buf[1] >> 7, .payload_type = buf[1] & 0x7f,
                            .seq = be16(buf + 2), .timestamp = be32(buf + 4),
                            .ssrc = be32(buf + 8), .payload = buf + start,
                            .payload_len = end - start};
    return opus_payload(out, why, whylen);
}
