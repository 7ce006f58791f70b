/* test_bvh: the BVH reader and writer on small files the test writes itself:
 * odd channel subsets and orders, End Sites, CRLF and tabs, round trip, and
 * every error naming the file, the line and what was expected. */
#include "av_test.h"
#include "av_bvh.h"

#include <math.h>

/* A root with 6 channels, a joint with 3 in another order, one with 2, one
 * with none, End Sites; CRLF line ends and tabs. */
static const char *ODD_BVH =
    "HIERARCHY\r\n"
    "ROOT\tHips\r\n"
    "{\r\n"
    "\tOFFSET 0 90 0\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\tJOINT Chest\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 20.5 0\r\n"
    "\t\tCHANNELS 3 Yrotation Xrotation Zrotation\r\n"
    "\t\tJOINT Arm\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 15 0 0\r\n"
    "\t\t\tCHANNELS 2 Xrotation Zrotation\r\n"
    "\t\t\tJOINT Hand\r\n"
    "\t\t\t{\r\n"
    "\t\t\t\tOFFSET 25 0 0\r\n"
    "\t\t\t\tCHANNELS 0\r\n"
    "\t\t\t\tEnd Site\r\n"
    "\t\t\t\t{\r\n"
    "\t\t\t\t\tOFFSET 8 0 0\r\n"
    "\t\t\t\t}\r\n"
    "\t\t\t}\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "\tJOINT Leg\r\n"
    "\t{\r\n"
    "\t\tOFFSET 10 -45 0\r\n"
    "\t\tCHANNELS 1 Xrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 -45 0\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames:\t3\r\n"
    "Frame Time: 0.0166667\r\n"
    "1.5 90.25 -3 10 20 30 1 2 3 45.123456 -12.5 7\r\n"
    "1.6 90.5 -3.1 11 21 31 1.5 2.5 3.5 46 -13 -7.25e-3\r\n"
    "\t1.7  90.75\t-3.2 12 22 32 2 3 4 47 -14 0.0001\r\n"
    "\r\n";

static void test_parse_odd(void)
{
    av_bvh b;
    av_error err;
    int rc = av_bvh_parse(&b, ODD_BVH, strlen(ODD_BVH), "odd.bvh", &err);
    CHECK(rc == 0, "parse failed: %s", err.msg);
    if (rc)
        return;
    CHECK(b.njoints == 7, "7 joints with End Sites, got %d", b.njoints);
    CHECK(b.nchannels == 12, "12 channels, got %d", b.nchannels);
    CHECK(b.nframes == 3, "3 frames, got %d", b.nframes);
    CHECK(fabs(b.frame_time - 0.0166667) < 1e-12, "frame time %g", b.frame_time);
    int chest = av_bvh_find_joint(&b, "Chest"), arm = av_bvh_find_joint(&b, "Arm");
    CHECK(chest == 1 && arm == 2, "joint order chest=%d arm=%d", chest, arm);
    CHECK(b.joints[chest].channel[0] == AV_CH_YROT && b.joints[chest].channel[2] == AV_CH_ZROT,
          "channel order kept");
    CHECK(b.joints[arm].nchannels == 2 && b.joints[arm].first_channel == 9,
          "arm has 2 channels at column 9");
    CHECK(b.joints[4].is_end_site && strcmp(b.joints[4].name, "Hand_End") == 0,
          "end site named after its parent: %s", b.joints[4].name);
    CHECK(b.joints[5].parent == 0, "Leg is a child of the root");
    CHECK(fabs(b.motion[1 * 12 + 11] + 7.25e-3) < 1e-12, "frame 2, last value");
    CHECK(fabs(b.motion[2 * 12 + 11] - 1e-4) < 1e-12, "frame 3 with tabs and spaces");
    av_bvh_free(&b);
}

static void test_round_trip(void)
{
    av_bvh a, c;
    av_error err;
    if (av_bvh_parse(&a, ODD_BVH, strlen(ODD_BVH), "odd.bvh", &err) != 0) {
        CHECK(0, "parse: %s", err.msg);
        return;
    }
    const char *dir = av_test_tmpdir();
    char path[4200];
    snprintf(path, sizeof path, "%s/rt.bvh", dir);
    CHECK(av_bvh_save(&a, path, &err) == 0, "save: %s", err.msg);
    int rc = av_bvh_load(&c, path, &err);
    CHECK(rc == 0, "reload: %s", err.msg);
    if (rc == 0) {
        CHECK(c.njoints == a.njoints && c.nchannels == a.nchannels && c.nframes == a.nframes,
              "same shape after round trip");
        double worst = 0;
        for (int i = 0; i < a.nframes * a.nchannels; i++)
            worst = fmax(worst, fabs(a.motion[i] - c.motion[i]));
        for (int j = 0; j < a.njoints; j++) {
            CHECK(strcmp(a.joints[j].name, c.joints[j].name) == 0, "joint %d name", j);
            CHECK(a.joints[j].parent == c.joints[j].parent, "joint %d parent", j);
            for (int k = 0; k < 3; k++)
                worst = fmax(worst, fabs(a.joints[j].offset[k] - c.joints[j].offset[k]));
        }
        CHECK(worst < 1e-4, "round trip error %g", worst);
        CHECK(fabs(c.frame_time - a.frame_time) < 1e-9, "frame time kept");
        av_bvh_free(&c);
    }
    av_bvh_free(&a);
}

