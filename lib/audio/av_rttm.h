/* av_rttm: speaker turns of a recorded conversation (NIST RTTM files).
 *
 * `avatar loadtest` replays a recorded meeting as one avatar per speaker:
 * each avatar talks during its own turns and is silent between them. The
 * turns come from an RTTM file (as in ../shared/data/speech/ami/), whose
 * SPEAKER rows are
 *
 *   SPEAKER <file-id> <channel> <start> <duration> <NA> <NA> <speaker> <NA> <NA>
 *
 * with times in seconds. One file may describe several recordings; the rows
 * of one recording are those whose file id is the WAV's base name. Other row
 * types (SPKR-INFO, LEXEME, ...) and `;;` comments are skipped. A malformed
 * SPEAKER row fails the read with the file and line.
 */
#ifndef AV_RTTM_H
#define AV_RTTM_H

#include <stddef.h>
#include "av_error.h"

/* Start and duration beyond this are refused as not a recording's times. */
#define AV_RTTM_MAX_SECONDS 3.2e7

typedef struct av_rttm_turn {
    double start, end;   /* seconds */
    int speaker;         /* index into av_rttm.speakers */
} av_rttm_turn;

typedef struct av_rttm {
    int nspeakers;
    char **speakers;     /* names, in order of first appearance */
    int nturns;
    av_rttm_turn *turns; /* sorted by start */
} av_rttm;

/* Reads the SPEAKER rows of `file_id` from path. A file with no row for that
 * id is an error that lists the ids it has. */
int av_rttm_read(const char *path, const char *file_id, av_rttm *out, av_error *err);
/* The same on text already in memory; `name` is used in error messages. */
int av_rttm_parse(const char *text, size_t len, const char *name, const char *file_id,
                  av_rttm *out, av_error *err);
void av_rttm_free(av_rttm *r);

/* The file id of a recording: its base name without the extension
 * ("dir/trn00.wav" -> "trn00"). Writes at most cap bytes (NUL included). */
void av_rttm_file_id(const char *path, char *out, size_t cap);

/* Marks, for frames of frame_s seconds, those that overlap one of speaker's
 * turns: mask[k] = 1 when [k·frame_s, (k+1)·frame_s) meets a turn, else 0.
 * Returns the number of frames marked. */
int av_rttm_mask(const av_rttm *r, int speaker, double frame_s, int nframes,
                 unsigned char *mask);

#endif
