/* av_mdp: value iteration, culling and the run-time policy (see av_mdp.h). */
#include "av_mdp.h"
#include "av_parallel.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define E AV_MAX_ENDPOINTS

typedef struct solver {
    const av_succ *succ;
    int N, K, R;           /* segments, states, rows (N × E) */
    av_mdp_params p;
    int nl, *lvals;        /* distinct sub-segment lengths (steps) */
    int *row_l;            /* R: index into lvals, -1 for unused rows */
    double *P;             /* nl × K × K: P^ℓ = T^ℓ */
    double *c;             /* R × K: expected cost of playing the row's next sub-segment */
    double *eta_l;         /* R: η^ℓ of that sub-segment */
    double *W, *Wn;        /* R × K */
    double *U;             /* N × K */
    double *Cont;          /* R × K */
    double *Ub;            /* nl × N × K: Ū_ℓ */
    double *Ub_min;        /* nl × K: min over segments of Ū_ℓ(·, i) */
    float *S;              /* R × N: S(a, f_k, b), dense */
    float *S_min;          /* R */
    /* per-row candidates with S <= S_min + theta, sorted by S */
    double theta;
    int64_t *cstart;
    int32_t *cidx;
    float *cS;
    double residual;       /* per sweep, reduced over threads */
    double *thread_resid;  /* per block */
    long nblocks;
} solver;

#define ROW_BLOCK 32

/* ==== Set-up: lengths, powers of T, expected costs ==== */

static void matmul(const double *A, const double *B, double *C, int K)
{
    for (int i = 0; i < K; i++)
        for (int j = 0; j < K; j++) {
            double s = 0;
            for (int k = 0; k < K; k++)
                s += A[i * K + k] * B[k * K + j];
            C[i * K + j] = s;
        }
}

static int cmp_int(const void *a, const void *b)
{
    return *(const int *)a - *(const int *)b;
}

/* Sub-segment lengths of every row, their distinct values, P^ℓ, and
 * c(a, k, ·) = Σ_{g=1..ℓ} η^g T^g δ_a. */
static int setup_lengths(solver *s, const av_states *st, const double *delta, int *ell)
{
    int K = s->K;
    int *all = malloc((size_t)s->R * sizeof *all), n = 0;
    if (!all)
        return -1;
    av_succ_lengths(s->succ, s->p.step_s, ell);
    for (int r = 0; r < s->R; r++)
        if (ell[r])
            all[n++] = ell[r];
    qsort(all, (size_t)n, sizeof *all, cmp_int);
    s->nl = 0;
    for (int i = 0; i < n; i++)
        if (s->nl == 0 || all[i] != all[s->nl - 1])
            all[s->nl++] = all[i];
    s->lvals = all;
    int lmax = all[s->nl - 1];
    s->P = malloc((size_t)s->nl * K * K * sizeof *s->P);
    double *M = malloc((size_t)s->nl * K * K * sizeof *M);
    double *Tg = malloc((size_t)K * K * sizeof *Tg), *tmp = malloc((size_t)K * K * sizeof *tmp);
    double *acc = calloc((size_t)K * K, sizeof *acc);
    if (!s->P || !M || !Tg || !tmp || !acc) {
        free(M); free(Tg); free(tmp); free(acc);
        return -1;
    }
    memcpy(Tg, st->T, (size_t)K * K * sizeof *Tg);
    double etag = 1;
    for (int g = 1, li = 0; g <= lmax; g++) {
        etag *= s->p.eta;
        for (int q = 0; q < K * K; q++)
            acc[q] += etag * Tg[q];
        if (g == all[li]) {
            memcpy(s->P + (size_t)li * K * K, Tg, (size_t)K * K * sizeof *Tg);
            memcpy(M + (size_t)li * K * K, acc, (size_t)K * K * sizeof *acc);
            li++;
        }
        matmul(Tg, st->T, tmp, K);
        memcpy(Tg, tmp, (size_t)K * K * sizeof *Tg);
    }
    for (int r = 0; r < s->R; r++) {
        s->row_l[r] = -1;
        if (!ell[r])
            continue;
        int *hit = bsearch(&ell[r], all, (size_t)s->nl, sizeof *all, cmp_int);
        int li = (int)(hit - all);
        s->row_l[r] = li;
        s->eta_l[r] = pow(s->p.eta, ell[r]);
        const double *Ml = M + (size_t)li * K * K, *d = delta + (size_t)(r / E) * K;
        for (int i = 0; i < K; i++) {
            double v = 0;
            for (int j = 0; j < K; j++)
                v += Ml[i * K + j] * d[j];
            s->c[(size_t)r * K + i] = v;
        }
    }
    free(M); free(Tg); free(tmp); free(acc);
    return 0;
}

