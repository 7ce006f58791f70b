/* av_prosody: hops, smoothing, and the incremental syllable detector
 * (see av_prosody.h).
 *
 * Data flow, per stream: samples -> hop energy (band-passed sum of squares,
 * over whole hops only) -> hop dB, joined with the hop's F0 (from the Opus
 * packet being fed, or from the YIN tracker, which reports ~2 hops late, so
 * dB values wait in a tiny queue) -> a ring of the last hops -> the smoothed dB of the hop `half` hops back ->
 * the trough/peak state machine. Syllable sums (dB, log F0, voiced hops) are
 * differences of running totals taken at the boundaries, so no per-hop
 * history beyond the smoothing ring is kept, however long a syllable is.
 */
#include "av_prosody.h"

#include <math.h>
#include <opus.h>
#include <stdlib.h>
#include <string.h>

#define MAX_HALF 30             /* smoothing half-width in hops (σ <= 0.1 s) */
#define RING 64                 /* >= 2·MAX_HALF + 1 hops */
#define PENDING 8               /* hops waiting for the tracker's F0 */
#define MAX_FRAME 5760          /* 120 ms at 48 kHz: the longest Opus frame */
#define MAX_HOP 480             /* 10 ms at 48 kHz */
#define MAX_TAPS 100            /* the band-pass FIR at 48 kHz: 97 taps */
#define BAND_FIR_S 0.002        /* its length */
#define BAND_RATE 4000          /* its outputs per second */
#define LEVEL_ATTACK_S 0.2      /* the running level's rise time constant */
#define DB_FLOOR -100.0         /* dB of digital silence */
#define DB_CEIL 100.0           /* dB of samples gone mad */
#define HISTORY 64              /* syllables behind the speaker's running medians */

enum { SILENT, RISING, FALLING };

typedef struct running_median {
    float v[HISTORY];            /* a ring */
    int n, next;
} running_median;

typedef struct hop_rec {
    float db;
    float logf0;   /* 0 when unvoiced (log of any F0 searched is > 3.6) */
} hop_rec;

typedef struct totals {   /* over hops 0 .. t-1 */
    double db, logf0;
    long long voiced;
} totals;

typedef struct detector {
    int state;
    double level;
    float max, min, left;        /* peak, trough candidate, left trough value */
    long long maxpos, minpos, start;
    totals now, at_start, at_min;
} detector;

struct av_prosody {
    av_prosody_options opt;
    av_syllable_fn on_syllable;
    void *user;
    av_hop_fn on_hop;
    void *hop_user;
    int hop;                     /* samples per hop */
    int finished;
    /* hop assembly */
    int fill;                    /* samples of the current hop in hopbuf */
    int taps, taps4, decim;      /* band-pass FIR of the intensity's input (0: none) */
    long long nsamples;
    float fir[MAX_TAPS], hist[MAX_TAPS];
    float hopbuf[MAX_HOP];
    float cur_f0;                /* F0 of the Opus frame being fed */
    long long packets;
    /* hops waiting for their F0 (AV_F0_PCM) */
    float pending[PENDING];
    int pend_head, pend_count;
    long long hops_raw;          /* hops whose samples are all in */
    long long hops_done;         /* hops with dB and F0, in the ring */
    long long hops_smoothed;     /* hops through the detector */
    hop_rec ring[RING];
    int half;
    float kernel[MAX_HALF + 1];
    double attack;               /* per-hop rise factor of the level */
    detector det;
    running_median f0_ref;       /* log F0 of the latest voiced syllables */
    double f0_median_hz;         /* their median (0: none yet) */
    running_median level_ref;    /* dB of the latest syllables */
    av_pitch_tracker *tracker;   /* AV_F0_PCM */
    OpusDecoder *dec;            /* AV_F0_OPUS: in the same allocation */
    size_t bytes;
};

/* ==== Syllables ==== */

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Adds v and returns the median of the latest HISTORY values. */
static double median_add(running_median *m, double v)
{
    m->v[m->next] = (float)v;
    m->next = (m->next + 1) % HISTORY;
    if (m->n < HISTORY)
        m->n++;
    float sorted[HISTORY];
    memcpy(sorted, m->v, (size_t)m->n * sizeof *sorted);
    qsort(sorted, (size_t)m->n, sizeof *sorted, cmp_float);
    int h = m->n / 2;
    return m->n % 2 ? sorted[h] : 0.5 * (sorted[h - 1] + sorted[h]);
}

