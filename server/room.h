/* room: a room's members and avatars, and broadcasting to them.
 *
 * A room has one controller (its resources), the sessions in it (listeners
 * and speakers, in one list), and one avatar per speaker with its current
 * segment, so a late joiner's `welcome` carries the whole room. Everything
 * here runs on the loop thread and is owned by it.
 */
#ifndef AVD_ROOM_H
#define AVD_ROOM_H

#include <stdint.h>

#include "av_proto.h"
#include "event_lanes.h"
#include "keywords.h"
#include "resources.h"

typedef struct avd_session avd_session;

typedef struct avd_avatar {
    uint32_t id;
    char name[AVP_NAME_MAX + 1];
    int speaking;
    uint64_t last_audio_mono_us; /* avd_mono_us of its last packet: the speaking timeout */
    int has_state;
    uint32_t segment, frame;
    uint64_t start_us;
    avd_session *owner;       /* NULL: a remote avatar, served by another node (cluster.h) */
    uint64_t seen_us;         /* remote avatars: last word from their node */
} avd_avatar;

struct avd_cluster_room;

typedef struct avd_room {
    char *name;
    char *library_url;        /* "/library/NAME/" */
    avd_resources *res;
    int voice_relay;
    int created;              /* created on first join (default_room), not from the config */
    int retired;              /* gone from the config on a reload: no joins, freed when empty */
    avd_room_keywords *keywords; /* spotted in its voices (NULL: none) */
    avd_session *members;     /* doubly linked through avd_session.prev/next */
    int nmembers;
    avd_session *listeners;   /* the members that receive the room (lprev/lnext): */
    int nlisteners;           /* broadcasts walk these only, never the speakers */
    int ntelemetry;           /* listeners that asked for telemetry */
    avd_avatar **avatars;
    int navatars, cap;
    /* Events decided and not yet sent to every lane: the listeners are dealt
     * into AVD_LANES lanes as they join, and the server flushes one lane at a
     * time, spread over the batch period (server.c, event_lanes.h). */
    avd_lanes lanes;
    int next_lane;            /* the lane the server flushes next, */
    uint64_t next_lane_us;    /* and when (avd_mono_us) */
    unsigned lanes_dealt;     /* listeners given a lane so far */
    unsigned text_lanes;      /* lanes whose listeners have announcements queued, to be
                               * written at their next turn (a bit per lane) */
    /* cluster mode (cluster.h): NULL without it */
    struct avd_cluster_room *cl;
    uint32_t id_high;         /* the node's bits in every avatar id made here */
} avd_room;

avd_room *avd_room_new(const char *name, avd_resources *res, int voice_relay);
void avd_room_free(avd_room *r);

void avd_room_join(avd_room *r, avd_session *s);
void avd_room_leave(avd_room *r, avd_session *s);
avd_avatar *avd_room_add_avatar(avd_room *r, const char *name, avd_session *owner);
void avd_room_remove_avatar(avd_room *r, avd_avatar *a);
avd_avatar *avd_room_find_avatar(avd_room *r, const char *name);
avd_avatar *avd_room_avatar_by_id(avd_room *r, uint32_t id);

/* An avatar's joined/left/speaking, told to the room's listeners (and, for
 * a local avatar in cluster mode, to the other nodes). joined skips `except`;
 * left also removes and frees the avatar. */
void avd_room_announce_joined(avd_room *r, avd_avatar *a, const avd_session *except);
void avd_room_announce_left(avd_room *r, avd_avatar *a);
void avd_room_announce_speaking(avd_room *r, avd_avatar *a, int speaking, uint64_t time);

/* Queues an event for the room's next flush and records it as the avatar's state. */
void avd_room_event(avd_room *r, avd_avatar *a, const avp_event *ev);
/* Sends the listeners of the lanes in `lanes` (a bit per lane) the queued
 * events they have not had, as one frame. */
void avd_room_flush_lanes(avd_room *r, unsigned lanes);
/* Whether the room has events or announcements waiting for lane turns (the
 * server's flush timer is then armed). */
static inline int avd_room_pending(const avd_room *r) { return r->lanes.n || r->text_lanes; }
/* Every lane at once (and the cluster's outbox). */
void avd_room_flush(avd_room *r);
/* Forgets the queued events unsent (a reload's new library makes them stale). */
void avd_room_drop_pending(avd_room *r);
/* The latest event of every avatar, as one encoded events frame (malloc'd). */
uint8_t *avd_room_snapshot(const avd_room *r, size_t *len);

/* Sends bytes to every listening member but `except`. */
void avd_room_broadcast(avd_room *r, const void *data, size_t len, int binary, int is_events,
                        const avd_session *except);
/* Same for a JSON text message. */
void avd_room_broadcast_text(avd_room *r, const char *text, const avd_session *except);

#endif
