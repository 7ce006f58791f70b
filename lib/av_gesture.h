/* av_gesture: one speaker's gesture controller, online.
 *
 * The whole online method for one voice (METHOD.md §1, "Online"): Opus
 * packets (or PCM) → prosody → syllables on the time grid → GMM memberships φ
 * → CRF forward filter α_t → at each decision point the policy picks the next
 * (segment, frame). Pure computation: the caller says what time it is.
 *
 * Time is stream time in seconds. Audio is placed on it by the caller (the
 * start of each talk spurt; within a spurt, samples count). Syllables become
 * known only once they end, so the belief lags real time by about a
 * syllable; decisions, made `look_ahead_s` before the segment they choose
 * starts, use the latest belief propagated to that start by the transition
 * matrix (α · T^m). In silence the controller keeps choosing (rest and idle
 * motion come from the same policy); steps with no audio for longer than a
 * short grace period are taken as silence.
 *
 * Not thread-safe: one thread owns an av_gesture. The model, controller and
 * library it refers to are read-only and may be shared by many.
 */
#ifndef AV_GESTURE_H
#define AV_GESTURE_H

#include <stddef.h>
#include "av_controller.h"
#include "av_library.h"
#include "av_model.h"

typedef struct av_gesture_options {
    double look_ahead_s;    /* decide this long before a segment starts (default 0.15) */
    int pitch_from_opus;    /* 1: F0 from the Opus decoder (the daemon); 0: our tracker */
    int rate;               /* PCM / Opus decode rate (default 16000) */
    double silence_grace_s; /* no audio for this long = silence (default 0.3) */
} av_gesture_options;

#define AV_GESTURE_OPTIONS_DEFAULT {0.15, 1, 16000, 0.3}

/* A decision: from start_s on, play `segment` from clip frame `frame`. */
typedef struct av_gesture_event {
    int segment;
    int frame;           /* frame within the segment it starts at (0 = its first) */
    double start_s;      /* stream time it starts playing */
    double decided_s;    /* stream time the decision was made */
    int speaking;        /* audio was arriving when it was decided */
} av_gesture_event;

typedef struct av_gesture av_gesture;

av_gesture *av_gesture_new(const av_model *model, const av_controller *ctl,
                           const av_library *lib, const av_gesture_options *opt,
                           av_error *err);
void av_gesture_free(av_gesture *g);

/* One Opus packet that starts at stream time t (seconds). A packet that
 * does not decode is an error and changes nothing. */
int av_gesture_feed_opus(av_gesture *g, const unsigned char *pkt, int len, double t,
                         av_error *err);
/* PCM at opt->rate starting at stream time t (pitch from our tracker). */
int av_gesture_feed_pcm(av_gesture *g, const float *pcm, size_t n, double t, av_error *err);
/* End of a talk spurt: finishes its last syllable now. */
void av_gesture_end_of_talk(av_gesture *g);

/* Makes every decision due by stream time `now` (those whose segment starts
 * by now + look_ahead); writes up to max events; returns how many. Call it
 * often (every 10-20 ms); a decision never waits for audio. */
int av_gesture_advance(av_gesture *g, double now, av_gesture_event *out, int max);

/* What the controller hears, for telemetry: the current belief (K values),
 * and the last hop's F0 (Hz, 0 when unvoiced) and intensity (dB). */
const double *av_gesture_belief(const av_gesture *g, int *K);
void av_gesture_last_hop(const av_gesture *g, double *f0_hz, double *intensity_db);
/* Bytes of state of this speaker (decoder included). */
size_t av_gesture_state_bytes(const av_gesture *g);

/* Moves the speaker to another controller (a config reload) without losing
 * its voice: decoder, prosody and, when the new controller was built for the
 * same model, the belief stay (another model: the belief restarts from
 * uniform). The piece playing now plays to its end; the decision at its end
 * is a fresh start in the new controller. On error nothing changes. The old
 * model/controller/library are no longer used once this returns. */
int av_gesture_switch(av_gesture *g, const av_model *model, const av_controller *ctl,
                      const av_library *lib, av_error *err);

#endif
