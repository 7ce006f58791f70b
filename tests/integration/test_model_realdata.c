/* test_model_realdata: `avatar model` on the real BEAT2 take (63 s), with the
 * default settings, as the default model is built.
 *
 * What must hold, and is asserted:
 *   - training is deterministic: the same command twice gives the same bytes
 *     (with --reproducible, which leaves the wall-clock time out);
 *   - the recorded sources carry the files' real SHA-256 (sha256sum);
 *   - eval is reproducible (two runs, equal JSON) and every figure finite,
 *     5 windows each, over the last quarter of the grid;
 *   - the hidden states carry structure: the CRF's held-out log-likelihood
 *     beats a one-state model's (a single Gaussian) by a clear margin;
 *   - the committed configs/default/model.avm is what the documented command
 *     builds (ZEGGS 001 and 003 and BEAT2): its evaluation equals a fresh
 *     training's (to 1e-9; byte equality is printed, not asserted, as it may
 *     differ across compilers), and on its held-out quarters the CRF beats
 *     the remapped HMM at every window and the prosody-blind CRF by 0.1.
 * What the data does not settle, and is only printed: CRF vs remapped HMM
 * and CRF vs prosody-blind, per window (the Fig. 4 table). */
#include "av_test.h"
#include "cli_run.h"

#include <jansson.h>
#include <math.h>

static char cmd[65536], out[1 << 16];

static json_t *run_json(const char *what)
{
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "%s: exit %d: %s", what, rc, out);
    json_error_t je;
    json_t *o = rc == 0 ? json_loads(out, 0, &je) : NULL;
    CHECK(o != NULL, "%s: JSON: %s", what, out);
    return o;
}

static double online(json_t *ev)
{
    return json_real_value(json_object_get(ev, "online"));
}

static void check_eval(json_t *ev)
{
    const char *lists[] = {"crf", "hmm"};
    for (int k = 0; k < 2; k++) {
        json_t *a = json_object_get(ev, lists[k]);
        CHECK(json_array_size(a) == 5, "%s has 5 windows", lists[k]);
        for (size_t w = 0; w < json_array_size(a); w++)
            CHECK(isfinite(json_real_value(json_array_get(a, w))), "%s[%zu] finite", lists[k],
                  w);
    }
    CHECK(isfinite(json_real_value(json_object_get(ev, "blind"))), "blind finite");
    CHECK(isfinite(online(ev)), "online finite");
    long steps = (long)json_integer_value(json_object_get(ev, "steps"));
    CHECK(steps > 230 && steps < 245, "the last quarter of ~63 s at 15 steps/s: %ld", steps);
    printf("Fig. 4 on the BEAT2 take (%ld held-out steps): W, CRF, remapped HMM\n", steps);
    for (int w = 0; w < 5; w++)
        printf("  %d %9.4f %9.4f\n", w + 1,
               json_real_value(json_array_get(json_object_get(ev, "crf"), w)),
               json_real_value(json_array_get(json_object_get(ev, "hmm"), w)));
    printf("  prosody-blind %.4f, online %.4f\n",
           json_real_value(json_object_get(ev, "blind")), online(ev));
}

static void check_sources(json_t *info, const char *bvh, const char *wav)
{
    json_t *src = json_object_get(info, "sources");
    CHECK(json_array_size(src) == 2, "two sources");
    const char *files[2] = {bvh, wav};
    for (size_t i = 0; i < 2 && i < json_array_size(src); i++) {
        char c2[8192], o2[256];
        snprintf(c2, sizeof c2, "sha256sum '%s'", files[i]);
        CHECK(av_test_run(c2, o2, sizeof o2) == 0, "sha256sum %s", files[i]);
        const char *h = json_string_value(json_object_get(json_array_get(src, i), "sha256"));
        CHECK(h && strncmp(o2, h, 64) == 0, "source %zu hash %s = sha256sum %.64s", i,
              h ? h : "(none)", o2);
    }
}

/* The committed default model against a fresh build by its documented
 * command (run from the source root, so the recorded paths are the same). */
/* The default model's pairs, as configs/default/PROVENANCE.md trains it (paths
 * relative to the source root, as stored in the model). */
#define DEFAULT_PAIRS                                                                 \
    "--pair ../shared/data/cospeech/zeggs/001_Neutral_0_x_1_0.npy "                 \
    "../shared/data/cospeech/zeggs/001_Neutral_0_x_1_0.wav "                        \
    "--pair ../shared/data/cospeech/zeggs/003_Neutral_2_x_1_0.npy "                 \
    "../shared/data/cospeech/zeggs/003_Neutral_2_x_1_0.wav "                        \
    "--pair ../shared/data/cospeech/beat2_scott_0_1_1.bvh "                         \
    "../shared/data/cospeech/beat2_scott_0_1_1.wav "                                \
    "--motion ../shared/data/cospeech/zeggs/motion_only/002_Neutral_1_x_1_0.npy "   \
    "--motion ../shared/data/cospeech/zeggs/motion_only/002_Neutral_1_mirror_x_1_0.npy " \
    "--motion ../shared/data/cospeech/zeggs/motion_only/004_Neutral_3_mirror_x_1_0.npy"

