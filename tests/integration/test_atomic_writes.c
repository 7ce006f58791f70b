/* test_atomic_writes: kill -9 at random moments during `avatar controller
 * build` and `avatar model train` never leaves a file that loads as valid
 * but wrong: the target is either the old complete file, a new complete
 * one, or absent — every file the tools write goes through a temp file and
 * a rename. */
#include "av_test.h"
#include "cli_run.h"
#include "speech_fixture.h"
#include "av_controller.h"
#include "av_model.h"

#include <dirent.h>
#include <signal.h>
#include <sndfile.h>
#include <time.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Starts `cmd` through the shell, kills it (-9) after `after` seconds. */
static void run_and_kill(const char *cmd, double after)
{
    pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    double end = now_s() + after;
    int st;
    while (now_s() < end && waitpid(pid, &st, WNOHANG) == 0)
        usleep(2000);
    kill(-pid, SIGKILL);
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
}

/* A take to train on without the real data: the generated library's clips
 * (the .bvh files in srcdir, one skeleton) joined end to end until they last `seconds`
 * (the speech's length). Returns 0, or -1 with the reason on stderr. */
static int write_take(const char *srcdir, double seconds, const char *out)
{
    struct dirent **names;
    int n = scandir(srcdir, &names, NULL, alphasort);
    FILE *o = fopen(out, "w");
    char path[4400], line[1 << 14];
    int frames = 0, want = 0, header = 0;
    double ft = 0;
    for (int i = 0; i < n; i++) {
        size_t len = strlen(names[i]->d_name);
        if (o && len > 4 && strcmp(names[i]->d_name + len - 4, ".bvh") == 0 && (!want || frames < want)) {
            snprintf(path, sizeof path, "%s/%s", srcdir, names[i]->d_name);
            FILE *f = fopen(path, "r");
            int in_motion = 0;
            while (f && fgets(line, sizeof line, f) && (!want || frames < want)) {
                if (sscanf(line, "Frame Time: %lf", &ft) == 1) {
                    in_motion = 1;
                    want = (int)(seconds / ft + 0.5);
                    if (!header++)
                        fprintf(o, "Frames: %d\nFrame Time: %s", want, line + 12);
                } else if (in_motion) {
                    fputs(line, o);
                    frames++;
                } else if (!header && strncmp(line, "Frames:", 7) != 0) {
                    fputs(line, o);
                }
            }
            if (f)
                fclose(f);
        }
        free(names[i]);
    }
    if (n >= 0)
        free(names);
    if (!o || fclose(o) != 0 || frames < want || !want) {
        fprintf(stderr, "%s: %d of %d frames from %s\n", out, frames, want, srcdir);
        return -1;
    }
    return 0;
}

static double wav_seconds(const char *path)
{
    SF_INFO info = {0};
    SNDFILE *f = sf_open(path, SFM_READ, &info);
    if (!f)
        return 0;
    sf_close(f);
    return (double)info.frames / info.samplerate;
}

static void files_written_atomically(void)
{
    const char *wav = speech_wav();
    const char *dir = av_test_tmpdir();
    const char *model = getenv("AVATAR_FIXTURE_MODEL");
    char lib[4200], ctl[4200], cmd[16384], out[8192];
    snprintf(lib, sizeof lib, "%s/lib", dir);
    snprintf(ctl, sizeof ctl, "%s/ctl.avc", dir);
    /* A bigger library than the default, so a build takes long enough to be caught. */
    snprintf(cmd, sizeof cmd, "%s library generate --preset humanoid --minutes 20 "
             "--normalise-from %s -o %s 2>&1", cli_bin(), model, lib);
    if (av_test_run(cmd, out, sizeof out) != 0) {
        CHECK(0, "generate: %s", out);
        return;
    }
    snprintf(cmd, sizeof cmd, "exec %s controller build -o %s --model %s --library %s 2>/dev/null",
             cli_bin(), ctl, model, lib);
    /* First a complete controller: every later killed rebuild must leave it loadable. */
    av_test_run(cmd, out, sizeof out);
    av_controller c;
    av_error err;
    CHECK(av_controller_load(&c, ctl, &err) == 0, "the first build completes: %s", err.msg);
    int n0 = c.N;
    av_controller_free(&c);
    double t0 = now_s();
    av_test_run(cmd, out, sizeof out);
    double full = now_s() - t0;
    int intact = 0, tries = 8;
    for (int i = 0; i < tries; i++) {
        run_and_kill(cmd, full * (0.1 + 0.8 * i / (tries - 1)));
        if (av_controller_load(&c, ctl, &err) == 0) {
            intact += c.N == n0;
            av_controller_free(&c);
        } else {
            CHECK(0, "kill -9 at %.0f%% of a build left a controller that does not load: %s",
                  100 * (0.1 + 0.8 * i / (tries - 1)), err.msg);
        }
    }
    CHECK(intact == tries, "after %d builds killed at 10-90%% of their %.2f s, the controller "
          "loads every time (%d)", tries, full, intact);

    /* The same for a model, killed while it trains (no previous file), on the
     * generated motion paired with the real speech. */
    char bvhc[4200], src[4300];
    snprintf(bvhc, sizeof bvhc, "%s/take.bvh", dir);
    snprintf(src, sizeof src, "%s/src", lib);
    if (write_take(src, wav_seconds(wav), bvhc) != 0) {
        CHECK(0, "a take from the generated clips");
        return;
    }
    char m2[4200];
    snprintf(m2, sizeof m2, "%s/m.avm", dir);
    snprintf(cmd, sizeof cmd, "exec %s model train -o %s --restarts 40 --pair %s %s 2>/dev/null",
             cli_bin(), m2, bvhc, wav);
    int absent_or_valid = 0;
    for (int i = 0; i < 6; i++) {
        unlink(m2);
        run_and_kill(cmd, 0.05 + 0.15 * i);
        av_model m;
        if (access(m2, F_OK) != 0)
            absent_or_valid++;
        else if (av_model_load(&m, m2, &err) == 0) {
            absent_or_valid++;
            av_model_free(&m);
        } else
            CHECK(0, "a killed training left a model that does not load: %s", err.msg);
    }
    CHECK(absent_or_valid == 6, "killed trainings leave no model or a valid one (%d of 6)",
          absent_or_valid);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(files_written_atomically)};
    return AV_TEST_RUN(argc, argv, cases);
}
