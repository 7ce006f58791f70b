/* room: a room's members and avatars, and broadcasting to them.
 *
 * A room has one controller (its resources), the sessions in it (listeners
 * and speakers, in one list), and one avatar per speaker with its current
 * segment, so a late joiner's `welcome` carries the whole room. avd_room
 * is opaque (its struct is room.c's). Its
 * members are reached only through the member interface (member.h), and
 * the cluster only through the room's hooks, so a room works, and is
 * tested, on its own (tests/unit/test_room.c). Everything here runs on the
 * loop thread and is owned by it.
 */
#ifndef AVD_ROOM_H
#define AVD_ROOM_H

#include <stdint.h>

#include "av_proto.h"
#include "event_lanes.h"
#include "keywords.h"
#include "member.h"
#include "resources.h"

typedef struct avd_session avd_session;

/* An avatar id in a room shared by nodes (cluster.h): the node's id above
 * AVD_ROOM_LOCAL_BITS, the node's own counter below. */
#define AVD_ROOM_LOCAL_BITS 22
#define AVD_ROOM_LOCAL_MASK ((1u << AVD_ROOM_LOCAL_BITS) - 1u)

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

/* What a room tells whoever shares it beyond this daemon (cluster.c) about
 * its local avatars; every hook is given the ud it was set with. */
typedef struct avd_room_hooks {
    void (*joined)(void *ud, const avd_avatar *a);
    void (*left)(void *ud, const avd_avatar *a);
    void (*speaking)(void *ud, const avd_avatar *a, uint64_t time);
    void (*event)(void *ud, const avp_event *ev);
    void (*flush)(void *ud);                /* after the room's lanes were sent */
    void (*voice)(void *ud, const uint8_t *frame, size_t len); /* a relay frame (0x82) */
} avd_room_hooks;

/* A room is opaque: what others read or change of it goes through the
 * calls below. */
typedef struct avd_room avd_room;

avd_room *avd_room_new(const char *name, avd_resources *res, int voice_relay);
void avd_room_free(avd_room *r);

/* Shares the room beyond this daemon: hooks for its local avatars, and
 * id_high, the node's bits in every avatar id made here from now on. */
void avd_room_set_hooks(avd_room *r, const avd_room_hooks *hooks, void *ud, uint32_t id_high);
/* The hooks set with ud go (ids keep their node's bits). */
void avd_room_clear_hooks(avd_room *r, const void *ud);
/* Whether anyone beyond this daemon hears the room (voice is relayed then). */
int avd_room_shared(const avd_room *r);

/* The room's avatars (0 .. navatars-1; removing one moves the last into
 * its place), its listener count, and whether events wait for lanes. */
int avd_room_navatars(const avd_room *r);
avd_avatar *avd_room_avatar(const avd_room *r, int i);
int avd_room_nlisteners(const avd_room *r);
int avd_room_nmembers(const avd_room *r);
int avd_room_ntelemetry(const avd_room *r);   /* listeners that asked for telemetry */
int avd_room_events_waiting(const avd_room *r);

/* What the room is: its name, its files (resources.h; a reload switches
 * them), its keywords (keywords.h; NULL: none), the URL of its library,
 * whether it relays voices, was created on a join (default_room) rather than
 * by the config, or is retired (gone from the config: no joins, freed when
 * empty). The setters take what they are given (res: a reference, keywords
 * and url: owned); only the url's setter frees the old one (a reload moves
 * the old resources and keywords on itself). */
const char *avd_room_name(const avd_room *r);
avd_resources *avd_room_res(const avd_room *r);
void avd_room_set_res(avd_room *r, avd_resources *res);
avd_room_keywords *avd_room_keywords_get(const avd_room *r);
void avd_room_set_keywords(avd_room *r, avd_room_keywords *k);
const char *avd_room_library_url(const avd_room *r);
void avd_room_set_library_url(avd_room *r, char *url);
int avd_room_voice_relay(const avd_room *r);
void avd_room_set_voice_relay(avd_room *r, int relay);
int avd_room_created(const avd_room *r);
void avd_room_set_created(avd_room *r, int created);
int avd_room_retired(const avd_room *r);
void avd_room_set_retired(avd_room *r, int retired);

/* m->listener and m->telemetry are read here: set them before. */
void avd_room_join(avd_room *r, avd_member *m);
void avd_room_leave(avd_room *r, avd_member *m);
avd_avatar *avd_room_add_avatar(avd_room *r, const char *name, avd_session *owner);
void avd_room_remove_avatar(avd_room *r, avd_avatar *a);
avd_avatar *avd_room_find_avatar(avd_room *r, const char *name);
avd_avatar *avd_room_avatar_by_id(avd_room *r, uint32_t id);

/* An avatar's joined/left/speaking, told to the room's listeners (and, for
 * a local avatar in cluster mode, to the other nodes). joined skips `except`;
 * left also removes and frees the avatar. */
void avd_room_announce_joined(avd_room *r, avd_avatar *a, const avd_member *except);
void avd_room_announce_left(avd_room *r, avd_avatar *a);
void avd_room_announce_speaking(avd_room *r, avd_avatar *a, int speaking, uint64_t time);
/* Keyword spotting's room side: a's word `word` (of r->keywords), spotted
 * from start_us to end_us on the server clock, as a `keyword` message. */
void avd_room_announce_keyword(avd_room *r, const avd_avatar *a, int word, uint64_t start_us,
                               uint64_t end_us);

/* 1 if an event decided with res must not go out in the room any more
 * (a reload replaced its library here); counts it. */
int avd_room_stale(const avd_room *r, const avd_resources *res);
/* Queues an event for the room's next flush and records it as the avatar's state. */
void avd_room_event(avd_room *r, avd_avatar *a, const avp_event *ev);
/* Sends the listeners of the lanes in `lanes` (a bit per lane) the queued
 * events they have not had, as one frame. */
void avd_room_flush_lanes(avd_room *r, unsigned lanes);
/* Whether the room has events or announcements waiting for lane turns (the
 * server's flush timer is then armed). */
int avd_room_pending(const avd_room *r);
/* The lanes' turns (dispatch.h paces them): flushes every lane whose turn
 * has come by `now` (avd_mono_us), one turn every step_us; a room idle for
 * a whole period flushes every lane at once. Returns when the next turn is
 * due, or UINT64_MAX when nothing waits. */
uint64_t avd_room_flush_turns(avd_room *r, uint64_t step_us, uint64_t now);
/* Every lane at once (and the cluster's outbox). */
void avd_room_flush(avd_room *r);
/* Forgets the queued events unsent (a reload's new library makes them stale). */
void avd_room_drop_pending(avd_room *r);
/* The latest event of every avatar, as one encoded events frame (malloc'd). */
uint8_t *avd_room_snapshot(const avd_room *r, size_t *len);

/* Sends bytes to every listening member but `except`; how many. */
int avd_room_broadcast(avd_room *r, const void *data, size_t len, int binary, int is_events,
                       const avd_member *except);
/* Same for a JSON text message. */
void avd_room_broadcast_text(avd_room *r, const char *text, const avd_member *except);
/* A telemetry frame, to the listeners that asked for telemetry. */
void avd_room_broadcast_telemetry(avd_room *r, const void *data, size_t len);
/* A local speaker's relay frame (0x82): to every listener but `except`
 * (the speaker), and beyond this daemon (hooks->voice). */
void avd_room_relay_voice(avd_room *r, const uint8_t *frame, size_t len, const avd_member *except);

#endif
