/* test_prosody: the streaming extractor on a synthetic utterance whose
 * syllables are known (vowel-like harmonic bursts with their own F0, an
 * unvoiced noise burst, pauses): one syllable per burst, peaks at the burst
 * centres, F0 of each voiced one, NAN for the noise; the same syllables
 * whether the samples come whole, in 20 ms chunks or in random chunks; the
 * Opus path agrees and its state is small; silence gives nothing, a click or
 * a clipped burst at most one syllable; misuse fails with a message. */
#include "av_test.h"
#include "av_rng.h"
#include "av_opus.h"
#include "av_prosody.h"

#include <math.h>
#include <opus.h>

static av_rng rng; /* seeded at the start of main */

#define RATE 16000

/* ==== A synthetic utterance ==== */

typedef struct burst {
    double start, dur;   /* seconds */
    double f0;           /* 0: an unvoiced noise burst */
    double gain;
} burst;

static const burst BURSTS[] = {
    {0.30, 0.20, 120, 1.0}, {0.50, 0.18, 150, 0.8}, {0.68, 0.24, 135, 1.0},
    {1.30, 0.16, 200, 0.7}, {1.46, 0.22, 180, 1.0}, {1.68, 0.20, 0, 0.6},
    {2.30, 0.25, 110, 1.0}, {2.55, 0.18, 160, 0.9}, {2.73, 0.30, 140, 0.8},
};
#define NBURSTS (int)(sizeof BURSTS / sizeof BURSTS[0])
#define SECONDS 3.4


/* Harmonic amplitude under two formants (700 and 1200 Hz). */
static double formants(double f)
{
    double a = (f - 700) / 150, b = (f - 1200) / 200;
    return 1 / (1 + a * a) + 0.6 / (1 + b * b) + 0.02;
}

/* Bursts with Hann envelopes; neighbouring bursts overlap a little, so
 * between them the intensity dips but does not reach silence. */
static float *utterance(int *n_out)
{
    int n = (int)(SECONDS * RATE);
    float *x = calloc((size_t)n, sizeof *x);
    for (int b = 0; b < NBURSTS; b++) {
        const burst *u = &BURSTS[b];
        int s0 = (int)((u->start - 0.03) * RATE), len = (int)((u->dur + 0.06) * RATE);
        double phase = 0;
        for (int i = 0; i < len && s0 + i < n; i++) {
            double env = 0.5 - 0.5 * cos(2 * M_PI * i / len), v = 0;
            if (u->f0 > 0) {
                phase += 2 * M_PI * u->f0 / RATE;
                for (int k = 1; k * u->f0 < 4000; k++)
                    v += formants(k * u->f0) * sin(k * phase);
                v *= 0.12;
            } else {
                v = 0.5 * (av_rng_uniform(&rng) - 0.5);
            }
            x[s0 + i] += (float)(u->gain * env * v);
        }
    }
    for (int i = 0; i < n; i++)  /* a little background noise, -75 dBFS */
        x[i] += (float)(3e-4 * (av_rng_uniform(&rng) - 0.5));
    *n_out = n;
    return x;
}

/* ==== Collecting syllables ==== */

typedef struct syls {
    av_syllable v[256];
    int n;
} syls;

static void on_syl(void *user, const av_syllable *s)
{
    syls *l = user;
    if (l->n < 256)
        l->v[l->n++] = *s;
}

/* Feeds x in chunks: chunk > 0 fixed, chunk < 0 random sizes up to -chunk. */
static void run_pcm(const float *x, int n, int chunk, const av_prosody_options *o, syls *out)
{
    av_error err;
    out->n = 0;
    av_prosody *p = av_prosody_new(o, on_syl, out, &err);
    CHECK(p != NULL, "new: %s", err.msg);
    if (!p)
        return;
    for (int at = 0; at < n;) {
        int k = chunk > 0 ? chunk : 1 + (int)(av_rng_uniform(&rng) * -chunk);
        if (k > n - at)
            k = n - at;
        CHECK(av_prosody_feed_pcm(p, x + at, (size_t)k, &err) == 0, "feed: %s", err.msg);
        at += k;
    }
    av_prosody_flush(p);
    av_prosody_free(p);
}

static int same_syllables(const syls *a, const syls *b)
{
    return a->n == b->n && memcmp(a->v, b->v, sizeof a->v[0] * (size_t)a->n) == 0;
}

/* ==== Tests ==== */

