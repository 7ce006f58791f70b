/* av_crf: the remapped CRF, its training and its filters (see av_crf.h). */
#include "av_crf.h"
#include "av_chain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Allocation ==== */

int av_crf_alloc(av_crf *crf, int K, int C, int W, av_error *err)
{
    memset(crf, 0, sizeof *crf);
    if (K < 1 || C < 1 || W < 0)
        return av_error_set(err, "CRF: %d states, %d clusters, window %d (need K >= 1, "
                            "C >= 1, W >= 0)", K, C, W);
    crf->K = K;
    crf->C = C;
    crf->W = W;
    crf->ntheta = K * K + K * W * C;
    crf->theta = calloc((size_t)crf->ntheta, sizeof *crf->theta);
    if (!crf->theta) {
        memset(crf, 0, sizeof *crf);
        return av_error_set(err, "CRF: out of memory for %d weights", K * K + K * W * C);
    }
    crf->lambda = crf->theta;
    crf->mu = crf->theta + (size_t)K * K;
    return 0;
}

void av_crf_free(av_crf *crf)
{
    free(crf->theta);
    memset(crf, 0, sizeof *crf);
}

int av_crf_copy(av_crf *dst, const av_crf *src, av_error *err)
{
    if (av_crf_alloc(dst, src->K, src->C, src->W, err) != 0)
        return -1;
    memcpy(dst->theta, src->theta, (size_t)src->ntheta * sizeof *dst->theta);
    return 0;
}

/* ==== Scores and posteriors ==== */

/* s_t = Σ_o μ_{·,·,o} φ_{t-o} for weights laid out [i][o][k]. */
static void scores_raw(const double *mu, int K, int C, int W, const double *phi, int n,
                       double *score)
{
    for (int t = 0; t < n; t++) {
        double *s = score + (size_t)t * K;
        for (int i = 0; i < K; i++) {
            double acc = 0;
            for (int o = 0; o < W && o <= t; o++) {
                const double *m = mu + ((size_t)i * W + o) * C, *p = phi + (size_t)(t - o) * C;
                for (int k = 0; k < C; k++)
                    acc += m[k] * p[k];
            }
            s[i] = acc;
        }
    }
}

void av_crf_scores(const av_crf *crf, const double *phi, int n, double *score)
{
    scores_raw(crf->mu, crf->K, crf->C, crf->W, phi, n, score);
}

static void exp_lambda(const double *lambda, int K, double *E)
{
    for (int i = 0; i < K * K; i++)
        E[i] = exp(lambda[i]);
}

void av_crf_transition(const av_crf *crf, double *T)
{
    int K = crf->K;
    for (int i = 0; i < K; i++) {
        const double *l = crf->lambda + (size_t)i * K;
        double m = l[0], s = 0;
        for (int j = 1; j < K; j++)
            m = l[j] > m ? l[j] : m;
        for (int j = 0; j < K; j++)
            s += T[(size_t)i * K + j] = exp(l[j] - m);
        for (int j = 0; j < K; j++)
            T[(size_t)i * K + j] /= s;
    }
}

int av_crf_posteriors(const av_crf *crf, const double *phi, int n, double *alpha,
                      double *gamma, double *logz, av_error *err)
{
    if (n < 1)
        return av_error_set(err, "CRF posteriors: empty sequence");
    int K = crf->K;
    av_chain ch;
    if (av_chain_init(&ch, K, n, err) != 0)
        return -1;
    double *score = malloc((size_t)n * K * sizeof *score);
    double *E = malloc((size_t)K * K * sizeof *E);
    if (!score || !E) {
        free(score);
        free(E);
        av_chain_free(&ch);
        return av_error_set(err, "CRF posteriors: out of memory for %d steps", n);
    }
    av_crf_scores(crf, phi, n, score);
    exp_lambda(crf->lambda, K, E);
    double lz = gamma ? av_chain_posteriors(&ch, n, score, E, NULL, gamma, NULL, NULL)
                      : av_chain_forward(&ch, n, score, E, NULL);
    if (alpha)
        memcpy(alpha, ch.alpha, (size_t)n * K * sizeof *alpha);
    if (logz)
        *logz = lz;
    free(score);
    free(E);
    av_chain_free(&ch);
    return 0;
}

