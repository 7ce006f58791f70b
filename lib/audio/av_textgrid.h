/* av_textgrid: reading Praat TextGrid annotations.
 *
 * Word and phone alignments of speech come as Praat TextGrids (the BEAT2 take
 * in ../shared/data/cospeech has `words` and `phones` tiers). We use them to
 * measure the prosody front-end (syllable nuclei = vowels of the phone tier)
 * and, later, keyword delays. Both of Praat's text formats are read — the
 * long one ("xmin = 0", "intervals [1]:") and the short one (values only) —
 * as they are the same sequence of values once the labels are skipped; in
 * UTF-8 (with or without BOM) or UTF-16 (with BOM), as Praat writes them.
 * Interval tiers and point tiers (TextTier). Errors name the file and line.
 */
#ifndef AV_TEXTGRID_H
#define AV_TEXTGRID_H

#include <stddef.h>
#include "av_error.h"

typedef struct av_tg_item {
    double xmin, xmax;    /* seconds; a point has xmin == xmax */
    char *text;           /* UTF-8 */
} av_tg_item;

typedef struct av_tg_tier {
    char *name;
    int is_point;         /* 1: a TextTier (points), 0: an IntervalTier */
    double xmin, xmax;
    int n;
    av_tg_item *items;
} av_tg_tier;

typedef struct av_textgrid {
    double xmin, xmax;
    int ntiers;
    av_tg_tier *tiers;
} av_textgrid;

int av_textgrid_load(av_textgrid *tg, const char *path, av_error *err);
/* Parses len bytes; `name` is used in error messages. */
int av_textgrid_parse(av_textgrid *tg, const char *data, size_t len, const char *name,
                      av_error *err);
void av_textgrid_free(av_textgrid *tg);

/* The tier called `name`, or NULL. */
const av_tg_tier *av_textgrid_tier(const av_textgrid *tg, const char *name);

/* 1 when an ARPAbet phone label is a vowel, i.e. ends in a stress digit 0/1/2
 * ("AH0", "IY1"): one syllable nucleus. */
int av_arpabet_is_vowel(const char *phone);

#endif
