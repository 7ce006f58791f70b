/* av_render: the stick-figure contact sheet (see av_render.h). */
#include "av_render.h"
#include "av_fk.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Pixels ==== */

typedef struct rgb {
    uint8_t r, g, b;
} rgb;

static void blend(av_image *img, int x, int y, rgb c, double a)
{
    if (x < 0 || y < 0 || x >= img->w || y >= img->h || a <= 0)
        return;
    a = a > 1 ? 1 : a;
    uint8_t *p = img->rgb + ((size_t)y * img->w + x) * 3;
    p[0] = (uint8_t)lround(p[0] + a * (c.r - p[0]));
    p[1] = (uint8_t)lround(p[1] + a * (c.g - p[1]));
    p[2] = (uint8_t)lround(p[2] + a * (c.b - p[2]));
}

/* A segment of radius r (pixels), antialiased over its edge; a dot when the
 * two ends coincide. Clipped to the rectangle [x0, x1) x [y0, y1). */
static void capsule(av_image *img, double ax, double ay, double bx, double by, double r, rgb c,
                    int x0, int y0, int x1, int y1)
{
    int lx = (int)floor(fmin(ax, bx) - r - 1), hx = (int)ceil(fmax(ax, bx) + r + 1);
    int ly = (int)floor(fmin(ay, by) - r - 1), hy = (int)ceil(fmax(ay, by) + r + 1);
    lx = lx < x0 ? x0 : lx;
    ly = ly < y0 ? y0 : ly;
    hx = hx > x1 ? x1 : hx;
    hy = hy > y1 ? y1 : hy;
    double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    for (int y = ly; y < hy; y++)
        for (int x = lx; x < hx; x++) {
            double px = x + 0.5 - ax, py = y + 0.5 - ay;
            double t = len2 > 0 ? (px * dx + py * dy) / len2 : 0;
            t = t < 0 ? 0 : t > 1 ? 1 : t;
            double ex = px - t * dx, ey = py - t * dy;
            blend(img, x, y, c, r + 0.5 - sqrt(ex * ex + ey * ey));
        }
}

/* ==== Colours ==== */

static const rgb LEFT = {40, 90, 210}, RIGHT = {210, 50, 40}, CENTRE = {70, 70, 70};
static const rgb PALETTE[8] = {{40, 90, 210}, {210, 50, 40}, {30, 150, 70}, {200, 130, 0},
                               {140, 60, 180}, {0, 150, 160}, {190, 60, 130}, {110, 110, 20}};

/* Left, right, the k-th of a numbered chain (Tentacle3_2 -> 3), or centre. */
static rgb joint_colour(const char *name)
{
    if (strstr(name, "Left") || strncmp(name, "L_", 2) == 0 || strstr(name, "_L"))
        return LEFT;
    if (strstr(name, "Right") || strncmp(name, "R_", 2) == 0 || strstr(name, "_R"))
        return RIGHT;
    for (const char *p = name; *p; p++)
        if (isdigit((unsigned char)*p)) {
            char *end;
            long k = strtol(p, &end, 10);
            if (*end == '_') /* a numbered chain, not Spine1 */
                return PALETTE[(k + 7) % 8];
            break;
        }
    return CENTRE;
}

static rgb darker(rgb c)
{
    rgb d = {(uint8_t)(c.r / 2), (uint8_t)(c.g / 2), (uint8_t)(c.b / 2)};
    return d;
}

/* ==== Views ==== */

typedef struct view {
    int x0, y0, size;        /* the cell on the image */
    int horiz;               /* world axis drawn left to right: 0 = x (front), 2 = z (side) */
    int depth;               /* world axis toward the viewer: 2 = z (front), 0 = -x (side) */
    double depth_sign;
    double centre, floor_y, scale; /* world -> pixels */
} view;

static void project(const view *v, const double p[3], double *sx, double *sy)
{
    *sx = v->x0 + v->size / 2.0 + (p[v->horiz] - v->centre) * v->scale;
    *sy = v->y0 + v->size - 0.06 * v->size - (p[1] - v->floor_y) * v->scale;
}

typedef struct bone {
    int joint;
    double depth;
} bone;

static int cmp_bone(const void *a, const void *b)
{
    double x = ((const bone *)a)->depth, y = ((const bone *)b)->depth;
    return x < y ? -1 : x > y;
}

