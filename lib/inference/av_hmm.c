/* av_hmm: Gaussian HMM on the kinematic parameters, trained by EM (see av_hmm.h). */
#include "av_hmm.h"
#include "av_chain.h"
#include "av_kmeans.h"
#include "av_rng.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Allocation ==== */

int av_hmm_alloc(av_hmm *h, int K, int D, av_error *err)
{
    memset(h, 0, sizeof *h);
    if (K < 1 || D < 1 || D > AV_HMM_MAXD)
        return av_error_set(err, "HMM: %d states of dimension %d (need K >= 1, 1 <= D <= %d)",
                            K, D, AV_HMM_MAXD);
    h->K = K;
    h->D = D;
    h->pi = calloc((size_t)K, sizeof *h->pi);
    h->A = calloc((size_t)K * K, sizeof *h->A);
    h->mean = calloc((size_t)K * D, sizeof *h->mean);
    h->cov = calloc((size_t)K * D * D, sizeof *h->cov);
    h->g = calloc((size_t)K, sizeof *h->g);
    if (!h->pi || !h->A || !h->mean || !h->cov || !h->g) {
        av_hmm_free(h);
        return av_error_set(err, "HMM: out of memory for %d states", K);
    }
    return 0;
}

void av_hmm_free(av_hmm *h)
{
    free(h->pi);
    free(h->A);
    free(h->mean);
    free(h->cov);
    free(h->g);
    memset(h, 0, sizeof *h);
}

int av_hmm_prepare(av_hmm *h, av_error *err)
{
    for (int i = 0; i < h->K; i++)
        if (av_gauss_prepare(&h->g[i], h->D, h->mean + (size_t)i * h->D,
                             h->cov + (size_t)i * h->D * h->D) != 0)
            return av_error_set(err, "HMM: covariance of state %d is not positive definite",
                                i);
    return 0;
}

int av_hmm_copy(av_hmm *dst, const av_hmm *src, av_error *err)
{
    if (av_hmm_alloc(dst, src->K, src->D, err) != 0)
        return -1;
    size_t K = (size_t)src->K, D = (size_t)src->D;
    memcpy(dst->pi, src->pi, K * sizeof *dst->pi);
    memcpy(dst->A, src->A, K * K * sizeof *dst->A);
    memcpy(dst->mean, src->mean, K * D * sizeof *dst->mean);
    memcpy(dst->cov, src->cov, K * D * D * sizeof *dst->cov);
    memcpy(dst->g, src->g, K * sizeof *dst->g);
    return 0;
}

void av_hmm_emission_logpdf(const av_hmm *h, const double *y, double *out)
{
    for (int i = 0; i < h->K; i++)
        out[i] = av_gauss_logpdf(&h->g[i], y);
}

/* ==== Training data and work space ==== */

typedef struct hmm_data {
    int nseq, D, maxn;
    long N;
    const double *const *y;
    const int *n;
    double *pooled;      /* N × D, for k-means */
    double gmean[AV_HMM_MAXD], gcov[AV_HMM_MAXD * AV_HMM_MAXD];
    double ridge[AV_HMM_MAXD];
} hmm_data;

typedef struct hmm_work {
    av_chain ch;
    double *logb, *gamma;   /* maxn × K */
    double *occ, *sum, *sq; /* K, K × D, K × D × D */
    double *trans, *init;   /* K × K, K */
    int worst_seq, worst_t; /* the step the current model explains worst */
} hmm_work;

static int check_data(hmm_data *d, int K, av_error *err)
{
    d->N = 0;
    d->maxn = 0;
    for (int s = 0; s < d->nseq; s++) {
        if (d->n[s] < 1)
            return av_error_set(err, "HMM training: sequence %d is empty", s);
        for (long t = 0; t < (long)d->n[s] * d->D; t++)
            if (!isfinite(d->y[s][t]))
                return av_error_set(err, "HMM training: sequence %d step %ld has a "
                                    "non-finite value", s, t / d->D);
        d->N += d->n[s];
        if (d->n[s] > d->maxn)
            d->maxn = d->n[s];
    }
    if (d->N < K)
        return av_error_set(err, "HMM training: %ld steps for %d states; need at least one "
                            "step per state", d->N, K);
    return 0;
}

