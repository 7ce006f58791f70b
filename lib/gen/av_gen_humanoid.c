/* av_gen_humanoid: the humanoid preset's clips (see av_gen_humanoid.h).
 *
 * Units are centimetres and seconds. Hand targets are in the chest's frame
 * (origin at the Chest joint, x toward the character's left, y up, z
 * forward); the shoulder joints sit at (+-19, 21, -1) in it and the hands
 * hang at about (+-22, -33, 2) in the rest pose.
 */
#include "av_gen_humanoid.h"
#include "av_curve.h"
#include "av_humanoid.h"
#include "av_rng.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ==== Authoring state ==== */

#define MAX_ATTEMPTS 12
#define MIN_ELBOW 18.0    /* degrees: gestures keep the elbow soft */
#define HAND_ACCEL_MAX 20.0 /* m/s^2 a stroke is timed for, under the check's bound */
#define MOVE_SPEED_MAX 1.5  /* m/s, peak chord speed of a move between two keys (arcs are longer) */
#define JOINT_SPEED_MAX 330.0 /* deg/s, peak joint speed of a move, under the check's 15/frame */

enum { KIND_IDLE, KIND_BEAT, KIND_PRESENT, KIND_SPREAD, KIND_POINT, KIND_WAVE, KIND_SHRUG,
       KIND_NOD, KIND_CYCLE, KIND_SHAKE };
enum { HAND_LEFT = 1, HAND_RIGHT = 2, HAND_BOTH = 3 };

typedef struct spec {
    int kind, hands, amp, speed, height, variant;
} spec;

typedef struct author {
    av_rng rng;
    av_curve arm[2];   /* AV_ARM_NDOF: the keyed arm poses */
    av_curve drift[2]; /* AV_ARM_NDOF: slow small noise added to them */
    av_curve body;     /* AV_BODY_NDOF: gestural trunk and head keys */
    av_curve sway;     /* AV_BODY_NDOF: weight shifts */
    double tarm[2];    /* each arm's last key time */
    double lag;        /* forearm and wrist trail the upper arm by this */
    double breath_period, breath_phase;
    double micro_freq[3], micro_phase[2][4][3], micro_amp; /* restless hands, below */
    av_gen_clip *clip;
    av_error *err;
    int failed;
} author;

static double rnd(author *A, double lo, double hi)
{
    return av_rng_range(&A->rng, lo, hi);
}

/* A uniform draw from the clip's generator: every authoring function has its
 * `author *A` in scope, and reads better with the ranges alone. */
#define R(lo, hi) rnd(A, (lo), (hi))

static int hand_side(int hands, int s)
{
    return (hands >> s) & 1; /* HAND_LEFT = bit 0 = AV_SIDE_LEFT */
}

static void check_key(author *A, int rc)
{
    if (rc != 0)
        A->failed = 1;
}

/* ==== Arm keys ==== */

static void arm_key(author *A, int s, double t, const double p[AV_ARM_NDOF], int mode)
{
    if (A->failed)
        return;
    if (t < A->tarm[s])
        t = A->tarm[s];
    check_key(A, av_curve_key(&A->arm[s], t, p, mode, A->err));
    A->tarm[s] = t;
}

static void arm_last(author *A, int s, double p[AV_ARM_NDOF])
{
    if (A->arm[s].n > 0)
        av_curve_end(&A->arm[s], p);
}

static void arm_move(author *A, int s, double dur, const double p[AV_ARM_NDOF], int mode)
{
    arm_key(A, s, A->tarm[s] + dur, p, mode);
}

static void arm_hold(author *A, int s, double dur)
{
    double p[AV_ARM_NDOF];
    arm_last(A, s, p);
    arm_move(A, s, dur, p, AV_KEY_EASE);
}

/* Both arms hold until the later one is done: units start together. */
static double sync_arms(author *A)
{
    double t = fmax(A->tarm[0], A->tarm[1]);
    for (int s = 0; s < 2; s++)
        if (A->tarm[s] < t)
            arm_hold(A, s, t - A->tarm[s]);
    return t;
}

/* A relaxed hanging arm, a little different each time. */
static void rest_arm(author *A, double p[AV_ARM_NDOF])
{
    av_humanoid_pose rest;
    av_humanoid_rest_pose(&rest);
    memcpy(p, rest.arm[0], sizeof rest.arm[0]);
    p[AV_ARM_FLEX] += R(-2, 5);
    p[AV_ARM_ABD] += R(-1, 4);
    p[AV_ARM_TWIST] += R(-4, 8);
    p[AV_ARM_ELBOW] += R(-4, 10);
    p[AV_ARM_PRON] += R(-5, 10);
}

/* The arm reaching a point of gesture space: `out` is measured away from the
 * body's midline on that arm's side (negative: across it). */
static void reach(author *A, int s, double out, double y, double z, double swivel,
                  double pron, double p[AV_ARM_NDOF])
{
    rest_arm(A, p);
    double target[3] = {s == AV_SIDE_LEFT ? out : -out, y, z};
    av_humanoid_arm_ik(s, target, swivel, MIN_ELBOW, p);
    p[AV_ARM_PRON] = pron;
}

/* Hands resting together in front of the belly. */
static void home_arm(author *A, int s, double p[AV_ARM_NDOF])
{
    reach(A, s, R(7, 10), R(-26, -21), R(18, 23), R(8, 20), R(20, 45), p);
    p[AV_ARM_WRIST_FLEX] = R(10, 25);
}

/* At least `nominal` seconds, and enough that the wrist's move from the arm's
 * last key to pose p stays under MOVE_SPEED_MAX and HAND_ACCEL_MAX (the
 * smoothstep of a key-to-key move peaks at 1.5 d / T and 6 d / T^2), and
 * every joint under JOINT_SPEED_MAX. */
