/* av_binfile: the container for every binary file the project writes.
 *
 * Libraries, models and controllers are large arrays of numbers with a little
 * structure around them; JSON would be slow and large, raw structs would be
 * fragile. They all share one container instead:
 *
 *   header   : magic "AVATARBF" (8) | kind fourcc (4) | version u32 |
 *              section count u32 | payload bytes u64
 *   section* : tag fourcc (4) | payload bytes u64 | CRC-32 of payload u32 | payload
 *
 * All integers little-endian, doubles IEEE-754 little-endian. A reader checks
 * the magic, kind and version, that the file is exactly as long as the header
 * says (truncation), and every section's CRC (corruption), before any number
 * is used, and a cursor never reads past its section. So a damaged file fails
 * to load with a message naming the file and the problem, and a file written
 * atomically (av_fileio.h) is either complete or absent.
 */
#ifndef AV_BINFILE_H
#define AV_BINFILE_H

#include <stddef.h>
#include <stdint.h>
#include "av_error.h"

#define AV_FOURCC(a, b, c, d) \
    ((uint32_t)(a) | ((uint32_t)(b) << 8) | ((uint32_t)(c) << 16) | ((uint32_t)(d) << 24))

/* ==== Writing ==== */

typedef struct av_bfw {
    unsigned char *buf;
    size_t len, cap;
    size_t section_start; /* offset of the open section's header, or 0 */
    uint32_t nsections;
    int oom;
} av_bfw;

void av_bfw_init(av_bfw *w, uint32_t kind, uint32_t version);
void av_bfw_section(av_bfw *w, uint32_t tag); /* closes the previous one */
void av_bfw_u32(av_bfw *w, uint32_t v);
void av_bfw_i32(av_bfw *w, int32_t v);
void av_bfw_f64(av_bfw *w, double v);
void av_bfw_f32(av_bfw *w, float v);
void av_bfw_f64s(av_bfw *w, const double *v, size_t n);
void av_bfw_f32s(av_bfw *w, const float *v, size_t n);
void av_bfw_str(av_bfw *w, const char *s); /* u32 length + bytes */
void av_bfw_bytes(av_bfw *w, const void *p, size_t n);
/* Closes the last section and writes the file atomically; frees the buffer. */
int av_bfw_commit(av_bfw *w, const char *path, av_error *err);
void av_bfw_discard(av_bfw *w);

/* ==== Reading ==== */

typedef struct av_bfr {
    char *path;
    unsigned char *data;
    size_t len;
    uint32_t kind, version, nsections;
} av_bfr;

/* A bounded reader over one section; `bad` is set on any overrun. */
typedef struct av_bfcur {
    const unsigned char *p, *end;
    int bad;
} av_bfcur;

/* Loads and fully validates a file of the given kind and version. */
int av_bfr_open(av_bfr *r, const char *path, uint32_t kind, uint32_t version,
                const char *what, av_error *err);
void av_bfr_close(av_bfr *r);
/* Finds a section; fails with an error naming the file and section if absent. */
int av_bfr_section(const av_bfr *r, uint32_t tag, av_bfcur *cur, av_error *err);

uint32_t av_bfc_u32(av_bfcur *c);
int32_t av_bfc_i32(av_bfcur *c);
double av_bfc_f64(av_bfcur *c);
float av_bfc_f32(av_bfcur *c);
void av_bfc_f64s(av_bfcur *c, double *v, size_t n);
void av_bfc_f32s(av_bfcur *c, float *v, size_t n);
char *av_bfc_str(av_bfcur *c); /* malloc'd, NULL (and bad) on error */
/* A count that the rest of the section must be able to hold at elem_size each. */
uint32_t av_bfc_count(av_bfcur *c, size_t elem_size);

/* CRC-32 (IEEE 802.3), zlib's crc32_z. */
uint32_t av_crc32(const void *data, size_t len);

#endif
