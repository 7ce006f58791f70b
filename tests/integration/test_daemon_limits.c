/* test_daemon_limits: limits that hold under abuse. A client that never
 * says hello is closed after the hello timeout; past max_connections a new
 * upgrade is refused (HTTP 503 server_full) while the others carry on; a
 * speaker sending ten times faster than real time is throttled (rate_limited)
 * and costs the workers no more than real time. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

#include "av_proto.h"

static wsc_world world;

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

/* The HTTP status of a WebSocket upgrade request with this Origin (NULL: none). */
static int upgrade_status(int port, const char *origin)
{
    char hdr[512], buf[2048];
    snprintf(hdr, sizeof hdr, "%s%s%sSec-WebSocket-Protocol: avatar.v1\r\n", origin ? "Origin: " : "",
             origin ? origin : "", origin ? "\r\n" : "");
    return harness_upgrade(port, hdr, buf, sizeof buf, NULL, NULL);
}

/* Hello timeout, max connections, audio bursts, speakers per room. */
static void hello_connections_audio_speakers(void)
{
    fx_config fc;
    fx_config_begin(&fc);
    fx_config_add(&fc, "\"limits\": {\"hello_timeout_ms\": 1500, \"max_connections\": 3,"
                  " \"audio_burst_ms\": 500, \"max_speakers_per_room\": 1}");
    fx_config_room(&fc, "lobby", NULL);
    daemon_proc d;
    if (fx_daemon_start(&d, &fc, "limits") != 0) {
        CHECK(0, "the daemon starts");
        return;
    }
    wsc_world_init(&world, d.port);

    /* Hello timeout. */
    wsc_client mute;
    wsc_connect(&world, &mute, NULL);
    double t0 = wsc_now();
    wsc_wait(&world, 5, is_closed, &mute);
    double took = wsc_now() - t0;
    CHECK(mute.closed && mute.close_code == 4000 + AVP_ERR_HELLO_TIMEOUT,
          "a silent client is closed with 4008 (got %d)", mute.close_code);
    /* 1.5 s, not less: with the suites running side by side on two cores
     * (Chromium among them), a client's handshake and hello took over 600 ms. */
    CHECK(took > 1.3 && took < 3.5, "after the 1.5 s hello timeout (%.2f s)", took);
    CHECK(wsc_find(&mute, 0, "\"hello_timeout\"") >= 0, "and told why");
    wsc_client_free(&mute);

    /* Max connections: three in, the fourth told server_full. */
    wsc_client c[4];
    for (int i = 0; i < 3; i++) {
        wsc_connect(&world, &c[i], NULL);
        fx_hello(&c[i], "lobby", "listener", NULL, NULL);
    }
    wsc_wait(&world, 1.0, NULL, NULL);
    wsc_connect(&world, &c[3], NULL);
    wsc_wait(&world, 3, is_closed, &c[3]);
    /* refused at the upgrade: HTTP 503 server_full (test_daemon_admission reads it) */
    CHECK(c[3].closed && c[3].failed && c[3].nmsgs == 0,
          "the fourth session is refused at the upgrade (failed %d, close %d)", c[3].failed,
          c[3].close_code);
    for (int i = 0; i < 3; i++)
        wsc_send_text(&c[i], "{\"type\":\"ping\",\"client_time\":7}");
    wsc_wait(&world, 1.0, NULL, NULL);
    int alive = 0;
    for (int i = 0; i < 3; i++)
        alive += !c[i].closed && wsc_find(&c[i], 0, "\"pong\"") >= 0;
    CHECK(alive == 3, "the three existing sessions are unaffected (%d answer)", alive);
    for (int i = 0; i < 4; i++) {
        wsc_close(&c[i]);
        wsc_client_free(&c[i]);
    }
    wsc_wait(&world, 0.5, NULL, NULL);

    /* Audio at 10x real time: 2 s of audio sent in 0.2 s. */
    wsc_client s;
    wsc_connect(&world, &s, NULL);
    fx_hello(&s, "lobby", "speaker", "zed", NULL);
    wsc_wait(&world, 1.0, NULL, NULL);
    long before = daemon_metric(d.port, "avatar_audio_frames_in_total");
    uint8_t pkt[3] = {0x08, 0xAA, 0x55}; /* SILK 20 ms; the content does not matter here */
    for (int i = 0; i < 100; i++) {
        wsc_send_audio(&s, pkt, sizeof pkt, (uint32_t)i, 0, 960);
        if (i % 10 == 9)
            wsc_wait(&world, 0.02, NULL, NULL);
    }
    wsc_wait(&world, 1.0, NULL, NULL);
    long accepted = daemon_metric(d.port, "avatar_audio_frames_in_total") - before;
    CHECK(wsc_find(&s, 0, "\"rate_limited\"") >= 0, "the flooding speaker is told rate_limited");
    CHECK(accepted >= 20 && accepted <= 45, "only real time plus the 500 ms burst gets through: "
          "%ld of 100 packets (0.2 s + 0.5 s of audio = 35)", accepted);
    CHECK(!s.closed, "throttled, not cut");
    /* One speaker per room here: a second one is refused. */
    wsc_client s2;
    wsc_connect(&world, &s2, NULL);
    fx_hello(&s2, "lobby", "speaker", "yan", NULL);
    wsc_wait(&world, 3, is_closed, &s2);
    CHECK(s2.closed && s2.close_code == 4000 + AVP_ERR_ROOM_FULL &&
              wsc_find(&s2, 0, "\"room_full\"") >= 0,
          "a speaker past max_speakers_per_room gets room_full (close %d)", s2.close_code);
    wsc_client_free(&s2);
    CHECK(daemon_metric(d.port, "avatar_rate_limited_total") >= 50, "drops counted");
    wsc_close(&s);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&s);
    double secs;
    CHECK(daemon_stop(&d, &secs) == 0, "clean exit");
    wsc_world_free(&world);
}

