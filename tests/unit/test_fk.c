/* test_fk: forward kinematics against hand-computed skeletons, and the body
 * frame of av_trajectory (root yaw and horizontal translation removed, hands
 * found by name, units detected). */
#include "av_test.h"
#include "av_bvh.h"
#include "av_fk.h"
#include "av_trajectory.h"

#include <math.h>

static int parse(const char *text, av_bvh *b)
{
    av_error err;
    if (av_bvh_parse(b, text, strlen(text), "fk.bvh", &err) != 0) {
        CHECK(0, "parse: %s", err.msg);
        return -1;
    }
    return 0;
}

static void check_pos(const double p[3], double x, double y, double z, const char *what)
{
    double d = fabs(p[0] - x) + fabs(p[1] - y) + fabs(p[2] - z);
    CHECK(d < 1e-9, "%s at (%g %g %g), expected (%g %g %g)", what, p[0], p[1], p[2], x, y, z);
}

/* A 3-joint arm: shoulder at the origin, 10 to the elbow, 10 to the wrist, 5 to the tip. */
static const char *ARM =
    "HIERARCHY\nROOT Shoulder\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
    " JOINT Elbow\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  JOINT Wrist\n  {\n   OFFSET 10 0 0\n   CHANNELS 0\n"
    "   End Site\n   {\n    OFFSET 5 0 0\n   }\n  }\n }\n}\n"
    "MOTION\nFrames: 3\nFrame Time: 0.1\n"
    "0 0 0 0 0 0\n"
    "90 0 0 90 0 0\n"
    "0 90 0 0 0 90\n";

static void test_arm(void)
{
    av_bvh b;
    if (parse(ARM, &b) != 0)
        return;
    double pos[4][3], rot[4][9];
    av_fk_frame(&b, 0, pos, rot);
    check_pos(pos[3], 25, 0, 0, "straight arm tip");
    /* Shoulder Z 90: the arm points up; elbow Z 90 more: the forearm points to -X. */
    av_fk_frame(&b, 1, pos, rot);
    check_pos(pos[1], 0, 10, 0, "elbow (shoulder Z 90)");
    check_pos(pos[2], -10, 10, 0, "wrist (elbow Z 90)");
    check_pos(pos[3], -15, 10, 0, "tip");
    /* Shoulder X 90 leaves the upper arm on X; elbow Y 90 turns the forearm to
     * -Z, which the shoulder's X 90 turns to +Y. */
    av_fk_frame(&b, 2, pos, rot);
    check_pos(pos[1], 10, 0, 0, "elbow (shoulder X 90)");
    check_pos(pos[2], 10, 10, 0, "wrist (elbow Y 90 under shoulder X 90)");
    /* Rest pose: offsets only. */
    av_fk_frame(&b, -1, pos, rot);
    check_pos(pos[2], 20, 0, 0, "rest wrist");
    av_bvh_free(&b);
}

/* Channel order matters: Z then X is not X then Z. The root translates through
 * channels that replace its OFFSET. */
static const char *ORDER =
    "HIERARCHY\nROOT A\n{\n OFFSET 100 100 100\n"
    " CHANNELS 5 Xposition Yposition Zposition Zrotation Xrotation\n"
    " JOINT B\n {\n  OFFSET 0 0 10\n  CHANNELS 0\n }\n"
    "}\nROOT_END_IGNORED\n";

static void test_order_and_translation(void)
{
    char text[1024];
    /* replace the trailing marker by the motion block */
    snprintf(text, sizeof text, "%.*sMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 90 90\n",
             (int)(strstr(ORDER, "ROOT_END_IGNORED") - ORDER), ORDER);
    av_bvh b;
    if (parse(text, &b) != 0)
        return;
    double pos[2][3], rot[2][9];
    av_fk_frame(&b, 0, pos, rot);
    check_pos(pos[0], 1, 2, 3, "position channels replace the offset");
    /* Rz(90)·Rx(90)·(0,0,10): Rx turns +Z to -Y, Rz turns -Y to +X. */
    check_pos(pos[1], 11, 2, 3, "Z-then-X rotation order");
    av_bvh_free(&b);
}

/* A small humanoid in centimetres, 8 frames: the body turns and walks while the
 * arms hold still; the body-frame hand positions must not change. */
