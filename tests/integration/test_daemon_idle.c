/* test_daemon_idle: an idle daemon sleeps. With a room and no session, its
 * threads together wake only for the loop's own timers (housekeeping four
 * times a second): the controller workers, which tick every 5 ms while they
 * have speakers, wait for one instead. Counted from the kernel's context
 * switches of every thread of the process over one second. */
#include "av_test.h"
#include "daemon_fixture.h"

#include <dirent.h>

/* Context switches of all of pid's threads so far; -1 if unreadable. */
static long switches(pid_t pid)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%d/task", (int)pid);
    DIR *d = opendir(path);
    if (!d)
        return -1;
    long total = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        char file[400], line[256];
        snprintf(file, sizeof file, "%s/%s/status", path, e->d_name);
        FILE *f = fopen(file, "r");
        while (f && fgets(line, sizeof line, f)) {
            long v;
            if (sscanf(line, "voluntary_ctxt_switches: %ld", &v) == 1 ||
                sscanf(line, "nonvoluntary_ctxt_switches: %ld", &v) == 1)
                total += v;
        }
        if (f)
            fclose(f);
    }
    closedir(d);
    return total;
}

static void idle_sessions_closed(void)
{
    daemon_proc d;
    if (daemon_start_lobby(&d, "idle", "\"workers\": 2, ") != 0) {
        CHECK(0, "the daemon starts");
        return;
    }
    usleep(300000); /* past start-up */
    long a = switches(d.pid);
    usleep(1000000);
    long b = switches(d.pid);
    CHECK(a >= 0 && b >= a, "context switches readable (%ld, %ld)", a, b);
    /* 2 workers ticking would be 400 a second */
    CHECK(b - a < 40, "idle for 1 s: %ld wake-ups in all threads", b - a);
    printf("idle daemon: %ld context switches in 1 s\n", b - a);
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(idle_sessions_closed)};
    return AV_TEST_RUN(argc, argv, cases);
}