static void draw_view(av_image *img, const av_bvh *b, double (*pos)[3], const view *v,
                      bone *bones)
{
    int x1 = v->x0 + v->size, y1 = v->y0 + v->size;
    double fx, fy, gx, gy;
    double left[3] = {v->centre - 1e3, v->floor_y, v->centre - 1e3};
    double right[3] = {v->centre + 1e3, v->floor_y, v->centre + 1e3};
    project(v, left, &fx, &fy);
    project(v, right, &gx, &gy);
    rgb floor_c = {190, 190, 190};
    capsule(img, fx, fy, gx, gy, 0.7, floor_c, v->x0, v->y0, x1, y1);
    int n = 0;
    for (int j = 0; j < b->njoints; j++) {
        if (b->joints[j].parent < 0)
            continue;
        int p = b->joints[j].parent;
        bones[n].joint = j;
        bones[n].depth = v->depth_sign * (pos[j][v->depth] + pos[p][v->depth]);
        n++;
    }
    qsort(bones, (size_t)n, sizeof *bones, cmp_bone);
    double r = fmax(1.5, v->size / 90.0);
    for (int i = 0; i < n; i++) {
        int j = bones[i].joint, p = b->joints[j].parent;
        double ax, ay, bx, by;
        project(v, pos[p], &ax, &ay);
        project(v, pos[j], &bx, &by);
        rgb c = joint_colour(b->joints[j].name);
        capsule(img, ax, ay, bx, by, r, c, v->x0, v->y0, x1, y1);
        if (!b->joints[j].is_end_site)
            capsule(img, bx, by, bx, by, r * 1.25, darker(c), v->x0, v->y0, x1, y1);
    }
}

/* One scale for every frame: the largest extent (height, width, depth) seen. */
static void fit(const av_bvh *b, const int *frames, int nframes, double (*pos)[3],
                double (*rot)[9], double centre[3], double *extent, double *floor_y)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int i = 0; i < nframes; i++) {
        av_fk_frame(b, frames[i], pos, rot);
        for (int j = 0; j < b->njoints; j++)
            for (int k = 0; k < 3; k++) {
                lo[k] = fmin(lo[k], pos[j][k]);
                hi[k] = fmax(hi[k], pos[j][k]);
            }
    }
    *floor_y = fmin(0, lo[1]);
    *extent = fmax(hi[1] - *floor_y, fmax(hi[0] - lo[0], hi[2] - lo[2]));
    for (int k = 0; k < 3; k++)
        centre[k] = 0.5 * (lo[k] + hi[k]);
}

int av_render_sheet(const av_bvh *b, const int *frames, int nframes,
                    const av_render_options *opt, av_image *img, av_error *err)
{
    memset(img, 0, sizeof *img);
    av_render_options d = AV_RENDER_OPTIONS_DEFAULT;
    int cell = opt && opt->cell > 0 ? opt->cell : d.cell;
    int cols = opt && opt->columns > 0 ? opt->columns : d.columns;
    if (nframes < 1 || b->njoints < 1)
        return av_error_set(err, "render: nothing to draw (%d frames, %d joints)", nframes,
                            b->njoints);
    for (int i = 0; i < nframes; i++)
        if (frames[i] < 0 || frames[i] >= b->nframes)
            return av_error_set(err, "render: frame %d is not in 0..%d", frames[i],
                                b->nframes - 1);
    cols = cols > nframes ? nframes : cols;
    int rows = (nframes + cols - 1) / cols, gap = 4;
    img->w = cols * (2 * cell + gap) + gap;
    img->h = rows * (cell + gap) + gap;
    img->rgb = malloc((size_t)img->w * img->h * 3);
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    bone *bones = malloc((size_t)b->njoints * sizeof *bones);
    if (!img->rgb || !pos || !rot || !bones) {
        free(pos);
        free(rot);
        free(bones);
        av_image_free(img);
        return av_error_set(err, "render: out of memory for %d x %d", img->w, img->h);
    }
    memset(img->rgb, 215, (size_t)img->w * img->h * 3); /* gaps */
    double centre[3], extent, floor_y;
    fit(b, frames, nframes, pos, rot, centre, &extent, &floor_y);
    double scale = extent > 0 ? 0.88 * cell / extent : 1;
    for (int i = 0; i < nframes; i++) {
        int cx = gap + (i % cols) * (2 * cell + gap), cy = gap + (i / cols) * (cell + gap);
        for (int y = cy; y < cy + cell; y++)
            memset(img->rgb + ((size_t)y * img->w + cx) * 3, AV_RENDER_BACKGROUND,
                   (size_t)2 * cell * 3);
        av_fk_frame(b, frames[i], pos, rot);
        view front = {cx, cy, cell, 0, 2, 1, centre[0], floor_y, scale};
        view side = {cx + cell, cy, cell, 2, 0, -1, centre[2], floor_y, scale};
        draw_view(img, b, pos, &front, bones);
        draw_view(img, b, pos, &side, bones);
        rgb sep = {215, 215, 215};
        capsule(img, cx + cell, cy, cx + cell, cy + cell, 0.5, sep, 0, 0, img->w, img->h);
    }
    free(pos);
    free(rot);
    free(bones);
    return 0;
}

void av_image_free(av_image *img)
{
    free(img->rgb);
    memset(img, 0, sizeof *img);
}
