/* av_test: the few macros every C test in tests/ uses.
 *
 * A test is a plain executable: CHECK() records a failure and goes on, so one
 * run reports every broken property; av_test_end() prints the tally and gives
 * the exit code meson expects (0 pass, 1 fail, 77 skip). Tests that need the
 * real data in ../shared/data call av_test_data(): without it they skip with a
 * reason, except under CI=true, where missing data is a failure.
 */
#ifndef AV_TEST_H
#define AV_TEST_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static int av_test_checks, av_test_failures;

#define CHECK(cond, ...)                                                           \
    do {                                                                           \
        av_test_checks++;                                                          \
        if (!(cond)) {                                                             \
            av_test_failures++;                                                    \
            fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                          \
            fputc('\n', stderr);                                                   \
        }                                                                          \
    } while (0)

/* CHECK that an error message contains a fragment. */
#define CHECK_ERR(msg, fragment) \
    CHECK(strstr((msg), (fragment)) != NULL, "error '%s' lacks '%s'", (msg), (fragment))

static inline int av_test_end(void)
{
    printf("%d checks, %d failed\n", av_test_checks, av_test_failures);
    return av_test_failures ? 1 : 0;
}

/* Skips the test (77) for a missing prerequisite, named by `reason`, except
 * under CI=true, where every prerequisite must be installed: a failure. */
static inline void av_test_skip(const char *reason)
{
    const char *ci = getenv("CI");
    if (ci && strcmp(ci, "true") == 0) {
        fprintf(stderr, "FAIL: %s, and CI=true requires it\n", reason);
        exit(1);
    }
    printf("SKIP: %s\n", reason);
    exit(77);
}

/* Path under the real-data folder, or exits: 77 (skip) on a user's machine,
 * 1 (fail) when CI=true. The returned string is static. */
static inline const char *av_test_data(const char *rel)
{
    static char path[4096];
    const char *root = getenv("AVATAR_SHARED_DATA");
    if (!root)
        root = "../shared/data";
    snprintf(path, sizeof path, "%s/%s", root, rel);
    struct stat st;
    if (stat(path, &st) != 0) {
        char reason[4200];
        snprintf(reason, sizeof reason, "real data %s is missing (see ../shared/data/README.md)",
                 path);
        av_test_skip(reason);
    }
    return path;
}

/* A fresh empty directory for this test's files (under $AVATAR_TEST_TMP). */
static inline const char *av_test_tmpdir(void)
{
    static char dir[4096];
    const char *base = getenv("AVATAR_TEST_TMP");
    if (!base)
        base = "/tmp";
    mkdir(base, 0755);
    snprintf(dir, sizeof dir, "%s/avtest-XXXXXX", base);
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        exit(1);
    }
    return dir;
}

/* Writes a small text file for a test; exits on failure. */
static inline void av_test_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f || fputs(text, f) < 0 || fclose(f) != 0) {
        perror(path);
        exit(1);
    }
}

/* Runs a shell command (for the integration tests), captures its stdout
 * (NUL-terminated, at most cap - 1 bytes); returns its exit status, or -1. */
static inline int av_test_run(const char *cmd, char *out, size_t cap)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
    size_t n = fread(out, 1, cap - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

#endif
