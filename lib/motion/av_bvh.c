/* av_bvh: BVH reader and writer (see av_bvh.h). */
#include "av_bvh.h"
#include "av_fileio.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const CHANNEL_NAMES[6] = {
    "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"
};

const char *av_bvh_channel_name(int channel)
{
    return channel >= 0 && channel < 6 ? CHANNEL_NAMES[channel] : "?";
}

/* ==== Lexer ==== */

typedef struct lexer {
    const char *p, *end;
    const char *name;  /* file name for messages */
    int line;          /* line of the token last returned */
    int next_line;     /* line at p */
    char tok[256];
    av_error *err;
} lexer;

/* Returns 1 and the next whitespace-separated token in lx->tok, 0 at the end. */
static int lex_next(lexer *lx)
{
    while (lx->p < lx->end && isspace((unsigned char)*lx->p)) {
        if (*lx->p == '\n')
            lx->next_line++;
        lx->p++;
    }
    lx->line = lx->next_line;
    if (lx->p >= lx->end)
        return 0;
    size_t n = 0;
    while (lx->p < lx->end && !isspace((unsigned char)*lx->p)) {
        if (n + 1 < sizeof lx->tok)
            lx->tok[n++] = *lx->p;
        lx->p++;
    }
    lx->tok[n] = '\0';
    return 1;
}

static int lex_fail(lexer *lx, const char *expected)
{
    if (lx->p >= lx->end && lx->tok[0] == '\0')
        return av_error_set(lx->err, "%s:%d: expected %s, got the end of the file",
                            lx->name, lx->line, expected);
    return av_error_set(lx->err, "%s:%d: expected %s, got '%s'", lx->name, lx->line,
                        expected, lx->tok);
}

static int lex_expect(lexer *lx, const char *word)
{
    char what[80];
    snprintf(what, sizeof what, "'%s'", word);
    if (!lex_next(lx)) {
        lx->tok[0] = '\0';
        return lex_fail(lx, what);
    }
    return strcmp(lx->tok, word) == 0 ? 0 : lex_fail(lx, what);
}

static int parse_double(const char *s, double *v)
{
    char *end;
    errno = 0;
    *v = strtod(s, &end);
    return (end != s && *end == '\0' && errno != ERANGE && isfinite(*v)) ? 0 : -1;
}

static int lex_number(lexer *lx, double *v, const char *what)
{
    if (!lex_next(lx)) {
        lx->tok[0] = '\0';
        return lex_fail(lx, what);
    }
    return parse_double(lx->tok, v) == 0 ? 0 : lex_fail(lx, what);
}

static int lex_int(lexer *lx, long *v, const char *what)
{
    if (!lex_next(lx)) {
        lx->tok[0] = '\0';
        return lex_fail(lx, what);
    }
    char *end;
    errno = 0;
    *v = strtol(lx->tok, &end, 10);
    return (end != lx->tok && *end == '\0' && errno == 0) ? 0 : lex_fail(lx, what);
}

/* ==== Hierarchy ==== */

static int add_joint(av_bvh *b, int *cap, const char *name, int parent, int end_site,
                     lexer *lx)
{
    if (b->njoints == *cap) {
        int nc = *cap ? *cap * 2 : 32;
        av_bvh_joint *j = realloc(b->joints, (size_t)nc * sizeof *j);
        if (!j)
            return av_error_set(lx->err, "%s: out of memory", lx->name);
        b->joints = j;
        *cap = nc;
    }
    av_bvh_joint *j = &b->joints[b->njoints];
    memset(j, 0, sizeof *j);
    j->parent = parent;
    j->is_end_site = end_site;
    j->first_channel = b->nchannels;
    if (end_site) {
        size_t n = strlen(b->joints[parent].name) + 5;
        j->name = malloc(n);
        if (j->name)
            snprintf(j->name, n, "%s_End", b->joints[parent].name);
    } else {
        j->name = strdup(name);
    }
    if (!j->name)
        return av_error_set(lx->err, "%s: out of memory", lx->name);
    return b->njoints++;
}

static int parse_offset(lexer *lx, double off[3])
{
    if (lex_expect(lx, "OFFSET") != 0)
        return -1;
    for (int i = 0; i < 3; i++)
        if (lex_number(lx, &off[i], "a number (OFFSET has 3 values)") != 0)
            return -1;
    return 0;
}

