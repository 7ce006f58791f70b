/* test_gen_humanoid: the humanoid preset of the generated library.
 *  - determinism: the same seed gives the same bytes (clips, index, and the
 *    library files written twice to one directory); another seed differs;
 *  - every clip looks human: joint limits, per-frame smoothness, and the arms
 *    outside the torso, measured here through forward kinematics (not only by
 *    the generator's own check), and the check itself rejects broken clips;
 *  - the index (gestures.json) names every clip, with the kinds, hands,
 *    amplitudes, speeds and heights asked for, strokes inside their clips;
 *  - the library builds: at least 5 minutes, several hundred segments. */
#include "av_test.h"
#include "av_fileio.h"
#include "av_fk.h"
#include "av_gen.h"
#include "av_humanoid.h"

#include <jansson.h>
#include <math.h>

static int generate(uint64_t seed, double minutes, av_gen_set *set)
{
    av_gen_options opt = {seed, minutes};
    av_error err;
    if (av_gen_generate("humanoid", &opt, set, &err) != 0) {
        CHECK(0, "generate seed %llu: %s", (unsigned long long)seed, err.msg);
        return -1;
    }
    return 0;
}

/* ==== Determinism ==== */

static int same_bytes(const av_gen_set *a, const av_gen_set *b)
{
    if (a->nclips != b->nclips)
        return 0;
    int same = 1;
    for (int i = 0; i < a->nclips && same; i++) {
        size_t la, lb;
        char *ta = av_bvh_format(&a->clips[i].bvh, &la), *tb = av_bvh_format(&b->clips[i].bvh, &lb);
        same = ta && tb && la == lb && memcmp(ta, tb, la) == 0 &&
               strcmp(a->clips[i].name, b->clips[i].name) == 0;
        free(ta);
        free(tb);
    }
    char *ja = av_gen_index_json(a), *jb = av_gen_index_json(b);
    same = same && ja && jb && strcmp(ja, jb) == 0;
    free(ja);
    free(jb);
    return same;
}

static void test_determinism(const av_gen_set *one, const av_gen_set *again)
{
    av_gen_set other;
    CHECK(same_bytes(one, again), "seed 1 twice: the same bytes");
    if (generate(2, 0, &other) != 0)
        return;
    CHECK(!same_bytes(one, &other), "seeds 1 and 2 differ");
    int differing = 0;
    for (int i = 0; i < one->nclips && i < other.nclips; i++) {
        size_t la, lb;
        char *ta = av_bvh_format(&one->clips[i].bvh, &la), *tb = av_bvh_format(&other.clips[i].bvh,
                                                                               &lb);
        differing += !(la == lb && memcmp(ta, tb, la) == 0);
        free(ta);
        free(tb);
    }
    CHECK(differing > other.nclips / 2, "most clips change with the seed (%d of %d)", differing,
          other.nclips);
    av_gen_set_free(&other);
}

/* ==== Looking human, through FK ==== */

static double segment_distance(const double p[3], const double a[3], const double b[3])
{
    double ab[3], ap[3], t = 0, len2 = 0, d2 = 0;
    for (int k = 0; k < 3; k++) {
        ab[k] = b[k] - a[k];
        ap[k] = p[k] - a[k];
        len2 += ab[k] * ab[k];
        t += ap[k] * ab[k];
    }
    t = len2 > 0 ? fmax(0, fmin(1, t / len2)) : 0;
    for (int k = 0; k < 3; k++)
        d2 += pow(ap[k] - t * ab[k], 2);
    return sqrt(d2);
}

typedef struct worst {
    double limit, step, hand_step, hand_accel, clearance;
    char where[160];
} worst;

