/* test_rtp_ingest: Opus over RTP from a gateway (issue 20; PROTOCOL.md,
 * "Gateways and RTP"), end to end on loopback with real speech.
 *
 * The real daemon listens for RTP (rtp.listen); a gateway session declares
 * streams and a listener watches the room. Then:
 *   - our own sender sends the Debian speech recording, Opus-encoded, as RTP
 *     at real-time pace with packets swapped, duplicated and dropped: the
 *     declared avatar joins, speaks and gets gesture events flagged
 *     speaking, at the listener and at the gateway; /metrics counts the
 *     duplicates, the losses and the FEC hand-overs; the spurt ends when
 *     the packets stop;
 *   - spoofed packets (an undeclared SSRC from the declared port, the
 *     declared SSRC from another port, another payload type) are dropped
 *     and counted, and make no avatar speak;
 *   - real third-party senders: GStreamer (gst-launch-1.0 ... opusenc !
 *     rtpopuspay ! udpsink) and ffmpeg (-c:a libopus -f rtp) send the same
 *     recording, each for a declared avatar, and its events come back;
 *   - the gateway disappears: its avatars leave, the stream gauge falls to
 *     zero, and its streams' packets are undeclared from then on;
 *   - `avatar loadtest --rtp` drives the daemon this way: its listeners get
 *     events for every speaker's avatar, none late, no error.
 * The GStreamer and ffmpeg parts skip without the tools (setup.sh installs
 * them) and fail under CI=true. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "gesture_events.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <jansson.h>
#include <netinet/in.h>
#include <sys/socket.h>

static wsc_world world;
static daemon_proc daemon_;
static int rtp_port;
static av_opus_stream speech;

/* ==== UDP ==== */

/* A UDP socket on 127.0.0.1:port (0: any); *port_out its port. */
static int udp_bound(int port, int *port_out)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    socklen_t n = sizeof a;
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) != 0 ||
        getsockname(fd, (struct sockaddr *)&a, &n) != 0) {
        fprintf(stderr, "FAIL: cannot bind a UDP socket on loopback\n");
        exit(1);
    }
    if (port_out)
        *port_out = ntohs(a.sin_port);
    return fd;
}

static int free_udp_port(void)
{
    int port, fd = udp_bound(0, &port);
    close(fd);
    return port;
}

static void send_rtp(int fd, uint16_t seq, uint32_t ts, uint32_t ssrc, int pt, int marker,
                     const uint8_t *payload, size_t n)
{
    uint8_t b[1500] = {0x80, (uint8_t)((marker ? 0x80 : 0) | pt), (uint8_t)(seq >> 8), (uint8_t)seq,
                       (uint8_t)(ts >> 24), (uint8_t)(ts >> 16), (uint8_t)(ts >> 8), (uint8_t)ts,
                       (uint8_t)(ssrc >> 24), (uint8_t)(ssrc >> 16), (uint8_t)(ssrc >> 8),
                       (uint8_t)ssrc};
    memcpy(b + 12, payload, n);
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons((uint16_t)rtp_port)};
    inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
    if (sendto(fd, b, 12 + n, 0, (struct sockaddr *)&to, sizeof to) != (ssize_t)(12 + n))
        fprintf(stderr, "sendto: %s\n", strerror(errno));
}

/* Packet p of the speech as RTP: sequence p, timestamp p * 960, marker on the first. */
static void send_speech(int fd, int p, uint32_t ssrc, int pt)
{
    int k = p % speech.npackets;
    send_rtp(fd, (uint16_t)p, (uint32_t)p * 960, ssrc, pt, p == 0, speech.data + speech.offset[k],
             (size_t)speech.len[k]);
}

/* ==== WebSocket ==== */

typedef struct want { wsc_client *c; const char *needle; int from; } want;

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, w->from, w->needle) >= 0 || w->c->closed;
}

static int wait_text_from(wsc_client *c, int from, const char *needle, double secs)
{
    want w = {c, needle, from};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, from, needle);
}

static int join(wsc_client *c, const char *role)
{
    if (wsc_connect(&world, c, AVP_SUBPROTOCOL) != 0)
        return -1;
    fx_hello(c, "lobby", role, NULL, NULL);
    return wait_text_from(c, 0, "\"welcome\"", 5) >= 0 ? 0 : -1;
}

