/* av_remap: the remapped-HMM baseline (Brand 1999) the CRF is measured against.
 *
 * lib/README.md, "Inference layer" (evaluation), paper §6.3: keep the HMM Λ_Y's
 * state space, initial and transition probabilities, but make each state emit the
 * prosody instead of the kinematics, with emissions re-estimated from Λ_Y's
 * posteriors on the training data. Choices fixed here:
 *
 *  - the emission is a tied mixture over the same clusters the CRF sees:
 *    p(x | q = i) = Σ_k w_ik p(x | C_k), w_ik = Σ_t γ_t(i) φ_t(k) / Σ_t γ_t(i)
 *    (plus a small pseudo-count), so both models get the same input;
 *  - a window of W inputs is emitted by q_t as W independent draws, one
 *    tied mixture per offset o: Π_{o<W} Σ_k w_{i,o,k} p(x_{t-o} | C_k) — the
 *    "unhandled dependencies in the observations" that make the HMM worse
 *    as W grows (paper §6.3);
 *  - p(x | C_k) = p(x) φ(k) / π_k, and p(x) is common to all states, so the
 *    filter needs only φ and the GMM's weights π_k.
 *
 * The fitted table holds offsets 0..W-1; a filter may use any prefix 1..W.
 */
#ifndef AV_REMAP_H
#define AV_REMAP_H

#include "av_crf.h"
#include "av_hmm.h"

typedef struct av_remap {
    int K, C, W;
    double *w;       /* K × W × C: w[(i·W + o)·C + k], rows over k sum to 1 */
    double *prior;   /* C: the GMM's mixture weights π_k */
} av_remap;

int av_remap_alloc(av_remap *r, int K, int C, int W, av_error *err);
void av_remap_free(av_remap *r);

/* Fits the emission tables from the HMM posteriors (seqs[].gamma, .phi). */
int av_remap_fit(av_remap *r, int K, int C, int W, const av_crf_seq *seqs, int nseq,
                 const double *cluster_weights, double pseudo, av_error *err);

/* Filtered P(q_t | X_1..t) (n × K) with window 1 <= W <= r->W, transitions
 * and initial probabilities from hmm. */
int av_remap_filter(const av_remap *r, int W, const av_hmm *hmm, const double *phi, int n,
                    double *alpha, av_error *err);

#endif
