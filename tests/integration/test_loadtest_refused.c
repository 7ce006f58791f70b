/* test_loadtest_refused: `avatar loadtest` survives a daemon that refuses
 * some of its connections (issue 23, item 13). Without --ramp, 30 speakers
 * join at once against a daemon that admits 10 new connections a second
 * from one address: it refuses the rest (HTTP 429, and past four times the
 * limit a close at accept), and the tool, which once crashed closing
 * connections lws had already freed, exits on its own, prints its summary
 * with the refusals counted by reason, and the admitted speakers spoke.
 * Speech: a LibriVox recording from pocketsphinx-testdata. */
#include "av_test.h"
#include "cli_run.h"
#include "daemon_fixture.h"

#include <jansson.h>

#define VOICE "/usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0930.wav"

static long num(json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    return json_is_number(v) ? (long)json_number_value(v) : -1;
}

static void loadtest_refusals(void)
{
    if (access(VOICE, R_OK) != 0)
        av_test_skip(VOICE " is missing (apt-get install pocketsphinx-testdata)");
    daemon_proc d;
    if (daemon_start_lobby(&d, "refused", "\"workers\": 1, \"limits\": {\"connections_per_ip\": 10}, ") != 0) {
        CHECK(0, "the daemon starts");
        return;
    }
    static char cmd[8192], out[1 << 16];
    snprintf(cmd, sizeof cmd, "%s loadtest --url ws://127.0.0.1:%d/ --speakers 30 --listeners 1 "
             "--duration 2 --voice %s --json 2>/dev/null", cli_bin(), d.port, VOICE);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 1, "the run ends by itself, failing for the refusals (exit %d, 139 was the "
          "crash): %.300s", rc, out);
    json_t *o = json_loads(out, 0, NULL);
    CHECK(o != NULL, "the summary is printed, as JSON: %.300s", out);
    if (o) {
        long refused = num(o, "refused");
        json_t *why = json_object_get(o, "refused_by");
        long rate = -1;
        const char *k;
        json_t *v;
        json_object_foreach(why, k, v)
            if (strstr(k, "rate_limited (HTTP 429)"))
                rate = (long)json_integer_value(v);
        /* 31 connections within the first second: 10 admitted (the daemon's
         * second may turn during the burst: then a few more) */
        CHECK(refused >= 15 && refused <= 21, "refusals counted: %ld of 31", refused);
        CHECK(rate >= 10, "most of them with the daemon's reason, rate_limited (HTTP 429): %ld",
              rate);
        long sum = 0;
        json_object_foreach(why, k, v)
            sum += (long)json_integer_value(v);
        CHECK(sum == refused, "every refusal has its reason (%ld of %ld)", sum, refused);
        CHECK(num(o, "audio_frames_sent") > 0 && num(o, "disconnects") == 0,
              "the admitted speakers spoke (%ld frames), nobody was cut", num(o, "audio_frames_sent"));
        json_decref(o);
    }
    /* the text summary too */
    snprintf(cmd, sizeof cmd, "sleep 1.1; %s loadtest --url ws://127.0.0.1:%d/ --speakers 30 "
             "--listeners 0 --duration 1 --voice %s 2>/dev/null", cli_bin(), d.port, VOICE);
    rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 1 && strstr(out, "loadtest: 30 speakers") && strstr(out, "refused ") &&
              strstr(out, "rate_limited (HTTP 429)"),
          "the text summary lists the refusals and why (exit %d): %.600s", rc, out);
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(loadtest_refusals)};
    return AV_TEST_RUN(argc, argv, cases);
}
