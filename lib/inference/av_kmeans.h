/* av_kmeans: k-means with k-means++ seeding, to start EM somewhere sensible.
 *
 * EM for mixtures and HMMs only finds a local optimum, and where it starts
 * decides which one. k-means++ (Arthur & Vassilvitskii 2007) spreads the
 * initial centres by sampling each new one with probability proportional to
 * its squared distance from the nearest centre so far; a few Lloyd iterations
 * then give hard clusters from which the first M-step is taken. Seeded by an
 * av_rng, so restarts are different yet reproducible.
 */
#ifndef AV_KMEANS_H
#define AV_KMEANS_H

#include "av_rng.h"

/* Clusters n points of dimension d (row-major) into k (1 <= k <= n) groups:
 * centres (k × d) and assign (n, may be NULL). `iters` Lloyd iterations
 * (stops early when nothing moves). An empty cluster is re-seeded at the
 * point farthest from its centre. Returns -1 on bad sizes or out of memory. */
int av_kmeans(const double *x, int n, int d, int k, int iters, av_rng *rng, double *centres,
              int *assign);

#endif
