/* av_dpsynth: exact offline synthesis by dynamic programming (see av_dpsynth.h). */
#include "av_dpsynth.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

#define E AV_MAX_ENDPOINTS

typedef struct dp {
    const av_succ *succ;
    const int *ell;
    int N, R, T, Tmax;
    double *G;      /* N × (Tmax + 1): prefix sums of γ_τ · δ_a */
    double *B;      /* Tmax × R */
    double *M;      /* T × N: best cost of switching into a right after step τ */
    int32_t *Mpred; /* T × N: the row it came from */
} dp;

typedef struct entry { double B; int32_t row; } entry;

static int cmp_entry(const void *x, const void *y)
{
    const entry *a = x, *b = y;
    return (a->B > b->B) - (a->B < b->B);
}

/* M[τ][·]: for every target a, the cheapest finite entry ending at τ plus
 * S(entry → a). Entries are visited in increasing B; S >= 0, so the scan
 * stops once B alone reaches the best found. */
static int best_switches(dp *d, int tau, entry *buf)
{
    const double *Bt = d->B + (size_t)tau * d->R;
    int n = 0;
    for (int r = 0; r < d->R; r++)
        if (Bt[r] < DBL_MAX)
            buf[n++] = (entry){Bt[r], r};
    qsort(buf, (size_t)n, sizeof *buf, cmp_entry);
    for (int a = 0; a < d->N; a++) {
        double best = DBL_MAX;
        int32_t pred = -1;
        for (int e = 0; e < n && buf[e].B < best; e++) {
            double v = buf[e].B + av_succ_switch(d->succ, buf[e].row / E, buf[e].row % E, a);
            if (v < best) {
                best = v;
                pred = buf[e].row;
            }
        }
        d->M[(size_t)tau * d->N + a] = best;
        d->Mpred[(size_t)tau * d->N + a] = pred;
    }
    return 0;
}

static void fill_step(dp *d, int t)
{
    double *Bt = d->B + (size_t)t * d->R;
    for (int r = 0; r < d->R; r++)
        Bt[r] = DBL_MAX; /* also the unused end-point slots */
    for (int a = 0; a < d->N; a++) {
        const double *G = d->G + (size_t)a * (d->Tmax + 1);
        for (int k = 0; k < d->succ->nend[a]; k++) {
            int r = a * E + k, s0 = t - d->ell[r] + 1;
            if (s0 < 0 || s0 > d->T - 1)
                continue;
            double base;
            if (k == 0)
                base = s0 == 0 ? 0 : d->M[(size_t)(s0 - 1) * d->N + a];
            else
                base = s0 >= 1 ? d->B[(size_t)(s0 - 1) * d->R + r - 1] : DBL_MAX;
            if (base < DBL_MAX)
                Bt[r] = base + G[t + 1] - G[s0];
        }
    }
}

/* Walks back from the best final entry, one play per visit of a segment. */
static int backtrack(dp *d, int t, int r, av_play **plays, int *nplays)
{
    int cap = 64, n = 0;
    av_play *p = malloc((size_t)cap * sizeof *p);
    while (p) {
        int a = r / E, k = r % E, end = t;
        while (k > 0) { /* earlier sub-segments of the same play */
            t -= d->ell[a * E + k];
            k--;
        }
        int s0 = t - d->ell[a * E] + 1;
        if (n == cap) {
            cap *= 2;
            av_play *q = realloc(p, (size_t)cap * sizeof *p);
            if (!q)
                break;
            p = q;
        }
        int kend = r % E;
        p[n++] = (av_play){a, d->succ->lib->segments[a].first,
                           d->succ->end_frame[a * E + kend], s0,
                           end < d->T - 1 ? end : d->T - 1};
        if (s0 == 0) {
            for (int i = 0; i < n / 2; i++) { /* chronological order */
                av_play x = p[i];
                p[i] = p[n - 1 - i];
                p[n - 1 - i] = x;
            }
            *plays = p;
            *nplays = n;
            return 0;
        }
        r = d->Mpred[(size_t)(s0 - 1) * d->N + a];
        t = s0 - 1;
        if (r < 0)
            break;
    }
    free(p);
    return -1;
}

int av_dp_synthesize(const av_succ *succ, const double *delta, const int *ell, int K,
                     const double *gamma, int T, av_play **plays, int *nplays, double *cost,
                     av_error *err)
{
    *plays = NULL;
    *nplays = 0;
    if (T <= 0)
        return av_error_set(err, "nothing to synthesize: the recording has no steps");
    dp d = {.succ = succ, .ell = ell, .N = succ->lib->nsegments, .T = T};
    d.R = d.N * E;
    int lmax = 1;
    for (int r = 0; r < d.R; r++)
        lmax = ell[r] > lmax ? ell[r] : lmax;
    d.Tmax = T + lmax;
    d.G = malloc((size_t)d.N * (d.Tmax + 1) * sizeof *d.G);
    d.B = malloc((size_t)d.Tmax * d.R * sizeof *d.B);
    d.M = malloc((size_t)T * d.N * sizeof *d.M);
    d.Mpred = malloc((size_t)T * d.N * sizeof *d.Mpred);
    entry *buf = malloc((size_t)d.R * sizeof *buf);
    if (!d.G || !d.B || !d.M || !d.Mpred || !buf) {
        free(d.G); free(d.B); free(d.M); free(d.Mpred); free(buf);
        return av_error_set(err, "out of memory for a %d-step, %d-segment synthesis", T, d.N);
    }
    for (int a = 0; a < d.N; a++) {
        double *G = d.G + (size_t)a * (d.Tmax + 1);
        G[0] = 0;
        for (int t = 0; t < d.Tmax; t++) {
            double c = 0;
            if (t < T)
                for (int i = 0; i < K; i++)
                    c += gamma[(size_t)t * K + i] * delta[(size_t)a * K + i];
            G[t + 1] = G[t] + c;
        }
    }
    for (int t = 0; t < d.Tmax; t++) {
        fill_step(&d, t);
        if (t < T - 1)
            best_switches(&d, t, buf);
    }
    double best = DBL_MAX;
    int bt = -1, br = -1;
    for (int t = T - 1; t < d.Tmax; t++)
        for (int r = 0; r < d.R; r++) {
            double v = d.B[(size_t)t * d.R + r];
            if (v < best && t - ell[r] + 1 <= T - 1) {
                best = v;
                bt = t;
                br = r;
            }
        }
    int rc = bt >= 0 ? backtrack(&d, bt, br, plays, nplays) : -1;
    free(d.G); free(d.B); free(d.M); free(d.Mpred); free(buf);
    if (rc != 0)
        return av_error_set(err, "synthesis found no path (out of memory?)");
    if (cost)
        *cost = best;
    return 0;
}

double av_dp_path_cost(const av_succ *succ, const double *delta, const int *ell, int K,
                       const double *gamma, int T, const av_play *plays, int nplays)
{
    double total = 0;
    for (int p = 0; p < nplays; p++) {
        const av_play *pl = &plays[p];
        int a = pl->segment, kend = 0;
        while (succ->end_frame[a * E + kend] != pl->last_frame)
            kend++;
        int steps = 0;
        for (int k = 0; k <= kend; k++)
            steps += ell[a * E + k];
        for (int t = pl->start_step; t < pl->start_step + steps && t < T; t++)
            for (int i = 0; i < K; i++)
                total += gamma[(size_t)t * K + i] * delta[(size_t)a * K + i];
        if (p + 1 < nplays)
            total += av_succ_switch(succ, a, kend, plays[p + 1].segment);
    }
    return total;
}
