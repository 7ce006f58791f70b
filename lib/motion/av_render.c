/* av_render: the stick-figure contact sheet (see av_render.h), drawn with
 * cairo: anti-aliased round-capped bones, joint dots, the floor, labels; the
 * PNG is cairo's too. */
#include "av_render.h"
#include "av_fileio.h"
#include "av_fk.h"

#include <cairo.h>
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct rgb {
    uint8_t r, g, b;
} rgb;

static void set_colour(cairo_t *cr, rgb c)
{
    cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

/* A bone of radius r from a to b (round caps), or a dot when they coincide. */
static void capsule(cairo_t *cr, double ax, double ay, double bx, double by, double r, rgb c)
{
    set_colour(cr, c);
    if (ax == bx && ay == by) {
        cairo_new_path(cr);
        cairo_arc(cr, ax, ay, r, 0, 2 * M_PI);
        cairo_fill(cr);
        return;
    }
    cairo_set_line_width(cr, 2 * r);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_move_to(cr, ax, ay);
    cairo_line_to(cr, bx, by);
    cairo_stroke(cr);
}

static void label(cairo_t *cr, double x, double y, double size, const char *text)
{
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
    cairo_set_source_rgb(cr, 0.45, 0.45, 0.45);
    cairo_move_to(cr, x, y);
    cairo_show_text(cr, text);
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

static void draw_view(cairo_t *cr, const av_bvh *b, double (*pos)[3], const view *v,
                      bone *bones, const char *name)
{
    cairo_save(cr);
    cairo_rectangle(cr, v->x0, v->y0, v->size, v->size);
    cairo_clip(cr);
    double fx, fy, gx, gy;
    double left[3] = {v->centre - 1e3, v->floor_y, v->centre - 1e3};
    double right[3] = {v->centre + 1e3, v->floor_y, v->centre + 1e3};
    project(v, left, &fx, &fy);
    project(v, right, &gx, &gy);
    rgb floor_c = {190, 190, 190};
    capsule(cr, fx, fy, gx, gy, 0.7, floor_c);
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
        capsule(cr, ax, ay, bx, by, r, c);
        if (!b->joints[j].is_end_site)
            capsule(cr, bx, by, bx, by, r * 1.25, darker(c));
    }
    double fs = fmax(8, v->size / 22.0);
    label(cr, v->x0 + v->size - 3.2 * fs, v->y0 + v->size - 0.5 * fs, fs, name);
    cairo_restore(cr);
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

/* The drawn surface (RGB24: 0x00RRGGBB words) into the image's bytes. */
static void copy_pixels(cairo_surface_t *surf, av_image *img)
{
    cairo_surface_flush(surf);
    const unsigned char *data = cairo_image_surface_get_data(surf);
    int stride = cairo_image_surface_get_stride(surf);
    for (int y = 0; y < img->h; y++) {
        const uint32_t *row = (const uint32_t *)(data + (size_t)y * stride);
        uint8_t *p = img->rgb + (size_t)y * img->w * 3;
        for (int x = 0; x < img->w; x++, p += 3) {
            p[0] = (uint8_t)(row[x] >> 16);
            p[1] = (uint8_t)(row[x] >> 8);
            p[2] = (uint8_t)row[x];
        }
    }
}

static void draw_sheet(cairo_t *cr, const av_bvh *b, const int *frames, int nframes, int cell,
                       int cols, int gap, double (*pos)[3], double (*rot)[9], bone *bones)
{
    cairo_set_source_rgb(cr, 215 / 255.0, 215 / 255.0, 215 / 255.0); /* gaps */
    cairo_paint(cr);
    double centre[3], extent, floor_y;
    fit(b, frames, nframes, pos, rot, centre, &extent, &floor_y);
    double scale = extent > 0 ? 0.88 * cell / extent : 1;
    for (int i = 0; i < nframes; i++) {
        int cx = gap + (i % cols) * (2 * cell + gap), cy = gap + (i / cols) * (cell + gap);
        double bg = AV_RENDER_BACKGROUND / 255.0;
        cairo_set_source_rgb(cr, bg, bg, bg);
        cairo_rectangle(cr, cx, cy, 2 * cell, cell);
        cairo_fill(cr);
        av_fk_frame(b, frames[i], pos, rot);
        view front = {cx, cy, cell, 0, 2, 1, centre[0], floor_y, scale};
        view side = {cx + cell, cy, cell, 2, 0, -1, centre[2], floor_y, scale};
        draw_view(cr, b, pos, &front, bones, "front");
        draw_view(cr, b, pos, &side, bones, "side");
        rgb sep = {215, 215, 215};
        capsule(cr, cx + cell, cy, cx + cell, cy + cell, 0.5, sep);
        char text[32];
        snprintf(text, sizeof text, "frame %d", frames[i]);
        double fs = fmax(8, cell / 20.0);
        label(cr, cx + 0.4 * fs, cy + 1.2 * fs, fs, text);
    }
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
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, img->w, img->h);
    int rc = img->rgb && pos && rot && bones &&
             cairo_surface_status(surf) == CAIRO_STATUS_SUCCESS
                 ? 0 : av_error_set(err, "render: out of memory for %d x %d", img->w, img->h);
    if (rc == 0) {
        cairo_t *cr = cairo_create(surf);
        draw_sheet(cr, b, frames, nframes, cell, cols, gap, pos, rot, bones);
        if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
            rc = av_error_set(err, "render: cairo: %s", cairo_status_to_string(cairo_status(cr)));
        cairo_destroy(cr);
        if (rc == 0)
            copy_pixels(surf, img);
    }
    cairo_surface_destroy(surf);
    free(pos);
    free(rot);
    free(bones);
    if (rc != 0)
        av_image_free(img);
    return rc;
}

/* ==== PNG ==== */

typedef struct png_buf {
    unsigned char *data;
    size_t len, cap;
} png_buf;

static cairo_status_t png_append(void *closure, const unsigned char *data, unsigned int n)
{
    png_buf *b = closure;
    if (b->len + n > b->cap) {
        size_t cap = (b->len + n) * 2;
        unsigned char *d = realloc(b->data, cap);
        if (!d)
            return CAIRO_STATUS_NO_MEMORY;
        b->data = d;
        b->cap = cap;
    }
    memcpy(b->data + b->len, data, n);
    b->len += n;
    return CAIRO_STATUS_SUCCESS;
}

int av_image_write_png(const av_image *img, const char *path, av_error *err)
{
    if (img->w < 1 || img->h < 1)
        return av_error_set(err, "%s: an empty image (%d x %d)", path, img->w, img->h);
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, img->w, img->h);
    if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) {
        cairo_surface_destroy(surf);
        return av_error_set(err, "%s: out of memory for %d x %d", path, img->w, img->h);
    }
    unsigned char *data = cairo_image_surface_get_data(surf);
    int stride = cairo_image_surface_get_stride(surf);
    for (int y = 0; y < img->h; y++) {
        uint32_t *row = (uint32_t *)(data + (size_t)y * stride);
        const uint8_t *p = img->rgb + (size_t)y * img->w * 3;
        for (int x = 0; x < img->w; x++, p += 3)
            row[x] = (uint32_t)p[0] << 16 | (uint32_t)p[1] << 8 | p[2];
    }
    cairo_surface_mark_dirty(surf);
    png_buf buf = {0};
    cairo_status_t st = cairo_surface_write_to_png_stream(surf, png_append, &buf);
    cairo_surface_destroy(surf);
    int rc = st == CAIRO_STATUS_SUCCESS ? av_file_write_atomic(path, buf.data, buf.len, err)
                                        : av_error_set(err, "%s: PNG: %s", path,
                                                       cairo_status_to_string(st));
    free(buf.data);
    return rc;
}

void av_image_free(av_image *img)
{
    free(img->rgb);
    memset(img, 0, sizeof *img);
}
