/* av_delta: the δ vectors by quasi-Monte-Carlo quadrature (see av_delta.h). */
#include "av_delta.h"
#include "av_linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Linear algebra and the standard normal ==== */

/* Cholesky factor L of A (lower, row-major) into L; -1 if not PD. */
static int cholesky(const double *A, int d, double *L)
{
    memcpy(L, A, (size_t)d * d * sizeof *L);
    return av_chol(L, d);
}

/* Inverse of the standard normal CDF (Acklam's rational approximation,
 * relative error < 1.2e-9, refined by one Halley step). */
static double inv_normal(double p)
{
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                               -2.759285104469687e+02, 1.383577518672690e+02,
                               -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                               -1.556989798598866e+02, 6.680131188771972e+01,
                               -1.328068155288572e+01};
    static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                               -2.400758277161838e+00, -2.549732539343734e+00,
                               4.374664141464968e+00, 2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                               2.445134137142996e+00, 3.754408661907416e+00};
    double q, r, x;
    if (p < 0.02425) {
        q = sqrt(-2 * log(p));
        x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
            ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else if (p > 1 - 0.02425) {
        q = sqrt(-2 * log(1 - p));
        x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
            ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    } else {
        q = p - 0.5;
        r = q * q;
        x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
            (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
    }
    double e = 0.5 * erfc(-x / M_SQRT2) - p, u = e * sqrt(2 * M_PI) * exp(x * x / 2);
    return x - u / (1 + x * u / 2);
}

static double halton(long index, int base)
{
    double f = 1, r = 0;
    for (long i = index; i > 0; i /= base) {
        f /= base;
        r += f * (double)(i % base);
    }
    return r;
}

/* npoints standard-normal points in dim dimensions: half Halton, half their
 * mirror images (so the rule integrates odd functions of z exactly). */
static void normal_points(int dim, int npoints, double *z)
{
    static const int primes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53};
    int half = npoints / 2;
    for (int s = 0; s < half; s++)
        for (int d = 0; d < dim; d++) {
            double u = halton(s + 1, primes[d % 16]);
            double v = inv_normal(u);
            z[(size_t)s * dim + d] = v;
            z[(size_t)(s + half) * dim + d] = -v;
        }
}

/* ==== δ ==== */

int av_delta_compute(const av_states *st, const double *y, int n, int npoints, double *out,
                     av_error *err)
{
    int d = st->dim, K = st->K;
    if (npoints < 2)
        npoints = AV_DELTA_POINTS;
    npoints &= ~1;
    double *z = malloc((size_t)npoints * d * sizeof *z);
    double *pts = malloc((size_t)K * npoints * d * sizeof *pts);
    double *L = malloc((size_t)d * d * sizeof *L);
    if (!z || !pts || !L) {
        free(z);
        free(pts);
        free(L);
        return av_error_set(err, "out of memory for the δ quadrature");
    }
    normal_points(d, npoints, z);
    int rc = 0;
    for (int i = 0; i < K && rc == 0; i++) {
        if (cholesky(st->cov + (size_t)i * d * d, d, L) != 0) {
            rc = av_error_set(err, "state %d: covariance is not positive definite", i);
            break;
        }
        for (int s = 0; s < npoints; s++) {
            double *p = pts + ((size_t)i * npoints + s) * d;
            for (int r = 0; r < d; r++) {
                double v = st->mu[i * d + r];
                for (int c = 0; c <= r; c++)
                    v += L[r * d + c] * z[(size_t)s * d + c];
                p[r] = v;
            }
        }
    }
    for (int a = 0; a < n && rc == 0; a++) {
        const double *ya = y + (size_t)a * d;
        for (int i = 0; i < K; i++) {
            const double *p = pts + (size_t)i * npoints * d;
            double acc = 0;
            for (int s = 0; s < npoints; s++, p += d) {
                double q = 0;
                for (int r = 0; r < d; r++)
                    q += (p[r] - ya[r]) * (p[r] - ya[r]);
                acc += sqrt(q);
            }
            out[(size_t)a * K + i] = acc / npoints;
        }
    }
    free(z);
    free(pts);
    free(L);
    return rc;
}

/* xorshift64* and Box-Muller: a reference independent of the quadrature. */
static double uniform01(unsigned long *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return ((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0) + 1e-300;
}

double av_delta_reference(const av_states *st, int state, const double *y, long samples,
                          unsigned long seed)
{
    int d = st->dim;
    double L[256], z[16];
    if (d > AV_LINALG_MAXD || cholesky(st->cov + (size_t)state * d * d, d, L) != 0)
        return NAN;
    unsigned long s = seed ? seed : 88172645463325252UL;
    double acc = 0;
    for (long n = 0; n < samples; n++) {
        for (int r = 0; r < d; r += 2) {
            double u1 = uniform01(&s), u2 = uniform01(&s);
            double rad = sqrt(-2 * log(u1));
            z[r] = rad * cos(2 * M_PI * u2);
            if (r + 1 < d)
                z[r + 1] = rad * sin(2 * M_PI * u2);
        }
        double q = 0;
        for (int r = 0; r < d; r++) {
            double v = st->mu[state * d + r] - y[r];
            for (int c = 0; c <= r; c++)
                v += L[r * d + c] * z[c];
            q += v * v;
        }
        acc += sqrt(q);
    }
    return acc / samples;
}