/* Declares a stream; its avatar id, or 0 (the reply's text in why). */
static uint32_t declare(wsc_client *gw, uint32_t ssrc, const char *avatar, int pt, int src_port,
                        char *why, size_t cap)
{
    char msg[400], needle[64];
    snprintf(msg, sizeof msg, "{\"type\":\"declare\",\"ssrc\":%u,\"room\":\"lobby\",\"avatar\":"
             "\"%s\",\"payload_type\":%d,\"source\":\"127.0.0.1:%d\",\"id\":\"d%u\"}", ssrc, avatar,
             pt, src_port, ssrc);
    int from = gw->nmsgs;
    wsc_send_text(gw, msg);
    snprintf(needle, sizeof needle, "\"d%u\"", ssrc);
    int i = wait_text_from(gw, from, needle, 5);
    snprintf(why, cap, "%s", i >= 0 ? (const char *)gw->msgs[i].data : "(no answer)");
    json_t *j = i >= 0 ? json_loads(why, 0, NULL) : NULL;
    uint32_t id = j && strcmp(json_string_value(json_object_get(j, "type")), "declared") == 0
                      ? (uint32_t)json_integer_value(json_object_get(j, "avatar_id")) : 0;
    json_decref(j);
    return id;
}

typedef struct speaking_want { wsc_client *c; uint32_t avatar; int from; } speaking_want;

/* An event of the avatar flagged speaking: its voice reached its controller. */
static int has_speaking_event(void *ud)
{
    speaking_want *w = ud;
    ge_event e;
    return ge_find_flagged(w->c, w->from, w->avatar, AVP_EVENT_SPEAKING, &e) >= 0;
}

static int wait_speaking_event(wsc_client *c, int from, uint32_t avatar, double secs)
{
    speaking_want w = {c, avatar, from};
    wsc_wait(&world, secs, has_speaking_event, &w);
    return has_speaking_event(&w);
}

static long metric(const char *name) { return daemon_metric(daemon_.port, name); }

/* ==== Our own sender: reordered, duplicated, lost ==== */

typedef struct impaired { int swapped, duplicated, dropped; } impaired;

/* count packets of speech at real-time pace from fd as ssrc; every 10th
 * swapped with the next, every 15th sent twice, every 25th never sent. */
