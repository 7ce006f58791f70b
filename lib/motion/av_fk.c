/* av_fk: forward kinematics (see av_fk.h). */
#include "av_fk.h"

#include <math.h>
#include <string.h>

void av_rot_axis(int axis, double deg, double R[9])
{
    double a = deg * (M_PI / 180.0), c = cos(a), s = sin(a);
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, I, sizeof I);
    switch (axis) {
    case 0: R[4] = c; R[5] = -s; R[7] = s; R[8] = c; break;
    case 1: R[0] = c; R[2] = s; R[6] = -s; R[8] = c; break;
    default: R[0] = c; R[1] = -s; R[3] = s; R[4] = c; break;
    }
}

void av_rot_axis_angle(const double u[3], double deg, double R[9])
{
    double a = deg * (M_PI / 180.0), c = cos(a), s = sin(a), C = 1 - c;
    double x = u[0], y = u[1], z = u[2];
    double M[9] = {c + x * x * C,     x * y * C - z * s, x * z * C + y * s,
                   y * x * C + z * s, c + y * y * C,     y * z * C - x * s,
                   z * x * C - y * s, z * y * C + x * s, c + z * z * C};
    memcpy(R, M, sizeof M);
}

void av_rot_euler(const char order[3], double x, double y, double z, double R[9])
{
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double deg[3] = {x, y, z}, A[9];
    memcpy(R, I, sizeof I);
    for (int k = 0; k < 3; k++) {
        int axis = order[k] - 'X';
        av_rot_axis(axis, deg[axis], A);
        av_mat3_mul(R, A, R);
    }
}

void av_rot_zxy(double x, double y, double z, double R[9])
{
    av_rot_euler("ZXY", x, y, z, R);
}

void av_euler_zxy(const double R[9], double *x, double *y, double *z)
{
    /* R[7] = sin x, R[1] = -sin z cos x, R[4] = cos z cos x,
     * R[6] = -cos x sin y, R[8] = cos x cos y */
    double s = R[7] > 1 ? 1 : R[7] < -1 ? -1 : R[7];
    *x = asin(s) * (180.0 / M_PI);
    *z = atan2(-R[1], R[4]) * (180.0 / M_PI);
    *y = atan2(-R[6], R[8]) * (180.0 / M_PI);
}

void av_mat3_mul(const double A[9], const double B[9], double out[9])
{
    double t[9];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            t[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
    memcpy(out, t, sizeof t);
}

void av_mat3_apply(const double R[9], const double v[3], double out[3])
{
    double t[3];
    for (int r = 0; r < 3; r++)
        t[r] = R[3 * r] * v[0] + R[3 * r + 1] * v[1] + R[3 * r + 2] * v[2];
    memcpy(out, t, sizeof t);
}

void av_fk_local_rotation(const av_bvh_joint *j, const double *row, double R[9])
{
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, I, sizeof I);
    if (!row)
        return;
    for (int c = 0; c < j->nchannels; c++) {
        int ch = j->channel[c];
        if (ch >= AV_CH_XROT) {
            double A[9];
            av_rot_axis(ch - AV_CH_XROT, row[j->first_channel + c], A);
            av_mat3_mul(R, A, R);
        }
    }
}

static void local_translation(const av_bvh_joint *j, const double *row, double t[3])
{
    memcpy(t, j->offset, 3 * sizeof *t);
    if (!row)
        return;
    for (int c = 0; c < j->nchannels; c++)
        if (j->channel[c] <= AV_CH_ZPOS)
            t[j->channel[c]] = row[j->first_channel + c];
}

void av_fk_frame(const av_bvh *b, int frame, double (*pos)[3], double (*rot)[9])
{
    const double *row = (frame >= 0 && b->nchannels > 0)
                            ? b->motion + (size_t)frame * (size_t)b->nchannels : NULL;
    for (int i = 0; i < b->njoints; i++) {
        const av_bvh_joint *j = &b->joints[i];
        double R[9], t[3];
        av_fk_local_rotation(j, row, R);
        local_translation(j, row, t);
        if (j->parent < 0) {
            memcpy(pos[i], t, sizeof t);
            memcpy(rot[i], R, sizeof R);
            continue;
        }
        /* Parents precede children, so their globals are ready. */
        double d[3];
        av_mat3_apply(rot[j->parent], t, d);
        for (int k = 0; k < 3; k++)
            pos[i][k] = pos[j->parent][k] + d[k];
        av_mat3_mul(rot[j->parent], R, rot[i]);
    }
}
