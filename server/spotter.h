/* spotter: the keyword-spotting threads (issue 23, item 14).
 *
 * Spotting costs 3.6-4.2 % of a core per talking speaker (PocketSphinx,
 * configs/README.md), 36 times the gesture controller's Opus decode. On the
 * controller workers it delayed their decisions (event latency p99 from 21 to
 * 194 ms); here it runs on threads of its own, at a lower scheduling priority
 * (nice +10 from the daemon's), so that decisions come first and spotting takes what is left.
 * Each speaker of a room with keywords has one `avd_spot`, owned by one
 * spotter thread, which makes its decoder (the 20-60 ms model load) and
 * feeds it the speaker's packets in order. A spotter that falls behind
 * drops the oldest audio past SPOT_BACKLOG_S per speaker (counted in
 * avatar_keyword_audio_dropped_total): keywords are missed, decisions are
 * not late. Hits go back to the speaker's worker through `on_hits` (the
 * worker owns the gesture controller the keyword asks a gesture of).
 */
#ifndef AVD_SPOTTER_H
#define AVD_SPOTTER_H

#include <stddef.h>
#include <stdint.h>

#include "keywords.h"

typedef struct avd_spotters avd_spotters;
typedef struct avd_spot avd_spot;

/* Called on a spotter thread: speaker `key` of worker `worker` said these
 * words (stream seconds, as given to avd_spot_audio). */
typedef void (*avd_spot_hits_fn)(void *ud, int worker, uint32_t key, const avd_kws_hit *h, int n);

/* n threads (at least 1). */
avd_spotters *avd_spotters_start(int n, avd_spot_hits_fn fn, void *ud);
/* Joins the threads and frees every spot. After the workers have stopped. */
void avd_spotters_stop(avd_spotters *p);

/* From a worker thread: a spot for speaker `key` on its worker, spotting the
 * room's keywords kw (which outlive it, see server.h old_keywords). */
avd_spot *avd_spot_add(avd_spotters *p, const avd_room_keywords *kw, int worker, uint32_t key);
/* One packet at stream time t_s (len 0 with end_of_talk: a bare marker). */
void avd_spot_audio(avd_spotters *p, avd_spot *s, const uint8_t *opus, size_t len, double t_s,
                    int end_of_talk);
/* The spot goes; nothing is called for it after its queued packets. */
void avd_spot_remove(avd_spotters *p, avd_spot *s);

#endif
