/* send_queue: one client's bounded queue of outgoing frames.
 *
 * Every message to a client goes through its queue (session.h); the queue
 * decides how it is held, apart from any socket, so that the rules below
 * are tested on their own (tests/unit/test_send_queue.c):
 *   - merge: gesture events join an events frame still waiting at the tail
 *     (a client that falls behind gets fewer, fuller frames);
 *   - batch: for a client that said hello.batch, text joins the text frame
 *     waiting at the tail as a JSON array ("X" -> "[X,Y]");
 *   - coalesce: past the byte limit, every queued events frame is replaced
 *     by one snapshot of the room (only the latest event per avatar counts);
 *   - cut: a client still over the limit after a second of that is cut:
 *     its queue is emptied and avd_sq_check says so (the session then sends
 *     slow_consumer and closes with 4023).
 * Frames carry LWS_PRE bytes of headroom for lws_write (the queue never
 * writes). Loop thread only.
 */
#ifndef AVD_SEND_QUEUE_H
#define AVD_SEND_QUEUE_H

#include <libwebsockets.h>   /* LWS_PRE: the headroom lws_write needs */
#include <stddef.h>
#include <stdint.h>

#define AVD_SQ_HEADROOM LWS_PRE
#define AVD_SQ_SLOW_GRACE_US 1000000ull /* over the limit this long: cut */

typedef struct avd_out {
    struct avd_out *next;
    int binary;
    int is_events;            /* may be coalesced into a room snapshot, or merged */
    unsigned nmsgs;           /* text to a batch client: messages held (2+: a JSON array) */
    size_t len, cap;          /* cap: room for the message (events and batch text get slack) */
    size_t charged;           /* what it counts in the queue's bytes (batch text: cap) */
    uint64_t queued_us;       /* when it was queued, avd_mono_us (merged events: the first) */
    unsigned char buf[];      /* AVD_SQ_HEADROOM bytes of headroom, then the message */
} avd_out;

typedef struct avd_send_queue {
    avd_out *head, *tail;
    size_t bytes;             /* what the frames count (the limit bounds this) */
    uint64_t over_since_us;   /* over the limit since (avd_mono_us; 0: not over) */
    int batch_text;           /* hello.batch: waiting text goes out as one array */
} avd_send_queue;

/* The room's latest state as one events frame (malloc'd), for coalescing. */
typedef uint8_t *(*avd_sq_snapshot_fn)(void *ud, size_t *len);

/* Appends a copy of the message (merged or batched where it can be); -1
 * when out of memory (the message is lost, and counted). */
int avd_sq_append(avd_send_queue *q, const void *data, size_t len, int binary, int is_events);

typedef enum avd_sq_verdict {
    AVD_SQ_OK,                /* within the limit (after coalescing, if it had to) */
    AVD_SQ_OVER,              /* over it, for less than AVD_SQ_SLOW_GRACE_US */
    AVD_SQ_CUT                /* over it for longer: the queue has been emptied */
} avd_sq_verdict;

/* After an append: holds the queue to `limit` bytes at `now` (avd_mono_us),
 * coalescing queued events into snapshot(ud) when over it. */
avd_sq_verdict avd_sq_check(avd_send_queue *q, size_t limit, uint64_t now,
                            avd_sq_snapshot_fn snapshot, void *ud);

/* The frame at the head has been written: it goes. */
void avd_sq_pop(avd_send_queue *q);
void avd_sq_clear(avd_send_queue *q);

static inline unsigned char *avd_sq_data(avd_out *o) { return o->buf + AVD_SQ_HEADROOM; }

#endif
