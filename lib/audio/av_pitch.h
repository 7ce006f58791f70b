/* av_pitch: our own pitch tracker for PCM input (lib/README.md, "Prosody").
 *
 * On the live path F0 comes free from the Opus decoder; recordings, and the
 * check of that decoder pitch, need a tracker of our own. This is YIN
 * (de Cheveigné & Kawahara 2002): the cumulative-mean-normalised difference
 * function d'(τ) over an integration window, the first dip below an absolute
 * threshold (else no pitch), parabolic refinement of the lag. A hop is voiced
 * when such a dip exists and the window is not silent.
 *
 * The tracker is streaming: push samples in blocks of any size, it reports
 * one F0 per hop, in order, each computed on a span centred on that hop's
 * centre. So it lags its input by about half a span (~25 ms at the defaults);
 * av_pitch_tracker_flush() pads with zeros to finish the last hops. Its state
 * is the span buffer only (668 floats at 16 kHz).
 */
#ifndef AV_PITCH_H
#define AV_PITCH_H

#include <stddef.h>
#include "av_error.h"

typedef struct av_pitch_options {
    double f0_min_hz;     /* lowest F0 searched, default 60 (40..f0_max) */
    double f0_max_hz;     /* highest, default 500 */
    double window_s;      /* YIN integration window, default 0.025 (<= 0.05) */
    double threshold;     /* absolute threshold on d'(τ), default 0.2: above, unvoiced */
    double silence_db;    /* windows quieter than this (dBFS) are unvoiced, default -60 */
} av_pitch_options;

#define AV_PITCH_OPTIONS_DEFAULT {60.0, 500.0, 0.025, 0.2, -60.0}

/* The analysis, configured for a sample rate. */
typedef struct av_pitch {
    int rate;
    int min_lag, max_lag;   /* samples */
    int window;             /* samples */
    float threshold;
    float silence_ms;       /* mean square below which a window is silent */
} av_pitch;

int av_pitch_init(av_pitch *p, int rate, const av_pitch_options *opt, av_error *err);

/* Samples one estimate looks at: window + max_lag + 2. */
int av_pitch_span(const av_pitch *p);

/* F0 in Hz of the span x[0 .. av_pitch_span(p)), 0 when unvoiced. When
 * aperiodicity is not NULL it gets d'(τ) at the chosen lag (1 = noise). */
double av_pitch_estimate(const av_pitch *p, const float *x, double *aperiodicity);

/* ==== Streaming, one estimate per hop ==== */

typedef void (*av_pitch_fn)(void *user, double f0_hz);

typedef struct av_pitch_tracker {
    av_pitch cfg;
    int hop;              /* samples per hop */
    int span;
    float *buf;           /* span samples; buf[0] is sample `first` */
    int fill;
    long long hops;       /* estimates reported so far */
} av_pitch_tracker;

int av_pitch_tracker_init(av_pitch_tracker *t, int rate, int hop,
                          const av_pitch_options *opt, av_error *err);
void av_pitch_tracker_free(av_pitch_tracker *t);

/* Consumes n samples; calls fn once per hop whose span is complete. */
void av_pitch_tracker_push(av_pitch_tracker *t, const float *x, size_t n, av_pitch_fn fn,
                           void *user);

/* End of input: reports the hops up to `total_hops` (padding with silence). */
void av_pitch_tracker_flush(av_pitch_tracker *t, long long total_hops, av_pitch_fn fn,
                            void *user);

/* Bytes of state (the struct and its buffer). */
size_t av_pitch_tracker_bytes(const av_pitch_tracker *t);

#endif
