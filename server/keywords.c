/* keywords: a room's spoken keywords in the daemon (see keywords.h). */
#include "keywords.h"
#include "av_config.h"
#include "av_proto_msg.h"
#include "log.h"
#include "metrics.h"

#include <opus.h>
#include <stdlib.h>
#include <string.h>

#ifdef AV_HAVE_KEYWORDS
#include "av_keywords.h"
#endif

/* ==== The room's set (loop thread) ==== */

/* The config's gesture names must all be the controller's. */
static int check_gestures(const avd_room_config *rc, const char *room, const av_controller *ctl,
                          av_error *err)
{
    for (int i = 0; i < rc->nkeywords; i++)
        for (int j = 0; j < rc->keywords[i].ngestures; j++) {
            const char *g = rc->keywords[i].gestures[j];
            if (av_controller_gesture_find(ctl, g) >= 0)
                continue;
            char have[512] = "";
            size_t len = 0;
            for (int m = 0; m < av_controller_gesture_count(ctl) && len < sizeof have; m++)
                len += (size_t)snprintf(have + len, sizeof have - len, "%s%s", m ? " " : "",
                                        av_controller_gesture_name(ctl, m));
            return av_error_set(err, "room '%s': keyword '%s': gesture '%s' is not one of the "
                                "controller's (%s)", room, rc->keywords[i].word, g,
                                have[0] ? have : "it has none");
        }
    return 0;
}

static void words_free(avd_keyword *w, int n)
{
    for (int i = 0; w && i < n; i++) {
        free(w[i].word);
        for (int j = 0; j < w[i].ngestures; j++)
            free(w[i].gestures[j]);
        free(w[i].gestures);
    }
    free(w);
}

#ifdef AV_HAVE_KEYWORDS
static avd_keyword *words_copy(const avd_room_config *rc)
{
    avd_keyword *w = calloc((size_t)rc->nkeywords, sizeof *w);
    int ok = w != NULL;
    for (int i = 0; ok && i < rc->nkeywords; i++) {
        const avd_keyword *k = &rc->keywords[i];
        w[i].threshold = k->threshold;
        w[i].word = strdup(k->word);
        w[i].gestures = calloc((size_t)k->ngestures + 1, sizeof *w[i].gestures);
        ok = w[i].word && w[i].gestures;
        for (int j = 0; ok && j < k->ngestures; j++, w[i].ngestures++)
            ok = (w[i].gestures[j] = strdup(k->gestures[j])) != NULL;
    }
    if (!ok) {
        words_free(w, rc->nkeywords);
        return NULL;
    }
    return w;
}
#endif

avd_room_keywords *avd_keywords_room_new(const avd_room_config *rc, const char *room,
                                         const av_controller *ctl, av_error *err)
{
    if (rc->nkeywords <= 0)
        return NULL;
    if (check_gestures(rc, room, ctl, err) != 0)
        return NULL;
#ifndef AV_HAVE_KEYWORDS
    avd_warn("room '%s': %d keywords ignored: this avatard was built without keyword "
             "spotting (pocketsphinx was absent at build time)", room, rc->nkeywords);
    return NULL;
#else
    av_keyword_spec w[AVD_MAX_KEYWORDS];
    for (int i = 0; i < rc->nkeywords; i++)
        w[i] = (av_keyword_spec){rc->keywords[i].word, rc->keywords[i].threshold};
    av_keywords_options opt = AV_KEYWORDS_OPTIONS_DEFAULT;
    opt.threshold = rc->keyword_threshold;
    avd_room_keywords *k = calloc(1, sizeof *k);
    const char **names = calloc((size_t)rc->nkeywords, sizeof *names);
    avd_keyword *words = words_copy(rc);
    av_keywords_set *set = k && names && words ? av_keywords_set_new(w, rc->nkeywords, &opt, err)
                                               : NULL;
    if (!set) {
        if (!k || !names || !words)
            av_error_set(err, "out of memory");
        else
            av_error_prefix(err, "room '%s'", room);
        free(k);
        free(names);
        words_free(words, rc->nkeywords);
        return NULL;
    }
    for (int i = 0; i < rc->nkeywords; i++)
        names[i] = words[i].word;
    *k = (avd_room_keywords){.set = set, .words = words, .names = names, .n = rc->nkeywords};
    return k;
#endif
}

