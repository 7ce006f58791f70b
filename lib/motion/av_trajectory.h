/* av_trajectory: the hands' paths in the speaker's own frame, in metres.
 *
 * Gesture kinematics (lib/README.md, "Motion") are about the hands relative to the body:
 * a speaker who walks or turns does not "gesture". This module finds the hands
 * (or, for a non-humanoid, any set of hand-like end effectors) by name, runs
 * forward kinematics over a clip, and expresses every position in a frame that
 * follows the body: the root's horizontal translation is removed and the body's
 * facing (yaw) is turned to +Z. Units are converted to metres, detected from
 * the skeleton's size or given. It also keeps a per-frame pose vector (every
 * joint relative to the root, same frame) for the pose distances of the
 * control layer.
 */
#ifndef AV_TRAJECTORY_H
#define AV_TRAJECTORY_H

#include "av_bvh.h"

#define AV_MAX_EFFECTORS 16

typedef struct av_traj_options {
    const char *effectors; /* comma-separated joint names; NULL = find both hands */
    const char *root;      /* joint whose translation/yaw is removed; NULL = auto */
    double unit_scale;     /* metres per file unit; 0 = detect from skeleton size */
} av_traj_options;

typedef struct av_traj {
    int nframes;
    double dt;                      /* seconds per frame */
    int neff;
    int effector[AV_MAX_EFFECTORS]; /* joint indices */
    int root;                       /* joint index */
    double unit_scale;              /* metres per file unit used */
    double *pos;                    /* nframes × neff × 3 (x, y up, z forward) */
    int pose_dim;                   /* 3 × njoints */
    float *pose;                    /* nframes × pose_dim, relative to the root */
} av_traj;

int av_traj_compute(const av_bvh *bvh, const av_traj_options *opt, const char *name,
                    av_traj *traj, av_error *err);
void av_traj_free(av_traj *traj);

/* Finds the left and right hands by name (aliases: Hand_L, LeftHand, L_Wrist,
 * l_hand, mixamorig:LeftHand, ...). Returns 0 and the joint indices, or -1. */
int av_find_hands(const av_bvh *bvh, int *left, int *right);

/* The skeleton's size in file units: the longest bone path between two joints
 * (for a person, about their height, whatever the rest pose looks like). */
double av_skeleton_size(const av_bvh *bvh);

/* Metres per file unit guessed from the skeleton's size: metres, inches or
 * centimetres for a human-sized figure. */
double av_detect_unit_scale(const av_bvh *bvh);

#endif
