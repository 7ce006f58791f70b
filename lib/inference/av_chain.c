/* av_chain: scaled forward-backward on a linear chain (see av_chain.h). */
#include "av_chain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int av_chain_init(av_chain *ch, int K, int cap, av_error *err)
{
    memset(ch, 0, sizeof *ch);
    if (K < 1 || cap < 1)
        return av_error_set(err, "chain: %d states and %d steps: both must be positive", K,
                            cap);
    size_t nk = (size_t)K * cap;
    ch->K = K;
    ch->cap = cap;
    ch->psi = malloc(nk * sizeof *ch->psi);
    ch->alpha = malloc(nk * sizeof *ch->alpha);
    ch->beta = malloc(nk * sizeof *ch->beta);
    ch->scale = malloc((size_t)cap * sizeof *ch->scale);
    ch->tmp = malloc((size_t)K * sizeof *ch->tmp);
    if (!ch->psi || !ch->alpha || !ch->beta || !ch->scale || !ch->tmp) {
        av_chain_free(ch);
        return av_error_set(err, "chain: out of memory for %d steps × %d states", cap, K);
    }
    return 0;
}

void av_chain_free(av_chain *ch)
{
    free(ch->psi);
    free(ch->alpha);
    free(ch->beta);
    free(ch->scale);
    free(ch->tmp);
    memset(ch, 0, sizeof *ch);
}

/* ψ_t = exp(log ψ_t - max); returns the max (the part of log Z it removed). */
static double exp_shifted(const double *logpsi, int K, double *psi)
{
    double m = -INFINITY;
    for (int j = 0; j < K; j++)
        if (logpsi[j] > m)
            m = logpsi[j];
    if (!isfinite(m))
        m = 0; /* all -inf: the step is impossible; keep ψ = 0 and let c_t say so */
    for (int j = 0; j < K; j++)
        psi[j] = exp(logpsi[j] - m);
    return m;
}

double av_chain_forward(av_chain *ch, int n, const double *logpsi, const double *M,
                        const double *init)
{
    int K = ch->K;
    double logz = 0;
    for (int t = 0; t < n; t++) {
        double *psi = ch->psi + (size_t)t * K, *a = ch->alpha + (size_t)t * K;
        logz += exp_shifted(logpsi + (size_t)t * K, K, psi);
        if (t == 0) {
            for (int j = 0; j < K; j++)
                a[j] = (init ? init[j] : 1.0) * psi[j];
        } else {
            const double *prev = a - K;
            for (int j = 0; j < K; j++)
                a[j] = 0;
            for (int i = 0; i < K; i++) {
                double ai = prev[i];
                const double *Mi = M + (size_t)i * K;
                for (int j = 0; j < K; j++)
                    a[j] += ai * Mi[j];
            }
            for (int j = 0; j < K; j++)
                a[j] *= psi[j];
        }
        double c = 0;
        for (int j = 0; j < K; j++)
            c += a[j];
        ch->scale[t] = c;
        if (!(c > 0)) {
            /* No state can explain this step: report -inf, keep α defined. */
            for (int j = 0; j < K; j++)
                a[j] = 1.0 / K;
            logz = -INFINITY;
            continue;
        }
        for (int j = 0; j < K; j++)
            a[j] /= c;
        logz += log(c);
    }
    return logz;
}

double av_chain_posteriors(av_chain *ch, int n, const double *logpsi, const double *M,
                           const double *init, double *gamma, double *pair_sum, double *xi)
{
    int K = ch->K;
    double logz = av_chain_forward(ch, n, logpsi, M, init);
    if (!isfinite(logz)) {
        /* No path has positive weight: there are no posteriors. Leave gamma
         * defined (the filtered beliefs) and the pair sums untouched. */
        if (gamma)
            memcpy(gamma, ch->alpha, (size_t)n * K * sizeof *gamma);
        return logz;
    }
    /* β_n = 1; β_t(i) = Σ_j M_ij ψ_{t+1}(j) β_{t+1}(j) / c_{t+1}. Along the
     * way, v_{t+1}(j) = ψ_{t+1}(j) β_{t+1}(j) / c_{t+1} gives the pairwise
     * posterior ξ_{t+1}(i, j) = α_t(i) M_ij v_{t+1}(j). */
    double *v = ch->tmp;
    double *bn = ch->beta + (size_t)(n - 1) * K;
    for (int j = 0; j < K; j++)
        bn[j] = 1;
    for (int t = n - 2; t >= 0; t--) {
        const double *psi1 = ch->psi + (size_t)(t + 1) * K;
        const double *b1 = ch->beta + (size_t)(t + 1) * K;
        const double *a = ch->alpha + (size_t)t * K;
        double *b = ch->beta + (size_t)t * K;
        double c1 = ch->scale[t + 1];
        for (int j = 0; j < K; j++)
            v[j] = psi1[j] * b1[j] / c1;
        for (int i = 0; i < K; i++) {
            const double *Mi = M + (size_t)i * K;
            double s = 0;
            for (int j = 0; j < K; j++)
                s += Mi[j] * v[j];
            b[i] = s;
        }
        if (pair_sum || xi) {
            double *x = xi ? xi + (size_t)t * K * K : NULL;
            for (int i = 0; i < K; i++) {
                const double *Mi = M + (size_t)i * K;
                for (int j = 0; j < K; j++) {
                    double p = a[i] * Mi[j] * v[j];
                    if (pair_sum)
                        pair_sum[(size_t)i * K + j] += p;
                    if (x)
                        x[(size_t)i * K + j] = p;
                }
            }
        }
    }
    if (gamma)
        for (size_t i = 0; i < (size_t)n * K; i++)
            gamma[i] = ch->alpha[i] * ch->beta[i];
    return logz;
}