static const char *HEAD =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n"
    "  CHANNELS 3 Xposition Yposition Zposition\n"
    "  JOINT Arm\n  {\n    OFFSET 1 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 1 0 0\n    }\n  }\n}\n";

/* Parses HEAD + tail (or just `text` when tail is NULL) and expects an error
 * containing every fragment. */
static void expect_error(const char *label, const char *text, const char *tail,
                         const char *frag1, const char *frag2)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s%s", tail ? HEAD : "", tail ? tail : text);
    av_bvh b;
    av_error err = {{0}};
    int rc = av_bvh_parse(&b, buf, strlen(buf), "bad.bvh", &err);
    CHECK(rc == -1, "%s: expected a parse error", label);
    if (rc == 0) {
        av_bvh_free(&b);
        return;
    }
    CHECK_ERR(err.msg, "bad.bvh");
    CHECK_ERR(err.msg, frag1);
    if (frag2)
        CHECK_ERR(err.msg, frag2);
}

static void test_errors(void)
{
    expect_error("empty", "", NULL, "expected 'HIERARCHY'", "end of the file");
    expect_error("missing MOTION", NULL, "", "expected 'MOTION'", NULL);
    expect_error("wrong keyword", NULL, "MOTOIN\n", ":16: expected 'MOTION', got 'MOTOIN'",
                 NULL);
    expect_error("too few values", NULL, "MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3 4 5 6\n1 2 3 4 5\n",
                 ":20: frame 2 has 5 values, expected 6", NULL);
    expect_error("too many values", NULL, "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4 5 6 7\n",
                 "frame 1 has 7 values, expected 6", NULL);
    expect_error("truncated frames", NULL, "MOTION\nFrames: 3\nFrame Time: 0.1\n1 2 3 4 5 6\n",
                 "truncated", "declares 3 frames, the file has 1");
    expect_error("extra frames", NULL, "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 4 5 6\n1 2 3 4 5 6\n",
                 "more frame lines than the 1 declared", NULL);
    expect_error("not a number", NULL, "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 abc 4 5 6\n",
                 "frame 1, value 3: expected a number, got 'abc'", NULL);
    expect_error("bad frame count", NULL, "MOTION\nFrames: many\n", "expected a frame count",
                 "'many'");
    /* found by fuzz_bvh: a huge count in a tiny file must not allocate for it */
    expect_error("frame count beyond the file", NULL,
                 "MOTION\nFrames: 99999999\nFrame Time: 0.1\n1 2 3 4 5 6\n",
                 "'Frames: 99999999' of 6 channels", "holds at most");
    expect_error("bad frame time", NULL, "MOTION\nFrames: 1\nFrame Time: 0\n1 2 3 4 5 6\n",
                 "frame time 0 must be positive", NULL);
    expect_error("channel count too large",
                 "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 7 Xposition\n", NULL,
                 ":5: joint 'Hips' declares 7 channels, expected 0 to 6", NULL);
    expect_error("fewer channel names than declared",
                 "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation\n"
                 " JOINT A\n", NULL, "declares 3 channels but channel 3 is 'JOINT'", NULL);
    expect_error("offset not a number",
                 "HIERARCHY\nROOT Hips\n{\n OFFSET 0 x 0\n", NULL,
                 ":4: expected a number (OFFSET has 3 values), got 'x'", NULL);
    expect_error("unclosed joint",
                 "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 0\n", NULL,
                 "expected 'JOINT', 'End Site' or '}'", "end of the file");
}

static void test_missing_file(void)
{
    av_bvh b;
    av_error err;
    CHECK(av_bvh_load(&b, "/nonexistent/x.bvh", &err) == -1, "missing file fails");
    CHECK_ERR(err.msg, "/nonexistent/x.bvh: cannot open");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_parse_odd), AV_CASE(test_round_trip),
                                         AV_CASE(test_errors), AV_CASE(test_missing_file)};
    return AV_TEST_RUN(argc, argv, cases);
}
