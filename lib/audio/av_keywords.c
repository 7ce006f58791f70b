/* av_keywords: PocketSphinx keyword spotting on a live voice (see av_keywords.h). */
#include "av_keywords.h"
#include "av_config.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <pocketsphinx.h>
#include <sphinxbase/err.h>

#define FRAME_SAMPLES 160            /* 10 ms frames at 16 kHz (PocketSphinx's -frate 100) */
#define SPURT_GAP_S 0.1              /* audio this far after the last: a new spurt */
#define NSPANS 64                    /* spurts remembered for mapping frames to time */
#define MAX_PENDING 64               /* final hits not yet handed out */
#define SCAN_MARGIN_FRAMES 300       /* detections older than this were settled before */
#define PAD_S 0.3                    /* quiet appended at the end of a talk spurt */

struct av_keywords_set {
    int n;
    char *word[AV_KEYWORDS_MAX_WORDS];    /* as configured, for reports */
    char *phrase[AV_KEYWORDS_MAX_WORDS];  /* lower case, as the decoder names it */
    char model_dir[1024];
    int dict_fd, kws_fd;                  /* memfds: the decoders read them by path */
    char dict_path[64], kws_path[64];
    int delay;
};

typedef struct span {
    long long sample;                /* first sample of the spurt in the decoder's stream */
    double t;                        /* its stream time */
} span;

struct av_keywords {
    const av_keywords_set *set;
    ps_decoder_t *ps;
    long long fed;                   /* samples fed to the decoder */
    span spans[NSPANS];
    int nspans, new_span;
    int scan_floor;                  /* frames: detections ending before were settled */
    int last_ef[AV_KEYWORDS_MAX_WORDS]; /* per word: end frame of its last hit */
    av_keyword_hit pending[MAX_PENDING];
    int npending;
    unsigned noise;                  /* the padding's generator */
    int finished;
};

/* ==== The word set ==== */

static int check_word(const char *w, int i, av_error *err)
{
    size_t len = w ? strlen(w) : 0;
    if (len == 0 || len > 64)
        return av_error_set(err, "keywords: word %d: need 1 to 64 characters", i + 1);
    for (const char *p = w; *p; p++)
        if (!(isalnum((unsigned char)*p) || *p == '\'' || *p == ' ' || *p == '-'))
            return av_error_set(err, "keywords: word '%s': only letters, digits, ', - and "
                                "spaces (a phrase) are allowed", w);
    if (w[0] == ' ' || w[len - 1] == ' ' || strstr(w, "  "))
        return av_error_set(err, "keywords: word '%s': single spaces between words only", w);
    return 0;
}

static char *lower_dup(const char *s)
{
    char *d = strdup(s);
    for (char *p = d; p && *p; p++)
        *p = (char)tolower((unsigned char)*p);
    return d;
}

/* A memfd holding text, readable by path (PocketSphinx opens files by name). */
static int memfd_text(const char *name, const char *text, size_t len, char *path,
                      size_t pathsz, av_error *err)
{
    int fd = memfd_create(name, MFD_CLOEXEC);
    if (fd < 0)
        return av_error_set(err, "keywords: memfd_create: %s", strerror(errno));
    for (size_t off = 0; off < len;) {
        ssize_t w = write(fd, text + off, len - off);
        if (w <= 0) {
            close(fd);
            return av_error_set(err, "keywords: writing the %s: %s", name, strerror(errno));
        }
        off += (size_t)w;
    }
    snprintf(path, pathsz, "/proc/self/fd/%d", fd);
    if (access(path, R_OK) != 0) {
        close(fd);
        return av_error_set(err, "keywords: %s is not readable (is /proc mounted?)", path);
    }
    return fd;
}

/* Is the dictionary word `w` (maybe "word(2)") one of the words of our phrases? */
static int wanted(const av_keywords_set *s, const char *w, size_t len)
{
    const char *paren = memchr(w, '(', len);
    if (paren)
        len = (size_t)(paren - w);
    for (int i = 0; i < s->n; i++)
        for (const char *p = s->phrase[i]; *p;) {
            size_t l = strcspn(p, " ");
            if (l == len && strncmp(p, w, len) == 0)
                return 1;
            p += l;
            p += *p == ' ';
        }
    return 0;
}

