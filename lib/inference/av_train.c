/* av_train: the two-stage training and the held-out evaluation (see av_train.h). */
#include "av_train.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int av_model_phi(const av_model *m, const double *x, int n, double *phi, av_error *err)
{
    for (int t = 0; t < n; t++) {
        const double *xt = x + (size_t)t * AV_NX;
        if (isinf(xt[0]) || isinf(xt[1]) || isinf(xt[2]))
            return av_error_set(err, "prosody step %d is infinite", t);
        av_gmm_posterior(&m->gmm, xt, phi + (size_t)t * m->C);
    }
    return 0;
}

/* ==== Training ==== */

/* Per-sequence intermediate results: φ, γ, Σξ. */
typedef struct train_work {
    int nseq;
    double **phi, **gamma, **xi;
    av_crf_seq *cs;
} train_work;

static void work_free(train_work *w)
{
    for (int s = 0; s < w->nseq; s++) {
        if (w->phi)
            free(w->phi[s]);
        if (w->gamma)
            free(w->gamma[s]);
        if (w->xi)
            free(w->xi[s]);
    }
    free(w->phi);
    free(w->gamma);
    free(w->xi);
    free(w->cs);
}

static int work_init(train_work *w, const av_train_seq *seqs, int nseq, int K, int C,
                     av_error *err)
{
    memset(w, 0, sizeof *w);
    w->nseq = nseq;
    w->phi = calloc((size_t)nseq, sizeof *w->phi);
    w->gamma = calloc((size_t)nseq, sizeof *w->gamma);
    w->xi = calloc((size_t)nseq, sizeof *w->xi);
    w->cs = calloc((size_t)nseq, sizeof *w->cs);
    if (!w->phi || !w->gamma || !w->xi || !w->cs)
        return av_error_set(err, "training: out of memory");
    for (int s = 0; s < nseq; s++) {
        size_t n = (size_t)seqs[s].n;
        w->phi[s] = malloc(n * C * sizeof **w->phi);
        w->gamma[s] = malloc(n * K * sizeof **w->gamma);
        w->xi[s] = malloc((size_t)K * K * sizeof **w->xi);
        if (!w->phi[s] || !w->gamma[s] || !w->xi[s])
            return av_error_set(err, "training: out of memory for sequence %d", s);
        w->cs[s] = (av_crf_seq){seqs[s].n, w->phi[s], w->gamma[s], w->xi[s]};
    }
    return 0;
}

static int fit_gmm(av_model *m, const av_train_seq *seqs, int nseq, long N,
                   const av_train_options *opt, av_error *err)
{
    double *x = malloc((size_t)N * AV_NX * sizeof *x);
    if (!x)
        return av_error_set(err, "training: out of memory for %ld steps", N);
    size_t off = 0;
    for (int s = 0; s < nseq; s++) {
        if (!seqs[s].x)
            continue;
        memcpy(x + off, seqs[s].x, (size_t)seqs[s].n * AV_NX * sizeof *x);
        off += (size_t)seqs[s].n * AV_NX;
    }
    av_gmm_options go = opt->gmm;
    go.C = opt->C;
    av_gmm_stats st;
    int rc = av_gmm_train(&m->gmm, x, (int)N, AV_NX, &go, &st, err);
    free(x);
    if (rc != 0)
        return av_error_prefix(err, "prosody clusters");
    m->info.gmm_loglik = st.loglik;
    m->info.gmm_ridge = go.ridge;
    return 0;
}

static int fit_hmm(av_model *m, const av_train_seq *seqs, int nseq,
                   const av_train_options *opt, av_error *err)
{
    const double **ys = malloc((size_t)nseq * sizeof *ys);
    int *ns = malloc((size_t)nseq * sizeof *ns);
    if (!ys || !ns) {
        free(ys);
        free(ns);
        return av_error_set(err, "training: out of memory");
    }
    for (int s = 0; s < nseq; s++) {
        ys[s] = seqs[s].y;
        ns[s] = seqs[s].n;
    }
    av_hmm_options ho = opt->hmm;
    ho.K = opt->K;
    av_hmm_stats st;
    int rc = av_hmm_train(&m->hmm, nseq, (const double *const *)ys, ns, AV_NPARAMS, &ho, &st,
                          err);
    free(ys);
    free(ns);
    if (rc != 0)
        return av_error_prefix(err, "kinematic HMM");
    m->info.hmm_loglik = st.loglik;
    m->info.hmm_iterations = st.iterations;
    m->info.hmm_restarts = ho.restarts;
    m->info.hmm_ridge = ho.ridge;
    m->info.hmm_trans_prior = ho.trans_prior;
    m->info.seed = ho.seed;
    return 0;
}