static impaired talk_impaired(int fd, uint32_t ssrc, int count)
{
    impaired im = {0};
    double t0 = wsc_now();
    for (int p = 0; p < count; p++) {
        int order = p;
        if (p % 10 == 8)
            order = p + 1, im.swapped++;
        else if (p % 10 == 9)
            order = p - 1;
        int k = order % speech.npackets, copies = order % 25 == 24 ? 0 : order % 15 == 14 ? 2 : 1;
        for (int c = 0; c < copies; c++)
            send_rtp(fd, (uint16_t)(65500 + order), 12345u + (uint32_t)order * 960, ssrc, 111,
                     order == 0, speech.data + speech.offset[k], (size_t)speech.len[k]);
        im.duplicated += copies == 2;
        im.dropped += copies == 0 && order < count - 1; /* the last one lost is never missed */
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
    return im;
}

static void test_own_sender(wsc_client *gw, wsc_client *ls)
{
    int src_port, other_port;
    int fd = udp_bound(0, &src_port), other = udp_bound(0, &other_port);
    char why[512];
    uint32_t id = declare(gw, 1111, "own", 111, src_port, why, sizeof why);
    CHECK(id > 0, "stream 1111 declared: %s", why);
    char needle[64];
    snprintf(needle, sizeof needle, "\"id\":%u", id);
    CHECK(wait_text_from(ls, 0, needle, 3) >= 0, "the listener is told the avatar joined");

    uint32_t again = declare(gw, 1111, "own2", 111, src_port, why, sizeof why);
    CHECK(again == 0 && strstr(why, "bad_stream") && strstr(why, "declared already"),
          "a second declare of the stream is refused: %s", why);
    CHECK(declare(gw, 1112, "own", 111, src_port, why, sizeof why) == 0 &&
          strstr(why, "already speaking"), "a declare of a speaking avatar is refused: %s", why);
    uint32_t named = 0;
    {
        int from_gw = gw->nmsgs;
        wsc_send_text(gw, "{\"type\":\"declare\",\"ssrc\":7,\"avatar\":\"h\",\"payload_type\":111,"
                          "\"source\":\"example.com:5004\",\"id\":\"byname\"}");
        int i = wait_text_from(gw, from_gw, "\"byname\"", 5);
        named = i >= 0 && strstr((const char *)gw->msgs[i].data, "\"declared\"") ? 1 : 0;
        CHECK(i >= 0 && !named && strstr((const char *)gw->msgs[i].data, "not an IP address"),
              "a source by host name is refused: %s", i >= 0 ? (const char *)gw->msgs[i].data : "-");
    }
    CHECK(!gw->closed, "refusals leave the gateway open");

    /* spoofed: none of these is the declared (source, SSRC, payload type) */
    long undeclared0 = metric("avatar_rtp_undeclared_total");
    long wrong_pt0 = metric("avatar_rtp_wrong_payload_type_total");
    int from = ls->nmsgs;
    for (int p = 0; p < 50; p++) {
        send_speech(fd, p, 2222, 111);   /* an undeclared SSRC from the declared port */
        send_speech(other, p, 1111, 111); /* the declared SSRC from another port */
        send_speech(fd, p, 1111, 0);     /* another payload type */
        wsc_wait(&world, 0.02, NULL, NULL);
    }
    wsc_wait(&world, 0.5, NULL, NULL);
    CHECK(metric("avatar_rtp_undeclared_total") - undeclared0 == 100,
          "undeclared SSRC and wrong source port: 100 packets dropped and counted (%ld)",
          metric("avatar_rtp_undeclared_total") - undeclared0);
    CHECK(metric("avatar_rtp_wrong_payload_type_total") - wrong_pt0 == 50,
          "another payload type: 50 dropped and counted");
    CHECK(wsc_find(ls, from, "\"speaking\":true") < 0, "no avatar spoke from spoofed packets");

    long dup0 = metric("avatar_rtp_duplicates_total"), lost0 = metric("avatar_rtp_lost_total"),
         fec0 = metric("avatar_rtp_fec_total"), late0 = metric("avatar_rtp_late_total");
    from = ls->nmsgs;
    int gfrom = gw->nmsgs;
    impaired im = talk_impaired(fd, 1111, 200); /* 4 s, across the sequence wrap */
    snprintf(needle, sizeof needle, "\"avatar\":%u,\"speaking\":true", id);
    CHECK(wait_text_from(ls, from, needle, 2) >= 0, "the avatar speaks (listener)");
    CHECK(wait_speaking_event(ls, from, id, 3), "events flagged speaking for the avatar (listener)");
    CHECK(wait_speaking_event(gw, gfrom, id, 1), "... and at the gateway");
    long dups = metric("avatar_rtp_duplicates_total") - dup0,
         lost = metric("avatar_rtp_lost_total") - lost0, fec = metric("avatar_rtp_fec_total") - fec0;
    CHECK(dups == im.duplicated, "duplicates dropped: %ld of %d sent", dups, im.duplicated);
    /* A swapped packet that comes after the hold time (this process stalled
     * on a loaded machine) was given up already: lost, then late. */
    long late = metric("avatar_rtp_late_total") - late0;
    CHECK(lost == im.dropped + late && late <= 3, "losses given up: %ld for %d dropped and %ld "
          "late", lost, im.dropped, late);
    CHECK(fec >= im.dropped && fec <= lost, "concealed from the next packet's FEC: %ld", fec);
    snprintf(needle, sizeof needle, "\"avatar\":%u,\"speaking\":false", id);
    CHECK(wait_text_from(ls, from, needle, 2) >= 0, "the talk spurt ends when the packets stop");
    CHECK(metric("avatar_rtp_packets_total") > 0 && metric("avatar_rtp_batches_total") > 0,
          "packets and recvmmsg batches counted");

    /* 3 s of voice at once: beyond limits.audio_burst_ms (1 s) it is dropped,
     * and the gateway is told which stream */
    long limited0 = metric("avatar_rtp_rate_limited_total");
    gfrom = gw->nmsgs;
    for (int p = 0; p < 150; p++)
        send_speech(fd, 1000 + p, 1111, 111);
    CHECK(wait_text_from(gw, gfrom, "\"rate_limited\"", 3) >= 0 &&
          wait_text_from(gw, gfrom, "stream ssrc 1111:", 1) >= 0,
          "the gateway is told stream 1111 is rate-limited");
    long limited = metric("avatar_rtp_rate_limited_total") - limited0;
    CHECK(limited >= 90 && limited <= 110, "about 100 of its 150 packets dropped (%ld)", limited);
    close(fd);
    close(other);
}

/* ==== Third-party senders ==== */

static int have(const char *tool)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "command -v %s >/dev/null 2>&1", tool);
    if (system(cmd) == 0)
        return 1;
    if (getenv("CI") && strcmp(getenv("CI"), "true") == 0) {
        fprintf(stderr, "FAIL: %s is missing (setup.sh installs it)\n", tool);
        exit(1);
    }
    fprintf(stderr, "note: %s is missing; its part is skipped (./setup.sh test installs it)\n", tool);
    return 0;
}

