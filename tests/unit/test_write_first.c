/* test_write_first: server/write_first.c on real sockets. A POLLOUT request
 * on a writable socket gets its writable callback in the same loop turn
 * without epoll ever being asked; a full socket waits for epoll's POLLOUT
 * and the loop does not spin meanwhile; a request withdrawn, stopped or
 * closed before its turn is never answered, not even on a handle that
 * reuses its fd; stopping gives waiting requests to epoll. With
 * AVATAR_WRITE_FIRST=0 it stays off and the same callbacks come from epoll.
 * Like lws, the callbacks drop POLLOUT once they have written.
 */
#include "av_test.h"
#include "poll_probe.h"
#include "poll_modify.h"
#include "write_first.h"

#include <errno.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <uv.h>

typedef struct probe {
    uv_poll_t h;
    int fd, peer;
    int writable;
} probe;

/* What lws does: write, then drop POLLOUT. */
static void write_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    CHECK(status == 0, "poll callback status %d", status);
    if (!(events & UV_WRITABLE))
        return;
    p->writable++;
    CHECK(uv_poll_start(h, UV_READABLE, write_cb) == 0, "uv_poll_start");
}

/* Opens and registers for reading, without a loop turn (from a callback). */
static void open_socket_only(uv_loop_t *loop, probe *p)
{
    poll_probe_open(loop, &p->h, p, &p->fd, &p->peer);
    CHECK(uv_poll_start(&p->h, UV_READABLE, write_cb) == 0, "uv_poll_start");
}

