/* socket_events: the one seam between the daemon's WebSocket sockets and
 * libuv's epoll bookkeeping — poll_modify (a socket's event change as one
 * epoll_ctl) and write_first (POLLOUT presumed, checked with one poll() per
 * loop turn). Everything outside server/net/ uses only this header.
 *
 * Both replace what libuv does for uv_poll_start(): poll_modify.c defines
 * uv_poll_start() in the executable, ahead of libuv's, for the whole
 * process, and reads libuv's private watcher fields. So they are
 *   - owned: they act only on the sockets registered here (the
 *     libwebsockets context's: its libuv plugin makes each socket's
 *     uv_poll_t with data = the wsi, and the daemon registers every wsi at
 *     LWS_CALLBACK_WSI_CREATE, `avatar loadtest` each connection it makes;
 *     lws's listening socket and wake-up pipe are recognised by the one I/O
 *     callback lws starts all its handles with). Any other uv_poll_t —
 *     hiredis's libuv adapter in cluster mode — goes to libuv's own
 *     uv_poll_start untouched;
 *   - gated: on only with the libuv they were checked against (1.44,
 *     Debian 12's) and unless AVATAR_POLL_MODIFY=0 / AVATAR_WRITE_FIRST=0;
 *   - loud: avd_sockev_describe() says which is on and, if off, why; the
 *     daemon logs it at start-up and /metrics exports it
 *     (avatar_socket_seam{part=...}).
 * On another libuv both are off: correct, but the 1,000-listener CPU about
 * doubles (README.md, "libuv and the socket seam", says where the upstream
 * fix would go). Loop thread only, like every libuv call.
 */
#ifndef AVD_SOCKET_EVENTS_H
#define AVD_SOCKET_EVENTS_H

#include <stddef.h>
#include <uv.h>

/* Starts write_first on `loop` if it is on (one loop per process). */
void avd_sockev_start(uv_loop_t *loop);
/* Gives the waiting POLLOUT requests to epoll and closes write_first's
 * handles (the loop runs once more for their close callbacks). */
void avd_sockev_stop(void);

/* A socket the seam may act on: `owner` is what its uv_poll_t's data holds
 * (for libwebsockets, the wsi). Unregistered before the owner is freed. */
void avd_sockev_own(const void *owner);
void avd_sockev_disown(const void *owner);
/* Whether h belongs to a registered owner (h->data is compared, never
 * dereferenced: a foreign handle's data may be anything). */
int avd_sockev_owned(const uv_poll_t *h);

/* Which parts are on: 1 or 0, and for an off part its reason (static). */
typedef struct avd_sockev_state {
    int poll_modify, write_first;
    const char *poll_modify_off, *write_first_off; /* NULL when on */
} avd_sockev_state;
avd_sockev_state avd_sockev_get_state(void);
/* One line for the start-up log: "poll_modify on, write_first off (why)". */
void avd_sockev_describe(char *buf, size_t size);

/* What they did (loop thread), for /metrics. */
typedef struct avd_sockev_stats {
    unsigned long modified, unchanged, passed; /* poll_modify (poll_modify.h) */
    unsigned long foreign;                     /* uv_poll_start calls on sockets not owned */
    unsigned long presumed, writable, not_writable, forgotten; /* write_first.h */
} avd_sockev_stats;
avd_sockev_stats avd_sockev_get_stats(void);

#endif