/* ==== The transition-cost table ==== */

static void fill_S(void *ctx, long lo, long hi)
{
    solver *s = ctx;
    for (long r = lo; r < hi; r++) {
        int a = (int)(r / E), k = (int)(r % E);
        float *row = s->S + (size_t)r * s->N;
        float mn = FLT_MAX;
        if (k < s->succ->nend[a])
            for (int b = 0; b < s->N; b++) {
                row[b] = (float)av_succ_switch(s->succ, a, k, b);
                mn = row[b] < mn ? row[b] : mn;
            }
        s->S_min[r] = mn;
    }
}

typedef struct cand { float S; int32_t b; } cand;

static int cmp_cand(const void *x, const void *y)
{
    const cand *a = x, *b = y;
    int by_s = (a->S > b->S) - (a->S < b->S);
    return by_s ? by_s : a->b - b->b;
}

/* Rebuilds the sorted candidate lists for a larger theta. */
static int build_candidates(solver *s, double theta)
{
    s->theta = theta;
    int64_t total = 0;
    for (int r = 0; r < s->R; r++) {
        s->cstart[r] = total;
        if (s->row_l[r] < 0)
            continue;
        const float *row = s->S + (size_t)r * s->N;
        float lim = (float)(s->S_min[r] + theta);
        for (int b = 0; b < s->N; b++)
            total += row[b] <= lim;
    }
    s->cstart[s->R] = total;
    free(s->cidx);
    free(s->cS);
    s->cidx = malloc((size_t)(total ? total : 1) * sizeof *s->cidx);
    s->cS = malloc((size_t)(total ? total : 1) * sizeof *s->cS);
    cand *tmp = malloc((size_t)s->N * sizeof *tmp);
    if (!s->cidx || !s->cS || !tmp) {
        free(tmp);
        return -1;
    }
    for (int r = 0; r < s->R; r++) {
        if (s->row_l[r] < 0)
            continue;
        const float *row = s->S + (size_t)r * s->N;
        float lim = (float)(s->S_min[r] + theta);
        int n = 0;
        for (int b = 0; b < s->N; b++)
            if (row[b] <= lim)
                tmp[n++] = (cand){row[b], b};
        qsort(tmp, (size_t)n, sizeof *tmp, cmp_cand);
        for (int q = 0; q < n; q++) {
            s->cidx[s->cstart[r] + q] = tmp[q].b;
            s->cS[s->cstart[r] + q] = tmp[q].S;
        }
    }
    free(tmp);
    return 0;
}

/* ==== One sweep ==== */

/* U(a, ·) and Cont(a, k, ·) from W. */
static void values_from_W(solver *s)
{
    int K = s->K;
    for (int a = 0; a < s->N; a++) {
        int r0 = a * E;
        for (int i = 0; i < K; i++)
            s->U[(size_t)a * K + i] = s->c[(size_t)r0 * K + i] + s->eta_l[r0] * s->W[(size_t)r0 * K + i];
        for (int k = 0; k + 1 < s->succ->nend[a]; k++) {
            int r = r0 + k, rn = r + 1;
            for (int i = 0; i < K; i++)
                s->Cont[(size_t)r * K + i] = s->c[(size_t)rn * K + i] +
                                             s->eta_l[rn] * s->W[(size_t)rn * K + i];
        }
    }
}

