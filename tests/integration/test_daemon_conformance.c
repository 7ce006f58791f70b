/* test_daemon_conformance: the daemon does what PROTOCOL.md says at the
 * edges an integrator meets (issue 23, items 4-9 and 11):
 *   - a malformed hello is answered with an error that says fatal: true,
 *     then close 4001;
 *   - a ping before hello is answered (the spec allows it); any other
 *     message before hello is hello_expected, fatal, close 4006;
 *   - pong echoes client_time as the text received: a 19-digit nanosecond
 *     integer comes back equal, 5 stays 5, 1.50e3 stays 1.50e3;
 *   - WebSocket PINGs are not activity: a client sending only them is
 *     closed 1001 idle at the idle timeout (their PONGs keep coming);
 *   - telemetry comes at 5 frames a second per avatar;
 *   - a request's id comes back in the error answering it (style, gesture),
 *     and an audio frame's sequence number in the error about it. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

#include "av_proto.h"

static wsc_world world;

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }
static int has_welcome(void *ud) { return wsc_find(ud, 0, "\"welcome\"") >= 0; }
static int has_error(void *ud) { return wsc_find(ud, 0, "\"type\":\"error\"") >= 0; }

/* The text message at index i, or "". */
static const char *text_at(const wsc_client *c, int i)
{
    return i >= 0 && i < c->nmsgs && !c->msgs[i].binary ? (const char *)c->msgs[i].data : "";
}

static void bad_hello(void)
{
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, "{\"type\":\"hello\",\"role\":\"listener\"}"); /* no room */
    wsc_wait(&world, 3, is_closed, &c);
    const char *e = text_at(&c, wsc_find(&c, 0, "\"bad_message\""));
    CHECK(strstr(e, "\"fatal\":true") && c.close_code == 4000 + AVP_ERR_BAD_MESSAGE,
          "a malformed hello: error with fatal true, then close 4001 (%d): %s", c.close_code, e);
    wsc_client_free(&c);
}

static void before_hello(void)
{
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, "{\"type\":\"ping\",\"client_time\":1}");
    wsc_wait(&world, 2, has_welcome, &c); /* no welcome comes: waits for the pong */
    CHECK(wsc_find(&c, 0, "\"pong\"") >= 0 && !c.closed, "a ping before hello gets its pong");
    wsc_send_text(&c, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\"}");
    CHECK(wsc_wait(&world, 3, has_welcome, &c), "and hello after it is welcomed");
    wsc_client g;
    wsc_connect(&world, &g, NULL);
    wsc_send_text(&g, "{\"type\":\"gesture\",\"name\":\"wave\"}");
    wsc_wait(&world, 3, is_closed, &g);
    const char *e = text_at(&g, wsc_find(&g, 0, "\"hello_expected\""));
    CHECK(strstr(e, "\"fatal\":true") && g.close_code == 4000 + AVP_ERR_HELLO_EXPECTED,
          "a gesture before hello: hello_expected, fatal, close 4006 (%d)", g.close_code);
    wsc_close(&c);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&c);
    wsc_client_free(&g);
}

static void pong_echo(void)
{
    static const char *const times[] = {"1766102400123456789", "5", "5.0", "1.50e3", "-0.25"};
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\"}");
    wsc_wait(&world, 3, has_welcome, &c);
    for (int i = 0; i < 5; i++) {
        char msg[128], want[128];
        snprintf(msg, sizeof msg, "{\"type\":\"ping\",\"client_time\":%s}", times[i]);
        snprintf(want, sizeof want, "{\"type\":\"pong\",\"client_time\":%s,\"server_time\":", times[i]);
        int from = c.nmsgs;
        wsc_send_text(&c, msg);
        double end = wsc_now() + 2;
        while (wsc_find(&c, from, "\"pong\"") < 0 && wsc_now() < end)
            wsc_wait(&world, 0.02, NULL, NULL);
        const char *p = text_at(&c, wsc_find(&c, from, "\"pong\""));
        CHECK(strncmp(p, want, strlen(want)) == 0, "client_time %s is echoed unchanged: %s",
              times[i], p);
    }
    wsc_close(&c);
    wsc_client_free(&c);
}

/* Only WebSocket PINGs for longer than the 2 s idle timeout. */
static void pings_are_not_activity(void)
{
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\"}");
    wsc_wait(&world, 3, has_welcome, &c);
    double t0 = wsc_now();
    while (!c.closed && wsc_now() - t0 < 5) {
        wsc_send(&c, "keepalive", 9, WSC_PING);
        wsc_wait(&world, 0.25, is_closed, &c);
    }
    double took = wsc_now() - t0;
    CHECK(c.closed && c.close_code == 1001 && strcmp(c.close_reason, "idle") == 0 && took > 1.5 &&
              took < 3.5,
          "a client sending only WebSocket PINGs is closed 1001 idle at the 2 s timeout "
          "(%d %s after %.1f s)", c.close_code, c.close_reason, took);
    wsc_client_free(&c);
}

