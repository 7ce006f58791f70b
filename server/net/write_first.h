/* write_first: POLLOUT presumed, checked with one poll() per loop turn.
 *
 * libwebsockets writes only from its WRITEABLE callback, which it asks for
 * with uv_poll_start(POLLOUT) and drops after the callback. With a thousand
 * listeners sent a frame each per batch, that is two poll changes per
 * frame (two epoll_ctl calls with poll_modify.c; four without): 19% of the daemon's time
 * in the 1,000-listener benchmark step (perf, issue 9), for sockets that
 * are nearly always writable anyway (a listener is sent a few hundred bytes
 * per batch; its send buffer holds megabytes).
 *
 * With write_first started on a loop, poll_modify.c's uv_poll_start()
 * hands it every request that only adds POLLOUT to a socket registered for
 * reading. The request is not given to epoll: after the loop's poll phase
 * (a uv_check handle; a uv_idle handle keeps that poll from blocking while
 * requests wait), one poll() call with a zero timeout asks the kernel which
 * of the waiting sockets can take data now, and those get their writable
 * callback at once, as if epoll had reported it. Those that cannot (a
 * client that stopped reading) are given to epoll after all, so they wait
 * for POLLOUT as before and the loop never spins on them. lws then drops
 * POLLOUT again, which costs nothing: the kernel never had it.
 *
 * A request is forgotten when anything else is asked for its socket (lws
 * dropping POLLOUT before its turn, a stop, a new handle on a reused fd);
 * a handle closed while its request waits is recognised by libuv no longer
 * watching it. A callback that returns without changing the handle's events
 * leaves POLLOUT on, in lws's books as in epoll's level-triggered ones (lws
 * does so after sending a pong): its request is booked again for the next
 * turn, so it hears the socket writable again as epoll would have said.
 * avd_write_first_stop() gives the waiting requests to epoll
 * (a closing session still sends its close frame) and closes the handles.
 * AVATAR_WRITE_FIRST=0 in the environment leaves it off, for comparisons;
 * it is also off whenever poll_modify is. Part of server/net/'s seam
 * (socket_events.h): it only ever sees the sockets the seam owns, since
 * requests reach it through poll_modify.c's uv_poll_start. Loop thread only.
 */
#ifndef AVD_WRITE_FIRST_H
#define AVD_WRITE_FIRST_H

#include <uv.h>

typedef struct avd_write_first_stats {
    unsigned long presumed;     /* POLLOUT requests taken instead of an epoll_ctl */
    unsigned long writable;     /* ... answered with a writable callback in the same turn */
    unsigned long not_writable; /* ... whose socket was full: given to epoll */
    unsigned long forgotten;    /* ... withdrawn or closed before their turn */
} avd_write_first_stats;

/* Starts presuming on `loop` (one loop per process at a time); 0, or -1 if
 * it is off (AVATAR_WRITE_FIRST=0, poll_modify off) or started elsewhere. */
int avd_write_first_start(uv_loop_t *loop);
/* Gives the waiting requests to epoll and closes the two handles (the loop
 * must run once more for their close callbacks, as for any handle). May be
 * called from a writable callback write_first dispatched. */
void avd_write_first_stop(void);
avd_write_first_stats avd_write_first_get_stats(void);
/* Why it would be off (static text), NULL when it can start. */
const char *avd_write_first_off_reason(void);

/* For poll_modify.c: takes the request to add POLLOUT to h (registered
 * with epoll as it stands, without POLLOUT; `events` the uv events asked
 * for); 1 if taken, 0 if h must go to epoll as usual. */
int avd_write_first_take(uv_poll_t *h, int events, uv_poll_cb cb);
/* For poll_modify.c: anything else asked for h: a waiting request of h is void. */
void avd_write_first_forget(uv_poll_t *h);

#endif
