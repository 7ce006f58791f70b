/* test_gmm: the prosody mixture recovers planted clusters when F0 is missing
 * for many points, marginalises missing dimensions exactly, and is
 * deterministic. */
#include "av_test.h"
#include "av_gmm.h"
#include "av_rng.h"

#include <math.h>

enum { C = 3, D = 3, N = 3000 };

static const double true_mean[C][D] = {{4.6, 55, -1.8}, {5.0, 65, -1.2}, {4.8, 70, -2.4}};
static const double true_sd[C][D] = {{0.05, 2, 0.2}, {0.06, 2.5, 0.15}, {0.05, 2, 0.2}};
static const double true_w[C] = {0.5, 0.3, 0.2};
static const double voiced[C] = {0.9, 0.2, 0.6}; /* missingness depends on the cluster */

static void make_data(double *x, int *z)
{
    av_rng r;
    av_rng_seed(&r, 5);
    for (int i = 0; i < N; i++) {
        double u = av_rng_uniform(&r);
        int k = u < true_w[0] ? 0 : (u < true_w[0] + true_w[1] ? 1 : 2);
        z[i] = k;
        for (int a = 0; a < D; a++)
            x[i * D + a] = true_mean[k][a] + true_sd[k][a] * av_rng_normal(&r);
        if (av_rng_uniform(&r) > voiced[k])
            x[i * D] = NAN;
    }
}

static void test_recovery(void)
{
    double *x = malloc(sizeof(double) * N * D);
    int *z = malloc(sizeof(int) * N);
    make_data(x, z);
    av_gmm_options opt = AV_GMM_OPTIONS_DEFAULT;
    opt.C = C;
    av_gmm g, g2;
    av_gmm_stats st;
    av_error err;
    int rc = av_gmm_train(&g, x, N, D, &opt, &st, &err);
    CHECK(rc == 0, "train: %s", err.msg);
    if (rc != 0)
        return;
    CHECK(st.converged, "EM converged (%d iterations)", st.iterations);
    /* Match components to planted clusters by intensity mean (well apart). */
    for (int k = 0; k < C; k++) {
        int best = 0;
        for (int j = 1; j < C; j++)
            if (fabs(g.mean[k * D + 1] - true_mean[j][1]) <
                fabs(g.mean[k * D + 1] - true_mean[best][1]))
                best = j;
        CHECK(fabs(g.weight[k] - true_w[best]) < 0.03, "weight %.3f, planted %.3f",
              g.weight[k], true_w[best]);
        for (int a = 0; a < D; a++)
            /* 0.25 sd is over 3 standard errors for the fewest (180) voiced points. */
            CHECK(fabs(g.mean[k * D + a] - true_mean[best][a]) < 0.25 * true_sd[best][a],
                  "component %d dim %d mean %.4f, planted %.4f", k, a, g.mean[k * D + a],
                  true_mean[best][a]);
        double sd0 = sqrt(g.cov[k * D * D]);
        CHECK(fabs(sd0 - true_sd[best][0]) < 0.25 * true_sd[best][0],
              "F0 sd %.4f, planted %.4f (missing values must not shrink it)", sd0,
              true_sd[best][0]);
    }
    /* Posteriors: rows sum to 1; classification accuracy high, voiced or not. */
    int ok = 0;
    double worst = 0;
    for (int i = 0; i < N; i++) {
        double phi[C], s = 0;
        av_gmm_posterior(&g, x + i * D, phi);
        int a = 0;
        for (int k = 0; k < C; k++) {
            s += phi[k];
            a = phi[k] > phi[a] ? k : a;
        }
        worst = fmax(worst, fabs(s - 1));
        int best = 0;
        for (int j = 1; j < C; j++)
            if (fabs(g.mean[a * D + 1] - true_mean[j][1]) <
                fabs(g.mean[a * D + 1] - true_mean[best][1]))
                best = j;
        ok += best == z[i];
    }
    CHECK(worst < 1e-12, "posteriors sum to 1 (off by %g)", worst);
    CHECK(ok > 0.95 * N, "cluster accuracy %.3f", (double)ok / N);
    /* Marginalising: with F0 missing, the posterior is the 2-D one. */
    double xm[D] = {NAN, 62, -1.5}, phi[C], lp[C];
    av_gmm_posterior(&g, xm, phi);
    for (int k = 0; k < C; k++) {
        double m1 = g.mean[k * D + 1], m2 = g.mean[k * D + 2];
        double s11 = g.cov[k * D * D + 4], s12 = g.cov[k * D * D + 5],
               s22 = g.cov[k * D * D + 8];
        double det = s11 * s22 - s12 * s12, d1 = xm[1] - m1, d2 = xm[2] - m2;
        double q = (s22 * d1 * d1 - 2 * s12 * d1 * d2 + s11 * d2 * d2) / det;
        lp[k] = log(g.weight[k]) - log(2 * M_PI) - 0.5 * log(det) - 0.5 * q;
    }
    double m = fmax(lp[0], fmax(lp[1], lp[2])), s = 0;
    for (int k = 0; k < C; k++)
        s += exp(lp[k] - m);
    for (int k = 0; k < C; k++)
        CHECK(fabs(phi[k] - exp(lp[k] - m) / s) < 1e-12, "marginal posterior %d: %.15g vs "
              "%.15g", k, phi[k], exp(lp[k] - m) / s);
    /* No dimension observed: the prior. */
    double none[D] = {NAN, NAN, NAN};
    av_gmm_posterior(&g, none, phi);
    CHECK(fabs(phi[1] - g.weight[1]) < 1e-12, "all missing: phi = weights");
    /* Deterministic. */
    rc = av_gmm_train(&g2, x, N, D, &opt, NULL, &err);
    CHECK(rc == 0 && memcmp(g.mean, g2.mean, sizeof(double) * C * D) == 0,
          "same seed, same mixture");
    av_gmm_free(&g2);
    av_gmm_free(&g);
    free(x);
    free(z);
}

static void test_errors(void)
{
    double x[2 * D] = {1, 2, 3, NAN, NAN, NAN};
    av_gmm_options opt = AV_GMM_OPTIONS_DEFAULT;
    opt.C = 2;
    av_gmm g;
    av_error err;
    CHECK(av_gmm_train(&g, x, 2, D, &opt, NULL, &err) != 0, "1 usable point for 2 clusters");
    CHECK_ERR(err.msg, "1 usable points for 2 components");
    x[1] = INFINITY;
    CHECK(av_gmm_train(&g, x, 2, D, &opt, NULL, &err) != 0, "infinite input fails");
    CHECK_ERR(err.msg, "infinite");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_recovery), AV_CASE(test_errors)};
    return AV_TEST_RUN(argc, argv, cases);
}