/* Measures one clip independently of av_humanoid_check. */
static void measure(const av_gen_clip *c, worst *w)
{
    const av_bvh *b = &c->bvh;
    for (int j = 0; j < b->njoints; j++) {
        const av_bvh_joint *jt = &b->joints[j];
        double lo[3], hi[3];
        if (jt->nchannels == 0)
            continue;
        CHECK(av_humanoid_limits(jt->name, lo, hi) == 0, "%s has limits", jt->name);
        for (int ch = 0; ch < jt->nchannels; ch++) {
            int axis = jt->channel[ch] - AV_CH_XROT, col = jt->first_channel + ch;
            for (int f = 0; f < b->nframes; f++) {
                double v = b->motion[(size_t)f * b->nchannels + col];
                if (axis >= 0) {
                    double ex = fmax(lo[axis] - v, v - hi[axis]);
                    if (ex > w->limit) {
                        w->limit = ex;
                        snprintf(w->where, sizeof w->where, "%s frame %d %s", c->name, f, jt->name);
                    }
                    if (f > 0)
                        w->step = fmax(w->step,
                                       fabs(v - b->motion[(size_t)(f - 1) * b->nchannels + col]));
                }
            }
        }
    }
    int hips = av_bvh_find_joint(b, "Hips"), neck = av_bvh_find_joint(b, "Neck");
    int hand[2] = {av_bvh_find_joint(b, "LeftHand"), av_bvh_find_joint(b, "RightHand")};
    int fore[2] = {av_bvh_find_joint(b, "LeftForeArm"), av_bvh_find_joint(b, "RightForeArm")};
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    double prev[2][3], prev2[2][3];
    for (int f = 0; f < b->nframes; f++) {
        av_fk_frame(b, f, pos, rot);
        for (int s = 0; s < 2; s++) {
            const double *h = pos[hand[s]], *e = pos[fore[s]];
            double mid[3] = {(h[0] + e[0]) / 2, (h[1] + e[1]) / 2, (h[2] + e[2]) / 2};
            double cl = fmin(segment_distance(h, pos[hips], pos[neck]),
                             segment_distance(mid, pos[hips], pos[neck]));
            w->clearance = fmin(w->clearance, cl);
            if (f >= 1)
                w->hand_step = fmax(w->hand_step, sqrt(pow(h[0] - prev[s][0], 2) +
                                                       pow(h[1] - prev[s][1], 2) +
                                                       pow(h[2] - prev[s][2], 2)));
            if (f >= 2) {
                double a2 = 0;
                for (int k = 0; k < 3; k++)
                    a2 += pow(h[k] - 2 * prev[s][k] + prev2[s][k], 2);
                w->hand_accel = fmax(w->hand_accel, sqrt(a2));
            }
            memcpy(prev2[s], prev[s], sizeof prev[s]);
            memcpy(prev[s], h, sizeof prev[s]);
        }
    }
    free(pos);
    free(rot);
}

static void test_looks_human(const av_gen_set *set)
{
    worst w = {0, 0, 0, 0, INFINITY, ""};
    int passed = 0;
    for (int i = 0; i < set->nclips; i++) {
        av_error err;
        av_humanoid_report rep;
        int ok = av_humanoid_check(&set->clips[i].bvh, set->clips[i].name, &rep, &err) == 0;
        CHECK(ok, "%s", err.msg);
        passed += ok;
        measure(&set->clips[i], &w);
    }
    CHECK(passed == set->nclips, "%d of %d clips pass the humanoid check", passed, set->nclips);
    CHECK(w.limit <= 1e-6, "joint limits: worst excess %.3f deg at %s", w.limit, w.where);
    CHECK(w.step <= AV_HUMANOID_MAX_STEP_DEG, "largest channel step %.2f deg/frame", w.step);
    CHECK(w.hand_step <= AV_HUMANOID_MAX_HAND_STEP_CM, "largest hand step %.2f cm/frame",
          w.hand_step);
    CHECK(w.hand_accel <= AV_HUMANOID_MAX_HAND_ACCEL_CM, "largest hand 2nd difference %.2f cm",
          w.hand_accel);
    CHECK(w.clearance >= AV_HUMANOID_TORSO_RADIUS_CM, "hands and forearms %.1f cm from the spine "
          "at the closest", w.clearance);
    /* the motion is not trivially still: strokes move the hands */
    CHECK(w.hand_step > 2.0, "the hands move (largest step %.2f cm/frame)", w.hand_step);
    printf("humanoid: %d clips; worst step %.1f deg, hand step %.2f cm, hand 2nd diff %.2f cm, "
           "clearance %.1f cm\n", set->nclips, w.step, w.hand_step, w.hand_accel, w.clearance);
}

