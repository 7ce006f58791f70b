/* av_fk: forward kinematics of a BVH skeleton.
 *
 * Turns one frame of channel values into the global position and orientation
 * of every joint (End Sites included), following the conventions stated in
 * av_bvh.h. Everything downstream (hand trajectories, pose distances, the
 * renderer) sees the skeleton through this one function.
 */
#ifndef AV_FK_H
#define AV_FK_H

#include "av_bvh.h"

/* Local rotation matrix (row-major 3×3) of a joint at one frame. */
void av_fk_local_rotation(const av_bvh_joint *j, const double *row, double R[9]);

/* Global positions pos[njoints][3] and global rotations rot[njoints][9]
 * (row-major; both arrays supplied by the caller) for frame `frame`. A negative frame gives the
 * rest pose (offsets only, no channels). */
void av_fk_frame(const av_bvh *bvh, int frame, double (*pos)[3], double (*rot)[9]);

/* Rotation about one axis (0 = X, 1 = Y, 2 = Z) by `deg` degrees. */
void av_rot_axis(int axis, double deg, double R[9]);
/* Rotation by `deg` degrees about a unit axis (Rodrigues). */
void av_rot_axis_angle(const double axis[3], double deg, double R[9]);
/* The rotation of three channels in `order` (e.g. "ZXY": R = Rz Rx Ry), from
 * the X, Y and Z angles in degrees. */
void av_rot_euler(const char order[3], double x, double y, double z, double R[9]);
/* R = Rz(z) Rx(x) Ry(y) (a ZXY joint's local rotation), and its inverse
 * (x in [-90, 90]); angles in degrees. */
void av_rot_zxy(double x, double y, double z, double R[9]);
void av_euler_zxy(const double R[9], double *x, double *y, double *z);
void av_mat3_mul(const double A[9], const double B[9], double out[9]);
void av_mat3_apply(const double R[9], const double v[3], double out[3]);

#endif
