/* test_library: building a library from clips the test writes, the library
 * directory's files, and the binary file's round trip and damage detection
 * (truncation, corruption, wrong kind, wrong version). */
#include "av_test.h"
#include "av_binfile.h"
#include "av_fileio.h"
#include "av_library.h"

#include <dirent.h>
#include <math.h>

static const char *SKELETON =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
    " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " JOINT Chest\n {\n  OFFSET 0 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  JOINT LeftArm\n  {\n   OFFSET 20 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "   JOINT LeftForeArm\n   {\n    OFFSET 28 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT LeftHand\n    {\n     OFFSET 25 0 0\n     CHANNELS 0\n"
    "     End Site\n     {\n      OFFSET 8 0 0\n     }\n    }\n   }\n  }\n"
    "  JOINT RightArm\n  {\n   OFFSET -20 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "   JOINT RightForeArm\n   {\n    OFFSET -28 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT RightHand\n    {\n     OFFSET -25 0 0\n     CHANNELS 0\n"
    "     End Site\n     {\n      OFFSET -8 0 0\n     }\n    }\n   }\n  }\n"
    " }\n"
    " JOINT LeftUpLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 0\n  End Site\n  {\n   OFFSET 0 -95 0\n  }\n }\n"
    "}\nMOTION\n";

/* Beats: the forearms swing for half a second, then hold for one. */
static void write_clip(const char *path, int frames, double phase)
{
    size_t cap = 256 + (size_t)frames * 200 + strlen(SKELETON);
    char *text = malloc(cap);
    size_t n = (size_t)snprintf(text, cap, "%sFrames: %d\nFrame Time: 0.0333333\n", SKELETON, frames);
    for (int f = 0; f < frames; f++) {
        double t = f / 30.0 + phase, cyc = fmod(t, 1.5);
        double swing = cyc < 0.5 ? 35 * sin(2 * M_PI * cyc / 0.5) : 0;
        n += (size_t)snprintf(text + n, cap - n,
                              "0 95 0 0 0 0 0 0 0 -70 0 0 %.4f 0 30 70 0 0 %.4f 0 -30\n",
                              swing, -swing);
    }
    av_test_write(path, text);
    free(text);
}

static int count_tmp_files(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    struct dirent *e;
    while (d && (e = readdir(d)))
        n += strstr(e->d_name, ".tmp.") != NULL;
    if (d)
        closedir(d);
    return n;
}

static void corrupt_and_expect(const char *avl, const char *copy, long offset, long new_len,
                               const char *fragment)
{
    char *data;
    size_t len;
    av_error err;
    if (av_file_read_all(avl, &data, &len, &err) != 0) {
        CHECK(0, "read: %s", err.msg);
        return;
    }
    if (offset >= 0 && (size_t)offset < len)
        data[offset] ^= 0x5A;
    size_t out_len = new_len >= 0 ? (size_t)new_len : len;
    av_file_write_atomic(copy, data, out_len, &err);
    free(data);
    av_library lib;
    CHECK(av_library_load(&lib, copy, &err) == -1, "damaged file (%s) must not load", fragment);
    CHECK_ERR(err.msg, copy);
    CHECK_ERR(err.msg, fragment);
}

static void test_build_save_load(void)
{
    const char *dir = av_test_tmpdir();
    char clips[4200], sub[4300], a[4400], b[4400], out[4200], avl[4400], bad[4400];
    snprintf(clips, sizeof clips, "%s/in", dir);
    snprintf(sub, sizeof sub, "%s/more", clips);
    av_error err;
    av_mkdir_p(sub, &err);
    snprintf(a, sizeof a, "%s/talk.bvh", clips);
    snprintf(b, sizeof b, "%s/talk.bvh", sub); /* same stem: must get a unique name */
    write_clip(a, 300, 0);
    write_clip(b, 200, 0.7);
    const char *inputs[] = {clips};
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    opt.name = "testlib";
    av_library lib;
    int rc = av_library_build(inputs, 1, &opt, NULL, NULL, &lib, &err);
    CHECK(rc == 0, "build: %s", err.msg);
    if (rc)
        return;
    CHECK(lib.nclips == 2, "two clips found recursively");
    CHECK(strcmp(lib.clips[0].name, "talk") == 0 && strcmp(lib.clips[1].name, "talk-2") == 0,
          "unique clip names: %s, %s", lib.clips[0].name, lib.clips[1].name);
    /* 10 s of 1.5 s beat cycles: about two phases per cycle. */
    double secs = av_library_seconds(&lib);
    CHECK(lib.nsegments >= secs / 1.5 && lib.nsegments <= 4 * secs / 1.5,
          "%d segments for %.1f s of beats", lib.nsegments, secs);
    for (int i = 0; i < lib.nsegments; i++) {
        const av_lib_segment *g = &lib.segments[i];
        const av_clip *c = &lib.clips[g->clip];
        CHECK(i == c->first_segment || g->prev == i - 1, "prev link of %d", i);
        CHECK(i == c->first_segment + c->nsegments - 1 || g->next == i + 1, "next link of %d", i);
        CHECK(g->next < 0 || lib.segments[g->next].first == g->last + 1, "contiguous after %d", i);
    }
    snprintf(out, sizeof out, "%s/lib", dir);
    rc = av_library_save(&lib, out, &err);
    CHECK(rc == 0, "save: %s", err.msg);
    char clipcopy[4400], manifest[4400];
    snprintf(clipcopy, sizeof clipcopy, "%s/clips/talk-2.bvh", out);
    snprintf(manifest, sizeof manifest, "%s/manifest.json", out);
    struct stat st;
    CHECK(stat(clipcopy, &st) == 0, "clip copied to %s", clipcopy);
    CHECK(stat(manifest, &st) == 0 && st.st_size > 100, "manifest written");
    CHECK(count_tmp_files(out) == 0, "no temp files left behind");

    av_library back;
    rc = av_library_load(&back, out, &err);
    CHECK(rc == 0, "load: %s", err.msg);
    if (rc == 0) {
        CHECK(back.nclips == lib.nclips && back.nsegments == lib.nsegments, "same sizes");
        CHECK(strcmp(back.name, "testlib") == 0, "name kept");
        int same = 1;
        for (int i = 0; i < lib.nsegments; i++)
            for (int p = 0; p < AV_NPARAMS; p++)
                same &= back.segments[i].param[p] == lib.segments[i].param[p];
        CHECK(same, "parameters identical after reload");
        CHECK(back.clips[1].pose[5] == lib.clips[1].pose[5], "poses kept");
        CHECK(memcmp(&back.norm, &lib.norm, sizeof lib.norm) == 0, "normalisation kept");
        av_library_free(&back);
    }

    /* Damage: each gives its own clear error. */
    snprintf(avl, sizeof avl, "%s/library.avl", out);
    snprintf(bad, sizeof bad, "%s/bad.avl", dir);
    stat(avl, &st);
    corrupt_and_expect(avl, bad, -1, st.st_size - 10, "truncated");
    corrupt_and_expect(avl, bad, -1, 5, "not a motion library file");
    corrupt_and_expect(avl, bad, st.st_size - 3, -1, "checksum mismatch");
    corrupt_and_expect(avl, bad, 12, -1, "version");
    corrupt_and_expect(avl, bad, 8, -1, "kind");
    corrupt_and_expect(avl, bad, 0, -1, "bad magic");
    /* the sections' checksum is the standard CRC-32 (its check value), so files
     * written before zlib computed it still load (configs/default/model.avm) */
    CHECK(av_crc32("123456789", 9) == 0xCBF43926u, "CRC-32 check value: %08x",
          av_crc32("123456789", 9));
    av_library_free(&lib);
}

static void test_errors(void)
{
    const char *dir = av_test_tmpdir();
    char bad[4200];
    snprintf(bad, sizeof bad, "%s/broken.bvh", dir);
    av_test_write(bad, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 0\n}\nMOTION\nFrames: x\n");
    const char *inputs[] = {bad};
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    av_library lib;
    av_error err;
    CHECK(av_library_build(inputs, 1, &opt, NULL, NULL, &lib, &err) == -1, "bad clip fails");
    CHECK_ERR(err.msg, "broken.bvh:8: expected a frame count");
    snprintf(bad, sizeof bad, "%s/sub", dir);
    av_mkdir_p(bad, &err);
    const char *none[] = {bad};
    CHECK(av_library_build(none, 1, &opt, NULL, NULL, &lib, &err) == -1, "no clips fails");
    CHECK_ERR(err.msg, "no motion files");
    CHECK(av_library_load(&lib, "/nonexistent/lib", &err) == -1, "missing library fails");
    CHECK_ERR(err.msg, "/nonexistent/lib");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_build_save_load), AV_CASE(test_errors)};
    return AV_TEST_RUN(argc, argv, cases);
}
