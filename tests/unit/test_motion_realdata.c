/* test_motion_realdata: the motion pipeline on the real mocap in
 * ../shared/data (licensed: skips without it, fails so under CI=true): every
 * BVH parses and round-trips, the hands are found, units are detected, the
 * BEAT2 take segments into a plausible number of phases, the corpus's
 * normalised parameters are finite with mean 0 and std 1; the generated
 * humanoid library covers the real take's parameters; tones fitted from the
 * Bandai-Namco styles change the default's synthesized motion as named. */
#include "av_test.h"
#include "av_audio_file.h"
#include "av_controller.h"
#include "av_gen.h"
#include "av_libcompare.h"
#include "av_library.h"
#include "av_model.h"
#include "av_style.h"
#include "av_synth.h"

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

/* ==== The generated library against the real take ==== */

/* The default library must cover the kinematic parameters real speech gesture
 * has (issue 7): for each of the six raw parameters, most of the real take's
 * segments lie within the generated library's 5th-95th percentile range, and
 * the histograms overlap. Prints coverage and overlap per parameter. */
static void test_generated_coverage(const char *real)
{
    av_gen_set set;
    av_error err;
    av_gen_options gopt = {AV_GEN_DEFAULT_SEED, AV_GEN_DEFAULT_MINUTES};
    if (av_gen_generate("humanoid", &gopt, &set, &err) != 0) {
        CHECK(0, "generate: %s", err.msg);
        return;
    }
    const char *dir = av_test_tmpdir();
    av_library gen, ref;
    const char *rin[1] = {real};
    int ok = av_gen_build(&set, dir, NULL, NULL, NULL, NULL, &gen, &err) == 0;
    CHECK(ok, "generated library: %s", err.msg);
    av_library_options ropt = {0};
    ropt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    ropt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    int rok = av_library_build(rin, 1, &ropt, NULL, NULL, &ref, &err) == 0;
    CHECK(rok, "real library: %s", err.msg);
    if (ok && rok) {
        av_param_compare pc[AV_NPARAMS];
        av_library_compare(&gen, &ref, pc);
        double mean_cov = 0;
        printf("%-16s %8s %8s   generated p5..p95   real p5..p95\n", "parameter", "coverage",
               "overlap");
        for (int p = 0; p < AV_NPARAMS; p++) {
            printf("%-16s %8.2f %8.2f   %6.2f..%-6.2f     %6.2f..%-6.2f\n", av_param_names[p],
                   pc[p].coverage, pc[p].overlap, pc[p].cand_p05, pc[p].cand_p95, pc[p].ref_p05,
                   pc[p].ref_p95);
            CHECK(pc[p].coverage >= 0.7, "%s: %.2f of the real segments in the generated "
                  "p5..p95 range", av_param_names[p], pc[p].coverage);
            CHECK(pc[p].overlap >= 0.3, "%s: histogram overlap %.2f", av_param_names[p],
                  pc[p].overlap);
            mean_cov += pc[p].coverage / AV_NPARAMS;
        }
        CHECK(mean_cov >= 0.8, "mean coverage %.2f", mean_cov);
        /* the comparison can fail: the real take against itself shifted far off */
        av_library shifted = ref;
        av_lib_segment *segs = malloc((size_t)ref.nsegments * sizeof *segs);
        memcpy(segs, ref.segments, (size_t)ref.nsegments * sizeof *segs);
        for (int i = 0; i < ref.nsegments; i++)
            segs[i].raw[AV_P_V] += 3;
        shifted.segments = segs;
        av_param_compare off[AV_NPARAMS];
        av_library_compare(&gen, &shifted, off);
        CHECK(off[AV_P_V].coverage < 0.2 && off[AV_P_V].overlap < 0.2,
              "a distribution 3 log-units off is not covered (%.2f, %.2f)", off[AV_P_V].coverage,
              off[AV_P_V].overlap);
        free(segs);
        double gs = 0, rs = 0;
        for (int i = 0; i < gen.nsegments; i++)
            gs += (gen.segments[i].last - gen.segments[i].first + 1) * gen.clips[0].frame_time;
        for (int i = 0; i < ref.nsegments; i++)
            rs += (ref.segments[i].last - ref.segments[i].first + 1) * ref.clips[0].frame_time;
        printf("segments: generated %d (mean %.3f s, %.2f/s), real %d (mean %.3f s, %.2f/s)\n",
               gen.nsegments, gs / gen.nsegments, gen.nsegments / av_library_seconds(&gen),
               ref.nsegments, rs / ref.nsegments, ref.nsegments / av_library_seconds(&ref));
        CHECK(gs / gen.nsegments > 0.3 && gs / gen.nsegments < 1.2,
              "mean generated segment %.3f s near the real take's", gs / gen.nsegments);
    }
    if (ok)
        av_library_free(&gen);
    if (rok)
        av_library_free(&ref);
    av_gen_set_free(&set);
}

/* ==== Tones from the real styles ==== */

typedef struct fixture {
    av_model model;
    av_library lib;
} fixture;

