/* test_motion_realdata: the motion pipeline on the real mocap in
 * ../shared/data: every BVH parses and round-trips, the hands are found, units
 * are detected, the BEAT2 take segments into a plausible number of phases, and
 * the corpus's normalised parameters are finite with mean 0 and std 1. */
#include "av_test.h"
#include "av_library.h"

#include <math.h>

static void test_parse_all(const char *beat, const char *bandai)
{
    const char *inputs[] = {beat, bandai};
    char **paths;
    int n;
    av_error err;
    if (av_collect_motion(inputs, 2, &paths, &n, &err) != 0) {
        CHECK(0, "collect: %s", err.msg);
        return;
    }
    CHECK(n == 1 + 273, "1 BEAT2 take and 273 Bandai-Namco takes, found %d", n);
    int parsed = 0, hands = 0;
    for (int i = 0; i < n; i++) {
        av_bvh b;
        if (av_bvh_load(&b, paths[i], &err) != 0) {
            CHECK(0, "%s", err.msg);
            continue;
        }
        parsed++;
        int l, r;
        hands += av_find_hands(&b, &l, &r) == 0;
        CHECK(av_detect_unit_scale(&b) == 0.01, "%s: centimetres detected (size %g)", paths[i],
              av_skeleton_size(&b));
        CHECK(b.nframes > 0 && b.frame_time > 0, "%s has frames", paths[i]);
        av_bvh_free(&b);
    }
    CHECK(parsed == n, "%d of %d files parse", parsed, n);
    CHECK(hands == n, "hands found in %d of %d files", hands, n);
    av_free_paths(paths, n);
}

static void test_round_trip(const char *beat)
{
    av_bvh a, b;
    av_error err;
    char path[4200];
    snprintf(path, sizeof path, "%s/rt.bvh", av_test_tmpdir());
    if (av_bvh_load(&a, beat, &err) != 0 || av_bvh_save(&a, path, &err) != 0 ||
        av_bvh_load(&b, path, &err) != 0) {
        CHECK(0, "round trip: %s", err.msg);
        return;
    }
    double worst = 0;
    for (long i = 0; i < (long)a.nframes * a.nchannels; i++)
        worst = fmax(worst, fabs(a.motion[i] - b.motion[i]));
    CHECK(worst < 1e-4, "BEAT2 round trip, worst channel error %g", worst);
    printf("BEAT2 round trip: %d frames x %d channels, worst error %.2g\n", a.nframes,
           a.nchannels, worst);
    av_bvh_free(&a);
    av_bvh_free(&b);
}

static void check_library(const av_library *lib, const char *label)
{
    double mean[AV_NPARAMS] = {0}, var[AV_NPARAMS] = {0};
    int finite = 1;
    for (int i = 0; i < lib->nsegments; i++)
        for (int p = 0; p < AV_NPARAMS; p++) {
            finite &= isfinite(lib->segments[i].raw[p]) && isfinite(lib->segments[i].param[p]);
            mean[p] += lib->segments[i].param[p] / lib->nsegments;
        }
    CHECK(finite, "%s: every parameter is finite", label);
    for (int i = 0; i < lib->nsegments; i++)
        for (int p = 0; p < AV_NPARAMS; p++) {
            double d = lib->segments[i].param[p] - mean[p];
            var[p] += d * d / lib->nsegments;
        }
    for (int p = 0; p < AV_NPARAMS; p++)
        CHECK(fabs(mean[p]) < 1e-6 && fabs(sqrt(var[p]) - 1) < 1e-6,
              "%s: %s has mean %g, std %g", label, av_param_names[p], mean[p], sqrt(var[p]));
}

static void test_beat2_phases(const char *beat)
{
    const char *inputs[] = {beat};
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    av_library lib;
    av_error err;
    if (av_library_build(inputs, 1, &opt, NULL, NULL, &lib, &err) != 0) {
        CHECK(0, "BEAT2 build: %s", err.msg);
        return;
    }
    double secs = av_library_seconds(&lib), rate = lib.nsegments / secs;
    printf("BEAT2 take: %d phases in %.1f s = %.2f per second (tau %.3f m/s)\n",
           lib.nsegments, secs, rate, lib.clips[0].threshold);
    CHECK(rate >= 1 && rate <= 4, "BEAT2: %.2f phases per second, expected 1-4", rate);
    int active = 0;
    for (int i = 0; i < lib.nsegments; i++)
        active += lib.segments[i].active;
    CHECK(active > lib.nsegments / 4 && active < 3 * lib.nsegments / 4,
          "both strokes and holds: %d of %d active", active, lib.nsegments);
    check_library(&lib, "BEAT2");
    av_library_free(&lib);
}

static void test_corpus(const char *beat, const char *bandai)
{
    const char *inputs[] = {beat, bandai};
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    av_library lib;
    av_error err;
    if (av_library_build(inputs, 2, &opt, NULL, NULL, &lib, &err) != 0) {
        CHECK(0, "corpus build: %s", err.msg);
        return;
    }
    printf("all real mocap: %d clips, %d segments, %.1f s\n", lib.nclips, lib.nsegments,
           av_library_seconds(&lib));
    CHECK(lib.nclips == 274, "274 clips");
    check_library(&lib, "corpus");
    av_library_free(&lib);
}

int main(void)
{
    const char *beat = strdup(av_test_data("cospeech/beat2_scott_0_1_1.bvh"));
    const char *bandai = strdup(av_test_data("library/bandai-namco"));
    test_parse_all(beat, bandai);
    test_round_trip(beat);
    test_beat2_phases(beat);
    test_corpus(beat, bandai);
    free((void *)beat);
    free((void *)bandai);
    return av_test_end();
}
