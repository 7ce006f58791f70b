/* av_linalg: Cholesky, triangular solves, Gaussian log-densities (see av_linalg.h). */
#include "av_linalg.h"

#include <math.h>
#include <string.h>

int av_chol(double *a, int d)
{
    for (int j = 0; j < d; j++) {
        double s = a[j * d + j];
        for (int k = 0; k < j; k++)
            s -= a[j * d + k] * a[j * d + k];
        if (!(s > 0))
            return -1;
        double ljj = sqrt(s);
        a[j * d + j] = ljj;
        for (int i = j + 1; i < d; i++) {
            double t = a[i * d + j];
            for (int k = 0; k < j; k++)
                t -= a[i * d + k] * a[j * d + k];
            a[i * d + j] = t / ljj;
        }
        for (int i = 0; i < j; i++)
            a[i * d + j] = 0;
    }
    return 0;
}

double av_chol_logdet(const double *l, int d)
{
    double s = 0;
    for (int i = 0; i < d; i++)
        s += log(l[i * d + i]);
    return 2 * s;
}

void av_solve_lower(const double *l, int d, const double *b, double *x)
{
    for (int i = 0; i < d; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= l[i * d + k] * x[k];
        x[i] = s / l[i * d + i];
    }
}

void av_solve_lower_t(const double *l, int d, const double *b, double *x)
{
    for (int i = d - 1; i >= 0; i--) {
        double s = b[i];
        for (int k = i + 1; k < d; k++)
            s -= l[k * d + i] * x[k];
        x[i] = s / l[i * d + i];
    }
}

int av_gauss_prepare(av_gauss *g, int d, const double *mean, const double *cov)
{
    if (d < 1 || d > AV_LINALG_MAXD)
        return -1;
    g->d = d;
    memcpy(g->mean, mean, (size_t)d * sizeof *mean);
    memcpy(g->chol, cov, (size_t)d * d * sizeof *cov);
    if (av_chol(g->chol, d) != 0)
        return -1;
    g->lognorm = -0.5 * d * log(2 * M_PI) - 0.5 * av_chol_logdet(g->chol, d);
    return 0;
}

double av_gauss_logpdf(const av_gauss *g, const double *x)
{
    int d = g->d;
    double z[AV_LINALG_MAXD], q = 0;
    for (int i = 0; i < d; i++) {
        double s = x[i] - g->mean[i];
        for (int k = 0; k < i; k++)
            s -= g->chol[i * d + k] * z[k];
        z[i] = s / g->chol[i * d + i];
        q += z[i] * z[i];
    }
    return g->lognorm - 0.5 * q;
}

double av_logsumexp(const double *v, int n)
{
    double m = -INFINITY;
    for (int i = 0; i < n; i++)
        if (v[i] > m)
            m = v[i];
    if (!isfinite(m))
        return m;
    double s = 0;
    for (int i = 0; i < n; i++)
        s += exp(v[i] - m);
    return m + log(s);
}
