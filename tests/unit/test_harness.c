/* test_harness: av_test.h itself, run as a user runs a test.
 *
 * The binary runs itself (/proc/self/exe) with AVATAR_HARNESS_DEMO=1, where its
 * main serves a table of demonstration cases, one failing on purpose; the real
 * cases check what --list, a case by name, an unknown name and a failed
 * REQUIRE print and return.
 */
#include "av_test.h"

/* ==== The demonstration cases (AVATAR_HARNESS_DEMO=1) ==== */

static void passes(void)
{
    CHECK_EQ_INT(2 + 2, 4);
    CHECK_INT(1, <, 2);
    CHECK_NEAR(0.1 + 0.2, 0.3, 1e-12);
    CHECK_STR("abc", "abc");
    REQUIRE(1, "never fails");
}

static void fails_then_stops(void)
{
    int three = 3;
    CHECK_EQ_INT(three, 4);
    CHECK_NEAR(1.0, 1.5, 0.1);
    CHECK_STR("abc", "abd");
    REQUIRE_INT(three, >, 5);
    printf("after the failed REQUIRE\n");
}

static void runs_after_a_stop(void) { printf("the next case runs\n"); }

/* ==== The real cases ==== */

static char out[16384];

static int self(const char *args)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "AVATAR_HARNESS_DEMO=1 /proc/%d/exe %s 2>&1", (int)getpid(), args);
    return av_test_run(cmd, out, sizeof out);
}

static void test_list(void)
{
    CHECK_EQ_INT(self("--list"), 0);
    CHECK_STR(out, "passes\nfails_then_stops\nruns_after_a_stop\n");
}

static void test_one_case_by_name(void)
{
    CHECK_EQ_INT(self("passes"), 0);
    CHECK(strstr(out, "ok   passes (5 checks)"), "%s", out);
    CHECK(!strstr(out, "fails_then_stops"), "only the named case runs: %s", out);
}

static void test_unknown_case(void)
{
    CHECK_EQ_INT(self("no_such_case"), 2);
    CHECK(strstr(out, "no case 'no_such_case' (--list prints the cases)"), "%s", out);
}

static void test_failures_name_values_and_stop(void)
{
    CHECK_EQ_INT(self(""), 1);
    CHECK(strstr(out, "test_harness.c:") && strstr(out, "CHECK_EQ_INT(three == 4) failed: 3 == 4 is false"),
          "file:line and both values: %s", out);
    CHECK(strstr(out, "CHECK_NEAR(1.0, 1.5) failed: 1 and 1.5 differ by 0.5 (tolerance 0.1)"), "%s", out);
    CHECK(strstr(out, "CHECK_STR(\"abc\", \"abd\") failed: \"abc\" is not \"abd\""), "%s", out);
    CHECK(strstr(out, "REQUIRE_INT(three > 5) failed: 3 > 5 is false"), "%s", out);
    CHECK(!strstr(out, "after the failed REQUIRE"), "a failed REQUIRE stops its case: %s", out);
    CHECK(strstr(out, "FAIL fails_then_stops (4 checks, 4 failed, stopped by a failed REQUIRE)"),
          "the case is reported failed: %s", out);
    CHECK(strstr(out, "the next case runs") && strstr(out, "ok   runs_after_a_stop"),
          "the next case still runs: %s", out);
    CHECK(strstr(out, "ok   passes") && strstr(out, "9 checks, 4 failed"), "the tally: %s", out);
}

int main(int argc, char **argv)
{
    if (getenv("AVATAR_HARNESS_DEMO")) {
        static const av_test_case demo[] = {AV_CASE(passes), AV_CASE(fails_then_stops),
                                            AV_CASE(runs_after_a_stop)};
        return AV_TEST_RUN(argc, argv, demo);
    }
    static const av_test_case cases[] = {AV_CASE(test_list), AV_CASE(test_one_case_by_name),
                                         AV_CASE(test_unknown_case),
                                         AV_CASE(test_failures_name_values_and_stop)};
    return AV_TEST_RUN(argc, argv, cases);
}
