/* av_textgrid: a Praat TextGrid reader (see av_textgrid.h).
 *
 * A lexer turns the text into values — numbers, quoted strings ("" is a
 * quote inside one), the flags <exists>/<absent> — and skips what only the
 * long format has: labels ("xmin", "intervals"), "=", ":", and bracketed
 * indices ("[3]"). The parser then reads the fixed sequence of values a
 * TextGrid is, and checks what it can: counts, ordered non-overlapping
 * intervals inside their tier, no trailing values.
 */
#include "av_textgrid.h"
#include "av_fileio.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ITEMS 10000000
#define TOLERANCE 1e-6   /* seconds: rounding in files written by other tools */
/* The fewest bytes one tier, interval or point can take ("0 \"\"" and a
 * separator): a count larger than the bytes left / this is refused before
 * anything is allocated, so a 100-byte file cannot ask for 240 MB. */
#define MIN_ITEM_BYTES 4

enum { T_END, T_NUMBER, T_STRING, T_FLAG };

typedef struct lexer {
    const char *p, *end, *name;
    int line;
    /* the current token */
    int kind, tok_line;
    double number;
    char *string;       /* malloc'd, for T_STRING */
    int flag;           /* 1 <exists>, 0 <absent> */
    av_error *err;
} lexer;

/* ==== Encoding ==== */

static size_t put_utf8(char *out, unsigned cp)
{
    if (cp < 0x80) {
        out[0] = (char)cp;
        return 1;
    }
    if (cp < 0x800) {
        out[0] = (char)(0xC0 | cp >> 6);
        out[1] = (char)(0x80 | (cp & 0x3F));
        return 2;
    }
    if (cp < 0x10000) {
        out[0] = (char)(0xE0 | cp >> 12);
        out[1] = (char)(0x80 | (cp >> 6 & 0x3F));
        out[2] = (char)(0x80 | (cp & 0x3F));
        return 3;
    }
    out[0] = (char)(0xF0 | cp >> 18);
    out[1] = (char)(0x80 | (cp >> 12 & 0x3F));
    out[2] = (char)(0x80 | (cp >> 6 & 0x3F));
    out[3] = (char)(0x80 | (cp & 0x3F));
    return 4;
}

/* UTF-16 (after its BOM) to a malloc'd UTF-8 string. */
static char *utf16_to_utf8(const unsigned char *d, size_t len, int big_endian, size_t *out_len)
{
    char *out = malloc(len / 2 * 3 + 1);
    if (!out)
        return NULL;
    size_t n = 0;
    for (size_t i = 0; i + 1 < len; i += 2) {
        unsigned u = big_endian ? (unsigned)d[i] << 8 | d[i + 1] : (unsigned)d[i + 1] << 8 | d[i];
        if (u >= 0xD800 && u < 0xDC00 && i + 3 < len) {
            unsigned v = big_endian ? (unsigned)d[i + 2] << 8 | d[i + 3]
                                    : (unsigned)d[i + 3] << 8 | d[i + 2];
            if (v >= 0xDC00 && v < 0xE000) {
                u = 0x10000 + ((u - 0xD800) << 10) + (v - 0xDC00);
                i += 2;
            }
        }
        n += put_utf8(out + n, u);
    }
    out[n] = '\0';
    *out_len = n;
    return out;
}

/* ==== Lexer ==== */

static int lex_error(lexer *lx, int line, const char *what)
{
    return av_error_set(lx->err, "%s:%d: %s", lx->name, line, what);
}

static void skip_space_and_labels(lexer *lx)
{
    while (lx->p < lx->end) {
        unsigned char c = (unsigned char)*lx->p;
        if (c == '\n') {
            lx->line++;
            lx->p++;
        } else if (isspace(c) || c == '=' || c == ':') {
            lx->p++;
        } else if (c == '!') {          /* comment to the end of the line */
            while (lx->p < lx->end && *lx->p != '\n')
                lx->p++;
        } else if (c == '[') {          /* an index: "[3]", "[]" */
            while (lx->p < lx->end && *lx->p != ']' && *lx->p != '\n')
                lx->p++;
            if (lx->p < lx->end && *lx->p == ']')
                lx->p++;
        } else if (isalpha(c) || c == '_') {  /* a label: "xmin", "tiers?" */
            while (lx->p < lx->end && (isalnum((unsigned char)*lx->p) || *lx->p == '_' ||
                                       *lx->p == '?'))
                lx->p++;
        } else {
            break;
        }
    }
}

