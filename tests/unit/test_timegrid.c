/* test_timegrid: both streams on the step grid — syllables and silences to
 * prosody vectors, segments to kinematic parameters, at step centres. */
#include "av_test.h"
#include "av_timegrid.h"

#include <math.h>

static void test_prosody(void)
{
    av_syllable syl[3] = {
        {0.10, 0.30, 0.2, 200, 70, 0.20, 0, 0},
        {0.30, 0.50, 0.4, NAN, 65, 0.20, 0, 0},
        {0.80, 0.90, 0.85, 150, 72, 0.10, 0, 0},
    };
    av_grid_options opt = AV_GRID_OPTIONS_DEFAULT;
    double sil = av_grid_silence_db(syl, 3, &opt);
    CHECK(fabs(sil - 59) < 1e-12, "auto silence = quietest syllable - 6 dB: %g", sil);
    opt.max_gap_s = 1.0;
    int n = av_grid_steps(3.0, opt.dt);
    CHECK(n == 45, "3 s at 1/15 s: %d steps", n);
    double x[45 * AV_NX];
    av_error err;
    CHECK(av_grid_prosody(syl, 3, sil, &opt, n, x, &err) == 0, "%s", err.msg);
    /* step 0 (centre 0.033 s): silence 0..0.1 s */
    CHECK(isnan(x[AV_X_F0]) && x[AV_X_I] == 59 && fabs(x[AV_X_L] - log(0.1)) < 1e-12,
          "leading silence: (%g, %g, %g)", x[0], x[1], x[2]);
    /* step 2 (0.167 s): the first syllable */
    const double *x2 = x + 2 * AV_NX;
    CHECK(fabs(x2[AV_X_F0] - log(200)) < 1e-12 && x2[AV_X_I] == 70 &&
              fabs(x2[AV_X_L] - log(0.2)) < 1e-12, "voiced syllable");
    /* step 5 (0.367 s): unvoiced syllable, F0 missing, not zero */
    const double *x5 = x + 5 * AV_NX;
    CHECK(isnan(x5[AV_X_F0]) && x5[AV_X_I] == 65, "unvoiced syllable marginalises F0");
    /* step 9 (0.633 s): gap 0.5..0.8 s */
    CHECK(isnan(x[9 * AV_NX]) && fabs(x[9 * AV_NX + AV_X_L] - log(0.3)) < 1e-9,
          "inner silence length log 0.3: %g", x[9 * AV_NX + AV_X_L]);
    /* step 12 (0.833 s): the last syllable; step 40: trailing gap 0.9..3 s, capped at 1 s */
    CHECK(x[12 * AV_NX + AV_X_I] == 72, "last syllable");
    CHECK(fabs(x[40 * AV_NX + AV_X_L]) < 1e-12, "trailing gap capped at 1 s: log L = %g",
          x[40 * AV_NX + AV_X_L]);
    /* Unsorted input is refused with the syllables named. */
    av_syllable bad[2] = {syl[1], syl[0]};
    CHECK(av_grid_prosody(bad, 2, sil, &opt, n, x, &err) != 0, "unsorted syllables fail");
    CHECK_ERR(err.msg, "syllable 1 starts at 0.100 s");
    CHECK(av_grid_prosody(syl, 3, NAN, &opt, n, x, &err) != 0, "unresolved silence fails");
}

static void test_kinematics(void)
{
    av_clip clip = {.name = "c", .nframes = 30, .frame_time = 1.0 / 30, .first_segment = 0,
                    .nsegments = 3};
    av_lib_segment seg[3] = {{.first = 0, .last = 9}, {.first = 10, .last = 19},
                             {.first = 20, .last = 29}};
    for (int g = 0; g < 3; g++)
        for (int p = 0; p < AV_NPARAMS; p++)
            seg[g].param[p] = 10 * g + p;
    av_library lib = {.name = "test", .nclips = 1, .clips = &clip, .nsegments = 3,
                      .segments = seg};
    av_grid_options opt = AV_GRID_OPTIONS_DEFAULT;
    int n = av_grid_steps(1.0, opt.dt);
    double y[15 * AV_NPARAMS];
    int which[15];
    av_error err;
    CHECK(n == 15, "1 s: %d steps", n);
    CHECK(av_grid_kinematics(&lib, 0, &opt, n, y, which, &err) == 0, "%s", err.msg);
    for (int t = 0; t < n; t++) {
        int f = 2 * t + 1, g = f / 10; /* centre (t + 0.5)/15 s = frame 2t + 1 */
        CHECK(which[t] == g, "step %d in segment %d, expected %d", t, which[t], g);
        CHECK(y[t * AV_NPARAMS + 3] == 10 * g + 3, "step %d takes its segment's parameters",
              t);
    }
    CHECK(av_grid_kinematics(&lib, 0, &opt, 16, y, NULL, &err) != 0, "too many steps fail");
    CHECK_ERR(err.msg, "do not fit in clip 'c'");
    /* Both streams: n is the shorter one. */
    av_syllable syl[1] = {{0.2, 0.4, 0.3, 120, 60, 0.2, 0, 0}};
    av_grid grid;
    CHECK(av_grid_build(&grid, &lib, 0, syl, 1, 0.5, 50, &opt, &err) == 0, "%s", err.msg);
    CHECK(grid.n == 7, "audio of 0.5 s limits the grid to 7 steps: %d", grid.n);
    CHECK(grid.x[4 * AV_NX + AV_X_I] == 60 && grid.segment[6] == 1, "grid content");
    av_grid_free(&grid);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_prosody), AV_CASE(test_kinematics)};
    return AV_TEST_RUN(argc, argv, cases);
}