/* Ū_ℓ(b, i) = Σ_j P^ℓ(i, j) U(b, j), for every ℓ; blocks are (ℓ, segment range). */
static void fill_Ub(void *ctx, long lo, long hi)
{
    solver *s = ctx;
    int K = s->K;
    for (long q = lo; q < hi; q++) {
        int li = (int)(q / s->N), b = (int)(q % s->N);
        const double *P = s->P + (size_t)li * K * K, *u = s->U + (size_t)b * K;
        double *out = s->Ub + ((size_t)li * s->N + b) * K;
        for (int i = 0; i < K; i++) {
            double v = 0;
            for (int j = 0; j < K; j++)
                v += P[i * K + j] * u[j];
            out[i] = v;
        }
    }
}

static void sweep_rows(void *ctx, long lo, long hi)
{
    solver *s = ctx;
    int K = s->K;
    double best[64], resid = 0;
    for (long r = lo; r < hi; r++) {
        int li = s->row_l[r];
        if (li < 0)
            continue;
        int a = (int)(r / E), k = (int)(r % E);
        for (int i = 0; i < K; i++)
            best[i] = DBL_MAX;
        /* A later candidate (larger S) can lower best[i] only if
         * S + min_b Ū(b, i) < best[i] for some i: stop once
         * S >= gap = max_i (best[i] - min_b Ū(b, i)). */
        const double *ub = s->Ub + (size_t)li * s->N * K, *ubmin = s->Ub_min + (size_t)li * K;
        double gap = DBL_MAX;
        if (k + 1 < s->succ->nend[a]) {
            const double *P = s->P + (size_t)li * K * K, *cv = s->Cont + (size_t)r * K;
            gap = -DBL_MAX;
            for (int i = 0; i < K; i++) {
                double v = 0;
                for (int j = 0; j < K; j++)
                    v += P[i * K + j] * cv[j];
                best[i] = v;
                gap = v - ubmin[i] > gap ? v - ubmin[i] : gap;
            }
        }
        for (int64_t c = s->cstart[r]; c < s->cstart[r + 1]; c++) {
            double S = s->cS[c];
            if (S >= gap)
                break; /* sorted by S: no later candidate can lower any best[i] */
            const double *u = ub + (size_t)s->cidx[c] * K;
            gap = -DBL_MAX;
            for (int i = 0; i < K; i++) {
                double v = S + u[i];
                best[i] = v < best[i] ? v : best[i];
                gap = best[i] - ubmin[i] > gap ? best[i] - ubmin[i] : gap;
            }
        }
        double *wn = s->Wn + (size_t)r * K, *w = s->W + (size_t)r * K;
        for (int i = 0; i < K; i++) {
            double d = fabs(best[i] - w[i]);
            resid = d > resid ? d : resid;
            wn[i] = best[i];
        }
    }
    long blk = lo / ROW_BLOCK;
    s->thread_resid[blk] = resid;
}

static double u_range(const solver *s, double *umin)
{
    double mn = DBL_MAX, mx = -DBL_MAX;
    for (long q = 0; q < (long)s->N * s->K; q++) {
        mn = s->U[q] < mn ? s->U[q] : mn;
        mx = s->U[q] > mx ? s->U[q] : mx;
    }
    if (umin)
        *umin = mn;
    return mx - mn;
}

static int sweep(solver *s)
{
    values_from_W(s);
    double range = u_range(s, NULL);
    if (range > s->theta && build_candidates(s, range * 1.25 + 1e-6) != 0)
        return -1;
    av_parallel_for(s->p.threads, (long)s->nl * s->N, 256, fill_Ub, s);
    for (int li = 0; li < s->nl; li++) {
        double *mn = s->Ub_min + (size_t)li * s->K;
        const double *ub = s->Ub + (size_t)li * s->N * s->K;
        for (int i = 0; i < s->K; i++)
            mn[i] = DBL_MAX;
        for (long b = 0; b < s->N; b++)
            for (int i = 0; i < s->K; i++)
                mn[i] = ub[b * s->K + i] < mn[i] ? ub[b * s->K + i] : mn[i];
    }
    av_parallel_for(s->p.threads, s->R, ROW_BLOCK, sweep_rows, s);
    s->residual = 0;
    for (long b = 0; b < s->nblocks; b++)
        s->residual = s->thread_resid[b] > s->residual ? s->thread_resid[b] : s->residual;
    double *t = s->W;
    s->W = s->Wn;
    s->Wn = t;
    return 0;
}

