/* av_gmm: Gaussian mixture with marginalised missing dimensions (see av_gmm.h). */
#include "av_gmm.h"
#include "av_kmeans.h"
#include "av_rng.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Allocation and derived Gaussians ==== */

int av_gmm_alloc(av_gmm *g, int C, int D, av_error *err)
{
    memset(g, 0, sizeof *g);
    if (C < 1 || D < 1 || D > AV_GMM_MAXD)
        return av_error_set(err, "GMM: %d components of dimension %d (need C >= 1, "
                            "1 <= D <= %d)", C, D, AV_GMM_MAXD);
    g->C = C;
    g->D = D;
    g->weight = calloc((size_t)C, sizeof *g->weight);
    g->mean = calloc((size_t)C * D, sizeof *g->mean);
    g->cov = calloc((size_t)C * D * D, sizeof *g->cov);
    g->marg = calloc((size_t)C * AV_GMM_NMASK, sizeof *g->marg);
    if (!g->weight || !g->mean || !g->cov || !g->marg) {
        av_gmm_free(g);
        return av_error_set(err, "GMM: out of memory for %d components", C);
    }
    return 0;
}

void av_gmm_free(av_gmm *g)
{
    free(g->weight);
    free(g->mean);
    free(g->cov);
    free(g->marg);
    memset(g, 0, sizeof *g);
}

/* The sub-vector / sub-matrix of the dimensions in `mask`. */
static int gather(int D, int mask, const double *v, double *out)
{
    int m = 0;
    for (int a = 0; a < D; a++)
        if (mask & (1 << a))
            out[m++] = v[a];
    return m;
}

static void gather_cov(int D, int mask, const double *cov, double *out)
{
    int m = 0;
    for (int a = 0; a < D; a++)
        if (mask & (1 << a))
            for (int b = 0; b < D; b++)
                if (mask & (1 << b))
                    out[m++] = cov[a * D + b];
}

int av_gmm_prepare(av_gmm *g, av_error *err)
{
    int D = g->D;
    for (int k = 0; k < g->C; k++)
        for (int mask = 1; mask < (1 << D); mask++) {
            double mu[AV_GMM_MAXD], cv[AV_GMM_MAXD * AV_GMM_MAXD];
            int d = gather(D, mask, g->mean + (size_t)k * D, mu);
            gather_cov(D, mask, g->cov + (size_t)k * D * D, cv);
            if (av_gauss_prepare(&g->marg[k * AV_GMM_NMASK + mask], d, mu, cv) != 0)
                return av_error_set(err, "GMM: covariance of component %d is not positive "
                                    "definite", k);
        }
    return 0;
}

static int observed_mask(const double *x, int D)
{
    int mask = 0;
    for (int a = 0; a < D; a++)
        if (!isnan(x[a]))
            mask |= 1 << a;
    return mask;
}

/* log w_k + log N(x_o; μ_k,o, Σ_k,oo) for every component; returns the mask. */
static int component_logp(const av_gmm *g, const double *x, double *lp)
{
    int mask = observed_mask(x, g->D);
    double xo[AV_GMM_MAXD];
    gather(g->D, mask, x, xo);
    for (int k = 0; k < g->C; k++)
        lp[k] = mask ? log(g->weight[k]) + av_gauss_logpdf(&g->marg[k * AV_GMM_NMASK + mask], xo)
                     : log(g->weight[k]);
    return mask;
}

double av_gmm_posterior(const av_gmm *g, const double *x, double *phi)
{
    int mask = component_logp(g, x, phi);
    double lse = av_logsumexp(phi, g->C);
    for (int k = 0; k < g->C; k++)
        phi[k] = exp(phi[k] - lse);
    return mask ? lse : 0.0;
}

/* ==== Missing-data EM ==== */

typedef struct gmm_work {
    int n, D, C;
    const double *x;
    double *imputed;    /* n × D: standardised, means filled in (k-means only) */
    double *r;          /* C: responsibilities of one point */
    double *nk, *sum, *sq;
    double ridge[AV_GMM_MAXD], gvar[AV_GMM_MAXD];
} gmm_work;