static int lex_string(lexer *lx)
{
    size_t cap = 64, n = 0;
    char *out = malloc(cap);
    if (!out)
        return lex_error(lx, lx->tok_line, "out of memory");
    lx->p++;
    for (;;) {
        if (lx->p >= lx->end) {
            free(out);
            return lex_error(lx, lx->tok_line, "a string is not closed (missing '\"')");
        }
        char c = *lx->p++;
        if (c == '"') {
            if (lx->p < lx->end && *lx->p == '"')
                lx->p++;             /* "" is one quote */
            else
                break;
        }
        if (c == '\n')
            lx->line++;
        if (n + 2 > cap) {
            char *o = realloc(out, cap *= 2);
            if (!o) {
                free(out);
                return lex_error(lx, lx->tok_line, "out of memory");
            }
            out = o;
        }
        out[n++] = c;
    }
    out[n] = '\0';
    lx->string = out;
    lx->kind = T_STRING;
    return 0;
}

/* Reads the next value into lx->kind and its field. */
static int lex_next(lexer *lx)
{
    free(lx->string);
    lx->string = NULL;
    skip_space_and_labels(lx);
    lx->tok_line = lx->line;
    if (lx->p >= lx->end) {
        lx->kind = T_END;
        return 0;
    }
    char c = *lx->p;
    if (c == '"')
        return lex_string(lx);
    if (c == '<') {
        size_t left = (size_t)(lx->end - lx->p);
        if (left >= 8 && memcmp(lx->p, "<exists>", 8) == 0) {
            lx->flag = 1;
            lx->p += 8;
        } else if (left >= 8 && memcmp(lx->p, "<absent>", 8) == 0) {
            lx->flag = 0;
            lx->p += 8;
        } else {
            return lex_error(lx, lx->line, "unknown flag (expected <exists> or <absent>)");
        }
        lx->kind = T_FLAG;
        return 0;
    }
    char buf[64];
    size_t n = 0;
    while (lx->p < lx->end && n + 1 < sizeof buf && !isspace((unsigned char)*lx->p))
        buf[n++] = *lx->p++;
    buf[n] = '\0';
    char *endp;
    errno = 0;
    lx->number = strtod(buf, &endp);
    if (n == 0 || *endp != '\0' || errno != 0 || !isfinite(lx->number)) {
        char msg[128];
        snprintf(msg, sizeof msg, "'%.40s' is not a number, a string or a label", buf);
        return lex_error(lx, lx->tok_line, msg);
    }
    lx->kind = T_NUMBER;
    return 0;
}

/* ==== Parser ==== */

static const char *kind_name(int kind)
{
    return kind == T_END ? "the end of the file" : kind == T_NUMBER ? "a number"
         : kind == T_STRING ? "a string" : "a flag";
}

static int expect(lexer *lx, int kind, const char *what)
{
    if (lex_next(lx) != 0)
        return -1;
    if (lx->kind != kind)
        return av_error_set(lx->err, "%s:%d: expected %s (%s), found %s", lx->name,
                            lx->tok_line, kind_name(kind), what, kind_name(lx->kind));
    return 0;
}