/* The speaker's references after this syllable (av_syllable.h): the
 * medians of the latest syllables' intensity and voiced F0 (0 before the
 * first voiced one). Medians, not the detector's running level: that one is
 * held above a floor for syllable finding, and a quiet microphone sits on
 * the floor. */
static void references(av_prosody *p, av_syllable *s)
{
    s->level_db = median_add(&p->level_ref, s->intensity_db);
    if (s->f0_hz > 0)
        p->f0_median_hz = exp(median_add(&p->f0_ref, log(s->f0_hz)));
    s->f0_ref_hz = p->f0_median_hz;
}

static void emit(av_prosody *p, long long a, const totals *ta, long long b,
                 const totals *tb, float right)
{
    detector *d = &p->det;
    const av_prosody_options *o = &p->opt;
    long long n = b - a;
    if (n <= 0 || d->max - d->left < o->prominence_db || d->max - right < o->prominence_db)
        return;
    double h = AV_PROSODY_HOP_S;
    long long nv = tb->voiced - ta->voiced;
    av_syllable s;
    s.start = a * h - o->time_offset_s;
    s.end = b * h - o->time_offset_s;
    s.peak = (d->maxpos + 0.5) * h - o->time_offset_s;
    s.length = n * h;
    s.intensity_db = (tb->db - ta->db) / n;
    s.f0_hz = nv >= 2 && nv >= o->min_voiced_fraction * n
                  ? exp((tb->logf0 - ta->logf0) / nv) : NAN;
    references(p, &s);
    p->on_syllable(p->user, &s);
}

static double silence_floor(const av_prosody *p)
{
    return fmax(p->opt.floor_min_db, p->det.level - p->opt.floor_below_level_db);
}

static void update_level(av_prosody *p, float s)
{
    detector *d = &p->det;
    if (s > d->level)
        d->level += (s - d->level) * p->attack;
    else
        d->level -= p->opt.level_decay_db_s * AV_PROSODY_HOP_S;
    double low = p->opt.floor_min_db + p->opt.floor_below_level_db;
    if (d->level < low)
        d->level = low;
}

/* The state machine, on smoothed hop t (value s) with raw record r. */
static void detect(av_prosody *p, long long t, float s, const hop_rec *r)
{
    detector *d = &p->det;
    float floor_db = (float)silence_floor(p);
    float prom = (float)p->opt.prominence_db;
    update_level(p, s);
    switch (d->state) {
    case SILENT:
        if (s >= floor_db) {
            d->state = RISING;
            d->start = t;
            d->at_start = d->now;
            d->left = floor_db;
            d->max = s;
            d->maxpos = t;
        }
        break;
    case RISING:
        if (s < floor_db) {
            emit(p, d->start, &d->at_start, t, &d->now, floor_db);
            d->state = SILENT;
        } else if (s > d->max) {
            d->max = s;
            d->maxpos = t;
        } else if (s < d->max - prom && d->max - d->left >= prom) {
            d->state = FALLING;
            d->min = s;
            d->minpos = t;
            d->at_min = d->now;
        }
        break;
    case FALLING:
        if (s < floor_db) {
            emit(p, d->start, &d->at_start, t, &d->now, floor_db);
            d->state = SILENT;
        } else if (s < d->min) {
            d->min = s;
            d->minpos = t;
            d->at_min = d->now;
        } else if (s > d->min + prom) {
            emit(p, d->start, &d->at_start, d->minpos, &d->at_min, d->min);
            d->state = RISING;
            d->start = d->minpos;
            d->at_start = d->at_min;
            d->left = d->min;
            d->max = s;
            d->maxpos = t;
        }
        break;
    }
    d->now.db += r->db;
    if (r->logf0 != 0) {
        d->now.logf0 += r->logf0;
        d->now.voiced++;
    }
}

/* ==== Hops ==== */

/* Smoothed dB of hop t from the hops in the ring (edges renormalised). */
static float smoothed(const av_prosody *p, long long t)
{
    double sum = 0, wsum = 0;
    for (int j = -p->half; j <= p->half; j++) {
        long long k = t + j;
        if (k < 0 || k >= p->hops_done)
            continue;
        double w = p->kernel[j < 0 ? -j : j];
        sum += w * p->ring[k % RING].db;
        wsum += w;
    }
    return (float)(sum / wsum);
}