static int parse_channels(lexer *lx, av_bvh *b, int idx)
{
    long n;
    if (lex_expect(lx, "CHANNELS") != 0 ||
        lex_int(lx, &n, "a channel count (0 to 6)") != 0)
        return -1;
    if (n < 0 || n > 6)
        return av_error_set(lx->err, "%s:%d: joint '%s' declares %ld channels, expected "
                            "0 to 6", lx->name, lx->line, b->joints[idx].name, n);
    av_bvh_joint *j = &b->joints[idx];
    j->nchannels = (int)n;
    for (int c = 0; c < n; c++) {
        if (!lex_next(lx)) {
            lx->tok[0] = '\0';
            return lex_fail(lx, "a channel name (Xposition ... Zrotation)");
        }
        int found = -1;
        for (int k = 0; k < 6; k++)
            if (strcmp(lx->tok, CHANNEL_NAMES[k]) == 0)
                found = k;
        if (found < 0)
            return av_error_set(lx->err, "%s:%d: joint '%s' declares %ld channels but "
                                "channel %d is '%s', expected Xposition, Yposition, "
                                "Zposition, Xrotation, Yrotation or Zrotation", lx->name,
                                lx->line, j->name, n, c + 1, lx->tok);
        for (int k = 0; k < c; k++)
            if (j->channel[k] == found)
                return av_error_set(lx->err, "%s:%d: joint '%s' lists channel %s twice",
                                    lx->name, lx->line, j->name, lx->tok);
        j->channel[c] = (uint8_t)found;
    }
    b->nchannels += (int)n;
    return 0;
}

/* Parses "{ OFFSET ... CHANNELS ... children }" for joint idx. */
static int parse_joint_body(lexer *lx, av_bvh *b, int *cap, int idx, int depth)
{
    if (depth > 256)
        return av_error_set(lx->err, "%s:%d: hierarchy deeper than 256 joints", lx->name,
                            lx->line);
    double off[3];
    if (lex_expect(lx, "{") != 0 || parse_offset(lx, off) != 0)
        return -1;
    memcpy(b->joints[idx].offset, off, sizeof off);
    if (parse_channels(lx, b, idx) != 0)
        return -1;
    for (;;) {
        if (!lex_next(lx)) {
            lx->tok[0] = '\0';
            return lex_fail(lx, "'JOINT', 'End Site' or '}'");
        }
        if (strcmp(lx->tok, "}") == 0)
            return 0;
        if (strcmp(lx->tok, "JOINT") == 0) {
            if (!lex_next(lx)) {
                lx->tok[0] = '\0';
                return lex_fail(lx, "a joint name");
            }
            int child = add_joint(b, cap, lx->tok, idx, 0, lx);
            if (child < 0 || parse_joint_body(lx, b, cap, child, depth + 1) != 0)
                return -1;
        } else if (strcmp(lx->tok, "End") == 0) {
            if (lex_expect(lx, "Site") != 0)
                return -1;
            int child = add_joint(b, cap, NULL, idx, 1, lx);
            if (child < 0 || lex_expect(lx, "{") != 0 ||
                parse_offset(lx, b->joints[child].offset) != 0 || lex_expect(lx, "}") != 0)
                return -1;
        } else {
            return lex_fail(lx, "'JOINT', 'End Site' or '}'");
        }
    }
}

/* ==== Motion ==== */

/* Parses one frame line of exactly b->nchannels numbers starting at p. */
static int parse_frame_line(lexer *lx, av_bvh *b, int frame, const char *p,
                            const char *eol)
{
    double *row = b->motion + (size_t)frame * (size_t)b->nchannels;
    int count = 0;
    while (p < eol) {
        while (p < eol && isspace((unsigned char)*p))
            p++;
        if (p >= eol)
            break;
        const char *s = p;
        while (p < eol && !isspace((unsigned char)*p))
            p++;
        char buf[64];
        size_t n = (size_t)(p - s) < sizeof buf - 1 ? (size_t)(p - s) : sizeof buf - 1;
        memcpy(buf, s, n);
        buf[n] = '\0';
        double v;
        if (parse_double(buf, &v) != 0)
            return av_error_set(lx->err, "%s:%d: frame %d, value %d: expected a number, "
                                "got '%s'", lx->name, lx->next_line, frame + 1, count + 1,
                                buf);
        if (count < b->nchannels)
            row[count] = v;
        count++;
    }
    if (count != b->nchannels)
        return av_error_set(lx->err, "%s:%d: frame %d has %d values, expected %d (the "
                            "sum of the CHANNELS declarations)", lx->name, lx->next_line,
                            frame + 1, count, b->nchannels);
    return 0;
}

