/* av_linalg: the little dense linear algebra the inference layer needs.
 *
 * Every model here is a mixture of small full-covariance Gaussians (6-D
 * kinematic states, 3-D prosody clusters), so all we need is a Cholesky
 * factorisation, triangular solves and the Gaussian log-density built on
 * them, for matrices of at most AV_LINALG_MAXD rows, row-major. No BLAS: at
 * these sizes a plain loop is as fast and keeps the dependency list short.
 */
#ifndef AV_LINALG_H
#define AV_LINALG_H

#define AV_LINALG_MAXD 8

/* In-place lower Cholesky factor of a symmetric d×d matrix (the upper
 * triangle is zeroed). Returns -1 if it is not positive definite. */
int av_chol(double *a, int d);

/* log det of L·Lᵀ from its Cholesky factor L. */
double av_chol_logdet(const double *l, int d);

/* Solves L·x = b for lower-triangular L (x and b may alias). */
void av_solve_lower(const double *l, int d, const double *b, double *x);

/* Solves Lᵀ·x = b for lower-triangular L (x and b may alias). */
void av_solve_lower_t(const double *l, int d, const double *b, double *x);

/* A Gaussian ready for repeated evaluation: mean, Cholesky factor of the
 * covariance, and the log normalising constant. */
typedef struct av_gauss {
    int d;
    double mean[AV_LINALG_MAXD];
    double chol[AV_LINALG_MAXD * AV_LINALG_MAXD];
    double lognorm; /* -d/2·log 2π - 1/2·log det Σ */
} av_gauss;

/* Returns -1 if cov is not positive definite (or d is out of range). */
int av_gauss_prepare(av_gauss *g, int d, const double *mean, const double *cov);
double av_gauss_logpdf(const av_gauss *g, const double *x);

/* log Σ exp(v_i), safe for large and -inf entries. */
double av_logsumexp(const double *v, int n);

#endif
