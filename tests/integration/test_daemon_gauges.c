/* test_daemon_gauges: /metrics' gauges equal the counts they name (issue 23,
 * item 16). Sessions that join, and hellos that are refused in every way a
 * hello can be (avatar_taken and room_full for `both` and `speaker`, a
 * malformed hello, an unknown room), then everyone leaving: after each step
 * avatar_connections, avatar_listeners and avatar_speakers are compared
 * with the sessions this test holds open (refused `both` hellos once drove
 * avatar_listeners to -1, then -3). The daemon walks its sessions too and
 * logs "gauges drifted" if its counts disagree with them: never here. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

#include <fcntl.h>

static wsc_world world;

static int has_welcome(void *ud) { return wsc_find(ud, 0, "\"welcome\"") >= 0; }
static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

/* The three gauges against what the test holds open. */
static void expect(int port, long conns, long listeners, long speakers, const char *when)
{
    usleep(300000); /* closes reach the daemon */
    long c = daemon_metric(port, "avatar_connections"), l = daemon_metric(port, "avatar_listeners"),
         s = daemon_metric(port, "avatar_speakers");
    CHECK(c == conns && l == listeners && s == speakers,
          "%s: connections %ld (want %ld), listeners %ld (want %ld), speakers %ld (want %ld)",
          when, c, conns, l, listeners, s, speakers);
}

/* A session whose hello is refused: connect, say it, wait for the close. */
static int refused(const char *text, const char *name)
{
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, text);
    wsc_wait(&world, 3, is_closed, &c);
    int ok = c.closed && wsc_find(&c, 0, name) >= 0;
    wsc_client_free(&c);
    return ok;
}

static void gauges_follow_sessions(void)
{
    daemon_proc d;
    /* about 21 connections and /metrics reads in a second: above the
     * per-address rate (20 a second), which is not what this test is about */
    if (daemon_start_lobby(&d, "gauges", "\"limits\": {\"max_speakers_per_room\": 2, "
                           "\"connections_per_ip\": 1000}, ") != 0) {
        CHECK(0, "the daemon starts");
        return;
    }
    wsc_world_init(&world, d.port);
    wsc_client l[2], ann, bob;
    for (int i = 0; i < 2; i++) {
        wsc_connect(&world, &l[i], NULL);
        fx_hello(&l[i], "lobby", "listener", NULL, NULL);
    }
    wsc_connect(&world, &ann, NULL);
    fx_hello(&ann, "lobby", "both", "ann", NULL);
    wsc_connect(&world, &bob, NULL);
    fx_hello(&bob, "lobby", "speaker", "bob", NULL);
    CHECK(wsc_wait(&world, 5, has_welcome, &bob) && wsc_wait(&world, 5, has_welcome, &ann),
          "two listeners, a both and a speaker are welcomed");
    expect(d.port, 4, 3, 2, "joined");

    int ok = 1;
    for (int i = 0; i < 3; i++)
        ok &= refused("{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"both\",\"avatar\":\"ann\"}",
                      "\"avatar_taken\"");
    CHECK(ok, "three `both` hellos for ann are refused with avatar_taken");
    expect(d.port, 4, 3, 2, "after three refused `both` hellos");
    ok = refused("{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"speaker\",\"avatar\":\"ann\"}",
                 "\"avatar_taken\"") &&
         refused("{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"both\",\"avatar\":\"cy\"}",
                 "\"room_full\"") &&
         refused("{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"speaker\",\"avatar\":\"cy\"}",
                 "\"room_full\"") &&
         refused("{\"type\":\"hello\",\"room\":\"attic\",\"role\":\"both\",\"avatar\":\"cy\"}",
                 "\"no_such_room\"") &&
         refused("{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"both\"}", "\"bad_message\"");
    CHECK(ok, "avatar_taken, room_full (both, speaker), no_such_room and a malformed hello "
          "are refused");
    expect(d.port, 4, 3, 2, "after every kind of refused hello");

    wsc_close(&ann);
    wsc_close(&l[0]);
    wsc_wait(&world, 0.5, NULL, NULL);
    expect(d.port, 2, 1, 1, "a both and a listener left");
    wsc_close(&bob);
    wsc_close(&l[1]);
    wsc_wait(&world, 0.5, NULL, NULL);
    expect(d.port, 0, 0, 0, "everyone left");
    wsc_client_free(&ann);
    wsc_client_free(&bob);
    wsc_client_free(&l[0]);
    wsc_client_free(&l[1]);
    wsc_world_free(&world);

    static char log[1 << 16];
    fcntl(d.err_fd, F_SETFL, fcntl(d.err_fd, F_GETFL) | O_NONBLOCK);
    ssize_t n = read(d.err_fd, log, sizeof log - 1);
    log[n > 0 ? n : 0] = '\0';
    CHECK(!strstr(log, "gauges drifted"), "the daemon's own walk of its sessions agrees: %.500s",
          strstr(log, "gauges drifted") ? strstr(log, "gauges drifted") : "");
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(gauges_follow_sessions)};
    return AV_TEST_RUN(argc, argv, cases);
}