/* Pools the steps and computes the pooled mean, covariance and ridge. */
static int pool_data(hmm_data *d, double rel_ridge, av_error *err)
{
    int D = d->D;
    d->pooled = malloc((size_t)d->N * D * sizeof *d->pooled);
    if (!d->pooled)
        return av_error_set(err, "HMM training: out of memory for %ld steps", d->N);
    size_t off = 0;
    for (int s = 0; s < d->nseq; s++) {
        memcpy(d->pooled + off, d->y[s], (size_t)d->n[s] * D * sizeof *d->pooled);
        off += (size_t)d->n[s] * D;
    }
    memset(d->gmean, 0, sizeof d->gmean);
    memset(d->gcov, 0, sizeof d->gcov);
    for (long t = 0; t < d->N; t++)
        for (int a = 0; a < D; a++)
            d->gmean[a] += d->pooled[t * D + a] / d->N;
    for (long t = 0; t < d->N; t++)
        for (int a = 0; a < D; a++)
            for (int b = 0; b < D; b++)
                d->gcov[a * D + b] += (d->pooled[t * D + a] - d->gmean[a]) *
                                      (d->pooled[t * D + b] - d->gmean[b]) / d->N;
    for (int a = 0; a < D; a++) {
        double v = d->gcov[a * D + a];
        d->ridge[a] = rel_ridge * (v > 1e-12 ? v : 1.0);
        d->gcov[a * D + a] += d->ridge[a];
    }
    return 0;
}

static int work_init(hmm_work *w, int K, int D, int maxn, av_error *err)
{
    memset(w, 0, sizeof *w);
    if (av_chain_init(&w->ch, K, maxn, err) != 0)
        return -1;
    w->logb = malloc((size_t)maxn * K * sizeof *w->logb);
    w->gamma = malloc((size_t)maxn * K * sizeof *w->gamma);
    w->occ = malloc((size_t)K * sizeof *w->occ);
    w->sum = malloc((size_t)K * D * sizeof *w->sum);
    w->sq = malloc((size_t)K * D * D * sizeof *w->sq);
    w->trans = malloc((size_t)K * K * sizeof *w->trans);
    w->init = malloc((size_t)K * sizeof *w->init);
    if (!w->logb || !w->gamma || !w->occ || !w->sum || !w->sq || !w->trans || !w->init)
        return av_error_set(err, "HMM training: out of memory");
    return 0;
}

static void work_free(hmm_work *w)
{
    av_chain_free(&w->ch);
    free(w->logb);
    free(w->gamma);
    free(w->occ);
    free(w->sum);
    free(w->sq);
    free(w->trans);
    free(w->init);
}

/* ==== M-step ==== */

/* Row-normalises counts + prior into a stochastic vector. */
static void normalise_counts(const double *counts, int K, double prior, double *out)
{
    double s = 0;
    for (int j = 0; j < K; j++)
        s += counts[j] + prior;
    for (int j = 0; j < K; j++)
        out[j] = s > 0 ? (counts[j] + prior) / s : 1.0 / K;
}

/* Mean and covariance of state i from weighted moments; ridge added. */
static void gaussian_from_moments(const hmm_data *d, double occ, const double *sum,
                                  const double *sq, double *mean, double *cov)
{
    int D = d->D;
    for (int a = 0; a < D; a++)
        mean[a] = sum[a] / occ;
    for (int a = 0; a < D; a++)
        for (int b = 0; b < D; b++)
            cov[a * D + b] = sq[a * D + b] / occ - mean[a] * mean[b];
    for (int a = 0; a < D; a++)
        for (int b = 0; b < a; b++) /* exact symmetry for the Cholesky */
            cov[a * D + b] = cov[b * D + a] = 0.5 * (cov[a * D + b] + cov[b * D + a]);
    for (int a = 0; a < D; a++)
        cov[a * D + a] += d->ridge[a];
}

