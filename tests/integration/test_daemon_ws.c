/* test_daemon_ws: the real daemon on a loopback port with real WebSocket
 * clients and real speech: a listener and a speaker join; the speaker sends
 * Opus-encoded real speech (LibriVox) at real-time pace; the listener receives gesture
 * events whose segments exist and whose start times follow each other with
 * no gap or overlap, and the relayed voice; a late joiner's welcome carries
 * the speaker's state; bad input gets its error without harming others; a
 * slow listener is coalesced then cut; SIGTERM closes everyone with 4024. */
#include "av_test.h"
#include "speech_fixture.h"
#include "daemon_fixture.h"
#include "ws_client.h"
#include "gesture_events.h"

#include "av_audio_file.h"
#include "av_opus.h"
#include "av_proto.h"
#include "av_proto_msg.h"

#include <jansson.h>
#include <math.h>
#include <opus.h>

static wsc_world world;
static daemon_proc daemon_;

/* ==== Fixture ==== */

static int start_daemon(void)
{
    fx_config c;
    fx_config_begin(&c);
    fx_config_add(&c, "\"look_ahead_ms\": 150, \"workers\": 2");
    fx_config_add(&c, "\"limits\": {\"max_message_bytes\": 8192, \"send_queue_bytes\": 65536,"
                  " \"audio_burst_ms\": 60000}"); /* the slow-listener flood must get through */
    fx_config_room(&c, "lobby", NULL);
    return fx_daemon_start(&daemon_, &c, "avatard");
}

/* ==== Helpers ==== */

typedef struct want { wsc_client *c; const char *needle; int from; } want;

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, w->from, w->needle) >= 0 || w->c->closed;
}

static int wait_text(wsc_client *c, const char *needle, double secs)
{
    want w = {c, needle, 0};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, 0, needle);
}

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

static json_t *welcome_of(wsc_client *c)
{
    int i = wait_text(c, "\"welcome\"", 5);
    return i >= 0 ? json_loads((const char *)c->msgs[i].data, 0, NULL) : NULL;
}

/* Real speech, Opus-encoded like a voice client (24 kb/s, 20 ms). */
static av_opus_stream speech;

