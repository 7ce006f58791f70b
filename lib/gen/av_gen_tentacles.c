/* av_gen_tentacles: the tentacles preset's skeleton and clips (see
 * av_gen_tentacles.h).
 *
 * Each tentacle is driven by two keyed angles, a lift (a bend about the
 * horizontal axis across the tentacle: + raises its tip up and out) and a
 * swing (sideways, about the vertical), spread over its four joints by
 * weights (a curl bends the distal joints more) and delayed from joint to
 * joint, so that motion travels down the tentacle like a wave. The body bobs
 * and sways. Units are centimetres and seconds, 30 fps.
 */
#include "av_gen_tentacles.h"
#include "av_curve.h"
#include "av_fk.h"
#include "av_rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FPS 30
#define BODY_Y 70.0
#define MAX_ATTEMPTS 12
#define MAX_STEP_DEG 15.0  /* per frame, any channel */
#define MAX_TIP_STEP_CM 7.0
#define MAX_BEND_DEG 60.0  /* any tentacle joint channel */
#define TIP_ACCEL_MAX 14.0 /* m/s^2 strokes are timed for */

static const double SEGMENT_CM[AV_TENTACLE_JOINTS + 1] = {18, 16, 14, 12, 9};

/* ==== Skeleton ==== */

static double tentacle_angle(int k)
{
    return (22.5 + 45.0 * k) * M_PI / 180.0;
}

/* The tentacle's rest direction: out and down. */
static void tentacle_dir(int k, double d[3])
{
    double a = tentacle_angle(k);
    d[0] = 0.55 * sin(a);
    d[1] = -0.835;
    d[2] = 0.55 * cos(a);
}

static int add_joint(av_bvh *b, const char *name, int parent, const double off[3],
                     const char *order, int *col)
{
    av_bvh_joint *j = &b->joints[b->njoints];
    j->name = strdup(name);
    j->parent = parent;
    j->is_end_site = order == NULL;
    memcpy(j->offset, off, sizeof j->offset);
    j->first_channel = *col;
    j->nchannels = order ? (int)strlen(order) : 0;
    for (int c = 0; c < j->nchannels; c++) {
        const char *ch = strchr("xyzXYZ", order[c]);
        j->channel[c] = (uint8_t)(ch - "xyzXYZ");
    }
    *col += j->nchannels;
    return j->name ? b->njoints++ : -1;
}

/* Body (root), Mantle, Mantle_End, then per tentacle 4 joints and an End
 * Site. Returns the index of tentacle k's first joint through first[]. */
static int tentacle_skeleton(av_bvh *b, int nframes, int first[AV_TENTACLES], av_error *err)
{
    memset(b, 0, sizeof *b);
    int total = 3 + AV_TENTACLES * (AV_TENTACLE_JOINTS + 1), col = 0;
    b->joints = calloc((size_t)total, sizeof *b->joints);
    if (!b->joints)
        return av_error_set(err, "tentacle skeleton: out of memory");
    static const double ZERO[3] = {0, 0, 0}, MANTLE[3] = {0, 14, -3}, TOP[3] = {0, 26, -6};
    int ok = add_joint(b, "Body", -1, ZERO, "xyzZXY", &col) >= 0;
    ok = ok && add_joint(b, "Mantle", 0, MANTLE, "ZXY", &col) >= 0;
    ok = ok && add_joint(b, "Mantle_End", 1, TOP, NULL, &col) >= 0;
    for (int k = 0; k < AV_TENTACLES && ok; k++) {
        double d[3], a = tentacle_angle(k);
        tentacle_dir(k, d);
        double root[3] = {11 * sin(a), -4, 11 * cos(a)};
        int parent = 0;
        for (int j = 0; j <= AV_TENTACLE_JOINTS && ok; j++) {
            char name[32];
            if (j == AV_TENTACLE_JOINTS)
                snprintf(name, sizeof name, "Tentacle%d_Tip_End", k + 1);
            else if (j == AV_TENTACLE_JOINTS - 1)
                snprintf(name, sizeof name, "Tentacle%d_Tip", k + 1);
            else
                snprintf(name, sizeof name, "Tentacle%d_%d", k + 1, j + 1);
            double off[3];
            for (int c = 0; c < 3; c++)
                off[c] = j == 0 ? root[c] : SEGMENT_CM[j - 1] * d[c];
            int idx = add_joint(b, name, parent, off, j < AV_TENTACLE_JOINTS ? "ZXY" : NULL,
                                &col);
            ok = idx >= 0;
            if (j == 0)
                first[k] = idx;
            parent = idx;
        }
    }
    b->nchannels = col;
    b->nframes = nframes;
    b->frame_time = 1.0 / FPS;
    b->motion = ok ? calloc((size_t)(nframes > 0 ? nframes : 1) * (size_t)col, sizeof *b->motion)
                   : NULL;
    if (!ok || !b->motion) {
        av_bvh_free(b);
        return av_error_set(err, "tentacle skeleton: out of memory");
    }
    return 0;
}

