/* prosody_eval: measuring the prosody front-end against references, shared
 * by tests/unit/test_prosody_realdata.c and tests/bench/bench_prosody.c.
 *
 *   - running a recording through av_prosody on the PCM path (our tracker)
 *     or the Opus path (encoded as a voice client would, F0 from the
 *     decoder), collecting the syllables and every hop's F0;
 *   - pitch agreement: of the hops voiced on both paths, the share whose F0
 *     agree within 10 %;
 *   - syllable peaks against vowel centres of a phone alignment (ARPAbet
 *     vowels carry a stress digit): one-to-one matches within ±60 ms, nearest
 *     pairs first; precision, recall, F1.
 */
#ifndef PROSODY_EVAL_H
#define PROSODY_EVAL_H

#include "av_audio_file.h"
#include "av_opus.h"
#include "av_prosody.h"
#include "av_textgrid.h"

#include <math.h>
#include <stdlib.h>

#define PE_RATE 16000

typedef struct pe_run {
    av_syllable *syl;
    int nsyl, capsyl;
    float *f0;           /* per hop, 0 when unvoiced */
    long nhops, caphops;
    int oom;
} pe_run;

static inline void pe_on_syllable(void *user, const av_syllable *s)
{
    pe_run *r = user;
    if (r->nsyl == r->capsyl) {
        int cap = r->capsyl ? 2 * r->capsyl : 256;
        av_syllable *v = realloc(r->syl, sizeof *v * (size_t)cap);
        if (!v) {
            r->oom = 1;
            return;
        }
        r->syl = v;
        r->capsyl = cap;
    }
    r->syl[r->nsyl++] = *s;
}

static inline void pe_on_hop(void *user, long long hop, double db, double f0)
{
    pe_run *r = user;
    (void)hop;
    (void)db;
    if (r->nhops == r->caphops) {
        long cap = r->caphops ? 2 * r->caphops : 8192;
        float *v = realloc(r->f0, sizeof *v * (size_t)cap);
        if (!v) {
            r->oom = 1;
            return;
        }
        r->f0 = v;
        r->caphops = cap;
    }
    r->f0[r->nhops++] = (float)f0;
}

static inline void pe_run_free(pe_run *r)
{
    free(r->syl);
    free(r->f0);
    memset(r, 0, sizeof *r);
}

static inline av_prosody *pe_start(const av_prosody_options *o, pe_run *r, av_error *err)
{
    memset(r, 0, sizeof *r);
    av_prosody *p = av_prosody_new(o, pe_on_syllable, r, err);
    if (p)
        av_prosody_set_hop_fn(p, pe_on_hop, r);
    return p;
}

/* PCM path, fed in chunks of `chunk` samples. */
static inline int pe_run_pcm(const float *pcm, size_t n, size_t chunk, pe_run *r,
                             av_error *err)
{
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    av_prosody *p = pe_start(&o, r, err);
    if (!p)
        return -1;
    for (size_t at = 0; at < n; at += chunk)
        if (av_prosody_feed_pcm(p, pcm + at, n - at < chunk ? n - at : chunk, err) != 0) {
            av_prosody_free(p);
            return -1;
        }
    av_prosody_flush(p);
    av_prosody_free(p);
    return r->oom ? av_error_set(err, "out of memory") : 0;
}

/* Opus path on packets encoded beforehand; times corrected by the encoder's
 * delay, as `avatar prosody --pitch opus` does. */
static inline int pe_run_opus(const av_opus_stream *s, pe_run *r, av_error *err)
{
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    o.f0 = AV_F0_OPUS;
    o.rate = s->rate;
    o.time_offset_s = (double)s->lookahead / s->rate;
    av_prosody *p = pe_start(&o, r, err);
    if (!p)
        return -1;
    for (int i = 0; i < s->npackets; i++)
        if (av_prosody_feed_opus(p, s->data + s->offset[i], s->len[i], err) != 0) {
            av_prosody_free(p);
            return -1;
        }
    av_prosody_flush(p);
    av_prosody_free(p);
    return r->oom ? av_error_set(err, "out of memory") : 0;
}

/* Hops voiced on both paths, and those within 10 % of each other. */
static inline void pe_pitch_agreement(const pe_run *a, const pe_run *b, long *both,
                                      long *agree)
{
    for (long k = 0; k < a->nhops && k < b->nhops; k++)
        if (a->f0[k] > 0 && b->f0[k] > 0) {
            ++*both;
            *agree += fabs(b->f0[k] / a->f0[k] - 1) <= 0.10;
        }
}

/* Centres of the vowels of a phone tier, malloc'd. */
static inline double *pe_vowel_centres(const av_tg_tier *phones, int *n)
{
    double *c = malloc(sizeof *c * (size_t)(phones->n + 1));
    *n = 0;
    for (int i = 0; c && i < phones->n; i++)
        if (av_arpabet_is_vowel(phones->items[i].text))
            c[(*n)++] = 0.5 * (phones->items[i].xmin + phones->items[i].xmax);
    return c;
}

typedef struct pe_pair {
    double dist;
    int peak, ref;
} pe_pair;

static inline int pe_cmp_pair(const void *x, const void *y)
{
    double a = ((const pe_pair *)x)->dist, b = ((const pe_pair *)y)->dist;
    return (a > b) - (a < b);
}

/* Syllable peaks matched one-to-one to reference times within tol seconds. */
static inline void pe_match(const pe_run *r, const double *ref, int nref, double tol,
                            double *precision, double *recall, double *f1)
{
    int cap = 64, np = 0, matched = 0;
    pe_pair *pairs = malloc(sizeof *pairs * (size_t)cap);
    for (int i = 0; pairs && i < r->nsyl; i++)
        for (int j = 0; j < nref; j++) {
            double d = fabs(r->syl[i].peak - ref[j]);
            if (d > tol)
                continue;
            if (np == cap) {
                pe_pair *p = realloc(pairs, sizeof *p * (size_t)(cap *= 2));
                if (!p)
                    break;
                pairs = p;
            }
            pairs[np++] = (pe_pair){d, i, j};
        }
    char *used_peak = calloc((size_t)r->nsyl + 1, 1), *used_ref = calloc((size_t)nref + 1, 1);
    if (pairs && used_peak && used_ref) {
        qsort(pairs, (size_t)np, sizeof *pairs, pe_cmp_pair);
        for (int k = 0; k < np; k++)
            if (!used_peak[pairs[k].peak] && !used_ref[pairs[k].ref]) {
                used_peak[pairs[k].peak] = used_ref[pairs[k].ref] = 1;
                matched++;
            }
    }
    *precision = r->nsyl ? (double)matched / r->nsyl : 0;
    *recall = nref ? (double)matched / nref : 0;
    *f1 = *precision + *recall > 0 ? 2 * *precision * *recall / (*precision + *recall) : 0;
    free(pairs);
    free(used_peak);
    free(used_ref);
}

#endif
