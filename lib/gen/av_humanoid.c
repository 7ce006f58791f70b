/* av_humanoid: skeleton, anatomical-to-channel mapping, IK, limits and checks
 * (see av_humanoid.h). */
#include "av_humanoid.h"
#include "av_fk.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (M_PI / 180.0)

/* ==== The skeleton ==== */

enum {
    J_HIPS, J_LUPLEG, J_LLEG, J_LFOOT, J_LFOOT_END, J_RUPLEG, J_RLEG, J_RFOOT, J_RFOOT_END,
    J_SPINE, J_CHEST, J_NECK, J_HEAD, J_HEAD_END,
    J_LSHOULDER, J_LARM, J_LFOREARM, J_LHAND, J_LHAND_END,
    J_RSHOULDER, J_RARM, J_RFOREARM, J_RHAND, J_RHAND_END,
    J_COUNT
};

/* Rotations compose in the order listed (av_bvh.h); ZXY like most mocap. The
 * upper arms use XZY, flexion outside abduction, so that a hand anywhere in
 * front of the body is reached without gimbal lock (XZY locks at 90 degrees
 * of abduction, arm straight out sideways, which gestures do not need). */
static const struct joint_def {
    const char *name;
    int parent;
    double offset[3];
    const char *order; /* channels in file order: lower case = position; NULL: End Site */
} JOINTS[J_COUNT] = {
    [J_HIPS] = {"Hips", -1, {0, 0, 0}, "xyzZXY"},
    [J_LUPLEG] = {"LeftUpLeg", J_HIPS, {9, -6, 0}, "ZXY"},
    [J_LLEG] = {"LeftLeg", J_LUPLEG, {0, -42, 0}, "ZXY"},
    [J_LFOOT] = {"LeftFoot", J_LLEG, {0, -41, 0}, "ZXY"},
    [J_LFOOT_END] = {"LeftFoot_End", J_LFOOT, {0, -7, 14}, NULL},
    [J_RUPLEG] = {"RightUpLeg", J_HIPS, {-9, -6, 0}, "ZXY"},
    [J_RLEG] = {"RightLeg", J_RUPLEG, {0, -42, 0}, "ZXY"},
    [J_RFOOT] = {"RightFoot", J_RLEG, {0, -41, 0}, "ZXY"},
    [J_RFOOT_END] = {"RightFoot_End", J_RFOOT, {0, -7, 14}, NULL},
    [J_SPINE] = {"Spine", J_HIPS, {0, 9, -1}, "ZXY"},
    [J_CHEST] = {"Chest", J_SPINE, {0, 14, 1}, "ZXY"},
    [J_NECK] = {"Neck", J_CHEST, {0, 24, -1}, "ZXY"},
    [J_HEAD] = {"Head", J_NECK, {0, 10, 2}, "ZXY"},
    [J_HEAD_END] = {"Head_End", J_HEAD, {0, 17, 1}, NULL},
    [J_LSHOULDER] = {"LeftShoulder", J_CHEST, {3, 19, -1}, "ZXY"},
    [J_LARM] = {"LeftArm", J_LSHOULDER, {16, 2, 0}, "XZY"},
    [J_LFOREARM] = {"LeftForeArm", J_LARM, {0, -29, 0}, "ZXY"},
    [J_LHAND] = {"LeftHand", J_LFOREARM, {0, -26, 0}, "ZXY"},
    [J_LHAND_END] = {"LeftHand_End", J_LHAND, {0, -18, 0}, NULL},
    [J_RSHOULDER] = {"RightShoulder", J_CHEST, {-3, 19, -1}, "ZXY"},
    [J_RARM] = {"RightArm", J_RSHOULDER, {-16, 2, 0}, "XZY"},
    [J_RFOREARM] = {"RightForeArm", J_RARM, {0, -29, 0}, "ZXY"},
    [J_RHAND] = {"RightHand", J_RFOREARM, {0, -26, 0}, "ZXY"},
    [J_RHAND_END] = {"RightHand_End", J_RHAND, {0, -18, 0}, NULL},
};

#define REST_HIPS_Y 96.5     /* pelvis height: knees soft, about 12 degrees */
#define ANKLE_X 10.0         /* feet a little wider than the hips */
#define ANKLE_Y 8.0
#define ANKLE_Z 1.0
#define THIGH 42.0
#define SHIN 41.0
#define UPPER_ARM 29.0
#define FOREARM 26.0