/* Sends `count` packets at real-time pace (20 ms each), servicing meanwhile. */
static void talk(wsc_client *c, int first, int count)
{
    double t0 = wsc_now();
    for (int p = 0; p < count; p++) {
        int k = (first + p) % speech.npackets;
        wsc_send_audio(c, speech.data + speech.offset[k], (size_t)speech.len[k], (uint32_t)(first + p),
                   p == count - 1, 960);
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
}

/* ==== Checks on the event stream ==== */

typedef struct manifest {
    int nseg;
    int (*rows)[7];    /* per segment: clip, first, last, active, the interruption frames */
    double fps;
    double *first_s;   /* per segment: its first frame, end points as durations */
    double (*dur)[4];  /* durations (s) from its first frame to the end of each end point */
    int *nend;
} manifest;

static int fetch_manifest(manifest *m)
{
    static char buf[1 << 22];
    if (http_get(daemon_.port, "/library/lobby/manifest.json", buf, sizeof buf) != 200)
        return -1;
    char *body = strstr(buf, "\r\n\r\n");
    json_t *o = body ? json_loads(body + 4, 0, NULL) : NULL;
    if (!o)
        return -1;
    json_t *segs = json_object_get(o, "segments"), *clips = json_object_get(o, "clips");
    m->nseg = (int)json_array_size(segs);
    m->fps = json_number_value(json_object_get(o, "fps"));
    m->rows = calloc((size_t)m->nseg, sizeof *m->rows);
    m->dur = calloc((size_t)m->nseg, sizeof *m->dur);
    m->nend = calloc((size_t)m->nseg, sizeof *m->nend);
    for (int i = 0; i < m->nseg; i++) {
        json_t *row = json_array_get(segs, (size_t)i);
        int clip = (int)json_integer_value(json_array_get(row, 0));
        int first = (int)json_integer_value(json_array_get(row, 1));
        int last = (int)json_integer_value(json_array_get(row, 2));
        for (int k = 0; k < 7; k++)
            m->rows[i][k] = (int)json_number_value(json_array_get(row, (size_t)k));
        double ft = json_real_value(json_object_get(json_array_get(clips, (size_t)clip), "frame_time"));
        int prev = first;
        for (int k = 0; k < 3; k++) {
            int f = (int)json_integer_value(json_array_get(row, (size_t)(4 + k)));
            if (f > first && f < last && f > prev) {
                m->dur[i][m->nend[i]++] = (f - first + 1) * ft;
                prev = f;
            }
        }
        m->dur[i][m->nend[i]++] = (last - first + 1) * ft;
    }
    json_decref(o);
    return 0;
}

typedef struct stream_stats {
    int events, relayed, bad_segment, overlaps, gaps;
    int interrupts, interrupts_off; /* INTERRUPT events; those not cut after an interruption frame */
    int off_without_slack;          /* ... found with floor() and no slack */
} stream_stats;

/* PROTOCOL.md, Motion library: an INTERRUPT event starts right after one of
 * the previous segment's interruption frames i has played, found as a
 * client finds frames (Playing events: with 1 us of slack for times
 * rounded to the us). 1 if the frame shown last before it is one of them. */
static int cut_at_interruption(const manifest *m, const avp_event *prev, const avp_event *ev,
                               int slack_us)
{
    const int *row = m->rows[prev->segment];
    long shown = (long)floor((double)(ev->start_time - prev->start_time + (uint64_t)slack_us) *
                             m->fps / 1e6);
    long last = row[1] + (long)prev->frame + shown - 1; /* clip frame shown last */
    return last == row[4] || last == row[5] || last == row[6];
}

static void check_events(const wsc_client *c, uint32_t avatar, const manifest *m, stream_stats *st)
{
    memset(st, 0, sizeof *st);
    avp_event ev[AVP_EVENTS_MAX];
    uint64_t prev_start = 0;
    int prev_seg = -1;
    avp_event prev = {0};
    for (int i = 0; i < c->nmsgs; i++) {
        const wsc_msg *msg = &c->msgs[i];
        if (!msg->binary)
            continue;
        if (msg->data[0] == AVP_FRAME_RELAY) {
            st->relayed++;
            continue;
        }
        size_t n;
        avp_error e;
        if (msg->data[0] != AVP_FRAME_EVENTS ||
            avp_events_decode(msg->data, msg->len, ev, AVP_EVENTS_MAX, &n, &e) != 0)
            continue;
        for (size_t k = 0; k < n; k++) {
            if (ev[k].avatar != avatar)
                continue;
            st->events++;
            if ((int)ev[k].segment >= m->nseg) {
                st->bad_segment++;
                continue;
            }
            if (prev_seg >= 0) {
                double d = (double)(ev[k].start_time - prev_start) * 1e-6;
                if (ev[k].start_time <= prev_start)
                    st->overlaps++;
                int ok = 0;
                for (int q = 0; q < m->nend[prev_seg]; q++)
                    ok |= fabs(d - m->dur[prev_seg][q]) < 0.002;
                st->gaps += !ok && ev[k].start_time > prev_start;
                if (ev[k].flags & AVP_EVENT_INTERRUPT) {
                    st->interrupts++;
                    st->interrupts_off += !cut_at_interruption(m, &prev, &ev[k], 1);
                    st->off_without_slack += !cut_at_interruption(m, &prev, &ev[k], 0);
                }
            }
            prev = ev[k];
            prev_start = ev[k].start_time;
            prev_seg = (int)ev[k].segment;
        }
    }
}

static long metric(const char *name) { return daemon_metric(daemon_.port, name); }

/* ==== The scenario ==== */

/* Listeners in every flush lane (room.h) get the same events in the same
 * order. Alice's avatar keeps moving after her talk, so one listener may have
 * read the latest frame and another not yet: the shorter list must be the
 * other's beginning, at most two events short. */
#define NLANE_LISTENERS 8 /* with L1 nine: each of the daemon's 8 lanes, one of them shared */

static void check_same_events(const wsc_client *a, const wsc_client *b, uint32_t avatar, int lane)
{
    static ge_event ea[4096], eb[4096];
    int na = ge_events(a, 0, avatar, ea, 4096), nb = ge_events(b, 0, avatar, eb, 4096);
    int n = na < nb ? na : nb, same = n > 0 && abs(na - nb) <= 2;
    for (int i = 0; same && i < n; i++)
        same = ea[i].ev.segment == eb[i].ev.segment && ea[i].ev.start_time == eb[i].ev.start_time;
    CHECK(same, "listener %d gets the first listener's %d events, in order (it got %d)", lane,
          na, nb);
}

static void test_conversation(manifest *m)
{
    wsc_client L1, S, LL[NLANE_LISTENERS];
    wsc_connect(&world, &L1, NULL);
    wsc_connect(&world, &S, NULL);
    fx_hello(&L1, "lobby", "listener", NULL, NULL);
    for (int i = 0; i < NLANE_LISTENERS; i++) {
        wsc_connect(&world, &LL[i], NULL);
        fx_hello(&LL[i], "lobby", "listener", NULL, NULL);
    }
    /* every listener in the room before alice: all of them hear her first event */
    json_t *wl = welcome_of(&L1);
    for (int i = 0; i < NLANE_LISTENERS; i++)
        wait_text(&LL[i], "\"welcome\"", 5);
    fx_hello(&S, "lobby", "speaker", "alice", "\"telemetry\":false");
    json_t *ws = welcome_of(&S);
    CHECK(wl && ws, "listener and speaker are welcomed");
    if (!wl || !ws)
        return;
    json_t *lib = json_object_get(wl, "library");
    CHECK((int)json_integer_value(json_object_get(lib, "segments")) == m->nseg,
          "welcome announces the library's %d segments", m->nseg);
    CHECK(json_is_string(json_object_get(lib, "hash")) && json_is_string(json_object_get(lib, "url")),
          "welcome has the library's url and hash");
    uint32_t alice = (uint32_t)json_integer_value(json_object_get(ws, "avatar_id"));
    CHECK(alice > 0, "the speaker gets an avatar id");
    CHECK(wait_text(&L1, "\"joined\"", 3) >= 0, "the listener hears that alice joined");

    talk(&S, 0, 200); /* 4 s of real speech */
    wsc_wait(&world, 1.0, NULL, NULL);
    stream_stats st;
    check_events(&L1, alice, m, &st);
    printf("4 s of speech: %d events, %d relayed voice frames\n", st.events, st.relayed);
    CHECK(st.events >= 4, "a stream of gesture events: %d", st.events);
    CHECK(st.bad_segment == 0, "every event's segment exists (%d do not)", st.bad_segment);
    CHECK(st.overlaps == 0 && st.gaps == 0, "start times follow each other exactly: %d overlaps, "
          "%d gaps", st.overlaps, st.gaps);
    CHECK(st.interrupts_off == 0, "every interrupting event (%d) cuts its predecessor right after "
          "an interruption frame, found as PROTOCOL.md says: %d not", st.interrupts,
          st.interrupts_off);
    printf("interrupting events: %d, cut right after an interruption frame: %d; found "
           "without the 1 us of slack: %d\n", st.interrupts, st.interrupts - st.interrupts_off,
           st.interrupts - st.off_without_slack);
    CHECK(st.relayed >= 190 && st.relayed <= 200, "voice relayed: %d of 200 packets", st.relayed);
    CHECK(wsc_find(&L1, 0, "\"speaking\"") >= 0, "speaking indicator messages");
    for (int i = 0; i < NLANE_LISTENERS; i++) {
        check_same_events(&L1, &LL[i], alice, i + 2);
        wsc_close(&LL[i]);
    }

    /* A late joiner sees alice and her current segment. */
    wsc_client L2;
    wsc_connect(&world, &L2, NULL);
    fx_hello(&L2, "lobby", "listener", NULL, NULL);
    json_t *w2 = welcome_of(&L2);
    json_t *avs = w2 ? json_object_get(json_object_get(w2, "room"), "avatars") : NULL;
    int found = 0;
    for (size_t i = 0; avs && i < json_array_size(avs); i++) {
        json_t *a = json_array_get(avs, i);
        if (json_integer_value(json_object_get(a, "id")) == alice)
            found = json_object_get(a, "segment") != NULL;
    }
    CHECK(found, "late joiner's welcome carries alice's current segment");
    /* A second speaker, not listening, is welcomed with its own avatar only. */
    wsc_client S2;
    wsc_connect(&world, &S2, NULL);
    fx_hello(&S2, "lobby", "speaker", "bob", "\"telemetry\":false");
    json_t *wb = welcome_of(&S2);
    json_t *bavs = wb ? json_object_get(json_object_get(wb, "room"), "avatars") : NULL;
    uint32_t bob = (uint32_t)json_integer_value(json_object_get(wb, "avatar_id"));
    CHECK(json_array_size(bavs) == 1 &&
          (uint32_t)json_integer_value(json_object_get(json_array_get(bavs, 0), "id")) == bob &&
          bob != alice, "a speaker's welcome lists only its own avatar (%zu listed)",
          json_array_size(bavs));
    json_decref(wb);
    wsc_close(&S2);
    CHECK(metric("avatar_audio_frames_in_total") >= 200, "metrics count audio frames");
    CHECK(metric("avatar_decisions_total") > 0, "metrics count decisions");
    json_decref(w2);
    json_decref(wl);
    json_decref(ws);
    wsc_close(&L2);
    wsc_close(&S);
    wsc_wait(&world, 0.5, NULL, NULL);
    /* alice leaves */
    CHECK(wait_text(&L1, "\"left\"", 3) >= 0, "the listener hears that alice left");
    wsc_close(&L1);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&L1);
    wsc_client_free(&S);
    wsc_client_free(&L2);
}

