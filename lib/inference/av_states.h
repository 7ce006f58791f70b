/* av_states: the hidden states as the control layer sees them.
 *
 * The inference layer owns the states (the kinematic HMM's Gaussians and the
 * transitions T the policy plans with, av_model_state_space); the control
 * layer only reads them, to compute δ (av_delta.h) and to predict beliefs in
 * value iteration (av_mdp.h). This small view is the one thing the control
 * layer takes from the inference layer, so it lives here, below both users.
 */
#ifndef AV_STATES_H
#define AV_STATES_H

/* K Gaussians over the `dim`-dimensional normalised kinematic parameters, and
 * the normalised transition matrix T (row i: P(next = j | now = i)). */
typedef struct av_states {
    int K, dim;
    const double *mu;   /* K × dim */
    const double *cov;  /* K × dim × dim */
    const double *T;    /* K × K, rows sum to 1 */
} av_states;

#endif