/* ==== Authoring ==== */

enum { T_LIFT, T_SWING, T_NDOF };
enum { B_X, B_Y, B_Z, B_RX, B_RY, B_RZ, B_MANTLE_RX, B_MANTLE_RZ, B_NDOF };

typedef struct tauthor {
    av_rng rng;
    av_curve arm[AV_TENTACLES]; /* T_NDOF each */
    av_curve body;              /* B_NDOF */
    double t[AV_TENTACLES];
    double weight[AV_TENTACLES][AV_TENTACLE_JOINTS];
    double lag;                 /* seconds from one joint to the next */
    double ripple_phase[AV_TENTACLES], ripple_period;
    double quiver_phase[AV_TENTACLES], quiver_freq; /* a faster, smaller ripple */
    av_gen_clip *clip;
    av_error *err;
    int failed;
} tauthor;

static double TR(tauthor *A, double lo, double hi)
{
    return av_rng_range(&A->rng, lo, hi);
}

static void tkey(tauthor *A, int k, double t, double lift, double swing)
{
    if (A->failed)
        return;
    if (t < A->t[k])
        t = A->t[k];
    double v[T_NDOF] = {lift, swing};
    if (av_curve_key(&A->arm[k], t, v, AV_KEY_EASE, A->err) != 0)
        A->failed = 1;
    A->t[k] = t;
}

static void tlast(const tauthor *A, int k, double v[T_NDOF])
{
    av_curve_end(&A->arm[k], v);
}

static void thold(tauthor *A, int k, double dur)
{
    double v[T_NDOF];
    tlast(A, k, v);
    tkey(A, k, A->t[k] + dur, v[T_LIFT], v[T_SWING]);
}

static double tsync(tauthor *A)
{
    double t = 0;
    for (int k = 0; k < AV_TENTACLES; k++)
        t = fmax(t, A->t[k]);
    for (int k = 0; k < AV_TENTACLES; k++)
        if (A->t[k] < t)
            thold(A, k, t - A->t[k]);
    return t;
}

static void tstroke(tauthor *A, double t0, double t1)
{
    av_gen_clip *c = A->clip;
    if (c->nstrokes < AV_GEN_MAX_STROKES) {
        c->strokes[c->nstrokes][0] = (int)lround(t0 * FPS);
        c->strokes[c->nstrokes][1] = (int)lround(t1 * FPS);
        c->nstrokes++;
    }
}

/* Time of a stroke turning a tentacle by `deg`: its tip moves about
 * 0.6 cm per degree. */
static double tstroke_time(double deg, double base)
{
    double cm = 0.6 * fabs(deg), t = base * sqrt(cm / 8.0);
    double tmin = sqrt(6 * cm * 0.01 / TIP_ACCEL_MAX);
    return t > tmin ? t : tmin;
}

/* Picks `n` distinct tentacles into out[] (sorted) and names them in hand. */
static void pick(tauthor *A, int n, int out[AV_TENTACLES])
{
    int used[AV_TENTACLES] = {0}, m = 0;
    while (m < n) {
        int k = av_rng_int(&A->rng, AV_TENTACLES);
        if (!used[k]) {
            used[k] = 1;
            m++;
        }
    }
    m = 0;
    size_t len = 0;
    A->clip->hand[0] = '\0';
    for (int k = 0; k < AV_TENTACLES; k++)
        if (used[k]) {
            out[m++] = k;
            len += (size_t)snprintf(A->clip->hand + len, sizeof A->clip->hand - len, "%s%d",
                                    len ? "," : "", k + 1);
            if (len >= sizeof A->clip->hand)
                len = sizeof A->clip->hand - 1;
        }
    if (n == AV_TENTACLES)
        snprintf(A->clip->hand, sizeof A->clip->hand, "all");
}

