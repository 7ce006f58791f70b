/* test_inference_realdata: the method on the real mocap, held out.
 *
 * 1. The kinematic HMM on the BEAT2 take: the first three quarters of the
 *    take's time grid train an HMM with a few states; on the last quarter,
 *    its posteriors must explain the kinematic parameters clearly better than
 *    one Gaussian (K = 1) does — the hidden state space carries real
 *    structure, not noise.
 * 2. The held-out quality figures do not slip back: the two ZEGGS folds of
 *    tests/bench/bench_quality.c with one training seed (deterministic):
 *    train on one take, animate the other take's speech, compare with its
 *    real motion. Asserted are the issue-19 targets these folds meet today,
 *    with a margin; the bench prints the whole table and the targets not met.
 *    On both folds:
 *    - the online controller follows the speech: coupling r >= 0.25 and
 *      >= 1.5 null-sd above the null's mean; the prosody-blind model does
 *      not (r < online − 0.2);
 *    - offline (DP) >= online;
 *    - the embedded default's library (generated humanoid) with the fold's
 *      model follows unseen speech: r >= 0.25;
 *    - hand-speed Hellinger to the real held-out motion <= 0.25 online;
 *    - no cycle of up to 6 segments repeats more than twice in a row online
 *      (av_loop_guard.h; without it a 4-cycle repeated 3 times on fold 2);
 *    - the CRF beats the remapped HMM at >= 4 of 5 windows.
 *    On fold 2 also: online r >= 0.40, and random selection with the same
 *    smoothness cost stays below online − 0.2; the sharpened belief
 *    (AV_BELIEF_SHARPNESS) beats the belief as filtered (β = 1) by 0.2. */
#include "quality_fold.h"
#include "av_hmm.h"
#include "av_library.h"
#include "av_timegrid.h"

#include <math.h>

static double heldout_loglik(const double *y, int ntrain, int ntest, int K)
{
    av_hmm_options ho = AV_HMM_OPTIONS_DEFAULT;
    ho.K = K;
    const double *ys[1] = {y};
    int ns[1] = {ntrain};
    av_hmm h;
    av_hmm_stats st;
    av_error err;
    if (av_hmm_train(&h, 1, ys, ns, AV_NPARAMS, &ho, &st, &err) != 0) {
        CHECK(0, "K=%d: %s", K, err.msg);
        return NAN;
    }
    CHECK(st.converged, "K=%d: EM converged", K);
    double ll = NAN;
    CHECK(av_hmm_posteriors(&h, y + (size_t)ntrain * AV_NPARAMS, ntest, NULL, NULL, NULL, &ll,
                            &err) == 0, "K=%d held-out: %s", K, err.msg);
    av_hmm_free(&h);
    return ll / ntest;
}

