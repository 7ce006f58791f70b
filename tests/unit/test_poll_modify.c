/* test_poll_modify: server/net/'s uv_poll_start() against real epoll on
 * a socketpair: changes are made in place (or, with AVATAR_POLL_MODIFY=0,
 * all left to libuv) and either way a poll handle hears exactly the events
 * it asks for: POLLOUT only while it asks for it, POLLIN when data comes,
 * none for a mask narrowed after epoll reported it, and stop/start and
 * close behave as libuv's own. A socket the seam does not own (as
 * hiredis's) is never changed in place, and the seam says why it is off.
 */
#include "av_test.h"
#include "poll_probe.h"
#include "poll_modify.h"
#include "socket_events.h"

#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <uv.h>

typedef struct probe {
    uv_poll_t h;
    int fd, peer;
    int readable, writable; /* callbacks seen with each event */
    struct probe *other;    /* narrowed from this one's callback (narrow test) */
} probe;

static void count_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    CHECK(status == 0, "poll callback status %d", status);
    if (events & UV_READABLE) {
        char buf[64];
        CHECK(read(p->fd, buf, sizeof buf) > 0, "readable reported with nothing to read");
        p->readable++;
    }
    if (events & UV_WRITABLE)
        p->writable++;
}

static void open_probe(uv_loop_t *loop, probe *p)
{
    poll_probe_open(loop, &p->h, p, &p->fd, &p->peer);
}

static void closed_cb(uv_handle_t *h)
{
    probe *p = h->data;
    close(p->fd);
    close(p->peer);
    p->fd = p->peer = -1;
}

/* What the kernel would report for the loop now, without dispatching it: a
 * handle whose mask was narrowed only in libuv's books (no epoll_ctl) would
 * still be reported writable here, and the loop would spin. */
static int kernel_ready(uv_loop_t *loop)
{
    struct epoll_event ev[8];
    return epoll_wait(uv_backend_fd(loop), ev, 8, 0);
}

/* Toggling POLLOUT on and off: a writable callback in every phase that asks
 * for it, none in the others, and epoll itself quiet once it is off; data
 * is still heard. */