/* ==== Units ==== */

/* The tentacles in who[] hold together, then sink back to rest one after
 * the other (`stagger` seconds apart). */
static void hold_and_return(tauthor *A, const int *who, int n, double hold_lo, double hold_hi,
                            double ret_lo, double ret_hi, double stagger)
{
    tsync(A);
    for (int i = 0; i < n; i++)
        thold(A, who[i], TR(A, hold_lo, hold_hi));
    double t = tsync(A), ret = TR(A, ret_lo, ret_hi);
    for (int i = 0; i < n; i++)
        tkey(A, who[i], t + ret + stagger * i, TR(A, -3, 5), 0);
}

static void tu_beats(tauthor *A, int n, int amp, int fast)
{
    int who[AV_TENTACLES];
    pick(A, n, who);
    double t = tsync(A), prep = TR(A, 0.35, 0.6);
    double ready = TR(A, 45, 70), swing = TR(A, -10, 10);
    static const double AMP[3][2] = {{14, 22}, {24, 34}, {34, 48}};
    double base = fast ? TR(A, 0.10, 0.14) : TR(A, 0.18, 0.26);
    for (int i = 0; i < n; i++)
        tkey(A, who[i], t + prep + 0.04 * i, ready + TR(A, -5, 5), swing);
    t += prep;
    int beats = 3 + av_rng_int(&A->rng, 4);
    for (int b = 0; b < beats && !A->failed; b++) {
        double d = TR(A, AMP[amp][0], AMP[amp][1]), ts = tstroke_time(d, base);
        double tr = ts * TR(A, 1.3, 2.0), back = ready + TR(A, -4, 4), th = TR(A, 0.05, 0.15);
        for (int i = 0; i < n; i++) { /* stroke, a short hold, recovery */
            double sw = swing + TR(A, -4, 4);
            tkey(A, who[i], t + ts + 0.04 * i, back - d, sw);
            tkey(A, who[i], t + ts + th + 0.04 * i, back - d, sw);
            tkey(A, who[i], t + ts + th + tr + 0.04 * i, back, swing);
        }
        tstroke(A, t, t + ts);
        t += ts + th + tr + (av_rng_chance(&A->rng, 0.2) ? TR(A, 0.1, 0.3) : 0);
    }
    hold_and_return(A, who, n, 0.2, 0.6, 0.5, 0.8, 0.04);
}

/* Raise and hold (a presentation), several tentacles or all (a spread). */
static void tu_raise(tauthor *A, int n, int curl)
{
    int who[AV_TENTACLES];
    pick(A, n, who);
    double t = tsync(A), rise = TR(A, 0.45, 0.7), lift = TR(A, 45, 70);
    for (int i = 0; i < n; i++) {
        int k = who[i];
        if (curl) { /* the tip curls: distal joints bend most */
            static const double W[AV_TENTACLE_JOINTS] = {0.15, 0.2, 0.3, 0.35};
            memcpy(A->weight[k], W, sizeof W);
        }
        tkey(A, k, t + rise + 0.03 * i, lift + TR(A, -6, 6), TR(A, -12, 12));
    }
    tstroke(A, t, t + rise);
    hold_and_return(A, who, n, 0.6, 1.2, 0.6, 0.9, 0.03);
}

/* Point: one front tentacle straightens up toward the listener. */
static void tu_point(tauthor *A)
{
    int k = av_rng_chance(&A->rng, 0.5) ? 0 : AV_TENTACLES - 1; /* the two at the front */
    snprintf(A->clip->hand, sizeof A->clip->hand, "%d", k + 1);
    static const double W[AV_TENTACLE_JOINTS] = {0.4, 0.3, 0.2, 0.1};
    memcpy(A->weight[k], W, sizeof W);
    double t = tsync(A), d = TR(A, 0.35, 0.5);
    tkey(A, k, t + d, TR(A, 70, 85), k == 0 ? TR(A, 5, 15) : TR(A, -15, -5));
    tstroke(A, t, t + d);
    thold(A, k, TR(A, 0.8, 1.4));
    double back = TR(A, 0.6, 0.8);
    tkey(A, k, A->t[k] + back, TR(A, -3, 5), 0);
}

