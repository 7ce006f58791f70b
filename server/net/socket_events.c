/* socket_events: the seam's switch, its owners and its account (see
 * socket_events.h).
 *
 * uv_poll_start() is defined here, in the executable: it is the one entry
 * every caller in the process reaches (libwebsockets' libuv plugin, a
 * shared object, binds to it through --export-dynamic-symbol; hiredis's
 * libuv adapter, compiled into cluster.c, by the static link). A socket
 * whose handle's data is not a registered owner goes straight to libuv's
 * own function; an owned one to write_first (a POLLOUT request it can
 * presume) or poll_modify (the change to epoll, in place when it can).
 *
 * The owners are kept as a set of pointers (open addressing, linear
 * probing, tombstones), looked up once per uv_poll_start: a thousand
 * listeners make a few thousand calls a second.
 */
#include "socket_events.h"
#include "poll_modify.h"
#include "write_first.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#define GONE ((const void *)1) /* a slot whose owner left: probing goes on past it */

static struct {
    const void **slot;
    size_t cap, used; /* used: owners and tombstones (the table grows on it) */
} owners;

static size_t hash(const void *p, size_t cap)
{
    uint64_t x = (uint64_t)(uintptr_t)p * 0x9E3779B97F4A7C15ull;
    return (size_t)(x >> 17) & (cap - 1);
}

static void put(const void *p)
{
    size_t i = hash(p, owners.cap);
    while (owners.slot[i] && owners.slot[i] != GONE && owners.slot[i] != p)
        i = (i + 1) & (owners.cap - 1);
    if (!owners.slot[i])
        owners.used++;
    owners.slot[i] = p;
}

/* Doubles (or cleans) the table when it is over half full; -1 when out of memory. */
static int make_room(void)
{
    if (owners.cap && (owners.used + 1) * 2 <= owners.cap)
        return 0;
    size_t live = 0;
    for (size_t i = 0; i < owners.cap; i++)
        live += owners.slot[i] && owners.slot[i] != GONE;
    size_t cap = owners.cap ? owners.cap : 256;
    while ((live + 1) * 2 > cap / 2)
        cap *= 2;
    const void **old = owners.slot;
    size_t oldcap = owners.cap;
    owners.slot = calloc(cap, sizeof *owners.slot);
    if (!owners.slot) {
        owners.slot = old;
        return -1;
    }
    owners.cap = cap;
    owners.used = 0;
    for (size_t i = 0; i < oldcap; i++)
        if (old[i] && old[i] != GONE)
            put(old[i]);
    free(old);
    return 0;
}

/* The slot holding p, or NULL. */
static const void **find(const void *p)
{
    if (!owners.cap || !p || p == GONE)
        return NULL;
    for (size_t i = hash(p, owners.cap);; i = (i + 1) & (owners.cap - 1)) {
        if (!owners.slot[i])
            return NULL;
        if (owners.slot[i] == p)
            return &owners.slot[i];
    }
}

void avd_sockev_own(const void *owner)
{
    if (owner && owner != GONE && !find(owner) && make_room() == 0)
        put(owner); /* out of memory: the socket is left to libuv, which is correct */
}

void avd_sockev_disown(const void *owner)
{
    const void **s = find(owner);
    if (s)
        *s = GONE;
}

int avd_sockev_owned(const uv_poll_t *h)
{
    return find(h->data) != NULL;
}

/* The callback the owners' handles are started with (libwebsockets' one
 * I/O callback): lws's own listening socket and wake-up pipe, which have
 * no wsi of their own that the daemon sees created, are started with it
 * too, so they are the context's as well. A foreign library's handles
 * (hiredis's adapter) have callbacks of their own. */
static uv_poll_cb owners_cb;

static int owned_start(const uv_poll_t *h, uv_poll_cb cb)
{
    if (avd_sockev_owned(h)) {
        owners_cb = cb;
        return 1;
    }
    return cb && cb == owners_cb;
}

int uv_poll_start(uv_poll_t *h, int events, uv_poll_cb cb)
{
    if (!owned_start(h, cb))
        return avd_poll_libuv_start(h, events, cb);
    /* A request that only adds POLLOUT to a socket registered for reading
     * may be answered without epoll; anything else voids a request of the
     * handle's that is still waiting there. */
    if (avd_poll_adds_pollout(h, events) && avd_write_first_take(h, events, cb))
        return 0;
    avd_write_first_forget(h);
    return avd_poll_start_epoll(h, events, cb);
}

void avd_sockev_start(uv_loop_t *loop)
{
    avd_write_first_start(loop); /* off (-1) is fine: POLLOUT from epoll then */
}

void avd_sockev_stop(void)
{
    avd_write_first_stop();
}

avd_sockev_state avd_sockev_get_state(void)
{
    avd_sockev_state s = {.poll_modify_off = avd_poll_modify_off_reason(),
                          .write_first_off = avd_write_first_off_reason()};
    s.poll_modify = s.poll_modify_off == NULL;
    s.write_first = s.write_first_off == NULL;
    return s;
}

void avd_sockev_describe(char *buf, size_t size)
{
    avd_sockev_state s = avd_sockev_get_state();
    snprintf(buf, size, "poll_modify %s%s%s%s, write_first %s%s%s%s",
             s.poll_modify ? "on" : "off", s.poll_modify ? "" : " (", s.poll_modify ? "" : s.poll_modify_off,
             s.poll_modify ? "" : ")", s.write_first ? "on" : "off", s.write_first ? "" : " (",
             s.write_first ? "" : s.write_first_off, s.write_first ? "" : ")");
}

avd_sockev_stats avd_sockev_get_stats(void)
{
    avd_poll_modify_stats pm = avd_poll_modify_get_stats();
    avd_write_first_stats wf = avd_write_first_get_stats();
    return (avd_sockev_stats){.modified = pm.modified, .unchanged = pm.unchanged,
                              .passed = pm.passed, .foreign = pm.foreign,
                              .presumed = wf.presumed, .writable = wf.writable,
                              .not_writable = wf.not_writable, .forgotten = wf.forgotten};
}
