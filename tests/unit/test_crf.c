/* test_crf: the remapped CRF. Its gradient against finite differences; the
 * online filter against the forward pass of forward-backward; and on a
 * planted corpus, that it infers the kinematic HMM's states from prosody far
 * above chance, that a window helps when prosody leads the motion, and that
 * it explains held-out kinematics better than the prosody-blind baseline. */
#include "av_test.h"
#include "synth_corpus.h"
#include "av_crf.h"
#include "av_gmm.h"
#include "av_hmm.h"
#include "av_remap.h"

#include <math.h>

/* ==== Gradient ==== */

static void random_rows(av_rng *r, double *p, int n, int k)
{
    for (int t = 0; t < n; t++) {
        double s = 0;
        for (int i = 0; i < k; i++)
            s += p[t * k + i] = av_rng_uniform(r) + 0.01;
        for (int i = 0; i < k; i++)
            p[t * k + i] /= s;
    }
}

static void test_gradient(void)
{
    enum { K = 3, C = 2, W = 2, N1 = 7, N2 = 5 };
    av_rng r;
    av_rng_seed(&r, 3);
    double phi1[N1 * C], phi2[N2 * C], g1[N1 * K], g2[N2 * K], xi1[K * K], xi2[K * K];
    random_rows(&r, phi1, N1, C);
    random_rows(&r, phi2, N2, C);
    random_rows(&r, g1, N1, K);
    random_rows(&r, g2, N2, K);
    random_rows(&r, xi1, 1, K * K);
    random_rows(&r, xi2, 1, K * K);
    for (int i = 0; i < K * K; i++) {
        xi1[i] *= N1 - 1;
        xi2[i] *= N2 - 1;
    }
    av_crf_seq seqs[2] = {{N1, phi1, g1, xi1}, {N2, phi2, g2, xi2}};
    av_crf_problem *p;
    av_error err;
    CHECK(av_crf_problem_new(&p, K, C, W, seqs, 2, 0.01, &err) == 0, "%s", err.msg);
    int nt = K * K + K * W * C;
    double theta[K * K + K * W * C], grad[K * K + K * W * C], g2v[K * K + K * W * C];
    for (int i = 0; i < nt; i++)
        theta[i] = 0.7 * av_rng_normal(&r);
    av_crf_problem_eval(p, theta, grad);
    double worst = 0;
    for (int i = 0; i < nt; i++) {
        double h = 1e-5, save = theta[i];
        theta[i] = save + h;
        double fp = av_crf_problem_eval(p, theta, g2v);
        theta[i] = save - h;
        double fm = av_crf_problem_eval(p, theta, g2v);
        theta[i] = save;
        double num = (fp - fm) / (2 * h);
        worst = fmax(worst, fabs(num - grad[i]) / fmax(1e-3, fabs(num)));
    }
    CHECK(worst < 1e-6, "gradient vs central differences: worst relative error %g", worst);
    printf("CRF gradient check: %d weights, worst relative error %.2g\n", nt, worst);
    av_crf_problem_free(p);
}

/* ==== Online filter ==== */

static void test_filter_equals_forward(void)
{
    enum { K = 5, C = 3, W = 3, N = 60 };
    av_rng r;
    av_rng_seed(&r, 9);
    av_crf crf;
    av_error err;
    CHECK(av_crf_alloc(&crf, K, C, W, &err) == 0, "%s", err.msg);
    for (int i = 0; i < crf.ntheta; i++)
        crf.theta[i] = 2 * av_rng_normal(&r);
    double phi[N * C], alpha[N * K], gamma[N * K], logz;
    random_rows(&r, phi, N, C);
    CHECK(av_crf_posteriors(&crf, phi, N, alpha, gamma, &logz, &err) == 0, "%s", err.msg);
    av_crf_filter f;
    CHECK(av_crf_filter_init(&f, &crf, &err) == 0, "%s", err.msg);
    double worst = 0;
    for (int rep = 0; rep < 2; rep++) { /* twice: reset must restore the start */
        for (int t = 0; t < N; t++) {
            const double *a = av_crf_filter_push(&f, phi + t * C);
            for (int i = 0; i < K; i++)
                worst = fmax(worst, fabs(a[i] - alpha[t * K + i]));
        }
        av_crf_filter_reset(&f);
    }
    CHECK(worst < 1e-12, "online filter differs from the forward pass by %g", worst);
    /* The last forward step is also the last smoothed one. */
    double d = 0;
    for (int i = 0; i < K; i++)
        d = fmax(d, fabs(gamma[(N - 1) * K + i] - alpha[(N - 1) * K + i]));
    CHECK(d < 1e-12, "gamma_T = alpha_T (off by %g)", d);
    double T[K * K];
    av_crf_transition(&crf, T);
    for (int i = 0; i < K; i++) {
        double s = 0;
        for (int j = 0; j < K; j++)
            s += T[i * K + j];
        CHECK(fabs(s - 1) < 1e-12, "row %d of T sums to %.15g", i, s);
    }
    CHECK(T[0] / T[1] - exp(crf.lambda[0] - crf.lambda[1]) < 1e-9, "T is the softmax of λ");
    av_crf_filter_free(&f);
    av_crf_free(&crf);
}