/* Runs argv for `secs` seconds (SIGINT, then SIGKILL) or until it ends. */
static void run_for(char *const argv[], double secs)
{
    pid_t parent = getpid(), pid = fork();
    if (pid == 0) {
        harness_die_with_parent(parent);
        int null = open("/dev/null", O_WRONLY);
        dup2(null, 1);
        execvp(argv[0], argv);
        _exit(127);
    }
    double end = wsc_now() + secs;
    int st;
    while (wsc_now() < end && waitpid(pid, &st, WNOHANG) == 0)
        wsc_wait(&world, 0.05, NULL, NULL);
    if (waitpid(pid, &st, WNOHANG) == 0) {
        kill(pid, SIGINT);
        for (int i = 0; i < 100 && waitpid(pid, &st, WNOHANG) == 0; i++)
            usleep(10000);
        kill(pid, SIGKILL);
        waitpid(pid, &st, 0);
    }
}

static void check_sender(wsc_client *gw, wsc_client *ls, const char *tool, uint32_t ssrc, int pt,
                         char *const argv[], int src_port)
{
    char why[512];
    uint32_t id = declare(gw, ssrc, tool, pt, src_port, why, sizeof why);
    CHECK(id > 0, "%s: stream %u declared: %s", tool, ssrc, why);
    int from = ls->nmsgs;
    long undeclared0 = metric("avatar_rtp_undeclared_total");
    run_for(argv, 6);
    CHECK(wait_speaking_event(ls, from, id, 3), "%s: events flagged speaking for its avatar %u",
          tool, id);
    CHECK(metric("avatar_rtp_undeclared_total") == undeclared0,
          "%s: every packet was the declared stream's", tool);
    char msg[200];
    snprintf(msg, sizeof msg, "{\"type\":\"undeclare\",\"ssrc\":%u}", ssrc);
    wsc_send_text(gw, msg);
    char needle[64];
    snprintf(needle, sizeof needle, "\"left\",\"avatar\":%u", id);
    CHECK(wait_text_from(ls, from, needle, 3) >= 0, "%s: undeclared, its avatar left", tool);
}

static void test_gstreamer(wsc_client *gw, wsc_client *ls)
{
    if (!have("gst-launch-1.0"))
        return;
    int src_port = free_udp_port();
    char loc[4200], ssrc[32], port[32], bind[32];
    snprintf(loc, sizeof loc, "location=%s", speech_wav());
    snprintf(ssrc, sizeof ssrc, "ssrc=%u", 3333u);
    snprintf(port, sizeof port, "port=%d", rtp_port);
    snprintf(bind, sizeof bind, "bind-port=%d", src_port);
    char *argv[] = {"gst-launch-1.0", "-q", "filesrc", loc, "!", "wavparse", "!", "audioconvert",
                    "!", "audioresample", "!", "opusenc", "!", "rtpopuspay", ssrc, "pt=96", "!",
                    "udpsink", "host=127.0.0.1", port, bind, NULL};
    check_sender(gw, ls, "gstreamer", 3333, 96, argv, src_port);
}

static void test_ffmpeg(wsc_client *gw, wsc_client *ls)
{
    if (!have("ffmpeg"))
        return;
    int src_port = free_udp_port();
    char url[128];
    snprintf(url, sizeof url, "rtp://127.0.0.1:%d?localrtpport=%d", rtp_port, src_port);
    char *argv[] = {"ffmpeg", "-hide_banner", "-loglevel", "error", "-nostdin", "-re", "-t", "5",
                    "-i", (char *)speech_wav(), "-c:a", "libopus", "-ssrc", "4444",
                    "-payload_type", "111", "-f", "rtp", url, NULL};
    check_sender(gw, ls, "ffmpeg", 4444, 111, argv, src_port);
}

/* ==== The gateway disappears ==== */

