/* test_inference_realdata: the kinematic HMM on the real BEAT2 take. The
 * first three quarters of the take's time grid train an HMM with a few
 * states; on the last quarter, its posteriors must explain the kinematic
 * parameters clearly better than one Gaussian (K = 1) does — the hidden
 * state space carries real structure, not noise. (The prosody half of the
 * inference layer is exercised on real speech once the front-end lands.) */
#include "av_test.h"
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

int main(void)
{
    const char *bvh = av_test_data("cospeech/beat2_scott_0_1_1.bvh");
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    av_library lib;
    av_error err;
    if (av_library_build(&bvh, 1, &opt, NULL, NULL, &lib, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        return av_test_end();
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
    return av_test_end();
}
