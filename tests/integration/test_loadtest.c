/* test_loadtest: `avatar loadtest` against a real daemon: three speakers of
 * a recorded conversation (speech_fixture.h: real speech in two speakers'
 * RTTM turns) and two listeners for a few seconds;
 * the --json summary is complete and consistent (frames sent, events
 * received, no errors or disconnects, latency quantiles finite and
 * ordered, no violation, every relayed packet heard) and agrees with what the daemon counted in
 * /metrics. Bad inputs fail with a clear message and no run. */
#include "av_test.h"
#include "speech_fixture.h"
#include "cli_run.h"
#include "daemon_fixture.h"

#include <jansson.h>
#include <math.h>

static double num(json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static void short_run(int port, const char *wav, const char *rttm)
{
    char cmd[16384], out[1 << 16];
    long frames0 = daemon_metric(port, "avatar_audio_frames_in_total");
    snprintf(cmd, sizeof cmd, "%s loadtest --url ws://127.0.0.1:%d/ --speakers 3 --listeners 2 "
             "--churn 2 --duration 6 --ramp 0.5 --conversation %s --rttm %s --json", cli_bin(), port, wav, rttm);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "loadtest exit %d: %s", rc, out);
    json_t *o = json_loads(out, 0, NULL);
    CHECK(o != NULL, "not JSON: %s", out);
    if (!o)
        return;
    CHECK(num(o, "speakers") == 3 && num(o, "listeners") == 2, "counts of sessions");
    CHECK(fabs(num(o, "seconds") - 6) < 0.5, "seconds %g", num(o, "seconds"));
    CHECK(num(o, "churn_listeners") == 2 && num(o, "churn_connects") >= 2 &&
          num(o, "churn_disconnects") <= num(o, "churn_connects"),
          "churning listeners joined (%g) and left (%g)", num(o, "churn_connects"),
          num(o, "churn_disconnects"));
    double sent = num(o, "audio_frames_sent"), events = num(o, "events_received");
    /* A talks 5.6 s of the first 6 s, B none (RTTM); at most 6 s x 3 x 50/s */
    CHECK(sent >= 50 && sent <= 3 * 300 + 3, "audio frames sent %g", sent);
    CHECK(events > 0, "events received %g", events);
    CHECK(num(o, "errors") == 0, "errors %g: %s", num(o, "errors"),
          json_string_value(json_object_get(o, "first_error")));
    CHECK(num(o, "disconnects") == 0, "disconnects %g", num(o, "disconnects"));
    CHECK(num(o, "late_events") >= 0 && num(o, "late_events") <= events, "late events");
    json_t *lat = json_object_get(o, "event_latency_ms");
    double p50 = num(lat, "p50"), p99 = num(lat, "p99"), max = num(lat, "max");
    CHECK(isfinite(p50) && isfinite(p99) && isfinite(max), "latency %g %g %g", p50, p99, max);
    CHECK(p50 >= 0 && p50 <= p99 && p99 <= max && max < 5000, "latency ordered: %g %g %g", p50,
          p99, max);
    /* the steady part (from 1 s after the 0.5 s ramp until the 6 s end) is a
     * part of the run: no more samples, no more late events */
    json_t *st = json_object_get(o, "steady_event_latency_ms");
    CHECK(num(st, "samples") > 0 && num(st, "samples") <= num(lat, "samples") &&
              num(st, "max") <= max,
          "steady samples %g of %g, max %g of %g", num(st, "samples"), num(lat, "samples"),
          num(st, "max"), max);
    CHECK(num(o, "steady_late_events") >= 0 &&
              num(o, "steady_late_events") <= num(o, "late_events"),
          "steady late events %g of %g", num(o, "steady_late_events"), num(o, "late_events"));
    /* the room relays voices: the listeners hear every packet, in time */
    double relayed = num(o, "relay_frames_received");
    CHECK(relayed > 0 && relayed <= sent * 4, "relay frames received %g (sent %g)", relayed, sent);
    CHECK(num(o, "relay_lost") == 0, "relay frames lost %g", num(o, "relay_lost"));
    json_t *rl = json_object_get(o, "relay_latency_ms");
    CHECK(num(rl, "samples") > 0 && num(rl, "p50") >= 0 && num(rl, "p50") <= num(rl, "p99") &&
              num(rl, "p99") <= num(rl, "max") && num(rl, "max") < 5000,
          "relay latency %g %g %g over %g", num(rl, "p50"), num(rl, "p99"), num(rl, "max"),
          num(rl, "samples"));
    json_t *v = json_object_get(o, "violations");
    CHECK(num(v, "bad_segment") == 0 && num(v, "out_of_order") == 0 && num(v, "silent") == 0,
          "violations");
    /* the daemon received every frame we sent (end-of-talk markers included) */
    long frames1 = daemon_metric(port, "avatar_audio_frames_in_total");
    if (frames0 >= 0 && frames1 >= 0)
        CHECK(frames1 - frames0 == (long)sent, "daemon counted %ld frames, we sent %g",
              frames1 - frames0, sent);
    else
        CHECK(0, "no avatar_audio_frames_in_total in /metrics");
    /* listeners were sent frames, so POLLOUT was asked for and dropped: the
     * requests went through poll_modify.c's uv_poll_start (the lws plugin
     * bound to the daemon's export), which gave them to write_first.c (one
     * poll() per loop turn, the sockets were writable) instead of epoll;
     * only first registrations and removals were left to libuv */
    long writable = daemon_metric(port, "avatar_write_first_writable_total"); /* read first: */
    long presumed = daemon_metric(port, "avatar_write_first_presumed_total"); /* each a GET */
    long unneeded = daemon_metric(port, "avatar_poll_changes_unneeded_total");
    long to_libuv = daemon_metric(port, "avatar_poll_changes_libuv_total");
    CHECK(presumed > 2 * to_libuv && to_libuv > 0 && writable > 0 && writable <= presumed &&
              unneeded >= writable / 2,
          "POLLOUT requests presumed %ld (writable at once %ld), changes that needed no "
          "syscall %ld, left to libuv %ld", presumed, writable, unneeded, to_libuv);
    CHECK(daemon_metric(port, "avatar_writable_renewed_total") == 0,
          "no session waited a second for a writable callback");
    json_decref(o);
}

