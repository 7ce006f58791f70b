/* av_crf: the remapped conditional random field, prosody → hidden states.
 *
 * lib/README.md, "Inference layer", paper §6.2 step two. The HMM Λ_Y fixes a
 * distribution over state sequences Q from the kinematics; the CRF learns P(Q | X)
 * from the prosody cluster memberships φ_t(k) = P(x_t ∈ C_k), with
 *
 *   transition features  1{q_{t-1} = i, q_t = j}            weights λ_ij
 *   observation features 1{q_t = i} · φ_{t-o}(k), o < W      weights μ_{i,k,o}
 *
 * The window is causal (o = 0..W-1 looks back), so the filter runs online;
 * before the first step φ is taken as 0 (no input). Training maximises
 *
 *   (1/N) Σ_seq E_{Q ~ P_HMM(Q|Y)} [log P_CRF(Q | X)]  -  ρ ‖θ‖²
 *
 * (N = total steps: ρ is per step, independent of the corpus size) with
 * L-BFGS. The objective is concave; its gradient is the expected feature
 * counts under the HMM's posteriors γ, ξ minus those under the CRF's own
 * forward-backward marginals. There is no separate initial-state weight: the
 * first step is scored by its observation features alone.
 *
 * T, the normalised transition matrix the control layer plans with, is the
 * row-softmax of λ.
 */
#ifndef AV_CRF_H
#define AV_CRF_H

#include "av_error.h"
#include "av_lbfgs.h"

typedef struct av_crf {
    int K, C, W;
    int ntheta;      /* K·K + K·W·C */
    double *theta;   /* all weights: [λ | μ] */
    double *lambda;  /* = theta: K × K, λ[i·K + j] */
    double *mu;      /* = theta + K·K: μ[(i·W + o)·C + k] */
} av_crf;

int av_crf_alloc(av_crf *crf, int K, int C, int W, av_error *err); /* weights 0 */
void av_crf_free(av_crf *crf);
int av_crf_copy(av_crf *dst, const av_crf *src, av_error *err);

/* One training sequence: its cluster memberships and the HMM's posteriors. */
typedef struct av_crf_seq {
    int n;
    const double *phi;     /* n × C */
    const double *gamma;   /* n × K: γ^HMM_t(i) */
    const double *xi_sum;  /* K × K: Σ_t ξ^HMM_t(i, j) */
} av_crf_seq;

typedef struct av_crf_options {
    double rho;                 /* L2 weight, per step */
    av_lbfgs_options lbfgs;
} av_crf_options;

#define AV_CRF_OPTIONS_DEFAULT {1e-3, AV_LBFGS_OPTIONS_DEFAULT}

typedef struct av_crf_stats {
    double objective;      /* the minimised f (negated, regularised, per step) */
    double expected_ll;    /* (1/N) Σ E_HMM[log P_CRF(Q|X)] at the optimum */
    av_lbfgs_result opt;
} av_crf_stats;

/* ==== Training ==== */

int av_crf_train(av_crf *crf, int K, int C, int W, const av_crf_seq *seqs, int nseq,
                 const av_crf_options *opt, av_crf_stats *stats, av_error *err);

/* The training objective as a function of θ, for checks and custom
 * optimisers: f(θ) and ∇f(θ), the quantities av_crf_train minimises. */
typedef struct av_crf_problem av_crf_problem;
int av_crf_problem_new(av_crf_problem **p, int K, int C, int W, const av_crf_seq *seqs,
                       int nseq, double rho, av_error *err);
double av_crf_problem_eval(av_crf_problem *p, const double *theta, double *grad);
void av_crf_problem_free(av_crf_problem *p);

/* Σ_t γ_t(i) φ_{t-o}(k) added into acc[(i·W + o)·C + k]: the expected
 * observation feature counts under a state distribution γ (n × K). */
void av_crf_add_obs_counts(const double *gamma, const double *phi, int n, int K, int C, int W,
                           double *acc);

/* ==== Offline inference ==== */

/* Observation scores s_t(i) = Σ_{k,o} μ_{i,k,o} φ_{t-o}(k): n × K. */
void av_crf_scores(const av_crf *crf, const double *phi, int n, double *score);

/* Forward-backward over a whole sequence; each output may be NULL:
 * alpha (n × K) the filtered P(q_t | X_1..t), gamma (n × K) P(q_t | X), logz. */
int av_crf_posteriors(const av_crf *crf, const double *phi, int n, double *alpha,
                      double *gamma, double *logz, av_error *err);

/* T = row-softmax of λ: K × K, rows sum to 1. */
void av_crf_transition(const av_crf *crf, double *T);

/* ==== Online filter ==== */

/* α_t(j) ∝ Σ_i α_{t-1}(i) exp(λ_ij) · exp(Σ_{k,o} μ_{j,k,o} φ_{t-o}(k)).
 * Holds exp(λ) and the last W inputs; a push costs K·(K + W·C) multiply-adds
 * and K exponentials, no allocation. */
typedef struct av_crf_filter {
    int K, C, W, t;
    double *expl;    /* K × K: exp(λ) */
    const double *mu;/* the CRF's μ, laid out as K rows of W·C */
    double *window;  /* W·C: φ_t, φ_{t-1}, ..., φ_{t-W+1} (0 before the start) */
    double *alpha;   /* K: the current belief */
    double *tmp;     /* 2K: scores, next belief */
} av_crf_filter;

/* The filter refers to crf's μ: keep crf alive while it is used. */
int av_crf_filter_init(av_crf_filter *f, const av_crf *crf, av_error *err);
void av_crf_filter_reset(av_crf_filter *f);
/* Feeds φ_t (C values); returns α_t (K values, owned by the filter). */
const double *av_crf_filter_push(av_crf_filter *f, const double *phi);
void av_crf_filter_free(av_crf_filter *f);

#endif