/* Wave: one tentacle raised, swinging side to side. */
static void tu_wave(tauthor *A)
{
    int who[AV_TENTACLES];
    pick(A, 1, who);
    int k = who[0];
    double t = tsync(A), rise = TR(A, 0.45, 0.6), lift = TR(A, 50, 65);
    tkey(A, k, t + rise, lift, 0);
    double amp = TR(A, 14, 20), half = TR(A, 0.2, 0.28), start = A->t[k];
    int cycles = 3 + av_rng_int(&A->rng, 3);
    for (int c = 0; c < 2 * cycles; c++)
        tkey(A, k, A->t[k] + (c == 0 ? half / 2 : half), lift, (c % 2 ? -1 : 1) * amp);
    tkey(A, k, A->t[k] + half / 2, lift, 0);
    tstroke(A, start, A->t[k]);
    tkey(A, k, A->t[k] + TR(A, 0.6, 0.8), TR(A, -3, 5), 0);
}

static void tu_idle(tauthor *A, double seconds)
{
    double end = tsync(A) + seconds;
    while (!A->failed && A->t[0] < end - 1.0) {
        double t = tsync(A);
        for (int k = 0; k < AV_TENTACLES; k++)
            tkey(A, k, t + TR(A, 1.0, 2.0), TR(A, -4, 12), TR(A, -6, 6));
    }
}

/* ==== Sampling and checks ==== */

enum { TK_IDLE, TK_BEAT, TK_PRESENT, TK_SPREAD, TK_POINT, TK_WAVE };

typedef struct tspec {
    int kind, n, amp, fast;
} tspec;

static void tperform(tauthor *A, const tspec *sp)
{
    switch (sp->kind) {
    case TK_IDLE: tu_idle(A, TR(A, 8, 12)); break;
    case TK_BEAT: tu_beats(A, sp->n, sp->amp, sp->fast); break;
    case TK_PRESENT: tu_raise(A, sp->n, 1); break;
    case TK_SPREAD: tu_raise(A, AV_TENTACLES, 0); break;
    case TK_POINT: tu_point(A); break;
    default: tu_wave(A); break;
    }
    double t = tsync(A);
    for (int k = 0; k < AV_TENTACLES; k++)
        thold(A, k, TR(A, 0.3, 0.5));
    /* the body bobs and sways under it all */
    double v[B_NDOF] = {0}, bt = 0;
    av_curve_key(&A->body, 0, v, AV_KEY_EASE, A->err);
    while (bt < t + 0.5 && !A->failed) {
        bt += TR(A, 1.2, 2.5);
        v[B_X] = TR(A, -2, 2);
        v[B_Y] = TR(A, -2, 2);
        v[B_RX] = TR(A, -4, 4);
        v[B_RY] = TR(A, -8, 8);
        v[B_RZ] = TR(A, -4, 4);
        v[B_MANTLE_RX] = TR(A, -8, 8);
        v[B_MANTLE_RZ] = TR(A, -6, 6);
        if (av_curve_key(&A->body, bt, v, AV_KEY_FLOW, A->err) != 0)
            A->failed = 1;
    }
}

static void set_rot(av_bvh *b, int f, int joint, const double R[9])
{
    const av_bvh_joint *j = &b->joints[joint];
    double *row = b->motion + (size_t)f * b->nchannels + j->first_channel;
    double a[3];
    av_euler_zxy(R, &a[0], &a[1], &a[2]);
    for (int c = 0; c < j->nchannels; c++)
        if (j->channel[c] >= AV_CH_XROT)
            row[c] = a[j->channel[c] - AV_CH_XROT];
}