static void bad_inputs(int port, const char *wav, const char *dir)
{
    char cmd[16384], out[4096], rttm[4200];
    snprintf(rttm, sizeof rttm, "%s/bad.rttm", dir);
    av_test_write(rttm, "SPEAKER librivox 1 0.5 1.0 <NA> <NA> A <NA> <NA>\nSPEAKER librivox 1 x 1 <NA>\n");
    snprintf(cmd, sizeof cmd, "%s loadtest --url ws://127.0.0.1:%d/ --speakers 1 --listeners 0 "
             "--duration 1 --conversation %s --rttm %s 2>&1", cli_bin(), port, wav, rttm);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 1, "malformed RTTM: exit %d", rc);
    CHECK_ERR(out, "bad.rttm:2: SPEAKER row has 6 fields");
    snprintf(cmd, sizeof cmd, "%s loadtest --url http://127.0.0.1:%d/ --speakers 1 --listeners 0 "
             "--duration 1 --voice %s 2>&1", cli_bin(), port, wav);
    rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 2, "http URL: exit %d", rc);
    CHECK_ERR(out, "--url");
    snprintf(cmd, sizeof cmd, "%s loadtest --url ws://127.0.0.1:%d/ --speakers 1 --listeners 0 "
             "--duration 1 --conversation %s 2>&1", cli_bin(), port, wav);
    rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 2, "conversation without rttm: exit %d", rc);
    CHECK_ERR(out, "has no --rttm");
}

static char wav[4200], rttm[4200];
static const char *dir;
static daemon_proc d;

/* One daemon for both cases. */
static void setup(void)
{
    snprintf(wav, sizeof wav, "%s", speech_wav());
    snprintf(rttm, sizeof rttm, "%s", speech_rttm());
    dir = av_test_tmpdir();
    fx_config c;
    fx_config_begin(&c);
    fx_config_add(&c, "\"look_ahead_ms\": 150, \"workers\": 2");
    fx_config_room(&c, "lobby", NULL);
    int started = fx_daemon_start(&d, &c, "daemon") == 0;
    REQUIRE(started, "the daemon did not start");
}

static void teardown(void) { CHECK(daemon_stop(&d, NULL) == 0, "daemon exit"); }
static void conversation(void) { short_run(d.port, wav, rttm); }
static void refused_inputs(void) { bad_inputs(d.port, wav, dir); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(conversation), AV_CASE(refused_inputs)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
