/* test_room: a room's members and broadcast (server/room.c) without a
 * daemon: members of our own through the member interface (member.h).
 * Joins deal listeners into the flush lanes in turn, speakers are members
 * but never sent the room; broadcasts reach every listening member but the
 * one excepted; a lane flush sends that lane's listeners the events they
 * have not had, as one frame, and an event every lane has had is dropped;
 * announcements wait for a listener's lane turn while events are on their
 * way; a member that left hears nothing more; and the cluster's hooks hear
 * local avatars only.
 */
#include "av_test.h"
#include "room.h"

#include "av_proto.h"

#include <string.h>

typedef struct fake {
    avd_member m;          /* first: the room hands this back */
    int listening;         /* what listens() says */
    int queued, kicks;     /* messages queued, kicks since the last take */
    int texts, frames;     /* text and binary messages queued */
    size_t events;         /* events in the events frames queued */
    int pending;           /* queued and not kicked yet */
    char text[512];        /* the last text */
} fake;

static void f_queue(avd_member *m, const void *data, size_t len, int binary, int is_events)
{
    fake *f = (fake *)m;
    f->queued++;
    f->pending++;
    if (!binary) {
        f->texts++;
        snprintf(f->text, sizeof f->text, "%.*s", (int)len, (const char *)data);
        return;
    }
    f->frames++;
    if (is_events) {
        avp_event ev[AVP_EVENTS_MAX];
        size_t n = 0;
        avp_error e;
        CHECK(avp_events_decode(data, len, ev, AVP_EVENTS_MAX, &n, &e) == 0, "events: %s", e.msg);
        f->events += n;
    }
}

static void f_kick(avd_member *m)
{
    fake *f = (fake *)m;
    f->kicks++;
    f->pending = 0;
}

static int f_listens(const avd_member *m)
{
    return ((const fake *)m)->listening;
}

static const avd_member_ops OPS = {f_queue, f_kick, f_listens};

static void make(fake *f, int listener, int telemetry)
{
    memset(f, 0, sizeof *f);
    f->m.ops = &OPS;
    f->m.listener = listener;
    f->m.telemetry = telemetry;
    f->listening = listener;
}

static void forget(fake *f, int n)
{
    for (int i = 0; i < n; i++) {
        f[i].queued = f[i].kicks = f[i].texts = f[i].frames = f[i].pending = 0;
        f[i].events = 0;
    }
}

#define NL 20 /* listeners: every lane has two or three */

static avd_room *room;
static fake L[NL], speaker;

static void test_joins(void)
{
    for (int i = 0; i < NL; i++) {
        make(&L[i], 1, i == 3);
        avd_room_join(room, &L[i].m);
    }
    make(&speaker, 0, 0);
    avd_room_join(room, &speaker.m);
    CHECK(avd_room_nmembers(room) == NL + 1 && avd_room_nlisteners(room) == NL, "%d members, %d listeners",
          avd_room_nmembers(room), avd_room_nlisteners(room));
    CHECK(avd_room_ntelemetry(room) == 1, "one asked for telemetry (%d)", avd_room_ntelemetry(room));
    int per_lane[AVD_LANES] = {0}, dealt_in_turn = 1;
    for (int i = 0; i < NL; i++) {
        per_lane[L[i].m.lane]++;
        dealt_in_turn &= L[i].m.lane == i % AVD_LANES;
    }
    CHECK(dealt_in_turn, "listeners are dealt lanes in turn as they join");
    for (int l = 0; l < AVD_LANES; l++)
        CHECK(per_lane[l] == NL / AVD_LANES + (l < NL % AVD_LANES), "lane %d: %d listeners", l,
              per_lane[l]);
}

static void test_broadcast(void)
{
    forget(L, NL);
    L[5].listening = 0; /* not yet said hello, or closing */
    int n = avd_room_broadcast(room, "\x01\x02", 2, 1, 0, &L[7].m);
    CHECK(n == NL - 2, "sent to every listening member but the one excepted (%d)", n);
    for (int i = 0; i < NL; i++) {
        int want = i != 5 && i != 7;
        CHECK(L[i].frames == want && L[i].kicks == want, "listener %d: %d frames, %d kicks", i,
              L[i].frames, L[i].kicks);
    }
    CHECK(speaker.queued == 0, "a speaker is a member, never sent the room");
    L[5].listening = 1;
    forget(L, NL);
    avd_room_broadcast_telemetry(room, "\x03", 1);
    for (int i = 0; i < NL; i++)
        CHECK(L[i].frames == (i == 3), "telemetry only to the listener that asked (%d: %d)", i,
              L[i].frames);
}

