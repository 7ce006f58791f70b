/* room: members, avatars and broadcast (see room.h). */
#include "room.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"

#include "av_proto_msg.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct avd_room {
    char *name;
    char *library_url;        /* "/library/NAME/" */
    avd_resources *res;
    int voice_relay;
    int created;              /* created on first join (default_room), not from the config */
    int retired;              /* gone from the config on a reload: no joins, freed when empty */
    avd_room_keywords *keywords; /* spotted in its voices (NULL: none) */
    avd_member *members;      /* doubly linked through avd_member.prev/next */
    int nmembers;
    avd_member *listeners;    /* the members that receive the room (lprev/lnext): */
    int nlisteners;           /* broadcasts walk these only, never the speakers */
    int ntelemetry;           /* listeners that asked for telemetry */
    avd_avatar **avatars;
    int navatars, cap;
    /* Events decided and not yet sent to every lane: the listeners are dealt
     * into AVD_LANES lanes as they join, and the lanes take turns, spread
     * over the batch period (avd_room_flush_turns, paced by dispatch.c). */
    avd_lanes lanes;
    int next_lane;            /* the lane whose turn is next, */
    uint64_t next_lane_us;    /* and when (avd_mono_us) */
    unsigned lanes_dealt;     /* listeners given a lane so far */
    unsigned text_lanes;      /* lanes whose listeners have announcements queued, to be
                               * written at their next turn (a bit per lane) */
    /* shared beyond this daemon (cluster.h): hooks NULL without it */
    const avd_room_hooks *hooks;
    void *hooks_ud;
    uint32_t id_high;         /* the node's bits in every avatar id made here */
};

/* ==== What it is ==== */

const char *avd_room_name(const avd_room *r) { return r->name; }
avd_resources *avd_room_res(const avd_room *r) { return r->res; }
void avd_room_set_res(avd_room *r, avd_resources *res) { r->res = res; }
avd_room_keywords *avd_room_keywords_get(const avd_room *r) { return r->keywords; }
void avd_room_set_keywords(avd_room *r, avd_room_keywords *k) { r->keywords = k; }
const char *avd_room_library_url(const avd_room *r) { return r->library_url; }
void avd_room_set_library_url(avd_room *r, char *url)
{
    free(r->library_url);
    r->library_url = url;
}
int avd_room_voice_relay(const avd_room *r) { return r->voice_relay; }
void avd_room_set_voice_relay(avd_room *r, int relay) { r->voice_relay = relay; }
int avd_room_created(const avd_room *r) { return r->created; }
void avd_room_set_created(avd_room *r, int created) { r->created = created; }
int avd_room_retired(const avd_room *r) { return r->retired; }
void avd_room_set_retired(avd_room *r, int retired) { r->retired = retired; }
int avd_room_navatars(const avd_room *r) { return r->navatars; }
avd_avatar *avd_room_avatar(const avd_room *r, int i) { return r->avatars[i]; }
int avd_room_nlisteners(const avd_room *r) { return r->nlisteners; }
int avd_room_nmembers(const avd_room *r) { return r->nmembers; }
int avd_room_ntelemetry(const avd_room *r) { return r->ntelemetry; }
int avd_room_events_waiting(const avd_room *r) { return r->lanes.n != 0; }
int avd_room_pending(const avd_room *r) { return r->lanes.n || r->text_lanes; }
int avd_room_shared(const avd_room *r) { return r->hooks != NULL; }

avd_room *avd_room_new(const char *name, avd_resources *res, int voice_relay)
{
    avd_room *r = calloc(1, sizeof *r);
    if (!r)
        return NULL;
    r->name = strdup(name);
    size_t n = strlen(name) + 16;
    r->library_url = malloc(n);
    if (!r->name || !r->library_url) {
        free(r->name);
        free(r->library_url);
        free(r);
        return NULL;
    }
    snprintf(r->library_url, n, "/library/%s/", name);
    r->res = res;
    r->voice_relay = voice_relay;
    atomic_fetch_add(&avd_stats.rooms, 1);
    return r;
}

void avd_room_free(avd_room *r)
{
    if (!r)
        return;
    for (int i = 0; i < r->navatars; i++)
        free(r->avatars[i]);
    free(r->avatars);
    avd_lanes_free(&r->lanes);
    free(r->name);
    free(r->library_url);
    avd_resources_put(r->res);
    avd_keywords_room_free(r->keywords);
    atomic_fetch_sub(&avd_stats.rooms, 1);
    free(r);
}

/* ==== Members and avatars ==== */

