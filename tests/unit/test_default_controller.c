/* test_default_controller: the embedded default — the committed model, the
 * generated humanoid library and the controller the build makes for them —
 * fit together and answer decisions: the controller accepts the model and the
 * library by hash, and a speaker's online controller fed a synthetic
 * utterance keeps choosing real segments, back to back. */
#include "av_test.h"
#include "av_gesture.h"

#include <math.h>

static void default_fits_together(void)
{
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    const char *model_path = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl_path || !model_path) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        exit(1);
    }
    av_controller ctl;
    av_model model;
    av_library lib;
    av_error err;
    if (av_controller_load(&ctl, ctl_path, &err) != 0 || av_model_load(&model, model_path, &err) != 0) {
        CHECK(0, "load: %s", err.msg);
        return;
    }
    CHECK(av_controller_check_model(&ctl, model_path, &err) == 0, "built for the default model: %s",
          err.msg);
    char *dir = av_controller_library_dir(&ctl, ctl_path);
    CHECK(av_controller_check_library(&ctl, dir, &err) == 0, "built for the humanoid library: %s",
          err.msg);
    if (av_library_load(&lib, dir, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        return;
    }
    CHECK(lib.nsegments >= 300 && av_library_seconds(&lib) >= 300, "%d segments, %.0f s",
          lib.nsegments, av_library_seconds(&lib));
    CHECK(ctl.policy.entries_after < ctl.policy.entries_before / 10, "culled: %ld of %ld kept",
          ctl.policy.entries_after, ctl.policy.entries_before);
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.pitch_from_opus = 0;
    av_gesture *g = av_gesture_new(&model, &ctl, &lib, &go, &err);
    CHECK(g != NULL, "controller starts: %s", err.msg);
    if (!g)
        return;
    /* 8 s: syllable-like 150 Hz bursts every 0.25 s, then silence. */
    float pcm[320];
    av_gesture_event ev[256];
    int n = 0;
    for (int chunk = 0; chunk < 600; chunk++) {
        double t = chunk * 0.02;
        for (int i = 0; i < 320; i++) {
            double s = t + i / 16000.0, ph = fmod(s, 0.25);
            pcm[i] = s < 8 && ph < 0.15 ? (float)(0.3 * sin(2 * M_PI * 150 * s) * sin(M_PI * ph / 0.15)) : 0;
        }
        if (t < 8)
            av_gesture_feed_pcm(g, pcm, 320, t, &err);
        n += av_gesture_advance(g, t + 0.02, ev + n, 256 - n);
    }
    CHECK(n >= 8, "12 s bring a stream of decisions: %d", n);
    int ok = 1;
    for (int i = 0; i < n; i++) {
        ok &= ev[i].segment >= 0 && ev[i].segment < lib.nsegments;
        if (i)
            ok &= ev[i].start_s > ev[i - 1].start_s;
    }
    CHECK(ok, "real segments, one after another");
    CHECK(n && ev[n - 1].start_s > 8.5, "it keeps choosing in the silence (last at %.1f s)",
          n ? ev[n - 1].start_s : 0);
    av_gesture_free(g);
    av_library_free(&lib);
    free(dir);
    av_model_free(&model);
    av_controller_free(&ctl);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(default_fits_together)};
    return AV_TEST_RUN(argc, argv, cases);
}