/* ==== Training objective ==== */

struct av_crf_problem {
    int K, C, W, ntheta, nseq, maxn;
    long N;
    const av_crf_seq *seqs;
    double rho;
    double *emp;     /* ntheta: Σ of the features' expectations under the HMM */
    double *E;       /* K × K */
    double *score, *gamma; /* maxn × K */
    av_chain ch;
};

void av_crf_add_obs_counts(const double *gamma, const double *phi, int n, int K, int C, int W,
                           double *acc)
{
    for (int t = 0; t < n; t++)
        for (int i = 0; i < K; i++) {
            double g = gamma[(size_t)t * K + i];
            for (int o = 0; o < W && o <= t; o++) {
                double *a = acc + ((size_t)i * W + o) * C;
                const double *p = phi + (size_t)(t - o) * C;
                for (int k = 0; k < C; k++)
                    a[k] += g * p[k];
            }
        }
}

void av_crf_problem_free(av_crf_problem *p)
{
    if (!p)
        return;
    free(p->emp);
    free(p->E);
    free(p->score);
    free(p->gamma);
    av_chain_free(&p->ch);
    free(p);
}

int av_crf_problem_new(av_crf_problem **out, int K, int C, int W, const av_crf_seq *seqs,
                       int nseq, double rho, av_error *err)
{
    *out = NULL;
    if (K < 1 || C < 1 || W < 0 || nseq < 1 || !(rho >= 0))
        return av_error_set(err, "CRF training: bad sizes (K=%d, C=%d, W=%d, %d sequences, "
                            "rho=%g)", K, C, W, nseq, rho);
    av_crf_problem *p = calloc(1, sizeof *p);
    if (!p)
        return av_error_set(err, "CRF training: out of memory");
    *p = (av_crf_problem){.K = K, .C = C, .W = W, .ntheta = K * K + K * W * C, .nseq = nseq,
                          .seqs = seqs, .rho = rho};
    for (int s = 0; s < nseq; s++) {
        if (seqs[s].n < 1) {
            av_crf_problem_free(p);
            return av_error_set(err, "CRF training: sequence %d is empty", s);
        }
        p->N += seqs[s].n;
        p->maxn = seqs[s].n > p->maxn ? seqs[s].n : p->maxn;
    }
    p->emp = calloc((size_t)p->ntheta, sizeof *p->emp);
    p->E = malloc((size_t)K * K * sizeof *p->E);
    p->score = malloc((size_t)p->maxn * K * sizeof *p->score);
    p->gamma = malloc((size_t)p->maxn * K * sizeof *p->gamma);
    if (!p->emp || !p->E || !p->score || !p->gamma ||
        av_chain_init(&p->ch, K, p->maxn, err) != 0) {
        av_crf_problem_free(p);
        return av_error_set(err, "CRF training: out of memory for %d steps", p->maxn);
    }
    for (int s = 0; s < nseq; s++) {
        for (int i = 0; i < K * K; i++)
            p->emp[i] += seqs[s].xi_sum[i];
        av_crf_add_obs_counts(seqs[s].gamma, seqs[s].phi, seqs[s].n, K, C, W,
                              p->emp + (size_t)K * K);
    }
    *out = p;
    return 0;
}

double av_crf_problem_eval(av_crf_problem *p, const double *theta, double *grad)
{
    int K = p->K;
    const double *lambda = theta, *mu = theta + (size_t)K * K;
    memset(grad, 0, (size_t)p->ntheta * sizeof *grad);
    exp_lambda(lambda, K, p->E);
    double f = 0;
    for (int s = 0; s < p->nseq; s++) {
        const av_crf_seq *q = &p->seqs[s];
        scores_raw(mu, K, p->C, p->W, q->phi, q->n, p->score);
        /* log Z and the CRF's own marginals: pairwise into grad's λ part. */
        f += av_chain_posteriors(&p->ch, q->n, p->score, p->E, NULL, p->gamma, grad, NULL);
        av_crf_add_obs_counts(p->gamma, q->phi, q->n, K, p->C, p->W, grad + (size_t)K * K);
    }
    double inv = 1.0 / p->N;
    f *= inv;
    for (int i = 0; i < p->ntheta; i++) {
        f += theta[i] * (p->rho * theta[i] - p->emp[i] * inv);
        grad[i] = (grad[i] - p->emp[i]) * inv + 2 * p->rho * theta[i];
    }
    return f;
}