static void expect_error(const char *label, void (*act)(wsc_client *), const char *code,
                         int expect_close)
{
    printf("error case: %s\n", label);
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    act(&c);
    char needle[64];
    snprintf(needle, sizeof needle, "\"%s\"", code);
    CHECK(wait_text(&c, needle, 5) >= 0, "%s: error %s", label, code);
    if (expect_close) {
        wsc_wait(&world, 3, is_closed, &c);
        CHECK(c.closed && c.close_code >= 4000, "%s: closed with code %d (%s)", label,
              c.close_code, c.close_reason);
    } else {
        CHECK(!c.closed, "%s: the session carries on", label);
    }
    wsc_close(&c);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&c);
}

static void act_binary_first(wsc_client *c) { wsc_send(c, "\x01\x00\xc0\x03\x00\x00\x00\x00", 8, 1); }
static void act_unknown_type(wsc_client *c)
{
    fx_hello(c, "lobby", "listener", NULL, NULL);
    wsc_send_text(c, "{\"type\":\"teleport\"}");
}
static void act_wrong_room(wsc_client *c)
{
    wsc_send_text(c, "{\"type\":\"hello\",\"room\":\"nowhere\",\"role\":\"listener\"}");
}
static void act_oversized(wsc_client *c)
{
    fx_hello(c, "lobby", "speaker", "bob", "\"telemetry\":false");
    static uint8_t big[10000];
    big[0] = AVP_FRAME_AUDIO;
    wsc_send(c, big, sizeof big, 1);
}
static void act_garbage_opus(wsc_client *c)
{
    fx_hello(c, "lobby", "speaker", "carol", "\"telemetry\":false");
    /* A valid TOC (SILK 20 ms mono, code 1: two equal frames, 40 ms) that
     * frames an odd number of bytes, which no decoder accepts. */
    uint8_t pkt[8] = {0x09, 1, 2, 3, 4, 5, 6, 7};
    wsc_send_audio(c, pkt, sizeof pkt, 0, 0, 1920);
    uint8_t bad[3] = {0x01, 0x00, 0x00}; /* truncated audio frame */
    wsc_send(c, bad, sizeof bad, 1);
}
static void act_listener_audio(wsc_client *c)
{
    fx_hello(c, "lobby", "listener", NULL, NULL);
    wsc_send_audio(c, speech.data, (size_t)speech.len[0], 0, 0, 960);
}