void avd_room_set_hooks(avd_room *r, const avd_room_hooks *hooks, void *ud, uint32_t id_high)
{
    r->hooks = hooks;
    r->hooks_ud = ud;
    r->id_high = id_high;
}

void avd_room_clear_hooks(avd_room *r, const void *ud)
{
    if (r->hooks_ud == ud) {
        r->hooks = NULL;
        r->hooks_ud = NULL;
    }
}

#define HOOK(r, name, ...) \
    do { \
        if ((r)->hooks && (r)->hooks->name) \
            (r)->hooks->name((r)->hooks_ud, __VA_ARGS__); \
    } while (0)

void avd_room_join(avd_room *r, avd_member *m)
{
    m->prev = NULL;
    m->next = r->members;
    if (r->members)
        r->members->prev = m;
    r->members = m;
    r->nmembers++;
    if (m->listener) {
        m->lane = (int)(r->lanes_dealt++ % AVD_LANES);
        r->ntelemetry += m->telemetry != 0;
        m->lprev = NULL;
        m->lnext = r->listeners;
        if (r->listeners)
            r->listeners->lprev = m;
        r->listeners = m;
        r->nlisteners++;
    }
}

void avd_room_leave(avd_room *r, avd_member *m)
{
    if (m->prev)
        m->prev->next = m->next;
    else if (r->members == m)
        r->members = m->next;
    if (m->next)
        m->next->prev = m->prev;
    m->prev = m->next = NULL;
    if (m->listener) {
        if (m->lprev)
            m->lprev->lnext = m->lnext;
        else if (r->listeners == m)
            r->listeners = m->lnext;
        if (m->lnext)
            m->lnext->lprev = m->lprev;
        m->lprev = m->lnext = NULL;
        r->nlisteners--;
        r->ntelemetry -= m->telemetry != 0;
    }
    r->nmembers--;
}

avd_avatar *avd_room_find_avatar(avd_room *r, const char *name)
{
    for (int i = 0; i < r->navatars; i++)
        if (strcmp(r->avatars[i]->name, name) == 0)
            return r->avatars[i];
    return NULL;
}

avd_avatar *avd_room_avatar_by_id(avd_room *r, uint32_t id)
{
    for (int i = 0; i < r->navatars; i++)
        if (r->avatars[i]->id == id)
            return r->avatars[i];
    return NULL;
}

avd_avatar *avd_room_add_avatar(avd_room *r, const char *name, avd_session *owner)
{
    if (r->navatars == r->cap) {
        int cap = r->cap ? r->cap * 2 : 16;
        avd_avatar **a = realloc(r->avatars, (size_t)cap * sizeof *a);
        if (!a)
            return NULL;
        r->avatars = a;
        r->cap = cap;
    }
    avd_avatar *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    static uint32_t next_id = 1; /* unique in the daemon run (PROTOCOL.md) */
    uint32_t id = next_id++;
    /* In a cluster the node's bits make it unique among the nodes too. */
    a->id = r->id_high ? r->id_high | (id & AVD_ROOM_LOCAL_MASK) : id;
    snprintf(a->name, sizeof a->name, "%s", name);
    a->owner = owner;
    r->avatars[r->navatars++] = a;
    return a;
}

void avd_room_remove_avatar(avd_room *r, avd_avatar *a)
{
    for (int i = 0; i < r->navatars; i++)
        if (r->avatars[i] == a) {
            r->avatars[i] = r->avatars[--r->navatars];
            break;
        }
    /* Drop its undelivered events: its id will never be reused. */
    avd_lanes_remove_avatar(&r->lanes, a->id);
    free(a);
}

static void broadcast_msg(avd_room *r, const avp_msg *m, const avd_member *except)
{
    avp_error e;
    char *text = avp_msg_dump(m, &e);
    if (text)
        avd_room_broadcast_text(r, text, except);
    free(text);
}

void avd_room_announce_joined(avd_room *r, avd_avatar *a, const avd_member *except)
{
    avp_msg m = {.type = AVP_MSG_JOINED};
    m.joined.avatar = (avp_avatar){.id = a->id, .name = a->name, .speaking = a->speaking,
                                   .has_state = a->has_state, .segment = a->segment,
                                   .frame = a->frame, .start_time = a->start_us};
    broadcast_msg(r, &m, except);
    if (a->owner)
        HOOK(r, joined, a);
}

void avd_room_announce_left(avd_room *r, avd_avatar *a)
{
    if (a->owner)
        HOOK(r, left, a);
    avp_msg m = {.type = AVP_MSG_LEFT};
    m.left.avatar = a->id;
    avd_room_remove_avatar(r, a);
    broadcast_msg(r, &m, NULL);
}

