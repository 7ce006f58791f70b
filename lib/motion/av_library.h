/* av_library: a motion library, the control layer's vocabulary.
 *
 * A library is the segments (gesture phases) of one or more BVH clips, each
 * with its kinematic parameters, interruption frames and neighbours in its
 * clip, plus the pose vectors the transition costs compare. It is stored as a
 * directory, so that a server can hand clients the very clips it refers to:
 *
 *   DIR/library.avl    the binary library (av_binfile container, kind "LIBR";
 *                      each record laid out by one field table in av_library.c)
 *   DIR/manifest.json  what a client needs: clips, fps, segment → clip/frames
 *   DIR/clips/NAME.bvh the clips, byte-for-byte copies of the inputs
 *
 * Clips are addressed by name (their file's stem, made unique). A library is
 * normalised with W, B (av_norm): its own corpus's by default, or those of the
 * model it will be used with (lib/README.md, "Motion").
 */
#ifndef AV_LIBRARY_H
#define AV_LIBRARY_H

#include <stdint.h>
#include "av_kinematics.h"
#include "av_segment.h"

#define AV_LIBRARY_VERSION 1
#define AV_LIBRARY_FILE "library.avl"
#define AV_LIBRARY_MANIFEST "manifest.json"

typedef struct av_clip {
    char *name;          /* unique within the library */
    char *file;          /* relative to the library directory: "clips/NAME.bvh" */
    char *source;        /* the path it was built from (provenance) */
    int nframes;
    double frame_time;
    int njoints;
    double unit_scale;   /* metres per file unit */
    double threshold;    /* τ used for this clip, m/s */
    int first_segment, nsegments;
    int pose_dim;        /* 3 × njoints */
    float *pose;         /* nframes × pose_dim (m, body frame, relative to root) */
    int *joint_parent;   /* njoints: parent joint index, -1 for the root */
    int neff;            /* hand-like end effectors the parameters were measured on */
    int effector[AV_MAX_EFFECTORS];
} av_clip;

typedef struct av_lib_segment {
    int clip;
    int first, last;            /* frames of the clip, inclusive */
    int active;                 /* stroke/retraction (1) or hold (0) */
    int interrupt[AV_NINTERRUPT];
    int next, prev;             /* neighbours in the clip, -1 at its ends */
    double raw[AV_NPARAMS];     /* log-scale kinematic parameters */
    double param[AV_NPARAMS];   /* normalised: W · raw + B */
} av_lib_segment;

typedef struct av_library_options {
    av_traj_options traj;
    av_seg_options seg;
    double smooth_sigma_s;      /* position smoothing before differencing */
    const av_norm *norm;        /* NULL: fit W, B (and h_rest) on this library */
    const char *name;           /* NULL: the output directory's name */
} av_library_options;

typedef struct av_library {
    char *name;
    int nclips;
    av_clip *clips;
    int nsegments;
    av_lib_segment *segments;
    av_norm norm;
    int norm_fitted;            /* 1 if W, B were fitted on this library */
    av_seg_options seg;         /* options it was built with */
} av_library;

/* Called after each clip: done of total, and the clip's path. */
typedef void (*av_progress_fn)(void *ud, int done, int total, const char *what);

/* Builds a library in memory from BVH files (directories are searched
 * recursively for *.bvh, in sorted order). */
int av_library_build(const char *const *inputs, int ninputs, const av_library_options *opt,
                     av_progress_fn progress, void *ud, av_library *lib, av_error *err);

/* Writes DIR/library.avl, DIR/manifest.json and copies the clips into
 * DIR/clips/; every file written atomically. */
int av_library_save(const av_library *lib, const char *dir, av_error *err);

/* Loads a library from its directory (or from the library.avl path itself). */
int av_library_load(av_library *lib, const char *path, av_error *err);
void av_library_free(av_library *lib);

/* Sum of frames and of seconds over clips. */
long av_library_frames(const av_library *lib);
double av_library_seconds(const av_library *lib);

/* Lists the motion files (*.bvh, *.npy: av_motion_file.h) under the given
 * files/directories (recursive, sorted). */
int av_collect_motion(const char *const *inputs, int ninputs, char ***paths, int *npaths,
                      av_error *err);
void av_free_paths(char **paths, int n);

#endif
