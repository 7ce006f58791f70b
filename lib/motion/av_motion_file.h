/* av_motion_file: any motion file the project reads, as a BVH.
 *
 * Motion comes as BVH (most mocap, our libraries) or as a ZEGGS NumPy array
 * (.npy, av_zeggs.h). Every tool that takes motion — library build, model
 * training, render, the tests and benchmarks — loads it through here, so a
 * .npy take is accepted wherever a .bvh is. The format is chosen by the file
 * name's extension (case-insensitive); anything else is read as BVH, whose
 * parser then names the problem.
 */
#ifndef AV_MOTION_FILE_H
#define AV_MOTION_FILE_H

#include "av_bvh.h"

/* 1 when the name ends in an extension we read as motion (.bvh, .npy). */
int av_motion_file_is(const char *name);
/* 1 when the file is a BVH as is (its bytes can be served unchanged). */
int av_motion_file_is_bvh(const char *name);
int av_motion_load(av_bvh *bvh, const char *path, av_error *err);

#endif