/* The check must fail on what it is meant to catch. */
static void test_check_rejects(const av_gen_set *set)
{
    const av_bvh *src = &set->clips[0].bvh;
    av_bvh b;
    av_error err;
    CHECK(av_humanoid_skeleton(&b, 40, &err) == 0, "skeleton: %s", err.msg);
    av_humanoid_pose p;
    av_humanoid_rest_pose(&p);
    for (int f = 0; f < 40; f++)
        av_humanoid_set_frame(&b, f, &p);
    CHECK(av_humanoid_check(&b, "rest", NULL, &err) == 0, "the rest pose passes: %s", err.msg);
    CHECK(b.nchannels == src->nchannels, "generated clips use the skeleton");

    av_humanoid_pose bad = p;
    bad.arm[AV_SIDE_RIGHT][AV_ARM_ELBOW] = -20; /* hyperextended */
    for (int f = 0; f < 40; f++)
        av_humanoid_set_frame(&b, f, &bad);
    CHECK(av_humanoid_check(&b, "hyper", NULL, &err) == -1, "a hyperextended elbow fails");
    CHECK_ERR(err.msg, "RightForeArm");
    CHECK_ERR(err.msg, "outside its limits");

    for (int f = 0; f < 40; f++)
        av_humanoid_set_frame(&b, f, &p);
    bad = p;
    bad.arm[AV_SIDE_LEFT][AV_ARM_FLEX] = 60; /* snapped up in one frame */
    av_humanoid_set_frame(&b, 20, &bad);
    CHECK(av_humanoid_check(&b, "jump", NULL, &err) == -1, "a pose jump fails");
    CHECK_ERR(err.msg, "frame 20");

    bad = p;
    double inside[3] = {2, -18, 4}; /* the left hand on the belly, inside the torso */
    av_humanoid_arm_ik(AV_SIDE_LEFT, inside, 0, 15, bad.arm[AV_SIDE_LEFT]);
    for (int f = 0; f < 40; f++)
        av_humanoid_set_frame(&b, f, &bad);
    av_humanoid_report rep;
    CHECK(av_humanoid_check(&b, "belly", &rep, &err) == -1, "a hand inside the torso fails");
    CHECK_ERR(err.msg, "inside the torso");
    CHECK(rep.min_clearance_cm < AV_HUMANOID_TORSO_RADIUS_CM, "clearance %.1f cm reported",
          rep.min_clearance_cm);
    av_bvh_free(&b);
}

/* ==== The index ==== */

static void test_index(const av_gen_set *set)
{
    char *text = av_gen_index_json(set);
    json_error_t je;
    json_t *o = json_loads(text, 0, &je);
    free(text);
    CHECK(o != NULL, "gestures.json parses: %s", je.text);
    if (!o)
        return;
    CHECK(strcmp(json_string_value(json_object_get(o, "format")), "avatar-gestures") == 0,
          "format");
    json_t *g = json_object_get(o, "gestures");
    CHECK(json_object_size(g) == (size_t)set->nclips, "one entry per clip");
    static const char *const kinds[] = {"idle", "beat", "present", "spread", "point", "wave",
                                        "shrug", "nod", "shake"};
    int kind_count[9] = {0}, beat_hands[3] = {0}, amps[3] = {0}, speeds[2] = {0}, heights[3] = {0};
    for (int i = 0; i < set->nclips; i++) {
        const av_gen_clip *c = &set->clips[i];
        json_t *e = json_object_get(g, c->name);
        CHECK(e != NULL, "%s indexed", c->name);
        if (!e)
            continue;
        const char *kind = json_string_value(json_object_get(e, "kind"));
        for (int k = 0; k < 9; k++)
            kind_count[k] += kind && strcmp(kind, kinds[k]) == 0;
        CHECK(kind && strncmp(c->name, kind, strlen(kind)) == 0, "%s is named by its kind %s",
              c->name, kind);
        json_t *strokes = json_object_get(e, "strokes");
        size_t k;
        json_t *s;
        json_array_foreach(strokes, k, s) {
            int a = (int)json_integer_value(json_array_get(s, 0));
            int b = (int)json_integer_value(json_array_get(s, 1));
            CHECK(a >= 0 && a < b && b < c->bvh.nframes, "%s stroke %d..%d inside %d frames",
                  c->name, a, b, c->bvh.nframes);
        }
        int idle = strcmp(kind, "idle") == 0;
        CHECK(idle == (json_array_size(strokes) == 0), "%s: strokes unless idle", c->name);
        if (strcmp(kind, "beat") == 0) {
            const char *h = json_string_value(json_object_get(e, "hand"));
            const char *a = json_string_value(json_object_get(e, "amplitude"));
            const char *sp = json_string_value(json_object_get(e, "speed"));
            const char *ht = json_string_value(json_object_get(e, "height"));
            beat_hands[0] += strcmp(h, "left") == 0;
            beat_hands[1] += strcmp(h, "right") == 0;
            beat_hands[2] += strcmp(h, "both") == 0;
            amps[0] += strcmp(a, "small") == 0;
            amps[1] += strcmp(a, "medium") == 0;
            amps[2] += strcmp(a, "large") == 0;
            speeds[0] += strcmp(sp, "slow") == 0;
            speeds[1] += strcmp(sp, "fast") == 0;
            heights[0] += strcmp(ht, "low") == 0;
            heights[1] += strcmp(ht, "mid") == 0;
            heights[2] += strcmp(ht, "high") == 0;
            char expect[64];
            snprintf(expect, sizeof expect, "beat_%s_%s_%s_", h, a, sp);
            CHECK(strncmp(c->name, expect, strlen(expect)) == 0, "%s named %s..", c->name, expect);
        }
    }
    for (int k = 0; k < 9; k++)
        CHECK(kind_count[k] >= 1, "at least one %s clip", kinds[k]);
    for (int k = 0; k < 3; k++)
        CHECK(beat_hands[k] >= 6 && amps[k] >= 6 && heights[k] >= 4,
              "beat variety: hands %d, amplitudes %d, heights %d", beat_hands[k], amps[k],
              heights[k]);
    CHECK(speeds[0] >= 9 && speeds[1] >= 9, "slow %d and fast %d beats", speeds[0], speeds[1]);
    json_decref(o);
}

