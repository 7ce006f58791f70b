/* av_render: stick-figure pictures of BVH frames, for people to check motion.
 *
 * Numbers say whether a clip is smooth and within limits; only a picture
 * says whether it looks like a person. This draws frames of a clip through
 * forward kinematics as stick figures (bones as thick lines, joints as dots;
 * the character's left in blue, right in red, numbered chains such as
 * tentacles in their own colours), each frame as a front view (the figure
 * facing the viewer, its left on the picture's right) beside a side view
 * (seen from its right, facing right), several frames as a contact sheet,
 * all at one scale with the floor (y = 0) drawn, labelled with the frame and
 * the view. Bones nearer the viewer are drawn over farther ones. Drawing
 * (anti-aliased) and the PNG are cairo's.
 */
#ifndef AV_RENDER_H
#define AV_RENDER_H

#include <stdint.h>
#include "av_bvh.h"

typedef struct av_image {
    int w, h;
    uint8_t *rgb; /* w x h x 3, rows top to bottom */
} av_image;

typedef struct av_render_options {
    int cell;    /* pixels: each view is cell x cell (default 240) */
    int columns; /* frames per row of the sheet (default 4) */
} av_render_options;

#define AV_RENDER_OPTIONS_DEFAULT {240, 4}
#define AV_RENDER_BACKGROUND 250 /* grey level of the background */

/* Renders the given frames (each 0..nframes-1) of a clip into a new image. */
int av_render_sheet(const av_bvh *bvh, const int *frames, int nframes,
                    const av_render_options *opt, av_image *img, av_error *err);
void av_image_free(av_image *img);

/* Writes the image as a PNG (cairo), atomically. */
int av_image_write_png(const av_image *img, const char *path, av_error *err);

#endif