static double move_time(author *A, int s, const double p[AV_ARM_NDOF], double nominal)
{
    double last[AV_ARM_NDOF], a[3], b[3];
    arm_last(A, s, last);
    av_humanoid_arm_fk(s, last, a);
    av_humanoid_arm_fk(s, p, b);
    double d = 0.01 * sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                           (a[2] - b[2]) * (a[2] - b[2]));
    double turn = 0; /* and no joint turns faster than JOINT_SPEED_MAX at the peak */
    for (int k = 0; k < AV_ARM_NDOF; k++)
        turn = fmax(turn, fabs(p[k] - last[k]));
    double t = fmax(fmax(1.5 * d / MOVE_SPEED_MAX, sqrt(6 * d / HAND_ACCEL_MAX)),
                    1.5 * turn / JOINT_SPEED_MAX);
    return t > nominal ? t : nominal;
}

/* Seconds a stroke of `cm` takes at `base` seconds per 8 cm, never so short
 * that the hand's acceleration would exceed HAND_ACCEL_MAX (smoothstep peaks
 * at 6 d / T^2). */
static double stroke_time(double cm, double base)
{
    double t = base * sqrt(cm / 8.0), tmin = sqrt(6 * cm * 0.01 / HAND_ACCEL_MAX);
    return t > tmin ? t : tmin;
}

static void add_stroke(author *A, double t0, double t1)
{
    av_gen_clip *c = A->clip;
    if (c->nstrokes == AV_GEN_MAX_STROKES)
        return;
    c->strokes[c->nstrokes][0] = (int)lround(t0 * AV_HUMANOID_FPS);
    c->strokes[c->nstrokes][1] = (int)lround(t1 * AV_HUMANOID_FPS);
    c->nstrokes++;
}

/* ==== Body keys ==== */

/* Keys the body curve at t with one degree of freedom changed. */
static void body_set(author *A, av_curve *c, double t, int dof, double value)
{
    if (A->failed)
        return;
    double v[AV_BODY_NDOF] = {0};
    if (c->n > 0) {
        double last = av_curve_end(c, v);
        if (t < last)
            t = last;
    }
    v[dof] = value;
    check_key(A, av_curve_key(c, t, v, AV_KEY_EASE, A->err));
}

/* Holds the body curve's last values at t (so a following change starts there). */
static void body_hold(author *A, av_curve *c, double t)
{
    double v[AV_BODY_NDOF] = {0};
    if (c->n > 0 && av_curve_end(c, v) >= t)
        return;
    if (!A->failed)
        check_key(A, av_curve_key(c, t, v, AV_KEY_EASE, A->err));
}

/* A small head beat with a stroke ending at t. */
static void head_accent(author *A, double t0, double t1, double deg)
{
    body_hold(A, &A->body, t0);
    body_set(A, &A->body, t1, AV_BODY_HEAD_RX, deg);
}

/* ==== Gesture units ==== */

static const char *const AMP_NAMES[3] = {"small", "medium", "large"};
static const char *const SPEED_NAMES[2] = {"slow", "fast"};
static const char *const HEIGHT_NAMES[3] = {"low", "mid", "high"};
static const double HEIGHT_Y[3][2] = {{-20, -12}, {-10, 0}, {0, 12}};

/* The time both arms need to reach their poses p[side] (for the arms in
 * `hands`), at least `nominal`. */
static double moves_time(author *A, int hands, double p[2][AV_ARM_NDOF], double nominal)
{
    double t = nominal;
    for (int s = 0; s < 2; s++)
        if (hand_side(hands, s))
            t = move_time(A, s, p[s], t);
    return t;
}

/* Keys the arms in `hands` at p[side] after `dur`, the second arm `offset`
 * seconds later. */
static void moves(author *A, int hands, double p[2][AV_ARM_NDOF], double t, double dur,
                  double offset, int mode)
{
    for (int s = 0; s < 2; s++)
        if (hand_side(hands, s))
            arm_key(A, s, t + dur + (s ? offset : 0), p[s], mode);
}

static void hold_both(author *A, double lo, double hi)
{
    sync_arms(A);
    double d = R(lo, hi);
    for (int s = 0; s < 2; s++)
        arm_hold(A, s, d);
}

/* Retraction: every arm in `hands` back to rest (or to the hands-together
 * home position). */
static void retract(author *A, int hands, int home)
{
    double t = sync_arms(A), p[2][AV_ARM_NDOF];
    for (int s = 0; s < 2; s++) {
        if (home)
            home_arm(A, s, p[s]);
        else
            rest_arm(A, p[s]);
    }
    double dur = moves_time(A, hands, p, R(0.45, 0.8));
    moves(A, hands, p, t, dur, R(0, 0.06), AV_KEY_EASE);
    /* the trunk and head come back to neutral with the hands */
    body_hold(A, &A->body, t);
    double zero[AV_BODY_NDOF] = {0};
    if (!A->failed)
        check_key(A, av_curve_key(&A->body, fmax(t + dur, A->body.t[A->body.n - 1]), zero,
                                  AV_KEY_EASE, A->err));
}

/* One group of beats at one place of gesture space. With one beating hand,
 * the other often comes up too and follows the rhythm with smaller beats
 * (speakers rarely keep one arm dead still). */