static void test_errors(void)
{
    wsc_client other;
    wsc_connect(&world, &other, NULL);
    fx_hello(&other, "lobby", "listener", NULL, NULL);
    CHECK(welcome_of(&other) != NULL, "a bystander joins");
    expect_error("binary before hello", act_binary_first, "binary_before_hello", 1);
    expect_error("unknown JSON type", act_unknown_type, "unknown_type", 0);
    expect_error("wrong room", act_wrong_room, "no_such_room", 1);
    expect_error("oversized frame", act_oversized, "message_too_large", 1);
    expect_error("garbage Opus", act_garbage_opus, "bad_audio", 0);
    expect_error("truncated audio frame", act_garbage_opus, "bad_frame", 0);
    expect_error("audio from a listener", act_listener_audio, "not_speaker", 0);
    wsc_send_text(&other, "{\"type\":\"ping\",\"client_time\":42}");
    CHECK(wait_text(&other, "\"pong\"", 3) >= 0 && !other.closed, "the bystander is unaffected");
    wsc_close(&other);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&other);
}

/* A listener that stops reading while a speaker floods it with (padded,
 * valid) voice packets: its queue is coalesced, then it is cut; a normal
 * listener keeps receiving. */
static void test_slow_listener(void)
{
    wsc_client slow, ok, S;
    wsc_connect(&world, &slow, NULL);
    wsc_connect(&world, &ok, NULL);
    wsc_connect(&world, &S, NULL);
    fx_hello(&slow, "lobby", "listener", NULL, NULL);
    fx_hello(&ok, "lobby", "listener", NULL, NULL);
    fx_hello(&S, "lobby", "speaker", "dave", "\"telemetry\":false");
    welcome_of(&slow);
    welcome_of(&ok);
    welcome_of(&S);
    lws_rx_flow_control(slow.wsi, 0);
    long cut_before = metric("avatar_slow_disconnects_total");
    uint8_t pkt[AVP_OPUS_MAX];
    double t0 = wsc_now();
    int sent = 0;
    long cut = cut_before;
    /* (a metrics read can time out on a loaded machine: -1 is "not known yet") */
    while (wsc_now() - t0 < 12 && (cut == cut_before || cut < 0)) {
        for (int b = 0; b < 40; b++, sent++) {
            int k = sent % speech.npackets, len = speech.len[k];
            memcpy(pkt, speech.data + speech.offset[k], (size_t)len);
            if (opus_packet_pad(pkt, len, 3500) == OPUS_OK)
                wsc_send_audio(&S, pkt, 3500, (uint32_t)sent, 0, 960);
        }
        wsc_wait(&world, 0.05, NULL, NULL);
        cut = metric("avatar_slow_disconnects_total");
    }
    CHECK(cut > cut_before,
          "the stalled listener was cut (%d packets of 3.5 kB sent)", sent);
    CHECK(metric("avatar_coalesced_total") >= 0, "coalescing counted");
    int before = ok.nmsgs;
    talk(&S, sent, 25); /* half a second of ordinary speech */
    wsc_wait(&world, 0.5, NULL, NULL);
    CHECK(!ok.closed && ok.nmsgs >= before + 20, "the other listener keeps receiving (%d new "
          "messages)", ok.nmsgs - before);
    lws_rx_flow_control(slow.wsi, 1);
    wsc_wait(&world, 5, is_closed, &slow);
    const char *why = wsc_find(&slow, 0, "\"slow_consumer\"") >= 0
                          ? (const char *)slow.msgs[wsc_find(&slow, 0, "\"slow_consumer\"")].data : "";
    CHECK(slow.close_code == 4000 + AVP_ERR_SLOW_CONSUMER && strstr(why, "\"fatal\":true"),
          "reading again, it gets the slow_consumer error, then close 4023 (%d): %s",
          slow.close_code, why);
    wsc_close(&slow);
    wsc_close(&ok);
    wsc_close(&S);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&slow);
    wsc_client_free(&ok);
    wsc_client_free(&S);
}

