/* av_zeggs: ZEGGS motion arrays as BVH skeletons (see av_zeggs.h). */
#include "av_zeggs.h"
#include "av_fk.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const JOINT_NAME[AV_ZEGGS_JOINTS] = {
    "Hips", "Spine", "Spine2", "RightArm", "RightForeArm", "RightHand",
    "LeftArm", "LeftForeArm", "LeftHand",
};
static const int JOINT_PARENT[AV_ZEGGS_JOINTS] = {-1, 0, 1, 2, 3, 4, 2, 6, 7};

/* ==== Reading one frame ==== */

static const double *joint_at(const av_npy *a, int frame, int j)
{
    return a->data + ((size_t)frame * AV_ZEGGS_JOINTS + (size_t)j) * 7;
}

/* Row-major rotation matrix of a unit quaternion (x, y, z, w). */
static void quat_matrix(const double q[4], double R[9])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    double x = q[0] / n, y = q[1] / n, z = q[2] / n, w = q[3] / n;
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - z * w);     R[2] = 2 * (x * z + y * w);
    R[3] = 2 * (x * y + z * w);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - x * w);
    R[6] = 2 * (x * z - y * w);     R[7] = 2 * (y * z + x * w);     R[8] = 1 - 2 * (x * x + y * y);
}

static void transpose(const double R[9], double T[9])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            T[3 * c + r] = R[3 * r + c];
}

/* The bone vector of joint j (j > 0) at one frame, in its parent's frame. */
static void bone_in_parent(const av_npy *a, int frame, int j, double out[3])
{
    const double *p = joint_at(a, frame, j), *pp = joint_at(a, frame, JOINT_PARENT[j]);
    double Rp[9], Rt[9], d[3] = {p[0] - pp[0], p[1] - pp[1], p[2] - pp[2]};
    quat_matrix(pp + 3, Rp);
    transpose(Rp, Rt);
    av_mat3_apply(Rt, d, out);
}

static int check_values(const av_npy *a, const char *name, av_error *err)
{
    if (a->ndim != 3 || a->shape[1] != AV_ZEGGS_JOINTS || a->shape[2] != 7)
        return av_error_set(err, "%s: not a ZEGGS motion array: shape must be (T, 9, 7) "
                            "(9 joints x position + quaternion)", name);
    if (a->shape[0] < 2)
        return av_error_set(err, "%s: fewer than 2 frames", name);
    for (size_t i = 0; i < a->count; i++)
        if (!isfinite(a->data[i]))
            return av_error_set(err, "%s: frame %zu: a value that is not a finite number", name,
                                i / (AV_ZEGGS_JOINTS * 7));
    for (long f = 0; f < a->shape[0]; f++)
        for (int j = 0; j < AV_ZEGGS_JOINTS; j++) {
            const double *q = joint_at(a, (int)f, j) + 3;
            double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            if (fabs(n - 1) > 0.1)
                return av_error_set(err, "%s: frame %ld, joint %s: rotation quaternion of length "
                                    "%.3g, not a unit quaternion", name, f, JOINT_NAME[j], n);
        }
    return 0;
}

/* ==== The skeleton ==== */

static void mean_offsets(const av_npy *a, double off[AV_ZEGGS_JOINTS][3])
{
    memset(off, 0, sizeof(double) * AV_ZEGGS_JOINTS * 3);
    int T = (int)a->shape[0];
    for (int f = 0; f < T; f++)
        for (int j = 1; j < AV_ZEGGS_JOINTS; j++) {
            double b[3];
            bone_in_parent(a, f, j, b);
            for (int k = 0; k < 3; k++)
                off[j][k] += b[k] / T;
        }
}

/* Per joint, the largest distance between its bone vector at some frame and
 * the mean one. */
static void bone_spread(const av_npy *a, const double off[AV_ZEGGS_JOINTS][3],
                        double spread[AV_ZEGGS_JOINTS])
{
    memset(spread, 0, sizeof(double) * AV_ZEGGS_JOINTS);
    for (long f = 0; f < a->shape[0]; f++)
        for (int j = 1; j < AV_ZEGGS_JOINTS; j++) {
            double b[3];
            bone_in_parent(a, (int)f, j, b);
            double d = sqrt((b[0] - off[j][0]) * (b[0] - off[j][0]) +
                            (b[1] - off[j][1]) * (b[1] - off[j][1]) +
                            (b[2] - off[j][2]) * (b[2] - off[j][2]));
            spread[j] = d > spread[j] ? d : spread[j];
        }
}

double av_zeggs_offset_spread(const av_npy *a)
{
    double off[AV_ZEGGS_JOINTS][3], spread[AV_ZEGGS_JOINTS], worst = 0;
    mean_offsets(a, off);
    bone_spread(a, off, spread);
    for (int j = 0; j < AV_ZEGGS_JOINTS; j++)
        worst = spread[j] > worst ? spread[j] : worst;
    return worst;
}

