/* av_humanoid: the project's own humanoid skeleton, its joint limits, and the
 * checks that say a clip on it looks human.
 *
 * The default motion library (issue 7) is authored in code on this skeleton:
 * 19 joints, centimetres, Y up, facing +Z, the character's left on +X, arms
 * hanging in the rest pose (so zero arm angles are a relaxed stance), 30 fps.
 * Animation is written in anatomical terms (shoulder flexion, abduction,
 * humeral twist, elbow flexion, pronation, ...) and mapped here to BVH
 * channels; the right side mirrors the left (negated Y and Z rotations). Arm
 * poses can be given as a hand target with the two-bone inverse kinematics
 * below; the legs are always solved so that the feet stay planted.
 *
 * What "looks human" means is checked on the BVH itself, through forward
 * kinematics, so the same check serves the generator and the tests:
 *  - joint limits: every rotation channel within the table in av_humanoid.c
 *    (documented per joint there), the pelvis within a small box;
 *  - smoothness: per frame, no channel turns more than AV_HUMANOID_MAX_STEP_DEG,
 *    no hand moves more than AV_HUMANOID_MAX_HAND_STEP_CM, and the hands'
 *    second difference stays under AV_HUMANOID_MAX_HAND_ACCEL_CM (bounds set
 *    below the real co-speech take's maxima: 19 deg, 8.4 cm, 2.6 cm);
 *  - no arm through the body: the wrists, fingertips and forearm midpoints
 *    stay outside a capsule of radius AV_HUMANOID_TORSO_RADIUS_CM around the
 *    spine, from the pelvis to the neck.
 */
#ifndef AV_HUMANOID_H
#define AV_HUMANOID_H

#include "av_bvh.h"

/* Anatomical degrees of freedom of one arm (degrees; signs the same for both
 * sides). */
enum {
    AV_ARM_CLAV_ELEV,     /* clavicle elevation (+ up: a shrug) */
    AV_ARM_CLAV_PROTRACT, /* clavicle protraction (+ forward) */
    AV_ARM_FLEX,          /* shoulder flexion (+ arm raised forward) */
    AV_ARM_ABD,           /* shoulder abduction (+ arm raised sideways) */
    AV_ARM_TWIST,         /* humeral rotation (+ internal: forearm toward the belly) */
    AV_ARM_ELBOW,         /* elbow flexion (0 straight) */
    AV_ARM_PRON,          /* forearm pronation (+ palm down, - palm up, 0 thumb up) */
    AV_ARM_WRIST_FLEX,    /* wrist flexion (+ toward the palm) */
    AV_ARM_WRIST_DEV,     /* wrist deviation (+ toward the thumb) */
    AV_ARM_NDOF
};

/* The trunk and head, in channel terms (degrees, cm): X = flexion forward,
 * Z = lateral bend (+ toward the character's right), Y = twist (+ turns the
 * face toward the character's left). */
enum {
    AV_BODY_HIPS_X, AV_BODY_HIPS_Y, AV_BODY_HIPS_Z, /* pelvis offset from the rest stance, cm */
    AV_BODY_HIPS_RX, AV_BODY_HIPS_RY, AV_BODY_HIPS_RZ,
    AV_BODY_SPINE_RX, AV_BODY_SPINE_RY, AV_BODY_SPINE_RZ,
    AV_BODY_CHEST_RX, AV_BODY_CHEST_RY, AV_BODY_CHEST_RZ,
    AV_BODY_NECK_RX, AV_BODY_NECK_RY, AV_BODY_NECK_RZ,
    AV_BODY_HEAD_RX, AV_BODY_HEAD_RY, AV_BODY_HEAD_RZ,
    AV_BODY_NDOF
};

enum { AV_SIDE_LEFT, AV_SIDE_RIGHT };

typedef struct av_humanoid_pose {
    double body[AV_BODY_NDOF];
    double arm[2][AV_ARM_NDOF]; /* [AV_SIDE_LEFT], [AV_SIDE_RIGHT] */
} av_humanoid_pose;

#define AV_HUMANOID_FPS 30
#define AV_HUMANOID_MAX_STEP_DEG 15.0
#define AV_HUMANOID_MAX_HAND_STEP_CM 7.0
#define AV_HUMANOID_MAX_HAND_ACCEL_CM 2.5
#define AV_HUMANOID_TORSO_RADIUS_CM 12.0

/* A relaxed standing pose: arms hanging, elbows soft. */
void av_humanoid_rest_pose(av_humanoid_pose *p);

/* An empty clip on the skeleton with nframes frames at 30 fps (all zero). */
int av_humanoid_skeleton(av_bvh *bvh, int nframes, av_error *err);

/* Writes a pose into frame `frame` of a clip made by av_humanoid_skeleton,
 * solving the legs so that the feet stay where they are in the rest stance. */
void av_humanoid_set_frame(av_bvh *bvh, int frame, const av_humanoid_pose *p);

/* Two-bone inverse kinematics: sets the shoulder (flexion, abduction, twist)
 * and elbow angles of arm[] so that the wrist reaches `target` (cm, in the
 * chest's frame, origin at the Chest joint; x toward the character's left),
 * with the elbow turned out of its hanging position by `swivel_deg` (+ out,
 * away from the body). Uses arm[]'s clavicle angles. A target out of reach is
 * pulled in along the shoulder-target line, leaving the elbow bent at least
 * `min_elbow_deg`. Returns the distance (cm) the wrist misses the target by. */
double av_humanoid_arm_ik(int side, const double target[3], double swivel_deg,
                          double min_elbow_deg, double arm[AV_ARM_NDOF]);

/* Wrist position (cm, chest frame) of an arm pose: forward kinematics of the
 * chain that av_humanoid_arm_ik inverts. */
void av_humanoid_arm_fk(int side, const double arm[AV_ARM_NDOF], double wrist[3]);

/* Joint limits of one joint, by name (both sides): the allowed range of its
 * X, Y and Z rotation channels in degrees. Returns -1 for an unknown joint. */
int av_humanoid_limits(const char *joint, double lo[3], double hi[3]);

/* What av_humanoid_check measured: the worst value of each property. */
typedef struct av_humanoid_report {
    double limit_excess_deg;  /* largest excursion beyond a joint limit (0 = none) */
    double pelvis_excess_cm;  /* same for the pelvis box */
    double max_step_deg;      /* largest per-frame channel change */
    double max_hand_step_cm;  /* largest per-frame hand displacement */
    double max_hand_accel_cm; /* largest hand second difference */
    double min_clearance_cm;  /* smallest distance from the spine of a checked arm point */
    int worst_frame;          /* frame of the first failure, -1 if none */
} av_humanoid_report;

/* Checks a clip (on this skeleton, found by joint names) against the limits
 * and bounds above. Returns 0 if it passes; otherwise -1 with err naming the
 * clip (`name`), the frame, the joint and the property. `rep` (may be NULL)
 * gets the measured figures either way. */
int av_humanoid_check(const av_bvh *bvh, const char *name, av_humanoid_report *rep,
                      av_error *err);

#endif
