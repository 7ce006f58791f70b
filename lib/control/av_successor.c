/* av_successor: D_seg, D_s-p, D_int and the end points (see av_successor.h). */
#include "av_successor.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Which joints a pose comparison uses ==== */

/* The effectors and the two joints above each, in clip 0's skeleton, when
 * every clip shares it; otherwise the effectors alone (always comparable). */
static int compared_joints(const av_library *lib, int *joints, int cap)
{
    const av_clip *c0 = &lib->clips[0];
    int same = 1;
    for (int i = 1; i < lib->nclips && same; i++) {
        const av_clip *c = &lib->clips[i];
        same = c->njoints == c0->njoints && c->neff == c0->neff &&
               memcmp(c->joint_parent, c0->joint_parent, (size_t)c->njoints * sizeof(int)) == 0;
    }
    int n = 0;
    for (int e = 0; e < c0->neff; e++) {
        int j = c0->effector[e];
        for (int up = 0; up < (same ? 3 : 1) && j >= 0 && n < cap; up++) {
            int dup = 0;
            for (int q = 0; q < n; q++)
                dup |= joints[q] == j;
            if (!dup)
                joints[n++] = j;
            j = c0->joint_parent[j];
        }
    }
    return same ? n : -n; /* negative: effector slots, not joint indices */
}

static void pose_feature(const av_library *lib, int clip, int frame, const int *joints, int nj,
                         int by_effector, float *out)
{
    const av_clip *c = &lib->clips[clip];
    const float *pose = c->pose + (size_t)frame * c->pose_dim;
    for (int q = 0; q < nj; q++) {
        int j = by_effector ? c->effector[q] : joints[q];
        memcpy(out + 3 * q, pose + 3 * j, 3 * sizeof *out);
    }
}

static double pose_distance(const float *a, const float *b, int fdim)
{
    double acc = 0;
    for (int q = 0; q < fdim; q += 3) {
        double dx = a[q] - b[q], dy = a[q + 1] - b[q + 1], dz = a[q + 2] - b[q + 2];
        acc += sqrt(dx * dx + dy * dy + dz * dz);
    }
    return fdim ? acc / (fdim / 3) : 0;
}

/* ==== Set-up ==== */

static int end_points(const av_lib_segment *g, int *frames)
{
    int n = 0;
    for (int k = 0; k < AV_NINTERRUPT; k++) {
        int f = g->interrupt[k];
        if (f > g->first && f < g->last && (n == 0 || f > frames[n - 1]))
            frames[n++] = f;
    }
    frames[n++] = g->last;
    return n;
}

int av_succ_init(av_succ *s, const av_library *lib, const av_succ_params *p, av_error *err)
{
    memset(s, 0, sizeof *s);
    av_succ_params def = AV_SUCC_DEFAULTS;
    s->lib = lib;
    s->p = p ? *p : def;
    if (lib->nclips == 0 || lib->nsegments == 0)
        return av_error_set(err, "library '%s' has no segments", lib->name);
    int *joints = s->joints;
    int nj = compared_joints(lib, joints, 3 * AV_MAX_EFFECTORS);
    int by_effector = nj < 0;
    nj = abs(nj);
    s->by_effector = by_effector;
    s->fdim = 3 * nj;
    int N = lib->nsegments;
    s->nend = malloc((size_t)N * sizeof *s->nend);
    s->end_frame = malloc((size_t)N * AV_MAX_ENDPOINTS * sizeof *s->end_frame);
    s->first_pose = malloc((size_t)N * s->fdim * sizeof *s->first_pose);
    s->end_pose = malloc((size_t)N * AV_MAX_ENDPOINTS * s->fdim * sizeof *s->end_pose);
    if (!s->nend || !s->end_frame || !s->first_pose || !s->end_pose) {
        av_succ_free(s);
        return av_error_set(err, "out of memory for %d segments' transition costs", N);
    }
    for (int a = 0; a < N; a++) {
        const av_lib_segment *g = &lib->segments[a];
        int *ef = s->end_frame + a * AV_MAX_ENDPOINTS;
        s->nend[a] = end_points(g, ef);
        pose_feature(lib, g->clip, g->first, joints, nj, by_effector,
                     s->first_pose + (size_t)a * s->fdim);
        for (int k = 0; k < s->nend[a]; k++)
            pose_feature(lib, g->clip, ef[k], joints, nj, by_effector,
                         s->end_pose + ((size_t)a * AV_MAX_ENDPOINTS + k) * s->fdim);
    }
    return 0;
}

void av_succ_free(av_succ *s)
{
    free(s->nend);
    free(s->end_frame);
    free(s->first_pose);
    free(s->end_pose);
    memset(s, 0, sizeof *s);
}

/* ==== Costs ==== */

double av_succ_dseg(const av_succ *s, int a, int b)
{
    const av_lib_segment *x = &s->lib->segments[a], *y = &s->lib->segments[b];
    return s->p.w_length * fabs(x->raw[AV_P_T] - y->raw[AV_P_T]) +
           s->p.w_pose * pose_distance(s->first_pose + (size_t)a * s->fdim,
                                       s->first_pose + (size_t)b * s->fdim, s->fdim) +
           s->p.w_signature * (fabs(x->raw[AV_P_V] - y->raw[AV_P_V]) +
                               fabs(x->raw[AV_P_D] - y->raw[AV_P_D]));
}

double av_succ_pose_jump(const av_succ *s, int a, int k, int b)
{
    return pose_distance(s->end_pose + ((size_t)a * AV_MAX_ENDPOINTS + k) * s->fdim,
                         s->first_pose + (size_t)b * s->fdim, s->fdim);
}

double av_succ_switch(const av_succ *s, int a, int k, int b)
{
    const av_lib_segment *x = &s->lib->segments[a], *y = &s->lib->segments[b];
    double jump = s->p.w_pose * av_succ_pose_jump(s, a, k, b);
    if (k < s->nend[a] - 1)
        return a == b ? INFINITY : jump + s->p.interrupt_penalty; /* no stutter (header) */
    double cost = 0;
    cost += x->next >= 0 ? av_succ_dseg(s, x->next, b) : jump + s->p.missing_neighbour;
    cost += y->prev >= 0 ? av_succ_dseg(s, a, y->prev) : jump + s->p.missing_neighbour;
    return cost;
}

void av_succ_pose_at(const av_succ *s, int clip, int frame, float *out)
{
    pose_feature(s->lib, clip, frame, s->joints, s->fdim / 3, s->by_effector, out);
}

double av_succ_pose_distance(const av_succ *s, const float *a, const float *b)
{
    return pose_distance(a, b, s->fdim);
}

void av_succ_lengths(const av_succ *s, double step_s, int *ell)
{
    const av_library *lib = s->lib;
    for (int a = 0; a < lib->nsegments; a++) {
        const av_lib_segment *g = &lib->segments[a];
        double ft = lib->clips[g->clip].frame_time;
        int prev = g->first - 1;
        for (int k = 0; k < AV_MAX_ENDPOINTS; k++) {
            int *out = &ell[a * AV_MAX_ENDPOINTS + k];
            *out = 0;
            if (k >= s->nend[a])
                continue;
            int f = s->end_frame[a * AV_MAX_ENDPOINTS + k];
            long steps = lround((f - prev) * ft / step_s);
            *out = steps < 1 ? 1 : (int)steps;
            prev = f;
        }
    }
}