static void beat_group(author *A, const spec *sp, int nbeats, double y)
{
    double t = sync_arms(A);
    double out = R(12, 30), z = R(18, 34), swivel = R(10, 35);
    int palm_up = av_rng_chance(&A->rng, 0.25);
    double pron = palm_up ? R(-80, -40) : R(10, 70);
    static const double AMP_CM[3][2] = {{7, 13}, {14, 24}, {24, 38}};
    double base = sp->speed ? R(0.10, 0.14) : R(0.18, 0.26);
    double offset = R(0, 0.05);
    int hands = sp->hands, flurry = av_rng_chance(&A->rng, sp->speed ? 0.5 : 0.25);
    double gain[2] = {1, 1};
    if (hands != HAND_BOTH && av_rng_chance(&A->rng, 0.75)) {
        gain[hands == HAND_LEFT ? AV_SIDE_RIGHT : AV_SIDE_LEFT] = R(0.4, 0.8);
        hands = HAND_BOTH;
    } else if (hands == HAND_BOTH) {
        gain[1] = R(0.8, 1.1);
    }
    double dir[3] = {R(-0.2, 0.4), -1, R(0, 0.5)};
    double dn = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    double ready[2][AV_ARM_NDOF], place[2][3];
    for (int s = 0; s < 2; s++) {
        double low = gain[s] < 0.9 ? R(2, 6) : 0; /* a companion hand rides lower */
        place[s][0] = out + R(-3, 3);
        place[s][1] = y + R(-2, 2) - low;
        place[s][2] = z + R(-3, 3) - low;
        reach(A, s, place[s][0], place[s][1], place[s][2], swivel, pron, ready[s]);
    }
    double prep = moves_time(A, hands, ready, R(0.3, 0.5));
    moves(A, hands, ready, t, prep, offset, AV_KEY_EASE);
    t += prep;
    if (flurry)
        nbeats += nbeats / 2; /* a flurry runs on */
    for (int b = 0; b < nbeats && !A->failed; b++) {
        double amp = R(AMP_CM[sp->amp][0], AMP_CM[sp->amp][1]);
        /* A quick stroke, a short post-stroke hold, a slower recovery. In a
         * flurry the hand never stops: the stroke goes down one side of a loop
         * and the recovery comes up the other (keys flow through). */
        double ts = stroke_time(amp, base) * (flurry ? 1.5 : 1);
        double th = flurry ? 0 : R(0.05, 0.18), tr = ts * (flurry ? R(1.0, 1.4) : R(1.4, 2.4));
        double jitter[3] = {R(-3, 3), R(-2.5, 2.5), R(-3, 3)}, loop = R(0.25, 0.45);
        double hit[2][AV_ARM_NDOF], back[2][AV_ARM_NDOF], down[2][AV_ARM_NDOF],
            up[2][AV_ARM_NDOF];
        for (int s = 0; s < 2; s++) {
            double a = amp * gain[s], x = place[s][0] + jitter[0], yy = place[s][1] + jitter[1];
            double zz = place[s][2] + jitter[2], dx = a * dir[0] / dn, dy = -a / dn;
            double dz = a * dir[2] / dn, side = 0.7 * a * loop;
            reach(A, s, x + dx, yy + dy, zz + dz, swivel, pron + R(-8, 8), hit[s]);
            reach(A, s, x, yy, zz, swivel, pron, back[s]);
            reach(A, s, x + dx / 2 + side, yy + dy / 2, zz + dz / 2 + side, swivel, pron, down[s]);
            reach(A, s, x + dx / 2 - side, yy + dy / 2, zz + dz / 2 - side, swivel, pron, up[s]);
        }
        /* each key timed from the one before it (IK makes equal steps in
         * space unequal in the joints) */
        double tt = t;
        if (flurry) {
            double d = moves_time(A, hands, down, ts / 2);
            moves(A, hands, down, tt, d, offset, AV_KEY_FLOW);
            tt += d;
            d = moves_time(A, hands, hit, ts / 2);
            moves(A, hands, hit, tt, d, offset, AV_KEY_FLOW);
            tt += d;
            ts = tt - t;
            d = moves_time(A, hands, up, tr / 2);
            moves(A, hands, up, tt, d, offset, AV_KEY_FLOW);
            tt += d;
            d = moves_time(A, hands, back, tr / 2);
            moves(A, hands, back, tt, d, offset, b + 1 == nbeats ? AV_KEY_EASE : AV_KEY_FLOW);
            tr = tt + d - t - ts;
        } else {
            ts = moves_time(A, hands, hit, ts);
            moves(A, hands, hit, t, ts, offset, AV_KEY_EASE);
            moves(A, hands, hit, t, ts + th, offset, AV_KEY_EASE);
            tr = moves_time(A, hands, back, tr);
            moves(A, hands, back, t, ts + th + tr, offset, AV_KEY_EASE);
        }
        add_stroke(A, t, t + ts);
        head_accent(A, t, t + ts, R(1, 3.5));
        head_accent(A, t + ts + th, t + ts + th + tr, R(-0.5, 0.5));
        t += ts + th + tr;
        if (!flurry && av_rng_chance(&A->rng, 0.15))
            t += R(0.08, 0.3); /* a short hold between beats */
    }
}

static void unit_beats(author *A, const spec *sp)
{
    double y = R(HEIGHT_Y[sp->height][0], HEIGHT_Y[sp->height][1]);
    beat_group(A, sp, 3 + av_rng_int(&A->rng, 3), y);
    hold_both(A, 0.1, 0.4);
    if (av_rng_chance(&A->rng, 0.6)) {
        /* a second group somewhere near: the hands travel, then beat again */
        beat_group(A, sp, 2 + av_rng_int(&A->rng, 3), y + R(-6, 6));
        hold_both(A, 0.1, 0.4);
    }
    retract(A, HAND_BOTH, av_rng_chance(&A->rng, 0.3));
}

