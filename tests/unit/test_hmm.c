/* test_hmm: the kinematic HMM recovers a planted hidden chain, its
 * posteriors are consistent, training is deterministic, and the chain
 * recursion matches brute-force enumeration. */
#include "av_test.h"
#include "synth_corpus.h"
#include "av_chain.h"
#include "av_hmm.h"

#include <math.h>

/* ==== Chain forward-backward against enumeration ==== */

static void test_chain_bruteforce(void)
{
    enum { K = 3, N = 4 };
    av_rng r;
    av_rng_seed(&r, 7);
    double logpsi[N * K], M[K * K], init[K];
    for (int i = 0; i < N * K; i++)
        logpsi[i] = 3 * av_rng_normal(&r);
    for (int i = 0; i < K * K; i++)
        M[i] = 0.1 + av_rng_uniform(&r);
    for (int i = 0; i < K; i++)
        init[i] = 0.2 + av_rng_uniform(&r);
    /* Enumerate all K^N paths. */
    double Z = 0, gam[N * K] = {0}, pair[K * K] = {0};
    for (int code = 0; code < 81; code++) {
        int q[N], c = code;
        for (int t = 0; t < N; t++, c /= K)
            q[t] = c % K;
        double w = init[q[0]] * exp(logpsi[q[0]]);
        for (int t = 1; t < N; t++)
            w *= M[q[t - 1] * K + q[t]] * exp(logpsi[t * K + q[t]]);
        Z += w;
        for (int t = 0; t < N; t++)
            gam[t * K + q[t]] += w;
        for (int t = 1; t < N; t++)
            pair[q[t - 1] * K + q[t]] += w;
    }
    av_chain ch;
    av_error err;
    CHECK(av_chain_init(&ch, K, N, &err) == 0, "%s", err.msg);
    double g[N * K], ps[K * K] = {0}, xi[(N - 1) * K * K];
    double lz = av_chain_posteriors(&ch, N, logpsi, M, init, g, ps, xi);
    CHECK(fabs(lz - log(Z)) < 1e-12, "log Z %.15g, enumeration %.15g", lz, log(Z));
    double maxd = 0, maxp = 0, maxx = 0;
    for (int i = 0; i < N * K; i++)
        maxd = fmax(maxd, fabs(g[i] - gam[i] / Z));
    for (int i = 0; i < K * K; i++) {
        maxp = fmax(maxp, fabs(ps[i] - pair[i] / Z));
        double s = 0;
        for (int t = 0; t < N - 1; t++)
            s += xi[t * K * K + i];
        maxx = fmax(maxx, fabs(s - ps[i]));
    }
    CHECK(maxd < 1e-12, "posteriors differ from enumeration by %g", maxd);
    CHECK(maxp < 1e-12, "pairwise posteriors differ from enumeration by %g", maxp);
    CHECK(maxx < 1e-12, "per-step xi does not sum to the pairwise sum (%g)", maxx);
    /* Large scores must not overflow: shift every log ψ by +800. */
    for (int i = 0; i < N * K; i++)
        logpsi[i] += 800;
    double lz2 = av_chain_forward(&ch, N, logpsi, M, init);
    CHECK(fabs(lz2 - (log(Z) + 800 * N)) < 1e-9, "shifted log Z %.12g", lz2);
    av_chain_free(&ch);
}

/* ==== Planted structure ==== */

