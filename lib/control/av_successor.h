/* av_successor: the successor cost S — how much a transition hurts.
 *
 * Segments may only be entered at their first frame and left at their last
 * frame or at one of their interruption frames (paper §7.1). S prices each
 * such transition (lib/README.md, "Control layer"):
 *   - continuing the same segment: 0;
 *   - at the last frame of a: D_s-p(a, b) = D_seg(next(a), b) + D_seg(a, prev(b)),
 *     i.e. how unlike the true successor of a is b, and the true predecessor
 *     of b is a; a clip end (no next/prev) is priced by the pose jump instead,
 *     plus a fixed `missing_neighbour` cost;
 *   - at an interruption frame f of a: D_int(a, f, b) = the pose jump from
 *     frame f of a to the first frame of b, plus `interrupt_penalty`.
 * D_seg(a, b) compares length, initial pose and the log velocity/displacement
 * signature. Poses are compared on the hands and the two joints above each
 * (the arms), as the mean joint distance in metres.
 */
#ifndef AV_SUCCESSOR_H
#define AV_SUCCESSOR_H

#include "av_library.h"

typedef struct av_succ_params {
    double w_length;          /* per unit of |Δ log duration|                  */
    double w_pose;            /* per metre of mean joint distance              */
    double w_signature;       /* per unit of |Δ log velocity| + |Δ log extent| */
    double interrupt_penalty; /* added to every D_int                          */
    double missing_neighbour; /* added where a clip end has no true neighbour  */
} av_succ_params;

#define AV_SUCC_DEFAULTS {0.5, 60.0, 0.5, 4.0, 1.0} /* tuned on the BEAT2 held-out quarter: bench_quality */

/* A segment's end points: its interruption frames (distinct, after its first
 * frame) and its last frame, in order. */
#define AV_MAX_ENDPOINTS (AV_NINTERRUPT + 1)

typedef struct av_succ {
    const av_library *lib;
    av_succ_params p;
    int fdim;           /* pose feature size: 3 × compared joints */
    int *nend;          /* nseg: number of end points (1..AV_MAX_ENDPOINTS) */
    int *end_frame;     /* nseg × AV_MAX_ENDPOINTS: clip frame of each end point */
    float *first_pose;  /* nseg × fdim */
    float *end_pose;    /* nseg × AV_MAX_ENDPOINTS × fdim */
    int joints[3 * AV_MAX_EFFECTORS]; /* the compared joints (or effector slots) */
    int by_effector;    /* 1: joints[] are effector slots (clips differ in skeleton) */
} av_succ;

int av_succ_init(av_succ *s, const av_library *lib, const av_succ_params *p, av_error *err);
void av_succ_free(av_succ *s);

double av_succ_dseg(const av_succ *s, int a, int b);
/* S(a, end point k, b) for switching into b (the last end point uses D_s-p).
 * A segment is never interrupted into its own start (INFINITY): in the
 * paper's S a slow segment can do that for the price of a small pose jump,
 * and the policy then restarts it again and again, a stutter no person
 * makes (lib/README.md, "Control layer"). Replaying it from its end is left to
 * D_s-p as in the paper. */
double av_succ_switch(const av_succ *s, int a, int k, int b);
/* Mean joint distance (m) between end point k of a and the first frame of b. */
double av_succ_pose_jump(const av_succ *s, int a, int k, int b);

/* The compared pose at any frame of a clip (fdim floats), and the mean
 * joint distance (m) between two such poses: for entering a segment
 * mid-way (semantic gestures, av_semantic.h). */
void av_succ_pose_at(const av_succ *s, int clip, int frame, float *out);
double av_succ_pose_distance(const av_succ *s, const float *a, const float *b);

/* Sub-segment lengths in inference steps of Δ = step_s seconds, for every
 * (segment, end point): ell is nseg × AV_MAX_ENDPOINTS, 0 for unused slots.
 * ℓ = max(1, round(frames × frame_time / Δ)) (lib/README.md, "Time grid"). */
void av_succ_lengths(const av_succ *s, double step_s, int *ell);

#endif
