/* av_binfile: the sectioned, checksummed binary container (see av_binfile.h). */
#include "av_binfile.h"
#include "av_fileio.h"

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

void av_bfw_f64s(av_bfw *w, const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        av_bfw_f64(w, v[i]);
}

void av_bfw_f32s(av_bfw *w, const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        av_bfw_f32(w, v[i]);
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

void av_bfc_f64s(av_bfcur *c, double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        v[i] = av_bfc_f64(c);
}

void av_bfc_f32s(av_bfcur *c, float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        v[i] = av_bfc_f32(c);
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
