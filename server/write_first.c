/* write_first: POLLOUT presumed, checked with one poll() per loop turn
 * (see write_first.h).
 *
 * The waiting requests are kept by fd (the handle and the callback lws
 * gave) with a list of the fds in the order they asked. A request is live
 * while libuv's watcher for its fd is still its handle's: libuv clears
 * loop->watchers[fd] when a handle is stopped or closed, and any new start
 * on the fd comes through poll_modify.c's uv_poll_start(), which forgets
 * the old request first. So the handle is only touched while libuv holds it.
 */
#include "write_first.h"
#include "poll_modify.h"

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct waiting {
    uv_poll_t *h; /* NULL: no request for this fd */
    uv_poll_cb cb;
} waiting;

static struct {
    uv_loop_t *loop; /* NULL: not started */
    uv_check_t check;
    uv_idle_t idle;
    waiting *by_fd;
    unsigned nfd;
    int *order; /* fds with a request, in arrival order (may hold forgotten ones) */
    unsigned n, cap;
    struct pollfd *pfd;
    unsigned pcap;
    avd_write_first_stats stats;
} wf;

avd_write_first_stats avd_write_first_get_stats(void)
{
    return wf.stats;
}

/* Whether libuv still watches fd with h (compared as addresses: h may be gone). */
static int still_watched(uv_poll_t *h, int fd)
{
    uintptr_t w = (uintptr_t)h + offsetof(uv_poll_t, io_watcher);
    return fd >= 0 && (unsigned)fd < wf.loop->nwatchers &&
           (uintptr_t)wf.loop->watchers[fd] == w;
}

/* Makes *a (of *cap elements of size) hold need; new elements zeroed. */
static int grow(void **a, unsigned *cap, unsigned need, size_t size)
{
    if (need <= *cap)
        return 0;
    unsigned n = *cap ? *cap : 64;
    while (n < need)
        n *= 2;
    char *p = realloc(*a, (size_t)n * size);
    if (!p)
        return -1;
    memset(p + (size_t)*cap * size, 0, (size_t)(n - *cap) * size);
    *a = p;
    *cap = n;
    return 0;
}

static void on_idle(uv_idle_t *i)
{
    (void)i; /* only there so that the poll phase does not block */
}

int avd_write_first_take(uv_poll_t *h, uv_poll_cb cb)
{
    int fd = h->io_watcher.fd;
    if (!wf.loop || h->loop != wf.loop || fd < 0)
        return 0;
    if ((unsigned)fd < wf.nfd && wf.by_fd[fd].h == h) { /* asked again before its turn */
        wf.by_fd[fd].cb = cb;
        h->poll_cb = cb;
        return 1;
    }
    if (grow((void **)&wf.by_fd, &wf.nfd, (unsigned)fd + 1, sizeof *wf.by_fd) != 0 ||
        grow((void **)&wf.order, &wf.cap, wf.n + 1, sizeof *wf.order) != 0)
        return 0;
    wf.by_fd[fd] = (waiting){h, cb};
    wf.order[wf.n++] = fd;
    h->poll_cb = cb;
    if (wf.n == 1)
        uv_idle_start(&wf.idle, on_idle);
    wf.stats.presumed++;
    return 1;
}

/* Any other start on fd: its request is void, and so is one left by an
 * older handle of the fd (closed without our hearing of it). */
void avd_write_first_forget(uv_poll_t *h)
{
    int fd = h->io_watcher.fd;
    if (wf.loop && fd >= 0 && (unsigned)fd < wf.nfd && wf.by_fd[fd].h) {
        wf.by_fd[fd].h = NULL;
        wf.stats.forgotten++;
    }
}

/* Takes fd's request off the books; its handle if it is still live. */
static waiting take_request(int fd)
{
    waiting w = wf.by_fd[fd];
    wf.by_fd[fd].h = NULL;
    if (w.h && !still_watched(w.h, fd)) {
        wf.stats.forgotten++;
        w.h = NULL;
    }
    return w;
}

/* The requests that were waiting when the check phase began: one poll()
 * for all of them, then each its writable callback or, if its socket is
 * full, POLLOUT from epoll. Requests made by those callbacks wait for the
 * next turn (the idle handle keeps that turn's poll from blocking). */
static void on_check(uv_check_t *c)
{
    (void)c;
    unsigned n = wf.n, m = 0;
    if (!n)
        return;
    if (grow((void **)&wf.pfd, &wf.pcap, n, sizeof *wf.pfd) != 0)
        return; /* tried again next turn */
    for (unsigned i = 0; i < n; i++) {
        int fd = wf.order[i];
        if (!wf.by_fd[fd].h)
            continue;
        if (still_watched(wf.by_fd[fd].h, fd))
            wf.pfd[m++] = (struct pollfd){.fd = fd, .events = POLLOUT};
        else
            take_request(fd); /* stopped or closed: off the books with the list */
    }
    wf.n = 0;
    uv_idle_stop(&wf.idle);
    if (m && poll(wf.pfd, m, 0) < 0)
        for (unsigned i = 0; i < m; i++)
            wf.pfd[i].revents = 0; /* cannot tell: let epoll say */
    for (unsigned i = 0; i < m; i++) {
        waiting w = take_request(wf.pfd[i].fd); /* an earlier callback may have closed it */
        if (!w.h)
            continue;
        if (wf.pfd[i].revents & POLLOUT) {
            wf.stats.writable++;
            w.cb(w.h, 0, UV_WRITABLE);
        } else {
            wf.stats.not_writable++;
            avd_poll_start_epoll(w.h, UV_READABLE | UV_WRITABLE, w.cb);
        }
    }
}

static int enabled(void)
{
    const char *env = getenv("AVATAR_WRITE_FIRST");
    return (!env || strcmp(env, "0") != 0) && avd_poll_modify_enabled();
}

int avd_write_first_start(uv_loop_t *loop)
{
    if (wf.loop || !enabled())
        return -1;
    uv_check_init(loop, &wf.check);
    uv_idle_init(loop, &wf.idle);
    uv_unref((uv_handle_t *)&wf.check);
    uv_unref((uv_handle_t *)&wf.idle);
    uv_check_start(&wf.check, on_check);
    wf.loop = loop;
    wf.n = 0;
    return 0;
}

static void on_closed(uv_handle_t *h)
{
    (void)h;
}

void avd_write_first_stop(void)
{
    if (!wf.loop)
        return;
    for (unsigned i = 0; i < wf.n; i++) {
        waiting w = take_request(wf.order[i]);
        if (w.h)
            avd_poll_start_epoll(w.h, UV_READABLE | UV_WRITABLE, w.cb);
    }
    wf.n = 0;
    uv_close((uv_handle_t *)&wf.check, on_closed);
    uv_close((uv_handle_t *)&wf.idle, on_closed);
    wf.loop = NULL;
    free(wf.by_fd);
    free(wf.order);
    free(wf.pfd);
    wf.by_fd = NULL;
    wf.order = NULL;
    wf.pfd = NULL;
    wf.nfd = wf.cap = wf.pcap = 0;
}
