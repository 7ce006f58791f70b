/* test_segment: phase segmentation on a speed profile with known phases:
 * boundaries at threshold crossings, short blips merged, long holds split,
 * full coverage; and the interruption frames. */
#include "av_test.h"
#include "av_segment.h"

#include <math.h>

static void fill(double *s, int *n, int frames, double v)
{
    for (int i = 0; i < frames; i++)
        s[(*n)++] = v;
}

static void test_phases(void)
{
    double speed[400];
    int n = 0;
    fill(speed, &n, 30, 0.05);  /* hold 1 s */
    fill(speed, &n, 15, 1.0);   /* stroke 0.5 s: frames 30..44 */
    fill(speed, &n, 90, 0.05);  /* hold 3 s: split */
    fill(speed, &n, 2, 1.0);    /* a 2-frame blip: merged away */
    fill(speed, &n, 20, 0.05);
    av_seg_options opt = AV_SEG_OPTIONS_DEFAULT;
    opt.threshold = 0.5;
    av_span *s;
    int ns;
    double tau;
    av_error err;
    int rc = av_segment_phases(speed, n, 1.0 / 30, &opt, &s, &ns, &tau, &err);
    CHECK(rc == 0, "segment: %s", err.msg);
    if (rc)
        return;
    CHECK(tau == 0.5, "explicit threshold used");
    CHECK(ns >= 3, "at least hold, stroke, hold: %d", ns);
    CHECK(s[0].first == 0 && s[ns - 1].last == n - 1, "covers the clip");
    int actives = 0;
    for (int i = 0; i < ns; i++) {
        int len = s[i].last - s[i].first + 1;
        CHECK(len >= 3, "span %d has %d frames, shorter than 0.1 s", i, len);
        CHECK(s[i].active || len <= 60, "hold %d is %d frames, longer than 2 s", i, len);
        if (i > 0)
            CHECK(s[i].first == s[i - 1].last + 1, "span %d starts right after %d", i, i - 1);
        if (s[i].active) {
            actives++;
            CHECK(abs(s[i].first - 30) <= 1 && abs(s[i].last - 44) <= 1,
                  "stroke at %d..%d, expected 30..44", s[i].first, s[i].last);
        }
    }
    CHECK(actives == 1, "the blip is merged: %d active phases", actives);
    free(s);

    /* Relative threshold: 0.8 × median of the smoothed speed. */
    opt.threshold = 0;
    rc = av_segment_phases(speed, n, 1.0 / 30, &opt, &s, &ns, &tau, &err);
    CHECK(rc == 0 && fabs(tau - 0.8 * 0.05) < 1e-12, "relative threshold %g", tau);
    if (rc == 0)
        free(s);
}

static void test_degenerate(void)
{
    double speed[2] = {0.1, 0.2};
    av_span *s;
    int ns;
    av_error err;
    CHECK(av_segment_phases(speed, 2, 1.0 / 30, NULL, &s, &ns, NULL, &err) == 0 && ns == 1 &&
              s[0].first == 0 && s[0].last == 1, "a 2-frame clip is one phase");
    free(s);
    CHECK(av_segment_phases(speed, 0, 0.1, NULL, &s, &ns, NULL, &err) == 0 && ns == 0,
          "no frames, no phases");
}

static void test_interruptions(void)
{
    int r[AV_NINTERRUPT];
    av_interruption_frames(10, 22, r);
    CHECK(r[0] == 13 && r[1] == 16 && r[2] == 19, "uniform: %d %d %d", r[0], r[1], r[2]);
    av_interruption_frames(5, 8, r);
    for (int k = 0; k < AV_NINTERRUPT; k++)
        CHECK(r[k] >= 5 && r[k] <= 8 && (k == 0 || r[k] >= r[k - 1]),
              "inside a short phase: %d", r[k]);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_phases), AV_CASE(test_degenerate),
                                         AV_CASE(test_interruptions)};
    return AV_TEST_RUN(argc, argv, cases);
}
