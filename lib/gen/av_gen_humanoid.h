/* av_gen_humanoid: the "humanoid" preset, a speaker's gestures authored in code.
 *
 * Each clip is a short performance on the av_humanoid skeleton, keyed the way
 * an animator would: hand targets in gesture space (McNeill's centre and
 * periphery, at low, mid and high heights) solved to arm angles by IK at the
 * keys, joined by av_curve ease-in/ease-out segments; the forearm and wrist
 * follow the upper arm a few frames late (overlapping action); breathing,
 * weight shifts and slow hand drift are layered on top. The set holds:
 *  - idle_NN: standing, weight shifts, breathing, hands drifting or resting
 *    together in front;
 *  - beat_HAND_AMP_SPEED_NN: preparation, 3-7 beats (small, medium or large;
 *    slow or fast; low, mid or high; left, right or both hands), holds,
 *    retraction to rest;
 *  - present_HAND_NN (palm-up presentations), spread_both_NN (two-handed
 *    spreads), point_HAND_NN (deictic: forward, sideways, across), and the
 *    emblems wave_HAND_NN, shrug_NN, nod_NN (a head beat).
 * Every clip passes av_humanoid_check (joint limits, smoothness, arms clear
 * of the torso); a clip that would not is authored again from the next
 * attempt's seed, so any seed gives a valid set.
 */
#ifndef AV_GEN_HUMANOID_H
#define AV_GEN_HUMANOID_H

#include "av_gen.h"

/* Appends the preset's clips to `set` (av_gen_generate calls it). */
int av_gen_humanoid(const av_gen_options *opt, av_gen_set *set, av_error *err);

#endif
