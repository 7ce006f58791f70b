/* av_segment: phase segmentation on mean hand speed (see av_segment.h). */
#include "av_segment.h"
#include "av_kinematics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int span_len(const av_span *s) { return s->last - s->first + 1; }

/* Repeatedly absorbs the shortest too-short phase into its shorter neighbour. */
static int merge_short(av_span *s, int n, int min_frames)
{
    while (n > 1) {
        int worst = -1;
        for (int i = 0; i < n; i++)
            if (span_len(&s[i]) < min_frames && (worst < 0 || span_len(&s[i]) < span_len(&s[worst])))
                worst = i;
        if (worst < 0)
            break;
        int into;
        if (worst == 0)
            into = 1;
        else if (worst == n - 1)
            into = n - 2;
        else
            into = span_len(&s[worst - 1]) <= span_len(&s[worst + 1]) ? worst - 1 : worst + 1;
        int lo = into < worst ? into : worst;
        av_span merged = {s[lo].first, s[lo + 1].last,
                          span_len(&s[into]) >= span_len(&s[worst]) ? s[into].active
                                                                    : s[worst].active};
        s[lo] = merged;
        memmove(&s[lo + 1], &s[lo + 2], (size_t)(n - lo - 2) * sizeof *s);
        n--;
        /* Neighbours with the same label are one phase. */
        for (int i = 0; i + 1 < n; i++) {
            if (s[i].active == s[i + 1].active) {
                s[i].last = s[i + 1].last;
                memmove(&s[i + 1], &s[i + 2], (size_t)(n - i - 2) * sizeof *s);
                n--;
                i--;
            }
        }
    }
    return n;
}

int av_segment_phases(const double *speed, int n, double dt, const av_seg_options *opt,
                      av_span **out, int *nout, double *tau_out, av_error *err)
{
    av_seg_options def = AV_SEG_OPTIONS_DEFAULT;
    if (!opt)
        opt = &def;
    *out = NULL;
    *nout = 0;
    if (n <= 0)
        return 0;
    double *sm = malloc((size_t)n * sizeof *sm);
    if (!sm)
        return av_error_set(err, "out of memory segmenting %d frames", n);
    int width = (int)lround(opt->smooth_s / dt);
    av_smooth_box(speed, sm, n, width | 1);
    double tau = opt->threshold > 0 ? opt->threshold
                                    : opt->threshold_fraction * av_quantile(sm, n, 0.5);
    if (tau_out)
        *tau_out = tau;

    /* Runs of frames on the same side of τ; holds may split into several. */
    int min_frames = (int)ceil(opt->min_s / dt - 1e-9);
    int max_hold = (int)floor(opt->max_hold_s / dt + 1e-9);
    if (min_frames < 1)
        min_frames = 1;
    if (max_hold < min_frames)
        max_hold = min_frames;
    av_span *s = malloc((size_t)n * sizeof *s);
    if (!s) {
        free(sm);
        return av_error_set(err, "out of memory segmenting %d frames", n);
    }
    int ns = 0;
    for (int i = 0; i < n; i++) {
        int act = sm[i] >= tau;
        if (ns == 0 || s[ns - 1].active != act)
            s[ns++] = (av_span){i, i, act};
        else
            s[ns - 1].last = i;
    }
    free(sm);
    ns = merge_short(s, ns, min_frames);

    /* Split long holds into equal pieces no longer than max_hold. */
    int extra = 0;
    for (int i = 0; i < ns; i++)
        if (!s[i].active && span_len(&s[i]) > max_hold)
            extra += (span_len(&s[i]) + max_hold - 1) / max_hold - 1;
    av_span *r = malloc((size_t)(ns + extra) * sizeof *r);
    if (!r) {
        free(s);
        return av_error_set(err, "out of memory segmenting %d frames", n);
    }
    int nr = 0;
    for (int i = 0; i < ns; i++) {
        int len = span_len(&s[i]);
        int pieces = (!s[i].active && len > max_hold) ? (len + max_hold - 1) / max_hold : 1;
        for (int k = 0; k < pieces; k++) {
            int a = s[i].first + (int)((long)len * k / pieces);
            int b = s[i].first + (int)((long)len * (k + 1) / pieces) - 1;
            r[nr++] = (av_span){a, b, s[i].active};
        }
    }
    free(s);
    *out = r;
    *nout = nr;
    return 0;
}

void av_interruption_frames(int first, int last, int out[AV_NINTERRUPT])
{
    int len = last - first;
    for (int k = 0; k < AV_NINTERRUPT; k++)
        out[k] = first + (int)lround((double)len * (k + 1) / (AV_NINTERRUPT + 1));
}