static void open_probe(uv_loop_t *loop, probe *p)
{
    poll_probe_open(loop, &p->h, p, &p->fd, &p->peer);
    CHECK(uv_poll_start(&p->h, UV_READABLE, write_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT); /* registered with epoll for reading */
}

static void closed_cb(uv_handle_t *h)
{
    probe *p = h->data;
    close(p->fd);
    close(p->peer);
    p->fd = p->peer = -1;
}

static void close_probe(uv_loop_t *loop, probe *p)
{
    uv_close((uv_handle_t *)&p->h, closed_cb);
    uv_run(loop, UV_RUN_DEFAULT);
}

/* What epoll would report now, without dispatching it. */
static int kernel_ready(uv_loop_t *loop)
{
    struct epoll_event ev[8];
    return epoll_wait(uv_backend_fd(loop), ev, 8, 0);
}

static void want_write(probe *p)
{
    CHECK(uv_poll_start(&p->h, UV_READABLE | UV_WRITABLE, write_cb) == 0, "uv_poll_start");
}

/* 500 requests, each answered in the turn it was made in; epoll quiet between. */
static void test_answered(uv_loop_t *loop, int on)
{
    probe p = {0};
    open_probe(loop, &p);
    avd_write_first_stats s0 = avd_write_first_get_stats();
    int late = 0, loud = 0;
    for (int i = 0; i < 500; i++) {
        int before = p.writable;
        want_write(&p);
        uv_run(loop, UV_RUN_NOWAIT);
        late += p.writable != before + 1;
        uv_run(loop, UV_RUN_NOWAIT);
        loud += p.writable != before + 1 || kernel_ready(loop) != 0;
    }
    CHECK(late == 0, "a writable callback in the turn of each of 500 requests (%d late)", late);
    CHECK(loud == 0, "none after it was dropped, and epoll quiet (%d turns were not)", loud);
    avd_write_first_stats s1 = avd_write_first_get_stats();
    if (on)
        CHECK(s1.presumed - s0.presumed == 500 && s1.writable - s0.writable == 500,
              "on: all 500 answered without epoll (%lu presumed, %lu writable)",
              s1.presumed - s0.presumed, s1.writable - s0.writable);
    else
        CHECK(s1.presumed == s0.presumed, "off: none presumed (%lu)", s1.presumed - s0.presumed);
    close_probe(loop, &p);
}

static int iterations;
static void count_turn(uv_check_t *c)
{
    (void)c;
    iterations++;
}
static void stop_loop(uv_timer_t *t)
{
    uv_stop(t->loop);
}

/* A socket that cannot take more: no callback until the peer reads, and the
 * loop sleeps in epoll meanwhile instead of turning. */
static void test_full_socket(uv_loop_t *loop, int on)
{
    probe p = {0};
    open_probe(loop, &p);
    char buf[4096] = {0};
    while (write(p.fd, buf, sizeof buf) > 0)
        ;
    CHECK(errno == EAGAIN || errno == EWOULDBLOCK, "filled the socket (%s)", strerror(errno));
    CHECK(uv_poll_start(&p.h, UV_READABLE | UV_DISCONNECT, write_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT);
    avd_write_first_stats s0 = avd_write_first_get_stats();
    CHECK(uv_poll_start(&p.h, UV_READABLE | UV_WRITABLE | UV_DISCONNECT, write_cb) == 0,
          "uv_poll_start");
    uv_check_t turns;
    uv_timer_t timer;
    uv_check_init(loop, &turns);
    uv_check_start(&turns, count_turn);
    uv_timer_init(loop, &timer);
    uv_timer_start(&timer, stop_loop, 100, 0);
    iterations = 0;
    uv_run(loop, UV_RUN_DEFAULT);
    CHECK(p.writable == 0, "full: no writable callback (%d)", p.writable);
    CHECK(iterations <= 5, "full: the loop slept for 100 ms, it did not spin (%d turns)",
          iterations);
    if (on)
        CHECK(avd_write_first_get_stats().not_writable - s0.not_writable == 1,
              "full: the request was given to epoll");
    CHECK((p.h.io_watcher.pevents & (POLLOUT | EPOLLRDHUP)) == (POLLOUT | EPOLLRDHUP),
          "full: epoll watches what was asked for, UV_DISCONNECT too (%#x)",
          p.h.io_watcher.pevents);
    while (read(p.peer, buf, sizeof buf) > 0) /* the peer reads it all */
        ;
    uv_timer_start(&timer, stop_loop, 100, 0);
    uv_run(loop, UV_RUN_DEFAULT);
    CHECK(p.writable == 1, "drained: epoll's writable callback (%d)", p.writable);
    uv_close((uv_handle_t *)&turns, NULL);
    uv_close((uv_handle_t *)&timer, NULL);
    close_probe(loop, &p);
}

/* Requests withdrawn, stopped or closed before their turn are not answered. */
static void test_void_requests(uv_loop_t *loop, int on)
{
    probe a = {0}, b = {0}, c = {0};
    avd_write_first_stats s0 = avd_write_first_get_stats();
    open_probe(loop, &a);
    open_probe(loop, &b);
    open_probe(loop, &c);
    want_write(&a);
    CHECK(uv_poll_start(&a.h, UV_READABLE, write_cb) == 0, "uv_poll_start"); /* withdrawn */
    want_write(&b);
    CHECK(uv_poll_stop(&b.h) == 0, "uv_poll_stop");
    want_write(&c);
    uv_close((uv_handle_t *)&c.h, closed_cb);
    uv_run(loop, UV_RUN_NOWAIT);
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(a.writable == 0 && b.writable == 0 && c.writable == 0,
          "withdrawn %d, stopped %d, closed %d: no callbacks", a.writable, b.writable, c.writable);
    if (on)
        CHECK(avd_write_first_get_stats().forgotten - s0.forgotten == 3,
              "the three requests are off the books (%lu)",
              avd_write_first_get_stats().forgotten - s0.forgotten);
    /* (a request outliving its closed handle into a new one on the same fd
     * is test_closed_in_callbacks': here c's is gone by the first turn) */
    CHECK(uv_poll_start(&b.h, UV_READABLE, write_cb) == 0, "uv_poll_start");
    uv_close((uv_handle_t *)&a.h, closed_cb);
    close_probe(loop, &b);
}

/* A callback that leaves POLLOUT on (lws does, after a pong) hears the
 * socket writable again on the next turn, as from level-triggered epoll,
 * until it drops POLLOUT. */
static void sticky_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    CHECK(status == 0, "poll callback status %d", status);
    if (events & UV_WRITABLE && ++p->writable == 3)
        CHECK(uv_poll_start(h, UV_READABLE, sticky_cb) == 0, "uv_poll_start");
}

static void test_left_on(uv_loop_t *loop)
{
    probe p = {0};
    open_probe(loop, &p);
    CHECK(uv_poll_start(&p.h, UV_READABLE | UV_WRITABLE, sticky_cb) == 0, "uv_poll_start");
    int seen[6];
    for (int i = 0; i < 6; i++) {
        uv_run(loop, UV_RUN_NOWAIT);
        seen[i] = p.writable;
    }
    CHECK(seen[0] == 1 && seen[1] == 2 && seen[2] == 3 && seen[5] == 3,
          "left on: writable in turns 1, 2, 3 and not after it was dropped (%d %d %d .. %d)",
          seen[0], seen[1], seen[2], seen[5]);
    close_probe(loop, &p);
}

/* A callback that asks again and closes its handle; the close callback
 * opens a new socket on the same fd number in the very same struct: the old
 * request must not reach the new handle. Another callback closes a handle
 * whose request waits behind it in the same turn. */
static probe reuse;
static int reused_fd = -1;

static void reopen_cb(uv_handle_t *h)
{
    uv_loop_t *loop = h->loop; /* h is reuse.h, cleared below */
    closed_cb(h);
    memset(&reuse, 0, sizeof reuse);
    open_socket_only(loop, &reuse);
}

static void ask_and_close_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    (void)status;
    if (!(events & UV_WRITABLE))
        return;
    p->writable++;
    reused_fd = p->fd;
    CHECK(uv_poll_start(h, UV_READABLE | UV_WRITABLE, ask_and_close_cb) == 0, "uv_poll_start");
    uv_close((uv_handle_t *)h, reopen_cb);
}