static void advance(av_prosody *p, long long upto)
{
    while (p->hops_smoothed < upto) {
        long long t = p->hops_smoothed++;
        detect(p, t, smoothed(p, t), &p->ring[t % RING]);
    }
}

/* A hop with both its dB and its F0. */
static void complete_hop(av_prosody *p, float db, double f0)
{
    long long t = p->hops_done;
    p->ring[t % RING].db = db;
    p->ring[t % RING].logf0 = f0 > 0 ? (float)log(f0) : 0;
    if (p->on_hop)
        p->on_hop(p->hop_user, t, db, f0 > 0 ? f0 : 0);
    p->hops_done++;
    advance(p, p->hops_done - p->half);
}

static void on_tracker_f0(void *user, double f0)
{
    av_prosody *p = user;
    /* The tracker reports hop k only after hop k's samples are all in. */
    float db = p->pend_count > 0 ? p->pending[p->pend_head] : (float)DB_FLOOR;
    if (p->pend_count > 0) {
        p->pend_head = (p->pend_head + 1) % PENDING;
        p->pend_count--;
    }
    complete_hop(p, db, f0);
}

/* ==== Band-limiting the intensity ==== */

/* A linear-phase FIR band-pass (Blackman-windowed difference of two sincs,
 * 2 ms long), evaluated at every decim-th sample only: the band ends at
 * 2 kHz, so outputs 4000 times a second estimate its energy without bias.
 * FIR, not IIR: a recursive filter is bound by its own latency (~8 cycles a
 * sample per biquad, ~2 µs a frame); this one costs ~0.3 µs a frame. */
static void band_design(av_prosody *p, double lo, double hi, int rate)
{
    int taps = 2 * (int)lround(BAND_FIR_S / 2 * rate) + 1;
    int m = taps / 2;
    double f1 = lo / rate, f2 = hi / rate;
    memset(p->fir, 0, sizeof p->fir);
    for (int j = 0; j < taps; j++) {
        double t = j - m, w = 0.42 - 0.5 * cos(2 * M_PI * j / (taps - 1)) +
                              0.08 * cos(4 * M_PI * j / (taps - 1));
        double hp = t == 0 ? 2 * f2 : sin(2 * M_PI * f2 * t) / (M_PI * t);
        double lp = t == 0 ? 2 * f1 : sin(2 * M_PI * f1 * t) / (M_PI * t);
        p->fir[j] = (float)(w * (hp - lp));
    }
    p->taps = taps;
    p->taps4 = (taps + 3) & ~3;
    p->decim = rate / BAND_RATE > 1 ? rate / BAND_RATE : 1;
}

typedef float v4sf __attribute__((vector_size(16)));

static inline v4sf load4(const float *x)
{
    v4sf v;
    memcpy(&v, x, sizeof v);
    return v;
}

static inline float hsum(v4sf a)
{
    return (a[0] + a[1]) + (a[2] + a[3]);
}

/* Two outputs, at buf and buf + d: the dot products of the taps with
 * buf[0 .. taps4) and buf[d .. d + taps4), sharing the coefficient loads. */
static inline void fir_pair(const float *h, const float *buf, int d, int taps4, float *y0,
                            float *y1)
{
    v4sf a = {0, 0, 0, 0}, b = {0, 0, 0, 0}, c = a, e = a;
    int j = 0;
    for (; j + 8 <= taps4; j += 8) {
        v4sf h0 = load4(h + j), h1 = load4(h + j + 4);
        a += h0 * load4(buf + j);
        b += h1 * load4(buf + j + 4);
        c += h0 * load4(buf + d + j);
        e += h1 * load4(buf + d + j + 4);
    }
    if (j < taps4) {
        v4sf h0 = load4(h + j);
        a += h0 * load4(buf + j);
        c += h0 * load4(buf + d + j);
    }
    *y0 = hsum(a + b);
    *y1 = hsum(c + e);
}

/* Sum of squares of the band-passed piece, scaled to every sample. The
 * outputs are at stream positions that are multiples of decim, whatever the
 * chunking. */