/* Idle timeout, per-address connection rate, allowed origins. */
static void idle_rate_origins(void)
{
    fx_config fc;
    daemon_proc d;
    double secs;
    fx_config_begin(&fc);
    fx_config_add(&fc, "\"limits\": {\"idle_timeout_s\": 1, \"connections_per_ip\": 6}");
    fx_config_add(&fc, "\"allowed_origins\": [\"http://good.example\"]");
    fx_config_room(&fc, "lobby", NULL);
    if (fx_daemon_start(&d, &fc, "limits") != 0) {
        CHECK(0, "the daemon starts again");
        return;
    }
    wsc_world_init(&world, d.port);
    wsc_client idle;
    wsc_connect(&world, &idle, NULL);
    fx_hello(&idle, "lobby", "listener", NULL, NULL);
    wsc_wait(&world, 3.5, is_closed, &idle);
    CHECK(idle.closed && idle.close_code == 1001 && strcmp(idle.close_reason, "idle") == 0,
          "a silent listener is closed as idle (close %d %s)", idle.close_code, idle.close_reason);
    wsc_client_free(&idle);
    usleep(1100000); /* a fresh second for the rate limit */
    wsc_client burst[12];
    for (int i = 0; i < 12; i++) {
        wsc_connect(&world, &burst[i], NULL);
        fx_hello(&burst[i], "lobby", "listener", NULL, NULL);
    }
    wsc_wait(&world, 1.0, NULL, NULL);
    int welcomed = 0;
    for (int i = 0; i < 12; i++) {
        welcomed += wsc_find(&burst[i], 0, "\"welcome\"") >= 0;
        wsc_close(&burst[i]);
    }
    CHECK(welcomed >= 4 && welcomed <= 6, "12 connections in a second from one address: %d "
          "admitted (limit 6)", welcomed);
    wsc_wait(&world, 0.3, NULL, NULL);
    for (int i = 0; i < 12; i++)
        wsc_client_free(&burst[i]);
    wsc_world_free(&world);
    usleep(1100000);
    /* A browser's handshake carries its page's origin (written by hand here,
     * as a browser would). */
    CHECK(upgrade_status(d.port, "http://good.example") == 101, "an allowed origin is upgraded");
    CHECK(upgrade_status(d.port, "http://evil.example") == 403, "another origin is refused (403)");
    CHECK(upgrade_status(d.port, NULL) == 101, "a client without Origin (not a browser) passes");
    CHECK(daemon_stop(&d, &secs) == 0, "clean exit");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(hello_connections_audio_speakers),
                                         AV_CASE(idle_rate_origins)};
    return AV_TEST_RUN(argc, argv, cases);
}