void avd_keywords_room_free(avd_room_keywords *k)
{
    if (!k)
        return;
#ifdef AV_HAVE_KEYWORDS
    av_keywords_set_free(k->set);
#endif
    words_free(k->words, k->n);
    free(k->names);
    free(k);
}

int avd_keywords_gestures(const avd_room_keywords *k, int word, const av_controller *ctl,
                          int *out, int max)
{
    if (!k || word < 0 || word >= k->n)
        return 0;
    int n = 0;
    for (int j = 0; j < k->words[word].ngestures && n < max; j++) {
        int g = av_controller_gesture_find(ctl, k->words[word].gestures[j]);
        if (g >= 0)
            out[n++] = g;
    }
    return n;
}

/* ==== One speaker's spotter (worker thread) ==== */

#ifdef AV_HAVE_KEYWORDS

#define MAX_FRAME 1920               /* 120 ms at 16 kHz, Opus's longest packet */

struct avd_kws {
    OpusDecoder *dec;
    av_keywords *k;
};

avd_kws *avd_kws_new(const avd_room_keywords *k, av_error *err)
{
    avd_kws *s = calloc(1, sizeof *s);
    int rc = OPUS_ALLOC_FAIL;
    if (s)
        s->dec = opus_decoder_create(AV_KEYWORDS_RATE, 1, &rc);
    if (!s || !s->dec) {
        av_error_set(err, "keywords: Opus decoder: %s", opus_strerror(rc));
        free(s);
        return NULL;
    }
    s->k = av_keywords_new(k->set, err);
    if (!s->k) {
        avd_kws_free(s);
        return NULL;
    }
    return s;
}

void avd_kws_free(avd_kws *s)
{
    if (!s)
        return;
    if (s->dec)
        opus_decoder_destroy(s->dec);
    av_keywords_free(s->k);
    free(s);
}

int avd_kws_audio(avd_kws *s, const uint8_t *opus, size_t len, double t, int end_of_talk,
                  avd_kws_hit *out, int max, av_error *err)
{
    av_keyword_hit h[16];
    int n = 0;
    if (max > 16)
        max = 16;
    if (len) {
        float pcm[MAX_FRAME];
        int m = opus_decode_float(s->dec, opus, (opus_int32)len, pcm, MAX_FRAME, 0);
        if (m < 0)
            return av_error_set(err, "keywords: Opus: %s", opus_strerror(m));
        n = av_keywords_feed(s->k, pcm, (size_t)m, t, h, max, err);
        if (n < 0)
            return -1;
    }
    if (end_of_talk) {
        int e = av_keywords_end_of_talk(s->k, h + n, max - n, err);
        if (e < 0)
            return -1;
        n += e;
    }
    for (int i = 0; i < n; i++)
        out[i] = (avd_kws_hit){h[i].word, h[i].start_s, h[i].end_s};
    return n;
}

#else

avd_kws *avd_kws_new(const avd_room_keywords *k, av_error *err)
{
    (void)k;
    av_error_set(err, "built without keyword spotting");
    return NULL;
}

void avd_kws_free(avd_kws *s) { (void)s; }

int avd_kws_audio(avd_kws *s, const uint8_t *opus, size_t len, double t, int end_of_talk,
                  avd_kws_hit *out, int max, av_error *err)
{
    (void)s, (void)opus, (void)len, (void)t, (void)end_of_talk, (void)out, (void)max;
    return av_error_set(err, "built without keyword spotting");
}

#endif
