/* clock_step: an LD_PRELOAD library for tests that steps a process's wall
 * clock once, as NTP or an operator would, while its monotonic clock runs
 * on undisturbed. AVATAR_CLOCK_STEP_AT_S seconds (monotonic) after the
 * process first reads the clock, CLOCK_REALTIME, gettimeofday() and time()
 * jump by AVATAR_CLOCK_STEP_S seconds (signed) and stay shifted.
 *
 * Only the wall clock is touched: libfaketime 0.9.10 (Debian 12) with
 * FAKETIME_START_AFTER_SECONDS or FAKETIME_DONT_FAKE_MONOTONIC makes
 * nanosleep and friends fail with EINVAL, which no event loop survives.
 * Used by test_daemon_clock_step.c.
 */
#include <stdint.h>
#include <stdlib.h>
#include <sys/syscall.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

static int64_t start_mono_ns = -1;

static int64_t mono_ns(void)
{
    struct timespec ts;
    syscall(SYS_clock_gettime, CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* The wall clock's shift now, in ns: 0 until the step, then the step. */
static int64_t shift_ns(void)
{
    const char *at = getenv("AVATAR_CLOCK_STEP_AT_S"), *by = getenv("AVATAR_CLOCK_STEP_S");
    if (!at || !by)
        return 0;
    int64_t now = mono_ns();
    if (start_mono_ns < 0)
        start_mono_ns = now; /* a benign race: threads agree within ns */
    if (now - start_mono_ns < (int64_t)(atof(at) * 1e9))
        return 0;
    return (int64_t)(atof(by) * 1e9);
}

int clock_gettime(clockid_t id, struct timespec *ts)
{
    int rc = (int)syscall(SYS_clock_gettime, id, ts);
    if (rc != 0 || (id != CLOCK_REALTIME && id != CLOCK_REALTIME_COARSE))
        return rc;
    int64_t t = (int64_t)ts->tv_sec * 1000000000 + ts->tv_nsec + shift_ns();
    ts->tv_sec = (time_t)(t / 1000000000);
    ts->tv_nsec = (long)(t % 1000000000);
    return 0;
}

int gettimeofday(struct timeval *restrict tv, void *restrict tz)
{
    (void)tz;
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    tv->tv_sec = ts.tv_sec; /* glibc declares tv nonnull */
    tv->tv_usec = ts.tv_nsec / 1000;
    return 0;
}

time_t time(time_t *out)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    if (out)
        *out = ts.tv_sec;
    return ts.tv_sec;
}