static int expect_count(lexer *lx, const char *what, int *out)
{
    if (expect(lx, T_NUMBER, what) != 0)
        return -1;
    if (lx->number < 0 || lx->number > MAX_ITEMS || lx->number != floor(lx->number))
        return av_error_set(lx->err, "%s:%d: %s is %g, not a count in 0..%d", lx->name,
                            lx->tok_line, what, lx->number, MAX_ITEMS);
    size_t left = (size_t)(lx->end - lx->p);
    if (lx->number > (double)(left / MIN_ITEM_BYTES))
        return av_error_set(lx->err, "%s:%d: %s is %g, but the %zu bytes left in the file "
                            "hold at most %zu", lx->name, lx->tok_line, what, lx->number,
                            left, left / MIN_ITEM_BYTES);
    *out = (int)lx->number;
    return 0;
}

static char *take_string(lexer *lx)
{
    char *s = lx->string;
    lx->string = NULL;
    return s;
}

static int parse_item(lexer *lx, av_tg_tier *t, int i)
{
    av_tg_item *it = &t->items[i];
    char what[96];
    snprintf(what, sizeof what, "the %s of %s %d", t->is_point ? "time" : "xmin",
             t->is_point ? "point" : "interval", i + 1);
    if (expect(lx, T_NUMBER, what) != 0)
        return -1;
    int line = lx->tok_line;
    it->xmin = it->xmax = lx->number;
    if (!t->is_point) {
        snprintf(what, sizeof what, "the xmax of interval %d", i + 1);
        if (expect(lx, T_NUMBER, what) != 0)
            return -1;
        it->xmax = lx->number;
    }
    snprintf(what, sizeof what, "the text of %s %d", t->is_point ? "point" : "interval", i + 1);
    if (expect(lx, T_STRING, what) != 0)
        return -1;
    it->text = take_string(lx);
    double prev = i > 0 ? t->items[i - 1].xmax : t->xmin;
    if (it->xmax < it->xmin || it->xmin < prev - TOLERANCE || it->xmax > t->xmax + TOLERANCE)
        return av_error_set(lx->err, "%s:%d: tier \"%s\": %s %d spans %g..%g, out of order "
                            "or outside the tier (%g..%g)", lx->name, line, t->name,
                            t->is_point ? "point" : "interval", i + 1, it->xmin, it->xmax,
                            t->xmin, t->xmax);
    return 0;
}

static int parse_tier(lexer *lx, av_tg_tier *t, int index)
{
    char what[64];
    snprintf(what, sizeof what, "the class of tier %d", index + 1);
    if (expect(lx, T_STRING, what) != 0)
        return -1;
    if (strcmp(lx->string, "IntervalTier") == 0)
        t->is_point = 0;
    else if (strcmp(lx->string, "TextTier") == 0)
        t->is_point = 1;
    else
        return av_error_set(lx->err, "%s:%d: tier %d has class \"%s\" (expected "
                            "\"IntervalTier\" or \"TextTier\")", lx->name, lx->tok_line,
                            index + 1, lx->string);
    snprintf(what, sizeof what, "the name of tier %d", index + 1);
    if (expect(lx, T_STRING, what) != 0)
        return -1;
    t->name = take_string(lx);
    if (expect(lx, T_NUMBER, "the tier's xmin") != 0)
        return -1;
    t->xmin = lx->number;
    if (expect(lx, T_NUMBER, "the tier's xmax") != 0)
        return -1;
    t->xmax = lx->number;
    if (expect_count(lx, t->is_point ? "the number of points" : "the number of intervals",
                     &t->n) != 0)
        return -1;
    t->items = calloc(t->n ? (size_t)t->n : 1, sizeof *t->items);
    if (!t->items)
        return av_error_set(lx->err, "%s: out of memory", lx->name);
    for (int i = 0; i < t->n; i++)
        if (parse_item(lx, t, i) != 0)
            return -1;
    return 0;
}