void avd_room_announce_speaking(avd_room *r, avd_avatar *a, int speaking, uint64_t time)
{
    a->speaking = speaking;
    avp_msg m = {.type = AVP_MSG_SPEAKING};
    m.speaking = (avp_speaking){.avatar = a->id, .speaking = speaking, .time = time};
    broadcast_msg(r, &m, NULL);
    if (a->owner)
        HOOK(r, speaking, a, time);
}

void avd_room_announce_keyword(avd_room *r, const avd_avatar *a, int word, uint64_t start_us,
                               uint64_t end_us)
{
    const avd_room_keywords *k = r->keywords;
    if (!k || word < 0 || word >= k->n)
        return;
    avp_msg m = {.type = AVP_MSG_KEYWORD};
    m.keyword = (avp_keyword){.avatar = a->id, .word = k->names[word], .time = start_us,
                              .end_time = end_us};
    avp_error e;
    char *text = avp_msg_dump(&m, &e);
    if (text)
        avd_room_broadcast_text(r, text, NULL);
    else
        avd_error("keyword message for room '%s': %s", r->name, e.msg);
    free(text);
    atomic_fetch_add(&avd_stats.keywords, 1);
}

/* ==== Events ==== */

int avd_room_stale(const avd_room *r, const avd_resources *res)
{
    if (!res || res == r->res || strcmp(res->library_hash, r->res->library_hash) == 0)
        return 0;
    atomic_fetch_add(&avd_stats.stale_events, 1);
    return 1;
}

void avd_room_event(avd_room *r, avd_avatar *a, const avp_event *ev)
{
    if (a->owner)
        HOOK(r, event, ev);
    a->has_state = 1;
    a->segment = ev->segment;
    a->frame = ev->frame;
    a->start_us = ev->start_time;
    if (avd_lanes_push(&r->lanes, ev, avd_mono_us()) != 0)
        atomic_fetch_add(&avd_stats.queue_drops, 1);
}

static uint8_t *encode_events(const avp_event *ev, int n, size_t *len)
{
    size_t size = avp_events_size((size_t)n);
    uint8_t *buf = malloc(size ? size : 1);
    avp_error err;
    if (!buf || avp_events_encode(ev, (size_t)n, buf, size, &err) != size) {
        free(buf);
        return NULL;
    }
    *len = size;
    return buf;
}

#define ALL_LANES ((1u << AVD_LANES) - 1)

/* Sends to the listening members in `lanes` (a bit per lane) but `except`,
 * or with `hold` only queues it for them (their lane turn writes it);
 * returns how many. */
static int broadcast_to(avd_room *r, unsigned lanes, const void *data, size_t len, int binary,
                        int is_events, const avd_member *except, int hold)
{
    int n = 0;
    for (avd_member *m = r->listeners; m; m = m->lnext)
        if ((lanes >> m->lane & 1) && m != except && m->ops->listens(m)) {
            m->ops->queue(m, data, len, binary, is_events);
            if (!hold)
                m->ops->kick(m);
            n++;
        }
    return n;
}

/* Sends the lanes in `group`, which all stand at lane's cursor, what lane
 * has not had; whether it sent them anything. */
static int send_unsent(avd_room *r, int lane, unsigned group)
{
    int from, n = avd_lanes_unsent(&r->lanes, lane, &from), sent = 0;
    if (n > 0)
        avd_hist_record(&avd_stats.batch_wait, (avd_mono_us() - r->lanes.at_us[from]) * 1e-6);
    for (int off = from; off < from + n; off += AVP_EVENTS_MAX) {
        int k = from + n - off < AVP_EVENTS_MAX ? from + n - off : AVP_EVENTS_MAX;
        size_t len;
        uint8_t *buf = encode_events(r->lanes.ev + off, k, &len);
        if (!buf)
            continue;
        int got = broadcast_to(r, group, buf, len, 1, 1, NULL, 0);
        atomic_fetch_add(&avd_stats.events_out, (unsigned long long)k * (unsigned long long)got);
        sent |= got > 0;
        free(buf);
    }
    return sent;
}

/* The held announcements of `lanes` are due: the lanes that were just sent
 * events have asked to write already (avd_session_send); the listeners of
 * the others are asked here. */
static void release_text(avd_room *r, unsigned lanes, unsigned sent)
{
    unsigned kick = r->text_lanes & lanes & ~sent;
    r->text_lanes &= ~lanes;
    if (!kick)
        return;
    for (avd_member *m = r->listeners; m; m = m->lnext)
        if (kick >> m->lane & 1)
            m->ops->kick(m);
}