static probe *victim;
static void close_other_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    (void)status;
    if (!(events & UV_WRITABLE))
        return;
    p->writable++;
    CHECK(uv_poll_start(h, UV_READABLE, close_other_cb) == 0, "uv_poll_start");
    if (victim && !uv_is_closing((uv_handle_t *)&victim->h))
        uv_close((uv_handle_t *)&victim->h, closed_cb);
}

static void test_closed_in_callbacks(uv_loop_t *loop)
{
    memset(&reuse, 0, sizeof reuse);
    open_probe(loop, &reuse);
    CHECK(uv_poll_start(&reuse.h, UV_READABLE | UV_WRITABLE, ask_and_close_cb) == 0,
          "uv_poll_start");
    for (int i = 0; i < 4; i++)
        uv_run(loop, UV_RUN_NOWAIT);
    CHECK(reuse.fd == reused_fd && reuse.writable == 0,
          "the new handle on fd %d (the old one's: %d) hears no old request (%d callbacks)",
          reuse.fd, reused_fd, reuse.writable);
    close_probe(loop, &reuse);
    probe a = {0}, b = {0};
    open_probe(loop, &a);
    open_probe(loop, &b);
    CHECK(uv_poll_start(&a.h, UV_READABLE | UV_WRITABLE, close_other_cb) == 0, "uv_poll_start");
    CHECK(uv_poll_start(&b.h, UV_READABLE | UV_WRITABLE, close_other_cb) == 0, "uv_poll_start");
    victim = &b;
    uv_run(loop, UV_RUN_NOWAIT);
    uv_run(loop, UV_RUN_NOWAIT);
    victim = NULL;
    CHECK(a.writable == 1 && b.writable == 0 && b.fd == -1,
          "closed by an earlier callback of the turn: not called (a %d, b %d)", a.writable,
          b.writable);
    close_probe(loop, &a);
}

/* Stopping with a request waiting: epoll answers it. */
static void test_stop_hands_over(uv_loop_t *loop, int on)
{
    probe p = {0};
    open_probe(loop, &p);
    want_write(&p);
    avd_write_first_stop();
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.writable == 1, "the request made before the stop is answered (%d)", p.writable);
    CHECK(avd_write_first_start(loop) == (on ? 0 : -1), "started again");
    want_write(&p);
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.writable == 2, "and after the restart (%d)", p.writable);
    close_probe(loop, &p);
}

static uv_loop_t loop, other;
static int on;

static void setup(void)
{
    CHECK(uv_loop_init(&loop) == 0 && uv_loop_init(&other) == 0, "uv_loop_init");
    const char *env = getenv("AVATAR_WRITE_FIRST");
    on = !(env && strcmp(env, "0") == 0) && avd_poll_modify_enabled();
    CHECK(avd_write_first_start(&loop) == (on ? 0 : -1), "AVATAR_WRITE_FIRST=%s: %s",
          env ? env : "(unset)", on ? "on" : "off");
    CHECK(avd_write_first_start(&other) == -1, "one loop at a time");
}

static void teardown(void)
{
    avd_write_first_stats st = avd_write_first_get_stats();
    avd_write_first_stop();
    uv_run(&loop, UV_RUN_DEFAULT);
    CHECK(uv_loop_close(&loop) == 0 && uv_loop_close(&other) == 0,
          "the loops close: no handle left behind");
    printf("write_first (%s): %lu presumed, %lu writable at once, %lu to epoll, %lu void\n",
           on ? "on" : "off", st.presumed, st.writable, st.not_writable, st.forgotten);
}

static void answered(void) { test_answered(&loop, on); }
static void full_socket(void) { test_full_socket(&loop, on); }
static void void_requests(void) { test_void_requests(&loop, on); }
static void left_on(void) { test_left_on(&loop); }
static void closed_in_callbacks(void) { test_closed_in_callbacks(&loop); }
static void stop_hands_over(void) { test_stop_hands_over(&loop, on); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(answered), AV_CASE(full_socket),
                                         AV_CASE(void_requests), AV_CASE(left_on),
                                         AV_CASE(closed_in_callbacks), AV_CASE(stop_hands_over)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
