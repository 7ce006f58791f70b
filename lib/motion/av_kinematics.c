/* av_kinematics: kinematic parameters of gesture phases (see av_kinematics.h). */
#include "av_kinematics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const av_param_names[AV_NPARAMS] = {
    "temporal_extent", "spatial_extent", "velocity", "acceleration", "curvature", "height"
};

/* ==== Signal helpers ==== */

void av_smooth_gaussian(const double *in, double *out, int n, int stride, double sigma)
{
    if (sigma <= 0) {
        for (int i = 0; i < n; i++)
            out[(size_t)i * stride] = in[(size_t)i * stride];
        return;
    }
    int r = (int)ceil(3 * sigma);
    double w[64];
    if (r > 63)
        r = 63;
    double sum = 0;
    for (int k = 0; k <= r; k++) {
        w[k] = exp(-0.5 * k * k / (sigma * sigma));
        sum += k ? 2 * w[k] : w[k];
    }
    for (int i = 0; i < n; i++) {
        double acc = 0;
        for (int k = -r; k <= r; k++) {
            int j = i + k;
            j = j < 0 ? 0 : (j >= n ? n - 1 : j);
            acc += w[abs(k)] * in[(size_t)j * stride];
        }
        out[(size_t)i * stride] = acc / sum;
    }
}