/* ==== Planted structure ==== */

enum { PK = 4, PC = 8, PN = 1500, PSEQ = 2 };

typedef struct planted {
    synth_model m;
    synth_corpus train[PSEQ], test;
    av_hmm hmm;
    av_gmm gmm;
    double *phi[PSEQ], *gamma[PSEQ], xi[PSEQ][PK * PK];
    double *test_phi;
    av_crf_seq seqs[PSEQ];
    int map[PK];          /* HMM state → planted state */
} planted;

static double *phis(const av_gmm *g, const double *x, int n)
{
    double *phi = malloc((size_t)n * g->C * sizeof *phi);
    for (int t = 0; t < n; t++)
        av_gmm_posterior(g, x + t * 3, phi + t * g->C);
    return phi;
}

static int planted_init(planted *P, int lag)
{
    av_error err;
    synth_model_init(&P->m, PK, 21, 2.0);
    const double *ys[PSEQ];
    int ns[PSEQ];
    double *xs = malloc(sizeof(double) * PSEQ * PN * 3);
    for (int s = 0; s < PSEQ; s++) {
        synth_generate(&P->m, PN, lag, 300 + s, &P->train[s]);
        ys[s] = P->train[s].y;
        ns[s] = PN;
        memcpy(xs + s * PN * 3, P->train[s].x, sizeof(double) * PN * 3);
    }
    synth_generate(&P->m, PN, lag, 777, &P->test);
    av_hmm_options ho = AV_HMM_OPTIONS_DEFAULT;
    ho.K = PK;
    av_gmm_options go = AV_GMM_OPTIONS_DEFAULT;
    go.C = PC;
    if (av_hmm_train(&P->hmm, PSEQ, ys, ns, 6, &ho, NULL, &err) != 0 ||
        av_gmm_train(&P->gmm, xs, PSEQ * PN, 3, &go, NULL, &err) != 0) {
        CHECK(0, "training: %s", err.msg);
        free(xs);
        return -1;
    }
    free(xs);
    for (int s = 0; s < PSEQ; s++) {
        P->phi[s] = phis(&P->gmm, P->train[s].x, PN);
        P->gamma[s] = malloc(sizeof(double) * PN * PK);
        av_hmm_posteriors(&P->hmm, P->train[s].y, PN, P->gamma[s], P->xi[s], NULL, NULL, &err);
        P->seqs[s] = (av_crf_seq){PN, P->phi[s], P->gamma[s], P->xi[s]};
    }
    double acc = synth_accuracy(P->gamma[0], P->train[0].q, PN, PK, P->map);
    CHECK(acc > 0.95, "HMM recovers the planted states (%.3f)", acc);
    P->test_phi = phis(&P->gmm, P->test.x, PN);
    return 0;
}

static void planted_free(planted *P)
{
    for (int s = 0; s < PSEQ; s++) {
        synth_free(&P->train[s]);
        free(P->phi[s]);
        free(P->gamma[s]);
    }
    synth_free(&P->test);
    free(P->test_phi);
    av_hmm_free(&P->hmm);
    av_gmm_free(&P->gmm);
}

/* Trains a CRF with window W; returns the filtered (online) accuracy on the
 * test sequence and, optionally, the smoothed one and the held-out
 * log-likelihood per step of Y. */