static float band_energy(av_prosody *p, const float *x, int k)
{
    float buf[MAX_TAPS + MAX_HOP + 4];
    int hist = p->taps - 1;
    memcpy(buf, p->hist, (size_t)hist * sizeof *buf);
    memcpy(buf + hist, x, (size_t)k * sizeof *buf);
    memset(buf + hist + k, 0, 4 * sizeof *buf);
    memcpy(p->hist, buf + k, (size_t)hist * sizeof *buf);
    int d = p->decim, first = (int)((d - p->nsamples % d) % d);
    p->nsamples += k;
    float e = 0, y0, y1;
    int i = first;
    for (; i + d < k; i += 2 * d) {
        fir_pair(p->fir, buf + i, d, p->taps4, &y0, &y1);
        e += y0 * y0 + y1 * y1;
    }
    if (i < k) {
        fir_pair(p->fir, buf + i, 0, p->taps4, &y0, &y1);
        e += y0 * y0;
    }
    return e * d;
}

static float sum_squares(const float *x, int n)
{
    float s[4] = {0};
    int i = 0;
    for (; i + 4 <= n; i += 4)
        for (int k = 0; k < 4; k++)
            s[k] += x[i + k] * x[i + k];
    float sum = (s[0] + s[1]) + (s[2] + s[3]);
    for (; i < n; i++)
        sum += x[i] * x[i];
    return sum;
}

/* A hop's samples are all in: its dB, then its F0 (now, or from the tracker). */
static void hop_done(av_prosody *p, const float *x)
{
    double sumsq = p->taps ? band_energy(p, x, p->hop) : sum_squares(x, p->hop);
    float db = (float)(10 * log10(sumsq / p->hop + 1e-10));
    if (!(db <= DB_CEIL))      /* NaN or infinite samples: keep the totals finite */
        db = isnan(db) ? (float)DB_FLOOR : (float)DB_CEIL;
    p->hops_raw++;
    if (p->opt.f0 == AV_F0_PCM) {
        if (p->pend_count == PENDING)  /* cannot happen with valid options; stay safe */
            on_tracker_f0(p, 0);
        p->pending[(p->pend_head + p->pend_count) % PENDING] = db;
        p->pend_count++;
    } else {
        complete_hop(p, db, p->opt.f0 == AV_F0_OPUS ? p->cur_f0 : 0);
    }
}

/* Samples in. A hop's energy is computed once all of it is in, over the
 * whole hop, so the arithmetic (and the result, to the last bit) does not
 * depend on how the samples were chunked; whole hops in the input (20 ms
 * Opus frames) are used in place, partial ones gathered in hopbuf. */
static void feed_samples(av_prosody *p, const float *x, size_t n)
{
    while (n > 0) {
        size_t k = (size_t)p->hop;
        if (p->fill == 0 && n >= k) {
            hop_done(p, x);
        } else {
            k = (size_t)(p->hop - p->fill);
            if (k > n)
                k = n;
            memcpy(p->hopbuf + p->fill, x, k * sizeof *x);
            p->fill += (int)k;
            if (p->fill == p->hop) {
                p->fill = 0;
                hop_done(p, p->hopbuf);
            }
        }
        if (p->tracker)
            av_pitch_tracker_push(p->tracker, x, k, on_tracker_f0, p);
        x += k;
        n -= k;
    }
}

/* ==== Public interface ==== */