static void check_default_model(const char *bin, const char *dir)
{
    const char *root = getenv("AVATAR_SOURCE_ROOT");
    char def[4200], o2[256];
    if (!root) {
        printf("AVATAR_SOURCE_ROOT unset: default model not checked\n");
        return;
    }
    av_test_data("cospeech/zeggs/001_Neutral_0_x_1_0.npy");
    snprintf(def, sizeof def, "%s/configs/default/model.avm", root);
    snprintf(cmd, sizeof cmd, "cd %s && %s model train --reproducible -o %s/fresh.avm "
             DEFAULT_PAIRS " 2>&1", root, bin, dir);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "the PROVENANCE.md command: exit %d: %s", rc, out);
    snprintf(cmd, sizeof cmd, "cd %s && %s model eval --json %s " DEFAULT_PAIRS, root, bin, def);
    json_t *ev = run_json("eval of configs/default/model.avm");
    snprintf(cmd, sizeof cmd, "cd %s && %s model eval --json %s/fresh.avm " DEFAULT_PAIRS, root,
             bin, dir);
    json_t *fresh_eval = run_json("eval of a fresh default model");
    if (ev && fresh_eval) {
        const char *lists[] = {"crf", "hmm"};
        double worst = fabs(online(ev) - online(fresh_eval));
        for (int k = 0; k < 2; k++)
            for (int w = 0; w < 5; w++) {
                double a = json_real_value(json_array_get(json_object_get(ev, lists[k]), w));
                double b = json_real_value(
                    json_array_get(json_object_get(fresh_eval, lists[k]), w));
                worst = fabs(a - b) > worst ? fabs(a - b) : worst;
            }
        CHECK(worst < 1e-9, "configs/default/model.avm is what the command in "
              "configs/default/PROVENANCE.md builds (figures differ by %g): rebuild it", worst);
        /* On the ZEGGS takes prosody tells about the kinematics: the CRF is
         * ahead of the remapped HMM at every window and of the blind CRF. */
        for (int w = 0; w < 5; w++) {
            double c = json_real_value(json_array_get(json_object_get(ev, "crf"), w));
            double h = json_real_value(json_array_get(json_object_get(ev, "hmm"), w));
            CHECK(c > h, "default model, W = %d: CRF %.3f ahead of the remapped HMM %.3f", w + 1,
                  c, h);
        }
        double blind = json_real_value(json_object_get(ev, "blind"));
        CHECK(online(ev) > blind + 0.1, "default model: prosody helps: CRF %.3f vs blind %.3f",
              online(ev), blind);
    }
    json_decref(ev);
    json_decref(fresh_eval);
    snprintf(cmd, sizeof cmd, "cmp -s %s %s/fresh.avm && echo same bytes || echo bytes differ",
             def, dir);
    av_test_run(cmd, o2, sizeof o2);
    printf("default model rebuilt from the source root: %s", o2);
}

static void train_on_real_data(void)
{
    char bvh[4096], wav[4096];
    snprintf(bvh, sizeof bvh, "%s", av_test_data("cospeech/beat2_scott_0_1_1.bvh"));
    snprintf(wav, sizeof wav, "%s", av_test_data("cospeech/beat2_scott_0_1_1.wav"));
    const char *bin = cli_bin(), *dir = av_test_tmpdir();

    for (int k = 0; k < 2; k++) {
        snprintf(cmd, sizeof cmd, "%s model train --reproducible -o %s/m%d.avm --pair %s %s "
                 "2>&1", bin, dir, k, bvh, wav);
        int rc = av_test_run(cmd, out, sizeof out);
        CHECK(rc == 0, "train %d: exit %d: %s", k, rc, out);
    }
    snprintf(cmd, sizeof cmd, "cmp %s/m0.avm %s/m1.avm 2>&1", dir, dir);
    CHECK(av_test_run(cmd, out, sizeof out) == 0, "the same command gives the same bytes: %s", out);

    snprintf(cmd, sizeof cmd, "%s model info --json %s/m0.avm", bin, dir);
    json_t *info = run_json("info");
    if (info) {
        check_sources(info, bvh, wav);
        CHECK(json_is_null(json_object_get(json_object_get(info, "training"), "seconds")),
              "--reproducible records no training time");
    }
    json_decref(info);

    snprintf(cmd, sizeof cmd, "%s model eval --json %s/m0.avm --pair %s %s", bin, dir, bvh,
             wav);
    json_t *ev = run_json("eval"), *ev2 = run_json("eval again");
    CHECK(ev && ev2 && json_equal(ev, ev2), "eval is reproducible");
    if (ev)
        check_eval(ev);

    /* One state: the held-out log-likelihood of a single Gaussian. */
    snprintf(cmd, sizeof cmd, "%s model train --states 1 -o %s/k1.avm --pair %s %s 2>/dev/null && "
             "%s model eval --json %s/k1.avm", bin, dir, bvh, wav, bin, dir);
    json_t *k1 = run_json("one-state model");
    if (ev && k1)
        CHECK(online(ev) > online(k1) + 0.5, "the states explain held-out kinematics better "
              "than one Gaussian: %.3f vs %.3f per step", online(ev), online(k1));
    json_decref(k1);

    check_default_model(bin, dir);
    json_decref(ev);
    json_decref(ev2);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(train_on_real_data)};
    return AV_TEST_RUN(argc, argv, cases);
}
