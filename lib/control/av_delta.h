/* av_delta: expected parameter distance from a segment to each hidden state.
 *
 * The control layer never sees kinematic parameters at run time: what a
 * segment a costs under belief b is b · δ_a, where
 *     δ_a(i) = ∫ ‖y − y_a‖ N(y; μ_i, Σ_i) dy
 * (paper §7.1; lib/README.md, "Control layer"). The integral has no closed form; it
 * is computed once per (segment, state) with a fixed quasi-Monte-Carlo rule: a
 * Halton point set mapped through the inverse normal CDF, with antithetic pairs,
 * transformed by each state's Cholesky factor. With the default 512 points the
 * error is well under 1 % (checked against a 10^6-sample reference in tests).
 */
#ifndef AV_DELTA_H
#define AV_DELTA_H

#include "av_error.h"
#include "av_states.h" /* the hidden states, from the inference layer */

#define AV_DELTA_POINTS 512

/* δ for n parameter vectors y (n × dim): out is n × K. Fails if a
 * covariance is not positive definite. */
int av_delta_compute(const av_states *st, const double *y, int n, int npoints, double *out,
                     av_error *err);

/* Plain Monte-Carlo estimate with `samples` pseudo-random draws (seeded), for
 * checking the quadrature. */
double av_delta_reference(const av_states *st, int state, const double *y, long samples,
                          unsigned long seed);

#endif