/* Palm-up presentation: the open hand(s) offered forward and out. */
static void unit_present(author *A, const spec *sp)
{
    double t = sync_arms(A), near[2][AV_ARM_NDOF], open[2][AV_ARM_NDOF];
    double y = R(-16, -8), y2 = R(-12, -2), out = R(26, 36), z = R(34, 44);
    for (int s = 0; s < 2; s++) {
        reach(A, s, R(13, 17), y, R(18, 24), R(10, 25), R(-10, 10), near[s]);
        reach(A, s, out, y2, z, R(15, 30), R(-90, -72), open[s]);
        open[s][AV_ARM_WRIST_FLEX] = R(-25, -10);
    }
    double prep = moves_time(A, sp->hands, near, R(0.35, 0.5));
    moves(A, sp->hands, near, t, prep, 0, AV_KEY_FLOW);
    t += prep;
    double stroke = moves_time(A, sp->hands, open, R(0.35, 0.55));
    moves(A, sp->hands, open, t, stroke, 0, AV_KEY_EASE);
    add_stroke(A, t, t + stroke);
    head_accent(A, t, t + stroke, R(2, 5));
    hold_both(A, 0.5, 1.2);
    retract(A, sp->hands, 0);
}

/* Two-handed spread: hands together in front, then apart, palms down. */
static void unit_spread(author *A, const spec *sp)
{
    (void)sp;
    double t = sync_arms(A), together[2][AV_ARM_NDOF], apart[2][AV_ARM_NDOF];
    double y = R(-12, -4), z = R(26, 34), y2 = y + R(-5, 2), out = R(34, 44), z2 = R(18, 28);
    for (int s = 0; s < 2; s++) {
        reach(A, s, R(6, 9), y, z, R(15, 30), R(60, 80), together[s]);
        reach(A, s, out, y2, z2, R(20, 35), R(30, 60), apart[s]);
    }
    double prep = moves_time(A, HAND_BOTH, together, R(0.4, 0.55));
    moves(A, HAND_BOTH, together, t, prep, 0, AV_KEY_EASE);
    hold_both(A, 0.05, 0.2);
    t = sync_arms(A);
    double stroke = moves_time(A, HAND_BOTH, apart, R(0.4, 0.6));
    moves(A, HAND_BOTH, apart, t, stroke, 0, AV_KEY_EASE);
    add_stroke(A, t, t + stroke);
    hold_both(A, 0.5, 1.0);
    retract(A, HAND_BOTH, 0);
}

/* Deictic: variant 0 forward (at the listener), 1 out to the side, 2 across
 * the body. The head turns a little toward where the hand points. */
static void unit_point(author *A, const spec *sp)
{
    int s = sp->hands == HAND_LEFT ? AV_SIDE_LEFT : AV_SIDE_RIGHT;
    double t = sync_arms(A), p[AV_ARM_NDOF], turn;
    switch (sp->variant % 3) {
    case 0: reach(A, s, R(8, 16), R(0, 10), 52, R(5, 20), R(40, 80), p); turn = 4; break;
    case 1: reach(A, s, 52, R(0, 8), R(12, 24), R(5, 15), R(40, 80), p); turn = 20; break;
    default: reach(A, s, R(-3, 3), R(-4, 6), 50, R(10, 25), R(40, 80), p); turn = -12; break;
    }
    p[AV_ARM_WRIST_FLEX] = R(-5, 5);
    p[AV_ARM_WRIST_DEV] = 0;
    double stroke = move_time(A, s, p, R(0.35, 0.5));
    arm_key(A, s, t + stroke, p, AV_KEY_EASE);
    add_stroke(A, t, t + stroke);
    double yaw = (s == AV_SIDE_LEFT ? 1 : -1) * turn * R(0.6, 1.0);
    body_hold(A, &A->body, t);
    body_set(A, &A->body, t + stroke, AV_BODY_NECK_RY, yaw);
    arm_hold(A, s, R(0.7, 1.4));
    if (av_rng_chance(&A->rng, 0.5)) {
        /* re-emphasis: a small push toward the target and back */
        double push[AV_ARM_NDOF];
        memcpy(push, p, sizeof push);
        push[AV_ARM_FLEX] += R(3, 6);
        push[AV_ARM_ELBOW] -= R(3, 5);
        double t0 = A->tarm[s], d = R(0.15, 0.22);
        arm_move(A, s, d, push, AV_KEY_EASE);
        arm_move(A, s, d * 1.5, p, AV_KEY_EASE);
        add_stroke(A, t0, t0 + d);
        arm_hold(A, s, R(0.3, 0.6));
    }
    retract(A, HAND_BOTH, 0);
}

/* Wave: the hand raised beside the head, the forearm swinging about the
 * upper arm (humeral twist) with the wrist. */
static void unit_wave(author *A, const spec *sp)
{
    int s = sp->hands == HAND_LEFT ? AV_SIDE_LEFT : AV_SIDE_RIGHT;
    double t = sync_arms(A), p[AV_ARM_NDOF];
    double out = R(34, 42), y = R(32, 42), z = R(16, 24), swivel = R(35, 50);
    reach(A, s, out, y, z, swivel, R(-20, 0), p);
    p[AV_ARM_WRIST_FLEX] = R(-20, -5);
    double prep = move_time(A, s, p, R(0.45, 0.65));
    arm_key(A, s, t + prep, p, AV_KEY_EASE);
    double amp = R(7, 11), half = R(0.18, 0.26), start = t + prep;
    int cycles = 3 + av_rng_int(&A->rng, 3);
    for (int k = 0; k < 2 * cycles; k++) {
        /* the hand swings side to side about the elbow */
        double q[AV_ARM_NDOF], sign = (k % 2) ? -1 : 1;
        reach(A, s, out + sign * amp, y - 2, z, swivel, p[AV_ARM_PRON], q);
        q[AV_ARM_WRIST_FLEX] = p[AV_ARM_WRIST_FLEX];
        q[AV_ARM_WRIST_DEV] = -sign * R(6, 12);
        arm_move(A, s, move_time(A, s, q, k == 0 ? half / 2 : half), q, AV_KEY_EASE);
    }
    arm_move(A, s, half / 2, p, AV_KEY_EASE);
    add_stroke(A, start, A->tarm[s]);
    body_hold(A, &A->body, t);
    body_set(A, &A->body, start, AV_BODY_HEAD_RZ, (s == AV_SIDE_LEFT ? 1 : -1) * R(2, 5));
    arm_hold(A, s, R(0.1, 0.3));
    retract(A, HAND_BOTH, 0);
}

