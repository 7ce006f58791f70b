/* av_hmm: the hidden-state space, learned from gesture kinematics alone.
 *
 * lib/README.md, "Inference layer", paper §6.2 step one: an HMM Λ_Y with K
 * full-covariance Gaussian states is fitted with EM to the 6-D kinematic parameters
 * Y_t on the time grid. Its states are the belief basis of the whole system: the
 * CRF learns to infer them from prosody, and the control layer plans over them with
 * their Gaussians (μ_i, Σ_i).
 *
 * Choices fixed here (all options):
 *  - init: k-means++ on the pooled steps, then covariances and transition
 *    counts from the hard clusters; `restarts` seeded restarts, the best final
 *    log-likelihood wins (seed, seed+1, ...: deterministic);
 *  - EM in scaled space (av_chain), stopping when the log-likelihood per step
 *    gains less than `tol`, or after `max_iter` iterations;
 *  - ridge: `ridge` × the pooled variance of each dimension is added to every
 *    covariance's diagonal (Y is piecewise constant over a gesture phase, so
 *    a state may see few distinct values);
 *  - `trans_prior`: a pseudo-count on every transition and initial-state
 *    entry, so no transition is impossible on unseen data;
 *  - a state whose occupancy falls below `min_occupancy` steps is re-seeded
 *    at the step the model explains worst.
 */
#ifndef AV_HMM_H
#define AV_HMM_H

#include <stdint.h>
#include "av_error.h"
#include "av_linalg.h"

#define AV_HMM_MAXD AV_LINALG_MAXD

typedef struct av_hmm {
    int K, D;
    double *pi;     /* K: P(q_1 = i) */
    double *A;      /* K × K: A[i][j] = P(q_t = j | q_{t-1} = i) */
    double *mean;   /* K × D */
    double *cov;    /* K × D × D */
    av_gauss *g;    /* K: prepared from mean and cov by av_hmm_prepare() */
} av_hmm;

typedef struct av_hmm_options {
    int K;
    int restarts;
    int max_iter;
    double tol;          /* stop when log-likelihood per step gains less */
    double ridge;        /* relative to the pooled per-dimension variance */
    double trans_prior;  /* pseudo-count per transition / initial entry */
    double min_occupancy;/* steps; below it a state is re-seeded */
    uint64_t seed;
} av_hmm_options;

#define AV_HMM_OPTIONS_DEFAULT {8, 4, 200, 1e-4, 1e-2, 0.1, 2.0, 1}

typedef struct av_hmm_stats {
    double loglik;       /* per step, of the chosen restart */
    int iterations;      /* EM iterations of the chosen restart */
    int best_restart;
    int converged;       /* 1 if the chosen restart met tol */
} av_hmm_stats;

int av_hmm_alloc(av_hmm *h, int K, int D, av_error *err);
void av_hmm_free(av_hmm *h);
/* Recomputes the prepared Gaussians after mean/cov changed; fails on a
 * covariance that is not positive definite. */
int av_hmm_prepare(av_hmm *h, av_error *err);
int av_hmm_copy(av_hmm *dst, const av_hmm *src, av_error *err);

/* Fits h (allocated here) to nseq sequences y[s] of n[s] steps × D. */
int av_hmm_train(av_hmm *h, int nseq, const double *const *y, const int *n, int D,
                 const av_hmm_options *opt, av_hmm_stats *stats, av_error *err);

/* log N(y; μ_i, Σ_i) for every state: out[K]. */
void av_hmm_emission_logpdf(const av_hmm *h, const double *y, double *out);

/* Posteriors of one sequence; each output may be NULL:
 *   gamma (n × K), xi_sum (K × K, overwritten: Σ_t ξ_t), xi ((n-1) × K × K),
 *   loglik (log P(Y)). */
int av_hmm_posteriors(const av_hmm *h, const double *y, int n, double *gamma, double *xi_sum,
                      double *xi, double *loglik, av_error *err);

/* Σ_t log Σ_i w_t(i) N(y_t; μ_i, Σ_i): how well a belief sequence w (n × K,
 * rows summing to 1) explains y. The evaluation (lib/README.md, "Inference layer"). */
double av_hmm_mixture_loglik(const av_hmm *h, const double *w, const double *y, int n);

#endif
