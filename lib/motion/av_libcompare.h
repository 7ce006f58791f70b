/* av_libcompare: how well one motion library covers another's parameters.
 *
 * A generated library is only useful to a model trained on real motion if its
 * segments span the kinematic parameters the model will ask for (issue 7).
 * This compares the raw (log-scale, not normalised) parameters of the
 * segments of two libraries, one parameter at a time: what fraction of the
 * reference's segments fall within the candidate's 5th-95th percentile range
 * (coverage), and the overlap coefficient of their histograms (the shared
 * probability mass, on AV_COMPARE_BINS common bins: 1 = the same
 * distribution, 0 = disjoint).
 */
#ifndef AV_LIBCOMPARE_H
#define AV_LIBCOMPARE_H

#include "av_library.h"

#define AV_COMPARE_BINS 20

typedef struct av_param_compare {
    double coverage;            /* of the reference by the candidate's p5..p95 */
    double overlap;             /* histogram overlap coefficient, 0..1 */
    double cand_p05, cand_p95;  /* the candidate's range */
    double ref_p05, ref_p95;
    double cand_mean, ref_mean;
} av_param_compare;

/* Compares parameter p of `cand` against `ref` for every p. Both libraries
 * need at least one segment. */
void av_library_compare(const av_library *cand, const av_library *ref,
                        av_param_compare out[AV_NPARAMS]);

/* The same on plain arrays of values (n_c, n_r > 0). */
void av_values_compare(const double *cand, int nc, const double *ref, int nr,
                       av_param_compare *out);

#endif