/* ==== Culling ==== */

typedef struct qvec { double mean; int32_t b; float S; } qvec; /* b = -1: continue */

static int cmp_qvec(const void *x, const void *y)
{
    const qvec *a = x, *b = y;
    if (a->mean != b->mean)
        return a->mean < b->mean ? -1 : 1;
    return a->b - b->b;
}

typedef struct cull_ctx {
    solver *s;
    av_policy *pol;
    double range;
    int32_t **keep;   /* per row: survivors (switches), malloc'd */
    float **keepS;
    int *nkeep;
} cull_ctx;

static void q_of(const solver *s, int r, const qvec *q, double *out)
{
    int K = s->K;
    const double *v = q->b < 0 ? s->Cont + (size_t)r * K : s->U + (size_t)q->b * K;
    double add = q->b < 0 ? 0 : q->S;
    for (int i = 0; i < K; i++)
        out[i] = v[i] + add;
}

static int dominated_by_any(const double *set, int n, const double *q, int K)
{
    for (int t = 0; t < n; t++) {
        const double *o = set + (size_t)t * K;
        int all = 1;
        for (int i = 0; i < K && all; i++)
            all = o[i] <= q[i];
        if (all)
            return 1;
    }
    return 0;
}

/* Culls one row: the choices that are best for some corner of the belief
 * simplex (each e_i, and the uniform belief) are certain survivors, and
 * screen the rest cheaply; what passes is sorted by mean value and checked
 * against the survivors found so far (a dominating vector has a smaller
 * mean, so one ordered pass is exact). */
static void cull_row(cull_ctx *cc, long r, qvec *qs, double *surv, double *corner)
{
    solver *s = cc->s;
    int K = s->K, a = (int)(r / E), k = (int)(r % E), n = 0;
    const float *row = s->S + (size_t)r * s->N;
    double cur[64];
    /* Beyond S_min + range(U), the S-minimal choice beats a switch everywhere. */
    float lim = (float)(s->S_min[r] + cc->range);
    for (int b = 0; b < s->N; b++)
        if (row[b] <= lim)
            qs[n++] = (qvec){0, b, row[b]};
    if (k + 1 < s->succ->nend[a])
        qs[n++] = (qvec){0, -1, 0};
    int best_of[65];
    double best_v[65];
    for (int c = 0; c <= K; c++)
        best_v[c] = DBL_MAX, best_of[c] = 0;
    for (int q = 0; q < n; q++) {
        q_of(s, (int)r, &qs[q], cur);
        double m = 0;
        for (int i = 0; i < K; i++) {
            m += cur[i];
            if (cur[i] < best_v[i])
                best_v[i] = cur[i], best_of[i] = q;
        }
        qs[q].mean = m / K;
        if (qs[q].mean < best_v[K])
            best_v[K] = qs[q].mean, best_of[K] = q;
    }
    int ncorner = 0;
    for (int c = 0; c <= K; c++) {
        q_of(s, (int)r, &qs[best_of[c]], corner + (size_t)ncorner * K);
        ncorner++;
    }
    int m = 0;
    for (int q = 0; q < n; q++) {
        q_of(s, (int)r, &qs[q], cur);
        int is_corner = 0;
        for (int c = 0; c <= K; c++)
            is_corner |= best_of[c] == q;
        if (is_corner || !dominated_by_any(corner, ncorner, cur, K))
            qs[m++] = qs[q];
    }
    qsort(qs, (size_t)m, sizeof *qs, cmp_qvec);
    int ns = 0;
    int32_t *keep = malloc((size_t)(m ? m : 1) * sizeof *keep);
    float *keepS = malloc((size_t)(m ? m : 1) * sizeof *keepS);
    cc->keep[r] = keep;
    cc->keepS[r] = keepS;
    if (!keep || !keepS)
        return;
    for (int q = 0; q < m; q++) {
        q_of(s, (int)r, &qs[q], cur);
        if (dominated_by_any(surv, ns, cur, K))
            continue;
        memcpy(surv + (size_t)ns++ * K, cur, (size_t)K * sizeof *cur);
        if (qs[q].b < 0) {
            cc->pol->cont_ok[r] = 1;
        } else {
            keep[cc->nkeep[r]] = qs[q].b;
            keepS[cc->nkeep[r]++] = qs[q].S;
        }
    }
}