static void test_gateway_gone(wsc_client *ls)
{
    wsc_client gw = {0};
    CHECK(join(&gw, "gateway") == 0, "a second gateway joins");
    int src_port, fd = udp_bound(0, &src_port);
    char why[512];
    long streams0 = metric("avatar_rtp_streams"); /* the first gateway's own */
    uint32_t a = declare(&gw, 5555, "g1", 111, src_port, why, sizeof why);
    uint32_t b = declare(&gw, 5556, "g2", 111, src_port, why, sizeof why);
    CHECK(a && b, "two streams declared from one port (an SFU's socket)");
    for (int p = 0; p < 25; p++) {
        send_speech(fd, p, 5555, 111);
        send_speech(fd, p, 5556, 111);
        wsc_wait(&world, 0.02, NULL, NULL);
    }
    CHECK(metric("avatar_rtp_streams") == streams0 + 2, "two streams more (%ld)",
          metric("avatar_rtp_streams") - streams0);
    int from = ls->nmsgs;
    wsc_close(&gw);
    char na[64], nb[64];
    snprintf(na, sizeof na, "\"left\",\"avatar\":%u", a);
    snprintf(nb, sizeof nb, "\"left\",\"avatar\":%u", b);
    CHECK(wait_text_from(ls, from, na, 3) >= 0 && wait_text_from(ls, from, nb, 3) >= 0,
          "the gateway gone, both its avatars left");
    CHECK(metric("avatar_rtp_streams") == streams0, "its streams are gone");
    long u0 = metric("avatar_rtp_undeclared_total");
    send_rtp(fd, 30, 30 * 960, 5555, 111, 0, speech.data, (size_t)speech.len[0]);
    wsc_wait(&world, 0.3, NULL, NULL);
    CHECK(metric("avatar_rtp_undeclared_total") == u0 + 1, "its stream's packets are undeclared now");
    wsc_client_free(&gw);
    close(fd);
}

/* ==== The load tool's RTP mode ==== */

static void test_loadtest_rtp(void)
{
    char cmd[8400], out[16384];
    snprintf(cmd, sizeof cmd, "%s/avatar loadtest --url ws://127.0.0.1:%d/ --speakers 8 "
             "--listeners 2 --duration 4 --ramp 1 --rtp 127.0.0.1:%d --voice %s --json 2>&1",
             getenv("AVATAR_BIN"), daemon_.port, rtp_port, speech_wav());
    long packets0 = metric("avatar_rtp_packets_total");
    int rc = av_test_run(cmd, out, sizeof out);
    json_t *j = json_loads(strchr(out, '{') ? strchr(out, '{') : out, JSON_DISABLE_EOF_CHECK, NULL);
    CHECK(rc == 0 && j, "loadtest --rtp ran clean (exit %d): %.300s", rc, out);
    long sent = (long)json_integer_value(json_object_get(j, "audio_frames_sent"));
    CHECK(sent > 8 * 4 * 40 && metric("avatar_rtp_packets_total") - packets0 == sent,
          "its %ld RTP packets all reached the daemon", sent);
    CHECK(json_integer_value(json_object_get(j, "events_received")) > 0 &&
          json_integer_value(json_object_get(json_object_get(j, "event_latency_ms"), "samples")) > 0,
          "events with their latency from RTP packet to event");
    CHECK(json_integer_value(json_object_get(j, "late_events")) == 0 &&
          json_integer_value(json_object_get(j, "errors")) == 0, "none late, no errors");
    json_decref(j);
}

/* One daemon with an RTP listener; each step builds on the one before. */
static void rtp_ingest(void)
{
    fx_load_speech(&speech, 0);
    rtp_port = free_udp_port();
    char extra[200];
    snprintf(extra, sizeof extra, "\"workers\": 2, \"rtp\": {\"listen\": [\"127.0.0.1:%d\"]}, ",
             rtp_port);
    REQUIRE(daemon_start_lobby(&daemon_, "rtp_ingest", extra) == 0,
            "the daemon starts with rtp.listen");
    CHECK(wsc_world_init(&world, daemon_.port) == 0, "client context");
    wsc_client gw = {0}, ls = {0}, sp = {0};
    CHECK(join(&gw, "gateway") == 0, "a gateway joins");
    CHECK(join(&ls, "listener") == 0, "a listener joins");
    CHECK(wsc_find(&gw, 0, "\"role\":\"gateway\"") >= 0, "welcome says role gateway");
    /* a non-gateway cannot declare */
    CHECK(join(&sp, "listener") == 0, "another listener joins");
    char why[512];
    CHECK(declare(&sp, 9, "x", 111, 5004, why, sizeof why) == 0 && strstr(why, "not gateway"),
          "a listener's declare is refused: %s", why);
    test_own_sender(&gw, &ls);
    test_gstreamer(&gw, &ls);
    test_ffmpeg(&gw, &ls);
    test_gateway_gone(&ls);
    test_loadtest_rtp();
    wsc_client_free(&gw);
    wsc_client_free(&ls);
    wsc_client_free(&sp);
    wsc_world_free(&world);
    CHECK(daemon_stop(&daemon_, NULL) == 0, "the daemon stops cleanly");
    av_opus_stream_free(&speech);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(rtp_ingest)};
    return AV_TEST_RUN(argc, argv, cases);
}