/* Conditional mean of the missing dimensions of x under component k, in
 * place in xf (a full copy of x), and their conditional covariance added,
 * times weight r, to sq. The exact E-step for data missing at random. */
static void fill_missing(const av_gmm *g, int k, int mask, double *xf, double r, double *sq)
{
    int D = g->D;
    const double *mu = g->mean + (size_t)k * D, *S = g->cov + (size_t)k * D * D;
    const av_gauss *go = &g->marg[k * AV_GMM_NMASK + mask];
    int no = go->d;
    double xo[AV_GMM_MAXD], u[AV_GMM_MAXD];
    gather(D, mask, xf, xo);
    for (int a = 0; a < no; a++)
        xo[a] -= go->mean[a];
    av_solve_lower(go->chol, no, xo, u);
    av_solve_lower_t(go->chol, no, u, u); /* u = Σ_oo⁻¹ (x_o - μ_o) */
    double col[AV_GMM_MAXD][AV_GMM_MAXD]; /* Σ_oo⁻¹ Σ_o,a for each missing a */
    for (int a = 0; a < D; a++) {
        if (mask & (1 << a))
            continue;
        double so[AV_GMM_MAXD];
        int m = 0;
        for (int b = 0; b < D; b++)
            if (mask & (1 << b))
                so[m++] = S[b * D + a];
        xf[a] = mu[a];
        for (int j = 0; j < no; j++)
            xf[a] += so[j] * u[j];
        av_solve_lower(go->chol, no, so, col[a]);
        av_solve_lower_t(go->chol, no, col[a], col[a]);
    }
    for (int a = 0; a < D; a++) {
        if (mask & (1 << a))
            continue;
        for (int b = 0; b < D; b++) {
            if (mask & (1 << b))
                continue;
            double c = S[a * D + b];
            int m = 0;
            for (int j = 0; j < D; j++)
                if (mask & (1 << j))
                    c -= S[a * D + j] * col[b][m++];
            sq[a * D + b] += r * c;
        }
    }
}

/* One E-step accumulating moments; returns the total log-likelihood. */
static double e_step(const av_gmm *g, gmm_work *w)
{
    int D = g->D, C = g->C;
    memset(w->nk, 0, (size_t)C * sizeof *w->nk);
    memset(w->sum, 0, (size_t)C * D * sizeof *w->sum);
    memset(w->sq, 0, (size_t)C * D * D * sizeof *w->sq);
    double ll = 0;
    for (int i = 0; i < w->n; i++) {
        const double *x = w->x + (size_t)i * D;
        int mask = observed_mask(x, D);
        if (!mask)
            continue;
        ll += av_gmm_posterior(g, x, w->r);
        for (int k = 0; k < C; k++) {
            double r = w->r[k];
            if (r < 1e-300)
                continue;
            double xf[AV_GMM_MAXD];
            double *sq = w->sq + (size_t)k * D * D;
            memcpy(xf, x, (size_t)D * sizeof *x);
            if (mask != (1 << D) - 1)
                fill_missing(g, k, mask, xf, r, sq);
            w->nk[k] += r;
            for (int a = 0; a < D; a++) {
                w->sum[(size_t)k * D + a] += r * xf[a];
                for (int b = 0; b < D; b++)
                    sq[a * D + b] += r * xf[a] * xf[b];
            }
        }
    }
    return ll;
}

static void set_pooled(av_gmm *g, const gmm_work *w, int k, const double *at)
{
    int D = g->D;
    memcpy(g->mean + (size_t)k * D, at, (size_t)D * sizeof *at);
    double *cv = g->cov + (size_t)k * D * D;
    memset(cv, 0, (size_t)D * D * sizeof *cv);
    for (int a = 0; a < D; a++)
        cv[a * D + a] = w->gvar[a] + w->ridge[a];
}