static double lbfgs_cb(void *ud, const double *x, double *g)
{
    return av_crf_problem_eval(ud, x, g);
}

int av_crf_train(av_crf *crf, int K, int C, int W, const av_crf_seq *seqs, int nseq,
                 const av_crf_options *opt, av_crf_stats *stats, av_error *err)
{
    av_crf_problem *p;
    if (av_crf_problem_new(&p, K, C, W, seqs, nseq, opt->rho, err) != 0)
        return -1;
    if (av_crf_alloc(crf, K, C, W, err) != 0) {
        av_crf_problem_free(p);
        return -1;
    }
    av_lbfgs_result res;
    int rc = av_lbfgs_minimize(crf->ntheta, crf->theta, lbfgs_cb, p, &opt->lbfgs, &res, err);
    if (rc != 0) {
        av_error_prefix(err, "CRF training");
        av_crf_free(crf);
    } else if (stats) {
        double reg = 0;
        for (int i = 0; i < crf->ntheta; i++)
            reg += crf->theta[i] * crf->theta[i];
        stats->objective = res.f;
        stats->expected_ll = -(res.f - opt->rho * reg);
        stats->opt = res;
    }
    av_crf_problem_free(p);
    return rc;
}

/* ==== Online filter ==== */

int av_crf_filter_init(av_crf_filter *f, const av_crf *crf, av_error *err)
{
    memset(f, 0, sizeof *f);
    int K = crf->K, WC = crf->W * crf->C;
    f->K = K;
    f->C = crf->C;
    f->W = crf->W;
    f->mu = crf->mu;
    f->expl = malloc((size_t)K * K * sizeof *f->expl);
    f->window = calloc((size_t)(WC > 0 ? WC : 1), sizeof *f->window);
    f->alpha = malloc((size_t)K * sizeof *f->alpha);
    f->tmp = malloc((size_t)2 * K * sizeof *f->tmp);
    if (!f->expl || !f->window || !f->alpha || !f->tmp) {
        av_crf_filter_free(f);
        return av_error_set(err, "CRF filter: out of memory");
    }
    exp_lambda(crf->lambda, K, f->expl);
    av_crf_filter_reset(f);
    return 0;
}

void av_crf_filter_reset(av_crf_filter *f)
{
    f->t = 0;
    memset(f->window, 0, (size_t)f->W * f->C * sizeof *f->window);
    for (int j = 0; j < f->K; j++)
        f->alpha[j] = 1.0 / f->K;
}

const double *av_crf_filter_push(av_crf_filter *f, const double *phi)
{
    int K = f->K, C = f->C, WC = f->W * f->C;
    if (WC > 0) { /* slide the window: newest first */
        memmove(f->window + C, f->window, (size_t)(WC - C) * sizeof *f->window);
        memcpy(f->window, phi, (size_t)C * sizeof *phi);
    }
    double *s = f->tmp, m = -INFINITY;
    for (int j = 0; j < K; j++) {
        const double *mj = f->mu + (size_t)j * WC;
        double acc = 0;
        for (int k = 0; k < WC; k++)
            acc += mj[k] * f->window[k];
        s[j] = acc;
        m = acc > m ? acc : m;
    }
    for (int j = 0; j < K; j++)
        s[j] = exp(s[j] - m);
    double *a = f->alpha, c = 0;
    if (f->t == 0) {
        for (int j = 0; j < K; j++)
            c += a[j] = s[j];
    } else {
        double *next = f->tmp + K;
        memset(next, 0, (size_t)K * sizeof *next);
        for (int i = 0; i < K; i++) {
            double ai = a[i];
            const double *Ei = f->expl + (size_t)i * K;
            for (int j = 0; j < K; j++)
                next[j] += ai * Ei[j];
        }
        for (int j = 0; j < K; j++)
            c += a[j] = next[j] * s[j];
    }
    for (int j = 0; j < K; j++)
        a[j] /= c;
    f->t++;
    return a;
}

void av_crf_filter_free(av_crf_filter *f)
{
    free(f->expl);
    free(f->window);
    free(f->alpha);
    free(f->tmp);
    memset(f, 0, sizeof *f);
}
