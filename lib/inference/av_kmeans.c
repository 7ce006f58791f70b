/* av_kmeans: k-means++ seeding and Lloyd iterations (see av_kmeans.h). */
#include "av_kmeans.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

static double dist2(const double *a, const double *b, int d)
{
    double s = 0;
    for (int i = 0; i < d; i++)
        s += (a[i] - b[i]) * (a[i] - b[i]);
    return s;
}

/* D² sampling: each new centre is a point drawn with weight = squared
 * distance to its nearest centre so far (dmin, kept up to date). */
static void seed_plusplus(const double *x, int n, int d, int k, av_rng *rng, double *centres,
                          double *dmin)
{
    int first = av_rng_int(rng, n);
    memcpy(centres, x + (size_t)first * d, (size_t)d * sizeof *x);
    for (int i = 0; i < n; i++)
        dmin[i] = dist2(x + (size_t)i * d, centres, d);
    for (int c = 1; c < k; c++) {
        double total = 0;
        for (int i = 0; i < n; i++)
            total += dmin[i];
        int pick = av_rng_int(rng, n);
        if (total > 0) {
            double u = av_rng_uniform(rng) * total, acc = 0;
            for (int i = 0; i < n; i++) {
                acc += dmin[i];
                if (acc > u) {
                    pick = i;
                    break;
                }
            }
        }
        double *cc = centres + (size_t)c * d;
        memcpy(cc, x + (size_t)pick * d, (size_t)d * sizeof *x);
        for (int i = 0; i < n; i++) {
            double e = dist2(x + (size_t)i * d, cc, d);
            if (e < dmin[i])
                dmin[i] = e;
        }
    }
}

/* Assigns every point to its nearest centre; returns how many changed. */
static int assign_points(const double *x, int n, int d, int k, const double *centres,
                         int *assign, double *dmin)
{
    int changed = 0;
    for (int i = 0; i < n; i++) {
        int best = 0;
        double bd = DBL_MAX;
        for (int c = 0; c < k; c++) {
            double e = dist2(x + (size_t)i * d, centres + (size_t)c * d, d);
            if (e < bd) {
                bd = e;
                best = c;
            }
        }
        dmin[i] = bd;
        if (assign[i] != best) {
            assign[i] = best;
            changed++;
        }
    }
    return changed;
}

static void update_centres(const double *x, int n, int d, int k, const int *assign,
                           double *centres, int *count, double *dmin)
{
    memset(centres, 0, (size_t)k * d * sizeof *centres);
    memset(count, 0, (size_t)k * sizeof *count);
    for (int i = 0; i < n; i++) {
        count[assign[i]]++;
        for (int j = 0; j < d; j++)
            centres[(size_t)assign[i] * d + j] += x[(size_t)i * d + j];
    }
    for (int c = 0; c < k; c++) {
        if (count[c] > 0) {
            for (int j = 0; j < d; j++)
                centres[(size_t)c * d + j] /= count[c];
            continue;
        }
        int far = 0; /* empty: take the worst-served point */
        for (int i = 1; i < n; i++)
            if (dmin[i] > dmin[far])
                far = i;
        memcpy(centres + (size_t)c * d, x + (size_t)far * d, (size_t)d * sizeof *x);
        dmin[far] = 0;
    }
}

int av_kmeans(const double *x, int n, int d, int k, int iters, av_rng *rng, double *centres,
              int *assign)
{
    if (k < 1 || n < k || d < 1)
        return -1;
    double *dmin = malloc((size_t)n * sizeof *dmin);
    int *own = assign ? NULL : malloc((size_t)n * sizeof *own);
    int *count = malloc((size_t)k * sizeof *count);
    int *as = assign ? assign : own;
    if (!dmin || !count || !as) {
        free(dmin);
        free(own);
        free(count);
        return -1;
    }
    seed_plusplus(x, n, d, k, rng, centres, dmin);
    for (int i = 0; i < n; i++)
        as[i] = -1;
    for (int it = 0; it < iters; it++) {
        if (assign_points(x, n, d, k, centres, as, dmin) == 0 && it > 0)
            break;
        update_centres(x, n, d, k, as, centres, count, dmin);
    }
    assign_points(x, n, d, k, centres, as, dmin);
    free(dmin);
    free(own);
    free(count);
    return 0;
}
