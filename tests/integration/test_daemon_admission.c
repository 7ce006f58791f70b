/* test_daemon_admission: who gets a WebSocket, and what the others are told
 * (issue 23, items 1 and 2; PROTOCOL.md, "Refused connections"). Upgrades
 * written by hand, as any WebSocket library would send them:
 *   - no Sec-WebSocket-Protocol, or only avatar.v2: HTTP 400 naming avatar.v1,
 *     then the close (it was a 101 and a socket outside every limit);
 *   - every accepted socket counts from accept on (avatar_sockets), so
 *     silent sockets fill max_connections and the next upgrade gets 503
 *     server_full with Retry-After; once they are gone, upgrades pass again;
 *   - past connections_per_ip in a second: 429 rate_limited;
 *   - each refusal is logged at info with its reason, at most a line a
 *     second per reason (12 refusals in a burst: not 12 lines). */
#include "av_test.h"
#include "daemon_fixture.h"

#include <fcntl.h>

#define V1 "Sec-WebSocket-Protocol: avatar.v1\r\n"

/* What the daemon logged so far (its stderr, without blocking). */
static size_t drain_log(int fd, char *buf, size_t cap, size_t have)
{
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    usleep(200000);
    ssize_t r;
    while (have + 1 < cap && (r = read(fd, buf + have, cap - 1 - have)) > 0)
        have += (size_t)r;
    buf[have] = '\0';
    return have;
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

static void subprotocols(int port)
{
    char buf[4096];
    int closed;
    int st = harness_upgrade(port, "", buf, sizeof buf, &closed, NULL);
    CHECK(st == 400 && strstr(buf, "\r\n\r\nno_subprotocol: ") && strstr(buf, "avatar.v1") && closed,
          "no subprotocol offered: 400 naming avatar.v1, then the close (%d, closed %d): %.300s",
          st, closed, buf);
    st = harness_upgrade(port, "Sec-WebSocket-Protocol: avatar.v2\r\n", buf, sizeof buf, &closed, NULL);
    CHECK(st == 400 && strstr(buf, "no_subprotocol") && closed,
          "only avatar.v2 offered: 400 too, not a bare close (%d): %.200s", st, buf);
    st = harness_upgrade(port, "Sec-WebSocket-Protocol: http, avatar.v1\r\n", buf, sizeof buf, &closed, NULL);
    CHECK(st == 400, "our HTTP protocol's name before avatar.v1 cannot pick it: 400 (%d)", st);
    st = harness_upgrade(port, "Sec-WebSocket-Protocol: chat, avatar.v1\r\n", buf, sizeof buf, NULL, NULL);
    CHECK(st == 101 && strstr(buf, "Sec-WebSocket-Protocol: avatar.v1"),
          "avatar.v1 among others: upgraded to avatar.v1 (%d)", st);
}

static void sockets_count(int port, int max)
{
    int idle[8];
    for (int i = 0; i < max; i++)
        idle[i] = harness_connect(port); /* accepted, never a byte */
    usleep(300000);
    long sockets = daemon_metric(port, "avatar_sockets");
    /* the /metrics request is a socket too */
    CHECK(sockets == max + 1, "%d silent sockets count from accept on: avatar_sockets %ld", max,
          sockets);
    char buf[4096];
    int st = harness_upgrade(port, V1, buf, sizeof buf, NULL, NULL);
    CHECK(st == 503 && strstr(buf, "\r\n\r\nserver_full: ") && strstr(buf, "limits.max_connections") &&
              strcasestr(buf, "retry-after: 1"),
          "with them, max_connections (%d) is reached: 503 server_full, Retry-After (%d): %.300s",
          max, st, buf);
    for (int i = 0; i < max; i++)
        close(idle[i]);
    usleep(300000);
    CHECK(daemon_metric(port, "avatar_sockets") == 1, "closed sockets are no longer counted");
    int fd;
    st = harness_upgrade(port, V1, buf, sizeof buf, NULL, &fd);
    CHECK(st == 101, "room again: upgraded (%d)", st);
    if (fd >= 0)
        close(fd);
}

static void rate(int port, int limit)
{
    usleep(1100000); /* a fresh second for the address */
    int ok = 0, limited = 0, fds[16];
    char buf[4096];
    for (int i = 0; i < 12; i++) {
        int st = harness_upgrade(port, V1, buf, sizeof buf, NULL, &fds[i]);
        ok += st == 101;
        limited += st == 429 && strstr(buf, "\r\n\r\nrate_limited: ") &&
                   strstr(buf, "limits.connections_per_ip") != NULL;
    }
    for (int i = 0; i < 12; i++)
        if (fds[i] >= 0)
            close(fds[i]);
    /* the daemon's second may turn during the burst: a few more may pass */
    CHECK(ok >= limit && ok <= limit + 4 && ok + limited == 12,
          "12 upgrades in a second, %d per second allowed: %d upgraded, %d told 429 rate_limited",
          limit, ok, limited);
}

static void refusals_by_reason(void)
{
    daemon_proc d;
    REQUIRE(daemon_start_lobby(&d, "admission", "\"limits\": {\"max_connections\": 3, "
                               "\"connections_per_ip\": 50}, ") == 0, "the daemon starts");
    static char log[1 << 16];
    size_t have = 0;
    subprotocols(d.port);
    sockets_count(d.port, 3);
    have = drain_log(d.err_fd, log, sizeof log, have);
    CHECK(strstr(log, "info  refused a connection from") && strstr(log, "no_subprotocol: offer") &&
              strstr(log, "server_full: the server holds its 3 connections"),
          "refusals logged at info with their reasons:\n%.2000s", log);
    CHECK(count(log, "no_subprotocol") <= 2, "three no_subprotocol refusals in a second: at most "
          "two lines (%d)", count(log, "no_subprotocol"));
    CHECK(daemon_metric(d.port, "avatar_refusals_total{reason=\"no_subprotocol\"}") == 3 &&
              daemon_metric(d.port, "avatar_refusals_total{reason=\"server_full\"}") == 1,
          "/metrics counts refusals by reason");
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

static void rate_refusals(void)
{
    daemon_proc d;
    static char log[1 << 16];
    REQUIRE(daemon_start_lobby(&d, "admission_rate", "\"limits\": {\"connections_per_ip\": 5}, ") == 0,
            "the daemon starts again");
    rate(d.port, 5);
    drain_log(d.err_fd, log, sizeof log, 0);
    int lines = count(log, "rate_limited: over 5 new connections");
    CHECK(lines >= 1 && lines <= 2, "7 rate refusals in a burst: %d log lines", lines);
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(refusals_by_reason), AV_CASE(rate_refusals)};
    return AV_TEST_RUN(argc, argv, cases);
}