static void check_against_bursts(const syls *s, const char *what, double f0_tol)
{
    CHECK(s->n == NBURSTS, "%s: %d syllables, expected %d", what, s->n, NBURSTS);
    for (int i = 0; i < s->n; i++) {
        const av_syllable *y = &s->v[i];
        CHECK(y->start < y->peak && y->peak < y->end, "%s: syllable %d: peak %.3f outside "
              "%.3f..%.3f", what, i, y->peak, y->start, y->end);
        CHECK(fabs(y->length - (y->end - y->start)) < 1e-9, "%s: length", what);
        if (i > 0)
            CHECK(y->start >= s->v[i - 1].end - 1e-9, "%s: syllables %d, %d overlap", what,
                  i - 1, i);
        if (s->n != NBURSTS)
            continue;
        const burst *u = &BURSTS[i];
        double centre = u->start + u->dur / 2;
        CHECK(fabs(y->peak - centre) < 0.04, "%s: syllable %d peaks at %.3f, burst centre "
              "%.3f", what, i, y->peak, centre);
        if (u->f0 > 0)
            CHECK(fabs(y->f0_hz / u->f0 - 1) < f0_tol, "%s: syllable %d F0 %.1f, expected "
                  "%.1f", what, i, y->f0_hz, u->f0);
        else
            CHECK(isnan(y->f0_hz), "%s: the noise burst %d has F0 %.1f", what, i, y->f0_hz);
        CHECK(y->intensity_db < 0 && y->intensity_db > -60, "%s: syllable %d at %.1f dB",
              what, i, y->intensity_db);
    }
}

static void test_syllables_and_chunking(void)
{
    int n;
    float *x = utterance(&n);
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    syls whole, frames, random, tiny;
    run_pcm(x, n, n, &o, &whole);
    check_against_bursts(&whole, "PCM", 0.03);
    run_pcm(x, n, 320, &o, &frames);
    run_pcm(x, n, -997, &o, &random);
    run_pcm(x, n, 7, &o, &tiny);
    CHECK(same_syllables(&whole, &frames), "whole vs 20 ms chunks: %d vs %d syllables, or "
          "different values", whole.n, frames.n);
    CHECK(same_syllables(&whole, &random), "whole vs random chunks differ");
    CHECK(same_syllables(&whole, &tiny), "whole vs 7-sample chunks differ");
    /* A codec delay shifts every time, and nothing else. */
    o.time_offset_s = 0.25;
    syls shifted;
    run_pcm(x, n, 320, &o, &shifted);
    CHECK(shifted.n == whole.n, "time offset changed the count");
    for (int i = 0; i < shifted.n && i < whole.n; i++)
        CHECK(fabs(shifted.v[i].start - (whole.v[i].start - 0.25)) < 1e-9 &&
              fabs(shifted.v[i].peak - (whole.v[i].peak - 0.25)) < 1e-9 &&
              shifted.v[i].length == whole.v[i].length, "syllable %d not shifted by 0.25", i);
    free(x);
}

static void test_opus_path(void)
{
    int n;
    float *x = utterance(&n);
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    av_opus_stream s;
    av_error err;
    int rc = av_opus_encode(x, (size_t)n, &oo, &s, &err);
    CHECK(rc == 0, "encode: %s", err.msg);
    if (rc) {
        free(x);
        return;
    }
    CHECK(s.npackets == (n + 319) / 320, "%d packets for %d samples", s.npackets, n);
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    o.f0 = AV_F0_OPUS;
    o.time_offset_s = (double)s.lookahead / RATE;
    syls out = {.n = 0};
    av_prosody *p = av_prosody_new(&o, on_syl, &out, &err);
    CHECK(p != NULL, "new: %s", err.msg);
    if (p) {
        size_t bytes = av_prosody_state_bytes(p);
        CHECK(bytes <= 32 * 1024, "state %zu bytes > 32 KiB", bytes);
        CHECK(bytes >= (size_t)opus_decoder_get_size(1), "state %zu bytes counts the decoder",
              bytes);
        for (int i = 0; i < s.npackets; i++)
            CHECK(av_prosody_feed_opus(p, s.data + s.offset[i], s.len[i], &err) == 0,
                  "packet %d: %s", i, err.msg);
        av_prosody_flush(p);
        CHECK(av_prosody_hops(p) == 2LL * s.npackets, "%lld hops for %d packets",
              av_prosody_hops(p), s.npackets);
        check_against_bursts(&out, "Opus", 0.05);
        /* Misuse of the stream. */
        CHECK(av_prosody_feed_opus(p, s.data, s.len[0], &err) == -1, "a packet after flush");
        CHECK_ERR(err.msg, "after the end");
        av_prosody_free(p);
    }
    /* Lost packets are concealed, their hops counted, nothing breaks. */
    p = av_prosody_new(&o, on_syl, &out, &err);
    out.n = 0;
    for (int i = 0; p && i < s.npackets; i++) {
        int lost = i % 5 == 2;
        CHECK(av_prosody_feed_opus(p, lost ? NULL : s.data + s.offset[i], lost ? 320 : s.len[i],
                                   &err) == 0, "packet %d: %s", i, err.msg);
    }
    if (p) {
        av_prosody_flush(p);
        CHECK(av_prosody_hops(p) == 2LL * s.npackets, "hops with losses");
        CHECK(out.n >= NBURSTS - 3 && out.n <= NBURSTS + 3, "%d syllables with 20 %% loss",
              out.n);
        /* A malformed packet (code 3, zero frames) is an error, named. */
        const unsigned char bad[2] = {0x03, 0x00};
        av_prosody *q = av_prosody_new(&o, on_syl, &out, &err);
        CHECK(q && av_prosody_feed_opus(q, bad, 2, &err) == -1, "malformed packet refused");
        CHECK_ERR(err.msg, "packet 0");
        CHECK(av_prosody_feed_opus(q, bad, 0, &err) == -1, "empty packet refused");
        CHECK_ERR(err.msg, "empty");
        CHECK(av_prosody_feed_opus(q, NULL, 123, &err) == -1, "123-sample loss refused");
        CHECK_ERR(err.msg, "lost packet 0 (123 samples)");
        av_prosody_free(q);
    }
    av_prosody_free(p);
    av_opus_stream_free(&s);
    free(x);
}

