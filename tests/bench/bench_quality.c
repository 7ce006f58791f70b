/* bench_quality: does the motion follow the speech, on speech held out by take?
 *
 * Issue 19's table, on folds whose test speech and motion training never saw:
 *   - ZEGGS 001 → 003 and 003 → 001: train on one take (its motion is also
 *     the library), test on the other take's speech, against its real motion;
 *   - BEAT2: train on the first three quarters, test on the last.
 * Per fold the model is K = 4, C = 3, W = 4 (the default's settings) and the
 * controller is built for that library. Rows, each on the held-out speech:
 *   real motion · offline (DP over γ) · online (the daemon's controller) ·
 *   online on the belief as filtered (β = 1: no sharpening, av_gesture.h) ·
 *   online with the paper's T (row-softmax of λ, av_model.h) · online with
 *   the prosody-blind CRF (window 0: transitions alone) · random with the
 *   same smoothness cost (no speech; next choice ∝ exp(−S)) · the generated
 *   humanoid library (the embedded default's) with the fold's model, online.
 * Columns: coupling r (hand speed vs loudness, 0.5 s smoothing, av_coupling)
 * with the circular-shift null's mean ± sd and z; the share of distinct
 * segments overall and in the worst minute; the longest loop (a cycle of
 * 1..6 segments repeated N times in a row); Hellinger distance of the
 * hand-speed histogram to the real held-out motion's; and the largest hand
 * jump at a transition (real: the largest per-frame jump). Then Fig. 4:
 * held-out log-likelihood per step, CRF vs remapped HMM, W = 1..5, and the
 * prosody-blind CRF. Prints; never fails (test_quality_realdata.c keeps the
 * figures from regressing).
 */
#include "quality_fold.h"

static void print_fold(const char *name, const qf_result *r)
{
    printf("\n%s: %d library segments, %.1f s of held-out speech\n", name, r->segments,
           r->test_seconds);
    printf("%-16s %7s %15s %6s %9s %8s %6s %10s %8s\n", "", "r", "null mean+-sd", "z",
           "distinct", "worst/min", "loop", "Hellinger", "jump cm");
    for (int i = 0; i < QF_NROWS; i++) {
        const qf_row *w = &r->row[i];
        if (!w->done)
            continue;
        if (i == QF_REAL)
            printf("%-16s %7.3f %7.3f+-%5.3f %6.2f %9s %8s %6s %10s %8.2f\n", qf_row_names[i],
                   w->c.r, w->c.null_mean, w->c.null_sd, w->c.z, "-", "-", "-", "0", w->jump_cm);
        else
            printf("%-16s %7.3f %7.3f+-%5.3f %6.2f %8.0f%% %7.0f%% %3dx%-2d %10.3f %8.2f\n",
                   qf_row_names[i], w->c.r, w->c.null_mean, w->c.null_sd, w->c.z,
                   100 * w->v.distinct_share, 100 * w->v.worst_window_share, w->v.loop_repeats,
                   w->v.loop_period, w->hellinger, w->jump_cm);
    }
    printf("Fig. 4 (held-out log-likelihood per step, %ld steps):  W", r->fig4.steps);
    for (int w = 0; w < r->fig4.nwindows; w++)
        printf(" %7d", w + 1);
    printf("\n%55s CRF", "");
    for (int w = 0; w < r->fig4.nwindows; w++)
        printf(" %7.3f", r->fig4.crf[w]);
    printf("\n%55s HMM", "");
    for (int w = 0; w < r->fig4.nwindows; w++)
        printf(" %7.3f", r->fig4.hmm[w]);
    printf("\n%55s blind CRF %.3f\n", "", r->fig4.blind);
}

/* Each fold is trained with the HMM/GMM seeds 1, 101, 201 (the 16 restarts of each do not overlap): which EM optimum
 * training lands in moves a 2-minute fold's figures by about 0.1, more
 * than most choices we measure with them; the table shows their mean. */
#define NSEEDS 3

static void run_fold(const char *name, const qf_take *train, int ntrain, const qf_take *test)
{
    qf_result r[NSEEDS], mean;
    for (int s = 0; s < NSEEDS; s++)
        if (qf_run(train, ntrain, test, 1 + 100 * (uint64_t)s, &r[s]) != 0)
            return;
    qf_mean(r, NSEEDS, &mean);
    print_fold(name, &mean);
    if (getenv("QF_PER_SEED"))
        for (int s = 0; s < NSEEDS; s++)
            printf("  seed %d: online r %.3f, offline r %.3f, generated r %.3f\n", 100 * s + 1,
                   r[s].row[QF_ONLINE].c.r, r[s].row[QF_OFFLINE].c.r, r[s].row[QF_GENERATED].c.r);
}

int main(void)
{
    static const char *const zeggs[2] = {"cospeech/zeggs/001_Neutral_0_x_1_0",
                                         "cospeech/zeggs/003_Neutral_2_x_1_0"};
    static const char *const mirrors[2] = {"cospeech/zeggs/001_Neutral_0_mirror_x_1_0",
                                           "cospeech/zeggs/003_Neutral_2_mirror_x_1_0"};
    qf_take z[2], zm[2], beat;
    for (int i = 0; i < 2; i++) {
        qf_load_data(&z[i], zeggs[i], NULL, 0);
        /* 003's mirror has 003's speech (the same samples) */
        qf_load_data(&zm[i], mirrors[i], i == 0 ? NULL : zeggs[i], 0);
    }
    qf_load_data(&beat, "cospeech/beat2_scott_0_1_1", NULL, 1);
    printf("quality on held-out takes (K = 4, C = 3, W = 4; online look-ahead %.2f s)\n"
           "r: hand speed vs loudness (0.5 s smoothing); distinct: distinct segments / plays, "
           "overall and in the worst minute; loop: a cycle of P segments repeated Nx in a row "
           "(NxP)\n", QF_LOOK_AHEAD);
    for (int f = 0; f < 2; f++) {
        char name[96];
        snprintf(name, sizeof name, "ZEGGS fold %d: train %.3s, test %.3s (mean of %d seeds)",
                 f + 1, zeggs[f] + 15, zeggs[1 - f] + 15, NSEEDS);
        run_fold(name, &z[f], 1, &z[1 - f]);
        if (getenv("QF_NO_MIRROR")) /* for tuning by hand: the plain folds alone */
            continue;
        qf_take both[2] = {z[f], zm[f]};
        snprintf(name, sizeof name, "ZEGGS fold %d with the mirror of %.3s as augmentation",
                 f + 1, zeggs[f] + 15);
        run_fold(name, both, 2, &z[1 - f]);
    }
    if (getenv("QF_NO_MIRROR"))
        return 0;
    int q = beat.motion.nframes * 3 / 4;
    qf_take btrain, btest;
    qf_cut(&beat, 0, q, &btrain);
    qf_cut(&beat, q, beat.motion.nframes, &btest);
    run_fold("BEAT2: first three quarters -> last quarter", &btrain, 1, &btest);
    qf_take_free(&zm[0]);
    qf_take_free(&zm[1]);
    qf_take_free(&z[0]);
    qf_take_free(&z[1]);
    qf_take_free(&beat);
    return 0;
}