static int channel_code(char c)
{
    switch (c) {
    case 'x': return AV_CH_XPOS;
    case 'y': return AV_CH_YPOS;
    case 'z': return AV_CH_ZPOS;
    case 'X': return AV_CH_XROT;
    case 'Y': return AV_CH_YROT;
    default: return AV_CH_ZROT;
    }
}

int av_humanoid_skeleton(av_bvh *b, int nframes, av_error *err)
{
    memset(b, 0, sizeof *b);
    b->joints = calloc(J_COUNT, sizeof *b->joints);
    if (!b->joints)
        return av_error_set(err, "humanoid skeleton: out of memory");
    b->njoints = J_COUNT;
    int col = 0;
    for (int i = 0; i < J_COUNT; i++) {
        av_bvh_joint *j = &b->joints[i];
        const struct joint_def *d = &JOINTS[i];
        j->name = strdup(d->name);
        j->parent = d->parent;
        j->is_end_site = d->order == NULL;
        memcpy(j->offset, d->offset, sizeof j->offset);
        j->first_channel = col;
        j->nchannels = d->order ? (int)strlen(d->order) : 0;
        for (int c = 0; c < j->nchannels; c++)
            j->channel[c] = (uint8_t)channel_code(d->order[c]);
        col += j->nchannels;
        if (!j->name) {
            av_bvh_free(b);
            return av_error_set(err, "humanoid skeleton: out of memory");
        }
    }
    b->nchannels = col;
    b->nframes = nframes;
    b->frame_time = 1.0 / AV_HUMANOID_FPS;
    b->motion = calloc((size_t)(nframes > 0 ? nframes : 1) * (size_t)col, sizeof *b->motion);
    if (!b->motion) {
        av_bvh_free(b);
        return av_error_set(err, "humanoid skeleton: out of memory for %d frames", nframes);
    }
    return 0;
}

void av_humanoid_rest_pose(av_humanoid_pose *p)
{
    memset(p, 0, sizeof *p);
    for (int s = 0; s < 2; s++) {
        double *a = p->arm[s];
        a[AV_ARM_FLEX] = 4;
        a[AV_ARM_ABD] = 8;
        a[AV_ARM_TWIST] = 12;
        a[AV_ARM_ELBOW] = 14;
        a[AV_ARM_PRON] = 10;
        a[AV_ARM_WRIST_FLEX] = 8;
    }
}

/* ==== Small 3-D helpers ==== */

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    double t[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(out, t, sizeof t);
}

static double norm3(const double a[3])
{
    return sqrt(dot3(a, a));
}

static void scale3(double a[3], double s)
{
    a[0] *= s;
    a[1] *= s;
    a[2] *= s;
}

/* out = R^T v */
static void mat3_apply_t(const double R[9], const double v[3], double out[3])
{
    double t[3];
    for (int c = 0; c < 3; c++)
        t[c] = R[c] * v[0] + R[3 + c] * v[1] + R[6 + c] * v[2];
    memcpy(out, t, sizeof t);
}

/* ==== Anatomy to channels ==== */

/* Channel values (X, Y, Z rotation, degrees) of the four arm joints of the
 * LEFT arm for an anatomical pose; the right arm negates Y and Z (mirror). */
static void arm_channels(const double a[AV_ARM_NDOF], double clav[3], double arm[3],
                         double fore[3], double hand[3])
{
    clav[0] = 0;
    clav[1] = -a[AV_ARM_CLAV_PROTRACT];
    clav[2] = a[AV_ARM_CLAV_ELEV];
    arm[0] = -a[AV_ARM_FLEX];
    arm[1] = -a[AV_ARM_TWIST];
    arm[2] = a[AV_ARM_ABD];
    fore[0] = -a[AV_ARM_ELBOW];
    fore[1] = -a[AV_ARM_PRON];
    fore[2] = 0;
    hand[0] = -a[AV_ARM_WRIST_DEV];
    hand[1] = 0;
    hand[2] = -a[AV_ARM_WRIST_FLEX];
}

static void set_joint(av_bvh *b, int frame, int joint, const double rot[3], const double *pos)
{
    const av_bvh_joint *j = &b->joints[joint];
    double *row = b->motion + (size_t)frame * (size_t)b->nchannels + j->first_channel;
    for (int c = 0; c < j->nchannels; c++) {
        int ch = j->channel[c];
        row[c] = ch >= AV_CH_XROT ? rot[ch - AV_CH_XROT] : pos[ch];
    }
}

