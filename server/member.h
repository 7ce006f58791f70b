/* member: what a room needs of the clients in it, and nothing more.
 *
 * A room broadcasts to its members without knowing what they are: each is
 * an avd_member with three operations — queue a message (written at the
 * member's next turn), kick (write what is queued now), listens (whether it
 * receives the room at all now: a listener after its hello, not closing).
 * The room keeps its members and listeners in lists through the links here
 * and deals each listener a flush lane. A WebSocket session embeds one
 * (session.h); the unit tests use their own (tests/unit/test_room.c), so
 * a room is tested without a daemon. Loop thread only, like the room.
 */
#ifndef AVD_MEMBER_H
#define AVD_MEMBER_H

#include <stddef.h>

typedef struct avd_member avd_member;

typedef struct avd_member_ops {
    /* A copy of the message goes into the member's queue. */
    void (*queue)(avd_member *m, const void *data, size_t len, int binary, int is_events);
    /* What is queued is to be written now. */
    void (*kick)(avd_member *m);
    int (*listens)(const avd_member *m);
} avd_member_ops;

struct avd_member {
    const avd_member_ops *ops;
    int listener;               /* receives the room (set before joining) */
    int telemetry;              /* ... and its telemetry (set before joining) */
    /* the room's, while a member */
    avd_member *prev, *next;    /* every member */
    avd_member *lprev, *lnext;  /* the listeners: broadcasts walk these only */
    int lane;                   /* listeners: the room's flush lane (room.h) */
};

#endif