/* Puts state i at a given point with the pooled covariance. */
static void reseed_state(av_hmm *h, const hmm_data *d, int i, const double *at)
{
    size_t D = (size_t)d->D;
    memcpy(h->mean + i * D, at, D * sizeof *at);
    memcpy(h->cov + i * D * D, d->gcov, D * D * sizeof *d->gcov);
}

/* Returns the number of states re-seeded. */
static int m_step(av_hmm *h, const hmm_data *d, hmm_work *w, const av_hmm_options *opt,
                  av_rng *rng)
{
    int K = h->K, D = d->D, reseeded = 0;
    normalise_counts(w->init, K, opt->trans_prior, h->pi);
    for (int i = 0; i < K; i++)
        normalise_counts(w->trans + (size_t)i * K, K, opt->trans_prior, h->A + (size_t)i * K);
    for (int i = 0; i < K; i++) {
        double *mean = h->mean + (size_t)i * D, *cov = h->cov + (size_t)i * D * D;
        if (w->occ[i] < opt->min_occupancy || w->occ[i] <= 0) {
            const double *at = reseeded == 0
                ? d->y[w->worst_seq] + (size_t)w->worst_t * D
                : d->pooled + (size_t)av_rng_int(rng, (int)d->N) * D;
            reseed_state(h, d, i, at);
            reseeded++;
            continue;
        }
        gaussian_from_moments(d, w->occ[i], w->sum + (size_t)i * D,
                              w->sq + (size_t)i * D * D, mean, cov);
    }
    /* A numerically indefinite covariance (never with ridge > 0, in practice)
     * falls back to the pooled one rather than failing the fit. */
    for (int i = 0; i < K; i++)
        if (av_gauss_prepare(&h->g[i], D, h->mean + (size_t)i * D,
                             h->cov + (size_t)i * D * D) != 0) {
            reseed_state(h, d, i, h->mean + (size_t)i * D);
            av_gauss_prepare(&h->g[i], D, h->mean + (size_t)i * D, h->cov + (size_t)i * D * D);
        }
    return reseeded;
}

/* ==== E-step ==== */

/* Runs forward-backward on every sequence, accumulating the sufficient
 * statistics in w; returns the total log-likelihood. */
static double e_step(const av_hmm *h, const hmm_data *d, hmm_work *w)
{
    int K = h->K, D = d->D;
    memset(w->occ, 0, (size_t)K * sizeof *w->occ);
    memset(w->sum, 0, (size_t)K * D * sizeof *w->sum);
    memset(w->sq, 0, (size_t)K * D * D * sizeof *w->sq);
    memset(w->trans, 0, (size_t)K * K * sizeof *w->trans);
    memset(w->init, 0, (size_t)K * sizeof *w->init);
    double ll = 0, worst = DBL_MAX;
    w->worst_seq = w->worst_t = 0;
    for (int s = 0; s < d->nseq; s++) {
        const double *y = d->y[s];
        int n = d->n[s];
        for (int t = 0; t < n; t++) {
            double *lb = w->logb + (size_t)t * K, best = -DBL_MAX;
            av_hmm_emission_logpdf(h, y + (size_t)t * D, lb);
            for (int i = 0; i < K; i++)
                best = lb[i] > best ? lb[i] : best;
            if (best < worst) {
                worst = best;
                w->worst_seq = s;
                w->worst_t = t;
            }
        }
        ll += av_chain_posteriors(&w->ch, n, w->logb, h->A, h->pi, w->gamma, w->trans, NULL);
        for (int i = 0; i < K; i++)
            w->init[i] += w->gamma[i];
        for (int t = 0; t < n; t++) {
            const double *yt = y + (size_t)t * D;
            for (int i = 0; i < K; i++) {
                double g = w->gamma[(size_t)t * K + i];
                if (g < 1e-300)
                    continue;
                w->occ[i] += g;
                double *sm = w->sum + (size_t)i * D, *sq = w->sq + (size_t)i * D * D;
                for (int a = 0; a < D; a++) {
                    double ga = g * yt[a];
                    sm[a] += ga;
                    for (int b = a; b < D; b++)
                        sq[a * D + b] += ga * yt[b];
                }
            }
        }
    }
    for (int i = 0; i < K; i++) /* fill the lower triangle of the moments */
        for (int a = 0; a < D; a++)
            for (int b = 0; b < a; b++)
                w->sq[(size_t)i * D * D + a * D + b] = w->sq[(size_t)i * D * D + b * D + a];
    return ll;
}

