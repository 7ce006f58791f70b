/* av_dpsynth: offline synthesis by dynamic programming (paper §7.1).
 *
 * When the whole recording is known, the best animation can be found exactly:
 * the sequence of segments minimising Σ_t [S(transition) + γ_t · δ_a(t)], with
 * γ_t the forward-backward posteriors of the inference layer. Segments are
 * entered at their first frame and left at an end point (av_successor.h), so
 * the table is over (step, segment, end point): entry (t, a, k) is the
 * cheapest path whose k-th sub-segment of a ends at step t. The search for
 * the best predecessor of a switch visits the candidates in increasing cost
 * and stops exactly when no later one can win. The last sub-segment may run
 * past the end of the recording (steps after it cost nothing).
 */
#ifndef AV_DPSYNTH_H
#define AV_DPSYNTH_H

#include "av_mdp.h"

/* One played piece: segment `segment` from clip frame `first_frame` to
 * `last_frame` (inclusive), during steps [start_step, end_step]. */
typedef struct av_play {
    int segment;
    int first_frame, last_frame;
    int start_step, end_step;
} av_play;

/* gamma: T × K beliefs; delta: N × K; ell: N × AV_MAX_ENDPOINTS sub-segment
 * lengths in steps (av_policy.ell, or av_succ_lengths()). */
int av_dp_synthesize(const av_succ *succ, const double *delta, const int *ell, int K,
                     const double *gamma, int T, av_play **plays, int *nplays, double *cost,
                     av_error *err);

/* Total cost of a given sequence of plays under the same objective (for tests). */
double av_dp_path_cost(const av_succ *succ, const double *delta, const int *ell, int K,
                       const double *gamma, int T, const av_play *plays, int nplays);

#endif
