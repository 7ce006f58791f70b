/* av_lbfgs: limited-memory BFGS for smooth unconstrained minimisation.
 *
 * The remapped CRF is trained by maximising a concave log-likelihood over a
 * few thousand weights (lib/README.md, "Inference layer"). This is the standard
 * algorithm (Nocedal & Wright, Numerical Optimization, 2nd ed., Alg. 7.4 and
 * 7.5): the two-loop recursion over the last m (s, y) pairs with the initial
 * scaling γ = sᵀy / yᵀy, and a line search satisfying the strong Wolfe
 * conditions (c1 = 1e-4, c2 = 0.9; bracketing and zoom with safeguarded cubic
 * interpolation, Alg. 3.5 and 3.6), which keeps every curvature pair positive.
 * The objective returns f(x) and fills its gradient; +inf or NaN means "out
 * of the domain" and makes the line search step back.
 */
#ifndef AV_LBFGS_H
#define AV_LBFGS_H

#include "av_error.h"

/* Returns f(x) and writes ∇f(x) into grad (n values). */
typedef double (*av_lbfgs_fn)(void *ud, const double *x, double *grad);

typedef struct av_lbfgs_options {
    int m;             /* stored pairs, typically 5..20 */
    int max_iter;
    double gtol;       /* stop when ‖g‖ <= gtol · max(1, ‖x‖) */
    double ftol;       /* stop when the relative decrease of f is below it */
    int max_linesearch;/* function evaluations per line search */
} av_lbfgs_options;

#define AV_LBFGS_OPTIONS_DEFAULT {8, 500, 1e-6, 1e-10, 30}

enum {
    AV_LBFGS_GTOL,        /* gradient small: converged */
    AV_LBFGS_FTOL,        /* no more progress in f: converged */
    AV_LBFGS_MAXITER,     /* iteration budget spent */
    AV_LBFGS_LINESEARCH,  /* no acceptable step along the search direction */
};

typedef struct av_lbfgs_result {
    double f, gnorm;
    int iterations, evaluations;
    int status;           /* one of the AV_LBFGS_* above */
} av_lbfgs_result;

/* "converged (gradient)", "converged (objective)", ... */
const char *av_lbfgs_status_name(int status);

/* Minimises fn from x (n values, overwritten with the result). Fails (-1)
 * only on bad options, out of memory, or a non-finite f at the start point;
 * running out of iterations or a failed line search are reported in res. */
int av_lbfgs_minimize(int n, double *x, av_lbfgs_fn fn, void *ud,
                      const av_lbfgs_options *opt, av_lbfgs_result *res, av_error *err);

#endif