static void check_fold(const char *name, const qf_result *r, int fold)
{
    const qf_row *on = &r->row[QF_ONLINE], *off = &r->row[QF_OFFLINE];
    const qf_row *blind = &r->row[QF_BLIND], *rnd = &r->row[QF_RANDOM];
    const qf_row *gen = &r->row[QF_GENERATED], *soft = &r->row[QF_ONLINE_UNSHARP];
    static const int used[] = {QF_ONLINE, QF_OFFLINE, QF_BLIND, QF_RANDOM, QF_GENERATED,
                               QF_ONLINE_UNSHARP};
    for (size_t i = 0; i < sizeof used / sizeof *used; i++) /* an unmeasured row reads 0 */
        REQUIRE(r->row[used[i]].done, "%s: row '%s' measured", name, qf_row_names[used[i]]);
    printf("%s: online r %.3f (z %.2f), beta 1 %.3f, offline %.3f, blind %.3f, random %.3f, "
           "generated %.3f, Hellinger %.3f, loop %dx%d\n", name, on->c.r, on->c.z, soft->c.r,
           off->c.r, blind->c.r, rnd->c.r, gen->c.r, on->hellinger, on->v.loop_repeats,
           on->v.loop_period);
    CHECK(off->c.r >= on->c.r, "%s: offline %.3f >= online %.3f", name, off->c.r, on->c.r);
    int ahead = 0;
    for (int w = 0; w < 5; w++)
        ahead += r->fig4.crf[w] > r->fig4.hmm[w];
    CHECK(ahead >= 4, "%s: CRF ahead of the remapped HMM at %d of 5 windows", name, ahead);
    CHECK(on->v.loop_repeats <= 2, "%s: a loop of %d segments repeated %d times", name,
          on->v.loop_period, on->v.loop_repeats);
    CHECK(on->c.r >= 0.25 && on->c.r - on->c.null_mean >= 1.5 * on->c.null_sd,
          "%s: online coupling r %.3f (null %.3f +- %.3f)", name, on->c.r, on->c.null_mean,
          on->c.null_sd);
    CHECK(blind->c.r < on->c.r - 0.2, "%s: without prosody it does not follow: blind %.3f",
          name, blind->c.r);
    CHECK(on->hellinger <= 0.25, "%s: Hellinger %.3f", name, on->hellinger);
    CHECK(gen->c.r >= 0.25, "%s: the embedded default's library follows unseen speech: r %.3f",
          name, gen->c.r);
    if (fold == 2) {
        CHECK(on->c.r >= 0.40, "%s: online coupling r %.3f", name, on->c.r);
        CHECK(rnd->c.r < on->c.r - 0.2, "%s: random selection does not follow: %.3f", name,
              rnd->c.r);
        CHECK(soft->c.r < on->c.r - 0.2, "%s: the sharpened belief follows, the filtered one "
              "does not: beta 1 %.3f", name, soft->c.r);
    }
}

static void check_heldout_quality(void)
{
    static const char *const take[2] = {"cospeech/zeggs/001_Neutral_0_x_1_0",
                                        "cospeech/zeggs/003_Neutral_2_x_1_0"};
    qf_take z[2];
    for (int i = 0; i < 2; i++)
        qf_load_data(&z[i], take[i], NULL, 0);
    for (int f = 0; f < 2; f++) {
        qf_result r;
        int rc = qf_run(&z[f], 1, &z[1 - f], 1, &r);
        CHECK(rc == 0, "fold %d runs", f + 1);
        if (rc == 0)
            check_fold(f == 0 ? "fold 1 (001 -> 003)" : "fold 2 (003 -> 001)", &r, f + 1);
    }
    qf_take_free(&z[0]);
    qf_take_free(&z[1]);
    }

static void heldout_states(void)
{
    const char *bvh = av_test_data("cospeech/beat2_scott_0_1_1.bvh");
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    av_library lib;
    av_error err;
    if (av_library_build(&bvh, 1, &opt, NULL, NULL, &lib, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        return;
    }
    av_grid_options go = AV_GRID_OPTIONS_DEFAULT;
    const av_clip *c = &lib.clips[0];
    int n = av_grid_steps(c->nframes * c->frame_time, go.dt);
    CHECK(n > 900, "63 s at 1/15 s: %d steps", n);
    double *y = malloc(sizeof(double) * n * AV_NPARAMS);
    CHECK(av_grid_kinematics(&lib, 0, &go, n, y, NULL, &err) == 0, "%s", err.msg);
    int ntrain = n * 3 / 4;
    double l1 = heldout_loglik(y, ntrain, n - ntrain, 1);
    double l6 = heldout_loglik(y, ntrain, n - ntrain, 6);
    printf("held-out log-likelihood per step: K=1 %.3f, K=6 %.3f\n", l1, l6);
    CHECK(l6 > l1 + 1.0, "6 states explain held-out kinematics better than one Gaussian "
          "(%.3f vs %.3f per step)", l6, l1);
    free(y);
    av_library_free(&lib);
    check_heldout_quality();
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(heldout_states)};
    return AV_TEST_RUN(argc, argv, cases);
}
