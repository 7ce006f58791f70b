/* bench_controller: our Table 1 — how long building a controller takes.
 *
 * The paper needed 68 min 30 s for an 11 min 46 s library (its Table 1).
 * For libraries of about 1, 3, 6 and 12 minutes of real motion (the BEAT2
 * take and Bandai-Namco clips from ../shared/data; past their 24 minutes the
 * clips repeat), this builds the controller — δ quadrature, value iteration on
 * both cores, culling — and prints segments, sweeps, seconds and the share of
 * choices culled, with the δ step alone as the in-run baseline. Then the
 * run-time decision cost. The states come from the model given in
 * AVATAR_MODEL if set, else from a K = 6 HMM fitted to the library's own
 * parameters (the size the 63 s co-speech take supports). Never fails on speed.
 */
#include "av_test.h"
#include "av_controller.h"
#include "av_hmm.h"
#include "av_model.h"

#include <math.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* K Gaussians and a transition matrix from an HMM on the segments' parameters. */
static int states_from_hmm(const av_library *lib, int K, av_hmm *h, av_states *st)
{
    double *y = malloc((size_t)lib->nsegments * AV_NPARAMS * sizeof *y);
    for (int a = 0; a < lib->nsegments; a++)
        memcpy(y + a * AV_NPARAMS, lib->segments[a].param, sizeof lib->segments[a].param);
    const double *seqs[1] = {y};
    int n[1] = {lib->nsegments};
    av_hmm_options o = AV_HMM_OPTIONS_DEFAULT;
    o.K = K;
    av_error err;
    int rc = av_hmm_train(h, 1, seqs, n, AV_NPARAMS, &o, NULL, &err);
    free(y);
    if (rc != 0) {
        fprintf(stderr, "hmm: %s\n", err.msg);
        return -1;
    }
    *st = (av_states){K, AV_NPARAMS, h->mean, h->cov, h->A};
    return 0;
}

int main(void)
{
    const char *inputs[2] = {strdup(av_test_data("cospeech")), strdup(av_test_data("library"))};
    char **paths;
    int npaths;
    av_error err;
    if (av_collect_motion(inputs, 2, &paths, &npaths, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    const char *model_path = getenv("AVATAR_MODEL");
    av_model model;
    int have_model = model_path && av_model_load(&model, model_path, &err) == 0;
    printf("%-8s %9s %9s %7s %9s %9s %9s\n", "minutes", "segments", "states", "sweeps",
           "delta s", "total s", "culled");
    double targets[4] = {1, 3, 6, 12};
    for (int t = 0; t < 4; t++) {
        /* Clips in a fixed order until the target is reached, repeating if need be. */
        const char **sel = malloc(4 * (size_t)npaths * sizeof *sel);
        int nsel = 0;
        double secs = 0;
        for (int i = 0; secs < targets[t] * 60 && nsel < 4 * npaths; i++) {
            av_bvh b;
            if (av_bvh_load(&b, paths[i % npaths], &err) != 0)
                continue;
            secs += b.nframes * b.frame_time;
            av_bvh_free(&b);
            sel[nsel++] = paths[i % npaths];
        }
        av_library_options opt = {0};
        opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
        opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
        opt.norm = have_model ? &model.norm : NULL;
        av_library lib;
        if (av_library_build(sel, nsel, &opt, NULL, NULL, &lib, &err) != 0) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        av_hmm h = {0};
        av_states st;
        if (have_model)
            st = av_model_state_space(&model);
        else if (states_from_hmm(&lib, 6, &h, &st) != 0)
            return 1;
        double *y = malloc((size_t)lib.nsegments * AV_NPARAMS * sizeof *y), *delta =
            malloc((size_t)lib.nsegments * st.K * sizeof *delta);
        for (int a = 0; a < lib.nsegments; a++)
            memcpy(y + a * AV_NPARAMS, lib.segments[a].param, sizeof lib.segments[a].param);
        double t0 = now();
        av_delta_compute(&st, y, lib.nsegments, AV_DELTA_POINTS, delta, &err);
        double t_delta = now() - t0;
        av_controller ctl;
        t0 = now();
        if (av_controller_build(&ctl, &lib, "", "", NULL, &st, "", NULL, NULL, NULL, NULL,
                                &err) != 0) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        double total = now() - t0;
        const av_policy *p = &ctl.policy;
        printf("%-8.1f %9d %9d %7d %9.3f %9.2f %8.2f%%\n", secs / 60, lib.nsegments, st.K,
               p->sweeps, t_delta, total,
               100.0 * (1 - (double)p->entries_after / (double)p->entries_before));
        if (t == 3) {
            /* Run-time decisions over random rows and beliefs. */
            unsigned long r = 7;
            double alpha[64];
            long n = 200000;
            double sink = 0;
            t0 = now();
            for (long q = 0; q < n; q++) {
                r = r * 6364136223846793005UL + 1442695040888963407UL;
                int a = (int)((r >> 33) % (unsigned long)ctl.N);
                int k = (int)((r >> 20) % (unsigned long)p->nend[a]);
                double z = 0;
                for (int i = 0; i < st.K; i++)
                    z += alpha[i] = 1 + (double)((r >> (i % 40)) & 7);
                for (int i = 0; i < st.K; i++)
                    alpha[i] /= z;
                sink += av_policy_decide(p, a, k, alpha).value;
            }
            double us = (now() - t0) / n * 1e6;
            double per_row = (double)p->entries_after / (4.0 * ctl.N);
            printf("decision: %.2f us per decision (12-minute library, %.1f surviving "
                   "choices per row on average; checksum %.1f)\n", us, per_row, sink);
        }
        av_controller_free(&ctl);
        av_hmm_free(&h);
        av_library_free(&lib);
        free(y);
        free(delta);
        free(sel);
    }
    if (have_model)
        av_model_free(&model);
    av_free_paths(paths, npaths);
    free((void *)inputs[0]);
    free((void *)inputs[1]);
    return 0;
}
