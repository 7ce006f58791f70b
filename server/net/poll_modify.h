/* poll_modify: changing a uv_poll_t's events with one epoll_ctl, not two.
 *
 * libwebsockets' libuv plugin asks for POLLOUT with uv_poll_start() each
 * time a connection has something to send and drops it again after the
 * WRITEABLE callback. libuv 1.44 (Debian 12) implements every such change
 * as stop + start: an immediate EPOLL_CTL_DEL and a deferred EPOLL_CTL_ADD
 * (libuv/libuv#2201), so a listener sent one frame costs four epoll_ctl
 * calls beside its send: 3.94 per send measured with 1,000 listeners, a
 * third of the loop thread's time (perf, issue 9). With this file: 1.99,
 * and the daemon's CPU in that run 0.91 -> 0.67 of a core.
 *
 * socket_events.c defines uv_poll_start() in the executable, ahead of
 * libuv's, and for an owned socket comes here: for a poll handle that is
 * active and registered with epoll as it stands, it changes the registration in place with one EPOLL_CTL_MOD and
 * updates the watcher's two event masks as libuv itself would once its
 * queued change was applied; anything else (a first start, a handle with a
 * change pending, a libuv other than 1.44) goes to libuv's own uv_poll_start. The
 * executable exports the symbol (meson: --export-dynamic-symbol) so that
 * the plugin, a shared object, binds to it. AVATAR_POLL_MODIFY=0 in the
 * environment turns it off (every call goes to libuv), for comparisons.
 * Only sockets registered with socket_events.h (the WebSocket context's)
 * are touched; every other uv_poll_start call goes to libuv unchanged.
 * Part of server/net/'s seam: outside net/ and its tests use
 * socket_events.h. Loop thread only, like every libuv call.
 */
#ifndef AVD_POLL_MODIFY_H
#define AVD_POLL_MODIFY_H

#include <uv.h>

typedef struct avd_poll_modify_stats {
    unsigned long modified;  /* changes made in place (one EPOLL_CTL_MOD) */
    unsigned long unchanged; /* calls asking for the events already registered: none */
    unsigned long passed;    /* calls handed to libuv's uv_poll_start */
    unsigned long foreign;   /* calls for sockets not owned (socket_events.h): libuv's */
} avd_poll_modify_stats;

avd_poll_modify_stats avd_poll_modify_get_stats(void);
/* Whether changes are made in place: off if AVATAR_POLL_MODIFY=0 or this
 * libuv is not the one the in-place change was checked against (1.44). */
int avd_poll_modify_enabled(void);
/* Why it is off (static text), NULL when on. */
const char *avd_poll_modify_off_reason(void);
/* uv_poll_start() without write_first.c: the change goes to epoll now (in
 * place when it can). */
int avd_poll_start_epoll(uv_poll_t *h, int events, uv_poll_cb cb);
/* libuv's own uv_poll_start (for the sockets the seam does not own). */
int avd_poll_libuv_start(uv_poll_t *h, int events, uv_poll_cb cb);
/* Whether the request only adds POLLOUT to h, registered as it stands
 * without it (poll_modify on): write_first.c may take it. */
int avd_poll_adds_pollout(const uv_poll_t *h, int events);

#endif