/* Shrug: shoulders up, elbows bent, forearms out, palms up, head tilted. */
static void unit_shrug(author *A, const spec *sp)
{
    (void)sp;
    double t = sync_arms(A), p[2][AV_ARM_NDOF];
    double elev = R(12, 20), out = R(26, 34), y = R(-18, -10), z = R(16, 24);
    for (int s = 0; s < 2; s++) {
        rest_arm(A, p[s]);
        p[s][AV_ARM_CLAV_ELEV] = elev + R(-2, 2);
        p[s][AV_ARM_CLAV_PROTRACT] = R(2, 6);
        double target[3] = {s == AV_SIDE_LEFT ? out : -out, y, z};
        av_humanoid_arm_ik(s, target, R(20, 35), MIN_ELBOW, p[s]);
        p[s][AV_ARM_PRON] = R(-90, -70);
        p[s][AV_ARM_WRIST_FLEX] = R(-20, -8);
    }
    double rise = moves_time(A, HAND_BOTH, p, R(0.3, 0.45));
    moves(A, HAND_BOTH, p, t, rise, R(0, 0.04), AV_KEY_EASE);
    add_stroke(A, t, t + rise);
    double tilt = (av_rng_chance(&A->rng, 0.5) ? 1 : -1) * R(5, 10);
    body_hold(A, &A->body, t);
    body_set(A, &A->body, t + rise, AV_BODY_NECK_RZ, tilt);
    body_set(A, &A->body, t + rise, AV_BODY_HEAD_RX, R(-4, -1));
    hold_both(A, 0.35, 0.7);
    body_hold(A, &A->body, sync_arms(A));
    retract(A, HAND_BOTH, 0);
}

/* Nod-like head beats, the hands resting (hanging or together in front). */
static void unit_nod(author *A, const spec *sp)
{
    (void)sp;
    double t = sync_arms(A);
    int home = av_rng_chance(&A->rng, 0.5);
    if (home) {
        double p[2][AV_ARM_NDOF];
        for (int s = 0; s < 2; s++)
            home_arm(A, s, p[s]);
        moves(A, HAND_BOTH, p, t, moves_time(A, HAND_BOTH, p, R(0.5, 0.7)), 0, AV_KEY_EASE);
        t = sync_arms(A);
    }
    int nods = 2 + av_rng_int(&A->rng, 2);
    body_hold(A, &A->body, t);
    for (int k = 0; k < nods; k++) {
        double down = R(0.15, 0.22), up = R(0.2, 0.3);
        body_set(A, &A->body, t + down, AV_BODY_HEAD_RX, R(9, 15));
        body_set(A, &A->body, t + down + up, AV_BODY_HEAD_RX, R(0, 2));
        add_stroke(A, t, t + down);
        t += down + up + (av_rng_chance(&A->rng, 0.3) ? R(0.1, 0.3) : 0);
    }
    body_set(A, &A->body, t + 0.2, AV_BODY_HEAD_RX, 0);
    for (int s = 0; s < 2; s++)
        arm_hold(A, s, t + 0.3 - A->tarm[s]);
    if (home)
        retract(A, HAND_BOTH, 0);
}

/* A head shake ("no"): the head turns left and right a few times, each swing
 * a little smaller, the hands resting. */
static void unit_shake(author *A, const spec *sp)
{
    (void)sp;
    double t = sync_arms(A), amp = R(12, 20);
    int swings = 3 + av_rng_int(&A->rng, 3), side = av_rng_chance(&A->rng, 0.5) ? 1 : -1;
    body_hold(A, &A->body, t);
    for (int k = 0; k < swings; k++, side = -side) {
        double dur = R(0.18, 0.26);
        body_set(A, &A->body, t + dur, AV_BODY_HEAD_RY, side * amp);
        if (k == 0)
            add_stroke(A, t, t + dur);
        t += dur;
        amp *= R(0.75, 0.9);
    }
    body_set(A, &A->body, t + 0.25, AV_BODY_HEAD_RY, 0);
    for (int s = 0; s < 2; s++)
        arm_hold(A, s, t + 0.35 - A->tarm[s]);
}

/* Cyclic gesture (searching for a word, "and so on"): the hand(s) roll
 * forward circles in front of the body, never stopping until the last. */
static void unit_cycle(author *A, const spec *sp)
{
    double t = sync_arms(A), out = R(14, 26), y = R(-12, 0), z = R(28, 36), r = R(6, 11);
    double period = fmax(R(0.5, 0.8), 2 * M_PI * sqrt(0.01 * r / 12.0)), swivel = R(10, 30);
    double pron = R(0, 60), start[2][AV_ARM_NDOF];
    for (int s = 0; s < 2; s++)
        reach(A, s, out, y + r, z, swivel, pron, start[s]);
    double prep = moves_time(A, sp->hands, start, R(0.35, 0.55));
    moves(A, sp->hands, start, t, prep, 0, AV_KEY_EASE);
    t += prep;
    int loops = 3 + av_rng_int(&A->rng, 4);
    double t0 = t;
    for (int q = 1; q <= 4 * loops; q++) {
        double a = q * M_PI / 2, p[2][AV_ARM_NDOF]; /* top, front, bottom, back, top */
        for (int s = 0; s < 2; s++)
            reach(A, s, out, y + r * cos(a), z + r * sin(a), swivel, pron, p[s]);
        double quarter = moves_time(A, sp->hands, p, period / 4);
        moves(A, sp->hands, p, t, quarter, 0, q == 4 * loops ? AV_KEY_EASE : AV_KEY_FLOW);
        t += quarter;
    }
    add_stroke(A, t0, t);
    hold_both(A, 0.1, 0.4);
    retract(A, HAND_BOTH, 0);
}

