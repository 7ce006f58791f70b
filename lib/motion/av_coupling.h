/* av_coupling: does the motion follow the speech? Hand speed against loudness.
 *
 * The point of a gesture controller is motion "synchronized with the rhythm
 * and intensity of the speech" (paper §1). This is the measure the project
 * holds itself to (lib/README.md, "Measures"), computed exactly as the data
 * README states it for the real takes, so figures are comparable:
 *   - hand speed: per motion frame, the mean over the two hands of their
 *     speed (m/s), positions from forward kinematics with the root's
 *     horizontal travel subtracted (no yaw removal);
 *   - loudness: 20·log10 of the RMS of the speech over each motion frame,
 *     floored at −60 dB;
 *   - both smoothed by a 0.5 s moving average; r = Pearson correlation at
 *     lag 0 over the frames both cover;
 *   - the null: r after circular shifts of the motion by 5 s, 7 s, ...
 *     up to (length − 5 s), 2 s apart; its mean and standard deviation say
 *     how far above chance r is (z = (r − mean) / sd).
 */
#ifndef AV_COUPLING_H
#define AV_COUPLING_H

#include <stddef.h>
#include "av_bvh.h"
#include "av_error.h"

#define AV_COUPLING_SMOOTH_S 0.5
#define AV_COUPLING_FLOOR_DB -60.0

typedef struct av_coupling {
    int frames;          /* frames compared */
    double r;            /* Pearson r at lag 0 */
    double null_mean, null_sd;
    int null_shifts;     /* circular shifts in the null (0: too short for one) */
    double z;            /* (r − null_mean) / null_sd; NAN without a null */
} av_coupling;

/* Hand speed (m/s) per frame of a BVH (n = its frames; speed[0] repeats
 * speed[1]); the hands are found by name (av_find_hands). */
int av_coupling_hand_speed(const av_bvh *b, const char *name, double **speed, av_error *err);
/* Loudness (dB) of mono PCM over `nframes` frames of `frame_time` s each;
 * frames past the end of the audio are at the floor. */
void av_coupling_loudness(const float *pcm, size_t n, int rate, double frame_time, int nframes,
                          double *db);
/* The whole measure on two per-frame series of equal length n. */
void av_coupling_measure(const double *speed, const double *db, int n, double frame_time,
                         av_coupling *out);
/* Convenience: a BVH and the speech (PCM at rate) that goes with it. */
int av_coupling_of(const av_bvh *b, const char *name, const float *pcm, size_t n, int rate,
                   av_coupling *out, av_error *err);
/* Pearson r of two series (NAN when one is constant). */
double av_pearson(const double *a, const double *b, int n);
/* The centred moving average over w samples (w odd is symmetric), in place
 * into out (out may not alias x). */
void av_moving_average(const double *x, int n, int w, double *out);

#endif
