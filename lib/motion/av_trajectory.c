/* av_trajectory: hand trajectories in the body frame (see av_trajectory.h). */
#include "av_trajectory.h"
#include "av_fk.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Finding the hands ==== */

/* Lower-case alphanumerics only: "mixamorig:LeftHand" -> "mixamoriglefthand". */
static void normalise_name(const char *in, char *out, size_t cap)
{
    size_t n = 0;
    for (; *in && n + 1 < cap; in++)
        if (isalnum((unsigned char)*in))
            out[n++] = (char)tolower((unsigned char)*in);
    out[n] = '\0';
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

/* In order of preference: hands first, then wrists. */
static const char *const LEFT_ALIASES[] = {"lefthand", "handl", "lhand", "handleft",
                                           "leftwrist", "wristl", "lwrist", "wristleft"};
static const char *const RIGHT_ALIASES[] = {"righthand", "handr", "rhand", "handright",
                                            "rightwrist", "wristr", "rwrist", "wristright"};

static int find_by_alias(const av_bvh *b, const char *const *aliases, int naliases)
{
    for (int a = 0; a < naliases; a++) {
        for (int i = 0; i < b->njoints; i++) {
            char norm[256];
            if (b->joints[i].is_end_site)
                continue;
            normalise_name(b->joints[i].name, norm, sizeof norm);
            if (ends_with(norm, aliases[a]))
                return i;
        }
    }
    return -1;
}

int av_find_hands(const av_bvh *b, int *left, int *right)
{
    *left = find_by_alias(b, LEFT_ALIASES, 8);
    *right = find_by_alias(b, RIGHT_ALIASES, 8);
    return (*left >= 0 && *right >= 0 && *left != *right) ? 0 : -1;
}

static int parse_effectors(const av_bvh *b, const char *list, av_traj *t, const char *name,
                           av_error *err)
{
    t->neff = 0;
    const char *p = list;
    while (*p) {
        const char *comma = strchr(p, ',');
        size_t n = comma ? (size_t)(comma - p) : strlen(p);
        char joint[256];
        if (n == 0 || n >= sizeof joint)
            return av_error_set(err, "%s: bad effector list '%s'", name, list);
        memcpy(joint, p, n);
        joint[n] = '\0';
        int idx = av_bvh_find_joint(b, joint);
        if (idx < 0)
            return av_error_set(err, "%s: no joint named '%s' (from the effector list "
                                "'%s')", name, joint, list);
        if (t->neff == AV_MAX_EFFECTORS)
            return av_error_set(err, "%s: more than %d effectors", name, AV_MAX_EFFECTORS);
        t->effector[t->neff++] = idx;
        p += n;
        if (*p == ',')
            p++;
    }
    return t->neff > 0 ? 0 : av_error_set(err, "%s: empty effector list", name);
}

/* ==== Skeleton size and units ==== */

double av_skeleton_size(const av_bvh *b)
{
    int n = b->njoints;
    if (n < 2)
        return 0;
    double *depth = calloc((size_t)n, sizeof *depth);
    if (!depth)
        return 0;
    for (int i = 1; i < n; i++) {
        const double *o = b->joints[i].offset;
        int p = b->joints[i].parent;
        depth[i] = (p >= 0 ? depth[p] : 0) + sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
    }
    /* Longest path = max over joints j of the two deepest leaves in different
     * child subtrees of j; computed bottom-up (children have larger indices). */
    double *best = calloc((size_t)n, sizeof *best); /* deepest depth below i */
    double *second = calloc((size_t)n, sizeof *second);
    double size = 0;
    if (best && second) {
        for (int i = 0; i < n; i++)
            best[i] = second[i] = depth[i];
        for (int i = n - 1; i > 0; i--) {
            int p = b->joints[i].parent;
            if (best[i] > best[p]) {
                second[p] = best[p];
                best[p] = best[i];
            } else if (best[i] > second[p]) {
                second[p] = best[i];
            }
        }
        for (int i = 0; i < n; i++) {
            double path = best[i] + second[i] - 2 * depth[i];
            if (path > size)
                size = path;
        }
    }
    free(depth);
    free(best);
    free(second);
    return size;
}

double av_detect_unit_scale(const av_bvh *b)
{
    double size = av_skeleton_size(b);
    if (size < 6.0)
        return 1.0;      /* metres: a figure up to 6 m */
    if (size < 110.0)
        return 0.0254;   /* inches: a person is ~65-75 in */
    return 0.01;         /* centimetres: a person is ~150-190 cm */
}

/* ==== The body frame ==== */

/* Topmost joint whose position channels move during the clip (the pelvis in
 * most files; joint 0 when nothing translates). */
static int auto_root(const av_bvh *b)
{
    for (int i = 0; i < b->njoints; i++) {
        const av_bvh_joint *j = &b->joints[i];
        for (int c = 0; c < j->nchannels; c++) {
            if (j->channel[c] > AV_CH_ZPOS)
                continue;
            int col = j->first_channel + c;
            for (int f = 1; f < b->nframes; f++)
                if (fabs(b->motion[(size_t)f * b->nchannels + col] - b->motion[col]) > 1e-6)
                    return i;
        }
    }
    return 0;
}

/* The two joints just below the point where the chains of effectors a and b
 * part, two levels down if possible (the shoulders, not the collars): their
 * difference is the body's left-right axis. Returns -1 if there is none. */
static int lateral_joints(const av_bvh *b, int ea, int eb, int *ja, int *jb)
{
    int chain_a[512], chain_b[512], na = 0, nb = 0;
    for (int p = ea; p >= 0 && na < 512; p = b->joints[p].parent)
        chain_a[na++] = p;
    for (int p = eb; p >= 0 && nb < 512; p = b->joints[p].parent)
        chain_b[nb++] = p;
    int k = 0; /* joints in common, counted from the root */
    while (k < na && k < nb && chain_a[na - 1 - k] == chain_b[nb - 1 - k])
        k++;
    if (k == 0 || k >= na || k >= nb)
        return -1;
    int down = (k + 1 < na - 1 && k + 1 < nb - 1) ? 1 : 0;
    *ja = chain_a[na - 1 - k - down];
    *jb = chain_b[nb - 1 - k - down];
    return 0;
}

/* Facing yaw (radians, 0 = +Z) at one frame. */
static double facing_yaw(double (*pos)[3], double (*rot)[9], int root, int la, int lb)
{
    double fx, fz;
    if (la >= 0) {
        /* forward = left × up, with left = la - lb (la is the first effector's side) */
        double lx = pos[la][0] - pos[lb][0], lz = pos[la][2] - pos[lb][2];
        fx = -lz;
        fz = lx;
    } else {
        fx = rot[root][2];  /* R · (0, 0, 1) */
        fz = rot[root][8];
    }
    if (fabs(fx) + fabs(fz) < 1e-12)
        return 0;
    return atan2(fx, fz);
}

int av_traj_compute(const av_bvh *b, const av_traj_options *opt, const char *name,
                    av_traj *t, av_error *err)
{
    memset(t, 0, sizeof *t);
    av_traj_options none = {0};
    if (!opt)
        opt = &none;
    if (opt->effectors) {
        if (parse_effectors(b, opt->effectors, t, name, err) != 0)
            return -1;
    } else {
        int l, r;
        if (av_find_hands(b, &l, &r) != 0)
            return av_error_set(err, "%s: cannot find the two hands by name (looked for "
                                "Hand_L/LeftHand/L_Wrist-style names); give them with "
                                "--hands LEFT,RIGHT", name);
        t->effector[0] = l;
        t->effector[1] = r;
        t->neff = 2;
    }
    if (opt->root) {
        t->root = av_bvh_find_joint(b, opt->root);
        if (t->root < 0)
            return av_error_set(err, "%s: no root joint named '%s'", name, opt->root);
    } else {
        t->root = auto_root(b);
    }
    t->unit_scale = opt->unit_scale > 0 ? opt->unit_scale : av_detect_unit_scale(b);
    t->nframes = b->nframes;
    t->dt = b->frame_time;
    t->pose_dim = 3 * b->njoints;
    int la = -1, lb = -1;
    if (t->neff == 2 && lateral_joints(b, t->effector[0], t->effector[1], &la, &lb) != 0)
        la = lb = -1;

    size_t nf = (size_t)(b->nframes > 0 ? b->nframes : 1);
    t->pos = malloc(nf * (size_t)t->neff * 3 * sizeof *t->pos);
    t->pose = malloc(nf * (size_t)t->pose_dim * sizeof *t->pose);
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    if (!t->pos || !t->pose || !pos || !rot) {
        free(pos);
        free(rot);
        av_traj_free(t);
        return av_error_set(err, "%s: out of memory for the trajectory", name);
    }
    for (int f = 0; f < b->nframes; f++) {
        av_fk_frame(b, f, pos, rot);
        double yaw = facing_yaw(pos, rot, t->root, la, lb);
        double c = cos(-yaw), s = sin(-yaw), s_ = t->unit_scale;
        double ox = pos[t->root][0], oz = pos[t->root][2];
        /* p' = Ry(-yaw) · (p - root_xz), in metres */
#define BODY(p, out)                                       \
        do {                                               \
            double x = (p)[0] - ox, z = (p)[2] - oz;       \
            (out)[0] = s_ * (c * x + s * z);               \
            (out)[1] = s_ * (p)[1];                        \
            (out)[2] = s_ * (-s * x + c * z);              \
        } while (0)
        for (int e = 0; e < t->neff; e++)
            BODY(pos[t->effector[e]], &t->pos[((size_t)f * t->neff + e) * 3]);
        double root_b[3];
        BODY(pos[t->root], root_b);
        float *pose = &t->pose[(size_t)f * t->pose_dim];
        for (int j = 0; j < b->njoints; j++) {
            double q[3];
            BODY(pos[j], q);
            for (int k = 0; k < 3; k++)
                pose[3 * j + k] = (float)(q[k] - root_b[k]);
        }
#undef BODY
    }
    free(pos);
    free(rot);
    return 0;
}

void av_traj_free(av_traj *t)
{
    free(t->pos);
    free(t->pose);
    memset(t, 0, sizeof *t);
}
