/* av_zeggs: ZEGGS motion arrays as BVH skeletons.
 *
 * The ZEGGS corpus (Ubisoft La Forge) publishes each take as a NumPy array
 * (T, 9, 7) at 60 fps: per joint its global position (metres, Y up, the actor
 * facing +Z) and its global rotation quaternion (x, y, z, w), for the upper
 * body: 0 hips, 1 spine, 2 chest, 3-5 right shoulder, elbow, wrist, 6-8 left
 * shoulder, elbow, wrist (parents 0←1←2←{3←4←5, 6←7←8}).
 *
 * Everything downstream (libraries, training, the web client) reads BVH, so
 * a take becomes a BVH with ZEGGS's own joint names: the hips carry position
 * and rotation channels, every other joint rotation channels (ZXY, the order
 * of the BEAT2 and Bandai-Namco files), angles in degrees and lengths in
 * centimetres (BVH's usual unit, detected as such downstream). A joint's
 * local rotation is its parent's global rotation inverted times its own
 * (R_local = R_parentᵀ R_joint); its OFFSET is the bone vector in the
 * parent's frame, R_parentᵀ (p_joint − p_parent), averaged over the take.
 * Where the published skeleton left joints out (ZEGGS's Spine1 and the
 * clavicles), that vector is not constant — it moves by several cm — so such
 * joints (spread above AV_ZEGGS_RIGID_M) also get position channels carrying
 * the exact vector per frame: forward kinematics of the BVH then gives back
 * every published position (tests/unit/test_npy.c). Each wrist gets an End Site continuing
 * its forearm by a quarter of the forearm's length, so viewers draw a hand.
 *
 * Errors name the file: not (T, 9, 7), fewer than 2 frames, a non-finite
 * number, or a quaternion far from unit length.
 */
#ifndef AV_ZEGGS_H
#define AV_ZEGGS_H

#include "av_bvh.h"
#include "av_npy.h"

#define AV_ZEGGS_JOINTS 9
#define AV_ZEGGS_FPS 60.0
#define AV_ZEGGS_RIGID_M 0.001 /* a bone moving less than this is rigid */

/* The BVH of one ZEGGS array; `name` is used in error messages. */
int av_zeggs_to_bvh(const av_npy *a, const char *name, av_bvh *out, av_error *err);
/* Loads FILE.npy and converts it. */
int av_zeggs_load(av_bvh *out, const char *path, av_error *err);
/* The largest distance (in the array's metres) between a joint's bone vector
 * at some frame and its mean over the take: how non-rigid the skeleton is. */
double av_zeggs_offset_spread(const av_npy *a);

#endif
