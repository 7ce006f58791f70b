/* av_test: the one harness every C test in tests/ uses.
 *
 * A test is a plain executable made of named cases: static void functions
 * listed once in its main, which hands them to av_test_main():
 *
 *     static void parse_odd(void) { CHECK_EQ_INT(n, 3); ... }
 *     int main(int argc, char **argv)
 *     {
 *         static const av_test_case cases[] = {AV_CASE(parse_odd), AV_CASE(test_errors)};
 *         return AV_TEST_RUN(argc, argv, cases);
 *     }
 *
 * `test_x --list` prints the case names; `test_x NAME...` runs only those
 * (a leading "test_" of a function's name is not part of its case name); no
 * argument runs every case, in the table's order. CHECK() and the typed checks
 * record a failure with file:line (and both values) and go on, so one run
 * reports every broken property; REQUIRE() and the REQUIRE_* checks do the same
 * and then stop the case (a precondition: what follows would only fail on its
 * consequences or crash). A test's shared set-up (a daemon, a loaded library)
 * goes in av_test_main_fixture()'s setup, run once before the first selected
 * case (never for --list), so one case alone gets the same set-up; its teardown
 * runs after the last. The exit code is what meson expects (0 pass, 1 fail,
 * 77 skip). Tests that need the real data in ../shared/data call
 * av_test_data(): without it they skip with a reason, except under CI=true,
 * where missing data is a failure.
 */
#ifndef AV_TEST_H
#define AV_TEST_H

#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static int av_test_checks, av_test_failures;
static const char *av__test_case;   /* the case running, NULL outside cases */
static int av__test_selected;       /* cases were named on the command line */
static jmp_buf av__test_stop;       /* where a failed REQUIRE goes */

/* Counts one check; on failure prints where, what and why (a printf format). */
#define AV__TEST_FAIL_AT(kind, expr) \
    (av_test_failures++, fprintf(stderr, "%s:%d: %s(%s) failed: ", __FILE__, __LINE__, kind, expr))