/* Lanes at the same cursor (all of them, after a pause) are sent together:
 * one encoding and one walk over the listeners, not one per lane. */
void avd_room_flush_lanes(avd_room *r, unsigned lanes)
{
    unsigned due = lanes, sent = 0;
    while (lanes) {
        int first = __builtin_ctz(lanes);
        unsigned group = 0;
        for (int l = first; l < AVD_LANES; l++)
            if ((lanes >> l & 1) && r->lanes.sent[l] == r->lanes.sent[first])
                group |= 1u << l;
        if (send_unsent(r, first, group))
            sent |= group;
        for (int l = first; l < AVD_LANES; l++)
            if (group >> l & 1)
                avd_lanes_mark_sent(&r->lanes, l);
        lanes &= ~group;
    }
    release_text(r, due, sent);
    if (r->hooks && r->hooks->flush)
        r->hooks->flush(r->hooks_ud);
}

uint64_t avd_room_flush_turns(avd_room *r, uint64_t step, uint64_t now)
{
    if (!avd_room_pending(r))
        return UINT64_MAX;
    unsigned due = 0;
    for (int n = 0; n < AVD_LANES && now >= r->next_lane_us &&
                    (avd_lanes_waiting(&r->lanes, due) || (r->text_lanes & ~due));
         n++) {
        due |= 1u << r->next_lane;
        r->next_lane = (r->next_lane + 1) % AVD_LANES;
        r->next_lane_us += step;
    }
    if (due)
        avd_room_flush_lanes(r, due);
    if (now >= r->next_lane_us)
        r->next_lane_us = now + step; /* behind by a period (idle): the turns start again */
    return avd_room_pending(r) ? r->next_lane_us : UINT64_MAX;
}

void avd_room_drop_pending(avd_room *r)
{
    avd_lanes_drop_all(&r->lanes);
    release_text(r, ALL_LANES, 0); /* no turns to wait for now */
}

void avd_room_flush(avd_room *r)
{
    avd_room_flush_lanes(r, ALL_LANES);
}

uint8_t *avd_room_snapshot(const avd_room *r, size_t *len)
{
    avp_event *ev = calloc((size_t)(r->navatars ? r->navatars : 1), sizeof *ev);
    int n = 0;
    for (int i = 0; ev && i < r->navatars && n < AVP_EVENTS_MAX; i++) {
        const avd_avatar *a = r->avatars[i];
        if (!a->has_state)
            continue;
        ev[n++] = (avp_event){.avatar = a->id, .segment = a->segment, .frame = a->frame,
                              .start_time = a->start_us,
                              .flags = a->speaking ? AVP_EVENT_SPEAKING : 0};
    }
    uint8_t *buf = ev ? encode_events(ev, n, len) : NULL;
    free(ev);
    return buf;
}

/* ==== Broadcast ==== */

int avd_room_broadcast(avd_room *r, const void *data, size_t len, int binary, int is_events,
                       const avd_member *except)
{
    return broadcast_to(r, ALL_LANES, data, len, binary, is_events, except, 0);
}

void avd_room_broadcast_telemetry(avd_room *r, const void *data, size_t len)
{
    if (!r->ntelemetry)
        return; /* nobody asked: not a walk over a thousand listeners each time */
    for (avd_member *m = r->listeners; m; m = m->lnext)
        if (m->telemetry && m->ops->listens(m)) {
            m->ops->queue(m, data, len, 1, 0);
            m->ops->kick(m);
        }
}

void avd_room_relay_voice(avd_room *r, const uint8_t *frame, size_t len, const avd_member *except)
{
    HOOK(r, voice, frame, len); /* the room's listeners on other nodes */
    int n = avd_room_broadcast(r, frame, len, 1, 0, except);
    atomic_fetch_add(&avd_stats.relayed_frames, (unsigned long long)n);
}

/* While the room has events on their way (its lanes take turns, dispatch.c),
 * an announcement waits in each listener's queue for the listener's lane
 * turn and goes out with that lane's events frame, joined with any other
 * announcement since (hello.batch): a burst of joins or talk spurts then
 * costs a listener one write per turn, not one per message, and never
 * stalls the loop with a thousand writes at once. Otherwise it is sent now. */
void avd_room_broadcast_text(avd_room *r, const char *text, const avd_member *except)
{
    int hold = avd_room_pending(r);
    broadcast_to(r, ALL_LANES, text, strlen(text), 0, 0, except, hold);
    if (hold)
        r->text_lanes = ALL_LANES;
}
