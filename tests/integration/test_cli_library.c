/* test_cli_library: the `avatar` tool as a user runs it: --help everywhere,
 * `library build` on clips the test writes, `library info --json` keys, the
 * exit codes and messages of bad usage and bad files; two builds of the same
 * input in different places are the same bytes (sources recorded relative to
 * the library, "fps": 30 exactly), `controller build` takes a library
 * normalised with its own W, B under any model, and the long commands
 * (library build of a directory, controller build, synth) show progress on a
 * terminal (script(1) gives them one) and print none when piped. */
#include "av_test.h"
#include "cli_run.h"
#include "speech_fixture.h"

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

/* Every group's --help lists each of its sub-commands, and each documents itself. */
static void group_help(const char *bin)
{
    static const char *groups[][5] = {{"library", "build", "info", "generate", "compare"},
                                      {"model", "train", "eval", "info", NULL},
                                      {"controller", "build", "tones", "info", NULL}};
    char cmd[8192], out[16384], line[64];
    for (int g = 0; g < 3; g++) {
        snprintf(cmd, sizeof cmd, "%s %s --help 2>&1", bin, groups[g][0]);
        CHECK(av_test_run(cmd, out, sizeof out) == 0, "%s --help exit 0", groups[g][0]);
        for (int i = 1; i < 5 && groups[g][i]; i++) {
            snprintf(line, sizeof line, "\n  %s ", groups[g][i]);
            CHECK(strstr(out, line) != NULL, "avatar %s --help lists %s: %s", groups[g][0],
                  groups[g][i], out);
            snprintf(cmd, sizeof cmd, "%s %s %s --help 2>&1", bin, groups[g][0], groups[g][i]);
            char sub[16384];
            av_test_run(cmd, sub, sizeof sub);
            CHECK(strstr(sub, "usage: avatar") != NULL, "avatar %s %s --help: %s", groups[g][0],
                  groups[g][i], sub);
        }
    }
}

static int same_file(const char *a, const char *b)
{
    char cmd[9000], out[256];
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", a, b);
    return av_test_run(cmd, out, sizeof out) == 0;
}

/* The same clip at DIR/in/wave.bvh under two trees of different depth, built
 * from inside each (relative paths) and from outside (absolute ones). */
static void same_bytes_anywhere(const char *bin, const char *dir, const char *clip)
{
    char cmd[65536], out[8192], a[4200], b[4200], pa[4400], pb[4400];
    snprintf(a, sizeof a, "%s/here", dir);
    snprintf(b, sizeof b, "%s/some/where/else", dir);
    snprintf(cmd, sizeof cmd, "mkdir -p %s/in %s/in && cp %s %s/in/ && cp %s %s/in/ && "
             "cd %s && %s library build -o lib in/wave.bvh 2>&1 && "
             "%s library build -o %s/lib %s/in/wave.bvh 2>&1",
             a, b, clip, a, clip, b, a, bin, bin, b, b);
    CHECK(av_test_run(cmd, out, sizeof out) == 0, "two builds: %s", out);
    const char *files[] = {"library.avl", "manifest.json", "clips/wave.bvh"};
    for (int i = 0; i < 3; i++) {
        snprintf(pa, sizeof pa, "%s/lib/%s", a, files[i]);
        snprintf(pb, sizeof pb, "%s/lib/%s", b, files[i]);
        CHECK(same_file(pa, pb), "%s is the same bytes in %s and %s", files[i], a, b);
    }
    snprintf(cmd, sizeof cmd, "grep -c '\"fps\":30,' %s/lib/manifest.json", a);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && atoi(out) == 1,
          "manifest.json says \"fps\":30 (frame time 0.0333333)");
    snprintf(cmd, sizeof cmd, "grep -c '%s' %s/lib/library.avl", dir, a);
    av_test_run(cmd, out, sizeof out);
    CHECK(atoi(out) == 0, "library.avl names no absolute path of its build");
    /* a library normalised with its own W, B, under the default model */
    snprintf(cmd, sizeof cmd, "%s controller build -o %s/c.avc --model %s --library %s/lib "
             "--gestures none 2>&1", bin, a, getenv("AVATAR_FIXTURE_MODEL"), a);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "controller build on a library with its own normalisation: exit %d: %s", rc,
          out);
}

