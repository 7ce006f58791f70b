/* av_prosody: the streaming prosody front-end (lib/README.md, "Prosody"; paper §5.2).
 *
 * The inference layer sees speech only as syllables, each with its mean pitch
 * F̄0, mean intensity Ī and length L (av_syllable.h). This module makes them
 * online, one stream per speaker: feed it decoded PCM in chunks of any size,
 * or Opus packets, which it decodes itself, and it calls back with each
 * syllable as soon as the syllable is complete (~50-100 ms after its end).
 *
 * Per 10 ms hop (AV_PROSODY_HOP_S):
 *   - intensity I = 10·log10(mean square) in dB re full scale (floor -100 dB)
 *     of the signal band-passed to band_lo_hz..band_hi_hz (500-2000 Hz, where
 *     vowels have their first formants: fricatives and low hum then make no
 *     syllables of their own: F1 against vowels 0.80, 0.76 at best full-band).
 *     The band-pass is a 2 ms linear-phase FIR whose output is taken 4000
 *     times a second only, which estimates the band's energy without bias;
 *     band_hi_hz = 0 turns it off (plain sum of squares);
 *   - F0 from the Opus decoder (OPUS_GET_PITCH: lag in 48 kHz samples, 0 when
 *     unvoiced) for AV_F0_OPUS, or from our YIN tracker (av_pitch.h) for
 *     AV_F0_PCM, or none. The live path uses the decoder's pitch and never
 *     runs the tracker: on top of the decode it costs the FIR, two logs and
 *     the detector, ~0.4 µs per 20 ms frame (decode alone: ~10 µs at 16 kHz;
 *     tests/bench/bench_prosody.c).
 * Syllables: the I curve is smoothed (Gaussian, σ = smooth_s) and cut at its
 * troughs: a syllable is the stretch between two troughs around one peak that
 * rises at least prominence_db above both of them and lies above the silence
 * floor; where the curve drops under the floor, the syllable ends there. The
 * floor is max(floor_min_db, level − floor_below_level_db), with `level` a
 * running estimate of the speaker's peak intensity (it rises towards louder
 * hops with a 0.2 s time constant and falls by level_decay_db_s), so it
 * follows the recording's level without a look at the whole recording.
 * Each syllable also carries the speaker's references at its end: the
 * median intensity of the latest 64 syllables (level_db) and the median F0
 * of the latest 64 voiced ones (f0_ref_hz), this one included, so the
 * inference layer sees prosody relative to the speaker (av_timegrid.h).
 * Per syllable: F̄0 = exp(mean log F0) over its voiced hops, NAN when fewer
 * than min_voiced_fraction of its hops (or fewer than 2) are voiced (then F0
 * is marginalised by the inference layer, never taken as zero); Ī = mean of
 * the unsmoothed hop dB; L = end − start. Times are in seconds from the first
 * sample, minus time_offset_s (a codec's delay, when known).
 *
 * The defaults were tuned on the BEAT2 take against its phone alignment
 * (peaks within ±60 ms of vowel centres: F1 0.80 on the PCM path, 0.78 on
 * the Opus path; tests/unit/test_prosody_realdata.c) and checked on the AMI
 * meeting excerpts. F1 stays within 0.02 of its best for band edges
 * 300-700 / 1500-2500 Hz, prominence 1.5-3 dB and floors 20-30 dB below
 * the level; the defaults are round numbers inside that plateau.
 *
 * Determinism: everything happens per hop, so feeding a recording whole or in
 * chunks of any size gives identical syllables. av_prosody_flush() ends the
 * stream (a final partial hop is dropped) and emits the last syllable.
 * State: one allocation, ~4.1 KiB plus the Opus decoder (18 KiB; 21.6 KiB in
 * all) or the tracker's span buffer (~3 KiB at 16 kHz); nothing grows with
 * the stream.
 */
#ifndef AV_PROSODY_H
#define AV_PROSODY_H

#include <stddef.h>
#include "av_error.h"
#include "av_pitch.h"
#include "av_syllable.h"

#define AV_PROSODY_HOP_S 0.01