void av_smooth_box(const double *in, double *out, int n, int width)
{
    int r = width / 2;
    for (int i = 0; i < n; i++) {
        int a = i - r < 0 ? 0 : i - r, b = i + r >= n ? n - 1 : i + r;
        double acc = 0;
        for (int j = a; j <= b; j++)
            acc += in[j];
        out[i] = acc / (b - a + 1);
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double av_quantile(const double *v, int n, double q)
{
    if (n <= 0)
        return 0;
    double *c = malloc((size_t)n * sizeof *c);
    if (!c)
        return 0;
    memcpy(c, v, (size_t)n * sizeof *c);
    qsort(c, (size_t)n, sizeof *c, cmp_double);
    double pos = q * (n - 1);
    int i = (int)floor(pos);
    double frac = pos - i, r = c[i];
    if (i + 1 < n)
        r += frac * (c[i + 1] - c[i]);
    free(c);
    return r;
}

/* ==== Derivatives ==== */

int av_kin_compute(const av_traj *t, double sigma_s, av_kin *k, av_error *err)
{
    memset(k, 0, sizeof *k);
    k->n = t->nframes;
    k->neff = t->neff;
    k->dt = t->dt;
    size_t n = (size_t)(t->nframes > 0 ? t->nframes : 1), m = (size_t)t->neff * 3;
    k->p = malloc(n * m * sizeof *k->p);
    k->v = malloc(n * m * sizeof *k->v);
    k->a = malloc(n * m * sizeof *k->a);
    k->speed = malloc(n * sizeof *k->speed);
    k->height = malloc(n * sizeof *k->height);
    if (!k->p || !k->v || !k->a || !k->speed || !k->height) {
        av_kin_free(k);
        return av_error_set(err, "out of memory for kinematics of %d frames", t->nframes);
    }
    int N = t->nframes;
    for (size_t c = 0; c < m; c++)
        av_smooth_gaussian(t->pos + c, k->p + c, N, (int)m, sigma_s / t->dt);
    double dt = t->dt;
    for (int i = 0; i < N; i++) {
        /* Central differences inside, one-sided at the ends. */
        int a = i > 0 ? i - 1 : i, b = i + 1 < N ? i + 1 : i;
        for (size_t c = 0; c < m; c++) {
            double *P = k->p + c;
            k->v[i * m + c] = b > a ? (P[b * m] - P[a * m]) / ((b - a) * dt) : 0;
        }
    }
    for (int i = 0; i < N; i++) {
        int a = i > 0 ? i - 1 : i, b = i + 1 < N ? i + 1 : i;
        for (size_t c = 0; c < m; c++) {
            double *V = k->v + c;
            k->a[i * m + c] = b > a ? (V[b * m] - V[a * m]) / ((b - a) * dt) : 0;
        }
    }
    double hscale = 2.0 / t->neff;
    for (int i = 0; i < N; i++) {
        double s = 0, h = 0;
        for (int e = 0; e < t->neff; e++) {
            const double *v = &k->v[i * m + 3 * e];
            s += sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            h += k->p[i * m + 3 * e + 1];
        }
        k->speed[i] = s / t->neff;
        k->height[i] = h * hscale;
    }
    return 0;
}

void av_kin_free(av_kin *k)
{
    free(k->p);
    free(k->v);
    free(k->a);
    free(k->speed);
    free(k->height);
    memset(k, 0, sizeof *k);
}

/* ==== Parameters ==== */

static double norm3(const double *v) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

void av_kin_params_raw(const av_kin *k, int first, int last, double h_rest,
                       double out[AV_NPARAMS])
{
    const double eps = AV_KIN_EPSILON;
    size_t m = (size_t)k->neff * 3;
    double scale = sqrt(2.0 / k->neff); /* 3E-vector norms on the two-hand scale */
    int n = last - first + 1;
    double dmax = 0, vsum = 0, asum = 0, csum = 0, hsum = 0;
    const double *p1 = &k->p[first * m];
    for (int i = first; i <= last; i++) {
        const double *p = &k->p[i * m], *v = &k->v[i * m], *a = &k->a[i * m];
        double d2 = 0, v2 = 0, a2 = 0, curv = 0;
        for (size_t c = 0; c < m; c++) {
            d2 += (p[c] - p1[c]) * (p[c] - p1[c]);
            v2 += v[c] * v[c];
            a2 += a[c] * a[c];
        }
        for (int e = 0; e < k->neff; e++) {
            const double *ve = v + 3 * e, *ae = a + 3 * e;
            double cr[3] = {ve[1] * ae[2] - ve[2] * ae[1], ve[2] * ae[0] - ve[0] * ae[2],
                            ve[0] * ae[1] - ve[1] * ae[0]};
            double sp = norm3(ve);
            if (sp < AV_KIN_CURV_MIN_SPEED)
                sp = AV_KIN_CURV_MIN_SPEED;
            curv += norm3(cr) / (sp * sp * sp);
        }
        double d = sqrt(d2) * scale;
        if (d > dmax)
            dmax = d;
        vsum += sqrt(v2) * scale;
        asum += sqrt(a2) * scale;
        csum += curv / k->neff;
        hsum += k->height[i] - h_rest;
    }
    double hmean = hsum / n;
    out[AV_P_T] = log(eps + (last - first) * k->dt);
    out[AV_P_D] = log(eps + dmax);
    out[AV_P_V] = log(eps + vsum / n);
    out[AV_P_A] = log(eps + asum / n);
    out[AV_P_C] = log(eps + csum / n);
    out[AV_P_H] = log(eps + (hmean > 0 ? hmean : 0));
}

void av_norm_fit(const double *raw, int n, av_norm *norm)
{
    for (int p = 0; p < AV_NPARAMS; p++) {
        double mean = 0, var = 0;
        for (int i = 0; i < n; i++)
            mean += raw[i * AV_NPARAMS + p];
        mean = n ? mean / n : 0;
        for (int i = 0; i < n; i++) {
            double d = raw[i * AV_NPARAMS + p] - mean;
            var += d * d;
        }
        double sd = n > 1 ? sqrt(var / n) : 0;
        norm->W[p] = sd > 1e-12 ? 1.0 / sd : 1.0;
        norm->B[p] = -mean * norm->W[p];
    }
}

void av_norm_apply(const av_norm *norm, const double raw[AV_NPARAMS], double out[AV_NPARAMS])
{
    for (int p = 0; p < AV_NPARAMS; p++)
        out[p] = norm->W[p] * raw[p] + norm->B[p];
}
