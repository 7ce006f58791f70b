/* av_curve: keyframed cubic Hermite curves (see av_curve.h). */
#include "av_curve.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void av_curve_init(av_curve *c, int dim)
{
    memset(c, 0, sizeof *c);
    c->dim = dim;
}

void av_curve_free(av_curve *c)
{
    free(c->t);
    free(c->v);
    free(c->mode);
    int dim = c->dim;
    av_curve_init(c, dim);
}

static int grow(av_curve *c)
{
    int cap = c->cap ? 2 * c->cap : 16;
    double *t = realloc(c->t, (size_t)cap * sizeof *t);
    if (t)
        c->t = t;
    double *v = realloc(c->v, (size_t)cap * (size_t)c->dim * sizeof *v);
    if (v)
        c->v = v;
    unsigned char *m = realloc(c->mode, (size_t)cap);
    if (m)
        c->mode = m;
    if (!t || !v || !m)
        return -1;
    c->cap = cap;
    return 0;
}

int av_curve_key(av_curve *c, double t, const double *v, int mode, av_error *err)
{
    if (c->dim < 1 || c->dim > AV_CURVE_MAX_DIM)
        return av_error_set(err, "curve: dimension %d is not 1..%d", c->dim,
                            AV_CURVE_MAX_DIM);
    if (!isfinite(t) || (c->n > 0 && t < c->t[c->n - 1]))
        return av_error_set(err, "curve: key time %g is before the last key (%g)", t,
                            c->n ? c->t[c->n - 1] : 0.0);
    for (int d = 0; d < c->dim; d++)
        if (!isfinite(v[d]))
            return av_error_set(err, "curve: key at %g s has a non-finite value", t);
    if (c->n > 0 && t == c->t[c->n - 1]) {
        memcpy(c->v + (size_t)(c->n - 1) * c->dim, v, (size_t)c->dim * sizeof *v);
        c->mode[c->n - 1] = (unsigned char)mode;
        return 0;
    }
    if (c->n == c->cap && grow(c) != 0)
        return av_error_set(err, "curve: out of memory for %d keys", c->n + 1);
    c->t[c->n] = t;
    memcpy(c->v + (size_t)c->n * c->dim, v, (size_t)c->dim * sizeof *v);
    c->mode[c->n] = (unsigned char)mode;
    c->n++;
    return 0;
}

/* Tangent (value per second) of dimension d at key k. EASE keys and the end
 * keys rest; a FLOW key takes the Fritsch-Butland weighted harmonic mean of
 * the neighbouring secant slopes, zero at a local extremum, which keeps each
 * segment monotone. */
static double tangent(const av_curve *c, int k, int d)
{
    if (c->mode[k] == AV_KEY_EASE || k == 0 || k == c->n - 1)
        return 0;
    double h0 = c->t[k] - c->t[k - 1], h1 = c->t[k + 1] - c->t[k];
    if (h0 <= 0 || h1 <= 0)
        return 0;
    double v0 = c->v[(size_t)(k - 1) * c->dim + d], v1 = c->v[(size_t)k * c->dim + d];
    double v2 = c->v[(size_t)(k + 1) * c->dim + d];
    double s0 = (v1 - v0) / h0, s1 = (v2 - v1) / h1;
    if (s0 * s1 <= 0)
        return 0;
    return 3 * (h0 + h1) / ((2 * h1 + h0) / s0 + (h1 + 2 * h0) / s1);
}

void av_curve_eval(const av_curve *c, double t, double *out)
{
    if (c->n == 0) {
        memset(out, 0, (size_t)c->dim * sizeof *out);
        return;
    }
    if (t <= c->t[0] || c->n == 1) {
        memcpy(out, c->v, (size_t)c->dim * sizeof *out);
        return;
    }
    if (t >= c->t[c->n - 1]) {
        av_curve_end(c, out);
        return;
    }
    int lo = 0, hi = c->n - 1; /* t[lo] <= t < t[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (c->t[mid] <= t)
            lo = mid;
        else
            hi = mid;
    }
    double h = c->t[hi] - c->t[lo], u = (t - c->t[lo]) / h;
    double u2 = u * u, u3 = u2 * u;
    double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u;
    double h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    for (int d = 0; d < c->dim; d++) {
        double p0 = c->v[(size_t)lo * c->dim + d], p1 = c->v[(size_t)hi * c->dim + d];
        out[d] = h00 * p0 + h01 * p1 + h * (h10 * tangent(c, lo, d) + h11 * tangent(c, hi, d));
    }
}

double av_curve_end(const av_curve *c, double *out)
{
    memcpy(out, c->v + (size_t)(c->n - 1) * c->dim, (size_t)c->dim * sizeof *out);
    return c->t[c->n - 1];
}

double av_ease_smooth(double u)
{
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    return u * u * (3 - 2 * u);
}

double av_ease_smoother(double u)
{
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    return u * u * u * (u * (6 * u - 15) + 10);
}
