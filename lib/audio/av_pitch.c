/* av_pitch: YIN pitch estimation, one estimate per hop (see av_pitch.h).
 *
 * The difference function is computed as d(τ) = e(0) + e(τ) − 2·r(τ), with the
 * window energies e sliding in double precision and the cross-correlation r
 * as a plain dot product (the cost: window × max_lag multiply-adds per hop,
 * ~107k at 16 kHz, a few µs vectorised). This is the PCM path only: the live
 * Opus path takes the decoder's pitch and never runs this code.
 */
#include "av_pitch.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_LAG_LIMIT 1200   /* 48 kHz / 40 Hz */
#define DEEPER 2.0f          /* a later dip replaces the first when this much deeper */
#define DEEPER_SLACK 0.02f

/* ==== One estimate ==== */

int av_pitch_init(av_pitch *p, int rate, const av_pitch_options *opt, av_error *err)
{
    if (rate < 4000 || rate > 48000)
        return av_error_set(err, "pitch: sample rate %d Hz outside 4000..48000", rate);
    if (!(opt->f0_min_hz >= 40) || !(opt->f0_max_hz > opt->f0_min_hz) ||
        !(opt->f0_max_hz <= rate / 4.0))
        return av_error_set(err, "pitch: F0 range %g..%g Hz invalid (need 40 <= min < max "
                            "<= rate/4)", opt->f0_min_hz, opt->f0_max_hz);
    if (!(opt->window_s >= 0.005 && opt->window_s <= 0.05))
        return av_error_set(err, "pitch: window %g s outside 0.005..0.05", opt->window_s);
    if (!(opt->threshold > 0 && opt->threshold < 1))
        return av_error_set(err, "pitch: threshold %g outside (0, 1)", opt->threshold);
    p->rate = rate;
    p->min_lag = (int)floor(rate / opt->f0_max_hz);
    p->max_lag = (int)ceil(rate / opt->f0_min_hz);
    if (p->min_lag < 2)
        p->min_lag = 2;
    if (p->max_lag > MAX_LAG_LIMIT)
        p->max_lag = MAX_LAG_LIMIT;
    p->window = (int)lround(opt->window_s * rate);
    p->threshold = (float)opt->threshold;
    p->silence_ms = (float)pow(10, opt->silence_db / 10);
    return 0;
}

int av_pitch_span(const av_pitch *p)
{
    return p->window + p->max_lag + 2;
}

/* Eight partial sums so the compiler can keep the loop in vector registers. */
static float dot(const float *a, const float *b, int n)
{
    float s[8] = {0};
    int i = 0;
    for (; i + 8 <= n; i += 8)
        for (int k = 0; k < 8; k++)
            s[k] += a[i + k] * b[i + k];
    float sum = ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
    for (; i < n; i++)
        sum += a[i] * b[i];
    return sum;
}

/* d'(τ) for τ = 0 .. max_lag + 1 into dn. Returns 0 on a silent window. */
static int cmnd(const av_pitch *p, const float *x, float *dn)
{
    int w = p->window, top = p->max_lag + 1;
    double e0 = 0;
    for (int j = 0; j < w; j++)
        e0 += (double)x[j] * x[j];
    if (e0 / w < p->silence_ms)
        return 0;
    double et = e0, running = 0;
    dn[0] = 1;
    for (int t = 1; t <= top; t++) {
        et += (double)x[t + w - 1] * x[t + w - 1] - (double)x[t - 1] * x[t - 1];
        double d = e0 + et - 2.0 * dot(x, x + t, w);
        if (d < 0)
            d = 0;
        running += d;
        dn[t] = running > 0 ? (float)(d * t / running) : 1.0f;
    }
    return 1;
}

double av_pitch_estimate(const av_pitch *p, const float *x, double *aperiodicity)
{
    float dn[MAX_LAG_LIMIT + 2];
    if (aperiodicity)
        *aperiodicity = 1;
    if (!cmnd(p, x, dn))
        return 0;
    /* The dips under the threshold; the first one wins unless a later dip
     * is much deeper: a strong harmonic near a formant makes a shallow dip at
     * a fraction of the period (4/5 T, 2/3 T...) that plain YIN would take. */
    int best = -1;
    float lowest = 2;
    for (int t = p->min_lag; t <= p->max_lag; t++) {
        if (dn[t] < lowest)
            lowest = dn[t];
        if (dn[t] >= p->threshold || dn[t + 1] < dn[t] || dn[t - 1] < dn[t])
            continue;
        if (best < 0 || dn[best] > DEEPER * dn[t] + DEEPER_SLACK)
            best = t;
    }
    if (best < 0) {
        if (aperiodicity)
            *aperiodicity = lowest;
        return 0;
    }
    if (aperiodicity)
        *aperiodicity = dn[best];
    /* Parabola through the three points around the dip. */
    double a = dn[best - 1], b = dn[best], c = dn[best + 1];
    double den = a - 2 * b + c, lag = best;
    if (den > 0) {
        double shift = 0.5 * (a - c) / den;
        if (fabs(shift) < 1)
            lag += shift;
    }
    return p->rate / lag;
}

/* ==== Streaming ==== */

int av_pitch_tracker_init(av_pitch_tracker *t, int rate, int hop,
                          const av_pitch_options *opt, av_error *err)
{
    memset(t, 0, sizeof *t);
    if (av_pitch_init(&t->cfg, rate, opt, err) != 0)
        return -1;
    if (hop < 1)
        return av_error_set(err, "pitch: hop of %d samples", hop);
    t->hop = hop;
    t->span = av_pitch_span(&t->cfg);
    if (t->span < hop)
        t->span = hop;
    t->buf = calloc((size_t)t->span, sizeof *t->buf);
    if (!t->buf)
        return av_error_set(err, "pitch: out of memory");
    /* Centre hop 0's span on its centre: the samples before 0 are silence. */
    t->fill = t->span / 2 - hop / 2;
    return 0;
}

void av_pitch_tracker_free(av_pitch_tracker *t)
{
    free(t->buf);
    t->buf = NULL;
}

static void estimate_and_shift(av_pitch_tracker *t, av_pitch_fn fn, void *user)
{
    fn(user, av_pitch_estimate(&t->cfg, t->buf, NULL));
    t->hops++;
    memmove(t->buf, t->buf + t->hop, (size_t)(t->span - t->hop) * sizeof *t->buf);
    t->fill -= t->hop;
}

void av_pitch_tracker_push(av_pitch_tracker *t, const float *x, size_t n, av_pitch_fn fn,
                           void *user)
{
    while (n > 0) {
        size_t k = (size_t)(t->span - t->fill);
        if (k > n)
            k = n;
        memcpy(t->buf + t->fill, x, k * sizeof *x);
        t->fill += (int)k;
        x += k;
        n -= k;
        if (t->fill == t->span)
            estimate_and_shift(t, fn, user);
    }
}

void av_pitch_tracker_flush(av_pitch_tracker *t, long long total_hops, av_pitch_fn fn,
                            void *user)
{
    while (t->hops < total_hops) {
        memset(t->buf + t->fill, 0, (size_t)(t->span - t->fill) * sizeof *t->buf);
        t->fill = t->span;
        estimate_and_shift(t, fn, user);
    }
}

size_t av_pitch_tracker_bytes(const av_pitch_tracker *t)
{
    return sizeof *t + (size_t)t->span * sizeof *t->buf;
}