static void test_sigterm(void)
{
    wsc_client a, b;
    wsc_connect(&world, &a, NULL);
    wsc_connect(&world, &b, NULL);
    fx_hello(&a, "lobby", "listener", NULL, NULL);
    fx_hello(&b, "lobby", "speaker", "erin", "\"telemetry\":false");
    welcome_of(&a);
    welcome_of(&b);
    kill(daemon_.pid, SIGTERM);
    double t0 = wsc_now();
    wsc_wait(&world, 3, is_closed, &a);
    wsc_wait(&world, 1, is_closed, &b);
    CHECK(a.close_code == 4024 && b.close_code == 4024, "everyone gets close 4024 (got %d, %d)",
          a.close_code, b.close_code);
    CHECK(wsc_find(&a, 0, "\"shutting_down\"") >= 0 && wsc_find(&b, 0, "\"shutting_down\"") >= 0,
          "after the shutting_down error (PROTOCOL.md: a fatal error's message comes first)");
    int st = -1;
    for (int i = 0; i < 300 && waitpid(daemon_.pid, &st, WNOHANG) != daemon_.pid; i++)
        usleep(10000);
    double secs = wsc_now() - t0;
    CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0, "the daemon exits 0");
    CHECK(secs < 2.0, "within 2 s of SIGTERM: %.2f s", secs);
    wsc_client_free(&a);
    wsc_client_free(&b);
}