/* Runs cmd on a terminal (script -q) or through a pipe; the output in out. */
static void run_tty(const char *cmd, int tty, char *out, size_t cap)
{
    char full[17000];
    if (tty)
        snprintf(full, sizeof full, "script -qec \"%s\" /dev/null 2>&1", cmd);
    else
        snprintf(full, sizeof full, "%s 2>&1 | cat", cmd);
    av_test_run(full, out, cap);
}

static void progress_only_on_tty(const char *bin, const char *dir)
{
    char lib[4300], cmd[16000], out[1 << 16];
    snprintf(lib, sizeof lib, "%s/here", dir);
    const char *wav = speech_wav();
    struct { const char *what, *fmt, *says; } cmds[] = {
        {"library build of a directory", "%s library build -o %s/lib4 %s/in", "reading clips 1/1"},
        {"controller build", "%s controller build -o %s/c2.avc --model %s --library %s/lib "
                             "--gestures none", "value iteration: sweep"},
        {"synth", "%s synth --controller %s/c.avc --model %s -o %s/s.bvh %s", "synth 2/4"},
    };
    const char *model = getenv("AVATAR_FIXTURE_MODEL");
    for (int i = 0; i < 3; i++) {
        if (i == 0)
            snprintf(cmd, sizeof cmd, cmds[i].fmt, bin, lib, lib);
        else if (i == 1)
            snprintf(cmd, sizeof cmd, cmds[i].fmt, bin, lib, model, lib);
        else
            snprintf(cmd, sizeof cmd, cmds[i].fmt, bin, lib, model, lib, wav);
        for (int tty = 1; tty >= 0; tty--) {
            run_tty(cmd, tty, out, sizeof out);
            CHECK((strstr(out, cmds[i].says) != NULL) == tty, "%s %s: %s", cmds[i].what,
                  tty ? "on a terminal shows its progress" : "piped shows none", out);
            if (!tty)
                CHECK(strchr(out, '\r') == NULL, "%s piped: no carriage return", cmds[i].what);
        }
    }
}

static const char *bin, *dir;
static char clip[4200], lib[4200];

/* The tool, a clip and the library built from it, for every case. */
static void setup(void)
{
    bin = cli_bin();
    dir = av_test_tmpdir();
    char cmd[16384], out[65536];
    snprintf(clip, sizeof clip, "%s/wave.bvh", dir);
    snprintf(lib, sizeof lib, "%s/lib", dir);
    write_clip(clip);
    snprintf(cmd, sizeof cmd, "%s library build -o %s %s 2>&1", bin, lib, clip);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "library build exit %d: %s", rc, out);
}

static void help_and_usage(void)
{
    char cmd[16384], out[65536];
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
}

static void info_json(void)
{
    char cmd[16384], out[65536];
    snprintf(cmd, sizeof cmd, "%s library info --json %s", bin, lib);
    int rc = av_test_run(cmd, out, sizeof out);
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
}

static void same_bytes(void) { same_bytes_anywhere(bin, dir, clip); }
static void groups_help(void) { group_help(bin); }
static void progress(void) { progress_only_on_tty(bin, dir); }

/* Explicit hands, and a wrong one. */
static void hands(void)
{
    char cmd[16384], out[65536];
    snprintf(cmd, sizeof cmd, "%s library build -o %s/lib2 --hands L_Wrist,R_Wrist --units cm %s 2>&1",
             bin, dir, clip);
    CHECK(av_test_run(cmd, out, sizeof out) == 0, "explicit --hands: %s", out);
    snprintf(cmd, sizeof cmd, "%s library build -o %s/lib3 --hands L_Wrist,Tail %s 2>&1", bin,
             dir, clip);
    CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, "no joint named 'Tail'"),
          "bad --hands: exit 1 with the joint named: %s", out);
}

/* A damaged library file fails info with exit 1 and the file named. */
static void damaged_library(void)
{
    char cmd[16384], out[65536];
    snprintf(cmd, sizeof cmd, "truncate -s 100 %s/library.avl && %s library info %s 2>&1", lib,
             bin, lib);
    CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, "library.avl") && strstr(out, "truncated"),
          "truncated library: %s", out);
}

int main(int argc, char **argv)
{
    /* damaged_library truncates the library: last */
    static const av_test_case cases[] = {AV_CASE(help_and_usage), AV_CASE(info_json),
                                         AV_CASE(same_bytes), AV_CASE(groups_help),
                                         AV_CASE(progress), AV_CASE(hands),
                                         AV_CASE(damaged_library)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
