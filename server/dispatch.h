/* dispatch: what the workers decided, on its way out — worker results to
 * the rooms and clients, telemetry, and the pacing of room flushes.
 *
 * Results come back on the loop thread in batches (worker.h); each names
 * its speaker by key, which this table maps back to the session. An event
 * is queued in its room's lanes (room.h) and recorded as its avatar's
 * state; telemetry goes to the room's listeners that asked for it; a
 * spotted keyword to the room (room.h, keyword spotting's room side);
 * errors to the speaker. The rooms' lanes are then flushed on their pacing
 * (avd_dispatch_flush): a big room's events wait up to event_batch_ms to
 * share a frame, and its lanes take turns across that period. Loop thread
 * only; the server owns one and runs its flush timer.
 */
#ifndef AVD_DISPATCH_H
#define AVD_DISPATCH_H

#include <stdint.h>

#include "room.h"
#include "worker.h"

#define AVD_KEY_BUCKETS 4096

struct avd_key_entry;

typedef struct avd_dispatch {
    struct avd_key_entry *by_key[AVD_KEY_BUCKETS]; /* speaker key → session */
    uint32_t next_key;
} avd_dispatch;

/* A new speaker key for s (0: out of memory); unregister before s goes. */
uint32_t avd_dispatch_register(avd_dispatch *d, avd_session *s);
void avd_dispatch_unregister(avd_dispatch *d, uint32_t key);
/* Frees what is still registered (at shutdown). */
void avd_dispatch_free(avd_dispatch *d);

/* Hands a batch of worker results to their rooms and sessions; frees it. */
void avd_dispatch_results(avd_dispatch *d, avd_result *list);

/* Flushes the lanes that are due in every room (now: avd_mono_us(), the
 * batch cap event_batch_ms); returns when the next is due (avd_mono_us),
 * or UINT64_MAX when no room has anything waiting. */
uint64_t avd_dispatch_flush(avd_room **rooms, int nrooms, int event_batch_ms, uint64_t now);

#endif