static void cull_rows(void *ctx, long lo, long hi)
{
    cull_ctx *cc = ctx;
    solver *s = cc->s;
    qvec *qs = malloc((size_t)(s->N + 1) * sizeof *qs);
    double *surv = malloc((size_t)(s->N + 1) * s->K * sizeof *surv);
    double *corner = malloc((size_t)(s->K + 1) * s->K * sizeof *corner);
    for (long r = lo; r < hi && qs && surv && corner; r++)
        if (s->row_l[r] >= 0)
            cull_row(cc, r, qs, surv, corner);
    free(qs);
    free(surv);
    free(corner);
}

static int cull(solver *s, av_policy *pol)
{
    cull_ctx cc = {.s = s, .pol = pol, .range = u_range(s, NULL)};
    cc.keep = calloc((size_t)s->R, sizeof *cc.keep);
    cc.keepS = calloc((size_t)s->R, sizeof *cc.keepS);
    cc.nkeep = calloc((size_t)s->R, sizeof *cc.nkeep);
    if (!cc.keep || !cc.keepS || !cc.nkeep) {
        free(cc.keep); free(cc.keepS); free(cc.nkeep);
        return -1;
    }
    av_parallel_for(s->p.threads, s->R, 16, cull_rows, &cc);
    int64_t total = 0;
    int rc = 0;
    for (int r = 0; r < s->R; r++) {
        pol->row_start[r] = total;
        total += cc.nkeep[r];
        if (s->row_l[r] >= 0 && !cc.keep[r])
            rc = -1;
    }
    pol->row_start[s->R] = total;
    pol->cand = malloc((size_t)(total ? total : 1) * sizeof *pol->cand);
    pol->cand_S = malloc((size_t)(total ? total : 1) * sizeof *pol->cand_S);
    if (!pol->cand || !pol->cand_S)
        rc = -1;
    long before = 0, after = 0;
    for (int r = 0; r < s->R; r++) {
        if (rc == 0 && cc.nkeep[r]) {
            memcpy(pol->cand + pol->row_start[r], cc.keep[r], (size_t)cc.nkeep[r] * sizeof(int32_t));
            memcpy(pol->cand_S + pol->row_start[r], cc.keepS[r], (size_t)cc.nkeep[r] * sizeof(float));
        }
        if (s->row_l[r] >= 0) {
            int a = r / E, k = r % E;
            before += s->N + (k + 1 < s->succ->nend[a]);
            after += cc.nkeep[r] + pol->cont_ok[r];
        }
        free(cc.keep[r]);
        free(cc.keepS[r]);
    }
    pol->entries_before = before;
    pol->entries_after = after;
    free(cc.keep); free(cc.keepS); free(cc.nkeep);
    return rc;
}

/* ==== Solve ==== */

/* Start from an estimate of the values: every future step costing the
 * cheapest segment's δ for the state, transitions free. Value iteration
 * converges from any start; this one is closer to the fixed point than 0, so
 * it takes fewer sweeps. */
static void init_W(solver *s, const double *delta)
{
    int K = s->K;
    for (int i = 0; i < K; i++) {
        double mn = DBL_MAX;
        for (int a = 0; a < s->N; a++)
            mn = delta[(size_t)a * K + i] < mn ? delta[(size_t)a * K + i] : mn;
        double lower = mn * s->p.eta / (1 - s->p.eta);
        for (int r = 0; r < s->R; r++)
            s->W[(size_t)r * K + i] = s->row_l[r] >= 0 ? lower : 0;
    }
}