/* The dictionary's lines for our words, and a check that every word has one. */
static char *extract_dict(const av_keywords_set *s, const char *dict, size_t *outlen,
                          av_error *err)
{
    FILE *f = fopen(dict, "r");
    if (!f) {
        av_error_set(err, "keywords: dictionary %s: %s", dict, strerror(errno));
        return NULL;
    }
    size_t cap = 4096, len = 0;
    char *out = malloc(cap);
    char line[1024];
    while (out && fgets(line, sizeof line, f)) {
        size_t wl = strcspn(line, " \t\n");
        if (wl == 0 || !wanted(s, line, wl))
            continue;
        size_t ll = strlen(line);
        if (len + ll + 2 > cap) {
            char *o = realloc(out, cap *= 2);
            if (!o) {
                free(out);
                out = NULL;
                break;
            }
            out = o;
        }
        memcpy(out + len, line, ll);
        len += ll;
        if (line[ll - 1] != '\n')
            out[len++] = '\n';
    }
    fclose(f);
    if (!out) {
        av_error_set(err, "keywords: out of memory");
        return NULL;
    }
    out[len] = 0;
    /* every word of every phrase must be there */
    for (int i = 0; i < s->n; i++)
        for (const char *p = s->phrase[i]; *p;) {
            size_t l = strcspn(p, " ");
            int found = 0;
            for (const char *q = out; *q && !found; q = strchr(q, '\n') + 1) {
                size_t ql = strcspn(q, " \t(");
                found = ql == l && strncmp(q, p, l) == 0;
            }
            if (!found) {
                av_error_set(err, "keywords: '%.*s' (in '%s') is not in the dictionary %s",
                             (int)l, p, s->word[i], dict);
                free(out);
                return NULL;
            }
            p += l;
            p += *p == ' ';
        }
    *outlen = len;
    return out;
}

static char *kws_text(const av_keywords_set *s, const av_keyword_spec *words,
                      const av_keywords_options *opt, size_t *len)
{
    size_t cap = 128;
    for (int i = 0; i < s->n; i++)
        cap += strlen(s->phrase[i]) + 32;
    char *t = malloc(cap);
    size_t n = 0;
    for (int i = 0; t && i < s->n; i++) {
        double thr = words[i].threshold > 0 ? words[i].threshold : opt->threshold;
        /* no space before the '/': PocketSphinx would keep it in the word */
        n += (size_t)snprintf(t + n, cap - n, "%s/%.6g/\n", s->phrase[i], thr);
    }
    *len = n;
    return t;
}

static int check_options(const av_keywords_options *o, const char *model_dir, av_error *err)
{
    if (!(o->threshold > 0 && o->threshold <= 1e100))
        return av_error_set(err, "keywords: default threshold %g: need a number in (0, 1e100]",
                            o->threshold);
    if (o->delay_frames < 0 || o->delay_frames > 100)
        return av_error_set(err, "keywords: delay %d frames: need 0..100", o->delay_frames);
    char mdef[1100];
    snprintf(mdef, sizeof mdef, "%s/mdef", model_dir);
    struct stat st;
    if (stat(mdef, &st) != 0)
        return av_error_set(err, "keywords: acoustic model %s has no mdef (install "
                            "pocketsphinx-en-us, or name another model)", model_dir);
    return 0;
}

static int check_threshold(const av_keyword_spec *w, av_error *err)
{
    if (w->threshold != 0 && !(w->threshold > 0 && w->threshold <= 1e100))
        return av_error_set(err, "keywords: threshold of '%s' is %g: need a number in "
                            "(0, 1e100]", w->word, w->threshold);
    return 0;
}

av_keywords_set *av_keywords_set_new(const av_keyword_spec *words, int n,
                                     const av_keywords_options *opt, av_error *err)
{
    av_keywords_options def = AV_KEYWORDS_OPTIONS_DEFAULT;
    if (!opt)
        opt = &def;
    const char *model_dir = opt->model_dir ? opt->model_dir : AV_KEYWORDS_MODEL_DIR;
    const char *dict = opt->dict ? opt->dict : AV_KEYWORDS_DICT;
    if (n < 1 || n > AV_KEYWORDS_MAX_WORDS) {
        av_error_set(err, "keywords: %d words: need 1 to %d", n, AV_KEYWORDS_MAX_WORDS);
        return NULL;
    }
    if (check_options(opt, model_dir, err) != 0)
        return NULL;
    av_keywords_set *s = calloc(1, sizeof *s);
    if (!s) {
        av_error_set(err, "keywords: out of memory");
        return NULL;
    }
    s->dict_fd = s->kws_fd = -1;
    s->delay = opt->delay_frames;
    snprintf(s->model_dir, sizeof s->model_dir, "%s", model_dir);
    for (int i = 0; i < n; i++) {
        if (check_word(words[i].word, i, err) != 0 || check_threshold(&words[i], err) != 0)
            goto fail;
        s->word[i] = strdup(words[i].word);
        s->phrase[i] = lower_dup(words[i].word);
        s->n = i + 1;
        for (int j = 0; j < i; j++)
            if (strcmp(s->phrase[j], s->phrase[i]) == 0) {
                av_error_set(err, "keywords: '%s' is listed twice", words[i].word);
                goto fail;
            }
    }
    err_set_logfp(NULL); /* PocketSphinx logs to stderr by default; lib/ never prints */
    size_t dlen, klen;
    char *dtext = extract_dict(s, dict, &dlen, err);
    if (!dtext)
        goto fail;
    s->dict_fd = memfd_text("av-keywords-dict", dtext, dlen, s->dict_path,
                            sizeof s->dict_path, err);
    free(dtext);
    char *ktext = kws_text(s, words, opt, &klen);
    if (ktext)
        s->kws_fd = memfd_text("av-keywords-kws", ktext, klen, s->kws_path,
                               sizeof s->kws_path, err);
    else
        av_error_set(err, "keywords: out of memory");
    free(ktext);
    if (s->dict_fd < 0 || s->kws_fd < 0)
        goto fail;
    return s;
fail:
    av_keywords_set_free(s);
    return NULL;
}

