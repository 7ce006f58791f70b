/* zeggs_fixture: ZEGGS-layout .npy motion made by the tests themselves.
 *
 * A 9-joint upper body (hips, spine, chest, right and left shoulder, elbow,
 * wrist: the ZEGGS order and parents) whose joints turn by angles the test
 * chooses, with shoulders that slide in their parent's frame as ZEGGS's
 * dropped clavicles make them; written as global positions (m) and global
 * quaternions (x, y, z, w), float64 (T, 9, 7), the way NumPy writes it. No
 * licensed data is needed to test the reader, the conversion or the tools.
 */
#ifndef ZEGGS_FIXTURE_H
#define ZEGGS_FIXTURE_H

#include "av_fk.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const int ZF_PARENT[9] = {-1, 0, 1, 2, 3, 4, 2, 6, 7};
static const double ZF_BONE[9][3] = {{0, 0, 0}, {0, .25, .02}, {0, .12, 0}, {-.15, .1, 0},
                                     {0, .28, 0}, {0, .24, 0}, {.15, .1, 0}, {0, .28, 0},
                                     {0, .24, 0}};

/* Joint j's local ZXY angles (degrees) at frame f. */
typedef void (*zf_angles_fn)(int f, int j, double *x, double *y, double *z);

static inline void zf_mat_quat(const double R[9], double q[4])
{
    double w = sqrt(fmax(0, 1 + R[0] + R[4] + R[8])) / 2;
    q[0] = (R[7] - R[5]) / (4 * w);
    q[1] = (R[2] - R[6]) / (4 * w);
    q[2] = (R[3] - R[1]) / (4 * w);
    q[3] = w;
}

/* nframes × 9 × 7 values, malloc'd. */
static inline double *zf_take(int nframes, zf_angles_fn angles)
{
    double *a = calloc((size_t)nframes * 63, sizeof *a);
    for (int f = 0; f < nframes; f++) {
        double G[9][9], P[9][3];
        for (int j = 0; j < 9; j++) {
            double L[9], x, y, z;
            angles(f, j, &x, &y, &z);
            av_rot_zxy(x, y, z, L);
            double bone[3] = {ZF_BONE[j][0], ZF_BONE[j][1], ZF_BONE[j][2]};
            if (j == 3 || j == 6)
                bone[0] += 0.03 * sin(0.2 * f); /* a sliding shoulder */
            if (ZF_PARENT[j] < 0) {
                memcpy(G[j], L, sizeof L);
                P[j][0] = 0.01 * f;
                P[j][1] = 1.0;
                P[j][2] = 0.2;
            } else {
                int p = ZF_PARENT[j];
                av_mat3_mul(G[p], L, G[j]);
                double d[3];
                av_mat3_apply(G[p], bone, d);
                for (int k = 0; k < 3; k++)
                    P[j][k] = P[p][k] + d[k];
            }
            double *row = a + ((size_t)f * 9 + j) * 7;
            memcpy(row, P[j], sizeof P[j]);
            zf_mat_quat(G[j], row + 3);
        }
    }
    return a;
}

/* The bytes of a .npy file: header dict `dict` (padded as NumPy does), then
 * `n` float64 values, then `extra` stray bytes; *len set. */
static inline unsigned char *zf_npy_bytes(const char *magic, const char *dict, const double *v,
                                          size_t n, size_t extra, size_t *len)
{
    char h[256];
    int hl = snprintf(h, sizeof h, "%s", dict);
    while ((10 + hl + 1) % 64)
        h[hl++] = ' ';
    h[hl++] = '\n';
    *len = 10 + (size_t)hl + 8 * n + extra;
    unsigned char *b = calloc(*len, 1);
    memcpy(b, magic, 6);
    b[6] = 1;
    b[8] = (unsigned char)(hl & 0xff);
    b[9] = (unsigned char)(hl >> 8);
    memcpy(b + 10, h, (size_t)hl);
    for (size_t i = 0; i < n; i++) {
        uint64_t u;
        memcpy(&u, &v[i], 8);
        for (int k = 0; k < 8; k++)
            b[10 + (size_t)hl + 8 * i + (size_t)k] = (unsigned char)(u >> (8 * k));
    }
    return b;
}

/* Writes a take of nframes as FILE.npy; exits on failure. */
static inline void zf_write(const char *path, int nframes, zf_angles_fn angles)
{
    double *a = zf_take(nframes, angles);
    char dict[128];
    snprintf(dict, sizeof dict, "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, 9, 7), }",
             nframes);
    size_t len;
    unsigned char *b = zf_npy_bytes("\x93NUMPY", dict, a, (size_t)nframes * 63, 0, &len);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(b, 1, len, f) != len || fclose(f) != 0) {
        perror(path);
        exit(1);
    }
    free(b);
    free(a);
}

#endif
