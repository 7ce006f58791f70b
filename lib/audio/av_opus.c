/* av_opus: encoding recordings into Opus packets (see av_opus.h). */
#include "av_opus.h"

#include <opus.h>
#include <stdlib.h>
#include <string.h>

#define MAX_PACKET 1500

static int check(const av_opus_options *o, av_error *err)
{
    int rate_ok = o->rate == 8000 || o->rate == 12000 || o->rate == 16000 ||
                  o->rate == 24000 || o->rate == 48000;
    int frame_ok = o->frame_ms == 10 || o->frame_ms == 20 || o->frame_ms == 40 ||
                   o->frame_ms == 60;
    if (!rate_ok || !frame_ok)
        return av_error_set(err, "opus: %d Hz with %d ms frames: need 8/12/16/24/48 kHz and "
                            "10/20/40/60 ms", o->rate, o->frame_ms);
    if (o->bitrate < 6000 || o->bitrate > 510000 || o->complexity < 0 || o->complexity > 10)
        return av_error_set(err, "opus: bitrate %d b/s (6000..510000), complexity %d (0..10)",
                            o->bitrate, o->complexity);
    return 0;
}

static OpusEncoder *make_encoder(const av_opus_options *o, int *lookahead, av_error *err)
{
    int rc;
    OpusEncoder *enc = opus_encoder_create(o->rate, 1, OPUS_APPLICATION_VOIP, &rc);
    if (!enc) {
        av_error_set(err, "opus: encoder: %s", opus_strerror(rc));
        return NULL;
    }
    opus_encoder_ctl(enc, OPUS_SET_BITRATE(o->bitrate));
    opus_encoder_ctl(enc, OPUS_SET_COMPLEXITY(o->complexity));
    opus_encoder_ctl(enc, OPUS_SET_SIGNAL(OPUS_SIGNAL_VOICE));
    opus_int32 la = 0;
    opus_encoder_ctl(enc, OPUS_GET_LOOKAHEAD(&la));
    *lookahead = la;
    return enc;
}

int av_opus_encode(const float *pcm, size_t n, const av_opus_options *opt,
                   av_opus_stream *out, av_error *err)
{
    memset(out, 0, sizeof *out);
    if (check(opt, err) != 0)
        return -1;
    OpusEncoder *enc = make_encoder(opt, &out->lookahead, err);
    if (!enc)
        return -1;
    int fs = opt->rate / 1000 * opt->frame_ms;
    size_t frames = (n + (size_t)fs - 1) / (size_t)fs;
    out->frame_samples = fs;
    out->rate = opt->rate;
    out->data = malloc(frames * MAX_PACKET + 1);
    out->offset = malloc((frames + 1) * sizeof *out->offset);
    out->len = malloc((frames + 1) * sizeof *out->len);
    float *frame = calloc((size_t)fs, sizeof *frame);
    int rc = 0;
    if (!out->data || !out->offset || !out->len || !frame)
        rc = av_error_set(err, "opus: out of memory for %zu frames", frames);
    size_t used = 0;
    for (size_t f = 0; rc == 0 && f < frames; f++) {
        size_t at = f * (size_t)fs, k = n - at < (size_t)fs ? n - at : (size_t)fs;
        memset(frame, 0, (size_t)fs * sizeof *frame);
        memcpy(frame, pcm + at, k * sizeof *frame);
        int len = opus_encode_float(enc, frame, fs, out->data + used, MAX_PACKET);
        if (len < 0) {
            rc = av_error_set(err, "opus: encoding frame %zu: %s", f, opus_strerror(len));
            break;
        }
        out->offset[f] = used;
        out->len[f] = len;
        used += (size_t)len;
        out->npackets++;
    }
    free(frame);
    opus_encoder_destroy(enc);
    if (rc != 0)
        av_opus_stream_free(out);
    return rc;
}

void av_opus_stream_free(av_opus_stream *s)
{
    free(s->data);
    free(s->offset);
    free(s->len);
    memset(s, 0, sizeof *s);
}
