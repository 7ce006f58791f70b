/* test_coupling: the hand-speed-against-loudness measure (av_coupling).
 *
 * The moving average against a direct sum; Pearson r of known series; the
 * loudness of a tone of known RMS and of silence (the floor); hand speed of a
 * two-handed BVH whose hands move at a known speed while the root walks (the
 * walk is subtracted); and the whole measure: a motion whose speed follows
 * the speech's envelope couples strongly and far above its circular-shift
 * null, the same motion against the envelope reversed in time does not.
 */
#include "av_test.h"
#include "av_coupling.h"

#include <math.h>

static void test_stats(void)
{
    double x[7] = {1, 2, 3, 4, 5, 6, 7}, y[7], m[7];
    av_moving_average(x, 7, 3, m);
    CHECK(fabs(m[0] - 1.5) < 1e-12 && fabs(m[3] - 4) < 1e-12 && fabs(m[6] - 6.5) < 1e-12,
          "moving average %g %g %g", m[0], m[3], m[6]);
    for (int i = 0; i < 7; i++)
        y[i] = 3 - 2 * x[i];
    CHECK(fabs(av_pearson(x, y, 7) + 1) < 1e-12, "r = -1 for a falling line");
    double c[7] = {2, 2, 2, 2, 2, 2, 2};
    CHECK(isnan(av_pearson(x, c, 7)), "r of a constant is NAN");
}

static void test_loudness(void)
{
    int rate = 16000;
    float *pcm = calloc(rate, sizeof *pcm);
    for (int i = 0; i < rate / 2; i++)
        pcm[i] = (float)(0.1 * sqrt(2) * sin(2 * M_PI * 200 * i / rate));
    double db[30];
    av_coupling_loudness(pcm, (size_t)rate, rate, 1 / 30.0, 30, db);
    CHECK(fabs(db[3] + 20) < 0.1, "a tone of RMS 0.1 is -20 dB: %g", db[3]);
    CHECK(db[25] == AV_COUPLING_FLOOR_DB, "silence is at the floor: %g", db[25]);
    free(pcm);
}

/* Two hands on circles of radius 0.2 m (in cm) turning at w rad/s, while the
 * root walks along x: hand speed 0.2·w whatever the walk. */
static void make_circling(av_bvh *b, int nframes, double fps, const double *w)
{
    memset(b, 0, sizeof *b);
    b->njoints = 3;
    b->joints = calloc(3, sizeof *b->joints);
    const char *names[3] = {"Hips", "LeftHand", "RightHand"};
    for (int j = 0; j < 3; j++) {
        b->joints[j].name = strdup(names[j]);
        b->joints[j].parent = j ? 0 : -1;
        b->joints[j].nchannels = 3;
        b->joints[j].first_channel = 3 * j;
        for (int k = 0; k < 3; k++)
            b->joints[j].channel[k] = (uint8_t)(AV_CH_XPOS + k);
    }
    b->joints[1].offset[1] = b->joints[2].offset[1] = 60; /* the figure is ~120 cm: cm */
    b->nchannels = 9;
    b->nframes = nframes;
    b->frame_time = 1 / fps;
    b->motion = calloc((size_t)nframes * 9, sizeof *b->motion);
    double phase = 0;
    for (int f = 0; f < nframes; f++) {
        double *row = b->motion + (size_t)f * 9;
        row[0] = 50.0 * f / fps; /* walking 0.5 m/s */
        row[1] = 100;
        for (int h = 1; h < 3; h++) {
            row[3 * h] = 20 * cos(phase) * (h == 1 ? 1 : -1);
            row[3 * h + 1] = 60;
            row[3 * h + 2] = 20 * sin(phase);
        }
        phase += w[f] / fps;
    }
}

static void test_hand_speed(void)
{
    int n = 120;
    double *w = malloc((size_t)n * sizeof *w);
    for (int i = 0; i < n; i++)
        w[i] = 3;
    av_bvh b;
    make_circling(&b, n, 60, w);
    double *s;
    av_error err;
    CHECK(av_coupling_hand_speed(&b, "circle", &s, &err) == 0, "%s", err.msg);
    CHECK(fabs(s[60] - 0.6) < 0.01, "0.2 m at 3 rad/s: 0.6 m/s, got %g", s[60]);
    free(s);
    free(w);
    av_bvh_free(&b);
    av_bvh none = {0};
    CHECK(av_coupling_hand_speed(&none, "empty.bvh", &s, &err) == -1, "no hands");
    CHECK_ERR(err.msg, "empty.bvh");
}

static void test_measure(void)
{
    double fps = 30;
    int n = (int)(60 * fps);
    int rate = 16000;
    size_t ns = (size_t)(60 * rate);
    float *pcm = malloc(ns * sizeof *pcm);
    double *env = malloc((size_t)n * sizeof *env), *w = malloc((size_t)n * sizeof *w);
    unsigned long r = 7;
    for (int f = 0; f < n;) { /* phrases and pauses of random lengths, 0.5-3 s */
        r = r * 6364136223846793005UL + 1442695040888963407UL;
        int len = (int)(fps * (0.5 + 2.5 * (double)(r >> 11) / 9007199254740992.0));
        double level = (r >> 7) & 1 ? 1.0 : 0.05;
        for (int k = 0; k < len && f < n; k++, f++)
            env[f] = level * (0.7 + 0.3 * sin(k * 0.4));
    }
    for (size_t i = 0; i < ns; i++) {
        r = r * 6364136223846793005UL + 1442695040888963407UL;
        double noise = ((double)(r >> 11) / 9007199254740992.0 - 0.5);
        pcm[i] = (float)(noise * (0.001 + env[(int)(i * fps / rate)]));
    }
    for (int f = 0; f < n; f++)
        w[f] = 0.5 + 6 * env[f];
    av_bvh b;
    make_circling(&b, n, fps, w);
    av_coupling c;
    av_error err;
    CHECK(av_coupling_of(&b, "follows", pcm, ns, rate, &c, &err) == 0, "%s", err.msg);
    CHECK(c.r > 0.6 && c.null_shifts > 10 && c.z > 3, "speed follows the speech: r %g, z %g (%d)",
          c.r, c.z, c.null_shifts);
    for (int f = 0; f < n; f++)
        w[f] = 0.5 + 6 * env[n - 1 - f];
    av_bvh_free(&b);
    make_circling(&b, n, fps, w);
    av_coupling rev;
    CHECK(av_coupling_of(&b, "reversed", pcm, ns, rate, &rev, &err) == 0, "%s", err.msg);
    CHECK(rev.r < c.r - 0.3 && fabs(rev.z) < 3, "reversed in time: r %g, z %g", rev.r, rev.z);
    av_bvh_free(&b);
    free(pcm);
    free(env);
    free(w);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_stats), AV_CASE(test_loudness),
                                         AV_CASE(test_hand_speed), AV_CASE(test_measure)};
    return AV_TEST_RUN(argc, argv, cases);
}
