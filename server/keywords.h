/* keywords: a room's spoken keywords in the daemon (issue 10), the worker
 * side of spotting.
 *
 * The loop thread builds a room's spotter set from its config
 * (avd_keywords_room_new); when a worker reports a spotted keyword, the
 * room side (room.h, avd_room_announce_keyword) broadcasts the `keyword`
 * message.
 * A spotter thread (spotter.h) owns each speaker's spotter (avd_kws): its
 * own Opus decoder at 16 kHz (the gesture controller's decoder keeps its PCM
 * to itself) and a PocketSphinx decoder, created there so loading the
 * acoustic model (20-60 ms) blocks neither the network loop nor the
 * speakers' controllers.
 *
 * Without pocketsphinx at build time a room's keywords are validated as
 * config and then ignored with a warning: the room works, spots nothing,
 * and its welcome lists no keywords.
 */
#ifndef AVD_KEYWORDS_H
#define AVD_KEYWORDS_H

#include <stddef.h>
#include <stdint.h>

#include "av_controller.h"
#include "av_error.h"
#include "config.h"

struct av_keywords_set;

/* A room's keywords, read-only once built, shared by its speakers' spotters.
 * Word i of `set` is words[i]: a copy of the config's, so the set outlives
 * the config a reload replaces. Its gestures are kept by NAME: each speaker
 * resolves them against its own controller (avd_keywords_gestures), which a
 * reload may change under the room. */
typedef struct avd_room_keywords {
    struct av_keywords_set *set;
    avd_keyword *words;               /* deep copies of the config's */
    const char **names;               /* words[i].word, for welcome */
    int n;
} avd_room_keywords;

/* NULL with no error when the room has no keywords or spotting is not built
 * in. Every gesture a keyword names must be one of ctl's (else an error
 * naming the room, the word and the gestures ctl has), built in or not. */
avd_room_keywords *avd_keywords_room_new(const avd_room_config *rc, const char *room,
                                         const av_controller *ctl, av_error *err);
void avd_keywords_room_free(avd_room_keywords *k);
/* Worker thread: word's gestures as indices of ctl (names ctl lacks are
 * skipped); writes up to max, returns how many. */
int avd_keywords_gestures(const avd_room_keywords *k, int word, const av_controller *ctl,
                          int *out, int max);


/* ==== One speaker's spotter (a spotter thread, spotter.h) ==== */

typedef struct avd_kws avd_kws;

typedef struct avd_kws_hit {
    int word;                        /* index into the room's keywords */
    double start_s, end_s;           /* on the speaker's stream clock */
} avd_kws_hit;

avd_kws *avd_kws_new(const avd_room_keywords *k, av_error *err);
void avd_kws_free(avd_kws *s);
/* One Opus packet starting at stream time t (len 0: none); end_of_talk closes
 * the spurt. Writes up to max hits; returns how many, or -1 (err). */
int avd_kws_audio(avd_kws *s, const uint8_t *opus, size_t len, double t, int end_of_talk,
                  avd_kws_hit *out, int max, av_error *err);

#endif
