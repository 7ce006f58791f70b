/* av_audio_file: speech recordings in, as mono float PCM at the rate we need.
 *
 * The prosody front-end (lib/README.md, "Prosody") also runs offline on recordings: WAV
 * (int16, float32...), FLAC, Ogg Vorbis and Ogg Opus, whatever libsndfile's
 * build reads. This module opens them, mixes the channels down to one (their
 * mean) and converts to the requested rate with av_resample, streaming, so a
 * long recording never has to sit in memory whole.
 *
 * Bad files fail with a sentence naming the file: empty, not audio, a WAV
 * header saying 0 Hz, a truncated file (fewer samples than the header
 * declares: detected at open for WAV, at the end of reading for FLAC/Ogg), an
 * Ogg Opus file when libsndfile was built without Opus.
 */
#ifndef AV_AUDIO_FILE_H
#define AV_AUDIO_FILE_H

#include <stddef.h>
#include "av_error.h"

typedef struct av_audio_info {
    int rate;              /* the file's own sample rate, Hz */
    int channels;
    long long frames;      /* as the header declares (-1 when unknown) */
    char format[64];       /* e.g. "WAV (Microsoft), 16 bit PCM" */
} av_audio_info;

typedef struct av_audio_file av_audio_file;

/* Opens path for reading at `rate` Hz (0: the file's own rate). */
av_audio_file *av_audio_open(const char *path, int rate, av_error *err);
const av_audio_info *av_audio_file_info(const av_audio_file *f);

/* Reads up to cap mono samples at the requested rate. Returns the count,
 * 0 at the end of the file, -1 on error (a decoding error, a truncated file). */
long av_audio_read(av_audio_file *f, float *out, size_t cap, av_error *err);
void av_audio_close(av_audio_file *f);

/* The whole file at once: *pcm is malloc'd, *n samples at `rate` (0: own). */
int av_audio_read_all(const char *path, int rate, float **pcm, size_t *n, int *rate_out,
                      av_error *err);

#endif