/* ==== The library ==== */

static int read_file(const char *dir, const char *rel, char **data, size_t *len)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/%s", dir, rel);
    av_error err;
    return av_file_read_all(path, data, len, &err);
}

static int build(const av_gen_set *set, const char *dir, av_library *lib)
{
    av_error err;
    if (av_gen_build(set, dir, "default", NULL, NULL, NULL, lib, &err) != 0) {
        CHECK(0, "write and build: %s", err.msg);
        return -1;
    }
    return 0;
}

static void test_library(const av_gen_set *set, const av_gen_set *again)
{
    const char *dir = av_test_tmpdir();
    av_library lib;
    if (build(set, dir, &lib) != 0)
        return;
    double seconds = av_library_seconds(&lib);
    CHECK(seconds >= 300, "at least 5 minutes of motion (%.1f s)", seconds);
    CHECK(lib.nsegments >= 300, "several hundred segments (%d)", lib.nsegments);
    CHECK(lib.nclips == set->nclips, "every clip in the library");
    CHECK(lib.clips[0].neff == 2, "two hands as effectors");
    char expect[128];
    snprintf(expect, sizeof expect, "/src/%s.bvh", lib.clips[0].name);
    CHECK(strstr(lib.clips[0].source, expect) != NULL, "provenance: %s", lib.clips[0].source);
    double seg_s = 0;
    for (int i = 0; i < lib.nsegments; i++)
        seg_s += (lib.segments[i].last - lib.segments[i].first + 1) / 30.0;
    printf("humanoid library: %d clips, %d segments, %.1f s, mean segment %.3f s\n", lib.nclips,
           lib.nsegments, seconds, seg_s / lib.nsegments);
    av_library_free(&lib);

    /* the same seed written again: byte-identical files */
    static const char *const files[] = {"gestures.json", "library.avl", "manifest.json",
                                        "src/beat_right_small_fast_01.bvh", "clips/idle_01.bvh"};
    char *before[5];
    size_t len_before[5];
    for (int k = 0; k < 5; k++)
        CHECK(read_file(dir, files[k], &before[k], &len_before[k]) == 0, "%s written", files[k]);
    if (build(again, dir, &lib) == 0) {
        for (int k = 0; k < 5; k++) {
            char *after;
            size_t len;
            CHECK(read_file(dir, files[k], &after, &len) == 0 && len == len_before[k] &&
                  memcmp(after, before[k],
                         len) == 0, "%s byte-identical when regenerated", files[k]);
            free(after);
        }
        av_library_free(&lib);
    }
    for (int k = 0; k < 5; k++)
        free(before[k]);
}

static av_gen_set set, again;

static void setup(void)
{
    if (generate(1, AV_GEN_DEFAULT_MINUTES, &set) != 0 ||
        generate(1, AV_GEN_DEFAULT_MINUTES, &again) != 0)
        exit(av_test_end());
}

static void teardown(void)
{
    av_gen_set_free(&set);
    av_gen_set_free(&again);
}

static void five_minutes(void)
{
    CHECK(av_gen_seconds(&set) >= 300, "5 minutes generated (%.1f s)", av_gen_seconds(&set));
}

static void looks_human(void) { test_looks_human(&set); }
static void check_rejects(void) { test_check_rejects(&set); }
static void index_json(void) { test_index(&set); }
static void determinism(void) { test_determinism(&set, &again); }
static void library(void) { test_library(&set, &again); }

static void bad_options(void)
{
    av_gen_options bad = {1, -1};
    av_gen_set none;
    av_error err;
    CHECK(av_gen_generate("robot", &(av_gen_options){1, 1}, &none, &err) == -1, "unknown preset");
    CHECK_ERR(err.msg, "unknown preset 'robot'");
    CHECK(av_gen_generate("humanoid", &bad, &none, &err) == -1, "negative minutes refused");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(five_minutes), AV_CASE(looks_human),
                                         AV_CASE(check_rejects), AV_CASE(index_json),
                                         AV_CASE(determinism), AV_CASE(library),
                                         AV_CASE(bad_options)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