static void sample_frame(const tauthor *A, av_bvh *b, int f, const int first[AV_TENTACLES])
{
    double t = (double)f / FPS, v[B_NDOF], R[9];
    av_curve_eval(&A->body, t, v);
    double *row = b->motion + (size_t)f * b->nchannels;
    row[0] = v[B_X];
    row[1] = BODY_Y + v[B_Y];
    row[2] = v[B_Z];
    av_rot_zxy(v[B_RX], v[B_RY], v[B_RZ], R);
    set_rot(b, f, 0, R);
    av_rot_zxy(v[B_MANTLE_RX], 0, v[B_MANTLE_RZ], R);
    set_rot(b, f, 1, R);
    for (int k = 0; k < AV_TENTACLES; k++) {
        double d[3], a = tentacle_angle(k);
        tentacle_dir(k, d);
        double across[3] = {cos(a), 0, -sin(a)}, up[3] = {0, 1, 0};
        /* + lift raises the tip: across x dir points up and out */
        double c[3] = {across[1] * d[2] - across[2] * d[1], across[2] * d[0] - across[0] * d[2],
                       across[0] * d[1] - across[1] * d[0]};
        double sign = c[1] > 0 ? 1 : -1;
        double ripple = 9.0 * sin(2 * M_PI * t / A->ripple_period + A->ripple_phase[k]) +
                        3.0 * sin(2 * M_PI * A->quiver_freq * t + A->quiver_phase[k]);
        for (int j = 0; j < AV_TENTACLE_JOINTS; j++) {
            double q[T_NDOF], Rl[9], Rs[9];
            av_curve_eval(&A->arm[k], t - j * A->lag, q);
            double lift = (q[T_LIFT] + ripple) * A->weight[k][j];
            av_rot_axis_angle(across, sign * lift, Rl);
            av_rot_axis_angle(up, q[T_SWING] * A->weight[k][j], Rs);
            av_mat3_mul(Rs, Rl, R);
            set_rot(b, f, first[k] + j, R);
        }
    }
}

/* Every rotation within MAX_BEND_DEG (tentacle joints), per-frame steps of
 * channels and tips within bounds. */
static int tentacle_check(const av_bvh *b, const char *name, av_error *err)
{
    for (int c = 3; c < b->nchannels; c++)
        for (int f = 0; f < b->nframes; f++) {
            double v = b->motion[(size_t)f * b->nchannels + c];
            if (c >= 9 && fabs(v) > MAX_BEND_DEG)
                return av_error_set(err, "%s: frame %d: channel %d = %.1f deg beyond %.0f",
                                    name, f, c, v, MAX_BEND_DEG);
            if (f > 0 && fabs(v - b->motion[(size_t)(f - 1) * b->nchannels + c]) > MAX_STEP_DEG)
                return av_error_set(err, "%s: frame %d: channel %d turns more than %.0f deg",
                                    name, f, c, MAX_STEP_DEG);
        }
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    double (*prev)[3] = malloc((size_t)b->njoints * sizeof *prev);
    int rc = pos && rot && prev ? 0 : av_error_set(err, "%s: out of memory", name);
    for (int f = 0; f < b->nframes && rc == 0; f++) {
        av_fk_frame(b, f, pos, rot);
        for (int j = 0; j < b->njoints && f > 0 && rc == 0; j++) {
            double d[3] = {pos[j][0] - prev[j][0], pos[j][1] - prev[j][1], pos[j][2] - prev[j][2]};
            double step = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            if (strstr(b->joints[j].name, "_Tip") && !b->joints[j].is_end_site &&
                step > MAX_TIP_STEP_CM)
                rc = av_error_set(err, "%s: frame %d: %s moves %.1f cm in one frame", name, f,
                                  b->joints[j].name, step);
        }
        memcpy(prev, pos, (size_t)b->njoints * sizeof *pos);
    }
    free(pos);
    free(rot);
    free(prev);
    return rc;
}

static void tauthor_init(tauthor *A, uint64_t seed, av_gen_clip *clip, av_error *err)
{
    memset(A, 0, sizeof *A);
    av_rng_seed(&A->rng, seed);
    A->clip = clip;
    A->err = err;
    A->lag = TR(A, 0.03, 0.06);
    A->ripple_period = TR(A, 1.4, 2.4);
    A->quiver_freq = TR(A, 2.5, 3.5);
    av_curve_init(&A->body, B_NDOF);
    static const double W[AV_TENTACLE_JOINTS] = {0.3, 0.27, 0.23, 0.2};
    for (int k = 0; k < AV_TENTACLES; k++) {
        av_curve_init(&A->arm[k], T_NDOF);
        memcpy(A->weight[k], W, sizeof W);
        A->ripple_phase[k] = TR(A, 0, 2 * M_PI);
        A->quiver_phase[k] = TR(A, 0, 2 * M_PI);
        tkey(A, k, 0, TR(A, -3, 5), 0);
        thold(A, k, TR(A, 0.2, 0.4));
    }
}

