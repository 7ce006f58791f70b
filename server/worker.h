/* worker: the threads that run speakers' gesture controllers.
 *
 * Per-speaker work (Opus decode → prosody → CRF step → policy) never runs on
 * the network thread. Each worker thread owns a disjoint set of speakers
 * (their av_gesture state lives only there); the loop thread talks to it
 * through a command queue (add/remove a speaker, an audio packet, end of
 * talk) and gets results back through one shared result queue and a
 * uv_async_t, so results are handled on the loop thread. Workers also tick
 * every 5 ms, so an avatar keeps moving when no audio arrives. A packet waits
 * for the next tick; with 10 ms ticks 700 talking speakers had a p99 event
 * latency of 56 ms, with 5 ms 37 ms, for 200 wake-ups a second per thread.
 * Keyword spotting is not theirs: the pool starts spotter threads
 * (spotter.h) that hear a copy of each packet and hand hits back as commands.
 */
#ifndef AVD_WORKER_H
#define AVD_WORKER_H

#include <stddef.h>
#include <stdint.h>
#include <uv.h>

#include "keywords.h"
#include "resources.h"

/* AVD_R_RELEASE never reaches the results callback: the worker pool itself
 * drops the speaker's reference to `res` on the loop thread (see resources.h). */
typedef enum avd_result_kind {
    AVD_R_EVENT, AVD_R_TELEMETRY, AVD_R_AUDIO_ERROR, AVD_R_RELEASE,
    AVD_R_KEYWORD,               /* a spotted keyword (keywords.h) */
    AVD_R_UNKNOWN_GESTURE        /* a request the speaker's controller lacks (message) */
} avd_result_kind;

#define AVD_MAX_STATES 64

/* A result for the loop thread, about speaker `key`. */
typedef struct avd_result {
    struct avd_result *next;
    avd_result_kind kind;
    uint32_t key;
    avd_resources *res;         /* the controller's (AVD_R_EVENT: that decided it) */
    /* AVD_R_EVENT */
    uint32_t segment, frame;
    uint64_t start_us;
    int speaking;
    unsigned flags;             /* AV_GESTURE_EV_* (the protocol's event flag bits 0-3) */
    uint32_t audio_seq;
    uint64_t last_arrival_us;   /* arrival of the last packet the decision saw (0: none) */
    /* AVD_R_TELEMETRY */
    uint64_t time_us;
    float pitch, intensity;
    int nstates;
    float belief[AVD_MAX_STATES];
    /* AVD_R_AUDIO_ERROR */
    char message[200];
    /* AVD_R_KEYWORD: word (index into the room's keywords), from start_us to
     * word_end_us on the server clock; time_us: when the worker spotted it */
    int word;
    uint64_t word_end_us;
} avd_result;

typedef void (*avd_results_fn)(void *ud, avd_result *list);

typedef struct avd_workers avd_workers;
typedef struct avd_speaker avd_speaker; /* owned by a worker once added */

avd_workers *avd_workers_start(int n, uv_loop_t *loop, avd_results_fn fn, void *ud);
/* Stops and joins the threads; frees every speaker still added. */
void avd_workers_stop(avd_workers *w);

/* Returns a handle for the commands below; NULL if av_gesture cannot start.
 * The speaker holds a reference to res while it uses it.
 * kw: the room's keywords to spot in this voice (NULL: none). */
avd_speaker *avd_workers_add(avd_workers *w, uint32_t key, avd_resources *res,
                             const avd_room_keywords *kw, uint64_t t0_us, double look_ahead_s,
                             av_error *err);
void avd_workers_remove(avd_workers *w, avd_speaker *s);
/* One packet of duration_us, stamped on the server clock (its first sample),
 * arrived at arrival_us. */
void avd_workers_audio(avd_workers *w, avd_speaker *s, const uint8_t *opus, size_t len,
                       uint64_t stamp_us, uint64_t arrival_us, uint32_t duration_us, uint32_t seq,
                       int end_of_talk);
/* A lost packet of duration_us at stamp_us (RTP ingest, issue 20): concealed
 * from the in-band FEC of next (the packet after it, sent on its own too),
 * or by PLC when next is NULL. */
void avd_workers_lost(avd_workers *w, avd_speaker *s, const uint8_t *next, size_t next_len,
                      uint64_t stamp_us, uint64_t arrival_us, uint32_t duration_us, uint32_t seq);
void avd_results_free(avd_result *list);
/* Asks for the controller's gesture `name` at the speaker's next decision
 * (resolved on the worker against the speaker's own controller). */
void avd_workers_request(avd_workers *w, avd_speaker *s, const char *name);
/* Sets the speaker's tone: weights by tone name, mapped to its controller's
 * tones on the worker (names it lacks are ignored; none or all zero: neutral). */
void avd_workers_style(avd_workers *w, avd_speaker *s, const char *const *names,
                       const double *weights, int n);
/* Moves the speaker to res at its next decision (av_gesture_switch), keeping
 * its session and voice; the old resources are released once it has. */
void avd_workers_switch(avd_workers *w, avd_speaker *s, avd_resources *res);
/* Listeners anywhere that asked for telemetry (hello.telemetry) come and
 * go (delta +1/-1, loop thread): while there are none, the workers post no
 * telemetry (5 results per second per speaker that nobody would be sent). */
void avd_workers_telemetry_listeners(int delta);

#endif
