/* test_daemon_inputs: a speaker's inputs beyond its voice through the real
 * daemon (issue 10). welcome lists the controller's tones and gestures; a
 * `gesture` request is served at the avatar's next decision by a segment of
 * that gesture, flagged REQUESTED; unknown names and listeners are refused
 * with the protocol's errors and the session goes on; a `style` changes the
 * kinematics: the same real speech, streamed by two speakers at once, one
 * "active" and one "tired", gives the active one faster hands (mean of the
 * chosen segments' velocity parameter, weighted by how long each played). */
#include "av_test.h"
#include "speech_fixture.h"
#include "daemon_fixture.h"
#include "gesture_events.h"
#include "ws_client.h"

#include "av_audio_file.h"
#include "av_opus.h"

#include <jansson.h>

static wsc_world world;
static daemon_proc daemon_;
static ge_library glib;
static av_opus_stream speech;

#define TALK_S 12.0 /* seconds of speech per speaker in the style test */

/* ==== Helpers ==== */

typedef struct want { wsc_client *c; int from; const char *needle; } want;

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, w->from, w->needle) >= 0 || w->c->closed;
}

static int wait_text_from(wsc_client *c, int from, const char *needle, double secs)
{
    want w = {c, from, needle};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, from, needle);
}

static json_t *message(wsc_client *c, int i)
{
    return i >= 0 ? json_loadb((const char *)c->msgs[i].data, c->msgs[i].len, 0, NULL) : NULL;
}

static void join(wsc_client *c, const char *role, const char *avatar)
{
    if (wsc_connect(&world, c, AVP_SUBPROTOCOL) != 0) {
        CHECK(0, "connects");
        return;
    }
    fx_hello(c, "lobby", role, avatar, NULL);
}

/* The avatar id a listener learns from `joined` (0: none came). */
static uint32_t joined_id(wsc_client *lis, int from, const char *name)
{
    char needle[128];
    snprintf(needle, sizeof needle, "\"name\":\"%s\"", name);
    json_t *j = message(lis, wait_text_from(lis, from, needle, 5));
    uint32_t id = (uint32_t)json_integer_value(json_object_get(json_object_get(j, "avatar"), "id"));
    json_decref(j);
    return id;
}

/* A ping answered means every message before it was handled. */
static int sync_pong(wsc_client *c)
{
    int from = c->nmsgs;
    wsc_send_text(c, "{\"type\":\"ping\",\"client_time\":1}");
    return wait_text_from(c, from, "\"pong\"", 3) >= 0 ? from : -1;
}