static int check_options(const av_prosody_options *o, av_error *err)
{
    int opus_rate = o->rate == 8000 || o->rate == 12000 || o->rate == 16000 ||
                    o->rate == 24000 || o->rate == 48000;
    if (o->f0 == AV_F0_OPUS && !opus_rate)
        return av_error_set(err, "prosody: Opus decodes at 8, 12, 16, 24 or 48 kHz, not %d Hz",
                            o->rate);
    if (o->rate < 8000 || o->rate > 48000 || o->rate % 100 != 0)
        return av_error_set(err, "prosody: sample rate %d Hz: need a multiple of 100 Hz in "
                            "8000..48000 (a whole number of samples per 10 ms hop)", o->rate);
    if (o->f0 != AV_F0_OPUS && o->f0 != AV_F0_PCM && o->f0 != AV_F0_NONE)
        return av_error_set(err, "prosody: unknown F0 source %d", (int)o->f0);
    if (!(o->smooth_s >= 0 && o->smooth_s <= 0.1))
        return av_error_set(err, "prosody: smoothing %g s outside 0..0.1", o->smooth_s);
    if (!(o->prominence_db > 0 && o->prominence_db < 60))
        return av_error_set(err, "prosody: prominence %g dB outside (0, 60)", o->prominence_db);
    if (!(o->floor_below_level_db > 0) || !(o->floor_min_db >= DB_FLOOR && o->floor_min_db < 0))
        return av_error_set(err, "prosody: silence floor %g dB below the level, at least "
                            "%g dBFS: need a positive distance and -100..0 dBFS",
                            o->floor_below_level_db, o->floor_min_db);
    if (!(o->level_decay_db_s >= 0) || !(o->min_voiced_fraction >= 0 &&
                                         o->min_voiced_fraction <= 1))
        return av_error_set(err, "prosody: level decay %g dB/s, voiced fraction %g: need "
                            ">= 0 and 0..1", o->level_decay_db_s, o->min_voiced_fraction);
    if (!(o->band_lo_hz >= 0 && o->band_hi_hz >= 0 && o->band_hi_hz < o->rate / 2.0 &&
          (o->band_hi_hz == 0 || o->band_lo_hz < o->band_hi_hz)))
        return av_error_set(err, "prosody: intensity band %g..%g Hz invalid at %d Hz",
                            o->band_lo_hz, o->band_hi_hz, o->rate);
    if (!isfinite(o->time_offset_s))
        return av_error_set(err, "prosody: time offset is not a number");
    return 0;
}

static void init_smoothing(av_prosody *p)
{
    double sigma = p->opt.smooth_s;
    p->half = sigma > 0 ? (int)ceil(3 * sigma / AV_PROSODY_HOP_S) : 0;
    if (p->half > MAX_HALF)
        p->half = MAX_HALF;
    for (int j = 0; j <= p->half; j++) {
        double u = j * AV_PROSODY_HOP_S / (sigma > 0 ? sigma : 1);
        p->kernel[j] = (float)exp(-0.5 * u * u);
    }
    p->attack = 1 - exp(-AV_PROSODY_HOP_S / LEVEL_ATTACK_S);
}

av_prosody *av_prosody_new(const av_prosody_options *opt, av_syllable_fn on_syllable,
                           void *user, av_error *err)
{
    if (check_options(opt, err) != 0)
        return NULL;
    size_t head = (sizeof(av_prosody) + 63) & ~(size_t)63;
    size_t dec_bytes = opt->f0 == AV_F0_OPUS ? (size_t)opus_decoder_get_size(1) : 0;
    av_prosody *p = aligned_alloc(64, (head + dec_bytes + 63) & ~(size_t)63);
    if (p)
        memset(p, 0, head + dec_bytes);
    if (!p) {
        av_error_set(err, "prosody: out of memory");
        return NULL;
    }
    p->opt = *opt;
    p->on_syllable = on_syllable;
    p->user = user;
    p->hop = opt->rate / 100;
    p->bytes = head + dec_bytes;
    p->det.level = opt->floor_min_db + opt->floor_below_level_db;
    init_smoothing(p);
    if (opt->band_hi_hz > 0)
        band_design(p, opt->band_lo_hz, opt->band_hi_hz, opt->rate);
    if (opt->f0 == AV_F0_OPUS) {
        p->dec = (OpusDecoder *)((char *)p + head);
        int rc = opus_decoder_init(p->dec, opt->rate, 1);
        if (rc != OPUS_OK) {
            free(p);
            av_error_set(err, "prosody: Opus decoder: %s", opus_strerror(rc));
            return NULL;
        }
    } else if (opt->f0 == AV_F0_PCM) {
        p->tracker = malloc(sizeof *p->tracker);
        if (!p->tracker ||
            av_pitch_tracker_init(p->tracker, opt->rate, p->hop, &opt->pitch, err) != 0) {
            if (!p->tracker)
                av_error_set(err, "prosody: out of memory");
            av_prosody_free(p);
            return NULL;
        }
        p->bytes += av_pitch_tracker_bytes(p->tracker);
    }
    return p;
}