static double crf_accuracy(planted *P, int W, double *smoothed, double *ll)
{
    av_crf crf;
    av_crf_stats st;
    av_error err;
    av_crf_options opt = AV_CRF_OPTIONS_DEFAULT;
    if (av_crf_train(&crf, PK, PC, W, P->seqs, PSEQ, &opt, &st, &err) != 0) {
        CHECK(0, "CRF training: %s", err.msg);
        return 0;
    }
    CHECK(st.opt.status == AV_LBFGS_GTOL || st.opt.status == AV_LBFGS_FTOL,
          "W=%d: L-BFGS %s after %d iterations", W, av_lbfgs_status_name(st.opt.status),
          st.opt.iterations);
    double *alpha = malloc(sizeof(double) * PN * PK), *gamma = malloc(sizeof(double) * PN * PK);
    av_crf_posteriors(&crf, P->test_phi, PN, alpha, gamma, NULL, &err);
    double acc = synth_accuracy_map(alpha, P->test.q, PN, PK, P->map);
    if (smoothed)
        *smoothed = synth_accuracy_map(gamma, P->test.q, PN, PK, P->map);
    if (ll)
        *ll = av_hmm_mixture_loglik(&P->hmm, alpha, P->test.y, PN) / PN;
    printf("CRF W=%d: %d L-BFGS iterations, E[log P(Q|X)]/step %.3f, filtered accuracy "
           "%.3f\n", W, st.opt.iterations, st.expected_ll, acc);
    free(alpha);
    free(gamma);
    av_crf_free(&crf);
    return acc;
}

static void test_planted(void)
{
    planted P;
    memset(&P, 0, sizeof P);
    if (planted_init(&P, 0) != 0)
        return;
    double smoothed, ll_crf, ll_blind;
    double acc = crf_accuracy(&P, 1, &smoothed, &ll_crf);
    CHECK(acc > 0.8, "CRF infers the states from prosody online: accuracy %.3f (chance "
          "~0.25)", acc);
    CHECK(smoothed > 0.85, "smoothed accuracy %.3f", smoothed);
    double blind = crf_accuracy(&P, 0, NULL, &ll_blind);
    CHECK(blind < 0.5, "prosody-blind accuracy %.3f stays near chance", blind);
    CHECK(ll_crf > ll_blind + 0.5, "held-out loglik/step: CRF %.3f, prosody-blind %.3f",
          ll_crf, ll_blind);
    /* The remapped HMM runs on the same clusters and also beats the blind one. */
    av_remap rm;
    av_error err;
    CHECK(av_remap_fit(&rm, PK, PC, 3, P.seqs, PSEQ, P.gmm.weight, 0.01, &err) == 0, "%s",
          err.msg);
    double *alpha = malloc(sizeof(double) * PN * PK);
    for (int W = 1; W <= 3; W++) {
        CHECK(av_remap_filter(&rm, W, &P.hmm, P.test_phi, PN, alpha, &err) == 0, "%s",
              err.msg);
        double ll = av_hmm_mixture_loglik(&P.hmm, alpha, P.test.y, PN) / PN;
        double a = synth_accuracy_map(alpha, P.test.q, PN, PK, P.map);
        printf("remapped HMM W=%d: loglik/step %.3f, accuracy %.3f\n", W, ll, a);
        CHECK(isfinite(ll) && (W > 1 || ll > ll_blind), "remapped HMM W=%d loglik %.3f", W,
              ll);
    }
    CHECK(av_remap_filter(&rm, 4, &P.hmm, P.test_phi, PN, alpha, &err) != 0,
          "window beyond the fitted table fails");
    CHECK_ERR(err.msg, "window 4 outside 1..3");
    free(alpha);
    av_remap_free(&rm);
    planted_free(&P);
}

static void test_lagged_prosody(void)
{
    planted P;
    memset(&P, 0, sizeof P);
    if (planted_init(&P, 2) != 0)
        return;
    double a1 = crf_accuracy(&P, 1, NULL, NULL);
    double a3 = crf_accuracy(&P, 3, NULL, NULL);
    CHECK(a3 > a1 + 0.05, "prosody leading by 2 steps: W=3 accuracy %.3f beats W=1 %.3f", a3,
          a1);
    planted_free(&P);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_gradient),
                                         AV_CASE(test_filter_equals_forward),
                                         AV_CASE(test_planted), AV_CASE(test_lagged_prosody)};
    return AV_TEST_RUN(argc, argv, cases);
}
