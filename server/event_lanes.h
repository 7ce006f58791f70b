/* event_lanes: a room's gesture events on their way to its listeners.
 *
 * A big room's listeners are dealt into AVD_LANES lanes that the server
 * flushes in turn (dispatch.c), so that sending to a thousand listeners is
 * spread over the batch period instead of stalling the loop in one burst.
 * This is the queue behind that: events are pushed once, each lane has a
 * cursor (the first event it has not been sent), and an event every lane
 * has been sent is dropped. Kept apart from room.c, which owns one, so that
 * the cursor arithmetic is tested on its own (tests/unit/test_event_lanes.c).
 * Loop thread only, like the room.
 */
#ifndef AVD_EVENT_LANES_H
#define AVD_EVENT_LANES_H

#include <stdint.h>

#include "av_proto.h"

#define AVD_LANES 8

typedef struct avd_lanes {
    avp_event *ev;            /* ev[i] is event number base + i */
    uint64_t *at_us;          /* when each was pushed (the caller's clock) */
    int n, cap;
    uint64_t base;
    uint64_t sent[AVD_LANES]; /* per lane: the first event number not sent to it */
} avd_lanes;

/* Appends an event for every lane; -1 when out of memory (the event is lost). */
int avd_lanes_push(avd_lanes *q, const avp_event *ev, uint64_t now_us);
/* How many events lane has not been sent; *first: the index of the first in q->ev. */
int avd_lanes_unsent(const avd_lanes *q, int lane, int *first);
/* Whether a lane not in `done` (a bit per lane) has events it has not been sent. */
int avd_lanes_waiting(const avd_lanes *q, unsigned done);
/* Lane has been sent everything queued; drops what every lane has. */
void avd_lanes_mark_sent(avd_lanes *q, int lane);
/* Forgets an avatar's events that some lane has not been sent. */
void avd_lanes_remove_avatar(avd_lanes *q, uint32_t avatar);
/* Forgets every event not yet sent to every lane. */
void avd_lanes_drop_all(avd_lanes *q);
void avd_lanes_free(avd_lanes *q);

#endif