void av_keywords_set_free(av_keywords_set *s)
{
    if (!s)
        return;
    for (int i = 0; i < s->n; i++) {
        free(s->word[i]);
        free(s->phrase[i]);
    }
    if (s->dict_fd >= 0)
        close(s->dict_fd);
    if (s->kws_fd >= 0)
        close(s->kws_fd);
    free(s);
}

int av_keywords_set_count(const av_keywords_set *s) { return s->n; }

const char *av_keywords_set_word(const av_keywords_set *s, int i)
{
    return i >= 0 && i < s->n ? s->word[i] : NULL;
}

/* ==== One speaker's decoder ==== */

av_keywords *av_keywords_new(const av_keywords_set *set, av_error *err)
{
    av_keywords *k = calloc(1, sizeof *k);
    if (!k) {
        av_error_set(err, "keywords: out of memory");
        return NULL;
    }
    k->set = set;
    k->new_span = 1;
    k->noise = 12345u;
    char delay[16];
    snprintf(delay, sizeof delay, "%d", set->delay);
    /* -remove_silence no: its voice-activity filter drops and replays frames,
     * which breaks the frame numbering the word times come from. */
    cmd_ln_t *cfg = cmd_ln_init(NULL, ps_args(), TRUE, "-hmm", set->model_dir, "-dict",
                                set->dict_path, "-kws", set->kws_path, "-kws_delay", delay,
                                "-remove_silence", "no", NULL);
    k->ps = cfg ? ps_init(cfg) : NULL;
    if (cfg)
        cmd_ln_free_r(cfg); /* the decoder holds its own reference */
    if (!k->ps || ps_start_utt(k->ps) < 0) {
        av_error_set(err, "keywords: PocketSphinx cannot start a decoder on the model %s",
                     set->model_dir);
        av_keywords_free(k);
        return NULL;
    }
    return k;
}

void av_keywords_free(av_keywords *k)
{
    if (!k)
        return;
    if (k->ps)
        ps_free(k->ps);
    free(k);
}

/* ==== Frames → stream time ==== */

static const span *span_of(const av_keywords *k, long long sample)
{
    int newest = k->nspans - 1;
    for (int i = newest; i >= 0 && i > newest - NSPANS; i--) {
        const span *s = &k->spans[i % NSPANS];
        if (s->sample <= sample)
            return s;
    }
    return &k->spans[(newest - NSPANS + 1 > 0 ? newest - NSPANS + 1 : 0) % NSPANS];
}

static double sample_time(const av_keywords *k, long long sample)
{
    const span *s = span_of(k, sample);
    return s->t + (double)(sample - s->sample) / AV_KEYWORDS_RATE;
}

static void place(av_keywords *k, double t)
{
    if (!k->new_span && k->nspans) {
        double expected = sample_time(k, k->fed);
        if (t <= expected + SPURT_GAP_S)
            return;
    }
    k->spans[k->nspans % NSPANS] = (span){k->fed, t};
    k->nspans++;
    k->new_span = 0;
}

/* ==== Detections → hits ==== */

static int word_of(const av_keywords_set *s, const char *w)
{
    size_t len = strlen(w);
    while (len && w[len - 1] == ' ')
        len--;
    for (int i = 0; i < s->n; i++)
        if (strlen(s->phrase[i]) == len && strncmp(s->phrase[i], w, len) == 0)
            return i;
    return -1;
}

typedef struct det {
    int word, sf, ef;
} det;

static int by_end(const void *a, const void *b)
{
    const det *x = a, *y = b;
    return x->ef != y->ef ? (x->ef > y->ef) - (x->ef < y->ef) : (x->sf > y->sf) - (x->sf < y->sf);
}