/* M-step from the moments; returns the number of re-seeded components. */
static int m_step(av_gmm *g, gmm_work *w, av_rng *rng)
{
    int D = g->D, C = g->C, reseeded = 0;
    double total = 0;
    for (int k = 0; k < C; k++)
        total += w->nk[k];
    for (int k = 0; k < C; k++) {
        double nk = w->nk[k];
        if (nk < 1.0) {
            double at[AV_GMM_MAXD];
            memcpy(at, w->x + (size_t)av_rng_int(rng, w->n) * D, (size_t)D * sizeof *at);
            for (int a = 0; a < D; a++) /* a missing value: keep the old centre's */
                if (isnan(at[a]))
                    at[a] = g->mean[(size_t)k * D + a];
            set_pooled(g, w, k, at);
            g->weight[k] = 1.0 / w->n;
            reseeded++;
            continue;
        }
        g->weight[k] = nk / total;
        double *mu = g->mean + (size_t)k * D, *cv = g->cov + (size_t)k * D * D;
        for (int a = 0; a < D; a++)
            mu[a] = w->sum[(size_t)k * D + a] / nk;
        for (int a = 0; a < D; a++)
            for (int b = 0; b < D; b++)
                cv[a * D + b] = w->sq[(size_t)k * D * D + a * D + b] / nk - mu[a] * mu[b];
        for (int a = 0; a < D; a++) {
            for (int b = 0; b < a; b++)
                cv[a * D + b] = cv[b * D + a] = 0.5 * (cv[a * D + b] + cv[b * D + a]);
            cv[a * D + a] += w->ridge[a];
        }
    }
    double ws = 0;
    for (int k = 0; k < C; k++)
        ws += g->weight[k];
    for (int k = 0; k < C; k++)
        g->weight[k] /= ws;
    if (av_gmm_prepare(g, NULL) != 0) /* indefinite (rounding): fall back per component */
        for (int k = 0; k < C; k++)
            set_pooled(g, w, k, g->mean + (size_t)k * D);
    av_gmm_prepare(g, NULL);
    return reseeded;
}

/* ==== Initialisation and training ==== */

/* Pooled mean and variance per dimension over observed values; the
 * standardised, mean-imputed copy for k-means. Returns the usable points. */
static int standardise(gmm_work *w, double rel_ridge, double *gmean)
{
    int D = w->D, used = 0;
    for (int a = 0; a < D; a++) {
        double s = 0, s2 = 0;
        long m = 0;
        for (int i = 0; i < w->n; i++) {
            double v = w->x[(size_t)i * D + a];
            if (!isnan(v)) {
                s += v;
                s2 += v * v;
                m++;
            }
        }
        gmean[a] = m ? s / m : 0;
        double var = m ? s2 / m - gmean[a] * gmean[a] : 0;
        w->gvar[a] = var > 1e-12 ? var : 1.0;
        w->ridge[a] = rel_ridge * w->gvar[a];
    }
    for (int i = 0; i < w->n; i++) {
        const double *x = w->x + (size_t)i * D;
        double *z = w->imputed + (size_t)i * D;
        used += observed_mask(x, D) != 0;
        for (int a = 0; a < D; a++)
            z[a] = isnan(x[a]) ? 0.0 : (x[a] - gmean[a]) / sqrt(w->gvar[a]);
    }
    return used;
}

/* k-means++ on the standardised data; hard clusters → first parameters. */
static int init_kmeans(av_gmm *g, gmm_work *w, const double *gmean, av_rng *rng)
{
    int D = g->D, C = g->C;
    int *assign = malloc((size_t)w->n * sizeof *assign);
    double *centres = malloc((size_t)C * D * sizeof *centres);
    if (!assign || !centres || av_kmeans(w->imputed, w->n, D, C, 20, rng, centres, assign)) {
        free(assign);
        free(centres);
        return -1;
    }
    memset(w->nk, 0, (size_t)C * sizeof *w->nk);
    memset(w->sum, 0, (size_t)C * D * sizeof *w->sum);
    memset(w->sq, 0, (size_t)C * D * D * sizeof *w->sq);
    for (int i = 0; i < w->n; i++) {
        int k = assign[i];
        const double *z = w->imputed + (size_t)i * D;
        double xf[AV_GMM_MAXD];
        for (int a = 0; a < D; a++)
            xf[a] = z[a] * sqrt(w->gvar[a]) + gmean[a];
        w->nk[k] += 1;
        for (int a = 0; a < D; a++) {
            w->sum[(size_t)k * D + a] += xf[a];
            for (int b = 0; b < D; b++)
                w->sq[(size_t)k * D * D + a * D + b] += xf[a] * xf[b];
        }
    }
    free(assign);
    free(centres);
    for (int k = 0; k < C; k++)
        g->weight[k] = 1.0 / C;
    m_step(g, w, rng);
    return 0;
}

