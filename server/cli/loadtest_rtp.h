/* loadtest_rtp: the load tool's RTP sender (avatar loadtest --rtp; issue 20).
 *
 * In RTP mode the speakers are not WebSocket sessions: one gateway session
 * declares them all (cmd_loadtest.c) and their pre-encoded packets go to the
 * daemon's rtp.listen address as RTP (RFC 3550, Opus payload RFC 7587) from
 * one UDP socket — as an SFU forwards many participants from one socket.
 * Packets due in one pacing tick are queued and sent together with sendmmsg
 * (64 per syscall), so the tool's cost per packet stays near the kernel's.
 */
#ifndef LOADTEST_RTP_H
#define LOADTEST_RTP_H

#include <stddef.h>
#include <stdint.h>

#define LT_RTP_PAYLOAD_MAX 1275
#define LT_RTP_BATCH 64

typedef struct lt_rtp_pkt {
    void *who;               /* the speaker, for the send time */
    uint32_t seq;            /* the speaker's packet number (its low 16 bits on the wire) */
    size_t len;
    uint8_t data[12 + LT_RTP_PAYLOAD_MAX];
} lt_rtp_pkt;

typedef struct lt_rtp {
    int fd;
    char source[80];         /* "IP:port" the daemon sees us send from (for declare) */
    lt_rtp_pkt *q;
    int n, cap;
    long sent, failed;
} lt_rtp;

/* Opens a UDP socket connected to host:port ("HOST:PORT", IPv4); 0, or -1
 * with a message on stderr. */
int lt_rtp_open(lt_rtp *r, const char *target);
void lt_rtp_close(lt_rtp *r);
/* Queues one packet: sequence seq & 0xffff, timestamp ts, payload type pt. */
int lt_rtp_queue(lt_rtp *r, void *who, uint32_t ssrc, int pt, uint32_t seq, uint32_t ts,
                 int marker, const uint8_t *payload, size_t len);
/* Sends what is queued; sent(who, seq) for each packet the kernel took. */
void lt_rtp_flush(lt_rtp *r, void (*sent)(void *who, uint32_t seq, void *ud), void *ud);

#endif