static int fit_crfs(av_model *m, train_work *w, const av_train_options *opt,
                    av_train_progress_fn progress, void *ud, int stage, int stages,
                    av_error *err)
{
    av_crf_stats st;
    int nv = opt->eval_windows > 0 ? opt->eval_windows + 1 : 0;
    if (nv > 0) {
        m->variants = calloc((size_t)nv, sizeof *m->variants);
        if (!m->variants)
            return av_error_set(err, "training: out of memory");
    }
    for (int v = 0; v < nv; v++) {
        if (progress)
            progress(ud, v == 0 ? "prosody-blind CRF" : "evaluation CRFs", stage++, stages);
        if (av_crf_train(&m->variants[v], m->K, m->C, v, w->cs, w->nseq, &opt->crf, &st, err))
            return av_error_prefix(err, "CRF for window %d", v);
        m->nvariants = v + 1;
        if (v == opt->W) {
            m->info.crf_expected_ll = st.expected_ll;
            m->info.crf_iterations = st.opt.iterations;
        }
    }
    if (progress)
        progress(ud, "CRF", stage, stages);
    if (opt->W < nv)
        return av_crf_copy(&m->crf, &m->variants[opt->W], err);
    if (av_crf_train(&m->crf, m->K, m->C, opt->W, w->cs, w->nseq, &opt->crf, &st, err))
        return av_error_prefix(err, "CRF");
    m->info.crf_expected_ll = st.expected_ll;
    m->info.crf_iterations = st.opt.iterations;
    return 0;
}

int av_train_model(av_model *m, const av_train_seq *seqs, int nseq,
                   const av_train_options *opt, av_train_progress_fn progress, void *ud,
                   av_error *err)
{
    double t0 = now();
    if (nseq < 1)
        return av_error_set(err, "training: no sequences");
    if (opt->K < 1 || opt->K > AV_MODEL_MAX_STATES || opt->C < 1 ||
        opt->C > AV_MODEL_MAX_CLUSTERS || opt->W < 0 || opt->W > AV_MODEL_MAX_WINDOW ||
        opt->eval_windows < 0 || opt->eval_windows > AV_EVAL_MAXW)
        return av_error_set(err, "training: states %d (1..%d), clusters %d (1..%d), window %d "
                            "(0..%d), evaluation windows %d (0..%d)", opt->K,
                            AV_MODEL_MAX_STATES, opt->C, AV_MODEL_MAX_CLUSTERS, opt->W,
                            AV_MODEL_MAX_WINDOW, opt->eval_windows, AV_EVAL_MAXW);
    long N = 0; /* steps with speech */
    int nspeech = 0;
    for (int s = 0; s < nseq; s++)
        if (seqs[s].x) {
            N += seqs[s].n;
            nspeech++;
        }
    if (nspeech == 0)
        return av_error_set(err, "training: no sequence with speech");
    /* The HMM learns from every sequence; the rest from those with speech. */
    av_train_seq *speech = malloc((size_t)nspeech * sizeof *speech);
    if (!speech)
        return av_error_set(err, "training: out of memory");
    for (int s = 0, k = 0; s < nseq; s++)
        if (seqs[s].x)
            speech[k++] = seqs[s];
    m->K = opt->K;
    m->C = opt->C;
    m->W = opt->W;
    int stages = 3 + (opt->eval_windows > 0 ? opt->eval_windows + 2 : 0), stage = 0;
    train_work w;
    memset(&w, 0, sizeof w);
    int rc = -1;
    if (progress)
        progress(ud, "prosody clusters", stage++, stages);
    if (fit_gmm(m, speech, nspeech, N, opt, err) != 0)
        goto done;
    if (progress)
        progress(ud, "kinematic HMM", stage++, stages);
    if (fit_hmm(m, seqs, nseq, opt, err) != 0 ||
        work_init(&w, speech, nspeech, m->K, m->C, err))
        goto done;
    for (int s = 0; s < nspeech; s++)
        if (av_model_phi(m, speech[s].x, speech[s].n, w.phi[s], err) != 0 ||
            av_hmm_posteriors(&m->hmm, speech[s].y, speech[s].n, w.gamma[s], w.xi[s], NULL,
                              NULL, err) != 0) {
            av_error_prefix(err, "training sequence %d", s);
            goto done;
        }
    if (fit_crfs(m, &w, opt, progress, ud, stage, stages, err) != 0)
        goto done;
    stage = stages - 1;
    if (opt->eval_windows > 0 &&
        av_remap_fit(&m->remap, m->K, m->C, opt->eval_windows, w.cs, nspeech, m->gmm.weight,
                     opt->remap_pseudo, err) != 0)
        goto done;
    m->info.train_steps = (int)N;
    m->info.crf_rho = opt->crf.rho;
    m->info.remap_pseudo = opt->remap_pseudo;
    if (av_model_finish(m, err) != 0)
        goto done;
    m->info.train_seconds = now() - t0;
    if (progress)
        progress(ud, "done", stages, stages);
    rc = 0;
done:
    work_free(&w);
    free(speech);
    return rc;
}