static void test_toggle(uv_loop_t *loop)
{
    probe p = {0};
    int bad_on = 0, bad_off = 0, bad_read = 0, bad_quiet = 0;
    open_probe(loop, &p);
    CHECK(uv_poll_start(&p.h, UV_READABLE, count_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.writable == 0 && p.readable == 0, "nothing asked, nothing heard (w %d r %d)", p.writable, p.readable);
    for (int i = 0; i < 500; i++) {
        int before = p.writable;
        CHECK(uv_poll_start(&p.h, UV_READABLE | UV_WRITABLE, count_cb) == 0, "uv_poll_start");
        uv_run(loop, UV_RUN_NOWAIT);
        if (p.writable != before + 1)
            bad_on++;
        CHECK(uv_poll_start(&p.h, UV_READABLE, count_cb) == 0, "uv_poll_start");
        uv_run(loop, UV_RUN_NOWAIT);
        uv_run(loop, UV_RUN_NOWAIT);
        if (p.writable != before + 1)
            bad_off++;
        if (kernel_ready(loop) != 0)
            bad_quiet++;
        if (i % 50 == 0) {
            int r = p.readable;
            CHECK(write(p.peer, "x", 1) == 1, "write to the peer");
            uv_run(loop, UV_RUN_NOWAIT);
            if (p.readable != r + 1)
                bad_read++;
        }
    }
    CHECK(bad_on == 0, "POLLOUT asked for: a writable callback in each of 500 phases (%d without)", bad_on);
    CHECK(bad_off == 0, "POLLOUT dropped: no writable callback (%d phases had one)", bad_off);
    CHECK(bad_quiet == 0, "POLLOUT dropped: epoll reports nothing (%d phases it did)", bad_quiet);
    CHECK(bad_read == 0 && p.readable == 10, "data heard while toggling (%d of 10 missed)", bad_read);
    /* stopped, then started again: the first start after a stop is libuv's */
    CHECK(uv_poll_stop(&p.h) == 0, "uv_poll_stop");
    CHECK(write(p.peer, "y", 1) == 1, "write to the peer");
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.readable == 10, "a stopped handle hears nothing");
    CHECK(uv_poll_start(&p.h, UV_WRITABLE, count_cb) == 0, "uv_poll_start");
    int w = p.writable;
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.writable == w + 1 && p.readable == 10, "restarted for POLLOUT only: writable, and the byte waits");
    CHECK(uv_poll_start(&p.h, UV_READABLE, count_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(p.readable == 11 && p.writable == w + 1, "POLLIN only: the waiting byte, no writable");
    uv_close((uv_handle_t *)&p.h, closed_cb);
    uv_run(loop, UV_RUN_DEFAULT);
    CHECK(p.fd == -1, "close callback ran");
}

/* Two handles both writable in one epoll batch: whichever is called first
 * takes POLLOUT from the other, which must then not hear it. */
static void narrow_cb(uv_poll_t *h, int status, int events)
{
    probe *p = h->data;
    CHECK(status == 0, "poll callback status %d", status);
    if (!(events & UV_WRITABLE))
        return;
    p->writable++;
    CHECK(uv_poll_start(&p->h, UV_READABLE, narrow_cb) == 0, "uv_poll_start");
    if (p->other && p->other->writable == 0)
        CHECK(uv_poll_start(&p->other->h, UV_READABLE, narrow_cb) == 0, "uv_poll_start");
}

static void test_narrow_in_batch(uv_loop_t *loop)
{
    probe a = {0}, b = {0};
    open_probe(loop, &a);
    open_probe(loop, &b);
    a.other = &b;
    b.other = &a;
    CHECK(uv_poll_start(&a.h, UV_READABLE, narrow_cb) == 0, "uv_poll_start");
    CHECK(uv_poll_start(&b.h, UV_READABLE, narrow_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(uv_poll_start(&a.h, UV_READABLE | UV_WRITABLE, narrow_cb) == 0, "uv_poll_start");
    CHECK(uv_poll_start(&b.h, UV_READABLE | UV_WRITABLE, narrow_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT); /* both writable in one epoll batch */
    uv_run(loop, UV_RUN_NOWAIT);
    uv_run(loop, UV_RUN_NOWAIT);
    CHECK(a.writable + b.writable == 1, "POLLOUT taken back inside the batch is not delivered (a %d, b %d)", a.writable, b.writable);
    uv_close((uv_handle_t *)&a.h, closed_cb);
    uv_close((uv_handle_t *)&b.h, closed_cb);
    uv_run(loop, UV_RUN_DEFAULT);
}

/* A foreign library's callback of its own (the seam also knows lws's
 * handles by their callback). */
static void foreign_cb(uv_poll_t *h, int status, int events)
{
    count_cb(h, status, events);
}

/* A handle whose data is no owner of the seam's: every change goes to
 * libuv (counted as foreign), none in place, and it still hears POLLOUT. */
static void test_foreign(uv_loop_t *loop)
{
    probe p = {0};
    open_probe(loop, &p);
    avd_sockev_disown(&p); /* as a hiredis socket: never registered */
    CHECK(!avd_sockev_owned(&p.h), "a disowned handle is not the seam's");
    avd_poll_modify_stats s0 = avd_poll_modify_get_stats();
    CHECK(uv_poll_start(&p.h, UV_READABLE, foreign_cb) == 0, "uv_poll_start");
    uv_run(loop, UV_RUN_NOWAIT);
    for (int i = 0; i < 50; i++) {
        CHECK(uv_poll_start(&p.h, UV_READABLE | UV_WRITABLE, foreign_cb) == 0, "uv_poll_start");
        uv_run(loop, UV_RUN_NOWAIT);
        CHECK(uv_poll_start(&p.h, UV_READABLE, foreign_cb) == 0, "uv_poll_start");
        uv_run(loop, UV_RUN_NOWAIT);
    }
    avd_poll_modify_stats s1 = avd_poll_modify_get_stats();
    CHECK(s1.modified == s0.modified && s1.unchanged == s0.unchanged && s1.passed == s0.passed,
          "a foreign socket is not touched (%lu in place)", s1.modified - s0.modified);
    CHECK(s1.foreign - s0.foreign == 101, "every call for it went to libuv (%lu)",
          s1.foreign - s0.foreign);
    CHECK(p.writable == 50, "libuv delivered POLLOUT each time it was asked (%d)", p.writable);
    uv_close((uv_handle_t *)&p.h, closed_cb);
    uv_run(loop, UV_RUN_DEFAULT);
}

/* The seam says which part is on, and why one is off. */
static void test_describe(int expect_on)
{
    char line[320];
    avd_sockev_describe(line, sizeof line);
    avd_sockev_state st = avd_sockev_get_state();
    CHECK(st.poll_modify == expect_on, "state: poll_modify %d", st.poll_modify);
    if (expect_on)
        CHECK(strstr(line, "poll_modify on") != NULL, "'%s'", line);
    else
        CHECK(strstr(line, "poll_modify off (AVATAR_POLL_MODIFY=0)") != NULL &&
                  strstr(line, "write_first off (poll_modify is off") != NULL, "'%s'", line);
}

int main(void)
{
    uv_loop_t loop;
    CHECK(uv_loop_init(&loop) == 0, "uv_loop_init");
    const char *env = getenv("AVATAR_POLL_MODIFY");
    int expect_on = !(env && strcmp(env, "0") == 0);
    CHECK(avd_poll_modify_enabled() == expect_on, "AVATAR_POLL_MODIFY=%s: in-place changes %s", env ? env : "(unset)", expect_on ? "on" : "off");
    test_toggle(&loop);
    test_narrow_in_batch(&loop);
    avd_poll_modify_stats st = avd_poll_modify_get_stats();
    if (expect_on) {
        CHECK(st.modified >= 1000, "every change of a registered handle in place (%lu)", st.modified);
        CHECK(st.passed <= 8, "only first starts and restarts go to libuv (%lu)", st.passed);
        CHECK(st.unchanged == 0, "no change asked for twice here (%lu)", st.unchanged);
    } else {
        CHECK(st.modified == 0 && st.passed >= 1000, "off: every call to libuv (%lu in place, %lu)", st.modified, st.passed);
    }
    test_foreign(&loop);
    test_describe(expect_on);
    CHECK(uv_loop_close(&loop) == 0, "the loop closes: no handle left behind");
    printf("poll_modify (%s): %lu in place, %lu to libuv\n", expect_on ? "on" : "off",
           st.modified, st.passed);
    return av_test_end();
}
