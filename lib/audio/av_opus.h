/* av_opus: speech encoded as the daemon would receive it.
 *
 * The live path of the prosody front-end takes Opus packets (lib/README.md, "Prosody").
 * To run that path on recordings — `avatar prosody --pitch opus`, the
 * benchmark, the check of the decoder's pitch against our tracker — we
 * encode them first the way a voice client does: mono, VOIP application,
 * 20 ms frames, 24 kb/s by default. The packets are kept in one buffer.
 */
#ifndef AV_OPUS_H
#define AV_OPUS_H

#include <stddef.h>
#include "av_error.h"

typedef struct av_opus_options {
    int rate;          /* input rate: 8000, 12000, 16000, 24000 or 48000; default 16000 */
    int bitrate;       /* bits per second, default 24000 */
    int frame_ms;      /* 10, 20, 40 or 60; default 20 */
    int complexity;    /* 0..10, default 10 (libopus' own default) */
} av_opus_options;

#define AV_OPUS_OPTIONS_DEFAULT {16000, 24000, 20, 10}

typedef struct av_opus_stream {
    int npackets;
    unsigned char *data;     /* all packets, back to back */
    size_t *offset;          /* npackets: where each starts in data */
    int *len;                /* npackets: bytes */
    int frame_samples;       /* per packet, at the input rate */
    int lookahead;           /* encoder delay, samples at the input rate */
    int rate;
} av_opus_stream;

/* Encodes n mono samples (the last frame padded with silence). */
int av_opus_encode(const float *pcm, size_t n, const av_opus_options *opt,
                   av_opus_stream *out, av_error *err);
void av_opus_stream_free(av_opus_stream *s);

#endif
