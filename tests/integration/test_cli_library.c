/* test_cli_library: the `avatar` tool as a user runs it: --help everywhere,
 * `library build` on clips the test writes, `library info --json` keys, and
 * the exit codes and messages of bad usage and bad files. */
#include "av_test.h"
#include "cli_run.h"

#include <jansson.h>
#include <math.h>

static void write_clip(const char *path)
{
    FILE *f = fopen(path, "w");
    cli_bvh_header(f, 240, 1.0 / 30);
    /* A 0.5 s beat of both arms every 1.33 s, still in between. */
    for (int i = 0; i < 240; i++) {
        double a = (i % 40) < 15 ? 30.0 * sin(M_PI * (i % 40) / 15.0) : 0;
        fprintf(f, "0 100 0 0 0 0 %g 0 0 %g 0 0\n", -60 + a, 60 - a);
    }
    fclose(f);
}

int main(void)
{
    const char *bin = cli_bin();
    const char *dir = av_test_tmpdir();
    char cmd[16384], out[65536], clip[4200], lib[4200];

    snprintf(cmd, sizeof cmd, "%s --help 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "library"), "avatar --help lists library");
    snprintf(cmd, sizeof cmd, "%s library build --help 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "--hands"), "build --help documents --hands");
    snprintf(cmd, sizeof cmd, "%s library info --help 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "--json"), "info --help");
    snprintf(cmd, sizeof cmd, "%s frobnicate 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 2 && strstr(out, "unknown command 'frobnicate'"),
          "unknown command: exit 2 and a message, got: %s", out);
    snprintf(cmd, sizeof cmd, "%s library build x.bvh 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 2 && strstr(out, "-o DIR is required"), "missing -o");

    snprintf(clip, sizeof clip, "%s/wave.bvh", dir);
    snprintf(lib, sizeof lib, "%s/lib", dir);
    write_clip(clip);
    snprintf(cmd, sizeof cmd, "%s library build -o %s %s 2>&1", bin, lib, clip);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "library build exit %d: %s", rc, out);
    snprintf(cmd, sizeof cmd, "%s library info --json %s", bin, lib);
    rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "library info exit %d", rc);
    json_error_t jerr;
    json_t *o = json_loads(out, 0, &jerr);
    CHECK(o != NULL, "info --json is JSON: %s", jerr.text);
    if (o) {
        const char *keys[] = {"clips", "segments", "frames", "seconds", "mean_segment_seconds",
                              "params_mean", "params_std"};
        for (int i = 0; i < 7; i++)
            CHECK(json_object_get(o, keys[i]) != NULL, "key %s present", keys[i]);
        CHECK(json_integer_value(json_object_get(o, "clips")) == 1, "one clip");
        CHECK(json_integer_value(json_object_get(o, "frames")) == 240, "240 frames");
        CHECK(json_integer_value(json_object_get(o, "segments")) >= 6, "beats segmented: %lld",
              json_integer_value(json_object_get(o, "segments")));
        json_t *m = json_object_get(o, "params_mean");
        const char *names[] = {"temporal_extent", "spatial_extent", "velocity", "acceleration",
                               "curvature", "height"};
        for (int i = 0; i < 6; i++)
            CHECK(json_is_number(json_object_get(m, names[i])), "params_mean.%s", names[i]);
        json_decref(o);
    }
    /* Explicit hands, and a wrong one. */
    snprintf(cmd, sizeof cmd, "%s library build -o %s/lib2 --hands L_Wrist,R_Wrist --units cm %s 2>&1",
             bin, dir, clip);
    CHECK(av_test_run(cmd, out, sizeof out) == 0, "explicit --hands: %s", out);
    snprintf(cmd, sizeof cmd, "%s library build -o %s/lib3 --hands L_Wrist,Tail %s 2>&1", bin,
             dir, clip);
    CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, "no joint named 'Tail'"),
          "bad --hands: exit 1 with the joint named: %s", out);
    /* A damaged library file fails info with exit 1 and the file named. */
    snprintf(cmd, sizeof cmd, "truncate -s 100 %s/library.avl && %s library info %s 2>&1", lib,
             bin, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, "library.avl") && strstr(out, "truncated"),
          "truncated library: %s", out);
    return av_test_end();
}
