/* fd_limit: raising the open-file limit (see fd_limit.h). */
#include "fd_limit.h"

#include <sys/resource.h>

unsigned long avd_fd_limit_raise(unsigned long need)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0)
        return 0;
    if (rl.rlim_cur >= (rlim_t)need)
        return (unsigned long)rl.rlim_cur;
    rlim_t was = rl.rlim_cur;
    rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > (rlim_t)need ? (rlim_t)need
                                                                             : rl.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &rl) != 0)
        rl.rlim_cur = was;
    return (unsigned long)rl.rlim_cur;
}