static void set_arm(av_bvh *b, int frame, int side, const double a[AV_ARM_NDOF])
{
    double ch[4][3];
    arm_channels(a, ch[0], ch[1], ch[2], ch[3]);
    int first = side == AV_SIDE_LEFT ? J_LSHOULDER : J_RSHOULDER;
    for (int k = 0; k < 4; k++) {
        if (side == AV_SIDE_RIGHT) {
            ch[k][1] = -ch[k][1];
            ch[k][2] = -ch[k][2];
        }
        set_joint(b, frame, first + k, ch[k], NULL);
    }
}

/* ==== Legs: feet planted ==== */

/* Solves one leg (side sign +1 left, -1 right) for the pelvis pose (Rh, hp)
 * so that the ankle stays at its rest-stance position and the foot flat. */
static void solve_leg(av_bvh *b, int frame, int side_sign, const double Rh[9],
                      const double hp[3])
{
    double ankle_w[3] = {side_sign * ANKLE_X - hp[0], ANKLE_Y - hp[1], ANKLE_Z - hp[2]};
    double ankle[3], hip[3] = {side_sign * 9.0, -6.0, 0.0}, d[3];
    mat3_apply_t(Rh, ankle_w, ankle);
    for (int k = 0; k < 3; k++)
        d[k] = ankle[k] - hip[k];
    double D = norm3(d), dmax = 0.996 * (THIGH + SHIN), dmin = fabs(THIGH - SHIN) + 1;
    D = D > dmax ? dmax : D < dmin ? dmin : D;
    double dh[3] = {d[0], d[1], d[2]};
    scale3(dh, 1.0 / norm3(d));
    double cos_a = (THIGH * THIGH + D * D - SHIN * SHIN) / (2 * THIGH * D);
    double alpha = acos(cos_a > 1 ? 1 : cos_a);
    double cos_k = (THIGH * THIGH + SHIN * SHIN - D * D) / (2 * THIGH * SHIN);
    double knee = M_PI - acos(cos_k < -1 ? -1 : cos_k);
    /* the knee points forward: n = forward made perpendicular to the hip-ankle line */
    double n[3] = {-dh[2] * dh[0], -dh[2] * dh[1], 1 - dh[2] * dh[2]};
    scale3(n, 1.0 / norm3(n));
    double ut[3], nk[3], xl[3];
    for (int k = 0; k < 3; k++) {
        ut[k] = cos(alpha) * dh[k] + sin(alpha) * n[k];
        nk[k] = -sin(alpha) * dh[k] + cos(alpha) * n[k];
    }
    double yl[3] = {-ut[0], -ut[1], -ut[2]};
    cross3(yl, nk, xl);
    double Rt[9] = {xl[0], yl[0], nk[0], xl[1], yl[1], nk[1], xl[2], yl[2], nk[2]};
    double r[3];
    av_euler_zxy(Rt, &r[0], &r[1], &r[2]);
    int up = side_sign > 0 ? J_LUPLEG : J_RUPLEG;
    set_joint(b, frame, up, r, NULL);
    double kr[3] = {knee / DEG, 0, 0};
    set_joint(b, frame, up + 1, kr, NULL);
    /* foot flat: its global rotation is the identity */
    double Rk[9], Rg[9], Rf[9];
    av_rot_axis(0, knee / DEG, Rk);
    av_mat3_mul(Rh, Rt, Rg);
    av_mat3_mul(Rg, Rk, Rg);
    for (int rr = 0; rr < 3; rr++)
        for (int c = 0; c < 3; c++)
            Rf[3 * rr + c] = Rg[3 * c + rr];
    av_euler_zxy(Rf, &r[0], &r[1], &r[2]);
    set_joint(b, frame, up + 2, r, NULL);
}

