/* test_synth: synthesis end to end on real data: a model trained on the BEAT2
 * take, a controller for its library, and AMI speech animated offline and
 * online. Online synthesis of the same audio twice is identical; both cover
 * the recording with contiguous plays of real segments; the rendered BVH
 * lasts as long as the audio. */
#include "av_test.h"
#include "av_audio_file.h"
#include "av_synth.h"
#include "av_train.h"

#include <math.h>

static av_error err;

static int same_plays(const av_play *a, int na, const av_play *b, int nb)
{
    if (na != nb)
        return 0;
    for (int i = 0; i < na; i++)
        if (memcmp(&a[i], &b[i], sizeof *a) != 0)
            return 0;
    return 1;
}

static void check_cover(const char *what, const av_library *lib, const av_play *p, int n,
                        int steps)
{
    CHECK(n > 0 && p[0].start_step <= 3, "%s: starts at once (step %d)", what, n ? p[0].start_step : -1);
    int ok = 1;
    for (int i = 0; i < n; i++) {
        ok &= p[i].segment >= 0 && p[i].segment < lib->nsegments;
        ok &= p[i].first_frame >= lib->segments[p[i].segment].first &&
              p[i].last_frame <= lib->segments[p[i].segment].last;
        if (i)
            ok &= p[i].start_step == p[i - 1].end_step + 1;
    }
    CHECK(ok, "%s: contiguous plays of real segments", what);
    CHECK(n && p[n - 1].end_step >= steps - 2, "%s: covers the %d steps (to %d)", what, steps,
          n ? p[n - 1].end_step : -1);
}

int main(void)
{
    const char *bvh = strdup(av_test_data("cospeech/beat2_scott_0_1_1.bvh"));
    const char *wav = strdup(av_test_data("cospeech/beat2_scott_0_1_1.wav"));
    const char *ami = strdup(av_test_data("speech/ami/trn00.wav"));
    const char *dir = strdup(av_test_tmpdir());
    char libdir[4200];
    snprintf(libdir, sizeof libdir, "%s/lib", dir);
    av_library_options lo = {0};
    lo.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    lo.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    av_library lib;
    float *pcm;
    size_t n;
    int rate;
    av_syllable *syl;
    int nsyl;
    if (av_library_build(&bvh, 1, &lo, NULL, NULL, &lib, &err) != 0 ||
        av_library_save(&lib, libdir, &err) != 0 ||
        av_audio_read_all(wav, 16000, &pcm, &n, &rate, &err) != 0 ||
        av_synth_syllables(pcm, n, rate, &syl, &nsyl, &err) != 0) {
        CHECK(0, "set-up: %s", err.msg);
        return av_test_end();
    }
    av_model m = {0};
    m.grid = (av_grid_options)AV_GRID_OPTIONS_DEFAULT;
    m.grid.silence_db = av_grid_silence_db(syl, nsyl, &m.grid);
    m.norm = lib.norm;
    av_grid g;
    av_train_options to = AV_TRAIN_OPTIONS_DEFAULT;
    to.K = 4;
    to.C = 4;
    to.W = 3;
    to.eval_windows = 0;
    if (av_grid_build(&g, &lib, 0, syl, nsyl, (double)n / rate, m.grid.silence_db, &m.grid, &err) ||
        av_train_model(&m, &(av_train_seq){g.n, g.x, g.y}, 1, &to, NULL, NULL, &err) ||
        av_model_finish(&m, &err)) {
        CHECK(0, "model: %s", err.msg);
        return av_test_end();
    }
    av_states st = av_model_state_space(&m);
    av_controller ctl;
    if (av_controller_build(&ctl, &lib, libdir, "", &m.norm, &st, "", NULL, NULL, NULL, NULL,
                            &err) != 0) {
        CHECK(0, "controller: %s", err.msg);
        return av_test_end();
    }
    free(pcm);
    /* 12 s of meeting speech the model never saw. */
    if (av_audio_read_all(ami, 16000, &pcm, &n, &rate, &err) != 0) {
        CHECK(0, "%s", err.msg);
        return av_test_end();
    }
    n = n < (size_t)rate * 12 ? n : (size_t)rate * 12;
    int steps = av_grid_steps((double)n / rate, m.grid.dt);
    av_play *a, *b, *off;
    int na, nb, noff;
    CHECK(av_synth_online(&m, &ctl, &lib, pcm, n, rate, 0.15, &a, &na, &err) == 0, "online: %s", err.msg);
    CHECK(av_synth_online(&m, &ctl, &lib, pcm, n, rate, 0.15, &b, &nb, &err) == 0, "online again");
    CHECK(same_plays(a, na, b, nb), "online synthesis of the same audio twice is identical "
          "(%d and %d plays)", na, nb);
    CHECK(av_synth_offline(&m, &ctl, &lib, pcm, n, rate, &off, &noff, &err) == 0, "offline: %s", err.msg);
    check_cover("offline", &lib, off, noff, steps);
    /* Online animation starts one look-ahead late (the daemon's own latency). */
    CHECK(na > 0 && a[0].start_step <= 4, "online starts within the look-ahead");
    int ok = 1;
    for (int i = 1; i < na; i++)
        ok &= a[i].start_step == a[i - 1].end_step + 1 && a[i].segment < lib.nsegments;
    CHECK(ok, "online: contiguous plays of real segments");
    av_bvh anim;
    CHECK(av_synth_render(&lib, libdir, off, noff, &anim, &err) == 0, "render: %s", err.msg);
    double secs = anim.nframes * anim.frame_time;
    CHECK(fabs(secs - (double)n / rate) < 2.5, "the animation lasts %.1f s for %.1f s of audio",
          secs, (double)n / rate);
    printf("12 s of AMI speech: %d plays offline, %d online\n", noff, na);
    av_bvh_free(&anim);
    free(a);
    free(b);
    free(off);
    free(pcm);
    av_controller_free(&ctl);
    av_model_free(&m);
    av_grid_free(&g);
    free(syl);
    av_library_free(&lib);
    free((void *)bvh);
    free((void *)wav);
    free((void *)ami);
    free((void *)dir);
    return av_test_end();
}