/* Standing: the hands drift, sometimes rest together in front for a while. */
static void unit_idle(author *A, double seconds)
{
    double t0 = sync_arms(A), end = t0 + seconds;
    while (!A->failed && fmax(A->tarm[0], A->tarm[1]) < end - 1.5) {
        int clasp = av_rng_chance(&A->rng, 0.3);
        double t = sync_arms(A), p[2][AV_ARM_NDOF];
        for (int s = 0; s < 2; s++) {
            if (clasp)
                home_arm(A, s, p[s]);
            else
                rest_arm(A, p[s]);
        }
        double dur = moves_time(A, HAND_BOTH, p, R(0.8, 1.6));
        moves(A, HAND_BOTH, p, t, dur, R(0, 0.4),
              av_rng_chance(&A->rng, 0.5) ? AV_KEY_EASE : AV_KEY_FLOW);
        for (int s = 0; s < 2; s++)
            arm_hold(A, s, R(0.5, 2.0));
        if (clasp)
            retract(A, HAND_BOTH, 0);
    }
    sync_arms(A);
}

/* ==== Layers: weight shifts, breathing, drift ==== */

static void sway_layer(author *A, double end, double gap_lo, double gap_hi, double size)
{
    double t = 0, v[AV_BODY_NDOF] = {0};
    check_key(A, av_curve_key(&A->sway, 0, v, AV_KEY_EASE, A->err));
    double side = av_rng_chance(&A->rng, 0.5) ? 1 : -1;
    while (t < end && !A->failed) {
        double shift = R(0.8, 1.5), x = side * size * R(0.5, 1.0);
        t += R(gap_lo, gap_hi);
        memset(v, 0, sizeof v);
        v[AV_BODY_HIPS_X] = x;
        v[AV_BODY_HIPS_Y] = -fabs(x) * 0.15;
        v[AV_BODY_HIPS_RZ] = 0.7 * x;
        v[AV_BODY_HIPS_RY] = R(-3, 3);
        v[AV_BODY_SPINE_RZ] = -0.4 * x;
        v[AV_BODY_CHEST_RZ] = -0.2 * x;
        v[AV_BODY_HEAD_RZ] = -0.1 * x;
        v[AV_BODY_SPINE_RX] = R(-1, 2);
        check_key(A, av_curve_key(&A->sway, t, v, AV_KEY_EASE, A->err));
        t += shift;
        check_key(A, av_curve_key(&A->sway, t, v, AV_KEY_EASE, A->err));
        side = -side;
    }
}

/* Hands are never quite still: a slow wander of the arm angles, livelier
 * while gesturing (`size` scales it). */
static void drift_layer(author *A, int s, double end, double size)
{
    double v[AV_ARM_NDOF] = {0}, t = 0;
    check_key(A, av_curve_key(&A->drift[s], 0, v, AV_KEY_FLOW, A->err));
    while (t < end && !A->failed) {
        t += R(0.35, 0.8);
        v[AV_ARM_FLEX] = 2.0 * size * av_rng_normal(&A->rng);
        v[AV_ARM_ABD] = 1.5 * size * av_rng_normal(&A->rng);
        v[AV_ARM_TWIST] = 3.0 * size * av_rng_normal(&A->rng);
        v[AV_ARM_ELBOW] = 3.0 * size * av_rng_normal(&A->rng);
        v[AV_ARM_WRIST_FLEX] = 4.0 * size * av_rng_normal(&A->rng);
        for (int k = 0; k < AV_ARM_NDOF; k++)
            v[k] = fmax(-7, fmin(7, v[k]));
        check_key(A, av_curve_key(&A->drift[s], t, v, AV_KEY_FLOW, A->err));
    }
}

/* ==== Sampling ==== */

static double end_time(const author *A)
{
    double t = fmax(A->tarm[0], A->tarm[1]);
    if (A->body.n > 0)
        t = fmax(t, A->body.t[A->body.n - 1]);
    return t + 0.3;
}

/* Micro-motion: a person's arms are never still, even in a hold. Three
 * incommensurate sines (1.3-3.3 Hz, random phases) per arm angle, well under a
 * degree each: the hand wanders by millimetres, irregularly. */
static const int MICRO_DOF[4] = {AV_ARM_FLEX, AV_ARM_ABD, AV_ARM_ELBOW, AV_ARM_WRIST_FLEX};

static double micro(const author *A, int s, int k, double t)
{
    double v = 0;
    for (int i = 0; i < 3; i++)
        v += sin(2 * M_PI * A->micro_freq[i] * t + A->micro_phase[s][k][i]) / (1 + i);
    return A->micro_amp * v;
}

