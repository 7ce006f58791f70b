/* test_lbfgs: the minimiser on Rosenbrock's valley (2-D and extended 20-D),
 * on a quadratic with a known solution, and on a function with a domain. */
#include "av_test.h"
#include "av_lbfgs.h"

#include <math.h>

static int evals;

/* Extended Rosenbrock: Σ over pairs 100 (x2 - x1²)² + (1 - x1)²; minimum 0 at 1. */
static double rosenbrock(void *ud, const double *x, double *g)
{
    int n = *(int *)ud;
    double f = 0;
    evals++;
    for (int i = 0; i < n; i += 2) {
        double a = x[i + 1] - x[i] * x[i], b = 1 - x[i];
        f += 100 * a * a + b * b;
        g[i] = -400 * a * x[i] - 2 * b;
        g[i + 1] = 200 * a;
    }
    return f;
}

static void test_rosenbrock(int n)
{
    double x[20];
    for (int i = 0; i < n; i += 2) {
        x[i] = -1.2;
        x[i + 1] = 1;
    }
    av_lbfgs_options opt = AV_LBFGS_OPTIONS_DEFAULT;
    opt.gtol = 1e-9;
    av_lbfgs_result res;
    av_error err;
    evals = 0;
    int rc = av_lbfgs_minimize(n, x, rosenbrock, &n, &opt, &res, &err);
    CHECK(rc == 0, "minimize: %s", err.msg);
    double d = 0;
    for (int i = 0; i < n; i++)
        d = fmax(d, fabs(x[i] - 1));
    CHECK(d < 1e-5, "n=%d: distance to the minimum %g (%s)", n, d,
          av_lbfgs_status_name(res.status));
    CHECK(res.status == AV_LBFGS_GTOL || res.status == AV_LBFGS_FTOL, "n=%d converged: %s", n,
          av_lbfgs_status_name(res.status));
    CHECK(res.iterations < 200, "n=%d: %d iterations", n, res.iterations);
    CHECK(res.evaluations == evals, "evaluation count %d, counted %d", res.evaluations, evals);
    printf("rosenbrock n=%d: %d iterations, %d evaluations, f=%.3g, %s\n", n, res.iterations,
           res.evaluations, res.f, av_lbfgs_status_name(res.status));
}

/* f = ½ Σ a_i (x_i - i)², badly scaled (a from 1 to 1e4). */
static double quadratic(void *ud, const double *x, double *g)
{
    (void)ud;
    double f = 0;
    for (int i = 0; i < 10; i++) {
        double a = pow(10, 4.0 * i / 9), d = x[i] - i;
        f += 0.5 * a * d * d;
        g[i] = a * d;
    }
    return f;
}

static void test_quadratic(void)
{
    double x[10] = {0};
    av_lbfgs_options opt = AV_LBFGS_OPTIONS_DEFAULT;
    opt.gtol = 1e-10;
    opt.ftol = 0; /* stop on the gradient only */
    av_lbfgs_result res;
    av_error err;
    CHECK(av_lbfgs_minimize(10, x, quadratic, NULL, &opt, &res, &err) == 0, "%s", err.msg);
    double d = 0;
    for (int i = 0; i < 10; i++)
        d = fmax(d, fabs(x[i] - i));
    CHECK(d < 1e-6, "quadratic solution off by %g after %d iterations", d, res.iterations);
}

/* f = x - log x on x > 0 (inf outside): minimum at 1; a long first step
 * leaves the domain and the line search must come back. */
static double with_domain(void *ud, const double *x, double *g)
{
    (void)ud;
    if (x[0] <= 0) {
        g[0] = NAN;
        return INFINITY;
    }
    g[0] = 1 - 1 / x[0];
    return x[0] - log(x[0]);
}

static void test_domain(void)
{
    double x[1] = {20};
    av_lbfgs_options opt = AV_LBFGS_OPTIONS_DEFAULT;
    av_lbfgs_result res;
    av_error err;
    CHECK(av_lbfgs_minimize(1, x, with_domain, NULL, &opt, &res, &err) == 0, "%s", err.msg);
    CHECK(fabs(x[0] - 1) < 1e-5, "domain: x = %g", x[0]);
    x[0] = -1;
    CHECK(av_lbfgs_minimize(1, x, with_domain, NULL, &opt, &res, &err) != 0,
          "non-finite start fails");
    CHECK_ERR(err.msg, "not finite at the start");
}

static void rosenbrock_2(void) { test_rosenbrock(2); }
static void rosenbrock_20(void) { test_rosenbrock(20); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(rosenbrock_2), AV_CASE(rosenbrock_20),
                                         AV_CASE(test_quadratic), AV_CASE(test_domain)};
    return AV_TEST_RUN(argc, argv, cases);
}