/* Final detections not reported yet become pending hits, in order of their end.
 * PocketSphinx lists detections newest first and may still improve the recent
 * ones; a word's new hit must start after its previous one ended. */
static void scan(av_keywords *k, int final_only)
{
    int n = ps_get_n_frames(k->ps);
    det d[MAX_PENDING];
    int nd = 0;
    ps_seg_t *seg = ps_seg_iter(k->ps);
    while (seg) {
        int sf, ef;
        ps_seg_frames(seg, &sf, &ef);
        if (ef < k->scan_floor || nd == MAX_PENDING) {
            ps_seg_free(seg);
            break;
        }
        int w = word_of(k->set, ps_seg_word(seg));
        if (w >= 0 && (!final_only || ef + k->set->delay < n) && sf >= k->last_ef[w])
            d[nd++] = (det){w, sf, ef};
        seg = ps_seg_next(seg);
    }
    qsort(d, (size_t)nd, sizeof *d, by_end);
    double heard = k->nspans ? sample_time(k, k->fed) : 0;
    for (int i = 0; i < nd; i++) {
        if (d[i].sf < k->last_ef[d[i].word] || k->npending == MAX_PENDING)
            continue;
        k->last_ef[d[i].word] = d[i].ef;
        k->pending[k->npending++] = (av_keyword_hit){
            .word = d[i].word, .start_s = sample_time(k, (long long)d[i].sf * FRAME_SAMPLES),
            .end_s = sample_time(k, (long long)(d[i].ef + 1) * FRAME_SAMPLES),
            .heard_s = heard};
    }
    int floor = n - k->set->delay - SCAN_MARGIN_FRAMES;
    if (floor > k->scan_floor)
        k->scan_floor = floor;
}

static int hand_out(av_keywords *k, av_keyword_hit *out, int max)
{
    int m = k->npending < max ? k->npending : max;
    if (m <= 0)
        return 0;
    memcpy(out, k->pending, (size_t)m * sizeof *out);
    memmove(k->pending, k->pending + m, (size_t)(k->npending - m) * sizeof *k->pending);
    k->npending -= m;
    return m;
}

/* ==== Feeding ==== */

static int process(av_keywords *k, const int16 *x, size_t n, av_error *err)
{
    if (ps_process_raw(k->ps, x, n, FALSE, FALSE) < 0)
        return av_error_set(err, "keywords: PocketSphinx failed on %zu samples", n);
    k->fed += (long long)n;
    return 0;
}

int av_keywords_feed(av_keywords *k, const float *pcm, size_t n, double t,
                     av_keyword_hit *out, int max, av_error *err)
{
    if (k->finished)
        return av_error_set(err, "keywords: audio fed after the end of the stream");
    if (!isfinite(t))
        return av_error_set(err, "keywords: stream time is not a number");
    place(k, t);
    int16 buf[1024];
    while (n) {
        size_t m = n < 1024 ? n : 1024;
        for (size_t i = 0; i < m; i++) {
            float v = pcm[i] * 32767.0f;
            buf[i] = (int16)(v > 32767.0f ? 32767 : v < -32768.0f ? -32768 : lrintf(v));
        }
        if (process(k, buf, m, err) != 0)
            return -1;
        pcm += m;
        n -= m;
    }
    scan(k, 1);
    return hand_out(k, out, max);
}

int av_keywords_end_of_talk(av_keywords *k, av_keyword_hit *out, int max, av_error *err)
{
    if (k->finished)
        return av_error_set(err, "keywords: end of talk after the end of the stream");
    if (!k->nspans)
        return 0;
    /* Faint noise rather than digital zeros, whose log energy has no floor. */
    int16 buf[(int)(PAD_S * AV_KEYWORDS_RATE)];
    for (size_t i = 0; i < sizeof buf / sizeof *buf; i++) {
        k->noise = k->noise * 1103515245u + 12345u;
        buf[i] = (int16)((int)(k->noise >> 16) % 5 - 2);
    }
    if (process(k, buf, sizeof buf / sizeof *buf, err) != 0)
        return -1;
    k->new_span = 1;
    scan(k, 1);
    return hand_out(k, out, max);
}

int av_keywords_finish(av_keywords *k, av_keyword_hit *out, int max, av_error *err)
{
    if (!k->finished) {
        k->finished = 1;
        if (ps_end_utt(k->ps) < 0)
            return av_error_set(err, "keywords: PocketSphinx failed to end the stream");
        if (k->nspans)
            scan(k, 0);
    }
    return hand_out(k, out, max);
}