void av_prosody_free(av_prosody *p)
{
    if (!p)
        return;
    if (p->tracker) {
        av_pitch_tracker_free(p->tracker);
        free(p->tracker);
    }
    free(p);
}

void av_prosody_set_hop_fn(av_prosody *p, av_hop_fn fn, void *user)
{
    p->on_hop = fn;
    p->hop_user = user;
}

int av_prosody_feed_pcm(av_prosody *p, const float *pcm, size_t n, av_error *err)
{
    if (p->finished)
        return av_error_set(err, "prosody: samples fed after the end of the stream");
    if (p->opt.f0 == AV_F0_OPUS)
        return av_error_set(err, "prosody: this stream takes its F0 from Opus: feed packets");
    feed_samples(p, pcm, n);
    return 0;
}

/* Decodes one packet of len bytes, or conceals `len` lost samples: from
 * the in-band FEC of data (fec_len bytes: the packet after the lost one)
 * or, data NULL, by PLC. */
static int decode_packet(av_prosody *p, const unsigned char *data, int len, int fec_len,
                         av_error *err)
{
    if (p->finished)
        return av_error_set(err, "prosody: a packet fed after the end of the stream");
    if (!p->dec)
        return av_error_set(err, "prosody: not an Opus stream (F0 source is not AV_F0_OPUS)");
    float pcm[MAX_FRAME];
    int n, lost = !data || fec_len;
    if (!lost) {
        if (len <= 0)
            return av_error_set(err, "prosody: Opus packet %lld is empty", p->packets);
        n = opus_decode_float(p->dec, data, len, pcm, MAX_FRAME, 0);
    } else {
        if (len <= 0 || len > MAX_FRAME)
            return av_error_set(err, "prosody: lost packet %lld of %d samples", p->packets, len);
        n = fec_len ? opus_decode_float(p->dec, data, fec_len, pcm, len, 1)
                : opus_decode_float(p->dec, NULL, 0, pcm, len, 0);
    }
    if (n < 0)
        return av_error_set(err, "prosody: %s packet %lld (%d %s): %s", lost ? "lost" : "Opus",
                            p->packets, len, lost ? "samples" : "bytes", opus_strerror(n));
    p->packets++;
    opus_int32 lag = 0;
    if (!lost)
        opus_decoder_ctl(p->dec, OPUS_GET_PITCH(&lag));
    p->cur_f0 = lag > 0 ? 48000.0f / lag : 0;
    feed_samples(p, pcm, (size_t)n);
    return 0;
}

int av_prosody_feed_opus(av_prosody *p, const unsigned char *data, int len, av_error *err)
{
    return decode_packet(p, data, len, 0, err);
}

int av_prosody_feed_opus_fec(av_prosody *p, const unsigned char *next, int next_len,
                             int samples, av_error *err)
{
    if (next && next_len <= 0)
        return av_error_set(err, "prosody: the packet after lost packet %lld is empty", p->packets);
    return decode_packet(p, next, samples, next ? next_len : 0, err);
}

void av_syllable_list_add(void *list, const av_syllable *syl)
{
    av_syllable_list *l = list;
    if (l->n == l->cap) {
        int cap = l->cap ? 2 * l->cap : 256;
        av_syllable *v = realloc(l->v, (size_t)cap * sizeof *v);
        if (!v) {
            l->failed = 1;
            return;
        }
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = *syl;
}

void av_prosody_flush(av_prosody *p)
{
    if (p->finished)
        return;
    p->finished = 1;
    if (p->tracker)
        av_pitch_tracker_flush(p->tracker, p->hops_raw, on_tracker_f0, p);
    advance(p, p->hops_done);
    detector *d = &p->det;
    if (d->state != SILENT) {  /* the end of the stream counts as silence */
        emit(p, d->start, &d->at_start, p->hops_smoothed, &d->now,
             (float)silence_floor(p));
        d->state = SILENT;
    }
}

double av_prosody_settled_s(const av_prosody *p)
{
    long long h = p->det.state == SILENT ? p->hops_smoothed : p->det.start;
    return h * AV_PROSODY_HOP_S - p->opt.time_offset_s;
}

long long av_prosody_hops(const av_prosody *p)
{
    return p->hops_done;
}

size_t av_prosody_state_bytes(const av_prosody *p)
{
    return p->bytes;
}
