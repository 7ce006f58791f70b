/* clock: the server clock every timestamp on the wire uses — microseconds
 * since the Unix epoch (CLOCK_REALTIME), so that several daemons agree. */
#ifndef AVD_CLOCK_H
#define AVD_CLOCK_H

#include <stdint.h>
#include <time.h>

static inline uint64_t avd_now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Monotonic seconds, for measuring durations. */
static inline double avd_mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Monotonic microseconds, for schedules and waits that must not jump when
 * the wall clock is stepped (NTP): flush lanes, queue ages. */
static inline uint64_t avd_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

#endif
