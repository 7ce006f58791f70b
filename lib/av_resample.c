/* av_resample: windowed-sinc sample-rate conversion (see av_resample.h).
 *
 * Output sample n sits at input position x = n·in/out. It is the sum over the
 * input samples k within the kernel's half-width of x[k]·h(x − k), with h a
 * low-pass sinc at the lower of the two Nyquist frequencies (a little below,
 * to leave room for the transition band) under a Kaiser window. h is read
 * from a table sampled 512 times per zero crossing, linearly interpolated:
 * the interpolation error (~1e-6) is far below the window's stopband.
 */
#include "av_resample.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define ZEROS 16          /* zero crossings on each side of the kernel */
#define OVERSAMPLE 512    /* table entries per zero crossing */
#define ROLLOFF 0.92      /* cut-off as a fraction of the lower Nyquist frequency */
#define KAISER_BETA 8.6

struct av_resampler {
    int rate_in, rate_out;
    double step_u;        /* kernel argument (zero crossings) per input sample: 2·fc */
    double half_width;    /* in input samples */
    double gain;          /* 2·fc: unit gain at DC */
    float table[ZEROS * OVERSAMPLE + 2];
    float *buf;           /* input samples base .. base+len-1 */
    size_t len, cap;
    int64_t base;
    int64_t n_in, n_out;  /* input consumed, output produced */
};

/* ==== The kernel ==== */

static double bessel_i0(double x)
{
    double sum = 1, term = 1;
    for (int k = 1; k < 50; k++) {
        term *= (x / (2 * k)) * (x / (2 * k));
        sum += term;
        if (term < 1e-12 * sum)
            break;
    }
    return sum;
}

/* table[i] = sinc(u)·kaiser(u / ZEROS) at u = i / OVERSAMPLE zero crossings. */
static void fill_table(float *table)
{
    double norm = bessel_i0(KAISER_BETA);
    for (int i = 0; i <= ZEROS * OVERSAMPLE; i++) {
        double u = (double)i / OVERSAMPLE, t = u / ZEROS;
        double sinc = i == 0 ? 1 : sin(M_PI * u) / (M_PI * u);
        double w = bessel_i0(KAISER_BETA * sqrt(fmax(0, 1 - t * t))) / norm;
        table[i] = (float)(sinc * w);
    }
    table[ZEROS * OVERSAMPLE + 1] = 0;
}

static inline double kernel(const av_resampler *r, double u)
{
    u = fabs(u) * OVERSAMPLE;
    int j = (int)u;
    if (j >= ZEROS * OVERSAMPLE)
        return 0;
    double f = u - j;
    return r->table[j] + f * (r->table[j + 1] - r->table[j]);
}

/* ==== Buffering ==== */

av_resampler *av_resampler_new(int rate_in, int rate_out, av_error *err)
{
    if (rate_in < 1000 || rate_in > 1000000 || rate_out < 1000 || rate_out > 1000000) {
        av_error_set(err, "resampler: rates %d -> %d Hz outside 1000..1000000", rate_in,
                     rate_out);
        return NULL;
    }
    av_resampler *r = calloc(1, sizeof *r);
    if (!r) {
        av_error_set(err, "resampler: out of memory");
        return NULL;
    }
    r->rate_in = rate_in;
    r->rate_out = rate_out;
    double fc = 0.5 * ROLLOFF * fmin(1.0, (double)rate_out / rate_in);
    r->step_u = 2 * fc;
    r->gain = 2 * fc;
    r->half_width = ZEROS / r->step_u;
    fill_table(r->table);
    /* The virtual past: zeros before the first sample. */
    size_t pad = (size_t)ceil(r->half_width) + 1;
    r->cap = pad + 4096;
    r->buf = calloc(r->cap, sizeof *r->buf);
    if (!r->buf) {
        free(r);
        av_error_set(err, "resampler: out of memory");
        return NULL;
    }
    r->len = pad;
    r->base = -(int64_t)pad;
    return r;
}

void av_resampler_free(av_resampler *r)
{
    if (r) {
        free(r->buf);
        free(r);
    }
}

size_t av_resampler_max_out(const av_resampler *r, size_t n)
{
    double pending = ceil(r->half_width) + 2;
    return (size_t)(((double)n + pending) * r->rate_out / r->rate_in) + 2;
}

static int append(av_resampler *r, const float *in, size_t n, av_error *err)
{
    if (r->len + n > r->cap) {
        size_t cap = r->cap;
        while (cap < r->len + n)
            cap *= 2;
        float *b = realloc(r->buf, cap * sizeof *b);
        if (!b)
            return av_error_set(err, "resampler: out of memory");
        r->buf = b;
        r->cap = cap;
    }
    if (in)
        memcpy(r->buf + r->len, in, n * sizeof *in);
    else
        memset(r->buf + r->len, 0, n * sizeof *r->buf);
    r->len += n;
    return 0;
}

/* ==== Conversion ==== */

/* Input position of output sample n, split into integer and fraction exactly. */
static void position(const av_resampler *r, int64_t n, int64_t *whole, double *frac)
{
    int64_t num = n * (int64_t)r->rate_in;
    *whole = num / r->rate_out;
    *frac = (double)(num % r->rate_out) / r->rate_out;
}

/* Produces outputs while their kernel's support lies in the buffer, at most
 * up to output index `limit`; drops the input no later output needs. */
static long produce(av_resampler *r, float *out, int64_t limit)
{
    long count = 0;
    int64_t reach = (int64_t)floor(r->half_width);
    for (; r->n_out < limit; r->n_out++) {
        int64_t xi;
        double xf;
        position(r, r->n_out, &xi, &xf);
        int64_t kmin = xi - reach, kmax = xi + reach + 1;
        if (kmax >= r->base + (int64_t)r->len)
            break;
        if (kmin < r->base)
            kmin = r->base;
        const float *p = r->buf + (kmin - r->base);
        double u = (xi + xf - kmin) * r->step_u, acc = 0;
        for (int64_t k = kmin; k <= kmax; k++, u -= r->step_u)
            acc += *p++ * kernel(r, u);
        out[count++] = (float)(acc * r->gain);
    }
    int64_t xi;
    double xf;
    position(r, r->n_out, &xi, &xf);
    int64_t keep_from = xi - reach;
    if (keep_from > r->base) {
        size_t drop = (size_t)(keep_from - r->base);
        if (drop > r->len)
            drop = r->len;
        memmove(r->buf, r->buf + drop, (r->len - drop) * sizeof *r->buf);
        r->len -= drop;
        r->base += (int64_t)drop;
    }
    return count;
}

static int64_t total_out(const av_resampler *r)
{
    /* ceil(n_in · out / in) */
    return (r->n_in * r->rate_out + r->rate_in - 1) / r->rate_in;
}

long av_resampler_push(av_resampler *r, const float *in, size_t n, float *out,
                       av_error *err)
{
    r->n_in += (int64_t)n;
    if (r->rate_in == r->rate_out) {
        memcpy(out, in, n * sizeof *in);
        r->n_out += (int64_t)n;
        return (long)n;
    }
    if (append(r, in, n, err) != 0)
        return -1;
    return produce(r, out, total_out(r));
}

long av_resampler_flush(av_resampler *r, float *out, av_error *err)
{
    if (r->rate_in == r->rate_out)
        return 0;
    if (append(r, NULL, (size_t)ceil(r->half_width) + 2, err) != 0)
        return -1;
    return produce(r, out, total_out(r));
}