#define CHECK(cond, ...)                                                           \
    do {                                                                           \
        av_test_checks++;                                                          \
        if (!(cond)) {                                                             \
            AV__TEST_FAIL_AT("CHECK", #cond);                                      \
            fprintf(stderr, __VA_ARGS__);                                          \
            fputc('\n', stderr);                                                   \
        }                                                                          \
    } while (0)

/* Stops the case (a failed precondition); outside a case, the test. */
static inline void av__test_stop_case(void)
{
    if (av__test_case)
        longjmp(av__test_stop, 1);
    printf("%d checks, %d failed (stopped by a failed REQUIRE)\n", av_test_checks,
           av_test_failures);
    exit(1);
}

#define REQUIRE(cond, ...)                                                         \
    do {                                                                           \
        av_test_checks++;                                                          \
        if (!(cond)) {                                                             \
            AV__TEST_FAIL_AT("REQUIRE", #cond);                                    \
            fprintf(stderr, __VA_ARGS__);                                          \
            fputc('\n', stderr);                                                   \
            av__test_stop_case();                                                  \
        }                                                                          \
    } while (0)

/* ---- Typed checks: the failure prints both values. ---- */

static inline int av__test_int(const char *kind, const char *file, int line, const char *ea,
                               const char *op, const char *eb, long long a, long long b, int ok)
{
    av_test_checks++;
    if (!ok) {
        av_test_failures++;
        fprintf(stderr, "%s:%d: %s(%s %s %s) failed: %lld %s %lld is false\n", file, line, kind,
                ea, op, eb, a, op, b);
    }
    return ok;
}

static inline int av__test_near(const char *kind, const char *file, int line, const char *ea,
                                const char *eb, double a, double b, double tol)
{
    av_test_checks++;
    double d = a > b ? a - b : b - a;
    int ok = d <= tol; /* false for NaN */
    if (!ok) {
        av_test_failures++;
        fprintf(stderr, "%s:%d: %s(%s, %s) failed: %.17g and %.17g differ by %.3g (tolerance %.3g)\n",
                file, line, kind, ea, eb, a, b, d, tol);
    }
    return ok;
}

static inline int av__test_str(const char *kind, const char *file, int line, const char *ea,
                               const char *eb, const char *a, const char *b)
{
    av_test_checks++;
    int ok = a && b && strcmp(a, b) == 0;
    if (!ok) {
        av_test_failures++;
        fprintf(stderr, "%s:%d: %s(%s, %s) failed: \"%s\" is not \"%s\"\n", file, line, kind, ea,
                eb, a ? a : "(null)", b ? b : "(null)");
    }
    return ok;
}

/* a OP b as integers (OP one of == != < <= > >=); each side evaluated once. */
#define AV__INT(kind, a, op, b, on_fail)                                                          \
    do {                                                                                          \
        long long av__a = (long long)(a), av__b = (long long)(b);                                 \
        if (!av__test_int(kind, __FILE__, __LINE__, #a, #op, #b, av__a, av__b, av__a op av__b))   \
            on_fail;                                                                              \
    } while (0)
#define CHECK_INT(a, op, b) AV__INT("CHECK_INT", a, op, b, (void)0)
#define CHECK_EQ_INT(a, b) AV__INT("CHECK_EQ_INT", a, ==, b, (void)0)
#define REQUIRE_INT(a, op, b) AV__INT("REQUIRE_INT", a, op, b, av__test_stop_case())
#define REQUIRE_EQ_INT(a, b) AV__INT("REQUIRE_EQ_INT", a, ==, b, av__test_stop_case())
/* |a - b| <= tol (false for NaN). */
#define CHECK_NEAR(a, b, tol) \
    ((void)av__test_near("CHECK_NEAR", __FILE__, __LINE__, #a, #b, (a), (b), (tol)))
#define REQUIRE_NEAR(a, b, tol)                                                                   \
    do {                                                                                          \
        if (!av__test_near("REQUIRE_NEAR", __FILE__, __LINE__, #a, #b, (a), (b), (tol)))          \
            av__test_stop_case();                                                                 \
    } while (0)
/* Equal strings (NULL equals nothing). */
#define CHECK_STR(a, b) ((void)av__test_str("CHECK_STR", __FILE__, __LINE__, #a, #b, (a), (b)))
#define REQUIRE_STR(a, b)                                                                         \
    do {                                                                                          \
        if (!av__test_str("REQUIRE_STR", __FILE__, __LINE__, #a, #b, (a), (b)))                   \
            av__test_stop_case();                                                                 \
    } while (0)

/* CHECK that an error message contains a fragment. */
#define CHECK_ERR(msg, fragment) \
    CHECK(strstr((msg), (fragment)) != NULL, "error '%s' lacks '%s'", (msg), (fragment))

static inline int av_test_end(void)
{
    printf("%d checks, %d failed\n", av_test_checks, av_test_failures);
    return av_test_failures ? 1 : 0;
}

/* ---- Cases ---- */

typedef struct av_test_case {
    const char *name; /* the function's name; a leading "test_" is dropped */
    void (*run)(void);
} av_test_case;

#define AV_CASE(fn) {#fn, fn}
#define AV_TEST_RUN(argc, argv, cases) \
    av_test_main((argc), (argv), (cases), (int)(sizeof(cases) / sizeof(cases)[0]))
#define AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown)                                  \
    av_test_main_fixture((argc), (argv), (cases), (int)(sizeof(cases) / sizeof(cases)[0]),      \
                         (setup), (teardown))

static inline const char *av__test_case_name(const av_test_case *c)
{
    return strncmp(c->name, "test_", 5) == 0 ? c->name + 5 : c->name;
}

static inline int av__test_find(const av_test_case *cases, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(av__test_case_name(&cases[i]), name) == 0 || strcmp(cases[i].name, name) == 0)
            return i;
    return -1;
}

static inline void av__test_run_case(const av_test_case *c)
{
    int checks = av_test_checks, failures = av_test_failures;
    av__test_case = av__test_case_name(c);
    int stopped = setjmp(av__test_stop);
    if (!stopped)
        c->run();
    av__test_case = NULL;
    int failed = av_test_failures - failures;
    if (failed)
        printf("FAIL %s (%d checks, %d failed%s)\n", av__test_case_name(c), av_test_checks - checks,
               failed, stopped ? ", stopped by a failed REQUIRE" : "");
    else
        printf("ok   %s (%d checks)\n", av__test_case_name(c), av_test_checks - checks);
    if (failed)
        fprintf(stderr, "case %s: %d of its checks failed\n", av__test_case_name(c), failed);
    fflush(stdout);
}

/* Runs the selected cases (argv: --list, or case names; none: all), with
 * setup() before the first and teardown() after the last (either may be
 * NULL). Returns the exit code. */
static inline int av_test_main_fixture(int argc, char **argv, const av_test_case *cases, int n,
                                       void (*setup)(void), void (*teardown)(void))
{
    if (argc == 2 && strcmp(argv[1], "--list") == 0) {
        for (int i = 0; i < n; i++)
            printf("%s\n", av__test_case_name(&cases[i]));
        return 0;
    }
    for (int a = 1; a < argc; a++)
        if (av__test_find(cases, n, argv[a]) < 0) {
            fprintf(stderr, "%s: no case '%s' (--list prints the cases)\n", argv[0], argv[a]);
            return 2;
        }
    av__test_selected = argc > 1;
    if (setup)
        setup();
    if (argc == 1)
        for (int i = 0; i < n; i++)
            av__test_run_case(&cases[i]);
    for (int a = 1; a < argc; a++)
        av__test_run_case(&cases[av__test_find(cases, n, argv[a])]);
    if (teardown)
        teardown();
    return av_test_end();
}

/* For a teardown's checks on what the whole run did: no case was selected. */
static inline int av_test_ran_all(void) { return !av__test_selected; }

static inline int av_test_main(int argc, char **argv, const av_test_case *cases, int n)
{
    return av_test_main_fixture(argc, argv, cases, n, NULL, NULL);
}

/* ---- Prerequisites and files ---- */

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
