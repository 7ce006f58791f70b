/* test_quality_realdata: the held-out quality figures do not slip back.
 *
 * The two ZEGGS folds of tests/bench/bench_quality.c with one training seed
 * (deterministic: the same figures every run): train on one take, animate
 * the other take's speech, compare with its real motion. Asserted are the
 * issue-19 targets these folds meet today, with a margin for compiler-level
 * differences; the bench prints the whole table and the targets not met.
 *   - the online controller follows the speech on fold 1: coupling r >= 0.25
 *     and >= 1.5 null-sd above the null's mean; the prosody-blind model and
 *     random selection with the same smoothness cost do not (r < online − 0.2);
 *   - offline (DP) >= online on both folds;
 *   - the embedded default's library (generated humanoid) with the fold's
 *     model follows unseen speech on fold 2: r >= 0.25;
 *   - hand-speed Hellinger to the real held-out motion <= 0.25 online on fold 1;
 *   - the CRF beats the remapped HMM at >= 4 of 5 windows on both folds;
 *   - no loop of up to 6 segments repeats more than 6 times in a row online
 *     (the interruption stutter repeated one segment 37 times).
 */
#include "quality_fold.h"

static void check_fold(const char *name, const qf_result *r, int fold)
{
    const qf_row *on = &r->row[QF_ONLINE], *off = &r->row[QF_OFFLINE];
    printf("%s: online r %.3f (z %.2f), offline %.3f, blind %.3f, random %.3f, generated %.3f, "
           "Hellinger %.3f, loop %dx%d\n", name, on->c.r, on->c.z, off->c.r,
           r->row[QF_BLIND].c.r, r->row[QF_RANDOM].c.r, r->row[QF_GENERATED].c.r, on->hellinger,
           on->v.loop_repeats, on->v.loop_period);
    CHECK(off->c.r >= on->c.r, "%s: offline %.3f >= online %.3f", name, off->c.r, on->c.r);
    int ahead = 0;
    for (int w = 0; w < 5; w++)
        ahead += r->fig4.crf[w] > r->fig4.hmm[w];
    CHECK(ahead >= 4, "%s: CRF ahead of the remapped HMM at %d of 5 windows", name, ahead);
    CHECK(on->v.loop_repeats <= 6, "%s: a loop of %d segments repeated %d times", name,
          on->v.loop_period, on->v.loop_repeats);
    if (fold == 1) {
        CHECK(on->c.r >= 0.25 && on->c.r - on->c.null_mean >= 1.5 * on->c.null_sd,
              "%s: online coupling r %.3f (null %.3f +- %.3f)", name, on->c.r, on->c.null_mean,
              on->c.null_sd);
        CHECK(r->row[QF_BLIND].c.r < on->c.r - 0.2 && r->row[QF_RANDOM].c.r < on->c.r - 0.2,
              "%s: without prosody it does not follow: blind %.3f, random %.3f", name,
              r->row[QF_BLIND].c.r, r->row[QF_RANDOM].c.r);
        CHECK(on->hellinger <= 0.25, "%s: Hellinger %.3f", name, on->hellinger);
    } else {
        CHECK(r->row[QF_GENERATED].c.r >= 0.25, "%s: the embedded default's library follows "
              "unseen speech: r %.3f", name, r->row[QF_GENERATED].c.r);
    }
}

int main(void)
{
    static const char *const take[2] = {"cospeech/zeggs/001_Neutral_0_x_1_0",
                                        "cospeech/zeggs/003_Neutral_2_x_1_0"};
    qf_take z[2];
    for (int i = 0; i < 2; i++) {
        char rel[128], m[4096], s[4096];
        snprintf(rel, sizeof rel, "%s.npy", take[i]);
        strcpy(m, av_test_data(rel));
        snprintf(rel, sizeof rel, "%s.wav", take[i]);
        strcpy(s, av_test_data(rel));
        if (qf_load(&z[i], m, s) != 0)
            return 1;
    }
    for (int f = 0; f < 2; f++) {
        qf_result r;
        int rc = qf_run(&z[f], 1, &z[1 - f], 1, &r);
        CHECK(rc == 0, "fold %d runs", f + 1);
        if (rc == 0)
            check_fold(f == 0 ? "fold 1 (001 -> 003)" : "fold 2 (003 -> 001)", &r, f + 1);
    }
    qf_take_free(&z[0]);
    qf_take_free(&z[1]);
    return av_test_end();
}
