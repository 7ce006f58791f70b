/* av_libcompare: parameter coverage and histogram overlap (see av_libcompare.h). */
#include "av_libcompare.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double mean_of(const double *v, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += v[i];
    return s / n;
}

/* Normalised histogram of v on `bins` bins over [lo, hi]; values outside
 * count in the end bins. */
static void histogram(const double *v, int n, double lo, double hi, double *h, int bins)
{
    memset(h, 0, (size_t)bins * sizeof *h);
    double w = (hi - lo) / bins;
    for (int i = 0; i < n; i++) {
        int b = w > 0 ? (int)floor((v[i] - lo) / w) : 0;
        b = b < 0 ? 0 : b >= bins ? bins - 1 : b;
        h[b] += 1.0 / n;
    }
}

void av_values_compare(const double *cand, int nc, const double *ref, int nr,
                       av_param_compare *out)
{
    out->cand_p05 = av_quantile(cand, nc, 0.05);
    out->cand_p95 = av_quantile(cand, nc, 0.95);
    out->ref_p05 = av_quantile(ref, nr, 0.05);
    out->ref_p95 = av_quantile(ref, nr, 0.95);
    out->cand_mean = mean_of(cand, nc);
    out->ref_mean = mean_of(ref, nr);
    int inside = 0;
    for (int i = 0; i < nr; i++)
        inside += ref[i] >= out->cand_p05 && ref[i] <= out->cand_p95;
    out->coverage = (double)inside / nr;
    /* common bins over both bodies of data (1st to 99th percentiles) */
    double lo = fmin(av_quantile(cand, nc, 0.01), av_quantile(ref, nr, 0.01));
    double hi = fmax(av_quantile(cand, nc, 0.99), av_quantile(ref, nr, 0.99));
    double hc[AV_COMPARE_BINS], hr[AV_COMPARE_BINS];
    histogram(cand, nc, lo, hi, hc, AV_COMPARE_BINS);
    histogram(ref, nr, lo, hi, hr, AV_COMPARE_BINS);
    out->overlap = 0;
    for (int b = 0; b < AV_COMPARE_BINS; b++)
        out->overlap += fmin(hc[b], hr[b]);
}

static double *column(const av_library *lib, int p)
{
    double *v = malloc((size_t)(lib->nsegments > 0 ? lib->nsegments : 1) * sizeof *v);
    for (int i = 0; v && i < lib->nsegments; i++)
        v[i] = lib->segments[i].raw[p];
    return v;
}

void av_library_compare(const av_library *cand, const av_library *ref,
                        av_param_compare out[AV_NPARAMS])
{
    memset(out, 0, AV_NPARAMS * sizeof *out);
    for (int p = 0; p < AV_NPARAMS; p++) {
        double *c = column(cand, p), *r = column(ref, p);
        if (c && r && cand->nsegments > 0 && ref->nsegments > 0)
            av_values_compare(c, cand->nsegments, r, ref->nsegments, &out[p]);
        free(c);
        free(r);
    }
}