void av_humanoid_set_frame(av_bvh *b, int frame, const av_humanoid_pose *p)
{
    const double *q = p->body;
    double hp[3] = {q[AV_BODY_HIPS_X], REST_HIPS_Y + q[AV_BODY_HIPS_Y], q[AV_BODY_HIPS_Z]};
    double hr[3] = {q[AV_BODY_HIPS_RX], q[AV_BODY_HIPS_RY], q[AV_BODY_HIPS_RZ]};
    set_joint(b, frame, J_HIPS, hr, hp);
    static const int trunk[4] = {J_SPINE, J_CHEST, J_NECK, J_HEAD};
    for (int k = 0; k < 4; k++)
        set_joint(b, frame, trunk[k], &q[AV_BODY_SPINE_RX + 3 * k], NULL);
    set_arm(b, frame, AV_SIDE_LEFT, p->arm[AV_SIDE_LEFT]);
    set_arm(b, frame, AV_SIDE_RIGHT, p->arm[AV_SIDE_RIGHT]);
    double Rh[9];
    av_rot_zxy(hr[0], hr[1], hr[2], Rh);
    solve_leg(b, frame, +1, Rh, hp);
    solve_leg(b, frame, -1, Rh, hp);
}

/* ==== Arms: two-bone IK ==== */

/* The left clavicle's rotation and the shoulder joint's position in the
 * chest frame. */
static void clavicle(const double a[AV_ARM_NDOF], double Rc[9], double S[3])
{
    double c[3], u[3], f[3], h[3];
    arm_channels(a, c, u, f, h);
    av_rot_zxy(c[0], c[1], c[2], Rc);
    const double *co = JOINTS[J_LSHOULDER].offset, *ao = JOINTS[J_LARM].offset;
    av_mat3_apply(Rc, ao, S);
    for (int k = 0; k < 3; k++)
        S[k] += co[k];
}

static void arm_matrix(double x, double z, double y, double R[9])
{
    av_rot_euler("XZY", x, y, z, R);
}

void av_humanoid_arm_fk(int side, const double a[AV_ARM_NDOF], double wrist[3])
{
    double Rc[9], S[3], c[3], u[3], f[3], h[3], Ru[9], Rf[9], R[9];
    clavicle(a, Rc, S);
    arm_channels(a, c, u, f, h);
    arm_matrix(u[0], u[2], u[1], Ru);
    av_rot_zxy(f[0], f[1], f[2], Rf);
    av_mat3_mul(Rc, Ru, R);
    double e[3], v[3] = {0, -UPPER_ARM, 0}, w[3] = {0, -FOREARM, 0};
    av_mat3_apply(R, v, e);
    av_mat3_mul(R, Rf, R);
    av_mat3_apply(R, w, wrist);
    for (int k = 0; k < 3; k++)
        wrist[k] += S[k] + e[k];
    if (side == AV_SIDE_RIGHT)
        wrist[0] = -wrist[0];
}

double av_humanoid_arm_ik(int side, const double target[3], double swivel_deg,
                          double min_elbow_deg, double a[AV_ARM_NDOF])
{
    double T[3] = {side == AV_SIDE_RIGHT ? -target[0] : target[0], target[1], target[2]};
    double Rc[9], S[3], w[3], down[3], lat[3];
    clavicle(a, Rc, S);
    double d[3] = {T[0] - S[0], T[1] - S[1], T[2] - S[2]};
    static const double DOWN[3] = {0, -1, 0}, LAT[3] = {1, 0, 0};
    mat3_apply_t(Rc, d, w);
    mat3_apply_t(Rc, DOWN, down);
    mat3_apply_t(Rc, LAT, lat);
    const double A = UPPER_ARM, B = FOREARM;
    double dmax = sqrt(A * A + B * B + 2 * A * B * cos(min_elbow_deg * DEG));
    double dist = norm3(w), D = dist > dmax ? dmax : dist < A - B + 1 ? A - B + 1 : dist;
    double u[3] = {w[0], w[1], w[2]};
    scale3(u, 1.0 / (dist > 1e-9 ? dist : 1));
    double cb = (A * A + D * D - B * B) / (2 * A * D), beta = acos(cb > 1 ? 1 : cb);
    double p[3], q[3], pd = dot3(down, u);
    for (int k = 0; k < 3; k++)
        p[k] = down[k] - pd * u[k];
    if (norm3(p) < 1e-6)
        for (int k = 0; k < 3; k++)
            p[k] = lat[k] - dot3(lat, u) * u[k];
    scale3(p, 1.0 / norm3(p));
    cross3(u, p, q);
    if (dot3(q, lat) < 0)
        scale3(q, -1);
    double phi = swivel_deg * DEG, e[3], f[3];
    for (int k = 0; k < 3; k++) {
        e[k] = A * (cos(beta) * u[k] + sin(beta) * (cos(phi) * p[k] + sin(phi) * q[k]));
        f[k] = (D * u[k] - e[k]) / B;
    }
    /* upper arm direction (sin z, -cos z cos x, -cos z sin x) in channel terms */
    double ue[3] = {e[0] / A, e[1] / A, e[2] / A};
    double z = asin(ue[0] > 1 ? 1 : ue[0] < -1 ? -1 : ue[0]) / DEG;
    double x = atan2(-ue[2], -ue[1]) / DEG;
    double M[9], fl[3];
    arm_matrix(x, z, 0, M);
    mat3_apply_t(M, f, fl);
    double ce = -fl[1] > 1 ? 1 : -fl[1] < -1 ? -1 : -fl[1];
    a[AV_ARM_FLEX] = -x;
    a[AV_ARM_ABD] = z;
    a[AV_ARM_ELBOW] = acos(ce) / DEG;
    if (a[AV_ARM_ELBOW] > 1)
        a[AV_ARM_TWIST] = -atan2(fl[0], fl[2]) / DEG;
    double got[3];
    av_humanoid_arm_fk(AV_SIDE_LEFT, a, got);
    double miss[3] = {got[0] - T[0], got[1] - T[1], got[2] - T[2]};
    return norm3(miss);
}