static void tauthor_free(tauthor *A)
{
    for (int k = 0; k < AV_TENTACLES; k++)
        av_curve_free(&A->arm[k]);
    av_curve_free(&A->body);
}

static const char *const TK_NAMES[] = {"idle", "beat", "present", "spread", "point", "wave"};
static const char *const TAMP[3] = {"small", "medium", "large"};

static int tmake_clip(av_gen_set *set, const tspec *sp, av_error *err)
{
    char base[48];
    if (sp->kind == TK_BEAT)
        snprintf(base, sizeof base, "beat_%s_%s", TAMP[sp->amp], sp->fast ? "fast" : "slow");
    else
        snprintf(base, sizeof base, "%s", TK_NAMES[sp->kind]);
    av_gen_clip *clip = av_gen_add_clip(set, base, err);
    if (!clip)
        return -1;
    int index = set->nclips - 1;
    snprintf(clip->kind, sizeof clip->kind, "%s", TK_NAMES[sp->kind]);
    if (sp->kind == TK_BEAT) {
        snprintf(clip->amplitude, sizeof clip->amplitude, "%s", TAMP[sp->amp]);
        snprintf(clip->speed, sizeof clip->speed, "%s", sp->fast ? "fast" : "slow");
    }
    av_error why;
    for (int attempt = 0; attempt < MAX_ATTEMPTS; attempt++) {
        tauthor A;
        clip->nstrokes = 0;
        snprintf(clip->hand, sizeof clip->hand, "none");
        tauthor_init(&A, av_gen_clip_seed(set->seed, index, attempt), clip, err);
        tperform(&A, sp);
        int first[AV_TENTACLES], rc = A.failed ? -1 : 0;
        if (rc == 0) {
            double end = 0;
            for (int k = 0; k < AV_TENTACLES; k++)
                end = fmax(end, A.t[k]);
            int nframes = (int)ceil((end + 0.3) * FPS) + 1;
            rc = tentacle_skeleton(&clip->bvh, nframes, first, err);
            for (int f = 0; f < nframes && rc == 0; f++)
                sample_frame(&A, &clip->bvh, f, first);
        }
        tauthor_free(&A);
        if (rc != 0)
            return av_error_prefix(err, "generating %s", clip->name);
        if (tentacle_check(&clip->bvh, clip->name, &why) == 0)
            return 0;
        av_bvh_free(&clip->bvh);
    }
    return av_error_set(err, "generating %s: no attempt of %d passes the checks; the last: "
                        "%s", clip->name, MAX_ATTEMPTS, why.msg);
}

int av_gen_tentacles(const av_gen_options *opt, av_gen_set *set, av_error *err)
{
    size_t len = 0;
    for (int k = 0; k < AV_TENTACLES; k++)
        len += (size_t)snprintf(set->effectors + len, sizeof set->effectors - len,
                                "%sTentacle%d_Tip", k ? "," : "", k + 1);
    static const tspec FIXED[] = {
        {TK_IDLE, 0, 0, 0}, {TK_IDLE, 0, 0, 0}, {TK_PRESENT, 1, 0, 0}, {TK_PRESENT, 2, 0, 0},
        {TK_PRESENT, 3, 0, 0}, {TK_SPREAD, 8, 0, 0}, {TK_SPREAD, 8, 0, 0}, {TK_POINT, 1, 0, 0},
        {TK_POINT, 1, 0, 0}, {TK_WAVE, 1, 0, 0}, {TK_WAVE, 1, 0, 0}, {TK_IDLE, 0, 0, 0},
    };
    for (size_t i = 0; i < sizeof FIXED / sizeof FIXED[0]; i++)
        if (tmake_clip(set, &FIXED[i], err) != 0)
            return -1;
    for (int n = 0;; n++) {
        static const int GROUP[3] = {3, 5, 8}; /* tentacles beating together */
        tspec b = {TK_BEAT, GROUP[n % 3], (n / 3) % 3, (n / 9) % 2};
        if (tmake_clip(set, &b, err) != 0)
            return -1;
        if (n % 8 == 7) {
            tspec idle = {TK_IDLE, 0, 0, 0};
            if (tmake_clip(set, &idle, err) != 0)
                return -1;
        }
        if (n >= 17 && av_gen_seconds(set) >= 60 * opt->minutes)
            return 0;
    }
}