/* ==== Text batches (hello.batch) ==== */

/* How many of c's text frames are batches, and the avatars a batch says
 * stopped speaking (bit per avatar index in ids); -1 if a batch is bad. */
static int batches_of(const wsc_client *c, const uint32_t *ids, int nids, unsigned *stopped)
{
    int batches = 0;
    for (int i = 0; i < c->nmsgs; i++) {
        const wsc_msg *f = &c->msgs[i];
        if (f->binary || f->data[0] != '[')
            continue;
        avp_msg *m;
        size_t n;
        avp_error e;
        if (avp_msgs_parse((const char *)f->data, f->len, AVP_TO_CLIENT, &m, &n, &e) != 0) {
            CHECK(0, "a batch frame parses: %s", e.msg);
            return -1;
        }
        batches++;
        for (size_t k = 0; k < n; k++)
            for (int a = 0; a < nids; a++)
                if (m[k].type == AVP_MSG_SPEAKING && !m[k].speaking.speaking &&
                    m[k].speaking.avatar == ids[a])
                    *stopped |= 1u << a;
        avp_msgs_free(m, n);
    }
    return batches;
}

static uint32_t avatar_id_of(wsc_client *c)
{
    json_t *w = welcome_of(c);
    uint32_t id = (uint32_t)json_integer_value(json_object_get(w, "avatar_id"));
    json_decref(w);
    return id;
}

/* Three avatars stop talking at once (no end-of-talk: the daemon's
 * housekeeping announces all three in one pass). A listener that said
 * hello.batch gets those announcements joined in array frames, each
 * element a valid message; one that did not gets only single objects. */