/* ==== Initialisation and EM ==== */

/* k-means++ clusters → states: means, scatter + ridge, transition counts. */
static int init_from_kmeans(av_hmm *h, const hmm_data *d, hmm_work *w, av_rng *rng,
                            const av_hmm_options *opt)
{
    int K = h->K, D = d->D;
    int *assign = malloc((size_t)d->N * sizeof *assign);
    if (!assign || av_kmeans(d->pooled, (int)d->N, D, K, 20, rng, h->mean, assign) != 0) {
        free(assign);
        return -1;
    }
    memset(w->occ, 0, (size_t)K * sizeof *w->occ);
    memset(w->sum, 0, (size_t)K * D * sizeof *w->sum);
    memset(w->sq, 0, (size_t)K * D * D * sizeof *w->sq);
    memset(w->trans, 0, (size_t)K * K * sizeof *w->trans);
    memset(w->init, 0, (size_t)K * sizeof *w->init);
    long off = 0;
    for (int s = 0; s < d->nseq; s++) {
        w->init[assign[off]] += 1;
        for (int t = 0; t < d->n[s]; t++) {
            int c = assign[off + t];
            if (t > 0)
                w->trans[(size_t)assign[off + t - 1] * K + c] += 1;
            const double *yt = d->y[s] + (size_t)t * D;
            w->occ[c] += 1;
            for (int a = 0; a < D; a++) {
                w->sum[(size_t)c * D + a] += yt[a];
                for (int b = 0; b < D; b++)
                    w->sq[(size_t)c * D * D + a * D + b] += yt[a] * yt[b];
            }
        }
        off += d->n[s];
    }
    free(assign);
    w->worst_seq = 0;
    w->worst_t = 0;
    /* Clusters of one distinct point get the pooled covariance via re-seeding
     * only if empty; the ridge keeps the others positive definite. */
    av_hmm_options o = *opt;
    o.min_occupancy = 1;
    m_step(h, d, w, &o, rng);
    return 0;
}

typedef struct em_result {
    double ll;
    int iterations, converged;
} em_result;

static em_result run_em(av_hmm *h, const hmm_data *d, hmm_work *w, const av_hmm_options *opt,
                        av_rng *rng)
{
    em_result r = {-INFINITY, 0, 0};
    double prev = -INFINITY;
    for (int it = 0; it < opt->max_iter; it++) {
        double ll = e_step(h, d, w);
        r.ll = ll;
        r.iterations = it + 1;
        if (isfinite(prev) && (ll - prev) / d->N < opt->tol) {
            r.converged = 1;
            break;
        }
        prev = m_step(h, d, w, opt, rng) ? -INFINITY : ll;
    }
    if (!r.converged) /* the loop ended on an M-step: score what we return */
        r.ll = e_step(h, d, w);
    return r;
}