/* ==== Evaluation ==== */

/* Σ over sequences of log Σ_i α_t(i) N(y_t; μ_i, Σ_i) for one belief source. */
typedef int (*belief_fn)(const av_model *m, const void *arg, int W, const double *phi, int n,
                         double *alpha, av_error *err);

static int crf_belief(const av_model *m, const void *arg, int W, const double *phi, int n,
                      double *alpha, av_error *err)
{
    (void)m;
    (void)W;
    return av_crf_posteriors(arg, phi, n, alpha, NULL, NULL, err);
}

static int remap_belief(const av_model *m, const void *arg, int W, const double *phi, int n,
                        double *alpha, av_error *err)
{
    (void)arg;
    return av_remap_filter(&m->remap, W, &m->hmm, phi, n, alpha, err);
}

static int score(const av_model *m, belief_fn fn, const void *arg, int W,
                 const av_train_seq *seqs, double *const *phis, int nseq, double *alpha,
                 double *out, av_error *err)
{
    double total = 0;
    long steps = 0;
    for (int s = 0; s < nseq; s++) {
        if (fn(m, arg, W, phis[s], seqs[s].n, alpha, err) != 0)
            return -1;
        total += av_hmm_mixture_loglik(&m->hmm, alpha, seqs[s].y, seqs[s].n);
        steps += seqs[s].n;
    }
    *out = total / steps;
    return 0;
}

int av_model_evaluate(const av_model *m, const av_train_seq *seqs, int nseq,
                      av_eval_result *res, av_error *err)
{
    memset(res, 0, sizeof *res);
    res->blind = NAN;
    int maxn = 0;
    for (int s = 0; s < nseq; s++) {
        if (seqs[s].n < 1)
            return av_error_set(err, "evaluation: sequence %d is empty", s);
        res->steps += seqs[s].n;
        maxn = seqs[s].n > maxn ? seqs[s].n : maxn;
    }
    if (nseq < 1)
        return av_error_set(err, "evaluation: no sequences");
    double **phis = calloc((size_t)nseq, sizeof *phis);
    double *alpha = malloc((size_t)maxn * m->K * sizeof *alpha);
    int rc = -1;
    if (!phis || !alpha) {
        av_error_set(err, "evaluation: out of memory");
        goto done;
    }
    for (int s = 0; s < nseq; s++) {
        phis[s] = malloc((size_t)seqs[s].n * m->C * sizeof **phis);
        if (!phis[s] || av_model_phi(m, seqs[s].x, seqs[s].n, phis[s], err) != 0) {
            if (!phis[s])
                av_error_set(err, "evaluation: out of memory");
            goto done;
        }
    }
    if (score(m, crf_belief, &m->crf, m->W, seqs, phis, nseq, alpha, &res->online, err))
        goto done;
    if (m->nvariants > 0 &&
        score(m, crf_belief, &m->variants[0], 0, seqs, phis, nseq, alpha, &res->blind, err))
        goto done;
    int nw = m->nvariants - 1 < m->remap.W ? m->nvariants - 1 : m->remap.W;
    for (int W = 1; W <= nw && W <= AV_EVAL_MAXW; W++) {
        if (score(m, crf_belief, &m->variants[W], W, seqs, phis, nseq, alpha,
                  &res->crf[W - 1], err) ||
            score(m, remap_belief, NULL, W, seqs, phis, nseq, alpha, &res->hmm[W - 1], err))
            goto done;
        res->nwindows = W;
    }
    rc = 0;
done:
    for (int s = 0; phis && s < nseq; s++)
        free(phis[s]);
    free(phis);
    free(alpha);
    return rc;
}