static void test_lanes(void)
{
    forget(L, NL);
    avd_avatar *a = avd_room_add_avatar(room, "ann", NULL);
    for (int k = 0; k < 3; k++) {
        avp_event ev = {.avatar = a->id, .segment = (uint32_t)k, .start_time = 100u + (uint64_t)k};
        avd_room_event(room, a, &ev);
    }
    CHECK(avd_room_pending(room) && avd_room_events_waiting(room), "three events wait for the lanes");
    /* an announcement now waits for each listener's lane turn */
    avd_room_broadcast_text(room, "{\"type\":\"speaking\"}", NULL);
    int held = 1;
    for (int i = 0; i < NL; i++)
        held &= L[i].texts == 1 && L[i].kicks == 0 && L[i].pending == 1;
    CHECK(held, "the announcement is queued for every listener, not written yet");
    avd_room_flush_lanes(room, 1u << 2);
    for (int i = 0; i < NL; i++) {
        int lane2 = L[i].m.lane == 2;
        CHECK(L[i].events == (lane2 ? 3u : 0u) && L[i].kicks == lane2,
              "after lane 2's turn, listener %d (lane %d): %zu events, %d kicks", i, L[i].m.lane,
              L[i].events, L[i].kicks);
        CHECK(L[i].frames == lane2, "its three events as one frame (%d frames)", L[i].frames);
    }
    CHECK(avd_room_events_waiting(room), "events stay until every lane has had them");
    avd_room_flush_lanes(room, ((1u << AVD_LANES) - 1) & ~(1u << 2));
    int all = 1;
    for (int i = 0; i < NL; i++)
        all &= L[i].events == 3 && L[i].frames == 1 && L[i].kicks >= 1 && L[i].pending == 0;
    CHECK(all, "after every lane's turn each listener had the three events once, and its "
          "announcement went with them");
    CHECK(!avd_room_events_waiting(room) && !avd_room_pending(room), "nothing left waiting");
    CHECK(a->has_state && a->segment == 2 && a->start_us == 102, "the avatar's state is its "
          "latest event");
    /* with nothing on its way, an announcement goes out at once */
    forget(L, NL);
    avd_room_broadcast_text(room, "{\"type\":\"speaking\"}", NULL);
    CHECK(L[0].texts == 1 && L[0].kicks == 1, "no events waiting: written now");
}

static void test_leaves(void)
{
    avd_room_leave(room, &L[10].m);
    avd_room_leave(room, &L[NL - 1].m); /* the first in the list (joined last) */
    avd_room_leave(room, &speaker.m);
    CHECK(avd_room_nmembers(room) == NL - 2 && avd_room_nlisteners(room) == NL - 2, "%d members, %d listeners",
          avd_room_nmembers(room), avd_room_nlisteners(room));
    forget(L, NL);
    int n = avd_room_broadcast(room, "x", 1, 1, 0, NULL);
    CHECK(n == NL - 2 && L[10].queued == 0 && L[NL - 1].queued == 0,
          "members that left hear nothing more (%d sent)", n);
    int listed = 0;
    for (int i = 0; i < NL; i++)
        listed += L[i].queued == 1;
    CHECK(listed == NL - 2, "every one of the rest was sent it once (%d)", listed);
    avd_room_leave(room, &L[3].m);
    CHECK(avd_room_ntelemetry(room) == 0, "the telemetry listener left: none asks");
    /* a new joiner takes the next lane in turn */
    fake late;
    make(&late, 1, 0);
    avd_room_join(room, &late.m);
    CHECK(late.m.lane == NL % AVD_LANES, "a late joiner is dealt the next lane (%d)", late.m.lane);
    avd_room_leave(room, &late.m);
}

/* ==== Hooks (the cluster's) ==== */

static int joined, left, speaking, events, flushes, voices;
static void h_joined(void *ud, const avd_avatar *a) { (void)ud; (void)a; joined++; }
static void h_left(void *ud, const avd_avatar *a) { (void)ud; (void)a; left++; }
static void h_speaking(void *ud, const avd_avatar *a, uint64_t t) { (void)ud; (void)a; (void)t; speaking++; }
static void h_event(void *ud, const avp_event *ev) { (void)ud; (void)ev; events++; }
static void h_flush(void *ud) { (void)ud; flushes++; }
static void h_voice(void *ud, const uint8_t *f, size_t n) { (void)ud; (void)f; (void)n; voices++; }

static void test_hooks(void)
{
    static const avd_room_hooks hooks = {h_joined, h_left, h_speaking, h_event, h_flush, h_voice};
    int tag;
    avd_room_set_hooks(room, &hooks, &tag, 5u << AVD_ROOM_LOCAL_BITS);
    CHECK(avd_room_shared(room), "hooked: shared beyond the daemon");
    avd_avatar *local = avd_room_add_avatar(room, "bob", (avd_session *)&tag);
    avd_avatar *remote = avd_room_add_avatar(room, "cy", NULL);
    CHECK(local->id >> AVD_ROOM_LOCAL_BITS == 5, "ids made now carry the node's bits (%u)",
          local->id);
    avd_room_announce_joined(room, local, NULL);
    avd_room_announce_joined(room, remote, NULL);
    avd_room_announce_speaking(room, local, 1, 10);
    avd_room_announce_speaking(room, remote, 1, 10);
    avp_event ev = {.avatar = local->id, .segment = 1};
    avd_room_event(room, local, &ev);
    ev.avatar = remote->id;
    avd_room_event(room, remote, &ev);
    avd_room_flush(room);
    avd_room_relay_voice(room, (const uint8_t *)"v", 1, NULL);
    avd_room_announce_left(room, local);
    avd_room_announce_left(room, remote);
    CHECK(joined == 1 && speaking == 1 && events == 1 && left == 1,
          "hooks hear the local avatar only (joined %d, speaking %d, events %d, left %d)",
          joined, speaking, events, left);
    CHECK(flushes == 1 && voices == 1, "a flush and a relay frame are told (%d, %d)", flushes,
          voices);
    avd_room_clear_hooks(room, &tag);
    CHECK(!avd_room_shared(room), "unhooked");
}

int main(void)
{
    room = avd_room_new("lobby", NULL, 1);
    CHECK(room != NULL, "a room");
    test_joins();
    test_broadcast();
    test_lanes();
    test_leaves();
    test_hooks();
    for (int i = 0; i < NL; i++)
        if (i != 10 && i != NL - 1 && i != 3)
            avd_room_leave(room, &L[i].m);
    CHECK(avd_room_nmembers(room) == 0 && avd_room_nlisteners(room) == 0 &&
              avd_room_broadcast(room, "x", 1, 1, 0, NULL) == 0, "everyone left");
    avd_room_free(room);
    return av_test_end();
}