static void sample_pose(const author *A, double t, av_humanoid_pose *p)
{
    double sway[AV_BODY_NDOF];
    av_curve_eval(&A->body, t, p->body);
    av_curve_eval(&A->sway, t, sway);
    for (int k = 0; k < AV_BODY_NDOF; k++)
        p->body[k] += sway[k];
    double breath = sin(2 * M_PI * t / A->breath_period + A->breath_phase);
    p->body[AV_BODY_CHEST_RX] += 0.6 * breath;
    p->body[AV_BODY_SPINE_RX] += 0.3 * breath;
    for (int s = 0; s < 2; s++) {
        double lagged[AV_ARM_NDOF], drift[AV_ARM_NDOF];
        av_curve_eval(&A->arm[s], t, p->arm[s]);
        av_curve_eval(&A->arm[s], t - A->lag, lagged);
        av_curve_eval(&A->drift[s], t, drift);
        for (int k = AV_ARM_ELBOW; k < AV_ARM_NDOF; k++)
            p->arm[s][k] = lagged[k];
        for (int k = 0; k < AV_ARM_NDOF; k++)
            p->arm[s][k] += drift[k];
        for (int k = 0; k < 4; k++)
            p->arm[s][MICRO_DOF[k]] += micro(A, s, k, t) * (k == 3 ? 2 : 1);
        p->arm[s][AV_ARM_CLAV_ELEV] += 0.8 * breath;
    }
}

static int sample_clip(author *A, av_bvh *bvh)
{
    double end = end_time(A);
    int nframes = (int)ceil(end * AV_HUMANOID_FPS) + 1;
    if (av_humanoid_skeleton(bvh, nframes, A->err) != 0)
        return -1;
    for (int f = 0; f < nframes; f++) {
        av_humanoid_pose p;
        sample_pose(A, (double)f / AV_HUMANOID_FPS, &p);
        av_humanoid_set_frame(bvh, f, &p);
    }
    return 0;
}

/* ==== One clip ==== */

static void author_init(author *A, uint64_t seed, av_gen_clip *clip, av_error *err)
{
    memset(A, 0, sizeof *A);
    av_rng_seed(&A->rng, seed);
    for (int s = 0; s < 2; s++) {
        av_curve_init(&A->arm[s], AV_ARM_NDOF);
        av_curve_init(&A->drift[s], AV_ARM_NDOF);
    }
    av_curve_init(&A->body, AV_BODY_NDOF);
    av_curve_init(&A->sway, AV_BODY_NDOF);
    A->lag = R(0.03, 0.07);
    A->breath_period = R(3.5, 5.0);
    A->breath_phase = R(0, 2 * M_PI);
    A->micro_amp = R(0.3, 0.6);
    for (int i = 0; i < 3; i++)
        A->micro_freq[i] = R(1.3 + 0.7 * i, 1.9 + 0.7 * i);
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < 4; k++)
            for (int i = 0; i < 3; i++)
                A->micro_phase[s][k][i] = R(0, 2 * M_PI);
    A->clip = clip;
    A->err = err;
    for (int s = 0; s < 2; s++) {
        double p[AV_ARM_NDOF];
        rest_arm(A, p);
        arm_key(A, s, 0, p, AV_KEY_EASE);
        arm_hold(A, s, R(0.2, 0.5));
    }
    body_hold(A, &A->body, 0);
}

static void author_free(author *A)
{
    for (int s = 0; s < 2; s++) {
        av_curve_free(&A->arm[s]);
        av_curve_free(&A->drift[s]);
    }
    av_curve_free(&A->body);
    av_curve_free(&A->sway);
}

static void perform(author *A, const spec *sp)
{
    switch (sp->kind) {
    case KIND_IDLE: unit_idle(A, R(8, 12)); break;
    case KIND_BEAT: unit_beats(A, sp); break;
    case KIND_PRESENT: unit_present(A, sp); break;
    case KIND_SPREAD: unit_spread(A, sp); break;
    case KIND_POINT: unit_point(A, sp); break;
    case KIND_WAVE: unit_wave(A, sp); break;
    case KIND_SHRUG: unit_shrug(A, sp); break;
    case KIND_CYCLE: unit_cycle(A, sp); break;
    case KIND_SHAKE: unit_shake(A, sp); break;
    default: unit_nod(A, sp); break;
    }
    for (int s = 0; s < 2; s++)
        arm_hold(A, s, R(0.2, 0.5));
    double end = end_time(A);
    int idle = sp->kind == KIND_IDLE;
    sway_layer(A, end, idle ? 1.5 : 2.5, idle ? 3.5 : 5.0, idle ? 3.0 : 1.5);
    for (int s = 0; s < 2; s++)
        drift_layer(A, s, end, idle ? 0.6 : 1.0);
}

static const char *const KIND_NAMES[] = {"idle", "beat", "present", "spread", "point",
                                         "wave", "shrug", "nod", "cycle", "shake"};
static const char *const HAND_NAMES[] = {"none", "left", "right", "both"};

static void clip_labels(av_gen_clip *c, const spec *sp)
{
    snprintf(c->kind, sizeof c->kind, "%s", KIND_NAMES[sp->kind]);
    int hands = sp->kind == KIND_IDLE || sp->kind == KIND_NOD || sp->kind == KIND_SHAKE
                    ? 0 : sp->hands;
    snprintf(c->hand, sizeof c->hand, "%s", HAND_NAMES[hands]);
    if (sp->kind == KIND_BEAT) {
        snprintf(c->amplitude, sizeof c->amplitude, "%s", AMP_NAMES[sp->amp]);
        snprintf(c->speed, sizeof c->speed, "%s", SPEED_NAMES[sp->speed]);
        snprintf(c->height, sizeof c->height, "%s", HEIGHT_NAMES[sp->height]);
    }
}

static void clip_base(const spec *sp, char *out, size_t cap)
{
    const char *kind = KIND_NAMES[sp->kind], *hand = HAND_NAMES[sp->hands];
    switch (sp->kind) {
    case KIND_BEAT:
        snprintf(out, cap, "beat_%s_%s_%s", hand, AMP_NAMES[sp->amp], SPEED_NAMES[sp->speed]);
        break;
    case KIND_PRESENT: case KIND_SPREAD: case KIND_POINT: case KIND_WAVE: case KIND_CYCLE:
        snprintf(out, cap, "%s_%s", kind, hand);
        break;
    default: snprintf(out, cap, "%s", kind); break;
    }
}

