/* av_remap: Brand's remapped HMM on prosody clusters (see av_remap.h). */
#include "av_remap.h"
#include "av_chain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int av_remap_alloc(av_remap *r, int K, int C, int W, av_error *err)
{
    memset(r, 0, sizeof *r);
    if (K < 1 || C < 1 || W < 1)
        return av_error_set(err, "remapped HMM: %d states, %d clusters, window %d (all must "
                            "be positive)", K, C, W);
    r->K = K;
    r->C = C;
    r->W = W;
    r->w = calloc((size_t)K * W * C, sizeof *r->w);
    r->prior = calloc((size_t)C, sizeof *r->prior);
    if (!r->w || !r->prior) {
        av_remap_free(r);
        return av_error_set(err, "remapped HMM: out of memory");
    }
    return 0;
}

void av_remap_free(av_remap *r)
{
    free(r->w);
    free(r->prior);
    memset(r, 0, sizeof *r);
}

int av_remap_fit(av_remap *r, int K, int C, int W, const av_crf_seq *seqs, int nseq,
                 const double *cluster_weights, double pseudo, av_error *err)
{
    if (av_remap_alloc(r, K, C, W, err) != 0)
        return -1;
    for (int k = 0; k < C; k++) {
        if (!(cluster_weights[k] > 0)) {
            av_remap_free(r);
            return av_error_set(err, "remapped HMM: cluster %d has weight %g", k,
                                cluster_weights[k]);
        }
        r->prior[k] = cluster_weights[k];
    }
    for (int s = 0; s < nseq; s++)
        av_crf_add_obs_counts(seqs[s].gamma, seqs[s].phi, seqs[s].n, K, C, W, r->w);
    for (int row = 0; row < K * W; row++) {
        double *w = r->w + (size_t)row * C, s = 0;
        for (int k = 0; k < C; k++)
            s += w[k] += pseudo;
        for (int k = 0; k < C; k++)
            w[k] = s > 0 ? w[k] / s : 1.0 / C;
    }
    return 0;
}

int av_remap_filter(const av_remap *r, int W, const av_hmm *hmm, const double *phi, int n,
                    double *alpha, av_error *err)
{
    int K = r->K, C = r->C;
    if (W < 1 || W > r->W || hmm->K != K)
        return av_error_set(err, "remapped HMM: window %d outside 1..%d, or %d HMM states for "
                            "%d", W, r->W, hmm->K, K);
    if (n < 1)
        return av_error_set(err, "remapped HMM: empty sequence");
    av_chain ch;
    if (av_chain_init(&ch, K, n, err) != 0)
        return -1;
    double *logb = malloc((size_t)n * K * sizeof *logb);
    if (!logb) {
        av_chain_free(&ch);
        return av_error_set(err, "remapped HMM: out of memory for %d steps", n);
    }
    for (int t = 0; t < n; t++)
        for (int i = 0; i < K; i++) {
            double lb = 0;
            for (int o = 0; o < W && o <= t; o++) {
                const double *w = r->w + ((size_t)i * r->W + o) * C;
                const double *p = phi + (size_t)(t - o) * C;
                double e = 0;
                for (int k = 0; k < C; k++)
                    e += w[k] * p[k] / r->prior[k];
                lb += log(e);
            }
            logb[(size_t)t * K + i] = lb;
        }
    av_chain_forward(&ch, n, logb, hmm->A, hmm->pi);
    memcpy(alpha, ch.alpha, (size_t)n * K * sizeof *alpha);
    free(logb);
    av_chain_free(&ch);
    return 0;
}
