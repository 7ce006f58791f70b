/* av_keywords: spotting a room's keywords in a live voice (issue 10).
 *
 * Spoken keywords ("hello", "this", "no", "huge") carry meaning that prosody
 * does not; the control layer turns them into the library's gestures. This
 * module only hears them: it wraps PocketSphinx (Debian's 5prealpha) in
 * keyword-spotting mode on 16 kHz mono PCM, fed packet by packet, and
 * reports each keyword once its detection is final, with its start and end
 * on the caller's stream clock.
 *
 * Two objects. An av_keywords_set is the room's part, built once: the word
 * list with per-word thresholds, and the pronunciations of just those words
 * taken from the big dictionary (so a decoder never loads the 3.5 MB
 * dictionary, and an unknown word fails here, naming it). It is read-only
 * afterwards and may be shared by decoders on any thread. An av_keywords is
 * one speaker's decoder (the acoustic model is loaded per decoder: about
 * 3 MB of private memory and 20 ms to start; see configs/README.md).
 *
 * Timing. One decoder utterance runs for the decoder's whole life: this
 * PocketSphinx restarts frame numbering unreliably across utterances, so
 * talk spurts are concatenated and each is mapped back to its stream time.
 * A detection becomes final `delay_frames` (10 ms each) after PocketSphinx
 * last improved it; av_keywords_end_of_talk() pads a spurt with quiet so its
 * last word does not wait for the next spurt.
 *
 * Built only when pocketsphinx is found (meson option `keywords`, defining
 * AV_HAVE_KEYWORDS); without it there is no av_keywords at all.
 */
#ifndef AV_KEYWORDS_H
#define AV_KEYWORDS_H

#include <stddef.h>
#include "av_error.h"

#define AV_KEYWORDS_RATE 16000       /* the only input rate */
#define AV_KEYWORDS_MAX_WORDS 64

typedef struct av_keywords_options {
    const char *model_dir;   /* acoustic model; NULL: AV_KEYWORDS_MODEL_DIR (en-us) */
    const char *dict;        /* pronunciations; NULL: AV_KEYWORDS_DICT (cmudict-en-us) */
    double threshold;        /* a word's threshold unless it has its own (default 1e-15) */
    int delay_frames;        /* frames a detection must stand before it is final (10) */
} av_keywords_options;

#define AV_KEYWORDS_OPTIONS_DEFAULT {NULL, NULL, 1e-15, 10}

/* A keyword: one word or a phrase of dictionary words; threshold 0 = the default.
 * Smaller thresholds (1e-30) spot more and risk more false alarms. */
typedef struct av_keyword_spec {
    const char *word;
    double threshold;
} av_keyword_spec;

/* A spotted keyword: index into the set's words, and times on the stream clock. */
typedef struct av_keyword_hit {
    int word;
    double start_s, end_s;
    double heard_s;          /* stream time of the audio fed when it became final */
} av_keyword_hit;

typedef struct av_keywords_set av_keywords_set;
typedef struct av_keywords av_keywords;

av_keywords_set *av_keywords_set_new(const av_keyword_spec *words, int n,
                                     const av_keywords_options *opt, av_error *err);
void av_keywords_set_free(av_keywords_set *s);
int av_keywords_set_count(const av_keywords_set *s);
const char *av_keywords_set_word(const av_keywords_set *s, int i);

av_keywords *av_keywords_new(const av_keywords_set *set, av_error *err);
void av_keywords_free(av_keywords *k);

/* n samples at 16 kHz whose first is at stream time t (a gap after the
 * previous audio starts a new spurt there). Writes up to max hits that became
 * final; returns how many (more wait for the next call), or -1. */
int av_keywords_feed(av_keywords *k, const float *pcm, size_t n, double t,
                     av_keyword_hit *out, int max, av_error *err);
/* End of a talk spurt: pads it with a little quiet so its last words become
 * final now; writes and returns hits like av_keywords_feed(). */
int av_keywords_end_of_talk(av_keywords *k, av_keyword_hit *out, int max, av_error *err);
/* End of the stream (a file): every remaining detection, final or not.
 * Nothing may be fed after it. */
int av_keywords_finish(av_keywords *k, av_keyword_hit *out, int max, av_error *err);

#endif
