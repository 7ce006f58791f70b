/* av_resample: sample-rate conversion for audio files, streaming.
 *
 * The prosody front-end works at one rate (16 kHz, lib/README.md, "Prosody"), but input
 * files come at any rate (8, 22.05, 44.1, 48 kHz...). Pitch is what we measure,
 * so the converter must not alias: libsoxr's high-quality recipe (linear
 * phase, any ratio). Measured (tests/unit/test_audio_file.c): stopband below
 * -120 dB, error below -60 dB up to 0.85 × the lower Nyquist frequency.
 *
 * Streaming: push input in blocks of any size, take the output as it becomes
 * available; av_resampler_flush() emits the tail. The output of a whole stream
 * is the same whatever the block sizes, and has length ceil(n_in × out / in).
 * Output sample n is the input signal at time n / rate_out (no delay).
 */
#ifndef AV_RESAMPLE_H
#define AV_RESAMPLE_H

#include <stddef.h>
#include "av_error.h"

typedef struct av_resampler av_resampler;

/* Rates in Hz, 1000..1000000. Equal rates give a plain copy. */
av_resampler *av_resampler_new(int rate_in, int rate_out, av_error *err);
void av_resampler_free(av_resampler *r);

/* Upper bound of the samples one call with n input samples can produce. */
size_t av_resampler_max_out(const av_resampler *r, size_t n);

/* Consumes n input samples; writes the output now available to out (room for
 * av_resampler_max_out(r, n)) and returns its count; -1 on allocation failure. */
long av_resampler_push(av_resampler *r, const float *in, size_t n, float *out,
                       av_error *err);

/* End of input: writes the remaining output (room for
 * av_resampler_max_out(r, 0)) and returns its count. */
long av_resampler_flush(av_resampler *r, float *out, av_error *err);

#endif
