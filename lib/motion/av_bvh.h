/* av_bvh: reading and writing Biovision Hierarchy (BVH) motion files.
 *
 * BVH is the lingua franca of motion capture and of our clients: libraries are
 * sets of BVH clips, and synthesized animation is written back as BVH. The
 * reader accepts any hierarchy depth, any subset and order of the six channels
 * on any joint, End Sites, CRLF or LF, tabs or spaces, any frame time and any
 * number of frames; every error names the file, the line and what was expected.
 * The writer writes back what was read (round trip to 1e-6).
 *
 * Conventions (those of three.js' BVHLoader and Blender): a joint's local
 * transform is T · R, where T is its OFFSET with any position channels
 * replacing the matching axis, and R is the product of its rotation channels
 * in the order listed (intrinsic), angles in degrees.
 */
#ifndef AV_BVH_H
#define AV_BVH_H

#include <stddef.h>
#include <stdint.h>
#include "av_error.h"

enum av_bvh_channel {
    AV_CH_XPOS, AV_CH_YPOS, AV_CH_ZPOS, AV_CH_XROT, AV_CH_YROT, AV_CH_ZROT
};

typedef struct av_bvh_joint {
    char *name;          /* End Sites are named "<parent>_End" */
    int parent;          /* -1 for the root; parents come before children */
    int is_end_site;
    double offset[3];
    int nchannels;       /* 0..6 */
    uint8_t channel[6];  /* enum av_bvh_channel, in file order */
    int first_channel;   /* column of the first channel in a frame row */
} av_bvh_joint;

typedef struct av_bvh {
    int njoints;         /* including End Sites, in file (depth-first) order */
    av_bvh_joint *joints;
    int nchannels;       /* columns per frame */
    int nframes;
    double frame_time;   /* seconds */
    double *motion;      /* nframes × nchannels, row-major */
} av_bvh;

/* Parses BVH text; `name` is used in error messages (usually the path). */
int av_bvh_parse(av_bvh *bvh, const char *text, size_t len, const char *name, av_error *err);
int av_bvh_load(av_bvh *bvh, const char *path, av_error *err);
/* Serialises to a malloc'd NUL-terminated string. */
char *av_bvh_format(const av_bvh *bvh, size_t *len);
/* Writes the file atomically. */
int av_bvh_save(const av_bvh *bvh, const char *path, av_error *err);
void av_bvh_free(av_bvh *bvh);

/* Index of the joint with that exact name, or -1. */
int av_bvh_find_joint(const av_bvh *bvh, const char *name);
const char *av_bvh_channel_name(int channel);

#endif
