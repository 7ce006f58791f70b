/* rtp_jitter: one RTP stream put back in order, and on the server clock.
 *
 * UDP reorders, duplicates and loses packets; the controller wants one
 * voice, in order, with every 20 ms accounted for. avd_jitter is a small
 * window by sequence number (16 bits, wrapping): a packet in order passes
 * straight through (no copy, the common case); one ahead of a hole is held
 * (copied) until the hole fills, or until AVD_JITTER_DEPTH packets wait
 * behind it, or until they have waited the hold time (avd_jitter_expire,
 * from the listener's timer) — then the missing packet is given up as lost,
 * and its output carries the next packet when the window has it, for Opus's
 * in-band FEC (opus_decode with decode_fec=1), else nothing, for PLC.
 * Duplicates and packets older than the window's start are dropped. A jump
 * ahead past the window (a pause, or a burst lost: too long to conceal) or
 * more than AVD_JITTER_RESYNC packets back (a sender that restarted) starts
 * the window again: what is held goes out first.
 *
 * avd_rtp_clock places a stream's RTP timestamps (48 kHz for Opus) on the
 * server clock: a talk spurt is anchored at the arrival of its first packet,
 * and each later packet lands where its timestamp says, relative to the one
 * before (the sender's pacing, not the network's jitter), unless that falls
 * more than AVD_RTP_LATE_US before now or a second after it: then it starts
 * over at now, as the WebSocket path does (session.c, on_audio_frame).
 *
 * Both are pure and owned by whoever holds the stream (the loop thread).
 */
#ifndef AVD_RTP_JITTER_H
#define AVD_RTP_JITTER_H

#include <stdint.h>

#include "rtp_packet.h"

#define AVD_JITTER_SLOTS 16      /* the window: packets ahead of the next one expected */
#define AVD_JITTER_DEPTH 3       /* packets held behind a hole before it is given up */
#define AVD_JITTER_RESYNC 512    /* a packet further back than this is a new sequence */
#define AVD_RTP_LATE_US 200000u  /* a packet placed this far before now starts over */

typedef struct avd_jitter_out {
    int lost;                    /* 1: a packet given up; conceal `samples` of it */
    uint16_t seq;
    uint32_t timestamp;          /* lost: where the missing packet would have started */
    int marker, dtx;
    int samples;                 /* 48 kHz */
    const uint8_t *payload;      /* lost: the next packet (its FEC), or NULL (PLC) */
    size_t payload_len;
    uint64_t arrival_us;         /* lost: the arrival of the packet that gave it up */
} avd_jitter_out;

typedef void (*avd_jitter_fn)(void *ud, const avd_jitter_out *o);

typedef struct avd_jitter_slot {
    int used;
    avd_rtp_packet pkt;          /* payload points into copy */
    uint8_t *copy;
    uint64_t arrival_us;
} avd_jitter_slot;

typedef struct avd_jitter {
    int started;
    uint16_t next_seq;           /* the packet released next */
    uint32_t next_ts;            /* its timestamp, as far as is known */
    int last_samples;            /* the last packet's duration: a lost one's guess */
    int held;
    uint64_t recent;             /* bit i: packet next_seq - 1 - i was released (a later
                                  * copy of it is a duplicate, not a late packet) */
    avd_jitter_slot slot[AVD_JITTER_SLOTS];
    /* counters */
    uint64_t released, duplicates, late, lost, fec, resyncs;
} avd_jitter;

void avd_jitter_init(avd_jitter *j);
void avd_jitter_free(avd_jitter *j);
/* Takes one parsed packet; calls fn for each packet (or loss) it releases,
 * in sequence order. 0: taken; 1: dropped (a duplicate, or too late);
 * -1: out of memory (dropped). */
int avd_jitter_push(avd_jitter *j, const avd_rtp_packet *p, uint64_t arrival_us,
                    avd_jitter_fn fn, void *ud);
/* Gives up the holes whose held packets have waited hold_us since they came. */
void avd_jitter_expire(avd_jitter *j, uint64_t now_us, uint64_t hold_us, avd_jitter_fn fn,
                       void *ud);

typedef struct avd_rtp_clock {
    int anchored;
    uint32_t ts;                 /* the last packet placed, */
    uint64_t us;                 /* and where (server microseconds) */
} avd_rtp_clock;

/* Where the packet stamped ts starts on the server clock (now_us: its
 * arrival); new_spurt: start over at now. */
uint64_t avd_rtp_clock_place(avd_rtp_clock *c, uint32_t ts, uint64_t now_us, int new_spurt);

#endif