/* ==== Joint limits ==== */

/* Allowed ranges of the X, Y, Z rotation channels (degrees) of the centre
 * joints and of the LEFT side; the right side is the mirror image (Y and Z
 * ranges negated and swapped). In anatomical terms:
 *  - Hips: pitch -10..12, yaw +-15, roll +-8 (weight shifts, a slight lean).
 *  - Spine, Chest: flexion -10 (arching back) .. 20, twist +-15, side bend +-10.
 *  - Neck: flexion -25..30, turn +-35, tilt +-15; Head: flexion -25..30,
 *    turn +-30, tilt +-20 (a nod is mostly the head's flexion).
 *  - Shoulder (clavicle): elevation -5..25 (Z), protraction -10..15 (-Y).
 *  - Arm (shoulder joint): flexion -40..150 (X = -flexion), abduction -30
 *    (across the body, only with the arm forward) .. 110 (Z), humeral twist
 *    -70 external .. 90 internal (Y = -twist).
 *  - ForeArm: elbow flexion 0..145 (X = -flexion; no hyperextension),
 *    pronation -90 (palm up) .. 90 (palm down) (Y = -pronation), no Z.
 *  - Hand: wrist flexion -60 (extension) .. 70 (Z = -flexion), deviation
 *    -25..25 (X), no twist at the wrist (pronation is the forearm's).
 *  - UpLeg: flexion -30..20 (X, negative forward), twist and adduction
 *    +-15; Leg: knee flexion 0..60 (X, positive); Foot: +-25 (standing).
 */
static const struct limit_def {
    const char *name;
    double lo[3], hi[3];
} LIMITS[] = {
    {"Hips", {-10, -15, -8}, {12, 15, 8}},
    {"Spine", {-10, -15, -10}, {20, 15, 10}},
    {"Chest", {-10, -15, -10}, {20, 15, 10}},
    {"Neck", {-25, -35, -15}, {30, 35, 15}},
    {"Head", {-25, -30, -20}, {30, 30, 20}},
    {"LeftShoulder", {-10, -15, -5}, {10, 10, 25}},
    {"LeftArm", {-150, -90, -30}, {40, 70, 110}},
    {"LeftForeArm", {-145, -90, -2}, {0, 90, 2}},
    {"LeftHand", {-25, -10, -70}, {25, 10, 60}},
    {"LeftUpLeg", {-30, -15, -15}, {20, 15, 15}},
    {"LeftLeg", {0, -3, -3}, {60, 3, 3}},
    {"LeftFoot", {-25, -25, -25}, {25, 25, 25}},
};

/* Pelvis translation box (cm): sideways and forward +-8, height 88..100. */
static const double PELVIS_LO[3] = {-8, 88, -8}, PELVIS_HI[3] = {8, 100, 8};

int av_humanoid_limits(const char *joint, double lo[3], double hi[3])
{
    int right = strncmp(joint, "Right", 5) == 0;
    char name[64];
    snprintf(name, sizeof name, "%s%s", right ? "Left" : "", joint + (right ? 5 : 0));
    for (size_t i = 0; i < sizeof LIMITS / sizeof LIMITS[0]; i++) {
        if (strcmp(LIMITS[i].name, name) != 0)
            continue;
        memcpy(lo, LIMITS[i].lo, 3 * sizeof *lo);
        memcpy(hi, LIMITS[i].hi, 3 * sizeof *hi);
        if (right)
            for (int k = 1; k < 3; k++) {
                lo[k] = -LIMITS[i].hi[k];
                hi[k] = -LIMITS[i].lo[k];
            }
        return 0;
    }
    return -1;
}

