/* poll_modify: uv_poll_start() with an in-place EPOLL_CTL_MOD (see poll_modify.h),
 * for the sockets socket_events.h owns.
 *
 * What "registered as it stands" means, from libuv's unix/linux sources
 * (1.44): a watcher `w` is in the epoll set with exactly `w->events`, and
 * `w->pevents` is what it wants; when the two differ the watcher sits on
 * loop->watcher_queue and the next uv__io_poll() issues ADD (events == 0)
 * or MOD and then sets events = pevents. Every epoll entry carries the fd
 * (data.fd), and events epoll reports are masked with the current pevents
 * before the callback, so one already fetched for a mask we just narrowed
 * is not delivered. Hence the fast path below: only when libuv has no
 * change queued (events == pevents, non-zero, the loop's watcher for the
 * fd is this one) and the new mask is not empty; then MOD with data.fd and
 * set both masks, which leaves libuv exactly where its own queued change
 * would have. A failed MOD falls back to libuv's function.
 */
#include "poll_modify.h"

#include <dlfcn.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <uv.h>

#define RDHUP_BIT 0x2000 /* EPOLLRDHUP, libuv's UV__POLLRDHUP on Linux */

typedef int (*uv_poll_start_fn)(uv_poll_t *, int, uv_poll_cb);

static avd_poll_modify_stats stats;
static int enabled = -1; /* -1: not decided yet */
static uv_poll_start_fn libuv_poll_start;

/* libuv's own uv_poll_start, found once before main() runs: the next
 * definition after ours, else libuv.so.1's by name. Without it no socket
 * could ever be watched (lws ignores what uv_poll_start returns), so the
 * process stops at once with the reason. */
__attribute__((constructor)) static void find_libuv_poll_start(void)
{
    libuv_poll_start = (uv_poll_start_fn)dlsym(RTLD_NEXT, "uv_poll_start");
    if (!libuv_poll_start) {
        void *lib = dlopen("libuv.so.1", RTLD_NOW | RTLD_NOLOAD);
        libuv_poll_start = lib ? (uv_poll_start_fn)dlsym(lib, "uv_poll_start") : NULL;
    }
    if (!libuv_poll_start) {
        fprintf(stderr, "poll_modify: cannot find libuv's uv_poll_start: %s\n", dlerror());
        abort();
    }
}

/* The libuv the in-place change was checked against (its unix/linux-core.c
 * watcher bookkeeping): 1.44, Debian 12's. Later ones (1.45 rewrote the
 * Linux backend and may queue epoll_ctl through io_uring) get libuv's own
 * uv_poll_start until checked. */
#define TESTED_MAJOR 1
#define TESTED_MINOR 44

static const char *off_reason;

static void decide(void)
{
    static char why[96];
    const char *env = getenv("AVATAR_POLL_MODIFY");
    unsigned v = uv_version();
    if (env && strcmp(env, "0") == 0) {
        off_reason = "AVATAR_POLL_MODIFY=0";
    } else if ((v >> 16) != TESTED_MAJOR || ((v >> 8) & 0xff) != TESTED_MINOR) {
        snprintf(why, sizeof why, "libuv %s, not the %d.%d its use of libuv's fields was checked "
                 "against", uv_version_string(), TESTED_MAJOR, TESTED_MINOR);
        off_reason = why;
    }
    enabled = off_reason == NULL;
}

int avd_poll_modify_enabled(void)
{
    if (enabled < 0)
        decide();
    return enabled;
}

const char *avd_poll_modify_off_reason(void)
{
    avd_poll_modify_enabled();
    return off_reason;
}

avd_poll_modify_stats avd_poll_modify_get_stats(void)
{
    return stats;
}

static unsigned epoll_mask(int uv_events)
{
    unsigned m = 0;
    if (uv_events & UV_READABLE)
        m |= POLLIN;
    if (uv_events & UV_PRIORITIZED)
        m |= POLLPRI;
    if (uv_events & UV_WRITABLE)
        m |= POLLOUT;
    if (uv_events & UV_DISCONNECT)
        m |= RDHUP_BIT;
    return m;
}

/* libuv has no change of this watcher queued: its epoll entry is w->events. */
static int registered_as_is(const uv_poll_t *h)
{
    const uv__io_t *w = &h->io_watcher;
    const uv_loop_t *loop = h->loop;
    return uv_is_active((const uv_handle_t *)h) && !uv_is_closing((const uv_handle_t *)h) &&
           w->fd >= 0 && (unsigned)w->fd < loop->nwatchers && loop->watchers[w->fd] == w &&
           w->events != 0 && w->events == w->pevents;
}

static int modify_in_place(uv_poll_t *h, unsigned mask, uv_poll_cb cb)
{
    uv__io_t *w = &h->io_watcher;
    struct epoll_event e;
    memset(&e, 0, sizeof e);
    e.events = mask;
    e.data.fd = w->fd;
    if (epoll_ctl(uv_backend_fd(h->loop), EPOLL_CTL_MOD, w->fd, &e) != 0)
        return -1;
    w->pevents = w->events = mask;
    h->poll_cb = cb;
    return 0;
}

/* The change to epoll now; as_is: h is registered as it stands (and the
 * in-place path is on), so it can be changed in place. */
static int start_epoll(uv_poll_t *h, unsigned mask, int as_is, int events, uv_poll_cb cb)
{
    if (as_is) {
        if (h->io_watcher.events == mask) { /* nothing to change */
            h->poll_cb = cb;
            stats.unchanged++;
            return 0;
        }
        if (modify_in_place(h, mask, cb) == 0) {
            stats.modified++;
            return 0;
        }
    }
    stats.passed++;
    return libuv_poll_start(h, events, cb);
}

static int changeable_in_place(const uv_poll_t *h, unsigned mask)
{
    return mask && avd_poll_modify_enabled() && registered_as_is(h);
}

/* A socket the seam does not own (hiredis's, any other library's): libuv's
 * uv_poll_start, as if we were not here. */
int avd_poll_libuv_start(uv_poll_t *h, int events, uv_poll_cb cb)
{
    stats.foreign++;
    return libuv_poll_start(h, events, cb);
}

/* Only POLLOUT added to a socket registered for reading as it stands: a
 * request write_first.c may answer without epoll. */
int avd_poll_adds_pollout(const uv_poll_t *h, int events)
{
    unsigned mask = epoll_mask(events);
    return (mask & POLLOUT) && changeable_in_place(h, mask) &&
           h->io_watcher.events == (mask & ~(unsigned)POLLOUT);
}

int avd_poll_start_epoll(uv_poll_t *h, int events, uv_poll_cb cb)
{
    unsigned mask = epoll_mask(events);
    return start_epoll(h, mask, changeable_in_place(h, mask), events, cb);
}
