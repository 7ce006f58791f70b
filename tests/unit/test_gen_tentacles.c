/* test_gen_tentacles: the tentacles preset. The same seed gives the same
 * bytes and another seed differs; the skeleton has a body and eight chains
 * of four joints ending in Tentacle1_Tip..Tentacle8_Tip; the motion is smooth
 * (per-frame channel and tip steps bounded) and the tips really stroke; the
 * library builds with the eight tips as its effectors, with several hundred
 * segments over more than five minutes. */
#include "av_test.h"
#include "av_fk.h"
#include "av_gen.h"
#include "av_gen_tentacles.h"

#include <math.h>

static int generate(uint64_t seed, double minutes, av_gen_set *set)
{
    av_gen_options opt = {seed, minutes};
    av_error err;
    int rc = av_gen_generate("tentacles", &opt, set, &err);
    CHECK(rc == 0, "generate: %s", err.msg);
    return rc;
}

static int clip_equal(const av_bvh *a, const av_bvh *b)
{
    size_t la, lb;
    char *ta = av_bvh_format(a, &la), *tb = av_bvh_format(b, &lb);
    int same = ta && tb && la == lb && memcmp(ta, tb, la) == 0;
    free(ta);
    free(tb);
    return same;
}

static void test_skeleton_and_motion(const av_gen_set *set)
{
    const av_bvh *b = &set->clips[0].bvh;
    int tips = 0;
    for (int k = 1; k <= AV_TENTACLES; k++) {
        char name[32];
        snprintf(name, sizeof name, "Tentacle%d_Tip", k);
        int j = av_bvh_find_joint(b, name), depth = 0;
        for (int p = j; p > 0; p = b->joints[p].parent)
            depth++;
        tips += j >= 0 && depth == AV_TENTACLE_JOINTS;
    }
    CHECK(tips == AV_TENTACLES, "%d tips, each 4 joints below the body", tips);
    double max_step = 0, max_tip = 0, max_excursion = 0;
    for (int i = 0; i < set->nclips; i++) {
        const av_bvh *c = &set->clips[i].bvh;
        for (int col = 3; col < c->nchannels; col++)
            for (int f = 1; f < c->nframes; f++)
                max_step = fmax(max_step, fabs(c->motion[(size_t)f * c->nchannels + col] -
                                               c->motion[(size_t)(f - 1) * c->nchannels + col]));
        double (*pos)[3] = malloc((size_t)c->njoints * sizeof *pos);
        double (*rot)[9] = malloc((size_t)c->njoints * sizeof *rot);
        double (*rest)[3] = malloc((size_t)c->njoints * sizeof *rest);
        double (*prev)[3] = malloc((size_t)c->njoints * sizeof *prev);
        av_fk_frame(c, -1, rest, rot);
        for (int f = 0; f < c->nframes; f++) {
            av_fk_frame(c, f, pos, rot);
            for (int j = 0; j < c->njoints; j++) {
                if (!strstr(c->joints[j].name, "_Tip") || c->joints[j].is_end_site)
                    continue;
                if (f > 0)
                    max_tip = fmax(max_tip, sqrt(pow(pos[j][0] - prev[j][0], 2) +
                                                 pow(pos[j][1] - prev[j][1], 2) +
                                                 pow(pos[j][2] - prev[j][2], 2)));
                /* relative to the body: how far the tip rises above its rest height */
                max_excursion = fmax(max_excursion,
                                     (pos[j][1] - pos[0][1]) - (rest[j][1] - rest[0][1]));
            }
            memcpy(prev, pos, (size_t)c->njoints * sizeof *pos);
        }
        free(pos);
        free(rot);
        free(rest);
        free(prev);
    }
    CHECK(max_step <= 15.0, "largest channel step %.2f deg/frame", max_step);
    CHECK(max_tip <= 7.0, "largest tip step %.2f cm/frame", max_tip);
    CHECK(max_excursion > 25, "tips rise in strokes (up to %.1f cm)", max_excursion);
}

static void test_library(const av_gen_set *set)
{
    const char *dir = av_test_tmpdir();
    av_error err;
    av_library_options opt;
    av_gen_library_options(set, &opt);
    CHECK(opt.traj.effectors && strstr(opt.traj.effectors, "Tentacle8_Tip"), "tips as effectors");
    av_library lib;
    if (av_gen_build(set, dir, NULL, NULL, NULL, NULL, &lib, &err) != 0) {
        CHECK(0, "build: %s", err.msg);
        return;
    }
    CHECK(lib.clips[0].neff == AV_TENTACLES, "8 effectors (%d)", lib.clips[0].neff);
    int all_tips = 1;
    for (int c = 0; c < lib.nclips; c++)
        all_tips &= lib.clips[c].neff == AV_TENTACLES;
    CHECK(all_tips, "every clip measured on the eight tips");
    CHECK(av_library_seconds(&lib) >= 300, "at least 5 minutes (%.1f s)", av_library_seconds(&lib));
    CHECK(lib.nsegments >= 200, "several hundred segments (%d)", lib.nsegments);
    int finite = 1;
    for (int i = 0; i < lib.nsegments; i++)
        for (int p = 0; p < AV_NPARAMS; p++)
            finite &= isfinite(lib.segments[i].raw[p]);
    CHECK(finite, "parameters finite");
    printf("tentacles library: %d clips, %d segments, %.1f s\n", lib.nclips, lib.nsegments,
           av_library_seconds(&lib));
    av_library_free(&lib);
}

static av_gen_set a;

static void setup(void)
{
    if (generate(1, AV_GEN_DEFAULT_MINUTES, &a) != 0)
        exit(av_test_end());
}

static void teardown(void) { av_gen_set_free(&a); }

static void same_seed_same_bytes(void)
{
    av_gen_set b;
    if (generate(1, AV_GEN_DEFAULT_MINUTES, &b) == 0) {
        int same = a.nclips == b.nclips;
        for (int i = 0; same && i < a.nclips; i++)
            same = clip_equal(&a.clips[i].bvh, &b.clips[i].bvh);
        char *ja = av_gen_index_json(&a), *jb = av_gen_index_json(&b);
        CHECK(same && strcmp(ja, jb) == 0, "seed 1 twice: the same bytes");
        free(ja);
        free(jb);
        av_gen_set_free(&b);
    }
}

static void other_seed_other_motion(void)
{
    av_gen_set c;
    if (generate(5, 0, &c) == 0) {
        CHECK(!clip_equal(&a.clips[0].bvh, &c.clips[0].bvh), "another seed, other motion");
        av_gen_set_free(&c);
    }
}

static void skeleton_and_motion(void) { test_skeleton_and_motion(&a); }
static void library(void) { test_library(&a); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(same_seed_same_bytes),
                                         AV_CASE(other_seed_other_motion),
                                         AV_CASE(skeleton_and_motion), AV_CASE(library)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
