/* test_synth: synthesis end to end: the embedded default (the default model,
 * the generated humanoid library and its controller, built with the project)
 * animating real speech (speech_fixture.h, LibriVox) offline and online.
 * Online synthesis of the same audio twice is identical; both cover the
 * recording with contiguous plays of real segments; the rendered BVH lasts as
 * long as the audio. */
#include "av_test.h"
#include "speech_fixture.h"
#include "av_controller.h"
#include "av_model.h"
#include "av_audio_file.h"
#include "av_synth.h"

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

static void synth(void)
{
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    const char *model_path = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl_path || !model_path) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        exit(1);
    }
    const char *wav = speech_wav();
    av_model m;
    av_controller ctl;
    av_library lib;
    if (av_model_load(&m, model_path, &err) != 0 || av_controller_load(&ctl, ctl_path, &err) != 0) {
        CHECK(0, "set-up: %s", err.msg);
        return;
    }
    char *libdir = av_controller_library_dir(&ctl, ctl_path);
    if (av_library_load(&lib, libdir, &err) != 0) {
        CHECK(0, "library %s: %s", libdir, err.msg);
        return;
    }
    float *pcm;
    size_t n;
    int rate;
    /* 12 s of speech the model never saw. */
    if (av_audio_read_all(wav, 16000, &pcm, &n, &rate, &err) != 0) {
        CHECK(0, "%s", err.msg);
        return;
    }
    n = n < (size_t)rate * 12 ? n : (size_t)rate * 12;
    int steps = av_grid_steps((double)n / rate, m.grid.dt);
    av_play *a, *b, *off;
    int na, nb, noff;
    /* preconditions: what follows reads the plays */
    REQUIRE(av_synth_online(&m, &ctl, &lib, pcm, n, rate, 0.15, &a, &na, &err) == 0, "online: %s", err.msg);
    REQUIRE(av_synth_online(&m, &ctl, &lib, pcm, n, rate, 0.15, &b, &nb, &err) == 0, "online again");
    CHECK(same_plays(a, na, b, nb), "online synthesis of the same audio twice is identical "
          "(%d and %d plays)", na, nb);
    REQUIRE(av_synth_offline(&m, &ctl, &lib, pcm, n, rate, &off, &noff, &err) == 0, "offline: %s", err.msg);
    check_cover("offline", &lib, off, noff, steps);
    /* Online animation starts one look-ahead late (the daemon's own latency). */
    CHECK(na > 0 && a[0].start_step <= 4, "online starts within the look-ahead");
    int ok = 1;
    for (int i = 1; i < na; i++)
        ok &= a[i].start_step == a[i - 1].end_step + 1 && a[i].segment < lib.nsegments;
    CHECK(ok, "online: contiguous plays of real segments");
    av_bvh anim;
    REQUIRE(av_synth_render(&lib, libdir, off, noff, &anim, &err) == 0, "render: %s", err.msg);
    double secs = anim.nframes * anim.frame_time;
    CHECK(fabs(secs - (double)n / rate) < 2.5, "the animation lasts %.1f s for %.1f s of audio",
          secs, (double)n / rate);
    printf("12 s of real speech: %d plays offline, %d online\n", noff, na);
    av_bvh_free(&anim);
    free(a);
    free(b);
    free(off);
    free(pcm);
    av_controller_free(&ctl);
    av_model_free(&m);
    av_library_free(&lib);
    free(libdir);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(synth)};
    return AV_TEST_RUN(argc, argv, cases);
}
