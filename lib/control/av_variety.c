/* av_variety: distinct segments and loops in a sequence of plays (see the header). */
#include "av_variety.h"

#include <stdlib.h>

static double distinct_share(const int *seg, int from, int to)
{
    int n = to - from, distinct = 0;
    for (int i = from; i < to; i++) {
        int seen = 0;
        for (int j = from; j < i && !seen; j++)
            seen = seg[j] == seg[i];
        distinct += !seen;
    }
    return n > 0 ? (double)distinct / n : 1.0;
}

/* Windows start at every play; only windows the sequence covers count. */
static double worst_window(const int *seg, const double *t, int n, double window_s)
{
    double worst = 1.0;
    for (int i = 0, j = 0; i < n; i++) {
        while (j < n && t[j] < t[i] + window_s)
            j++;
        if (j == n && t[n - 1] < t[i] + window_s * 0.999)
            break; /* this window runs past the end */
        double s = distinct_share(seg, i, j);
        worst = s < worst ? s : worst;
    }
    return worst;
}

static void longest_loop(const int *seg, int n, int *repeats, int *period)
{
    *repeats = 1;
    *period = 0;
    for (int p = 1; p <= AV_VARIETY_MAX_PERIOD; p++) {
        int run = 0; /* plays j with seg[j] == seg[j - p], in a row */
        for (int j = p; j < n; j++) {
            run = seg[j] == seg[j - p] ? run + 1 : 0;
            int reps = 1 + run / p;
            if (reps > *repeats) {
                *repeats = reps;
                *period = p;
            }
        }
    }
}

void av_variety_measure(const int *segments, const double *start_s, int n, double window_s,
                        av_variety *out)
{
    out->plays = n;
    out->distinct_share = distinct_share(segments, 0, n);
    out->worst_window_share = n ? worst_window(segments, start_s, n, window_s) : 1.0;
    longest_loop(segments, n, &out->loop_repeats, &out->loop_period);
}