int av_gmm_train(av_gmm *g, const double *x, int n, int D, const av_gmm_options *opt,
                 av_gmm_stats *stats, av_error *err)
{
    memset(g, 0, sizeof *g);
    if (opt->restarts < 1 || opt->max_iter < 1 || !(opt->ridge > 0))
        return av_error_set(err, "GMM training: need restarts >= 1, max_iter >= 1 and "
                            "ridge > 0 (got %d, %d, %g)", opt->restarts, opt->max_iter,
                            opt->ridge);
    av_gmm cand;
    if (av_gmm_alloc(&cand, opt->C, D, err) != 0)
        return -1;
    gmm_work w = {.n = n, .D = D, .C = opt->C, .x = x};
    w.imputed = malloc((size_t)(n > 0 ? n : 1) * D * sizeof *w.imputed);
    w.r = malloc((size_t)opt->C * sizeof *w.r);
    w.nk = malloc((size_t)opt->C * sizeof *w.nk);
    w.sum = malloc((size_t)opt->C * D * sizeof *w.sum);
    w.sq = malloc((size_t)opt->C * D * D * sizeof *w.sq);
    int rc = -1;
    double gmean[AV_GMM_MAXD];
    if (!w.imputed || !w.r || !w.nk || !w.sum || !w.sq) {
        av_error_set(err, "GMM training: out of memory for %d points", n);
        goto done;
    }
    for (long i = 0; i < (long)n * D; i++)
        if (isinf(x[i])) {
            av_error_set(err, "GMM training: point %ld is infinite", i / D);
            goto done;
        }
    int used = standardise(&w, opt->ridge, gmean);
    if (used < opt->C) {
        av_error_set(err, "GMM training: %d usable points for %d components", used, opt->C);
        goto done;
    }
    double best = -INFINITY;
    for (int r = 0; r < opt->restarts; r++) {
        av_rng rng;
        av_rng_seed(&rng, opt->seed + (uint64_t)r);
        if (init_kmeans(&cand, &w, gmean, &rng) != 0) {
            av_error_set(err, "GMM training: out of memory in k-means");
            goto done;
        }
        double prev = -INFINITY, ll = -INFINITY;
        int it, conv = 0;
        for (it = 0; it < opt->max_iter; it++) {
            ll = e_step(&cand, &w);
            if (isfinite(prev) && (ll - prev) / used < opt->tol) {
                conv = 1;
                break;
            }
            prev = m_step(&cand, &w, &rng) ? -INFINITY : ll;
        }
        if (!conv)
            ll = e_step(&cand, &w);
        if (ll > best || g->C == 0) {
            best = ll;
            av_gmm_free(g);
            if (av_gmm_alloc(g, opt->C, D, err) != 0)
                goto done;
            memcpy(g->weight, cand.weight, (size_t)opt->C * sizeof *g->weight);
            memcpy(g->mean, cand.mean, (size_t)opt->C * D * sizeof *g->mean);
            memcpy(g->cov, cand.cov, (size_t)opt->C * D * D * sizeof *g->cov);
            av_gmm_prepare(g, NULL);
            if (stats) {
                stats->loglik = ll / used;
                stats->iterations = it + (conv ? 1 : 0);
                stats->converged = conv;
            }
        }
    }
    rc = 0;
done:
    if (rc != 0)
        av_gmm_free(g);
    av_gmm_free(&cand);
    free(w.imputed);
    free(w.r);
    free(w.nk);
    free(w.sum);
    free(w.sq);
    return rc;
}