/* The same packets from every speaker, at real-time pace. */
static void talk(wsc_client **spk, int nspk)
{
    double t0 = wsc_now();
    for (int p = 0; p < speech.npackets; p++) {
        for (int i = 0; i < nspk; i++)
            wsc_send_audio(spk[i], speech.data + speech.offset[p], (size_t)speech.len[p],
                           (uint32_t)p, p == speech.npackets - 1, 960);
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
}

static int names_equal(json_t *arr, int n, const char *(*name)(const av_controller *, int))
{
    if ((int)json_array_size(arr) != n)
        return 0;
    for (int i = 0; i < n; i++) {
        const char *a = json_string_value(json_array_get(arr, (size_t)i));
        if (!a || strcmp(a, name(&glib.ctl, i)) != 0)
            return 0;
    }
    return 1;
}

/* ==== welcome ==== */

static void test_welcome(wsc_client *lis, json_t *w)
{
    (void)lis;
    json_t *styles = json_object_get(w, "styles"), *gestures = json_object_get(w, "gestures");
    CHECK(av_controller_tone_count(&glib.ctl) > 1 && av_controller_gesture_count(&glib.ctl) > 1,
          "the default controller has tones and gestures");
    CHECK(names_equal(styles, av_controller_tone_count(&glib.ctl), av_controller_tone_name),
          "welcome.styles are the controller's %d tones", av_controller_tone_count(&glib.ctl));
    CHECK(names_equal(gestures, av_controller_gesture_count(&glib.ctl), av_controller_gesture_name),
          "welcome.gestures are the controller's %d gestures",
          av_controller_gesture_count(&glib.ctl));
}

/* ==== gesture requests ==== */

typedef struct flagged { wsc_client *c; int from; uint32_t avatar; uint16_t flags; } flagged;

static int has_flagged(void *ud)
{
    flagged *f = ud;
    ge_event e;
    return ge_find_flagged(f->c, f->from, f->avatar, f->flags, &e) >= 0;
}

/* Every gesture of the controller, asked for in turn while the avatar is silent. */
static void test_requests(wsc_client *lis, wsc_client *spk, uint32_t ada, double clock_offset)
{
    int ng = av_controller_gesture_count(&glib.ctl), served = 0, right = 0, prompt = 0;
    double worst = 0, sum = 0;
    for (int g = 0; g < ng; g++) {
        const char *name = av_controller_gesture_name(&glib.ctl, g);
        char msg[128];
        snprintf(msg, sizeof msg, "{\"type\":\"gesture\",\"name\":\"%s\"}", name);
        int from = lis->nmsgs;
        double sent = wsc_now();
        wsc_send_text(spk, msg);
        flagged f = {lis, from, ada, AVP_EVENT_REQUESTED};
        wsc_wait(&world, 3.0, has_flagged, &f);
        ge_event e;
        int before = ge_find_flagged(lis, from, ada, AVP_EVENT_REQUESTED, &e);
        if (before < 0) {
            printf("  %-8s no REQUESTED event within 3 s\n", name);
            continue;
        }
        served++;
        right += ge_segment_is(&glib, e.ev.segment, name);
        prompt += before <= 1; /* decided before the request reached the worker: at most one */
        double arrival = e.at - sent, start = e.ev.start_time * 1e-6 - clock_offset - sent;
        sum += arrival;
        worst = arrival > worst ? arrival : worst;
        printf("  %-8s -> segment %u (%s), %d event(s) before it, arrived %.3f s after the "
               "request, starts %.3f s after it\n", name, e.ev.segment,
               ge_clip_of(&glib, e.ev.segment), before, arrival, start);
        wsc_wait(&world, 0.3, NULL, NULL);
    }
    CHECK(served == ng, "each of the %d gestures asked for is served within 3 s (%d)", ng, served);
    CHECK(right == ng, "by a segment of that gesture (%d of %d)", right, ng);
    CHECK(prompt == ng, "at the avatar's next decision (%d of %d)", prompt, ng);
    printf("gesture requests: mean %.3f s, worst %.3f s from request to event arrival\n",
           served ? sum / served : 0, worst);
    CHECK(wsc_find(spk, 0, "\"error\"") < 0, "known gestures draw no error");
}

static void test_refusals(wsc_client *lis, wsc_client *spk)
{
    int from = spk->nmsgs;
    wsc_send_text(spk, "{\"type\":\"gesture\",\"name\":\"juggle\"}");
    int i = wait_text_from(spk, from, "\"unknown_gesture\"", 3);
    CHECK(i >= 0 && strstr((const char *)spk->msgs[i].data, "juggle"),
          "an unknown gesture is unknown_gesture, naming it");
    CHECK(sync_pong(spk) >= 0 && !spk->closed, "and the session goes on");
    from = lis->nmsgs;
    wsc_send_text(lis, "{\"type\":\"gesture\",\"name\":\"wave\"}");
    wsc_send_text(lis, "{\"type\":\"style\",\"weights\":{\"active\":1}}");
    sync_pong(lis);
    int first = wsc_find(lis, from, "\"not_speaker\"");
    CHECK(first >= 0 && wsc_find(lis, first + 1, "\"not_speaker\"") >= 0,
          "a listener's gesture and style are not_speaker");
    /* style: known tones pass silently, an unknown one is named and ignored */
    from = spk->nmsgs;
    wsc_send_text(spk, "{\"type\":\"style\",\"weights\":{\"active\":1,\"happy\":0.5}}");
    wsc_send_text(spk, "{\"type\":\"style\",\"weights\":{}}");
    int pong = sync_pong(spk);
    CHECK(pong >= 0 && wsc_find(spk, from, "\"error\"") < 0, "known tones and {} are accepted");
    from = spk->nmsgs;
    wsc_send_text(spk, "{\"type\":\"style\",\"weights\":{\"active\":1,\"grumpy\":0.5}}");
    i = wait_text_from(spk, from, "\"unknown_style\"", 3);
    CHECK(i >= 0 && strstr((const char *)spk->msgs[i].data, "grumpy") &&
              !strstr((const char *)spk->msgs[i].data, "active"),
          "an unknown tone is unknown_style, naming it only");
    CHECK(sync_pong(spk) >= 0 && wsc_find(spk, i + 1, "\"error\"") < 0 && !spk->closed,
          "one error for one unknown tone; the session goes on");
    wsc_send_text(spk, "{\"type\":\"style\",\"weights\":{}}");
}

/* ==== style changes the kinematics ==== */

/* Mean hand speed of the segments an avatar played, weighted by play time. */
static double mean_speed(wsc_client *lis, int from, uint32_t avatar, int *nev)
{
    static ge_event ev[4096];
    int n = ge_events(lis, from, avatar, ev, 4096);
    double num = 0, den = 0;
    for (int i = 0; i + 1 < n; i++) {
        double dt = (double)(ev[i + 1].ev.start_time - ev[i].ev.start_time) * 1e-6;
        if (dt <= 0 || dt > 5)
            continue;
        num += dt * ge_segment_speed(&glib, ev[i].ev.segment);
        den += dt;
    }
    *nev = n;
    return den > 0 ? num / den : 0;
}

static void test_style_speed(wsc_client *lis)
{
    if (av_controller_tone_find(&glib.ctl, "active") < 0 ||
        av_controller_tone_find(&glib.ctl, "tired") < 0) {
        CHECK(0, "the default controller has the tones 'active' and 'tired'");
        return;
    }
    wsc_client fast = {0}, slow = {0};
    int from = lis->nmsgs;
    join(&fast, "speaker", "fast");
    join(&slow, "speaker", "slow");
    uint32_t id_fast = joined_id(lis, from, "fast"), id_slow = joined_id(lis, from, "slow");
    CHECK(id_fast && id_slow, "two more speakers join");
    wsc_send_text(&fast, "{\"type\":\"style\",\"weights\":{\"active\":1}}");
    wsc_send_text(&slow, "{\"type\":\"style\",\"weights\":{\"tired\":1}}");
    sync_pong(&fast);
    sync_pong(&slow);
    int mark = lis->nmsgs;
    wsc_client *spk[2] = {&fast, &slow};
    talk(spk, 2);
    wsc_wait(&world, 0.5, NULL, NULL);
    int nf, ns;
    double vf = mean_speed(lis, mark, id_fast, &nf), vs = mean_speed(lis, mark, id_slow, &ns);
    printf("style on %.1f s of real speech: active %.3f m/s over %d events, tired %.3f m/s over "
           "%d events (ratio %.2f)\n", speech.npackets * 0.02, vf, nf, vs, ns,
           vs > 0 ? vf / vs : 0);
    CHECK(nf >= 3 && ns >= 3, "both avatars move (%d, %d events)", nf, ns);
    CHECK(vf > vs, "the active avatar's hands move faster than the tired one's (%.3f > %.3f m/s)",
          vf, vs);
    CHECK(wsc_find(&fast, 0, "\"error\"") < 0 && wsc_find(&slow, 0, "\"error\"") < 0,
          "no errors for either speaker");
    wsc_close(&fast);
    wsc_close(&slow);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&fast);
    wsc_client_free(&slow);
}