static int parse_header(lexer *lx, av_textgrid *tg)
{
    if (expect(lx, T_STRING, "File type = \"ooTextFile\"") != 0)
        return -1;
    if (strncmp(lx->string, "ooTextFile", 10) != 0)
        return av_error_set(lx->err, "%s:%d: file type \"%s\", not a Praat text file "
                            "(\"ooTextFile\")", lx->name, lx->tok_line, lx->string);
    if (expect(lx, T_STRING, "Object class = \"TextGrid\"") != 0)
        return -1;
    if (strcmp(lx->string, "TextGrid") != 0)
        return av_error_set(lx->err, "%s:%d: object class \"%s\", not \"TextGrid\"", lx->name,
                            lx->tok_line, lx->string);
    if (expect(lx, T_NUMBER, "xmin") != 0 || (tg->xmin = lx->number, 0) ||
        expect(lx, T_NUMBER, "xmax") != 0)
        return -1;
    tg->xmax = lx->number;
    if (tg->xmax < tg->xmin)
        return av_error_set(lx->err, "%s:%d: xmax %g is before xmin %g", lx->name,
                            lx->tok_line, tg->xmax, tg->xmin);
    return 0;
}

int av_textgrid_parse(av_textgrid *tg, const char *data, size_t len, const char *name,
                      av_error *err)
{
    memset(tg, 0, sizeof *tg);
    const unsigned char *u = (const unsigned char *)data;
    char *converted = NULL;
    if (len >= 2 && ((u[0] == 0xFF && u[1] == 0xFE) || (u[0] == 0xFE && u[1] == 0xFF))) {
        converted = utf16_to_utf8(u + 2, len - 2, u[0] == 0xFE, &len);
        if (!converted)
            return av_error_set(err, "%s: out of memory", name);
        data = converted;
    } else if (len >= 3 && u[0] == 0xEF && u[1] == 0xBB && u[2] == 0xBF) {
        data += 3;
        len -= 3;
    }
    lexer lx = {.p = data, .end = data + len, .name = name, .line = 1, .err = err};
    int rc = parse_header(&lx, tg);
    if (rc == 0)
        rc = expect(&lx, T_FLAG, "tiers? <exists>");
    if (rc == 0 && lx.flag && expect_count(&lx, "the number of tiers", &tg->ntiers) != 0)
        rc = -1;
    if (rc == 0 && tg->ntiers > 0) {
        tg->tiers = calloc((size_t)tg->ntiers, sizeof *tg->tiers);
        if (!tg->tiers)
            rc = av_error_set(err, "%s: out of memory", name);
    }
    for (int i = 0; rc == 0 && i < tg->ntiers; i++)
        rc = parse_tier(&lx, &tg->tiers[i], i);
    if (rc == 0 && lex_next(&lx) == 0 && lx.kind != T_END)
        rc = av_error_set(err, "%s:%d: %s after the last tier", name, lx.tok_line,
                          kind_name(lx.kind));
    else if (rc == 0 && lx.kind != T_END)
        rc = -1;
    free(lx.string);
    free(converted);
    if (rc != 0)
        av_textgrid_free(tg);
    return rc;
}

int av_textgrid_load(av_textgrid *tg, const char *path, av_error *err)
{
    char *data;
    size_t len;
    memset(tg, 0, sizeof *tg);
    if (av_file_read_all(path, &data, &len, err) != 0)
        return -1;
    int rc = av_textgrid_parse(tg, data, len, path, err);
    free(data);
    return rc;
}

void av_textgrid_free(av_textgrid *tg)
{
    for (int i = 0; tg->tiers && i < tg->ntiers; i++) {
        av_tg_tier *t = &tg->tiers[i];
        for (int k = 0; t->items && k < t->n; k++)
            free(t->items[k].text);
        free(t->items);
        free(t->name);
    }
    free(tg->tiers);
    memset(tg, 0, sizeof *tg);
}

const av_tg_tier *av_textgrid_tier(const av_textgrid *tg, const char *name)
{
    for (int i = 0; i < tg->ntiers; i++)
        if (tg->tiers[i].name && strcmp(tg->tiers[i].name, name) == 0)
            return &tg->tiers[i];
    return NULL;
}

int av_arpabet_is_vowel(const char *phone)
{
    size_t n = phone ? strlen(phone) : 0;
    return n >= 2 && isalpha((unsigned char)phone[0]) && phone[n - 1] >= '0' &&
           phone[n - 1] <= '2';
}
