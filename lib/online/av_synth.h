/* av_synth: synthesizing animation for a whole recording, offline or online.
 *
 * The offline path (paper §7.1) knows the whole utterance: syllables → time
 * grid → φ → CRF forward-backward γ_t → dynamic programming over (segment,
 * frame). The online path (paper §7.2) runs the daemon's own per-speaker
 * controller (av_gesture) on the recording fed in 20 ms pieces at their
 * times, exactly as live audio would arrive. Both give a list of plays, which
 * av_synth_render turns into a BVH on the library's skeleton.
 */
#ifndef AV_SYNTH_H
#define AV_SYNTH_H

#include <stddef.h>
#include "av_bvh.h"
#include "av_controller.h"
#include "av_dpsynth.h"
#include "av_gesture.h"
#include "av_library.h"
#include "av_model.h"
#include "av_variety.h"

/* Syllables of a recording (PCM at `rate`), with our pitch tracker. */
int av_synth_syllables(const float *pcm, size_t n, int rate, av_syllable **syl, int *nsyl,
                       av_error *err);

int av_synth_offline(const av_model *m, const av_controller *ctl, const av_library *lib,
                     const float *pcm, size_t n, int rate, av_play **plays, int *nplays,
                     av_error *err);

int av_synth_online(const av_model *m, const av_controller *ctl, const av_library *lib,
                    const float *pcm, size_t n, int rate, double look_ahead_s,
                    av_play **plays, int *nplays, av_error *err);

/* The online path with the additional inputs (lib/README.md, "Additional inputs"):
 * a tone (the weights of av_gesture_set_style, NULL = neutral) and labels fed at
 * their times (a keyword spotter's output, or requests). The events are returned
 * too (malloc'd; NULL events: not wanted), for measuring when strokes land. */
typedef struct av_synth_label {
    double t;              /* stream time: the word's end, or the request */
    unsigned source;       /* AV_GESTURE_SRC_KEYWORD or _REQUEST */
    int n;
    const int *gestures;   /* controller gesture indices */
} av_synth_label;

typedef struct av_synth_online_opts {
    double look_ahead_s;
    const av_gesture_options *gesture; /* NULL: the defaults (look_ahead_s, the
                                        * PCM tracker and the rate always apply) */
    const double *style;   /* av_controller_tone_count weights, or NULL */
    const av_synth_label *labels; /* sorted by t */
    int nlabels;
} av_synth_online_opts;

int av_synth_online_ex(const av_model *m, const av_controller *ctl, const av_library *lib,
                       const float *pcm, size_t n, int rate, const av_synth_online_opts *o,
                       av_play **plays, int *nplays, av_gesture_event **events, int *nevents,
                       av_error *err);

/* Variety of the plays (av_variety.h): a play that continues the previous
 * one's segment where it stopped counts as one play with it. */
void av_synth_variety(const av_play *plays, int nplays, double step, double window_s,
                      av_variety *out);

/* Frames of the plays, in order, from the library's clips (DIR/clips/...):
 * a BVH on the first clip's skeleton. Every clip must share that skeleton.
 * Across each transition the pose held at the switch is blended into the
 * new play over AV_SYNTH_BLEND_S, as the web client shows it (angles
 * interpolated by their shortest difference), so the file is what a viewer
 * sees and its hand speed has no one-frame jumps the client never shows. A
 * play that continues the previous one frame by frame in the same clip (a
 * natural successor, a DP continuation) has no jump and is not blended. */
#define AV_SYNTH_BLEND_S 0.2 /* client-web/js/figures.js BLEND_S */
int av_synth_render(const av_library *lib, const char *library_dir, const av_play *plays,
                    int nplays, av_bvh *out, av_error *err);

#endif
