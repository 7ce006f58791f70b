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
    uv_poll_t *h;  /* NULL: no request for this fd */
    uv_poll_cb cb;
    int events;    /* the uv events asked for, UV_WRITABLE among them */
    unsigned turn; /* the check turn that last polled it (an fd is polled once a turn) */
} waiting;

static struct {
    uv_loop_t *loop; /* NULL: not started */
    uv_check_t check;
    uv_idle_t idle;
    waiting *by_fd;
    unsigned nfd;
    int *order; /* fds with a request, in arrival order (may hold void ones) */
    unsigned n, cap;
    struct pollfd *pfd;
    unsigned pcap;
    unsigned turn;
    uv_poll_t *dispatching; /* the handle whose writable callback runs now */
    int touched;            /* ... and uv_poll_start() was called for it meanwhile */
    int in_check;           /* on_check is dispatching (stop then defers the freeing) */
    avd_write_first_stats stats;
} wf;

avd_write_first_stats avd_write_first_get_stats(void)
{
    return wf.stats;
}

/* Whether loop still watches fd with h (compared as addresses: h may be gone). */
static int still_watched(const uv_loop_t *loop, uv_poll_t *h, int fd)
{
    uintptr_t w = (uintptr_t)h + offsetof(uv_poll_t, io_watcher);
    return h && fd >= 0 && (unsigned)fd < loop->nwatchers && (uintptr_t)loop->watchers[fd] == w;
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

/* Books h's request for the next check turn; -1 when out of memory. */
static int book(uv_poll_t *h, int events, uv_poll_cb cb)
{
    int fd = h->io_watcher.fd;
    if ((unsigned)fd < wf.nfd && wf.by_fd[fd].h == h) { /* asked again before its turn */
        wf.by_fd[fd].cb = cb;
        wf.by_fd[fd].events = events;
        return 0;
    }
    if (grow((void **)&wf.by_fd, &wf.nfd, (unsigned)fd + 1, sizeof *wf.by_fd) != 0 ||
        grow((void **)&wf.order, &wf.cap, wf.n + 1, sizeof *wf.order) != 0)
        return -1;
    wf.by_fd[fd].h = h;
    wf.by_fd[fd].cb = cb;
    wf.by_fd[fd].events = events;
    wf.order[wf.n++] = fd;
    if (wf.n == 1)
        uv_idle_start(&wf.idle, on_idle);
    return 0;
}

int avd_write_first_take(uv_poll_t *h, int events, uv_poll_cb cb)
{
    if (h == wf.dispatching)
        wf.touched = 1;
    if (!wf.loop || h->loop != wf.loop || h->io_watcher.fd < 0 || book(h, events, cb) != 0)
        return 0;
    h->poll_cb = cb;
    wf.stats.presumed++;
    return 1;
}

/* Any other start on h: its request is void, and so is one left on its fd
 * by an older handle (closed without our hearing of it). */
void avd_write_first_forget(uv_poll_t *h)
{
    if (h == wf.dispatching)
        wf.touched = 1;
    int fd = h->io_watcher.fd;
    if (!wf.loop || fd < 0 || (unsigned)fd >= wf.nfd || !wf.by_fd[fd].h)
        return;
    if (wf.by_fd[fd].h == h || !still_watched(wf.loop, wf.by_fd[fd].h, fd)) {
        wf.by_fd[fd].h = NULL;
        wf.stats.forgotten++;
    }
}

/* Takes fd's request off the books; its handle if it is still live. */
static waiting take_request(const uv_loop_t *loop, int fd)
{
    waiting w = wf.by_fd[fd];
    wf.by_fd[fd].h = NULL;
    if (w.h && !still_watched(loop, w.h, fd)) {
        wf.stats.forgotten++;
        w.h = NULL;
    }
    return w;
}

/* The writable callback, as epoll would deliver it. lws sometimes leaves
 * POLLOUT on after its callback (a pong sent, the rest of a frame written):
 * epoll, level-triggered, would report the socket again, so the request is
 * booked again for the next turn unless the callback changed the handle's
 * events or closed it. */
static void dispatch(const uv_loop_t *loop, int fd, waiting w)
{
    wf.dispatching = w.h;
    wf.touched = 0;
    wf.stats.writable++;
    w.cb(w.h, 0, UV_WRITABLE);
    wf.dispatching = NULL;
    if (wf.touched || !still_watched(loop, w.h, fd))
        return;
    if (!wf.loop || book(w.h, w.events, w.cb) != 0)
        avd_poll_start_epoll(w.h, w.events, w.cb); /* stopped meanwhile, or no memory */
}

static void free_books(void)
{
    free(wf.by_fd);
    free(wf.order);
    free(wf.pfd);
    wf.by_fd = NULL;
    wf.order = NULL;
    wf.pfd = NULL;
    wf.nfd = wf.cap = wf.pcap = 0;
}

/* The requests that were waiting when the check phase began, each fd once:
 * one poll() for all of them, then each its writable callback or, if its
 * socket is full, POLLOUT from epoll. Requests made by those callbacks wait
 * for the next turn (the idle handle keeps that turn's poll from blocking). */
static void on_check(uv_check_t *c)
{
    uv_loop_t *loop = c->loop;
    unsigned n = wf.n, m = 0;
    if (!n || grow((void **)&wf.pfd, &wf.pcap, n, sizeof *wf.pfd) != 0)
        return; /* nothing to do, or no memory: tried again next turn */
    wf.turn++;
    for (unsigned i = 0; i < n; i++) {
        int fd = wf.order[i];
        if (!wf.by_fd[fd].h || wf.by_fd[fd].turn == wf.turn)
            continue;
        wf.by_fd[fd].turn = wf.turn;
        if (still_watched(loop, wf.by_fd[fd].h, fd))
            wf.pfd[m++] = (struct pollfd){.fd = fd, .events = POLLOUT};
        else
            take_request(loop, fd); /* stopped or closed: off the books with the list */
    }
    wf.n = 0;
    uv_idle_stop(&wf.idle);
    if (m && poll(wf.pfd, m, 0) < 0)
        for (unsigned i = 0; i < m; i++)
            wf.pfd[i].revents = 0; /* cannot tell: let epoll say */
    wf.in_check = 1;
    for (unsigned i = 0; i < m; i++) {
        int fd = wf.pfd[i].fd;
        waiting w = take_request(loop, fd); /* an earlier callback may have closed it */
        if (!w.h)
            continue;
        if (wf.loop && (wf.pfd[i].revents & POLLOUT)) {
            dispatch(loop, fd, w);
        } else {
            wf.stats.not_writable += wf.loop != NULL;
            avd_poll_start_epoll(w.h, w.events, w.cb);
        }
    }
    wf.in_check = 0;
    if (!wf.loop) /* stopped by one of the callbacks */
        free_books();
}

const char *avd_write_first_off_reason(void)
{
    const char *env = getenv("AVATAR_WRITE_FIRST");
    if (env && strcmp(env, "0") == 0)
        return "AVATAR_WRITE_FIRST=0";
    return avd_poll_modify_enabled() ? NULL : "poll_modify is off, and it needs poll_modify";
}

static int enabled(void)
{
    return avd_write_first_off_reason() == NULL;
}

int avd_write_first_start(uv_loop_t *loop)
{
    if (wf.loop || wf.in_check || !enabled())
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
    uv_loop_t *loop = wf.loop;
    if (!loop)
        return;
    wf.loop = NULL; /* from here on every request goes to epoll */
    for (unsigned i = 0; i < wf.n; i++) {
        waiting w = take_request(loop, wf.order[i]);
        if (w.h)
            avd_poll_start_epoll(w.h, w.events, w.cb);
    }
    wf.n = 0;
    uv_close((uv_handle_t *)&wf.check, on_closed);
    uv_close((uv_handle_t *)&wf.idle, on_closed);
    if (!wf.in_check) /* else on_check frees them when its pass is over */
        free_books();
}
