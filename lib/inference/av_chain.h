/* av_chain: forward-backward on a linear chain of K discrete states.
 *
 * The HMM on kinematics, the remapped CRF and the remapped-HMM baseline all
 * reduce, once their per-step scores are computed, to the same recursion over
 * a chain with unnormalised potentials:
 *
 *   P(q_1..q_n) ∝ init(q_1) ψ_1(q_1) · Π_{t>1} M(q_{t-1}, q_t) ψ_t(q_t)
 *
 * (HMM: init = π, M = A, ψ = emission density; CRF: init = 1, M = exp λ,
 * ψ = exp of the observation score). This module runs it once, in scaled
 * form: log ψ is shifted by its per-step maximum before exponentiation and
 * α is renormalised at every step, so nothing under- or overflows however long
 * the sequence, and log Z = Σ_t (log c_t + max_t) comes out exactly.
 */
#ifndef AV_CHAIN_H
#define AV_CHAIN_H

#include "av_error.h"

typedef struct av_chain {
    int K, cap;     /* states, longest sequence the buffers hold */
    double *psi;    /* cap × K: exp(log ψ - max), kept for the backward pass */
    double *alpha;  /* cap × K: normalised forward variables = P(q_t | steps 1..t) */
    double *beta;   /* cap × K: scaled backward variables */
    double *scale;  /* cap: c_t, the normaliser of α_t */
    double *tmp;    /* K */
} av_chain;

int av_chain_init(av_chain *ch, int K, int cap, av_error *err);
void av_chain_free(av_chain *ch);

/* Forward pass only: ch->alpha[t] = P(q_t | 1..t). `init` may be NULL (all 1).
 * Returns log Z (the log partition function / log-likelihood). n <= cap. */
double av_chain_forward(av_chain *ch, int n, const double *logpsi, const double *M,
                        const double *init);

/* Forward and backward passes. Outputs, each may be NULL:
 *   gamma (n × K)       P(q_t = i | all)
 *   pair_sum (K × K)    += Σ_{t>1} P(q_{t-1} = i, q_t = j | all)   (accumulates)
 *   xi ((n-1) × K × K)  P(q_{t-1} = i, q_t = j | all), row t-1 for step t
 * Returns log Z; when it is -inf (no path possible) gamma gets the filtered
 * beliefs and nothing else is written. */
double av_chain_posteriors(av_chain *ch, int n, const double *logpsi, const double *M,
                           const double *init, double *gamma, double *pair_sum, double *xi);

#endif
