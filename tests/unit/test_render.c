/* test_render: the PNG writer and the stick-figure renderer. The PNG is
 * decoded here with code of the test's own (bitwise CRC-32, Adler-32, stored
 * deflate blocks): signature, every chunk's CRC, the header, the zlib
 * stream's checks, and the pixels back as written. A rendered frame of a
 * generated clip is not blank, shows the left (blue) and right (red) sides in
 * both views, and a different pose renders differently. */
#include "av_test.h"
#include "av_gen.h"
#include "av_png.h"
#include "av_render.h"

#include <stdint.h>

/* ==== An independent PNG reader for stored-block files ==== */

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static uint32_t crc_bitwise(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1)));
    }
    return c ^ 0xFFFFFFFFu;
}

static uint32_t adler_slow(const uint8_t *p, size_t n)
{
    uint32_t a = 1, b = 0;
    for (size_t i = 0; i < n; i++) {
        a = (a + p[i]) % 65521;
        b = (b + a) % 65521;
    }
    return b << 16 | a;
}

/* Returns the RGB pixels (malloc'd) or NULL; *w, *h from IHDR. */
static uint8_t *decode(const uint8_t *png, size_t len, int *w, int *h)
{
    static const uint8_t SIG[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    CHECK(len > 8 && memcmp(png, SIG, 8) == 0, "PNG signature");
    size_t pos = 8, zlen = 0;
    uint8_t *z = malloc(len);
    int chunks = 0, bad_crc = 0, seen_end = 0;
    *w = *h = 0;
    while (pos + 12 <= len && !seen_end) {
        uint32_t n = be32(png + pos);
        const uint8_t *type = png + pos + 4, *data = png + pos + 8;
        if (pos + 12 + n > len)
            break;
        bad_crc += crc_bitwise(type, n + 4) != be32(data + n);
        if (memcmp(type, "IHDR", 4) == 0) {
            *w = (int)be32(data);
            *h = (int)be32(data + 4);
            CHECK(n == 13 && data[8] == 8 && data[9] == 2 && data[12] == 0, "IHDR: 8-bit RGB");
            CHECK(chunks == 0, "IHDR first");
        } else if (memcmp(type, "IDAT", 4) == 0) {
            memcpy(z + zlen, data, n);
            zlen += n;
        } else if (memcmp(type, "IEND", 4) == 0) {
            seen_end = 1;
        }
        chunks++;
        pos += 12 + n;
    }
    CHECK(bad_crc == 0, "%d chunks with a bad CRC", bad_crc);
    CHECK(seen_end && pos == len, "IEND ends the file");
    CHECK(zlen > 6 && (z[0] * 256 + z[1]) % 31 == 0 && (z[0] & 0x0F) == 8, "zlib header");
    size_t row = (size_t)*w * 3 + 1, need = row * (size_t)*h, got = 0, zp = 2;
    uint8_t *raw = malloc(need + 1);
    int final = 0, blocks = 0;
    while (!final && zp + 5 <= zlen) {
        final = z[zp] & 1;
        CHECK(((z[zp] >> 1) & 3) == 0, "stored block");
        unsigned m = z[zp + 1] | z[zp + 2] << 8, nm = z[zp + 3] | z[zp + 4] << 8;
        CHECK((m ^ 0xFFFF) == nm, "LEN/NLEN complement");
        zp += 5;
        if (got + m > need || zp + m > zlen) {
            CHECK(0, "block overruns");
            break;
        }
        memcpy(raw + got, z + zp, m);
        got += m;
        zp += m;
        blocks++;
    }
    CHECK(final && got == need, "stored blocks hold the %zu image bytes (%zu)", need, got);
    CHECK(zp + 4 == zlen && be32(z + zp) == adler_slow(raw, got), "Adler-32 matches");
    free(z);
    uint8_t *rgb = malloc(need);
    int filters_ok = 1;
    for (int y = 0; y < *h; y++) {
        filters_ok &= raw[y * row] == 0;
        memcpy(rgb + (size_t)y * *w * 3, raw + y * row + 1, (size_t)*w * 3);
    }
    CHECK(filters_ok, "filter 0 on every row");
    free(raw);
    printf("png: %d x %d, %d chunks, %d stored blocks\n", *w, *h, chunks, blocks);
    return rgb;
}

static void test_png(void)
{
    int W = 301, H = 257; /* > 64 KiB of pixels: several stored blocks */
    uint8_t *img = malloc((size_t)W * H * 3);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            uint8_t *p = img + ((size_t)y * W + x) * 3;
            p[0] = (uint8_t)x;
            p[1] = (uint8_t)y;
            p[2] = (uint8_t)(x * y);
        }
    uint8_t *png;
    size_t len;
    av_error err;
    CHECK(av_png_encode(img, W, H, &png, &len, &err) == 0, "encode: %s", err.msg);
    int w, h;
    uint8_t *back = decode(png, len, &w, &h);
    CHECK(w == W && h == H && memcmp(back, img, (size_t)W * H * 3) == 0, "pixels round trip");
    CHECK(av_adler32("Wikipedia", 9) == 0x11E60398, "Adler-32 of 'Wikipedia'");
    CHECK(av_png_encode(img, 0, 5, &png, &len, &err) == -1, "empty image refused");
    free(back);
    free(png);
    free(img);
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
    for (size_t i = 0; i < (size_t)one.w * one.h * 3; i++)
        diff += one.rgb[i] != two.rgb[i];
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
    CHECK(av_png_write(path, one.rgb, one.w, one.h, &err) == 0, "write: %s", err.msg);
    FILE *f = fopen(path, "rb");
    uint8_t *data = malloc((size_t)one.w * one.h * 4 + 1024);
    size_t len = f ? fread(data, 1, (size_t)one.w * one.h * 4 + 1024, f) : 0;
    if (f)
        fclose(f);
    int w, h;
    uint8_t *px = decode(data, len, &w, &h);
    CHECK(w == one.w && h == one.h && memcmp(px, one.rgb, (size_t)w * h * 3) == 0,
          "the written render decodes to its pixels");
    free(px);
    free(data);
    av_image_free(&one);
    av_image_free(&two);
    av_image_free(&sheet);
    av_gen_set_free(&set);
}

int main(void)
{
    test_png();
    test_render();
    return av_test_end();
}