static void solver_free(solver *s)
{
    free(s->lvals); free(s->row_l); free(s->P); free(s->c); free(s->eta_l);
    free(s->W); free(s->Wn); free(s->U); free(s->Cont); free(s->Ub); free(s->Ub_min);
    free(s->S); free(s->S_min); free(s->cstart); free(s->cidx); free(s->cS);
    free(s->thread_resid);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int av_mdp_solve(const av_succ *succ, const av_states *st, const double *delta,
                 const av_mdp_params *params, av_mdp_progress_fn progress, void *ud,
                 av_policy *pol, av_error *err)
{
    double t0 = now_s();
    av_mdp_params def = AV_MDP_DEFAULTS;
    memset(pol, 0, sizeof *pol);
    solver s = {.succ = succ, .N = succ->lib->nsegments, .K = st->K, .p = params ? *params : def};
    if (s.K < 1 || s.K > 64)
        return av_error_set(err, "the model has %d hidden states; 1 to 64 are supported", s.K);
    if (!(s.p.eta > 0 && s.p.eta < 1) || !(s.p.step_s > 0) || !(s.p.tolerance > 0))
        return av_error_set(err, "discount must be in (0, 1), step and tolerance positive");
    s.R = s.N * E;
    s.nblocks = (s.R + ROW_BLOCK - 1) / ROW_BLOCK;
    size_t RK = (size_t)s.R * s.K;
    pol->N = s.N;
    pol->K = s.K;
    pol->ntables = 1;
    pol->nend = malloc((size_t)s.N * sizeof *pol->nend);
    pol->end_frame = malloc((size_t)s.R * sizeof *pol->end_frame);
    pol->ell = malloc((size_t)s.R * sizeof *pol->ell);
    pol->cont_ok = calloc((size_t)s.R, 1);
    pol->row_start = malloc((size_t)(s.R + 1) * sizeof *pol->row_start);
    s.row_l = malloc((size_t)s.R * sizeof *s.row_l);
    s.c = calloc(RK, sizeof *s.c);
    s.eta_l = calloc((size_t)s.R, sizeof *s.eta_l);
    s.W = calloc(RK, sizeof *s.W);
    s.Wn = calloc(RK, sizeof *s.Wn);
    s.U = calloc((size_t)s.N * s.K, sizeof *s.U);
    s.Cont = calloc(RK, sizeof *s.Cont);
    s.S = malloc((size_t)s.R * s.N * sizeof *s.S);
    s.S_min = malloc((size_t)s.R * sizeof *s.S_min);
    s.cstart = calloc((size_t)s.R + 1, sizeof *s.cstart);
    s.thread_resid = calloc((size_t)s.nblocks, sizeof *s.thread_resid);
    int rc = (pol->nend && pol->end_frame && pol->ell && pol->cont_ok && pol->row_start &&
              s.row_l && s.c && s.eta_l && s.W && s.Wn && s.U && s.Cont && s.S && s.S_min &&
              s.cstart && s.thread_resid) ? 0 : -1;
    if (rc == 0)
        rc = setup_lengths(&s, st, delta, pol->ell);
    if (rc == 0) {
        s.Ub = malloc((size_t)s.nl * s.N * s.K * sizeof *s.Ub);
        s.Ub_min = malloc((size_t)s.nl * s.K * sizeof *s.Ub_min);
        rc = s.Ub && s.Ub_min ? 0 : -1;
    }
    if (rc != 0) {
        solver_free(&s);
        av_policy_free(pol);
        return av_error_set(err, "out of memory for value iteration over %d segments", s.N);
    }
    memcpy(pol->nend, succ->nend, (size_t)s.N * sizeof *pol->nend);
    memcpy(pol->end_frame, succ->end_frame, (size_t)s.R * sizeof *pol->end_frame);
    av_parallel_for(s.p.threads, s.R, 8, fill_S, &s);
    s.theta = -1;
    init_W(&s, delta);
    int sweeps = 0;
    for (; sweeps < s.p.max_sweeps; sweeps++) {
        if (sweep(&s) != 0) {
            rc = -1;
            break;
        }
        if (progress)
            progress(ud, sweeps + 1, s.residual);
        if (s.residual < s.p.tolerance) {
            sweeps++;
            break;
        }
    }
    if (rc == 0) {
        values_from_W(&s);
        rc = cull(&s, pol);
    }
    if (rc == 0) {
        pol->U = malloc((size_t)s.N * s.K * sizeof *pol->U);
        pol->cont = malloc(RK * sizeof *pol->cont);
        rc = pol->U && pol->cont ? 0 : -1;
        for (size_t q = 0; rc == 0 && q < (size_t)s.N * s.K; q++)
            pol->U[q] = (float)s.U[q];
        for (size_t q = 0; rc == 0 && q < RK; q++)
            pol->cont[q] = (float)s.Cont[q];
    }
    pol->sweeps = sweeps;
    pol->residual = s.residual;
    solver_free(&s);
    if (rc != 0) {
        av_policy_free(pol);
        return av_error_set(err, "out of memory culling the value table");
    }
    if (pol->residual >= s.p.tolerance) {
        av_policy_free(pol);
        return av_error_set(err, "value iteration did not converge in %d sweeps (residual "
                            "%g > tolerance %g)", sweeps, s.residual, s.p.tolerance);
    }
    pol->seconds = now_s() - t0;
    return 0;
}

void av_policy_free(av_policy *p)
{
    free(p->nend); free(p->end_frame); free(p->ell); free(p->U); free(p->cont);
    free(p->cont_ok); free(p->row_start); free(p->cand); free(p->cand_S);
    memset(p, 0, sizeof *p);
}

/* ==== Several tables ==== */

int av_policy_merge(av_policy *t, int n, av_policy *out, av_error *err)
{
    memset(out, 0, sizeof *out);
    int N = t[0].N, K = t[0].K, R = N * E;
    size_t NK = (size_t)N * K, RK = (size_t)R * K;
    *out = t[0];
    out->ntables = n;
    out->U = malloc((size_t)n * NK * sizeof *out->U);
    out->cont = malloc((size_t)n * RK * sizeof *out->cont);
    out->row_start = malloc((size_t)(R + 1) * sizeof *out->row_start);
    int64_t cap = 0;
    for (int m = 0; m < n; m++)
        cap += t[m].row_start[R];
    out->cand = malloc((size_t)(cap ? cap : 1) * sizeof *out->cand);
    out->cand_S = malloc((size_t)(cap ? cap : 1) * sizeof *out->cand_S);
    char *seen = calloc((size_t)N, 1);
    int rc = out->U && out->cont && out->row_start && out->cand && out->cand_S && seen ? 0 : -1;
    int64_t total = 0;
    for (int r = 0; rc == 0 && r < R; r++) {
        out->row_start[r] = total;
        int64_t first = total;
        for (int m = 0; m < n; m++) {
            if (m > 0)
                out->cont_ok[r] |= t[m].cont_ok[r];
            for (int64_t c = t[m].row_start[r]; c < t[m].row_start[r + 1]; c++)
                if (!seen[t[m].cand[c]]) {
                    seen[t[m].cand[c]] = 1;
                    out->cand[total] = t[m].cand[c];
                    out->cand_S[total++] = t[m].cand_S[c];
                }
        }
        for (int64_t c = first; c < total; c++)
            seen[out->cand[c]] = 0;
    }
    if (rc == 0) {
        out->row_start[R] = total;
        out->entries_after = total;
        for (int r = 0; r < R; r++)
            out->entries_after += out->cont_ok[r];
        for (int m = 0; m < n; m++) {
            memcpy(out->U + m * NK, t[m].U, NK * sizeof *out->U);
            memcpy(out->cont + m * RK, t[m].cont, RK * sizeof *out->cont);
        }
        out->seconds = 0;
        for (int m = 0; m < n; m++)
            out->seconds += t[m].seconds;
    }
    free(seen);
    /* out took table 0's nend, end_frame, ell and cont_ok. */
    t[0].nend = NULL, t[0].end_frame = NULL, t[0].ell = NULL, t[0].cont_ok = NULL;
    for (int m = 0; m < n; m++)
        av_policy_free(&t[m]);
    if (rc != 0) {
        av_policy_free(out);
        return av_error_set(err, "out of memory joining %d value tables", n);
    }
    return 0;
}

/* ==== Run time ==== */

static double dotf(const float *v, const double *alpha, int K)
{
    double s = 0;
    for (int i = 0; i < K; i++)
        s += v[i] * alpha[i];
    return s;
}

/* Σ_m mix(m) α · v^m for a vector at offset off in each table (stride apart). */
static double dotmix(const float *base, size_t stride, size_t off, const double *alpha,
                     const double *mix, int nt, int K)
{
    if (!mix)
        return dotf(base + off, alpha, K);
    double s = 0;
    for (int m = 0; m < nt; m++)
        if (mix[m] != 0)
            s += mix[m] * dotf(base + m * stride + off, alpha, K);
    return s;
}

double av_policy_value(const av_policy *pol, int b, int k, const double *alpha,
                       const double *mix)
{
    int K = pol->K;
    if (k < 0)
        return dotmix(pol->U, (size_t)pol->N * K, (size_t)b * K, alpha, mix, pol->ntables, K);
    return dotmix(pol->cont, (size_t)pol->N * E * K, ((size_t)b * E + k) * K, alpha, mix,
                  pol->ntables, K);
}

static int avoided(int b, const int *avoid, int navoid)
{
    for (int i = 0; i < navoid; i++)
        if (avoid[i] == b)
            return 1;
    return 0;
}

av_decision av_policy_decide_avoiding(const av_policy *pol, int a, int k, const double *alpha,
                                      const double *mix, const int *avoid, int navoid)
{
    long r = (long)a * E + k;
    av_decision best = {.segment = -1, .value = DBL_MAX};
    if (k + 1 < pol->nend[a] && pol->cont_ok[r])
        best = (av_decision){a, 1, k + 1, av_policy_value(pol, a, k, alpha, mix)};
    for (int64_t c = pol->row_start[r]; c < pol->row_start[r + 1]; c++) {
        int b = pol->cand[c];
        if (avoided(b, avoid, navoid))
            continue;
        double v = pol->cand_S[c] + av_policy_value(pol, b, -1, alpha, mix);
        if (v < best.value)
            best = (av_decision){b, 0, 0, v};
    }
    if (best.segment < 0 && navoid > 0)
        return av_policy_decide_avoiding(pol, a, k, alpha, mix, NULL, 0);
    return best;
}

av_decision av_policy_decide_mix(const av_policy *pol, int a, int k, const double *alpha,
                                 const double *mix)
{
    return av_policy_decide_avoiding(pol, a, k, alpha, mix, NULL, 0);
}

av_decision av_policy_decide(const av_policy *pol, int a, int k, const double *alpha)
{
    return av_policy_decide_mix(pol, a, k, alpha, NULL);
}

av_decision av_policy_start_mix(const av_policy *pol, const double *alpha, const double *mix)
{
    av_decision best = {.segment = 0, .value = DBL_MAX};
    for (int b = 0; b < pol->N; b++) {
        double v = av_policy_value(pol, b, -1, alpha, mix);
        if (v < best.value)
            best = (av_decision){b, 0, 0, v};
    }
    return best;
}

av_decision av_policy_start(const av_policy *pol, const double *alpha)
{
    return av_policy_start_mix(pol, alpha, NULL);
}

av_decision av_policy_decide_full(const av_policy *pol, const av_succ *succ, int a, int k,
                                  const double *alpha)
{
    int K = pol->K;
    long r = (long)a * E + k;
    av_decision best = {.segment = -1, .value = DBL_MAX};
    if (k + 1 < pol->nend[a])
        best = (av_decision){a, 1, k + 1, dotf(pol->cont + r * K, alpha, K)};
    for (int b = 0; b < pol->N; b++) {
        double v = (float)av_succ_switch(succ, a, k, b) + dotf(pol->U + (size_t)b * K, alpha, K);
        if (v < best.value)
            best = (av_decision){b, 0, 0, v};
    }
    return best;
}