int av_hmm_train(av_hmm *h, int nseq, const double *const *y, const int *n, int D,
                 const av_hmm_options *opt, av_hmm_stats *stats, av_error *err)
{
    memset(h, 0, sizeof *h);
    if (nseq < 1)
        return av_error_set(err, "HMM training: no sequences");
    if (opt->restarts < 1 || opt->max_iter < 1 || !(opt->ridge > 0) || opt->trans_prior < 0)
        return av_error_set(err, "HMM training: need restarts >= 1, max_iter >= 1, ridge > 0 "
                            "and trans_prior >= 0 (got %d, %d, %g, %g)", opt->restarts,
                            opt->max_iter, opt->ridge, opt->trans_prior);
    hmm_data d = {.nseq = nseq, .D = D, .y = y, .n = n};
    hmm_work w;
    av_hmm cand;
    memset(&w, 0, sizeof w);
    memset(&cand, 0, sizeof cand);
    if (D < 1 || D > AV_HMM_MAXD)
        return av_error_set(err, "HMM training: dimension %d outside 1..%d", D, AV_HMM_MAXD);
    if (check_data(&d, opt->K, err) != 0)
        return -1;
    int rc = -1;
    if (pool_data(&d, opt->ridge, err) != 0 || work_init(&w, opt->K, D, d.maxn, err) != 0 ||
        av_hmm_alloc(&cand, opt->K, D, err) != 0)
        goto done;
    double best = -INFINITY;
    for (int r = 0; r < opt->restarts; r++) {
        av_rng rng;
        av_rng_seed(&rng, opt->seed + (uint64_t)r);
        if (init_from_kmeans(&cand, &d, &w, &rng, opt) != 0) {
            av_error_set(err, "HMM training: out of memory in k-means");
            goto done;
        }
        em_result er = run_em(&cand, &d, &w, opt, &rng);
        if (er.ll > best || h->K == 0) {
            best = er.ll;
            av_hmm_free(h);
            if (av_hmm_copy(h, &cand, err) != 0)
                goto done;
            if (stats) {
                stats->loglik = er.ll / d.N;
                stats->iterations = er.iterations;
                stats->best_restart = r;
                stats->converged = er.converged;
            }
        }
    }
    rc = 0;
done:
    if (rc != 0)
        av_hmm_free(h);
    av_hmm_free(&cand);
    work_free(&w);
    free(d.pooled);
    return rc;
}

/* ==== Inference ==== */

int av_hmm_posteriors(const av_hmm *h, const double *y, int n, double *gamma, double *xi_sum,
                      double *xi, double *loglik, av_error *err)
{
    if (n < 1)
        return av_error_set(err, "HMM posteriors: empty sequence");
    av_chain ch;
    if (av_chain_init(&ch, h->K, n, err) != 0)
        return -1;
    double *logb = malloc((size_t)n * h->K * sizeof *logb);
    if (!logb) {
        av_chain_free(&ch);
        return av_error_set(err, "HMM posteriors: out of memory for %d steps", n);
    }
    for (int t = 0; t < n; t++)
        av_hmm_emission_logpdf(h, y + (size_t)t * h->D, logb + (size_t)t * h->K);
    if (xi_sum)
        memset(xi_sum, 0, (size_t)h->K * h->K * sizeof *xi_sum);
    double ll = av_chain_posteriors(&ch, n, logb, h->A, h->pi, gamma, xi_sum, xi);
    free(logb);
    av_chain_free(&ch);
    if (loglik)
        *loglik = ll;
    if (!isfinite(ll))
        return av_error_set(err, "HMM posteriors: the sequence has zero likelihood");
    return 0;
}

double av_hmm_mixture_loglik(const av_hmm *h, const double *w, const double *y, int n)
{
    double total = 0, v[64];
    double *buf = h->K <= 64 ? v : malloc((size_t)h->K * sizeof *buf);
    if (!buf)
        return NAN;
    for (int t = 0; t < n; t++) {
        const double *wt = w + (size_t)t * h->K;
        for (int i = 0; i < h->K; i++)
            buf[i] = (wt[i] > 0 ? log(wt[i]) : -INFINITY) +
                     av_gauss_logpdf(&h->g[i], y + (size_t)t * h->D);
        total += av_logsumexp(buf, h->K);
    }
    if (buf != v)
        free(buf);
    return total;
}
