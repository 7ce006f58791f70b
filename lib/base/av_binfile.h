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
 *
 * Records. What a section holds is described once, as a table of fields
 * (av_bf_field: a name, its type on disk, where it lives in the C struct):
 * av_bfw_record writes a record from its table and av_bfc_record reads it back
 * from the same table, so the writer and the reader of a format cannot
 * disagree on the order, the types or the presence of a field. A field is
 * either in the struct itself (a scalar, or an inline array), behind a
 * pointer in the struct (an array of count(rec) elements), or one row of a
 * column (a pointer to per-row values, for tables stored as interleaved
 * columns). Counts and validation stay with each format: a table says how a
 * record is laid out, not what values make sense.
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
char *av_bfc_str(av_bfcur *c); /* malloc'd, NULL (and bad) on error */
/* A count that the rest of the section must be able to hold at elem_size each. */
uint32_t av_bfc_count(av_bfcur *c, size_t elem_size);

/* ==== Records ==== */

typedef enum av_bf_type {
    AV_BF_I32,      /* int, as i32 */
    AV_BF_U32,      /* int, as u32 */
    AV_BF_U64,      /* uint64_t, as two u32 (low first) */
    AV_BF_I64_U32,  /* int64_t, as u32 (offsets known to fit) */
    AV_BF_F32,      /* float */
    AV_BF_F64,      /* double */
    AV_BF_LONG_F64, /* long, as f64 */
    AV_BF_BYTE,     /* unsigned char */
    AV_BF_STR,      /* char *, as a string (NULL written as ""); read: malloc'd */
    AV_BF_CHARS,    /* char[n] holding a string, as a string; read: must fit with its NUL */
    AV_BF_LITERAL,  /* no storage: the string `literal` written, read and discarded */
} av_bf_type;

typedef enum av_bf_place {
    AV_BF_HERE,    /* in the record, at offset */
    AV_BF_POINTER, /* the record holds a pointer, at offset, to the elements */
    AV_BF_COLUMN,  /* the record holds a pointer, at offset, to one row per index;
                      a NULL column is written as zeros */
} av_bf_place;

typedef struct av_bf_field {
    const char *name;
    av_bf_type type;
    av_bf_place place;
    size_t offset;
    size_t n;                         /* elements (CHARS: the buffer's size) */
    size_t (*count)(const void *rec); /* instead of n, when the record says how many */
    const char *literal;              /* AV_BF_LITERAL */
} av_bf_field;

#define AV_BF_NFIELDS(table) (sizeof(table) / sizeof((table)[0]))
#define AV_BF_SIZEOF(T, member) sizeof(((T *)0)->member)
/* One value in the record; an inline array of n; a char buffer; a pointer to
 * count(rec) values; a column; a constant string. */
#define AV_BF_ONE(T, member, type) {#member, type, AV_BF_HERE, offsetof(T, member), 1, NULL, NULL}
#define AV_BF_INLINE(T, member, type, n) \
    {#member, type, AV_BF_HERE, offsetof(T, member), n, NULL, NULL}
#define AV_BF_INLINE_N(T, member, type, count) \
    {#member, type, AV_BF_HERE, offsetof(T, member), 0, count, NULL}
#define AV_BF_STRBUF(T, member) \
    {#member, AV_BF_CHARS, AV_BF_HERE, offsetof(T, member), AV_BF_SIZEOF(T, member), NULL, NULL}
#define AV_BF_ARRAY(T, member, type, count) \
    {#member, type, AV_BF_POINTER, offsetof(T, member), 0, count, NULL}
#define AV_BF_COLUMN_OF(T, member, type) \
    {#member, type, AV_BF_COLUMN, offsetof(T, member), 1, NULL, NULL}
#define AV_BF_STRCOLUMN(T, member, size) \
    {#member, AV_BF_CHARS, AV_BF_COLUMN, offsetof(T, member), size, NULL, NULL}
#define AV_BF_CONST(name, text) {name, AV_BF_LITERAL, AV_BF_HERE, 0, 1, NULL, text}

/* What av_bfc_record found wrong (0: nothing); `*bad_field` names the field. */
enum { AV_BF_SHORT = -1, AV_BF_NONFINITE = -2, AV_BF_TOOLONG = -3 };
/* Reading checks that every f64 and f32 is finite. */
#define AV_BF_FINITE 1u

/* Writes (reads) the record at rec, row `row` of its columns, field by field. */
void av_bfw_record(av_bfw *w, const av_bf_field *table, size_t nfields, const void *rec,
                   size_t row);
int av_bfc_record(av_bfcur *c, const av_bf_field *table, size_t nfields, void *rec, size_t row,
                  unsigned flags, const char **bad_field);
/* The bytes a record takes on disk (its strings as empty), for size checks. */
size_t av_bf_record_bytes(const av_bf_field *table, size_t nfields, const void *rec);

/* CRC-32 (IEEE 802.3), zlib's crc32_z. */
uint32_t av_crc32(const void *data, size_t len);

#endif
