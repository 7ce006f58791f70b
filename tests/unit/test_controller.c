/* test_controller: the controller file: build, save, load, the same decisions
 * after reloading, and the refusals (library normalised unlike the model,
 * stale model or library hash, truncated or corrupted file). */
#include "av_test.h"
#include "av_controller.h"
#include "av_fileio.h"

#include <math.h>

static unsigned long rng = 99;
static double urand(void)
{
    rng = rng * 6364136223846793005UL + 1442695040888963407UL;
    return (rng >> 11) * (1.0 / 9007199254740992.0);
}

/* A library of beat clips the test writes and builds. */
static int make_library(const char *dir, av_library *lib)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/clip.bvh", dir);
    FILE *f = fopen(path, "w");
    fprintf(f, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition "
               "Zposition Zrotation Xrotation Yrotation\n"
               " JOINT LeftArm\n {\n  OFFSET 20 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
               "  JOINT LeftHand\n  {\n   OFFSET 50 0 0\n   CHANNELS 0\n"
               "   End Site\n   {\n    OFFSET 5 0 0\n   }\n  }\n }\n"
               " JOINT RightArm\n {\n  OFFSET -20 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
               "  JOINT RightHand\n  {\n   OFFSET -50 0 0\n   CHANNELS 0\n"
               "   End Site\n   {\n    OFFSET -5 0 0\n   }\n  }\n }\n"
               " JOINT Leg\n {\n  OFFSET 0 -90 0\n  CHANNELS 0\n  End Site\n  {\n   OFFSET 0 -10 0\n  }\n }\n"
               "}\nMOTION\nFrames: 600\nFrame Time: 0.0333333\n");
    for (int i = 0; i < 600; i++) {
        int cyc = 20 + (i / 97) % 4 * 9, ph = i % cyc;
        double a = ph < cyc / 2 ? (20 + i % 7 * 5) * sin(M_PI * ph / (cyc / 2)) : 0;
        fprintf(f, "0 100 0 0 0 0 %g 0 0 %g 0 %g\n", -60 + a, 60 - a * 0.5, a * 0.3);
    }
    fclose(f);
    const char *in[] = {path};
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    opt.name = "beats";
    av_error err;
    char out[4200];
    snprintf(out, sizeof out, "%s/lib", dir);
    if (av_library_build(in, 1, &opt, NULL, NULL, lib, &err) != 0 ||
        av_library_save(lib, out, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        return -1;
    }
    return 0;
}

