/* send_queue: a client's queue of outgoing frames (see send_queue.h). */
#include "send_queue.h"
#include "clock.h"
#include "metrics.h"

#include "av_proto.h"
#include "av_proto_msg.h"

#include <stdlib.h>
#include <string.h>

#define EVENTS_SLACK 512          /* room for ~18 more events in a queued events frame */

/* An events frame still waiting at the tail of the queue takes the new
 * events in (one frame for both): a listener that falls behind gets fewer,
 * fuller frames instead of more of them, so the cost of a slow moment does
 * not grow with the number of batches decided meanwhile. */
static int merge_events(avd_send_queue *q, const void *data, size_t len)
{
    avd_out *t = q->tail;
    if (!t || !t->is_events)
        return 0;
    size_t n = avp_events_append(avd_sq_data(t), t->len, t->cap, data, len);
    if (!n)
        return 0;
    q->bytes += n - t->len;
    t->charged += n - t->len;
    t->len = n;
    atomic_fetch_add(&avd_stats.merged_frames, 1);
    return 1;
}

#define TEXT_SLACK_FIRST 256 /* a batch client's text frame: room for 2-3 more messages */
#define TEXT_SLACK 2048      /* ... queued behind waiting text (a burst): ~15-30 more */

/* A text message for a client that said hello.batch joins the text frame
 * still waiting at the tail of its queue: "X" becomes "[X,Y]", "[X,Y]"
 * becomes "[X,Y,Z]" (PROTOCOL.md, JSON rules). When a room announces many
 * joins or talk spurts at once to many listeners, each listener then costs
 * one write for all of them instead of one per message. The room to grow
 * is counted in q_bytes whole (frame_cap), so the send limit bounds what a
 * slow client's queue really holds. */
static int merge_text(avd_send_queue *q, const void *data, size_t len)
{
    avd_out *t = q->tail;
    if (!t || !t->nmsgs) /* nmsgs: text to a batch client (queue_append) */
        return 0;
    size_t n = avp_batch_append((char *)avd_sq_data(t), t->len, t->cap, &t->nmsgs, data, len);
    if (!n)
        return 0;
    t->len = n; /* within cap, already charged */
    atomic_fetch_add(&avd_stats.batched_texts, 1);
    return 1;
}

/* Bytes a new frame gets: events frames room to take later events in; a
 * batch client's text room for a few more messages, and for many when it
 * is queued behind waiting text already (a burst is under way). */
static size_t frame_cap(const avd_send_queue *q, size_t len, int binary, int is_events)
{
    if (is_events)
        return len + EVENTS_SLACK;
    if (binary || !q->batch_text)
        return len;
    const avd_out *t = q->tail;
    return len + (t && !t->binary ? TEXT_SLACK : TEXT_SLACK_FIRST);
}

int avd_sq_append(avd_send_queue *q, const void *data, size_t len, int binary, int is_events)
{
    if (is_events && merge_events(q, data, len))
        return 0;
    int text = !binary;
    if (text && merge_text(q, data, len))
        return 0;
    size_t cap = frame_cap(q, len, binary, is_events);
    avd_out *o = malloc(sizeof *o + AVD_SQ_HEADROOM + cap);
    if (!o) {
        atomic_fetch_add(&avd_stats.queue_drops, 1);
        return -1;
    }
    o->next = NULL;
    o->binary = binary;
    o->is_events = is_events;
    o->nmsgs = text && q->batch_text;
    o->len = len;
    o->cap = cap;
    o->charged = is_events ? len : cap; /* events slack is not counted, as before */
    o->queued_us = is_events ? avd_mono_us() : 0;
    memcpy(avd_sq_data(o), data, len);
    if (q->tail)
        q->tail->next = o;
    else
        q->head = o;
    q->tail = o;
    q->bytes += o->charged;
    return 0;
}

/* Replaces every queued events frame by one snapshot of the room. */
static void coalesce(avd_send_queue *q, avd_sq_snapshot_fn snapshot, void *ud)
{
    avd_out **pp = &q->head, *last = NULL;
    int dropped = 0;
    while (*pp) {
        avd_out *o = *pp;
        if (o->is_events) {
            *pp = o->next;
            q->bytes -= o->charged;
            free(o);
            dropped++;
        } else {
            last = o;
            pp = &o->next;
        }
    }
    q->tail = last;
    if (!dropped || !snapshot)
        return;
    atomic_fetch_add(&avd_stats.coalesced, (unsigned long long)dropped);
    size_t len;
    uint8_t *snap = snapshot(ud, &len);
    if (!snap)
        return;
    avd_sq_append(q, snap, len, 1, 0); /* never coalesced again: it is the latest state */
    free(snap);
}

avd_sq_verdict avd_sq_check(avd_send_queue *q, size_t limit, uint64_t now,
                            avd_sq_snapshot_fn snapshot, void *ud)
{
    if (q->bytes <= limit) {
        q->over_since_us = 0;
        return AVD_SQ_OK;
    }
    coalesce(q, snapshot, ud);
    if (q->bytes <= limit) {
        q->over_since_us = 0;
        return AVD_SQ_OK;
    }
    if (!q->over_since_us) {
        q->over_since_us = now;
        return AVD_SQ_OVER;
    }
    if (now - q->over_since_us <= AVD_SQ_SLOW_GRACE_US)
        return AVD_SQ_OVER;
    avd_sq_clear(q); /* what it could not take goes */
    return AVD_SQ_CUT;
}

void avd_sq_pop(avd_send_queue *q)
{
    avd_out *o = q->head;
    if (!o)
        return;
    q->head = o->next;
    if (!q->head)
        q->tail = NULL;
    q->bytes -= o->charged;
    free(o);
}

void avd_sq_clear(avd_send_queue *q)
{
    while (q->head) {
        avd_out *o = q->head;
        q->head = o->next;
        free(o);
    }
    q->tail = NULL;
    q->bytes = 0;
    q->over_since_us = 0;
}
