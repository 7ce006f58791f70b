/* av_gmm: the input clusters C_k of the prosody features.
 *
 * lib/README.md, "Inference layer", paper §6.2: the CRF does not see the prosody
 * vector x_t itself but its soft membership φ_t(k) = P(x_t ∈ C_k) in C Gaussian
 * clusters found by EM. This module is that Gaussian mixture, with one twist
 * (lib/README.md, "Prosody"): a dimension may be missing (NAN). For an unvoiced
 * syllable or a silence F0 is a uniformly distributed random variable, i.e. it is
 * marginalised: the responsibilities use the Gaussian of the observed dimensions
 * only, and EM treats the missing values as latent, filling in their conditional
 * mean and covariance (the exact EM for Gaussian mixtures with data missing at
 * random), so unvoiced steps shape intensity and length without biasing the pitch
 * statistics.
 *
 * Choices: k-means++ on the standardised, mean-imputed data starts each of
 * `restarts` runs (seeds seed, seed+1, ...), the best log-likelihood wins;
 * `ridge` × the pooled variance of each dimension is added to every
 * covariance; a component whose weight falls below one point is re-seeded.
 */
#ifndef AV_GMM_H
#define AV_GMM_H

#include <stdint.h>
#include "av_error.h"
#include "av_linalg.h"

#define AV_GMM_MAXD 4
#define AV_GMM_NMASK (1 << AV_GMM_MAXD)

typedef struct av_gmm {
    int C, D;
    double *weight;  /* C */
    double *mean;    /* C × D */
    double *cov;     /* C × D × D */
    /* Derived by av_gmm_prepare(): for every component and every non-empty
     * set of observed dimensions (bit a = dimension a observed), the
     * Gaussian of those dimensions: marg[k * AV_GMM_NMASK + mask]. */
    av_gauss *marg;
} av_gmm;

typedef struct av_gmm_options {
    int C;
    int restarts;
    int max_iter;
    double tol;     /* stop when the log-likelihood per point gains less */
    double ridge;   /* relative to the pooled per-dimension variance */
    uint64_t seed;
} av_gmm_options;

#define AV_GMM_OPTIONS_DEFAULT {6, 3, 300, 1e-5, 1e-2, 1}

typedef struct av_gmm_stats {
    double loglik;   /* per point, observed dimensions only */
    int iterations;
    int converged;
} av_gmm_stats;

int av_gmm_alloc(av_gmm *g, int C, int D, av_error *err);
void av_gmm_free(av_gmm *g);
int av_gmm_prepare(av_gmm *g, av_error *err);

/* Fits g (allocated here) to n points x (n × D, NAN = missing). Points with
 * every dimension missing carry no information and are skipped. */
int av_gmm_train(av_gmm *g, const double *x, int n, int D, const av_gmm_options *opt,
                 av_gmm_stats *stats, av_error *err);

/* φ(k) = P(x ∈ C_k) over the observed dimensions of x; with none observed,
 * φ = the mixture weights. Returns log p(x_observed) (0 if none). */
double av_gmm_posterior(const av_gmm *g, const double *x, double *phi);

#endif