static wsc_client lis, spk;
static json_t *welcome;
static double offset;
static uint32_t ada;

/* One daemon, a listener and a speaker (ada) joined, for every case. */
static void setup(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    fx_load_speech(&speech, TALK_S);
    if (ge_library_load(&glib) != 0)
        exit(1);
    fx_config c;
    fx_config_begin(&c);
    fx_config_add(&c, "\"workers\": 2, \"limits\": {\"audio_burst_ms\": 60000}");
    fx_config_room(&c, "lobby", NULL);
    REQUIRE(fx_daemon_start(&daemon_, &c, "avatard") == 0, "the daemon starts");
    wsc_world_init(&world, daemon_.port);
    join(&lis, "listener", NULL);
    int wi = wait_text_from(&lis, 0, "\"welcome\"", 5);
    welcome = message(&lis, wi);
    CHECK(welcome != NULL, "the listener is welcomed");
    /* server clock (µs) = local clock (s) + offset, to within the welcome's trip */
    offset = wi >= 0 ? json_integer_value(json_object_get(welcome, "server_time")) * 1e-6 -
                           lis.msgs[wi].at : 0;
    join(&spk, "speaker", "ada");
    ada = joined_id(&lis, 0, "ada");
    CHECK(ada && wait_text_from(&spk, 0, "\"welcome\"", 5) >= 0, "a speaker joins");
    wsc_wait(&world, 0.5, NULL, NULL);
}

static void teardown(void)
{
    json_decref(welcome);
    if (!spk.closed) {
        wsc_close(&spk);
        wsc_wait(&world, 0.2, NULL, NULL);
    }
    wsc_client_free(&spk);
    wsc_close(&lis);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&lis);
    wsc_world_free(&world);
    CHECK(daemon_stop(&daemon_, NULL) == 0, "the daemon stops cleanly");
    av_opus_stream_free(&speech);
    ge_library_free(&glib);
}

static void welcome_lists_inputs(void) { test_welcome(&lis, welcome); }
static void requests(void) { test_requests(&lis, &spk, ada, offset); }
static void refusals(void) { test_refusals(&lis, &spk); }

/* After the speaker has left (its last style must not linger). */
static void style_speed(void)
{
    wsc_close(&spk);
    wsc_wait(&world, 0.2, NULL, NULL);
    test_style_speed(&lis);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(welcome_lists_inputs), AV_CASE(requests),
                                         AV_CASE(refusals), AV_CASE(style_speed)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