/* ==== Checks ==== */

static double point_segment_distance(const double p[3], const double a[3], const double b[3])
{
    double ab[3], ap[3];
    for (int k = 0; k < 3; k++) {
        ab[k] = b[k] - a[k];
        ap[k] = p[k] - a[k];
    }
    double len2 = dot3(ab, ab), t = len2 > 0 ? dot3(ap, ab) / len2 : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double d[3];
    for (int k = 0; k < 3; k++)
        d[k] = ap[k] - t * ab[k];
    return norm3(d);
}

typedef struct check_joints {
    int hips, neck, hand[2], fore[2], end[2];
} check_joints;

static int find_check_joints(const av_bvh *b, const char *name, check_joints *cj,
                             av_error *err)
{
    cj->hips = av_bvh_find_joint(b, "Hips");
    cj->neck = av_bvh_find_joint(b, "Neck");
    cj->hand[0] = av_bvh_find_joint(b, "LeftHand");
    cj->hand[1] = av_bvh_find_joint(b, "RightHand");
    cj->fore[0] = av_bvh_find_joint(b, "LeftForeArm");
    cj->fore[1] = av_bvh_find_joint(b, "RightForeArm");
    if (cj->hips < 0 || cj->neck < 0 || cj->hand[0] < 0 || cj->hand[1] < 0 ||
        cj->fore[0] < 0 || cj->fore[1] < 0)
        return av_error_set(err, "%s: not the humanoid skeleton (needs Hips, Neck, "
                            "Left/RightForeArm, Left/RightHand)", name);
    for (int s = 0; s < 2; s++) {
        cj->end[s] = -1;
        for (int i = cj->hand[s] + 1; i < b->njoints; i++)
            if (b->joints[i].parent == cj->hand[s])
                cj->end[s] = i;
    }
    return 0;
}

/* Joint limits and per-frame channel steps. */
static int check_channels(const av_bvh *b, const char *name, av_humanoid_report *r,
                          av_error *err)
{
    int failed = 0;
    for (int j = 0; j < b->njoints; j++) {
        const av_bvh_joint *jt = &b->joints[j];
        double lo[3], hi[3];
        int has_limits = jt->nchannels > 0 && av_humanoid_limits(jt->name, lo, hi) == 0;
        if (jt->nchannels > 0 && !has_limits && !failed)
            failed = av_error_set(err, "%s: joint %s has no documented limits", name, jt->name);
        for (int c = 0; c < jt->nchannels; c++) {
            int ch = jt->channel[c], col = jt->first_channel + c;
            for (int f = 0; f < b->nframes; f++) {
                double v = b->motion[(size_t)f * b->nchannels + col], excess;
                if (ch >= AV_CH_XROT) {
                    int ax = ch - AV_CH_XROT;
                    excess = !has_limits ? 0
                             : v < lo[ax] ? lo[ax] - v : v > hi[ax] ? v - hi[ax] : 0;
                    if (excess > r->limit_excess_deg)
                        r->limit_excess_deg = excess;
                    if (f > 0) {
                        double step = fabs(v - b->motion[(size_t)(f - 1) * b->nchannels + col]);
                        if (step > r->max_step_deg)
                            r->max_step_deg = step;
                        if (step > AV_HUMANOID_MAX_STEP_DEG && !failed) {
                            failed = av_error_set(err, "%s: frame %d: %s %s turns %.1f deg in "
                                                  "one frame (bound %.0f)", name, f, jt->name,
                                                  av_bvh_channel_name(ch), step,
                                                  AV_HUMANOID_MAX_STEP_DEG);
                            r->worst_frame = f;
                        }
                    }
                } else {
                    excess = v < PELVIS_LO[ch] ? PELVIS_LO[ch] - v
                             : v > PELVIS_HI[ch] ? v - PELVIS_HI[ch] : 0;
                    if (excess > r->pelvis_excess_cm)
                        r->pelvis_excess_cm = excess;
                }
                if (excess > 0.01 && !failed) {
                    failed = av_error_set(err, "%s: frame %d: %s %s = %.2f is outside its "
                                          "limits", name, f, jt->name, av_bvh_channel_name(ch), v);
                    r->worst_frame = f;
                }
            }
        }
    }
    return failed;
}

