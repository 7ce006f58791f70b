/* av_binfile: the sectioned, checksummed binary container (see av_binfile.h). */
#include "av_binfile.h"
#include "av_fileio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define HEADER_BYTES 28
#define SECTION_HEADER_BYTES 16
static const char MAGIC[8] = {'A', 'V', 'A', 'T', 'A', 'R', 'B', 'F'};

/* ==== CRC-32 ==== */

/* zlib's CRC-32 (IEEE 802.3, reflected): the sections' checksum. */
uint32_t av_crc32(const void *data, size_t len)
{
    return (uint32_t)crc32_z(0L, data, len);
}

/* ==== Little-endian helpers ==== */

static void put_le(unsigned char *p, uint64_t v, int n)
{
    for (int i = 0; i < n; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint64_t get_le(const unsigned char *p, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v |= (uint64_t)p[i] << (8 * i);
    return v;
}

/* ==== Writing ==== */

static unsigned char *reserve(av_bfw *w, size_t n)
{
    if (w->oom)
        return NULL;
    if (w->len + n > w->cap) {
        size_t cap = w->cap ? w->cap : 4096;
        while (cap < w->len + n)
            cap *= 2;
        unsigned char *b = realloc(w->buf, cap);
        if (!b) {
            w->oom = 1;
            return NULL;
        }
        w->buf = b;
        w->cap = cap;
    }
    unsigned char *p = w->buf + w->len;
    w->len += n;
    return p;
}

void av_bfw_init(av_bfw *w, uint32_t kind, uint32_t version)
{
    memset(w, 0, sizeof *w);
    unsigned char *h = reserve(w, HEADER_BYTES);
    if (!h)
        return;
    memcpy(h, MAGIC, 8);
    put_le(h + 8, kind, 4);
    put_le(h + 12, version, 4);
    put_le(h + 16, 0, 4);
    put_le(h + 20, 0, 8);
}

static void close_section(av_bfw *w)
{
    if (!w->section_start || w->oom)
        return;
    unsigned char *s = w->buf + w->section_start;
    size_t payload = w->len - w->section_start - SECTION_HEADER_BYTES;
    put_le(s + 4, payload, 8);
    put_le(s + 12, av_crc32(s + SECTION_HEADER_BYTES, payload), 4);
    w->section_start = 0;
}

void av_bfw_section(av_bfw *w, uint32_t tag)
{
    close_section(w);
    size_t start = w->len;
    unsigned char *s = reserve(w, SECTION_HEADER_BYTES);
    if (!s)
        return;
    put_le(s, tag, 4);
    memset(s + 4, 0, 12);
    w->section_start = start;
    w->nsections++;
}

void av_bfw_bytes(av_bfw *w, const void *p, size_t n)
{
    unsigned char *d = reserve(w, n);
    if (d && n)
        memcpy(d, p, n);
}

void av_bfw_u32(av_bfw *w, uint32_t v)
{
    unsigned char *d = reserve(w, 4);
    if (d)
        put_le(d, v, 4);
}

void av_bfw_i32(av_bfw *w, int32_t v) { av_bfw_u32(w, (uint32_t)v); }

void av_bfw_f64(av_bfw *w, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    unsigned char *d = reserve(w, 8);
    if (d)
        put_le(d, u, 8);
}

void av_bfw_f32(av_bfw *w, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    av_bfw_u32(w, u);
}

void av_bfw_str(av_bfw *w, const char *s)
{
    size_t n = s ? strlen(s) : 0;
    av_bfw_u32(w, (uint32_t)n);
    av_bfw_bytes(w, s, n);
}

void av_bfw_discard(av_bfw *w)
{
    free(w->buf);
    memset(w, 0, sizeof *w);
}

int av_bfw_commit(av_bfw *w, const char *path, av_error *err)
{
    close_section(w);
    if (w->oom) {
        av_bfw_discard(w);
        return av_error_set(err, "%s: out of memory while encoding", path);
    }
    put_le(w->buf + 16, w->nsections, 4);
    put_le(w->buf + 20, w->len - HEADER_BYTES, 8);
    int rc = av_file_write_atomic(path, w->buf, w->len, err);
    av_bfw_discard(w);
    return rc;
}

/* ==== Reading ==== */

static void fourcc_str(uint32_t v, char out[5])
{
    for (int i = 0; i < 4; i++) {
        char c = (char)(v >> (8 * i));
        out[i] = (c >= 32 && c < 127) ? c : '?';
    }
    out[4] = '\0';
}

static int validate(const av_bfr *r, uint32_t kind, uint32_t version, const char *what,
                    av_error *err)
{
    char want[5], got[5];
    if (r->len < HEADER_BYTES || memcmp(r->data, MAGIC, 8) != 0)
        return av_error_set(err, "%s: not a %s file (bad magic)", r->path, what);
    uint32_t k = (uint32_t)get_le(r->data + 8, 4);
    if (k != kind) {
        fourcc_str(kind, want);
        fourcc_str(k, got);
        return av_error_set(err, "%s: not a %s file (kind '%s', expected '%s')", r->path,
                            what, got, want);
    }
    uint32_t v = (uint32_t)get_le(r->data + 12, 4);
    if (v != version)
        return av_error_set(err, "%s: %s file version %u, this program reads version %u "
                            "(rebuild the file)", r->path, what, v, version);
    uint64_t payload = get_le(r->data + 20, 8);
    if (payload != r->len - HEADER_BYTES)
        return av_error_set(err, "%s: truncated or padded %s file: %zu bytes, header "
                            "says %llu", r->path, what, r->len,
                            (unsigned long long)(payload + HEADER_BYTES));
    uint32_t n = (uint32_t)get_le(r->data + 16, 4);
    size_t off = HEADER_BYTES;
    for (uint32_t i = 0; i < n; i++) {
        if (r->len - off < SECTION_HEADER_BYTES)
            return av_error_set(err, "%s: truncated %s file: section %u header missing",
                                r->path, what, i);
        uint64_t sl = get_le(r->data + off + 4, 8);
        if (sl > r->len - off - SECTION_HEADER_BYTES)
            return av_error_set(err, "%s: truncated %s file: section %u overruns the file",
                                r->path, what, i);
        uint32_t crc = (uint32_t)get_le(r->data + off + 12, 4);
        if (crc != av_crc32(r->data + off + SECTION_HEADER_BYTES, sl)) {
            fourcc_str((uint32_t)get_le(r->data + off, 4), got);
            return av_error_set(err, "%s: corrupted %s file: checksum mismatch in section "
                                "'%s'", r->path, what, got);
        }
        off += SECTION_HEADER_BYTES + sl;
    }
    if (off != r->len)
        return av_error_set(err, "%s: corrupted %s file: %zu stray bytes after the last "
                            "section", r->path, what, r->len - off);
    return 0;
}

int av_bfr_open(av_bfr *r, const char *path, uint32_t kind, uint32_t version,
                const char *what, av_error *err)
{
    memset(r, 0, sizeof *r);
    char *data;
    size_t len;
    if (av_file_read_all(path, &data, &len, err) != 0)
        return -1;
    r->path = strdup(path);
    r->data = (unsigned char *)data;
    r->len = len;
    if (!r->path || validate(r, kind, version, what, err) != 0) {
        if (!r->path)
            av_error_set(err, "%s: out of memory", path);
        av_bfr_close(r);
        return -1;
    }
    r->kind = kind;
    r->version = version;
    r->nsections = (uint32_t)get_le(r->data + 16, 4);
    return 0;
}

void av_bfr_close(av_bfr *r)
{
    free(r->path);
    free(r->data);
    memset(r, 0, sizeof *r);
}

int av_bfr_section(const av_bfr *r, uint32_t tag, av_bfcur *cur, av_error *err)
{
    size_t off = HEADER_BYTES;
    for (uint32_t i = 0; i < r->nsections; i++) {
        uint64_t sl = get_le(r->data + off + 4, 8);
        if ((uint32_t)get_le(r->data + off, 4) == tag) {
            cur->p = r->data + off + SECTION_HEADER_BYTES;
            cur->end = cur->p + sl;
            cur->bad = 0;
            return 0;
        }
        off += SECTION_HEADER_BYTES + sl;
    }
    char name[5];
    fourcc_str(tag, name);
    return av_error_set(err, "%s: section '%s' is missing", r->path, name);
}

static const unsigned char *take(av_bfcur *c, size_t n)
{
    if (c->bad || (size_t)(c->end - c->p) < n) {
        c->bad = 1;
        return NULL;
    }
    const unsigned char *p = c->p;
    c->p += n;
    return p;
}

uint32_t av_bfc_u32(av_bfcur *c)
{
    const unsigned char *p = take(c, 4);
    return p ? (uint32_t)get_le(p, 4) : 0;
}

int32_t av_bfc_i32(av_bfcur *c) { return (int32_t)av_bfc_u32(c); }

double av_bfc_f64(av_bfcur *c)
{
    const unsigned char *p = take(c, 8);
    if (!p)
        return 0;
    uint64_t u = get_le(p, 8);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

float av_bfc_f32(av_bfcur *c)
{
    uint32_t u = av_bfc_u32(c);
    float v;
    memcpy(&v, &u, 4);
    return v;
}

char *av_bfc_str(av_bfcur *c)
{
    uint32_t n = av_bfc_u32(c);
    const unsigned char *p = take(c, n);
    if (!p)
        return NULL;
    char *s = malloc((size_t)n + 1);
    if (!s) {
        c->bad = 1;
        return NULL;
    }
    memcpy(s, p, n);
    s[n] = '\0';
    return s;
}

uint32_t av_bfc_count(av_bfcur *c, size_t elem_size)
{
    uint32_t n = av_bfc_u32(c);
    if (c->bad || (elem_size && (size_t)n > (size_t)(c->end - c->p) / elem_size)) {
        c->bad = 1;
        return 0;
    }
    return n;
}

/* ==== Records ==== */

static size_t type_bytes(av_bf_type t)
{
    switch (t) {
    case AV_BF_U64: case AV_BF_F64: case AV_BF_LONG_F64: return 8;
    case AV_BF_BYTE: return 1;
    case AV_BF_STR: case AV_BF_LITERAL: return 0;
    default: return 4;
    }
}

/* Bytes of one element in memory. */
static size_t type_mem(av_bf_type t)
{
    switch (t) {
    case AV_BF_I32: case AV_BF_U32: return sizeof(int);
    case AV_BF_U64: return sizeof(uint64_t);
    case AV_BF_I64_U32: return sizeof(int64_t);
    case AV_BF_F32: return sizeof(float);
    case AV_BF_F64: return sizeof(double);
    case AV_BF_LONG_F64: return sizeof(long);
    case AV_BF_BYTE: case AV_BF_CHARS: return 1;
    case AV_BF_STR: return sizeof(char *);
    default: return 0;
    }
}

static size_t field_count(const av_bf_field *f, const void *rec)
{
    return f->count ? f->count(rec) : f->n;
}

/* Where the field's first element is, NULL for an absent column or array. */
static unsigned char *field_at(const av_bf_field *f, const void *rec, size_t row)
{
    unsigned char *p = (unsigned char *)rec + f->offset;
    if (f->place == AV_BF_HERE)
        return p;
    unsigned char *base;
    memcpy(&base, p, sizeof base);
    if (!base || f->place == AV_BF_POINTER)
        return base;
    return base + row * f->n * type_mem(f->type);
}

/* One value of any field type, to move between a record and the file. */
typedef union bf_value {
    int i;
    int64_t i64;
    uint64_t u64;
    float f;
    double d;
    long l;
    char *s;
    unsigned char byte;
} bf_value;

static void put_one(av_bfw *w, av_bf_type t, const unsigned char *p)
{
    bf_value v;
    memcpy(&v, p, type_mem(t));
    switch (t) {
    case AV_BF_I32: av_bfw_i32(w, v.i); break;
    case AV_BF_U32: av_bfw_u32(w, (uint32_t)v.i); break;
    case AV_BF_U64:
        av_bfw_u32(w, (uint32_t)v.u64);
        av_bfw_u32(w, (uint32_t)(v.u64 >> 32));
        break;
    case AV_BF_I64_U32: av_bfw_u32(w, (uint32_t)v.i64); break;
    case AV_BF_F32: av_bfw_f32(w, v.f); break;
    case AV_BF_F64: av_bfw_f64(w, v.d); break;
    case AV_BF_LONG_F64: av_bfw_f64(w, (double)v.l); break;
    case AV_BF_BYTE: av_bfw_bytes(w, &v.byte, 1); break;
    case AV_BF_STR: av_bfw_str(w, v.s); break;
    default: break;
    }
}

void av_bfw_record(av_bfw *w, const av_bf_field *table, size_t nfields, const void *rec,
                   size_t row)
{
    static const unsigned char zero[8];
    for (size_t k = 0; k < nfields; k++) {
        const av_bf_field *f = &table[k];
        const unsigned char *p = field_at(f, rec, row);
        if (f->type == AV_BF_LITERAL) {
            av_bfw_str(w, f->literal);
            continue;
        }
        if (f->type == AV_BF_CHARS) {
            av_bfw_str(w, p ? (const char *)p : "");
            continue;
        }
        size_t n = f->place == AV_BF_COLUMN ? 1 : field_count(f, rec);
        for (size_t e = 0; e < n; e++)
            put_one(w, f->type, p ? p + e * type_mem(f->type) : zero);
    }
}

static int get_one(av_bfcur *c, av_bf_type t, unsigned char *p, unsigned flags)
{
    bf_value v;
    const unsigned char *b;
    int finite = 1;
    switch (t) {
    case AV_BF_I32: v.i = av_bfc_i32(c); break;
    case AV_BF_U32: v.i = (int)av_bfc_u32(c); break;
    case AV_BF_U64:
        v.u64 = av_bfc_u32(c);
        v.u64 |= (uint64_t)av_bfc_u32(c) << 32;
        break;
    case AV_BF_I64_U32: v.i64 = av_bfc_u32(c); break;
    case AV_BF_F32: v.f = av_bfc_f32(c); finite = isfinite(v.f); break;
    case AV_BF_F64: v.d = av_bfc_f64(c); finite = isfinite(v.d); break;
    case AV_BF_LONG_F64: v.l = (long)av_bfc_f64(c); break;
    case AV_BF_BYTE: b = take(c, 1); v.byte = b ? *b : 0; break;
    case AV_BF_STR: v.s = av_bfc_str(c); break;
    default: return 0;
    }
    memcpy(p, &v, type_mem(t));
    if (c->bad)
        return AV_BF_SHORT;
    return (flags & AV_BF_FINITE) && !finite ? AV_BF_NONFINITE : 0;
}

/* A string into a buffer of `size`: it must fit with its NUL, else "". */
static int get_chars(av_bfcur *c, char *buf, size_t size)
{
    char *s = av_bfc_str(c);
    int fits = s && strlen(s) < size;
    snprintf(buf, size, "%s", fits ? s : "");
    free(s);
    return c->bad ? AV_BF_SHORT : fits ? 0 : AV_BF_TOOLONG;
}

int av_bfc_record(av_bfcur *c, const av_bf_field *table, size_t nfields, void *rec, size_t row,
                  unsigned flags, const char **bad_field)
{
    for (size_t k = 0; k < nfields; k++) {
        const av_bf_field *f = &table[k];
        unsigned char *p = field_at(f, rec, row);
        int rc = 0;
        if (f->type == AV_BF_LITERAL) {
            free(av_bfc_str(c));
            rc = c->bad ? AV_BF_SHORT : 0;
        } else if (f->type == AV_BF_CHARS) {
            rc = p ? get_chars(c, (char *)p, f->n) : AV_BF_SHORT;
        } else {
            size_t n = f->place == AV_BF_COLUMN ? 1 : field_count(f, rec);
            if (n && !p) /* nowhere to put it: the caller did not allocate */
                c->bad = 1;
            for (size_t e = 0; e < n && rc == 0 && !c->bad; e++)
                rc = get_one(c, f->type, p + e * type_mem(f->type), flags);
            if (rc == 0 && c->bad)
                rc = AV_BF_SHORT;
        }
        if (rc != 0) {
            if (rc == AV_BF_SHORT)
                c->bad = 1;
            if (bad_field)
                *bad_field = f->name;
            return rc;
        }
    }
    return 0;
}

size_t av_bf_record_bytes(const av_bf_field *table, size_t nfields, const void *rec)
{
    size_t bytes = 0;
    for (size_t k = 0; k < nfields; k++) {
        const av_bf_field *f = &table[k];
        if (f->type == AV_BF_STR || f->type == AV_BF_CHARS || f->type == AV_BF_LITERAL)
            bytes += 4;
        else
            bytes += type_bytes(f->type) *
                     (f->place == AV_BF_COLUMN ? 1 : rec || !f->count ? field_count(f, rec) : 0);
    }
    return bytes;
}
