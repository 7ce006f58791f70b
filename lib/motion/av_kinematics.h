/* av_kinematics: velocities, speeds and the six kinematic parameters.
 *
 * The inference layer never sees poses, only six numbers per gesture phase
 * (lib/README.md, "Motion"; paper §5.1): temporal extent T, spatial extent D, velocity V,
 * acceleration A, curvature C and height H, each on a log scale and z-scored
 * over the training corpus (W, B). This module computes them from an
 * av_traj, along with the mean hand speed that segmentation runs on.
 *
 * With E effectors instead of two hands, norms of the 3E-vectors are scaled by
 * sqrt(2/E) and heights by 2/E, so a two-handed figure and an eight-tentacled
 * one land on the same scale (lib/README.md, "Motion", the parameters).
 */
#ifndef AV_KINEMATICS_H
#define AV_KINEMATICS_H

#include "av_trajectory.h"

enum { AV_P_T, AV_P_D, AV_P_V, AV_P_A, AV_P_C, AV_P_H, AV_NPARAMS };

/* "temporal_extent", "spatial_extent", "velocity", "acceleration", "curvature", "height" */
extern const char *const av_param_names[AV_NPARAMS];

#define AV_KIN_EPSILON 1e-3      /* inside every log, in SI units */
#define AV_KIN_CURV_MIN_SPEED 0.05 /* m/s: below it a direction is noise */

typedef struct av_kin {
    int n, neff;
    double dt;
    double *p, *v, *a;  /* n × neff × 3: lightly smoothed position, its derivatives */
    double *speed;      /* n: mean effector speed s_i (m/s), unsmoothed */
    double *height;     /* n: sum of the hand heights h_i (m), scaled to two hands */
} av_kin;

/* `smooth_sigma_s`: Gaussian smoothing of positions before differencing
 * (0 = none; default AV_KIN_SMOOTH_SIGMA). */
#define AV_KIN_SMOOTH_SIGMA 0.02
int av_kin_compute(const av_traj *traj, double smooth_sigma_s, av_kin *kin, av_error *err);
void av_kin_free(av_kin *kin);

/* Raw (log-scale, not normalised) parameters of frames first..last inclusive. */
void av_kin_params_raw(const av_kin *kin, int first, int last, double h_rest,
                       double out[AV_NPARAMS]);

/* z-scoring: param = W · raw + B. */
typedef struct av_norm {
    double h_rest;            /* low reference height (m), see lib/README.md, "Motion" */
    double W[AV_NPARAMS], B[AV_NPARAMS];
} av_norm;

/* W, B so that `raw` (n × 6) gets mean 0 and std 1 per parameter. */
void av_norm_fit(const double *raw, int n, av_norm *norm);
void av_norm_apply(const av_norm *norm, const double raw[AV_NPARAMS],
                   double out[AV_NPARAMS]);

/* Gaussian smoothing of n samples spaced `stride` apart, edges clamped. */
void av_smooth_gaussian(const double *in, double *out, int n, int stride, double sigma);
/* Centred moving average over `width` samples (odd), edges shrink the window. */
void av_smooth_box(const double *in, double *out, int n, int width);
/* The q-quantile (0..1) of n values; reorders a copy. */
double av_quantile(const double *v, int n, double q);

#endif