static void controller_build_save_load(void)
{
    const char *dir = strdup(av_test_tmpdir());
    av_library lib;
    if (make_library(dir, &lib) != 0)
        return;
    enum { K = 4 };
    double mu[K * 6], cov[K * 36] = {0}, T[K * K];
    for (int i = 0; i < K; i++) {
        for (int r = 0; r < 6; r++) {
            mu[i * 6 + r] = 2 * urand() - 1;
            cov[i * 36 + r * 7] = 0.5;
        }
        for (int j = 0; j < K; j++)
            T[i * K + j] = i == j ? 0.7 : 0.1;
    }
    av_states st = {K, 6, mu, cov, T};
    char libdir[4200], libfile[4300], model[4200], ctlpath[4200], bad[4200];
    snprintf(libdir, sizeof libdir, "%s/lib", dir);
    snprintf(libfile, sizeof libfile, "%s/library.avl", libdir);
    snprintf(model, sizeof model, "%s/model.bin", dir);
    snprintf(ctlpath, sizeof ctlpath, "%s/ctl.avc", dir);
    snprintf(bad, sizeof bad, "%s/bad.avc", dir);
    av_test_write(model, "stands in for a model file: only its hash is used here");
    char lh[AV_HASH_HEX], mh[AV_HASH_HEX];
    av_error err;
    av_sha256_file(libfile, lh, &err);
    av_sha256_file(model, mh, &err);

    /* Any library works with any model: the controller normalises the raw
     * parameters with the model's W, B itself, exactly as a library built
     * with that normalisation would hold them. */
    av_norm other = lib.norm;
    other.W[2] *= 1.5;
    other.B[4] += 0.25;
    av_controller ctl, ref;
    CHECK(av_controller_build(&ctl, &lib, libdir, lh, &other, &st, mh, NULL, NULL, NULL, NULL,
                              &err) == 0, "another model's normalisation: %s", err.msg);
    av_library renorm = lib;
    renorm.segments = malloc((size_t)lib.nsegments * sizeof *renorm.segments);
    memcpy(renorm.segments, lib.segments, (size_t)lib.nsegments * sizeof *renorm.segments);
    for (int a = 0; a < lib.nsegments; a++)
        av_norm_apply(&other, lib.segments[a].raw, renorm.segments[a].param);
    CHECK(av_controller_build(&ref, &renorm, libdir, lh, NULL, &st, mh, NULL, NULL, NULL, NULL,
                              &err) == 0, "the library's own parameters: %s", err.msg);
    CHECK(ctl.N == ref.N && memcmp(ctl.delta, ref.delta, sizeof *ctl.delta * (size_t)ctl.N * K) == 0,
          "the delta vectors are those of the library normalised with the model's W, B");
    av_controller plain;
    CHECK(av_controller_build(&plain, &lib, libdir, lh, &lib.norm, &st, mh, NULL, NULL, NULL, NULL,
                              &err) == 0, "%s", err.msg);
    CHECK(memcmp(plain.delta, ctl.delta, sizeof *ctl.delta * (size_t)ctl.N * K) != 0,
          "another W, B gives other delta vectors");
    av_controller_free(&plain);
    av_controller_free(&ref);
    av_controller_free(&ctl);
    free(renorm.segments);

    int rc = av_controller_build(&ctl, &lib, libdir, lh, &lib.norm, &st, mh, NULL, NULL, NULL,
                                 NULL, &err);
    CHECK(rc == 0, "build: %s", err.msg);
    if (rc)
        return;
    CHECK(av_controller_save(&ctl, ctlpath, &err) == 0, "save: %s", err.msg);
    av_controller back;
    rc = av_controller_load(&back, ctlpath, &err);
    CHECK(rc == 0, "load: %s", err.msg);
    if (rc == 0) {
        CHECK(back.N == ctl.N && back.K == K && strcmp(back.model_hash, mh) == 0 &&
                  strcmp(back.library_name, "beats") == 0, "metadata kept");
        int same = 1;
        for (int trial = 0; trial < 500; trial++) {
            int a = (int)(urand() * ctl.N), k = (int)(urand() * ctl.policy.nend[a]);
            double al[K], z = 0;
            for (int i = 0; i < K; i++)
                z += al[i] = urand();
            for (int i = 0; i < K; i++)
                al[i] /= z;
            av_decision x = av_policy_decide(&ctl.policy, a, k, al);
            av_decision y = av_policy_decide(&back.policy, a, k, al);
            same &= x.segment == y.segment && x.continues == y.continues && x.value == y.value;
        }
        CHECK(same, "decisions identical after reload");
        CHECK(av_controller_check_model(&back, model, &err) == 0, "right model accepted: %s",
              err.msg);
        CHECK(av_controller_check_library(&back, libdir, &err) == 0, "right library accepted: %s",
              err.msg);
        av_test_write(model, "a retrained model");
        CHECK(av_controller_check_model(&back, model, &err) == -1, "stale model hash refused");
        CHECK_ERR(err.msg, "not the one the controller was built for");
        av_controller_free(&back);
    }
    /* Damage. */
    char *data;
    size_t len;
    av_file_read_all(ctlpath, &data, &len, &err);
    av_file_write_atomic(bad, data, len - 7, &err);
    CHECK(av_controller_load(&back, bad, &err) == -1, "truncated controller refused");
    CHECK_ERR(err.msg, "truncated");
    data[len / 2] ^= 0x40;
    av_file_write_atomic(bad, data, len, &err);
    CHECK(av_controller_load(&back, bad, &err) == -1, "corrupted controller refused");
    CHECK_ERR(err.msg, "checksum mismatch");
    CHECK(av_controller_load(&back, libfile, &err) == -1, "a library is not a controller");
    CHECK_ERR(err.msg, "not a controller file");
    free(data);
    av_controller_free(&ctl);
    av_library_free(&lib);
    free((void *)dir);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(controller_build_save_load)};
    return AV_TEST_RUN(argc, argv, cases);
}
