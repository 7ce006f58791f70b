/* cluster: rooms shared by several daemons (nodes) over Redis pub/sub, so a
 * room's speakers and listeners can be spread over many machines.
 *
 * Each speaker is served by the node it connected to: its controller runs
 * there. That node publishes the avatar's joined/left/speaking and gesture
 * events on the room's channel (avatar:room:NAME); every node with the room
 * subscribes and relays them to its own listeners as if the avatar were
 * local (a *remote* avatar: owner NULL). Avatar ids carry the node's 10-bit
 * id in their high bits, so ids never collide across nodes, and a listener on
 * any node sees the same id and start times for the same event. Voice relay
 * stays node-local (listeners on other nodes get gestures, not audio).
 *
 * State for late joiners: the latest state per avatar is kept in a Redis hash
 * per room (avatar:state:NAME, refreshed expiry); a node reads it when it
 * subscribes, and mirrors the channel afterwards, so `welcome` stays
 * synchronous. Every second each node refreshes its presence key
 * (avatar:presence:NODE, with its load, expiring after presence_ttl_s) and
 * publishes a roster of its avatars per room; a node whose presence key is
 * gone, or whose avatar no roster has named for presence_ttl_s, has those
 * avatars announced as left.
 *
 * Faults: a lost Redis connection is retried with exponential backoff on the
 * loop (never blocking it); meanwhile local rooms go on and remote avatars
 * freeze; when Redis is back each node rewrites its state and rosters, and
 * remote avatars resume. Times on the wire are the nodes' Unix-epoch clocks
 * (clock.h): nodes on several machines need NTP-synced clocks.
 *
 * Everything here runs on the loop thread. With no cluster config none of it
 * runs: rooms have no hooks.
 */
#ifndef AVD_CLUSTER_H
#define AVD_CLUSTER_H

#include <uv.h>

#include "av_error.h"
#include "config.h"
#include "room.h"

/* An avatar id: node id (10 bits) << 22 | the node's own counter (22 bits). */
#define AVD_CLUSTER_LOCAL_BITS AVD_ROOM_LOCAL_BITS

typedef struct avd_cluster avd_cluster;

/* Starts connecting (in the background) to cfg's Redis. */
avd_cluster *avd_cluster_start(uv_loop_t *loop, const avd_cluster_config *cfg, av_error *err);
/* Remote events are queued in their room's flush lanes like local ones;
 * `fn` is then called (on the loop) to send them on the lanes' schedule
 * (dispatch.h, run by server.c). Without it they go out at once. */
void avd_cluster_on_events(avd_cluster *c, void (*fn)(void *ud), void *ud);
/* Shares a room with the cluster: subscribes to it and reads its state. */
int avd_cluster_attach(avd_cluster *c, avd_room *r);
/* At shutdown, on the loop: says goodbye, closes the connections and timers. */
void avd_cluster_stop(avd_cluster *c);
/* After the loop has ended. */
void avd_cluster_free(avd_cluster *c);

/* A room's local avatars reach the cluster through the room's hooks
 * (room.h, avd_room_set_hooks), which attach sets: nothing here is called
 * by room.c, and nothing here reads a room's members. */

#endif
