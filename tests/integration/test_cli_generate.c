/* test_cli_generate: `avatar library generate`, `library compare` and
 * `avatar render` as a user runs them: the same seed twice into the same
 * directory gives byte-identical files, the library loads (`library info`),
 * the tentacles preset builds on its eight tips, compare prints every
 * parameter, render writes a PNG, and bad usage exits 2 with a message. */
#include "av_test.h"

#include <jansson.h>

static char bin[4096];

static void generate_presets(void)
{
    const char *b = getenv("AVATAR_BIN");
    snprintf(bin, sizeof bin, "%s/avatar", b ? b : "build/server");
    const char *dir = av_test_tmpdir();
    char cmd[65536], out[65536], lib[4200], copy[4200], tent[4200], png[4200];
    snprintf(lib, sizeof lib, "%s/default", dir);
    snprintf(copy, sizeof copy, "%s/first", dir);
    snprintf(tent, sizeof tent, "%s/tentacles", dir);
    snprintf(png, sizeof png, "%s/wave.png", dir);

    snprintf(cmd, sizeof cmd, "%s library generate --help 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "--preset"), "generate --help");
    snprintf(cmd, sizeof cmd, "%s library generate -o %s 2>&1", bin, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 2 && strstr(out, "--preset"),
          "missing --preset: %s", out);
    snprintf(cmd, sizeof cmd, "%s library generate --preset robot -o %s 2>&1", bin, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 2 && strstr(out, "unknown preset"),
          "bad preset: %s", out);
    snprintf(cmd, sizeof cmd, "%s library generate --preset humanoid --seed x -o %s 2>&1", bin,
             lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 2, "bad seed: %s", out);

    snprintf(cmd, sizeof cmd, "%s library generate --preset humanoid --seed 3 -o %s 2>&1 && "
             "cp -r %s %s && %s library generate --preset humanoid --seed 3 -o %s 2>&1 && "
             "diff -r %s %s 2>&1 && echo IDENTICAL", bin, lib, lib, copy, bin, lib, lib, copy);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0 && strstr(out, "IDENTICAL"), "same seed, same bytes (exit %d): %s", rc, out);
    CHECK(strstr(out, "segments"), "generate reports segments: %s", out);

    snprintf(cmd, sizeof cmd, "%s library info --json %s", bin, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 0, "info on the generated library");
    json_error_t je;
    json_t *o = json_loads(out, 0, &je);
    CHECK(o && json_integer_value(json_object_get(o, "segments")) >= 300 &&
          json_real_value(json_object_get(o, "seconds")) >= 300, "several hundred segments, 5 min");
    json_decref(o);
    snprintf(cmd, sizeof cmd, "test -f %s/gestures.json && ls %s/src | grep -c bvh", lib, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && atoi(out) >= 40,
          "gestures.json and clips in src/");

    snprintf(cmd, sizeof cmd, "%s library compare %s %s", bin, lib, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "curvature") && strstr(out, "1.00"),
          "compare against itself: full coverage: %s", out);

    snprintf(cmd, sizeof cmd, "%s library generate --preset tentacles --minutes 0 -o %s 2>&1 && "
             "%s library info --json %s", bin, tent, bin, tent);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "\"segments\""), "tentacles: %s",
          out);

    snprintf(cmd, sizeof cmd, "%s render -o %s --frames 0:60:20 %s/src/wave_right_01.bvh 2>&1 && "
             "head -c 8 %s | od -An -c", bin, png, lib, png);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "P   N   G"),
          "render writes a PNG: %s", out);
    snprintf(cmd, sizeof cmd, "%s render -o %s --frame 99999 %s/src/wave_right_01.bvh 2>&1", bin,
             png, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, "is not in 0.."),
          "frame past the end: %s", out);
    snprintf(cmd, sizeof cmd, "%s render --frame 1 --frames 0:3 -o %s x.bvh 2>&1", bin, png);
    CHECK(av_test_run(cmd, out, sizeof out) == 2, "--frame and --frames together: %s", out);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(generate_presets)};
    return AV_TEST_RUN(argc, argv, cases);
}
