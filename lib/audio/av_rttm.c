/* av_rttm: the RTTM reader (see av_rttm.h).
 *
 * Line by line: split on blanks, keep SPEAKER rows of the wanted file id,
 * check their numbers, intern speaker names in order of appearance, then
 * sort the turns by start. Everything else in the file is skipped, so one
 * RTTM listing a whole corpus serves each of its recordings.
 */
#include "av_rttm.h"
#include "av_fileio.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_FIELDS 16
#define MAX_TURNS 10000000

/* ==== Rows ==== */

/* Splits line (modified in place) on spaces and tabs; returns the count. */
static int split(char *line, char **field)
{
    int n = 0;
    char *save = NULL;
    for (char *t = strtok_r(line, " \t\r", &save); t; t = strtok_r(NULL, " \t\r", &save)) {
        if (n == MAX_FIELDS)
            return MAX_FIELDS + 1;
        field[n++] = t;
    }
    return n;
}

static int parse_time(const char *s, const char *name, int line, const char *what, double *out,
                      av_error *err)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v))
        return av_error_set(err, "%s:%d: SPEAKER row: %s '%s' is not a number", name, line, what, s);
    if (v < 0)
        return av_error_set(err, "%s:%d: SPEAKER row: %s %s is negative", name, line, what, s);
    if (v > AV_RTTM_MAX_SECONDS)
        return av_error_set(err, "%s:%d: SPEAKER row: %s %s s is beyond %g s (a recording "
                            "longer than a year?)", name, line, what, s, AV_RTTM_MAX_SECONDS);
    *out = v;
    return 0;
}

static int speaker_index(av_rttm *r, const char *name)
{
    for (int i = 0; i < r->nspeakers; i++)
        if (strcmp(r->speakers[i], name) == 0)
            return i;
    char **a = realloc(r->speakers, (size_t)(r->nspeakers + 1) * sizeof *a);
    if (!a)
        return -1;
    r->speakers = a;
    if (!(a[r->nspeakers] = strdup(name)))
        return -1;
    return r->nspeakers++;
}

static int add_turn(av_rttm *r, double start, double dur, const char *speaker, int *cap)
{
    if (r->nturns == *cap) {
        if (*cap >= MAX_TURNS)
            return -1;
        *cap = *cap ? *cap * 2 : 64;
        av_rttm_turn *t = realloc(r->turns, (size_t)*cap * sizeof *t);
        if (!t)
            return -1;
        r->turns = t;
    }
    int s = speaker_index(r, speaker);
    if (s < 0)
        return -1;
    r->turns[r->nturns++] = (av_rttm_turn){start, start + dur, s};
    return 0;
}

/* Appends a file id to the list of ids seen (for the "no rows" message). */
static void note_id(char *ids, size_t cap, const char *id)
{
    size_t n = strlen(id), len = strlen(ids);
    for (const char *p = ids; (p = strstr(p, id)); p += n)
        if ((p == ids || p[-1] == ' ') && (p[n] == ',' || p[n] == '\0'))
            return;
    if (len + n + 3 < cap)
        snprintf(ids + len, cap - len, "%s%s", len ? ", " : "", id);
}

static int by_start(const void *a, const void *b)
{
    const av_rttm_turn *x = a, *y = b;
    return (x->start > y->start) - (x->start < y->start);
}

/* ==== Reading ==== */

int av_rttm_parse(const char *text, size_t len, const char *name, const char *file_id,
                  av_rttm *out, av_error *err)
{
    memset(out, 0, sizeof *out);
    char ids[512] = "";
    int cap = 0, lineno = 0;
    const char *p = text, *end = text + len;
    while (p < end) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        size_t n = nl ? (size_t)(nl - p) : (size_t)(end - p);
        lineno++;
        char *line = malloc(n + 1);
        if (!line) {
            av_rttm_free(out);
            return av_error_set(err, "%s: out of memory", name);
        }
        memcpy(line, p, n);
        line[n] = '\0';
        p += n + 1;
        char *f[MAX_FIELDS];
        int nf = split(line, f);
        int rc = 0;
        if (nf == 0 || f[0][0] == ';' || f[0][0] == '#' || strcmp(f[0], "SPEAKER") != 0) {
            /* blank, comment, or another row type */
        } else if (nf < 8 || nf > 10) {
            rc = av_error_set(err, "%s:%d: SPEAKER row has %d fields, expected 10 (SPEAKER file "
                              "channel start duration <NA> <NA> speaker <NA> <NA>)",
                              name, lineno, nf > MAX_FIELDS ? nf - 1 : nf);
        } else {
            note_id(ids, sizeof ids, f[1]);
            double start, dur;
            if (strcmp(f[1], file_id) != 0)
                rc = 0;
            else if (parse_time(f[3], name, lineno, "start", &start, err) ||
                     parse_time(f[4], name, lineno, "duration", &dur, err))
                rc = -1;
            else if (dur > 0 && add_turn(out, start, dur, f[7], &cap) != 0)
                rc = av_error_set(err, "%s:%d: out of memory (or more than %d turns)", name,
                                  lineno, MAX_TURNS);
        }
        free(line);
        if (rc) {
            av_rttm_free(out);
            return -1;
        }
    }
    if (out->nturns == 0) {
        av_rttm_free(out);
        return av_error_set(err, "%s: no SPEAKER rows for file id '%s' (the file has: %s)", name,
                            file_id, ids[0] ? ids : "none");
    }
    qsort(out->turns, (size_t)out->nturns, sizeof *out->turns, by_start);
    return 0;
}

int av_rttm_read(const char *path, const char *file_id, av_rttm *out, av_error *err)
{
    char *text;
    size_t len;
    memset(out, 0, sizeof *out);
    if (av_file_read_all(path, &text, &len, err) != 0)
        return -1;
    int rc = av_rttm_parse(text, len, path, file_id, out, err);
    free(text);
    return rc;
}

void av_rttm_free(av_rttm *r)
{
    for (int i = 0; i < r->nspeakers; i++)
        free(r->speakers[i]);
    free(r->speakers);
    free(r->turns);
    memset(r, 0, sizeof *r);
}

/* ==== Using the turns ==== */

void av_rttm_file_id(const char *path, char *out, size_t cap)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    size_t n = dot && dot != base ? (size_t)(dot - base) : strlen(base);
    snprintf(out, cap, "%.*s", (int)n, base);
}

int av_rttm_mask(const av_rttm *r, int speaker, double frame_s, int nframes, unsigned char *mask)
{
    memset(mask, 0, (size_t)nframes);
    for (int i = 0; i < r->nturns; i++) {
        const av_rttm_turn *t = &r->turns[i];
        if (t->speaker != speaker)
            continue;
        /* frames k with k·f < end and (k+1)·f > start, in double until
         * clamped to the frames asked for (a tiny frame_s and a long turn
         * would not fit a long) */
        double fa = floor(t->start / frame_s), fb = ceil(t->end / frame_s);
        long a = fa > nframes ? nframes : (long)fa, b = fb > nframes ? nframes : (long)fb;
        for (long k = a < 0 ? 0 : a; k < b && k < nframes; k++)
            mask[k] = 1;
    }
    int marked = 0;
    for (int k = 0; k < nframes; k++)
        marked += mask[k];
    return marked;
}