/* Authors the clip, again from the next attempt's seed while it fails the
 * humanoid checks. */
static int make_clip(av_gen_set *set, const spec *sp, av_error *err)
{
    char base[48];
    clip_base(sp, base, sizeof base);
    av_gen_clip *clip = av_gen_add_clip(set, base, err);
    if (!clip)
        return -1;
    int index = set->nclips - 1;
    clip_labels(clip, sp);
    av_error why;
    for (int attempt = 0; attempt < MAX_ATTEMPTS; attempt++) {
        author A;
        clip->nstrokes = 0;
        author_init(&A, av_gen_clip_seed(set->seed, index, attempt), clip, err);
        perform(&A, sp);
        int rc = A.failed ? -1 : sample_clip(&A, &clip->bvh);
        author_free(&A);
        if (rc != 0)
            return av_error_prefix(err, "generating %s", clip->name);
        if (av_humanoid_check(&clip->bvh, clip->name, NULL, &why) == 0)
            return 0;
        av_bvh_free(&clip->bvh);
    }
    return av_error_set(err, "generating %s: no attempt of %d passes the checks; the "
                        "last: %s", clip->name, MAX_ATTEMPTS, why.msg);
}

/* ==== The catalogue ==== */

static const spec FIXED[] = {
    {KIND_IDLE, 0, 0, 0, 0, 0},       {KIND_IDLE, 0, 0, 0, 0, 1},
    {KIND_WAVE, HAND_RIGHT, 0, 0, 0, 0}, {KIND_WAVE, HAND_RIGHT, 0, 0, 0, 1},
    {KIND_WAVE, HAND_LEFT, 0, 0, 0, 0},
    {KIND_POINT, HAND_RIGHT, 0, 0, 0, 0}, {KIND_POINT, HAND_RIGHT, 0, 0, 0, 1},
    {KIND_POINT, HAND_RIGHT, 0, 0, 0, 2}, {KIND_POINT, HAND_LEFT, 0, 0, 0, 0},
    {KIND_POINT, HAND_LEFT, 0, 0, 0, 1},
    {KIND_SHRUG, HAND_BOTH, 0, 0, 0, 0}, {KIND_SHRUG, HAND_BOTH, 0, 0, 0, 1},
    {KIND_SHRUG, HAND_BOTH, 0, 0, 0, 2},
    {KIND_NOD, 0, 0, 0, 0, 0},        {KIND_NOD, 0, 0, 0, 0, 1},
    {KIND_NOD, 0, 0, 0, 0, 2},
    {KIND_SHAKE, 0, 0, 0, 0, 0},      {KIND_SHAKE, 0, 0, 0, 0, 1},
    {KIND_SHAKE, 0, 0, 0, 0, 2},
    {KIND_PRESENT, HAND_RIGHT, 0, 0, 0, 0}, {KIND_PRESENT, HAND_RIGHT, 0, 0, 0, 1},
    {KIND_PRESENT, HAND_LEFT, 0, 0, 0, 0}, {KIND_PRESENT, HAND_BOTH, 0, 0, 0, 0},
    {KIND_PRESENT, HAND_BOTH, 0, 0, 0, 1},
    {KIND_SPREAD, HAND_BOTH, 0, 0, 0, 0}, {KIND_SPREAD, HAND_BOTH, 0, 0, 0, 1},
    {KIND_SPREAD, HAND_BOTH, 0, 0, 0, 2},
    {KIND_CYCLE, HAND_BOTH, 0, 0, 0, 0}, {KIND_CYCLE, HAND_RIGHT, 0, 0, 0, 0},
    {KIND_CYCLE, HAND_LEFT, 0, 0, 0, 0},
    {KIND_IDLE, 0, 0, 0, 0, 2},       {KIND_IDLE, 0, 0, 0, 0, 3},
};

int av_gen_humanoid(const av_gen_options *opt, av_gen_set *set, av_error *err)
{
    set->effectors[0] = '\0'; /* LeftHand, RightHand: found by name */
    for (size_t i = 0; i < sizeof FIXED / sizeof FIXED[0]; i++)
        if (make_clip(set, &FIXED[i], err) != 0)
            return -1;
    /* Beats: every hand x amplitude x speed once, then again (heights
     * rotating, an idle every nine, a cyclic gesture every six) until there
     * is enough motion. */
    static const int HANDS[3] = {HAND_RIGHT, HAND_LEFT, HAND_BOTH};
    int n = 0;
    for (int cycle = 0;; cycle++) {
        for (int h = 0; h < 3; h++)
            for (int a = 0; a < 3; a++)
                for (int sp = 0; sp < 2; sp++, n++) {
                    spec b = {KIND_BEAT, HANDS[h], a, sp, (n + cycle) % 3, 0};
                    if (make_clip(set, &b, err) != 0)
                        return -1;
                    if (n % 9 == 8) {
                        spec idle = {KIND_IDLE, 0, 0, 0, 0, n};
                        if (make_clip(set, &idle, err) != 0)
                            return -1;
                    }
                    if (n % 6 == 5) {
                        spec cyc = {KIND_CYCLE, HANDS[(n / 6) % 3], 0, 0, 0, n};
                        if (make_clip(set, &cyc, err) != 0)
                            return -1;
                    }
                    if (cycle > 0 && av_gen_seconds(set) >= 60 * opt->minutes)
                        return 0;
                }
        if (av_gen_seconds(set) >= 60 * opt->minutes)
            return 0;
    }
}
