/* test_render: the PNG writer and the stick-figure renderer (both cairo's).
 * A written PNG reads back (cairo's reader) to the pixels written. A rendered
 * frame of a generated clip is not blank, shows the left (blue) and right
 * (red) sides in both views, is anti-aliased (blended edge pixels), carries
 * its labels, and a different pose renders differently. */
#include "av_test.h"
#include "av_gen.h"
#include "av_render.h"

#include <cairo.h>

/* Under LeakSanitizer (CI's unit run): fontconfig, which cairo's labels go
 * through, keeps a few hundred bytes of its configuration for the process's
 * life and drops the pointer; not ours to free. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:libfontconfig.so\n"; }

#include <stdint.h>

/* ==== PNG ==== */

/* A PNG file read back by cairo (its own reader, libpng-compatible): RGB
 * pixels, malloc'd, or NULL. */
static uint8_t *read_png(const char *path, int *w, int *h)
{
    cairo_surface_t *s = cairo_image_surface_create_from_png(path);
    if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
        cairo_surface_destroy(s);
        return NULL;
    }
    *w = cairo_image_surface_get_width(s);
    *h = cairo_image_surface_get_height(s);
    int stride = cairo_image_surface_get_stride(s);
    const unsigned char *d = cairo_image_surface_get_data(s);
    uint8_t *rgb = malloc((size_t)*w * *h * 3);
    for (int y = 0; y < *h; y++)
        for (int x = 0; x < *w; x++) {
            uint32_t v = ((const uint32_t *)(d + (size_t)y * stride))[x];
            uint8_t *p = rgb + ((size_t)y * *w + x) * 3;
            p[0] = (uint8_t)(v >> 16);
            p[1] = (uint8_t)(v >> 8);
            p[2] = (uint8_t)v;
        }
    cairo_surface_destroy(s);
    return rgb;
}

static void test_png(void)
{
    int W = 301, H = 257;
    av_image img = {W, H, malloc((size_t)W * H * 3)};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            uint8_t *p = img.rgb + ((size_t)y * W + x) * 3;
            p[0] = (uint8_t)x;
            p[1] = (uint8_t)y;
            p[2] = (uint8_t)(x * y);
        }
    av_error err;
    char path[4200];
    snprintf(path, sizeof path, "%s/ramp.png", av_test_tmpdir());
    CHECK(av_image_write_png(&img, path, &err) == 0, "write: %s", err.msg);
    int w = 0, h = 0;
    uint8_t *back = read_png(path, &w, &h);
    CHECK(back && w == W && h == H && memcmp(back, img.rgb, (size_t)W * H * 3) == 0,
          "pixels round trip (%d x %d)", w, h);
    av_image empty = {0, 5, img.rgb};
    CHECK(av_image_write_png(&empty, path, &err) == -1, "empty image refused");
    CHECK_ERR(err.msg, "empty image");
    free(back);
    av_image_free(&img);
}

/* ==== Rendering ==== */

typedef struct ink {
    long any, blue, red;
} ink;

static ink count_ink(const av_image *im, int x0, int x1)
{
    ink k = {0, 0, 0};
    for (int y = 0; y < im->h; y++)
        for (int x = x0; x < x1; x++) {
            const uint8_t *p = im->rgb + ((size_t)y * im->w + x) * 3;
            int bg = p[0] == AV_RENDER_BACKGROUND && p[1] == p[0] && p[2] == p[0];
            int gap = p[0] == p[1] && p[1] == p[2] && p[0] >= 185;
            k.any += !bg && !gap;
            k.blue += p[2] > 150 && p[0] < 110;
            k.red += p[0] > 150 && p[2] < 110;
        }
    return k;
}

static void test_render(void)
{
    av_gen_set set;
    av_error err;
    av_gen_options opt = {1, 0};
    if (av_gen_generate("humanoid", &opt, &set, &err) != 0) {
        CHECK(0, "generate: %s", err.msg);
        return;
    }
    const av_bvh *b = &set.clips[2].bvh; /* wave_right_01 */
    int frame = b->nframes / 2, other = 0;
    av_render_options ro = {200, 4};
    av_image one, two;
    CHECK(av_render_sheet(b, &frame, 1, &ro, &one, &err) == 0, "render: %s", err.msg);
    CHECK(one.w == 2 * 200 + 8 && one.h == 200 + 8, "one frame, two views: %d x %d", one.w, one.h);
    ink front = count_ink(&one, 0, one.w / 2), side = count_ink(&one, one.w / 2, one.w);
    CHECK(front.any > 800 && side.any > 800, "both views drawn (%ld, %ld pixels)", front.any,
          side.any);
    CHECK(front.blue > 50 && front.red > 50, "left and right sides in the front view (%ld, %ld)",
          front.blue, front.red);
    CHECK(front.any < (long)one.w * one.h / 4, "a figure, not a filled image");
    CHECK(av_render_sheet(b, &other, 1, &ro, &two, &err) == 0, "render: %s", err.msg);
    long diff = 0;
    for (size_t i = (size_t)one.w * 30 * 3; i < (size_t)one.w * one.h * 3; i++)
        diff += one.rgb[i] != two.rgb[i]; /* below the "frame N" labels */
    /* anti-aliased: the edges of red bones blend into the background */
    long blended = 0;
    for (size_t i = 0; i < (size_t)one.w * one.h; i++) {
        const uint8_t *p = one.rgb + i * 3;
        blended += p[0] > 215 && p[0] < AV_RENDER_BACKGROUND && p[2] < p[0] - 10;
    }
    CHECK(blended > 20, "anti-aliased edges (%ld blended red pixels)", blended);
    /* the labels: grey ink in the label band of the front view */
    long grey = 0;
    for (int y = 4; y < 30; y++)
        for (int x = 4; x < 100; x++) {
            const uint8_t *p = one.rgb + ((size_t)y * one.w + x) * 3;
            grey += p[0] == p[1] && p[1] == p[2] && p[0] < 180;
        }
    CHECK(grey > 10, "the frame label is written (%ld grey pixels)", grey);
    CHECK(diff > 200, "a raised arm and a rest pose differ (%ld bytes)", diff);
    int frames[6] = {0, 10, 20, 30, 40, 50};
    av_image sheet;
    CHECK(av_render_sheet(b, frames, 6, &ro, &sheet, &err) == 0, "sheet: %s", err.msg);
    CHECK(sheet.w == 4 * (400 + 4) + 4 && sheet.h == 2 * (200 + 4) + 4, "4 x 2 sheet: %d x %d",
          sheet.w, sheet.h);
    int bad = b->nframes;
    av_image none;
    CHECK(av_render_sheet(b, &bad, 1, &ro, &none, &err) == -1, "frame past the end refused");
    CHECK_ERR(err.msg, "is not in 0..");
    char path[4200];
    snprintf(path, sizeof path, "%s/wave.png", av_test_tmpdir());
    CHECK(av_image_write_png(&one, path, &err) == 0, "write: %s", err.msg);
    int w = 0, h = 0;
    uint8_t *px = read_png(path, &w, &h);
    CHECK(px && w == one.w && h == one.h && memcmp(px, one.rgb, (size_t)w * h * 3) == 0,
          "the written render reads back to its pixels");
    free(px);
    av_image_free(&one);
    av_image_free(&two);
    av_image_free(&sheet);
    av_gen_set_free(&set);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_png), AV_CASE(test_render)};
    return AV_TEST_RUN(argc, argv, cases);
}
