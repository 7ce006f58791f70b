/* test_motion_stats: the evaluation measures on trajectories with known
 * answers: speed histogram and Hellinger distance, largest jump, jerk of a
 * cubic, beats of periodic strokes and their alignment score. */
#include "av_test.h"
#include "av_motion_stats.h"

#include <math.h>

static void traj_alloc(av_traj *t, int n, double dt)
{
    memset(t, 0, sizeof *t);
    t->nframes = n;
    t->dt = dt;
    t->neff = 2;
    t->pos = calloc((size_t)n * 6, sizeof *t->pos);
}

static void motion_stats(void)
{
    av_traj t;
    traj_alloc(&t, 301, 0.01);
    /* Left hand at 0.52 m/s along x, right hand a cubic x = t³. */
    for (int f = 0; f <= 300; f++) {
        double s = f * 0.01;
        t.pos[f * 6 + 0] = 0.52 * s;
        t.pos[f * 6 + 3] = s * s * s;
    }
    av_motion_stats a;
    av_motion_stats_compute(&t, 0, 300, &a);
    CHECK(fabs(a.speed_hist[10] - 0.5 - 1.0 / 600) < 0.02, "half the hand-frames in bin 10 (0.50-0.55 m/s): %g",
          a.speed_hist[10]);
    double sum = 0;
    for (int b = 0; b < AV_SPEED_BINS; b++)
        sum += a.speed_hist[b];
    CHECK(fabs(sum - 1) < 1e-12, "histogram sums to 1");
    /* The cubic's last step: 3³ - 2.99³ m. */
    CHECK(fabs(a.max_jump_m - (27 - pow(2.99, 3))) < 1e-9, "largest jump %g", a.max_jump_m);
    /* Jerk: 0 for the line, 6 m/s³ for the cubic: mean 3. */
    CHECK(fabs(a.mean_jerk - 3) < 1e-6, "mean jerk %g, expected 3", a.mean_jerk);
    CHECK(av_hellinger(a.speed_hist, a.speed_hist, AV_SPEED_BINS) < 1e-7, "H(p, p) = 0");
    double p[AV_SPEED_BINS] = {0}, q[AV_SPEED_BINS] = {0};
    p[0] = q[1] = 1;
    CHECK(fabs(av_hellinger(p, q, AV_SPEED_BINS) - 1) < 1e-12, "disjoint histograms: H = 1");
    free(t.pos);

    /* Strokes every 0.5 s: a beat (speed minimum) after each. */
    traj_alloc(&t, 300, 1.0 / 30);
    for (int f = 0; f < 300; f++) {
        double s = f / 30.0, phase = fmod(s, 0.5);
        double x = phase < 0.3 ? 0.15 * (1 - cos(M_PI * phase / 0.3)) : 0.3;
        t.pos[f * 6 + 0] = floor(s / 0.5) * 0.3 + x;
        t.pos[f * 6 + 3] = -t.pos[f * 6 + 0];
    }
    double *beats;
    int nb = av_motion_beats(&t, 0, 299, &beats);
    CHECK(nb >= 17 && nb <= 20, "about one beat per 0.5 s stroke over 10 s: %d", nb);
    double onsets[40];
    for (int b = 0; b < nb; b++)
        onsets[b] = beats[b];
    CHECK(fabs(av_beat_alignment(beats, nb, onsets, nb, 0.1) - 1) < 1e-12, "aligned: score 1");
    for (int b = 0; b < nb; b++)
        onsets[b] = beats[b] + 0.1;
    double shifted = av_beat_alignment(beats, nb, onsets, nb, 0.1);
    CHECK(fabs(shifted - exp(-0.5)) < 1e-9, "0.1 s off with sigma 0.1: exp(-1/2), got %g", shifted);
    free(beats);
    free(t.pos);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(motion_stats)};
    return AV_TEST_RUN(argc, argv, cases);
}