static int count_syllables(const float *x, int n)
{
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    syls s;
    run_pcm(x, n, 320, &o, &s);
    return s.n;
}

static void test_silence_clicks_bursts(void)
{
    enum { N = 2 * RATE };
    static float x[N];
    CHECK(count_syllables(x, N) == 0, "digital silence gave syllables");
    for (int i = 0; i < N; i++)
        x[i] = (float)(2e-4 * (av_rng_uniform(&rng) - 0.5));
    CHECK(count_syllables(x, N) == 0, "-80 dBFS noise gave syllables");
    x[N / 2] = 1.0f;   /* a click */
    int c = count_syllables(x, N);
    CHECK(c <= 1, "a click gave %d syllables", c);
    for (int i = 0; i < RATE / 5; i++)   /* a clipped burst, 200 ms, beyond full scale */
        x[N / 3 + i] = (i / 20) % 2 ? 4.0f : -4.0f;
    c = count_syllables(x, N);
    CHECK(c <= 2, "a click and a clipped burst gave %d syllables", c);
    x[N / 2] = 0;
    c = count_syllables(x, N);
    CHECK(c <= 1, "a clipped burst gave %d syllables", c);
    for (int i = 0; i < RATE / 5; i++)   /* clipped noise */
        x[N / 3 + i] = av_rng_uniform(&rng) < 0.5 ? 1.0f : -1.0f;
    c = count_syllables(x, N);
    CHECK(c <= 1, "clipped noise gave %d syllables", c);
    /* Samples that are not numbers must not poison what follows. */
    int m;
    float *u = utterance(&m);
    u[100] = NAN;
    u[RATE / 10] = INFINITY;
    syls s;
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    run_pcm(u, m, 320, &o, &s);
    CHECK(s.n >= NBURSTS - 1, "NaN and Inf at the start: %d syllables", s.n);
    for (int i = 0; i < s.n; i++)
        CHECK(isfinite(s.v[i].intensity_db) && isfinite(s.v[i].start), "syllable %d: %g dB",
              i, s.v[i].intensity_db);
    free(u);
    /* A few samples, and nothing at all. */
    CHECK(count_syllables(x, 100) == 0, "100 samples gave syllables");
    CHECK(count_syllables(x, 0) == 0, "no samples gave syllables");
}

static void test_misuse(void)
{
    av_error err;
    syls out;
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    o.rate = 22050;
    CHECK(av_prosody_new(&o, on_syl, &out, &err) == NULL, "22050 Hz refused");
    CHECK_ERR(err.msg, "22050 Hz");
    o = (av_prosody_options)AV_PROSODY_OPTIONS_DEFAULT;
    o.f0 = AV_F0_OPUS;
    o.rate = 22000;
    CHECK(av_prosody_new(&o, on_syl, &out, &err) == NULL, "Opus at 22 kHz refused");
    CHECK_ERR(err.msg, "Opus");
    o = (av_prosody_options)AV_PROSODY_OPTIONS_DEFAULT;
    o.prominence_db = 0;
    CHECK(av_prosody_new(&o, on_syl, &out, &err) == NULL, "prominence 0 refused");
    CHECK_ERR(err.msg, "prominence");
    o = (av_prosody_options)AV_PROSODY_OPTIONS_DEFAULT;
    o.band_hi_hz = 9000;
    CHECK(av_prosody_new(&o, on_syl, &out, &err) == NULL, "band above Nyquist refused");
    CHECK_ERR(err.msg, "band");
    o = (av_prosody_options)AV_PROSODY_OPTIONS_DEFAULT;
    av_prosody *p = av_prosody_new(&o, on_syl, &out, &err);
    const unsigned char pkt[3] = {0x08, 0, 0};
    CHECK(p && av_prosody_feed_opus(p, pkt, 3, &err) == -1, "packets into a PCM stream");
    CHECK_ERR(err.msg, "not an Opus stream");
    float z[10] = {0};
    av_prosody_flush(p);
    CHECK(av_prosody_feed_pcm(p, z, 10, &err) == -1, "samples after flush");
    CHECK_ERR(err.msg, "after the end");
    av_prosody_free(p);
    o.f0 = AV_F0_OPUS;
    p = av_prosody_new(&o, on_syl, &out, &err);
    CHECK(p && av_prosody_feed_pcm(p, z, 10, &err) == -1, "PCM into an Opus stream");
    CHECK_ERR(err.msg, "feed packets");
    av_prosody_free(p);
}

static void setup(void) { av_rng_seed(&rng, 1); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_syllables_and_chunking),
                                         AV_CASE(test_opus_path),
                                         AV_CASE(test_silence_clicks_bursts), AV_CASE(test_misuse)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
