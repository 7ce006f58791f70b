/* rtp_jitter: reorder window and RTP clock placement (see rtp_jitter.h). */
#include "rtp_jitter.h"

#include <stdlib.h>
#include <string.h>

#define DEFAULT_SAMPLES 960      /* 20 ms: a lost packet's duration before any is known */

void avd_jitter_init(avd_jitter *j)
{
    memset(j, 0, sizeof *j);
    j->last_samples = DEFAULT_SAMPLES;
}

static void clear_slot(avd_jitter_slot *s)
{
    free(s->copy);
    memset(s, 0, sizeof *s);
}

void avd_jitter_free(avd_jitter *j)
{
    for (int i = 0; i < AVD_JITTER_SLOTS; i++)
        clear_slot(&j->slot[i]);
    j->held = 0;
}

static avd_jitter_slot *slot_of(avd_jitter *j, uint16_t seq)
{
    avd_jitter_slot *s = &j->slot[seq % AVD_JITTER_SLOTS];
    return s->used && s->pkt.seq == seq ? s : NULL;
}

static void emit_packet(avd_jitter *j, const avd_rtp_packet *p, uint64_t arrival_us,
                        avd_jitter_fn fn, void *ud)
{
    avd_jitter_out o = {.seq = p->seq, .timestamp = p->timestamp, .marker = p->marker,
                        .dtx = p->dtx, .samples = p->samples, .payload = p->payload,
                        .payload_len = p->payload_len, .arrival_us = arrival_us};
    j->next_seq = (uint16_t)(p->seq + 1);
    j->recent = j->recent << 1 | 1;
    j->next_ts = p->timestamp + (uint32_t)p->samples;
    j->last_samples = p->samples;
    j->released++;
    fn(ud, &o);
}

/* Releases the held packets that now follow in order. */
static void drain(avd_jitter *j, avd_jitter_fn fn, void *ud)
{
    avd_jitter_slot *s;
    while ((s = slot_of(j, j->next_seq))) {
        emit_packet(j, &s->pkt, s->arrival_us, fn, ud);
        clear_slot(s);
        j->held--;
    }
}

/* Gives up the packet expected next: its duration is what the next
 * packet's timestamp leaves for it, when the window has that one (which
 * then also lends its FEC), else the last packet's. */
static void lose_next(avd_jitter *j, uint64_t arrival_us, avd_jitter_fn fn, void *ud)
{
    const avd_jitter_slot *after = slot_of(j, (uint16_t)(j->next_seq + 1));
    int samples = j->last_samples;
    if (after) {
        uint32_t gap = after->pkt.timestamp - j->next_ts;
        if (gap > 0 && gap <= AVD_RTP_OPUS_MAX_SAMPLES)
            samples = (int)gap;
    }
    avd_jitter_out o = {.lost = 1, .seq = j->next_seq, .timestamp = j->next_ts,
                        .samples = samples, .payload = after ? after->pkt.payload : NULL,
                        .payload_len = after ? after->pkt.payload_len : 0,
                        .arrival_us = arrival_us};
    j->next_seq++;
    j->recent <<= 1;
    j->next_ts += (uint32_t)samples;
    j->lost++;
    j->fec += after != NULL;
    fn(ud, &o);
}

/* Everything held goes out in order, the holes between given up. */
static void flush_all(avd_jitter *j, uint64_t arrival_us, avd_jitter_fn fn, void *ud)
{
    while (j->held) {
        if (!slot_of(j, j->next_seq))
            lose_next(j, arrival_us, fn, ud);
        drain(j, fn, ud);
    }
}

static int hold(avd_jitter *j, const avd_rtp_packet *p, uint64_t arrival_us)
{
    avd_jitter_slot *s = &j->slot[p->seq % AVD_JITTER_SLOTS];
    uint8_t *copy = malloc(p->payload_len ? p->payload_len : 1);
    if (!copy)
        return -1;
    memcpy(copy, p->payload, p->payload_len);
    s->used = 1;
    s->pkt = *p;
    s->pkt.payload = copy;
    s->copy = copy;
    s->arrival_us = arrival_us;
    j->held++;
    return 0;
}

int avd_jitter_push(avd_jitter *j, const avd_rtp_packet *p, uint64_t arrival_us,
                    avd_jitter_fn fn, void *ud)
{
    if (!j->started) {
        j->started = 1;
        j->next_seq = p->seq;
        j->next_ts = p->timestamp;
    }
    int d = (int16_t)(uint16_t)(p->seq - j->next_seq);
    if (d <= -AVD_JITTER_RESYNC || d >= AVD_JITTER_SLOTS) {
        /* a new sequence, or a gap longer than the window (a pause, not a
         * loss worth concealing): what is held goes out, and it starts here */
        flush_all(j, arrival_us, fn, ud);
        if (d > 0)
            j->lost += (uint64_t)(uint16_t)(p->seq - j->next_seq);
        else
            j->resyncs++;
        j->next_seq = p->seq;
        j->next_ts = p->timestamp;
        j->recent = 0;
        d = 0;
    }
    if (d < 0) {
        if (d >= -64 && (j->recent >> (-d - 1) & 1))
            j->duplicates++;
        else
            j->late++;
        return 1;
    }
    if (slot_of(j, p->seq)) {
        j->duplicates++;
        return 1;
    }
    if (p->seq == j->next_seq) {
        emit_packet(j, p, arrival_us, fn, ud);
    } else if (hold(j, p, arrival_us) != 0) {
        return -1;
    }
    drain(j, fn, ud);
    while (j->held >= AVD_JITTER_DEPTH) {
        lose_next(j, arrival_us, fn, ud);
        drain(j, fn, ud);
    }
    return 0;
}

void avd_jitter_expire(avd_jitter *j, uint64_t now_us, uint64_t hold_us, avd_jitter_fn fn,
                       void *ud)
{
    uint64_t oldest = UINT64_MAX;
    for (int i = 0; i < AVD_JITTER_SLOTS; i++)
        if (j->slot[i].used && j->slot[i].arrival_us < oldest)
            oldest = j->slot[i].arrival_us;
    if (j->held && now_us >= oldest + hold_us)
        flush_all(j, now_us, fn, ud);
}

uint64_t avd_rtp_clock_place(avd_rtp_clock *c, uint32_t ts, uint64_t now_us, int new_spurt)
{
    if (c->anchored && !new_spurt) {
        int64_t dt = (int64_t)(int32_t)(ts - c->ts) * 1000000 / AVD_RTP_OPUS_RATE;
        int64_t at = (int64_t)c->us + dt;
        if (at >= 0 && (uint64_t)at + AVD_RTP_LATE_US >= now_us && (uint64_t)at <= now_us + 1000000u) {
            c->ts = ts;
            c->us = (uint64_t)at;
            return c->us;
        }
    }
    c->anchored = 1;
    c->ts = ts;
    c->us = now_us;
    return now_us;
}
