/* av_png: writing PNG images, with no image library.
 *
 * The offline renderer (av_render.h) turns clips into pictures a person can
 * check; PNG is what every viewer opens. Only what that needs: 8-bit RGB,
 * no interlace, filter 0 on every row, and the zlib stream made of "stored"
 * (uncompressed) deflate blocks, which every decoder reads. Chunks carry the
 * CRC-32 of av_binfile.h, the zlib stream its Adler-32.
 */
#ifndef AV_PNG_H
#define AV_PNG_H

#include <stddef.h>
#include <stdint.h>
#include "av_error.h"

/* Encodes w x h pixels of RGB (3 bytes each, rows top to bottom) into a
 * malloc'd buffer. */
int av_png_encode(const uint8_t *rgb, int w, int h, uint8_t **out, size_t *len,
                  av_error *err);

/* Encodes and writes the file atomically. */
int av_png_write(const char *path, const uint8_t *rgb, int w, int h, av_error *err);

/* Adler-32 (zlib's checksum) of a buffer. */
uint32_t av_adler32(const void *data, size_t len);

#endif
