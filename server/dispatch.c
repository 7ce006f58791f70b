/* dispatch: worker results out to rooms and clients, paced (see dispatch.h). */
#include "dispatch.h"
#include "clock.h"
#include "metrics.h"
#include "session.h"

#include "av_gesture.h"
#include "av_proto.h"

#include <stdlib.h>
#include <string.h>

/* ==== Speaker keys ==== */

typedef struct avd_key_entry {
    uint32_t key;
    avd_session *s;
    struct avd_key_entry *next;
} avd_key_entry;

uint32_t avd_dispatch_register(avd_dispatch *d, avd_session *s)
{
    avd_key_entry *e = malloc(sizeof *e);
    if (!e)
        return 0;
    uint32_t key = ++d->next_key;
    if (!key)
        key = ++d->next_key;
    avd_key_entry **b = &d->by_key[key % AVD_KEY_BUCKETS];
    *e = (avd_key_entry){.key = key, .s = s, .next = *b};
    *b = e;
    return key;
}

void avd_dispatch_unregister(avd_dispatch *d, uint32_t key)
{
    for (avd_key_entry **p = &d->by_key[key % AVD_KEY_BUCKETS]; *p; p = &(*p)->next)
        if ((*p)->key == key) {
            avd_key_entry *e = *p;
            *p = e->next;
            free(e);
            break;
        }
}

void avd_dispatch_free(avd_dispatch *d)
{
    for (int i = 0; i < AVD_KEY_BUCKETS; i++)
        while (d->by_key[i]) {
            avd_key_entry *e = d->by_key[i];
            d->by_key[i] = e->next;
            free(e);
        }
}

static avd_session *by_key(avd_dispatch *d, uint32_t key)
{
    for (avd_key_entry *e = d->by_key[key % AVD_KEY_BUCKETS]; e; e = e->next)
        if (e->key == key)
            return e->s;
    return NULL;
}

/* ==== Worker results → clients ==== */

static void send_telemetry(avd_room *room, const avd_avatar *a, const avd_result *r)
{
    if (!avd_room_ntelemetry(room))
        return; /* nobody asked: not even the encoding */
    avp_telemetry t = {.flags = (uint8_t)((r->pitch > 0 ? AVP_TELEMETRY_VOICED : 0) |
                                          (r->speaking ? AVP_TELEMETRY_SPEAKING : 0)),
                       .nstates = (uint16_t)r->nstates, .avatar = a->id,
                       .time = r->time_us, .pitch = r->pitch, .intensity = r->intensity};
    memcpy(t.belief, r->belief, (size_t)r->nstates * sizeof(float));
    size_t size = avp_telemetry_size((size_t)r->nstates);
    uint8_t buf[AVP_TELEMETRY_HEADER + 4 * AVP_STATES_MAX];
    avp_error e;
    if (avp_telemetry_encode(&t, buf, sizeof buf, &e) != size)
        return;
    avd_room_broadcast_telemetry(room, buf, size);
}

/* Why a segment was entered: av_gesture's event flags are the protocol's bits. */
#define EVENT_WHY (AVP_EVENT_INTERRUPT | AVP_EVENT_KEYWORD | AVP_EVENT_REQUESTED)
_Static_assert(AV_GESTURE_EV_INTERRUPT == AVP_EVENT_INTERRUPT &&
               AV_GESTURE_EV_KEYWORD == AVP_EVENT_KEYWORD &&
               AV_GESTURE_EV_REQUESTED == AVP_EVENT_REQUESTED, "event flags differ");

static void send_event(avd_room *room, avd_avatar *a, const avd_result *r, uint64_t now)
{
    avp_event ev = {.avatar = a->id, .segment = r->segment, .frame = r->frame,
                    .audio_seq = r->audio_seq, .start_time = r->start_us,
                    .flags = (uint16_t)((r->speaking ? AVP_EVENT_SPEAKING : 0) |
                                        (r->flags & EVENT_WHY) |
                                        (r->last_arrival_us ? AVP_EVENT_HAS_AUDIO_SEQ : 0))};
    avd_room_event(room, a, &ev);
    if (r->last_arrival_us && now >= r->last_arrival_us)
        avd_hist_record(&avd_stats.packet_to_event, (now - r->last_arrival_us) * 1e-6);
}

void avd_dispatch_results(avd_dispatch *d, avd_result *list)
{
    uint64_t now = avd_now_us();
    for (avd_result *r = list; r; r = r->next) {
        avd_session *s = by_key(d, r->key);
        avd_room *room = s ? avd_session_room(s) : NULL;
        avd_avatar *a = s ? avd_session_avatar(s) : NULL;
        if (!a || !room)
            continue;
        if (r->kind == AVD_R_EVENT && avd_room_stale(room, r->res))
            continue;
        if (r->kind == AVD_R_EVENT)
            send_event(room, a, r, now);
        else if (r->kind == AVD_R_TELEMETRY)
            send_telemetry(room, a, r);
        else if (r->kind == AVD_R_KEYWORD)
            avd_room_announce_keyword(room, a, r->word, r->start_us, r->word_end_us);
        else if (r->kind == AVD_R_UNKNOWN_GESTURE)
            avd_session_error(s, AVP_ERR_UNKNOWN_GESTURE, "%s", r->message);
        else
            avd_session_error(s, AVP_ERR_BAD_AUDIO, "%s", r->message);
    }
    avd_results_free(list);
}

/* ==== Paced room flushes ==== */

/* A frame to one listener costs the loop about 10-15 us (a send, with the
 * receiving side's TCP work on loopback; lws; POLLOUT from write_first's
 * poll()); 30 us of wait per listener keeps a big room's sending under half
 * the loop thread (45% with 1,000 listeners, 100 speakers: issue 9). */
#define BATCH_US_PER_LISTENER 30u

/* How long a room's events may wait to share a frame: nothing for a small
 * room, up to event_batch_ms for a big one, so the frames a room costs per
 * second stay near 1 / 30 us whatever its size. */
static uint64_t batch_us(int event_batch_ms, const avd_room *r)
{
    uint64_t cap = (uint64_t)event_batch_ms * 1000u;
    uint64_t us = (uint64_t)avd_room_nlisteners(r) * BATCH_US_PER_LISTENER;
    return us < cap ? us : cap;
}

/* A room's lanes take turns, one every batch / AVD_LANES, so each lane is
 * sent a frame once per batch and the room's sending is spread evenly. */
uint64_t avd_dispatch_flush(avd_room **rooms, int nrooms, int event_batch_ms, uint64_t now)
{
    uint64_t next = UINT64_MAX;
    for (int i = 0; i < nrooms; i++) {
        avd_room *r = rooms[i];
        if (!avd_room_pending(r))
            continue;
        uint64_t due = avd_room_flush_turns(r, batch_us(event_batch_ms, r) / AVD_LANES, now);
        if (due < next)
            next = due;
    }
    return next;
}