static int parse_motion(lexer *lx, av_bvh *b)
{
    long frames;
    if (lex_expect(lx, "MOTION") != 0)
        return -1;
    if (lex_expect(lx, "Frames:") != 0 || lex_int(lx, &frames, "a frame count") != 0)
        return -1;
    if (frames < 0 || frames > 100000000L)
        return av_error_set(lx->err, "%s:%d: frame count %ld out of range", lx->name,
                            lx->line, frames);
    if (lex_expect(lx, "Frame") != 0 || lex_expect(lx, "Time:") != 0 ||
        lex_number(lx, &b->frame_time, "a frame time in seconds") != 0)
        return -1;
    if (!(b->frame_time > 0))
        return av_error_set(lx->err, "%s:%d: frame time %g must be positive", lx->name,
                            lx->line, b->frame_time);
    b->nframes = (int)frames;
    size_t cells = (size_t)frames * (size_t)(b->nchannels ? b->nchannels : 1);
    /* Every value takes at least two bytes ("0 "): a big count the rest of
     * the text cannot hold is refused before it costs an allocation (found
     * by fuzz_bvh: a 48-byte file declaring 10^8 frames asked for 4 GB).
     * Small shortfalls go on to the clearer "file has N frames" message. */
    size_t room = (size_t)(lx->end - lx->p) / 2 + 1;
    if (b->nchannels && cells > room && cells > 65536)
        return av_error_set(lx->err, "%s:%d: 'Frames: %ld' of %d channels, but the rest of "
                            "the file holds at most %zu values", lx->name, lx->line, frames,
                            b->nchannels, room);
    b->motion = calloc(cells, sizeof *b->motion);
    if (!b->motion)
        return av_error_set(lx->err, "%s: out of memory for %ld frames", lx->name, frames);
    /* Skip the rest of the "Frame Time" line. */
    while (lx->p < lx->end && *lx->p != '\n')
        lx->p++;
    int frame = 0;
    while (lx->p < lx->end) {
        lx->p++; /* the '\n' */
        lx->next_line++;
        const char *eol = memchr(lx->p, '\n', (size_t)(lx->end - lx->p));
        if (!eol)
            eol = lx->end;
        const char *q = lx->p;
        while (q < eol && isspace((unsigned char)*q))
            q++;
        if (q < eol) {
            if (frame >= frames)
                return av_error_set(lx->err, "%s:%d: more frame lines than the %ld "
                                    "declared by 'Frames:'", lx->name, lx->next_line,
                                    frames);
            if (b->nchannels == 0)
                return av_error_set(lx->err, "%s:%d: frame data but no joint has channels",
                                    lx->name, lx->next_line);
            if (parse_frame_line(lx, b, frame, q, eol) != 0)
                return -1;
            frame++;
        }
        lx->p = eol;
    }
    if (frame < frames)
        return av_error_set(lx->err, "%s: truncated: 'Frames:' declares %ld frames, the "
                            "file has %d", lx->name, frames, frame);
    return 0;
}

int av_bvh_parse(av_bvh *b, const char *text, size_t len, const char *name, av_error *err)
{
    memset(b, 0, sizeof *b);
    lexer lx = {.p = text, .end = text + len, .name = name, .line = 1, .next_line = 1,
                .err = err};
    int cap = 0;
    /* A UTF-8 byte-order mark is tolerated. */
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        lx.p += 3;
    if (lex_expect(&lx, "HIERARCHY") != 0 || lex_expect(&lx, "ROOT") != 0)
        goto fail;
    if (!lex_next(&lx)) {
        lx.tok[0] = '\0';
        lex_fail(&lx, "a root joint name");
        goto fail;
    }
    if (add_joint(b, &cap, lx.tok, -1, 0, &lx) < 0 || parse_joint_body(&lx, b, &cap, 0, 0) != 0)
        goto fail;
    if (parse_motion(&lx, b) != 0)
        goto fail;
    return 0;
fail:
    av_bvh_free(b);
    return -1;
}

int av_bvh_load(av_bvh *b, const char *path, av_error *err)
{
    char *text;
    size_t len;
    memset(b, 0, sizeof *b);
    if (av_file_read_all(path, &text, &len, err) != 0)
        return -1;
    int rc = av_bvh_parse(b, text, len, path, err);
    free(text);
    return rc;
}