static const char *BODY_HEAD =
    "HIERARCHY\nROOT Pelvis\n{\n OFFSET 0 0 0\n"
    " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " JOINT Spine\n {\n  OFFSET 0 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  JOINT LeftShoulder\n  {\n   OFFSET 18 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "   JOINT LeftArm\n   {\n    OFFSET 5 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT LeftHand\n    {\n     OFFSET 55 0 0\n     CHANNELS 0\n"
    "     End Site\n     {\n      OFFSET 10 0 0\n     }\n    }\n   }\n  }\n"
    "  JOINT RightShoulder\n  {\n   OFFSET -18 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "   JOINT RightArm\n   {\n    OFFSET -5 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT RightHand\n    {\n     OFFSET -55 0 0\n     CHANNELS 0\n"
    "     End Site\n     {\n      OFFSET -10 0 0\n     }\n    }\n   }\n  }\n"
    "  JOINT Head\n  {\n   OFFSET 0 30 0\n   CHANNELS 0\n   End Site\n   {\n    OFFSET 0 20 0\n   }\n  }\n"
    " }\n"
    " JOINT LeftLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 0\n  End Site\n  {\n   OFFSET 0 -95 0\n  }\n }\n"
    "}\nMOTION\nFrames: 8\nFrame Time: 0.0333333\n";

static void test_body_frame(void)
{
    char text[8192];
    size_t n = (size_t)snprintf(text, sizeof text, "%s", BODY_HEAD);
    for (int f = 0; f < 8; f++) {
        double yaw = 25.0 * f, x = 13.0 * f, z = -7.0 * f;
        /* pelvis(6) spine(3) lsh(3) larm(3) rsh(3) rarm(3): arms lowered 60 degrees */
        n += (size_t)snprintf(text + n, sizeof text - n,
                              "%g 100 %g 0 0 %g 0 0 0 0 0 0 -60 0 0 0 0 0 60 0 0\n", x, z, yaw);
    }
    av_bvh b;
    if (parse(text, &b) != 0)
        return;
    int l, r;
    CHECK(av_find_hands(&b, &l, &r) == 0 && strcmp(b.joints[l].name, "LeftHand") == 0 &&
              strcmp(b.joints[r].name, "RightHand") == 0, "hands found by name");
    /* hand tip -> hand -> arm -> shoulder -> spine -> pelvis -> leg -> foot */
    CHECK(fabs(av_skeleton_size(&b) - (10 + 55 + 5 + sqrt(18 * 18 + 10 * 10) + 50 + 10 + 95)) < 1e-9,
          "size = hand tip to foot, got %g", av_skeleton_size(&b));
    CHECK(av_detect_unit_scale(&b) == 0.01, "a 246-unit figure is in centimetres");
    av_traj t;
    av_error err;
    int rc = av_traj_compute(&b, NULL, "body.bvh", &t, &err);
    CHECK(rc == 0, "trajectory: %s", err.msg);
    if (rc == 0) {
        CHECK(strcmp(b.joints[t.root].name, "Pelvis") == 0, "root is the pelvis");
        double worst = 0;
        for (int f = 1; f < 8; f++)
            for (int k = 0; k < 6; k++)
                worst = fmax(worst, fabs(t.pos[f * 6 + k] - t.pos[k]));
        CHECK(worst < 1e-9, "turning and walking leave the body-frame hands still (%g m)",
              worst);
        /* Left hand: arm lowered 60 degrees from +X, metres, y = height. */
        double lx = 0.18 + 0.05 + 0.55 * cos(M_PI / 3), ly = 1.0 + 0.5 + 0.1 - 0.55 * sin(M_PI / 3);
        CHECK(fabs(t.pos[0] - lx) < 1e-9 && fabs(t.pos[1] - ly) < 1e-9 && fabs(t.pos[2]) < 1e-9,
              "left hand at (%g %g %g), expected (%g %g 0)", t.pos[0], t.pos[1], t.pos[2], lx, ly);
        CHECK(t.pos[3] < 0, "right hand on the right (-X) when facing +Z");
        av_traj_free(&t);
    }
    /* Explicit effectors, and a bad one. */
    av_traj_options opt = {.effectors = "Head,LeftHand,RightHand", .unit_scale = 1};
    rc = av_traj_compute(&b, &opt, "body.bvh", &t, &err);
    CHECK(rc == 0 && t.neff == 3 && t.unit_scale == 1, "three effectors by name");
    if (rc == 0)
        av_traj_free(&t);
    opt.effectors = "LeftHand,Tail";
    CHECK(av_traj_compute(&b, &opt, "body.bvh", &t, &err) == -1, "unknown effector fails");
    CHECK_ERR(err.msg, "no joint named 'Tail'");
    av_bvh_free(&b);
}

static void test_aliases(void)
{
    const char *pairs[][2] = {{"mixamorig:LeftHand", "mixamorig:RightHand"},
                              {"L_Wrist", "R_Wrist"},
                              {"Hand_L", "Hand_R"},
                              {"l_hand", "r_hand"}};
    for (int i = 0; i < 4; i++) {
        char text[1024];
        snprintf(text, sizeof text,
                 "HIERARCHY\nROOT Root\n{\n OFFSET 0 0 0\n CHANNELS 0\n"
                 " JOINT %s\n {\n  OFFSET 1 0 0\n  CHANNELS 0\n }\n"
                 " JOINT %s\n {\n  OFFSET -1 0 0\n  CHANNELS 0\n }\n}\n"
                 "MOTION\nFrames: 0\nFrame Time: 0.1\n", pairs[i][0], pairs[i][1]);
        av_bvh b;
        if (parse(text, &b) != 0)
            continue;
        int l, r;
        CHECK(av_find_hands(&b, &l, &r) == 0 && l == 1 && r == 2, "aliases %s / %s",
              pairs[i][0], pairs[i][1]);
        av_bvh_free(&b);
    }
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_arm), AV_CASE(test_order_and_translation),
                                         AV_CASE(test_body_frame), AV_CASE(test_aliases)};
    return AV_TEST_RUN(argc, argv, cases);
}
