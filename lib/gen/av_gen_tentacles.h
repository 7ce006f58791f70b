/* av_gen_tentacles: the "tentacles" preset, a non-humanoid that gestures.
 *
 * The paper's demonstration that a motion library need not be human (§9.2):
 * a body with eight tentacles, each a chain of four joints ending in a tip
 * (Tentacle1_Tip .. Tentacle8_Tip), whose tips make gesture-like strokes and
 * holds. The library is built with the eight tips as its effectors, so the
 * kinematic parameters are averaged over them (lib/README.md, "Motion").
 */
#ifndef AV_GEN_TENTACLES_H
#define AV_GEN_TENTACLES_H

#include "av_gen.h"

#define AV_TENTACLES 8
#define AV_TENTACLE_JOINTS 4 /* Tentacle<k>_1, _2, _3, _Tip */

/* Appends the preset's clips to `set` (av_gen_generate calls it). */
int av_gen_tentacles(const av_gen_options *opt, av_gen_set *set, av_error *err);

#endif