void av_bvh_free(av_bvh *b)
{
    if (!b)
        return;
    for (int i = 0; i < b->njoints; i++)
        free(b->joints[i].name);
    free(b->joints);
    free(b->motion);
    memset(b, 0, sizeof *b);
}

int av_bvh_find_joint(const av_bvh *b, const char *name)
{
    for (int i = 0; i < b->njoints; i++)
        if (!b->joints[i].is_end_site && strcmp(b->joints[i].name, name) == 0)
            return i;
    return -1;
}

/* ==== Writer ==== */

typedef struct sbuf {
    char *s;
    size_t len, cap;
    int oom;
} sbuf;

static void sb_printf(sbuf *sb, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_printf(sbuf *sb, const char *fmt, ...)
{
    if (sb->oom)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(sb->s ? sb->s + sb->len : NULL, sb->cap - sb->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            sb->oom = 1;
            return;
        }
        if (sb->len + (size_t)n < sb->cap) {
            sb->len += (size_t)n;
            return;
        }
        size_t cap = sb->cap ? sb->cap * 2 : 65536;
        while (cap <= sb->len + (size_t)n)
            cap *= 2;
        char *s = realloc(sb->s, cap);
        if (!s) {
            sb->oom = 1;
            return;
        }
        sb->s = s;
        sb->cap = cap;
    }
}

/* Shortest fixed-point form with 6 decimals: exact to 5e-7, compact. */
static void sb_number(sbuf *sb, double v)
{
    char buf[64];
    snprintf(buf, sizeof buf, "%.6f", v);
    char *dot = strchr(buf, '.');
    if (dot) {
        char *e = buf + strlen(buf) - 1;
        while (e > dot && *e == '0')
            *e-- = '\0';
        if (e == dot)
            *e = '\0';
    }
    if (strcmp(buf, "-0") == 0)
        strcpy(buf, "0");
    sb_printf(sb, "%s", buf);
}

static void indent(sbuf *sb, int depth)
{
    for (int i = 0; i < depth; i++)
        sb_printf(sb, "\t");
}

static void write_joint(sbuf *sb, const av_bvh *b, int idx, int depth)
{
    const av_bvh_joint *j = &b->joints[idx];
    indent(sb, depth);
    if (j->is_end_site)
        sb_printf(sb, "End Site\n");
    else
        sb_printf(sb, "%s %s\n", j->parent < 0 ? "ROOT" : "JOINT", j->name);
    indent(sb, depth);
    sb_printf(sb, "{\n");
    indent(sb, depth + 1);
    sb_printf(sb, "OFFSET");
    for (int k = 0; k < 3; k++) {
        sb_printf(sb, " ");
        sb_number(sb, j->offset[k]);
    }
    sb_printf(sb, "\n");
    if (!j->is_end_site) {
        indent(sb, depth + 1);
        sb_printf(sb, "CHANNELS %d", j->nchannels);
        for (int c = 0; c < j->nchannels; c++)
            sb_printf(sb, " %s", CHANNEL_NAMES[j->channel[c]]);
        sb_printf(sb, "\n");
        for (int c = idx + 1; c < b->njoints; c++)
            if (b->joints[c].parent == idx)
                write_joint(sb, b, c, depth + 1);
    }
    indent(sb, depth);
    sb_printf(sb, "}\n");
}

char *av_bvh_format(const av_bvh *b, size_t *len)
{
    sbuf sb = {0};
    sb_printf(&sb, "HIERARCHY\n");
    if (b->njoints > 0)
        write_joint(&sb, b, 0, 0);
    sb_printf(&sb, "MOTION\nFrames: %d\nFrame Time: %.9g\n", b->nframes, b->frame_time);
    for (int f = 0; f < b->nframes; f++) {
        const double *row = b->motion + (size_t)f * (size_t)b->nchannels;
        for (int c = 0; c < b->nchannels; c++) {
            if (c)
                sb_printf(&sb, " ");
            sb_number(&sb, row[c]);
        }
        sb_printf(&sb, "\n");
    }
    if (sb.oom) {
        free(sb.s);
        return NULL;
    }
    if (len)
        *len = sb.len;
    return sb.s;
}

int av_bvh_save(const av_bvh *b, const char *path, av_error *err)
{
    size_t len;
    char *text = av_bvh_format(b, &len);
    if (!text)
        return av_error_set(err, "%s: out of memory formatting BVH", path);
    int rc = av_file_write_atomic(path, text, len, err);
    free(text);
    return rc;
}
