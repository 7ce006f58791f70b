/* av_gesture: one speaker's gesture controller, online.
 *
 * The whole online method for one voice (lib/README.md, "Two layers, two phases"): Opus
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
 * Beyond prosody (lib/README.md, "Additional inputs"): a keyword or a user's
 * request asks for one of the controller's semantic gestures (av_gesture_request);
 * the label is served at the very next decision point — the current segment's next
 * interruption frame or its end, whichever comes first — by entering the
 * best-fitting instance at f'_start (av_semantic.h), so the gesture blends in and
 * its stroke lands close to the word. A request always wins that decision; a
 * keyword wins unless every member costs more than `keyword_cost` above the best
 * plain choice (then it waits for the next decision, until it is `keyword_expiry_s`
 * old). An entered gesture plays on through its stroke segment before the policy
 * may leave it. The tone (av_gesture_set_style) blends the controller's per-tone
 * value tables.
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
    double keyword_cost;    /* C_sem of a keyword label (default 20; requests: infinite) */
    double keyword_expiry_s;/* a keyword not served this long after its word is dropped
                             * (default 1.5) */
    double belief_sharpness;/* β: the policy acts on α^β / Σ α^β (default
                             * AV_BELIEF_SHARPNESS; 1 = the belief as filtered, the paper's) */
    int loop_guard;         /* 1: no cycle of up to 6 segments is entered a third time in a
                             * row (av_loop_guard.h; default); 0: the paper's policy */
} av_gesture_options;

/* The filtered belief over a few states is diffuse (its largest share is
 * often under one half); the expected value Σ α Q of such a belief favours
 * segments that hedge between the states, which is neither fast nor slow
 * motion, so the hands stop following the speech. Sharpening towards the
 * most likely state (β → ∞ is the POMDP "most likely state" heuristic)
 * makes the policy commit; a finite β keeps the second-best state's say
 * when the two are close, which the MLS extreme loses (it loops: one
 * segment dozens of times). lib/README.md §6 gives the measured effect. */
#define AV_BELIEF_SHARPNESS 8.0

#define AV_GESTURE_OPTIONS_DEFAULT {0.15, 1, 16000, 0.3, 20.0, 1.5, AV_BELIEF_SHARPNESS, 1}

/* Where a label comes from (av_gesture_request). */
#define AV_GESTURE_SRC_KEYWORD 1u
#define AV_GESTURE_SRC_REQUEST 2u

/* Event flags: the bits of the protocol's 0x81 events (proto/PROTOCOL.md). */
#define AV_GESTURE_EV_SPEAKING (1u << 0)
#define AV_GESTURE_EV_INTERRUPT (1u << 1)  /* left the previous segment at an interruption frame */
#define AV_GESTURE_EV_KEYWORD (1u << 2)    /* entered for a spoken keyword */
#define AV_GESTURE_EV_REQUESTED (1u << 3)  /* entered for a request */

/* A decision: from start_s on, play `segment` from clip frame `frame`. */
typedef struct av_gesture_event {
    int segment;
    int frame;           /* frame within the segment it starts at (0 = its first) */
    double start_s;      /* stream time it starts playing */
    double decided_s;    /* stream time the decision was made */
    int speaking;        /* audio was arriving when it was decided */
    unsigned flags;      /* AV_GESTURE_EV_* */
    int gesture;         /* the controller's gesture index it satisfied, -1: none */
    double stroke_s;     /* for a satisfying event: stream time its stroke starts */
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
/* A lost packet of duration_s at stream time t, concealed from the next
 * packet's in-band FEC (next, fed afterwards as usual) or, next NULL, by
 * Opus PLC (RTP ingest). */
int av_gesture_feed_opus_lost(av_gesture *g, const unsigned char *next, int next_len,
                              double duration_s, double t, av_error *err);
/* PCM at opt->rate starting at stream time t (pitch from our tracker). */
int av_gesture_feed_pcm(av_gesture *g, const float *pcm, size_t n, double t, av_error *err);
/* End of a talk spurt: finishes its last syllable now. */
void av_gesture_end_of_talk(av_gesture *g);

/* Makes every decision due by stream time `now` (those whose segment starts
 * by now + look_ahead); writes up to max events; returns how many. Call it
 * often (every 10-20 ms); a decision never waits for audio. */
int av_gesture_advance(av_gesture *g, double now, av_gesture_event *out, int max);
/* The stream time from which av_gesture_advance() has something to do that
 * no audio asked for: the next decision's deadline, or the end of the
 * talk spurt's silence grace if that comes first; -INFINITY before the first
 * decision. Calling advance after each packet fed and otherwise only once
 * `now` has reached this makes exactly the decisions, at exactly the times,
 * that calling it on every tick does (tests/unit/test_gesture_due.c):
 * in silence the belief's steps are the same whenever they are pushed. */
double av_gesture_next_due(const av_gesture *g);

/* Asks for one of `gestures` (n controller gesture indices,
 * av_controller_gesture_find) at stream time t (the word's end, or now for a
 * request). source: AV_GESTURE_SRC_KEYWORD or AV_GESTURE_SRC_REQUEST. A new
 * label replaces a pending one. Fails on an empty set, an index out of
 * range, or a controller without gestures. */
int av_gesture_request(av_gesture *g, const int *gestures, int n, unsigned source, double t,
                       av_error *err);
/* The tone: weights per tone index (n = av_controller_tone_count); they are
 * normalised to the unit vector d, and the value tables are blended as
 * V = Σ_m d(m) V^m / Σ_m d(m) (the normalisation keeps the transition cost's
 * weight; for one tone it is exactly V^m). All zeros = neutral. Negative or
 * non-finite weights are refused. */
int av_gesture_set_style(av_gesture *g, const double *weights, int n, av_error *err);
/* 1 while a label waits for its gesture. */
int av_gesture_label_pending(const av_gesture *g);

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