static void telemetry_rate(void)
{
    wsc_client l, s;
    wsc_connect(&world, &l, NULL);
    wsc_send_text(&l, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\",\"telemetry\":true}");
    wsc_connect(&world, &s, NULL);
    wsc_send_text(&s, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"speaker\",\"avatar\":\"tia\"}");
    wsc_wait(&world, 3, has_welcome, &s);
    wsc_wait(&world, 0.5, NULL, NULL);
    int from = l.nmsgs;
    wsc_wait(&world, 3.0, NULL, NULL);
    int frames = 0;
    if (getenv("CONF_DEBUG"))
        for (int i = from; i < l.nmsgs; i++)
            fprintf(stderr, "msg %d bin %d len %zu first %02x\n", i, l.msgs[i].binary, l.msgs[i].len, l.msgs[i].data[0]);
    for (int i = from; i < l.nmsgs; i++)
        frames += l.msgs[i].binary && l.msgs[i].len > 0 && l.msgs[i].data[0] == AVP_FRAME_TELEMETRY;
    /* PROTOCOL.md: 5 a second per avatar (15 a second would be 45) */
    CHECK(frames >= 12 && frames <= 17, "telemetry in 3 s for one avatar: %d frames (5 a second)",
          frames);
    wsc_close(&l);
    wsc_close(&s);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&l);
    wsc_client_free(&s);
}

static void request_ids(void)
{
    wsc_client s, l;
    wsc_connect(&world, &s, NULL);
    wsc_send_text(&s, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"speaker\",\"avatar\":\"ida\"}");
    wsc_connect(&world, &l, NULL);
    wsc_send_text(&l, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\"}");
    wsc_wait(&world, 3, has_welcome, &s);
    wsc_wait(&world, 3, has_welcome, &l);
    wsc_send_text(&s, "{\"type\":\"gesture\",\"name\":\"dab\",\"id\":\"g-1\"}");
    wsc_send_text(&s, "{\"type\":\"style\",\"weights\":{\"grumpy\":1},\"id\":\"s-2\"}");
    wsc_send_text(&s, "{\"type\":\"gesture\",\"name\":\"dab\"}");
    uint8_t bad[8] = {0x01, 0, 0xc0, 0x03, 0x39, 0x30, 0, 0}; /* 960 samples, seq 12345, no packet */
    wsc_send(&s, bad, sizeof bad, 1);
    wsc_wait(&world, 1.0, NULL, NULL);
    const char *g = text_at(&s, wsc_find(&s, 0, "\"unknown_gesture\""));
    const char *st = text_at(&s, wsc_find(&s, 0, "\"unknown_style\""));
    CHECK(strstr(g, "\"id\":\"g-1\""), "the gesture's error echoes its id g-1: %s", g);
    CHECK(strstr(st, "\"id\":\"s-2\""), "the style's error echoes its id s-2: %s", st);
    int second = wsc_find(&s, wsc_find(&s, 0, "\"unknown_gesture\"") + 1, "\"unknown_gesture\"");
    CHECK(second >= 0 && !strstr(text_at(&s, second), "\"id\""),
          "a request without id gets an error without one: %s", text_at(&s, second));
    const char *a = text_at(&s, wsc_find(&s, 0, "\"bad_frame\""));
    CHECK(strstr(a, "\"seq\":12345"), "a bad audio frame's error names its seq 12345: %s", a);
    wsc_send(&l, bad, sizeof bad, 1);
    wsc_wait(&world, 1.0, has_error, &l);
    const char *n = text_at(&l, wsc_find(&l, 0, "\"type\":\"error\""));
    CHECK(strstr(n, "\"seq\":12345"), "so does audio from a listener: %s", n);
    wsc_close(&s);
    wsc_close(&l);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&s);
    wsc_client_free(&l);
}

static daemon_proc d;

/* One daemon for the cases that need no settings of their own. */
static void setup(void)
{
    REQUIRE(daemon_start_lobby(&d, "conformance", "") == 0, "the daemon starts");
    wsc_world_init(&world, d.port);
}

static void teardown(void)
{
    wsc_world_free(&world);
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

/* Its own daemon, with a 2 s idle timeout. */
static void idle_pings(void)
{
    daemon_proc idle;
    REQUIRE(daemon_start_lobby(&idle, "conformance_idle", "\"limits\": {\"idle_timeout_s\": 2}, ") == 0,
            "the daemon starts with a 2 s idle timeout");
    wsc_world_free(&world); /* the clients' world moves to this daemon, and back */
    wsc_world_init(&world, idle.port);
    pings_are_not_activity();
    wsc_world_free(&world);
    wsc_world_init(&world, d.port);
    CHECK(daemon_stop(&idle, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(bad_hello), AV_CASE(before_hello),
                                         AV_CASE(pong_echo), AV_CASE(telemetry_rate),
                                         AV_CASE(request_ids), AV_CASE(idle_pings)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