/* The default model and the generated library its controller was built on. */
static int fixture_load(fixture *f, av_error *err)
{
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    const char *model_path = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl_path || !model_path)
        return av_error_set(err, "run through meson (the fixture paths are unset)");
    av_controller c;
    if (av_controller_load(&c, ctl_path, err) != 0)
        return -1;
    char *libdir = av_controller_library_dir(&c, ctl_path);
    av_controller_free(&c);
    int rc = av_library_load(&f->lib, libdir, err);
    free(libdir);
    if (rc != 0)
        return -1;
    if (av_model_load(&f->model, model_path, err) != 0) {
        av_library_free(&f->lib);
        return -1;
    }
    return 0;
}

static void fixture_free(fixture *f)
{
    av_library_free(&f->lib);
    av_model_free(&f->model);
}

/* Duration-weighted mean hand speed of the played segments (m/s). */
static double played_speed(const av_library *lib, const av_play *p, int n)
{
    double v = 0, w = 0;
    for (int i = 0; i < n; i++) {
        const av_lib_segment *s = &lib->segments[p[i].segment];
        double frames = p[i].last_frame - p[i].first_frame + 1;
        v += frames * exp(s->raw[AV_P_V]);
        w += frames;
    }
    return w > 0 ? v / w : 0;
}

/* With the embedded default (the committed model, the generated library), a
 * tone fitted from the real styles as "active" makes synthesized motion
 * faster than "tired" and than neutral, on the BEAT2 take's speech. */
static void test_tones_real(const char *bandai, const char *wav)
{
    fixture fx, *f = &fx;
    av_error err;
    if (fixture_load(f, &err) != 0) {
        CHECK(0, "the embedded default: %s", err.msg);
        return;
    }
    char *styles = strdup(bandai);
    av_toneset ts;
    const char *dirs[] = {styles};
    int fit = av_style_fit(dirs, 1, "active,tired", &f->model.norm, NULL, NULL, &ts, &err);
    free(styles);
    if (fit != 0) {
        CHECK(0, "fit: %s", err.msg);
        fixture_free(f);
        return;
    }
    CHECK(ts.n == 2 && ts.tones[0].files >= 20 && ts.tones[0].neutral_files >= 20,
          "active from %d files against %d normal", ts.tones[0].files, ts.tones[0].neutral_files);
    av_controller ctl;
    av_states ms = av_model_state_space(&f->model);
    int rc = av_controller_build(&ctl, &f->lib, "", "", &f->model.norm, &ms, "", NULL, NULL, NULL,
                                 NULL, &err);
    if (rc == 0)
        rc = av_controller_add_tones(&ctl, &f->lib, &ms, &f->model.norm, &ts, NULL, NULL, &err);
    av_toneset_free(&ts);
    if (rc != 0) {
        CHECK(0, "controller with tones: %s", err.msg);
        fixture_free(f);
        return;
    }
    float *pcm;
    size_t n;
    int rate;
    if (av_audio_read_all(wav, 16000, &pcm, &n, &rate, &err) != 0) {
        CHECK(0, "audio: %s", err.msg);
        av_controller_free(&ctl);
        fixture_free(f);
        return;
    }
    if (n > (size_t)rate * 30)
        n = (size_t)rate * 30; /* 30 s are plenty and keep the test short */
    double speed[3];
    const double tones[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    for (int t = 0; t < 3; t++) {
        av_synth_online_opts o = {.look_ahead_s = 0.15, .style = tones[t]};
        av_play *p;
        int np;
        speed[t] = -1;
        if (av_synth_online_ex(&f->model, &ctl, &f->lib, pcm, n, rate, &o, &p, &np, NULL, NULL,
                               &err) != 0) {
            CHECK(0, "synth: %s", err.msg);
            continue;
        }
        speed[t] = played_speed(&f->lib, p, np);
        free(p);
    }
    printf("mean played hand speed: neutral %.3f, active %.3f, tired %.3f m/s\n", speed[0],
           speed[1], speed[2]);
    CHECK(speed[1] > speed[2], "active (%.3f m/s) moves faster than tired (%.3f m/s)", speed[1],
          speed[2]);
    CHECK(speed[1] > speed[0], "active (%.3f m/s) moves faster than neutral (%.3f m/s)",
          speed[1], speed[0]);
    free(pcm);
    av_controller_free(&ctl);
    fixture_free(f);
}

static const char *beat, *bandai;

static void setup(void)
{
    beat = strdup(av_test_data("cospeech/beat2_scott_0_1_1.bvh"));
    bandai = strdup(av_test_data("library/bandai-namco"));
}

static void teardown(void)
{
    free((void *)beat);
    free((void *)bandai);
}

static void parse_all(void) { test_parse_all(beat, bandai); }
static void round_trip(void) { test_round_trip(beat); }
static void beat2_phases(void) { test_beat2_phases(beat); }
static void corpus(void) { test_corpus(beat, bandai); }
static void generated_coverage(void) { test_generated_coverage(beat); }
static void tones_real(void) { test_tones_real(bandai, av_test_data("cospeech/beat2_scott_0_1_1.wav")); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(parse_all), AV_CASE(round_trip),
                                         AV_CASE(beat2_phases), AV_CASE(corpus),
                                         AV_CASE(generated_coverage), AV_CASE(tones_real)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