static void test_recovery(void)
{
    enum { K = 4, NSEQ = 3, N = 900 };
    synth_model m;
    synth_model_init(&m, K, 11, 1.5);
    synth_corpus c[NSEQ];
    const double *ys[NSEQ];
    int ns[NSEQ];
    for (int s = 0; s < NSEQ; s++) {
        synth_generate(&m, N, 0, 100 + s, &c[s]);
        ys[s] = c[s].y;
        ns[s] = N;
    }
    av_hmm_options opt = AV_HMM_OPTIONS_DEFAULT;
    opt.K = K;
    opt.restarts = 3;
    av_hmm h, h2;
    av_hmm_stats st;
    av_error err;
    int rc = av_hmm_train(&h, NSEQ, ys, ns, 6, &opt, &st, &err);
    CHECK(rc == 0, "train: %s", err.msg);
    if (rc != 0)
        return;
    CHECK(st.converged, "EM converged (%d iterations)", st.iterations);
    double *gamma = malloc((size_t)N * K * sizeof *gamma);
    double xi_sum[K * K], ll;
    int map[K];
    /* Accuracy on a fresh sequence from the same chain. */
    synth_corpus fresh;
    synth_generate(&m, N, 0, 999, &fresh);
    rc = av_hmm_posteriors(&h, fresh.y, N, gamma, xi_sum, NULL, &ll, &err);
    CHECK(rc == 0, "posteriors: %s", err.msg);
    double acc = synth_accuracy(gamma, fresh.q, N, K, map);
    CHECK(acc > 0.95, "state recovery accuracy %.3f (need > 0.95)", acc);
    printf("HMM: %d iterations, loglik/step %.3f, held-out accuracy %.3f\n", st.iterations,
           st.loglik, acc);
    /* Posterior consistency: rows sum to 1; Σ_j ξ(i,j) = Σ_{t<n} γ_t(i). */
    double worst = 0;
    for (int t = 0; t < N; t++) {
        double s = 0;
        for (int i = 0; i < K; i++)
            s += gamma[t * K + i];
        worst = fmax(worst, fabs(s - 1));
    }
    CHECK(worst < 1e-10, "gamma rows sum to 1 (off by %g)", worst);
    worst = 0;
    for (int i = 0; i < K; i++) {
        double a = 0, b = 0;
        for (int j = 0; j < K; j++)
            a += xi_sum[i * K + j];
        for (int t = 0; t < N - 1; t++)
            b += gamma[t * K + i];
        worst = fmax(worst, fabs(a - b));
    }
    CHECK(worst < 1e-8, "xi marginals match gamma (off by %g)", worst);
    /* The planted stickiness shows in A's diagonal; learnt means near the planted ones. */
    for (int i = 0; i < K; i++) {
        CHECK(h.A[i * K + i] > 0.75, "A[%d][%d] = %.3f, planted %.2f", i, i, h.A[i * K + i],
              m.stay);
        double d = 0;
        for (int a = 0; a < 6; a++)
            d = fmax(d, fabs(h.mean[i * 6 + a] - m.ymean[map[i]][a]));
        CHECK(d < 0.35, "state %d mean within 0.35 of planted state %d (off by %.3f)", i,
              map[i], d);
    }
    /* A belief that knows the state explains y better than a uniform one. */
    double *unif = malloc((size_t)N * K * sizeof *unif);
    for (int i = 0; i < N * K; i++)
        unif[i] = 1.0 / K;
    double l_post = av_hmm_mixture_loglik(&h, gamma, fresh.y, N);
    double l_unif = av_hmm_mixture_loglik(&h, unif, fresh.y, N);
    CHECK(l_post > l_unif + N * 0.5, "mixture loglik with posteriors %.1f vs uniform %.1f",
          l_post, l_unif);
    /* Deterministic: same seed, same model. */
    rc = av_hmm_train(&h2, NSEQ, ys, ns, 6, &opt, NULL, &err);
    CHECK(rc == 0 && memcmp(h.mean, h2.mean, K * 6 * sizeof(double)) == 0 &&
              memcmp(h.A, h2.A, K * K * sizeof(double)) == 0,
          "two trainings with the same seed give the same model");
    av_hmm_free(&h2);
    /* One EM iteration explains the data worse than converged EM. */
    av_hmm_stats st1;
    opt.max_iter = 1;
    opt.restarts = 1;
    rc = av_hmm_train(&h2, NSEQ, ys, ns, 6, &opt, &st1, &err);
    CHECK(rc == 0 && st1.loglik < st.loglik, "1 iteration: loglik %.4f < %.4f", st1.loglik,
          st.loglik);
    av_hmm_free(&h2);
    free(unif);
    free(gamma);
    synth_free(&fresh);
    for (int s = 0; s < NSEQ; s++)
        synth_free(&c[s]);
    av_hmm_free(&h);
}

static void test_errors(void)
{
    double y[2 * 6] = {0};
    const double *ys[1] = {y};
    int n[1] = {2};
    av_hmm_options opt = AV_HMM_OPTIONS_DEFAULT;
    opt.K = 5;
    av_hmm h;
    av_error err;
    CHECK(av_hmm_train(&h, 1, ys, n, 6, &opt, NULL, &err) != 0, "2 steps for 5 states fails");
    CHECK_ERR(err.msg, "2 steps for 5 states");
    y[3] = NAN;
    opt.K = 1;
    CHECK(av_hmm_train(&h, 1, ys, n, 6, &opt, NULL, &err) != 0, "NaN input fails");
    CHECK_ERR(err.msg, "non-finite");
    /* Constant data: the ridge keeps the single state well defined. */
    y[3] = 0;
    CHECK(av_hmm_train(&h, 1, ys, n, 6, &opt, NULL, &err) == 0, "constant data: %s", err.msg);
    av_hmm_free(&h);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_chain_bruteforce), AV_CASE(test_recovery),
                                         AV_CASE(test_errors)};
    return AV_TEST_RUN(argc, argv, cases);
}