static void midpoint(const double a[3], const double b[3], double out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = 0.5 * (a[k] + b[k]);
}

/* Hand steps and accelerations, and the arms' clearance from the spine. */
static int check_fk(const av_bvh *b, const char *name, const check_joints *cj,
                    av_humanoid_report *r, av_error *err)
{
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    if (!pos || !rot) {
        free(pos);
        free(rot);
        return av_error_set(err, "%s: out of memory", name);
    }
    double prev[2][2][3]; /* [frames back][side] */
    int failed = 0;
    for (int f = 0; f < b->nframes; f++) {
        av_fk_frame(b, f, pos, rot);
        for (int s = 0; s < 2; s++) {
            const double *h = pos[cj->hand[s]];
            if (f >= 1) {
                double d[3] = {h[0] - prev[0][s][0], h[1] - prev[0][s][1], h[2] - prev[0][s][2]};
                double step = norm3(d);
                if (step > r->max_hand_step_cm)
                    r->max_hand_step_cm = step;
                if (step > AV_HUMANOID_MAX_HAND_STEP_CM && !failed) {
                    failed = av_error_set(err, "%s: frame %d: %s moves %.1f cm in one frame "
                                          "(bound %.0f)", name, f, b->joints[cj->hand[s]].name,
                                          step, AV_HUMANOID_MAX_HAND_STEP_CM);
                    r->worst_frame = f;
                }
            }
            if (f >= 2) {
                double d[3];
                for (int k = 0; k < 3; k++)
                    d[k] = h[k] - 2 * prev[0][s][k] + prev[1][s][k];
                double acc = norm3(d);
                if (acc > r->max_hand_accel_cm)
                    r->max_hand_accel_cm = acc;
                if (acc > AV_HUMANOID_MAX_HAND_ACCEL_CM && !failed) {
                    failed = av_error_set(err, "%s: frame %d: %s changes speed by %.1f cm per "
                                          "frame (bound %.1f)", name, f,
                                          b->joints[cj->hand[s]].name, acc,
                                          AV_HUMANOID_MAX_HAND_ACCEL_CM);
                    r->worst_frame = f;
                }
            }
            double pts[4][3];
            memcpy(pts[0], h, sizeof pts[0]);
            memcpy(pts[1], pos[cj->fore[s]], sizeof pts[1]);
            midpoint(h, pos[cj->fore[s]], pts[2]);
            memcpy(pts[3], cj->end[s] >= 0 ? pos[cj->end[s]] : h, sizeof pts[3]);
            for (int k = 0; k < 4; k++) {
                double c = point_segment_distance(pts[k], pos[cj->hips], pos[cj->neck]);
                if (c < r->min_clearance_cm)
                    r->min_clearance_cm = c;
                if (c < AV_HUMANOID_TORSO_RADIUS_CM && !failed) {
                    static const char *const what[4] = {"wrist", "elbow", "forearm",
                                                        "fingertips"};
                    failed = av_error_set(err, "%s: frame %d: the %s %s is %.1f cm from the "
                                          "spine, inside the torso (radius %.0f cm)", name, f,
                                          s ? "right" : "left", what[k], c,
                                          AV_HUMANOID_TORSO_RADIUS_CM);
                    r->worst_frame = f;
                }
            }
        }
        memcpy(prev[1], prev[0], sizeof prev[0]);
        for (int s = 0; s < 2; s++)
            memcpy(prev[0][s], pos[cj->hand[s]], sizeof prev[0][s]);
    }
    free(pos);
    free(rot);
    return failed;
}

int av_humanoid_check(const av_bvh *b, const char *name, av_humanoid_report *rep,
                      av_error *err)
{
    av_humanoid_report r = {0};
    r.min_clearance_cm = INFINITY;
    r.worst_frame = -1;
    check_joints cj;
    int rc = find_check_joints(b, name, &cj, err);
    if (rc == 0) {
        int bad = check_channels(b, name, &r, err);
        /* keep the first error, but measure everything */
        av_error more;
        int bad_fk = check_fk(b, name, &cj, &r, bad ? &more : err);
        rc = bad || bad_fk ? -1 : 0;
    }
    if (rep)
        *rep = r;
    return rc;
}
