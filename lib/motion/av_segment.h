/* av_segment: cutting a clip into gesture phases.
 *
 * Gesture units are made of active phases (strokes, retractions) and passive
 * ones (holds); the boundaries show in the hands' mean speed (paper §5.1;
 * lib/README.md, "Motion"). The mean speed, smoothed over ~0.1 s, is cut where it crosses
 * a threshold τ; phases shorter than ~0.1 s are merged away and holds longer
 * than ~2 s are split, so that every phase is a usable motion segment. The
 * phases cover the clip without gaps or overlaps.
 */
#ifndef AV_SEGMENT_H
#define AV_SEGMENT_H

#include "av_error.h"

typedef struct av_seg_options {
    double threshold;          /* τ in m/s; <= 0: threshold_fraction × median speed */
    double threshold_fraction; /* default 0.8 */
    double smooth_s;           /* speed smoothing window, default 0.1 s */
    double min_s;              /* shortest phase, default 0.1 s */
    double max_hold_s;         /* longest hold, default 2.0 s */
} av_seg_options;

#define AV_SEG_OPTIONS_DEFAULT {0.0, 0.8, 0.1, 0.1, 2.0}

typedef struct av_span {
    int first, last;  /* frames, inclusive */
    int active;       /* 1: speed above τ (stroke, retraction); 0: hold */
} av_span;

/* Segments n frames of mean hand speed (m/s, unsmoothed) sampled every dt s.
 * Returns the threshold used in *tau_out (if not NULL). */
int av_segment_phases(const double *speed, int n, double dt, const av_seg_options *opt,
                      av_span **spans, int *nspans, double *tau_out, av_error *err);

/* The AV_NINTERRUPT interruption frames of a phase: uniform inside it. */
#define AV_NINTERRUPT 3
void av_interruption_frames(int first, int last, int out[AV_NINTERRUPT]);

#endif
