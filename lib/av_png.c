/* av_png: a minimal PNG encoder (see av_png.h). */
#include "av_png.h"
#include "av_binfile.h"
#include "av_fileio.h"

#include <stdlib.h>
#include <string.h>

#define STORED_MAX 65535 /* bytes in one stored deflate block */

uint32_t av_adler32(const void *data, size_t len)
{
    const uint8_t *p = data;
    uint32_t a = 1, b = 0;
    while (len > 0) {
        size_t n = len < 5552 ? len : 5552; /* no overflow before the modulo */
        len -= n;
        while (n--) {
            a += *p++;
            b += a;
        }
        a %= 65521;
        b %= 65521;
    }
    return (b << 16) | a;
}

static void put_be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

/* Appends a chunk (length, type, data, CRC over type and data) at *pos. */
static void put_chunk(uint8_t *buf, size_t *pos, const char type[4], const uint8_t *data,
                      size_t n)
{
    uint8_t *c = buf + *pos;
    put_be32(c, (uint32_t)n);
    memcpy(c + 4, type, 4);
    if (n)
        memcpy(c + 8, data, n);
    put_be32(c + 8 + n, av_crc32(c + 4, n + 4));
    *pos += n + 12;
}

/* The zlib stream of `raw` in stored blocks: header, blocks, Adler-32. */
static uint8_t *zlib_stored(const uint8_t *raw, size_t n, size_t *zlen)
{
    size_t blocks = n / STORED_MAX + 1;
    uint8_t *z = malloc(2 + blocks * 5 + n + 4);
    if (!z)
        return NULL;
    size_t pos = 0, off = 0;
    z[pos++] = 0x78; /* deflate, 32 KiB window */
    z[pos++] = 0x01; /* no dictionary, fastest; (0x78 << 8 | 0x01) % 31 == 0 */
    for (size_t b = 0; b < blocks; b++) {
        size_t m = n - off < STORED_MAX ? n - off : STORED_MAX;
        z[pos++] = b + 1 == blocks ? 1 : 0; /* BFINAL, BTYPE = 00 (stored) */
        z[pos++] = (uint8_t)m;
        z[pos++] = (uint8_t)(m >> 8);
        z[pos++] = (uint8_t)~m;
        z[pos++] = (uint8_t)(~m >> 8);
        memcpy(z + pos, raw + off, m);
        pos += m;
        off += m;
    }
    put_be32(z + pos, av_adler32(raw, n));
    *zlen = pos + 4;
    return z;
}

int av_png_encode(const uint8_t *rgb, int w, int h, uint8_t **out, size_t *len,
                  av_error *err)
{
    if (w <= 0 || h <= 0 || w > 1 << 15 || h > 1 << 15)
        return av_error_set(err, "png: bad image size %d x %d", w, h);
    size_t row = (size_t)w * 3 + 1, n = row * (size_t)h;
    uint8_t *raw = malloc(n);
    if (!raw)
        return av_error_set(err, "png: out of memory for %d x %d", w, h);
    for (int y = 0; y < h; y++) {
        raw[y * row] = 0; /* filter: none */
        memcpy(raw + y * row + 1, rgb + (size_t)y * w * 3, (size_t)w * 3);
    }
    size_t zlen;
    uint8_t *z = zlib_stored(raw, n, &zlen);
    free(raw);
    uint8_t *buf = z ? malloc(8 + 25 + 12 + zlen + 12) : NULL;
    if (!buf) {
        free(z);
        return av_error_set(err, "png: out of memory for %d x %d", w, h);
    }
    static const uint8_t SIG[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    memcpy(buf, SIG, 8);
    size_t pos = 8;
    uint8_t ihdr[13];
    put_be32(ihdr, (uint32_t)w);
    put_be32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;  /* bit depth */
    ihdr[9] = 2;  /* colour type: RGB */
    ihdr[10] = 0; /* compression: deflate */
    ihdr[11] = 0; /* filter method 0 */
    ihdr[12] = 0; /* no interlace */
    put_chunk(buf, &pos, "IHDR", ihdr, sizeof ihdr);
    put_chunk(buf, &pos, "IDAT", z, zlen);
    put_chunk(buf, &pos, "IEND", NULL, 0);
    free(z);
    *out = buf;
    *len = pos;
    return 0;
}

int av_png_write(const char *path, const uint8_t *rgb, int w, int h, av_error *err)
{
    uint8_t *buf;
    size_t len;
    if (av_png_encode(rgb, w, h, &buf, &len, err) != 0)
        return av_error_prefix(err, "%s", path);
    int rc = av_file_write_atomic(path, buf, len, err);
    free(buf);
    return rc;
}