static void set_channels(av_bvh_joint *j, int with_position, int *col)
{
    static const uint8_t POS[3] = {AV_CH_XPOS, AV_CH_YPOS, AV_CH_ZPOS};
    static const uint8_t ZXY[3] = {AV_CH_ZROT, AV_CH_XROT, AV_CH_YROT};
    j->nchannels = 0;
    j->first_channel = *col;
    if (with_position)
        for (int k = 0; k < 3; k++)
            j->channel[j->nchannels++] = POS[k];
    for (int k = 0; k < 3; k++)
        j->channel[j->nchannels++] = ZXY[k];
    *col += j->nchannels;
}

/* Joints in BVH depth-first order: the ZEGGS order already is one (each
 * arm's chain follows the chest), then an End Site after each wrist. */
static int build_skeleton(const double off[AV_ZEGGS_JOINTS][3], const int moving[AV_ZEGGS_JOINTS],
                          av_bvh *b)
{
    static const int ORDER[] = {0, 1, 2, 3, 4, 5, -5, 6, 7, 8, -8}; /* -j: End Site of j */
    int n = (int)(sizeof ORDER / sizeof ORDER[0]);
    b->joints = calloc((size_t)n, sizeof *b->joints);
    if (!b->joints)
        return -1;
    int index_of[AV_ZEGGS_JOINTS], col = 0;
    for (int i = 0; i < n; i++) {
        av_bvh_joint *j = &b->joints[i];
        int z = ORDER[i] >= 0 ? ORDER[i] : -ORDER[i];
        b->njoints = i + 1;
        if (ORDER[i] >= 0) {
            index_of[z] = i;
            j->name = strdup(JOINT_NAME[z]);
            j->parent = z == 0 ? -1 : index_of[JOINT_PARENT[z]];
            memcpy(j->offset, off[z], sizeof j->offset);
            for (int k = 0; k < 3; k++)
                j->offset[k] *= 100; /* m -> cm */
            set_channels(j, moving[z], &col);
        } else {
            size_t len = strlen(JOINT_NAME[z]) + 5;
            j->name = malloc(len);
            if (j->name)
                snprintf(j->name, len, "%s_End", JOINT_NAME[z]);
            j->parent = index_of[z];
            j->is_end_site = 1;
            for (int k = 0; k < 3; k++)
                j->offset[k] = 25 * off[z][k]; /* a quarter of the forearm, in cm */
        }
        if (!j->name)
            return -1;
    }
    b->nchannels = col;
    return 0;
}

/* ==== The motion ==== */

static void write_frame(const av_npy *a, int f, const av_bvh *b, double *row)
{
    double R[AV_ZEGGS_JOINTS][9];
    for (int z = 0; z < AV_ZEGGS_JOINTS; z++)
        quat_matrix(joint_at(a, f, z) + 3, R[z]);
    for (int i = 0; i < b->njoints; i++) {
        const av_bvh_joint *j = &b->joints[i];
        if (j->is_end_site)
            continue;
        int z = 0;
        while (strcmp(JOINT_NAME[z], j->name) != 0)
            z++;
        double L[9], Pt[9];
        if (JOINT_PARENT[z] < 0) {
            memcpy(L, R[z], sizeof L);
        } else {
            transpose(R[JOINT_PARENT[z]], Pt);
            av_mat3_mul(Pt, R[z], L);
        }
        double *out = row + j->first_channel;
        if (j->nchannels == 6) {
            double p[3];
            if (z == 0)
                memcpy(p, joint_at(a, f, 0), sizeof p);
            else
                bone_in_parent(a, f, z, p);
            for (int k = 0; k < 3; k++)
                *out++ = 100 * p[k];
        }
        double x, y, zr;
        av_euler_zxy(L, &x, &y, &zr);
        out[0] = zr;
        out[1] = x;
        out[2] = y;
    }
}

int av_zeggs_to_bvh(const av_npy *a, const char *name, av_bvh *b, av_error *err)
{
    memset(b, 0, sizeof *b);
    if (check_values(a, name, err) != 0)
        return -1;
    double off[AV_ZEGGS_JOINTS][3], spread[AV_ZEGGS_JOINTS];
    int moving[AV_ZEGGS_JOINTS];
    mean_offsets(a, off);
    bone_spread(a, off, spread);
    for (int z = 0; z < AV_ZEGGS_JOINTS; z++)
        moving[z] = z == 0 || spread[z] > AV_ZEGGS_RIGID_M;
    if (build_skeleton(off, moving, b) != 0) {
        av_bvh_free(b);
        return av_error_set(err, "%s: out of memory", name);
    }
    b->nframes = (int)a->shape[0];
    b->frame_time = 1.0 / AV_ZEGGS_FPS;
    b->motion = malloc((size_t)b->nframes * (size_t)b->nchannels * sizeof *b->motion);
    if (!b->motion) {
        av_bvh_free(b);
        return av_error_set(err, "%s: out of memory", name);
    }
    for (int f = 0; f < b->nframes; f++)
        write_frame(a, f, b, b->motion + (size_t)f * (size_t)b->nchannels);
    return 0;
}

int av_zeggs_load(av_bvh *out, const char *path, av_error *err)
{
    av_npy a;
    memset(out, 0, sizeof *out);
    if (av_npy_load(&a, path, err) != 0)
        return -1;
    int rc = av_zeggs_to_bvh(&a, path, out, err);
    av_npy_free(&a);
    return rc;
}
