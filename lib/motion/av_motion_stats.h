/* av_motion_stats: how much a synthesized animation moves like the real one.
 *
 * The measures (lib/README.md, "Measures") on hand trajectories in the body frame
 * (av_trajectory.h): the hand-speed histogram and the Hellinger distance
 * between two of them (as in the GENEA challenge's numerical evaluation),
 * mean jerk, the largest per-frame hand jump, and beat alignment (motion
 * beats — hand-speed minima after a stroke — against audio onsets).
 */
#ifndef AV_MOTION_STATS_H
#define AV_MOTION_STATS_H

#include <stddef.h>
#include "av_trajectory.h"

#define AV_SPEED_BINS 40
#define AV_SPEED_BIN_WIDTH 0.05 /* m/s; the last bin takes everything faster */

typedef struct av_motion_stats {
    int frames;
    double seconds;
    double speed_hist[AV_SPEED_BINS]; /* per-hand speed, normalised to sum 1 */
    double mean_speed;                /* m/s, per hand */
    double mean_jerk;                 /* m/s³, per hand */
    double max_jump_m;                /* largest per-frame displacement of a hand */
} av_motion_stats;

/* Frames [first, last] of a trajectory. */
void av_motion_stats_compute(const av_traj *t, int first, int last, av_motion_stats *out);
double av_hellinger(const double *p, const double *q, int n);

/* Motion beats: times (s, from frame `first`) of local minima of the
 * (lightly smoothed) mean hand speed that follow a peak at least `rise`
 * times the minimum and above `min_peak` m/s. Returns the count; *times is
 * malloc'd. */
int av_motion_beats(const av_traj *t, int first, int last, double **times);
/* Mean over beats of exp(-d²/2σ²), d = distance to the nearest onset. */
double av_beat_alignment(const double *beats, int nbeats, const double *onsets, int nonsets,
                         double sigma);

#endif