typedef enum av_f0_source {
    AV_F0_OPUS,  /* the Opus decoder's pitch: av_prosody_feed_opus() only */
    AV_F0_PCM,   /* our tracker: av_prosody_feed_pcm() only */
    AV_F0_NONE,  /* intensity and syllables only; every syllable unvoiced */
} av_f0_source;

typedef struct av_prosody_options {
    int rate;                    /* PCM rate, or the Opus decoder's output rate;
                                    default 16000 (Opus: 8/12/16/24/48 kHz) */
    av_f0_source f0;             /* default AV_F0_PCM */
    double band_lo_hz;           /* intensity band, default 500 Hz (0: low-pass only) */
    double band_hi_hz;           /* default 2000 Hz (0: no band-pass, full band) */
    double smooth_s;             /* σ of the intensity smoothing, default 0.01 s (<= 0.1) */
    double prominence_db;        /* peak above both troughs, default 2 dB */
    double floor_below_level_db; /* silence floor below the running level, default 25 dB */
    double floor_min_db;         /* absolute silence floor, default -60 dBFS */
    double level_decay_db_s;     /* how fast the running level falls, default 1 dB/s */
    double min_voiced_fraction;  /* share of voiced hops for a voiced syllable, default 0.3 */
    double time_offset_s;        /* subtracted from all times, default 0 */
    av_pitch_options pitch;      /* the tracker's (AV_F0_PCM) */
} av_prosody_options;

#define AV_PROSODY_OPTIONS_DEFAULT \
    {16000, AV_F0_PCM, 500, 2000, 0.01, 2.0, 25.0, -60.0, 1.0, 0.3, 0.0, \
     AV_PITCH_OPTIONS_DEFAULT}

typedef void (*av_syllable_fn)(void *user, const av_syllable *syl);
/* Per hop, in order: its index, intensity (dB) and F0 (Hz, 0 when unvoiced). */
typedef void (*av_hop_fn)(void *user, long long hop, double db, double f0_hz);

typedef struct av_prosody av_prosody;

av_prosody *av_prosody_new(const av_prosody_options *opt, av_syllable_fn on_syllable,
                           void *user, av_error *err);
void av_prosody_free(av_prosody *p);

/* Observes every hop (for measurements and tests); NULL to stop. */
void av_prosody_set_hop_fn(av_prosody *p, av_hop_fn fn, void *user);

/* n mono samples at opt->rate. Not after av_prosody_flush(). */
int av_prosody_feed_pcm(av_prosody *p, const float *pcm, size_t n, av_error *err);

/* One Opus packet (AV_F0_OPUS streams); data NULL: a lost packet, concealed
 * for `len` samples at opt->rate (its hops unvoiced). */
int av_prosody_feed_opus(av_prosody *p, const unsigned char *data, int len, av_error *err);
/* A lost packet of `samples` at opt->rate, concealed from the in-band FEC
 * of the packet after it (`next`, which is then fed on its own as usual),
 * or by PLC when next is NULL (RTP ingest, issue 20). */
int av_prosody_feed_opus_fec(av_prosody *p, const unsigned char *next, int next_len,
                             int samples, av_error *err);

/* End of stream: finishes the last hops and emits the last syllable. */
void av_prosody_flush(av_prosody *p);

/* A growing array of syllables: pass av_syllable_list_add as the callback
 * and a zeroed list as its user pointer; free(list.v) after. `failed` is set
 * (and the syllable dropped) when memory runs out. */
typedef struct av_syllable_list {
    av_syllable *v;
    int n, cap, failed;
} av_syllable_list;

void av_syllable_list_add(void *list, const av_syllable *syl);

/* Stream time (seconds, with time_offset_s applied as for syllables) before
 * which every syllable has been emitted: the start of the syllable the
 * detector is inside, or, in silence, the end of the hops it has seen. A
 * consumer may treat everything before it as final (silence included), so a
 * pause inside a talk spurt is known as it happens, not when the next
 * syllable ends. */
double av_prosody_settled_s(const av_prosody *p);
/* Hops seen so far; bytes of state of this stream (everything it allocated). */
long long av_prosody_hops(const av_prosody *p);
size_t av_prosody_state_bytes(const av_prosody *p);

#endif