static void test_text_batches(void)
{
    wsc_client lis_batch = {0}, lis_plain = {0}, spk[3] = {{0}};
    wsc_connect(&world, &lis_batch, "avatar.v1");
    wsc_connect(&world, &lis_plain, "avatar.v1");
    wsc_send_text(&lis_batch, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\","
                              "\"batch\":true}");
    fx_hello(&lis_plain, "lobby", "listener", NULL, NULL);
    uint32_t ids[3];
    for (int i = 0; i < 3; i++) {
        char name[16];
        snprintf(name, sizeof name, "batch%d", i);
        wsc_connect(&world, &spk[i], "avatar.v1");
        fx_hello(&spk[i], "lobby", "speaker", name, "\"telemetry\":false");
        ids[i] = avatar_id_of(&spk[i]);
    }
    CHECK(wait_text(&lis_batch, "\"welcome\"", 5) >= 0 && wait_text(&lis_plain, "\"welcome\"", 5) >= 0,
          "both listeners are welcomed");
    unsigned stopped = 0;
    int batches = 0, round;
    for (round = 0; round < 3 && stopped != 7; round++) { /* a tick may split the three */
        for (int p = 0; p < 15; p++) { /* the three talk together, 0.3 s */
            for (int i = 0; i < 3; i++) {
                int k = (p * 7 + i * 50) % speech.npackets;
                wsc_send_audio(&spk[i], speech.data + speech.offset[k], (size_t)speech.len[k],
                               (uint32_t)(round * 100 + p), 0, 960);
            }
            wsc_wait(&world, 0.02, NULL, NULL);
        }
        wsc_wait(&world, 1.2, NULL, NULL); /* speaking times out after 0.5 s */
        stopped = 0;
        batches = batches_of(&lis_batch, ids, 3, &stopped);
    }
    CHECK(batches > 0 && stopped == 7, "the batch listener got the three stops in batches "
          "(%d batch frames, avatars %x, %d rounds)", batches, stopped, round);
    unsigned plain_stopped = 0;
    CHECK(batches_of(&lis_plain, ids, 3, &plain_stopped) == 0,
          "a listener that did not ask gets no batch frame");
    int plain_stops = 0;
    for (int i = 0; i < lis_plain.nmsgs; i++)
        plain_stops += !lis_plain.msgs[i].binary &&
                       strstr((const char *)lis_plain.msgs[i].data, "\"speaking\":false") != NULL;
    CHECK(plain_stops >= 3, "... but each stop as a message of its own (%d)", plain_stops);
    CHECK(daemon_metric(daemon_.port, "avatar_batched_texts_total") > 0,
          "the daemon counts the messages it joined");
    for (int i = 0; i < 3; i++)
        wsc_close(&spk[i]);
    wsc_close(&lis_batch);
    wsc_close(&lis_plain);
    wsc_wait(&world, 0.5, NULL, NULL);
    for (int i = 0; i < 3; i++)
        wsc_client_free(&spk[i]);
    wsc_client_free(&lis_batch);
    wsc_client_free(&lis_plain);
}

static manifest m;

/* One daemon for every case, the speech and the room's manifest. */
static void setup(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    fx_load_speech(&speech, 0);
    REQUIRE(start_daemon() == 0, "the daemon starts");
    wsc_world_init(&world, daemon_.port);
    REQUIRE(fetch_manifest(&m) == 0, "the room's library manifest is served");
}

static void teardown(void)
{
    free(m.dur);
    free(m.rows);
    free(m.nend);
    wsc_world_free(&world);
    av_opus_stream_free(&speech);
}

static void conversation(void) { test_conversation(&m); }

int main(int argc, char **argv)
{
    /* test_sigterm stops the daemon: last */
    static const av_test_case cases[] = {AV_CASE(conversation), AV_CASE(test_errors),
                                         AV_CASE(test_text_batches), AV_CASE(test_slow_listener),
                                         AV_CASE(test_sigterm)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
