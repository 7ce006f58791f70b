/* test_daemon_http: the real daemon on a loopback port: /healthz, /metrics,
 * the web root, 404s, a clean SIGTERM exit within 2 s, and clear start-up
 * errors (port in use, bad config key, missing config file). */
#include "av_test.h"
#include "daemon_harness.h"

static int run_status(const char *args, char *out, size_t cap)
{
    const char *bin = getenv("AVATAR_BIN");
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s/avatard %s 2>&1", bin ? bin : "build/server", args);
    return av_test_run(cmd, out, cap);
}

/* No rooms: this test is about HTTP and the process, not controllers. */
static void http_and_process(void)
{
    const char *tmp = av_test_tmpdir();
    char norooms[4200];
    snprintf(norooms, sizeof norooms, "%s/norooms.json", tmp);
    av_test_write(norooms, "{\"rooms\": {}}");
    daemon_proc d;
    const char *args[] = {"--config", norooms, NULL};
    CHECK(daemon_start(&d, args) == 0, "daemon starts and prints its URL");
    if (d.port <= 0)
        return;
    static char buf[1 << 16];
    CHECK(http_get(d.port, "/healthz", buf, sizeof buf) == 200 && strstr(buf, "\"ok\""),
          "/healthz answers ok: %.200s", buf);
    CHECK(http_get(d.port, "/metrics", buf, sizeof buf) == 200 &&
              strstr(buf, "# TYPE avatar_connections gauge") &&
              strstr(buf, "avatar_packet_to_event_seconds_bucket{le=\"+Inf\"}"),
          "/metrics is Prometheus text with the latency histograms");
    CHECK(http_get(d.port, "/", buf, sizeof buf) == 200 && strstr(buf, "text/html"),
          "the web client is served at /");
    CHECK(http_get(d.port, "/no/such/file", buf, sizeof buf) == 404, "unknown paths give 404");

    /* A second daemon on the same port fails clearly. */
    char cmdargs[4400], out[8192];
    snprintf(cmdargs, sizeof cmdargs, "--config %s --port %d", norooms, d.port);
    CHECK(run_status(cmdargs, out, sizeof out) == 1 && strstr(out, "cannot listen on"),
          "port in use: exit 1 and a message, got: %s", out);

    double secs;
    int rc = daemon_stop(&d, &secs);
    CHECK(rc == 0, "SIGTERM exits 0, got %d", rc);
    CHECK(secs < 2.0, "SIGTERM exit took %.2f s, limit 2 s", secs);

}

/* The embedded default (no config at all): every file it names exists in
 * a fresh clone or is built by the build; the lobby's library is served. */
static void embedded_default(void)
{
    static char buf[1 << 16];
    daemon_proc def;
    const char *none[] = {NULL};
    CHECK(daemon_start(&def, none) == 0, "the embedded default starts");
    if (def.port > 0) {
        CHECK(http_get(def.port, "/library/lobby/manifest.json", buf, sizeof buf) == 200 &&
                  strstr(buf, "\"avatar-library\""), "the lobby's library manifest is served");
        CHECK(daemon_stop(&def, NULL) == 0, "the embedded default stops cleanly");
    }

}

/* The reference config, as documented, with the build's paths filled in
 * (configs/avatard.json.in -> BUILD/configs/avatard.json), loads and runs. */
static void reference_config(void)
{
    daemon_proc def;
    char refcfg[4200];
    snprintf(refcfg, sizeof refcfg, "%s/configs/avatard.json", getenv("AVATAR_BUILD_ROOT"));
    const char *ref[] = {"--config", refcfg, NULL};
    CHECK(daemon_start(&def, ref) == 0, "the reference config starts the daemon");
    if (def.port > 0)
        CHECK(daemon_stop(&def, NULL) == 0, "and it stops cleanly");

}

/* Bad configs and flags stop the start with a message naming them. */
static void config_errors(void)
{
    const char *dir = av_test_tmpdir();
    char cfg[4200], cmdargs[4400], out[8192];
    snprintf(cfg, sizeof cfg, "%s/bad.json", dir);
    av_test_write(cfg, "{\"port\": 0, \"limits\": {\"max_conections\": 10}}");
    snprintf(cmdargs, sizeof cmdargs, "--config %s", cfg);
    CHECK(run_status(cmdargs, out, sizeof out) == 1 && strstr(out, "unknown key 'limits.max_conections'"),
          "bad config key named: %s", out);
    /* Below the protocol's 4096-byte floor, every join would break (no
     * welcome fits): refused at load, naming the key and the range. */
    av_test_write(cfg, "{\"port\": 0, \"limits\": {\"max_message_bytes\": 1024}}");
    CHECK(run_status(cmdargs, out, sizeof out) == 1 &&
              strstr(out, "'limits.max_message_bytes' must be an integer from 4096"),
          "max_message_bytes below 4096 refused: %s", out);
    av_test_write(cfg, "{\"port\": \"eighty\"}");
    CHECK(run_status(cmdargs, out, sizeof out) == 1 && strstr(out, "'port' must be an integer"),
          "bad config type named: %s", out);
    av_test_write(cfg, "{\"rooms\": {\"lobby\": {\"controller\": \"/nonexistent/c.avc\", "
                       "\"model\": \"/nonexistent/m.avm\"}}}");
    CHECK(run_status(cmdargs, out, sizeof out) == 1 && strstr(out, "/nonexistent/c.avc") &&
              strstr(out, "room 'lobby'"), "missing controller file named: %s", out);
    CHECK(run_status("--config /nonexistent.json", out, sizeof out) == 1 &&
              strstr(out, "/nonexistent.json"), "missing config named: %s", out);
    CHECK(run_status("--bogus", out, sizeof out) == 2, "unknown flag: exit 2");
    CHECK(run_status("--help", out, sizeof out) == 0 && strstr(out, "--config"), "--help");}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(http_and_process), AV_CASE(embedded_default),
                                         AV_CASE(reference_config), AV_CASE(config_errors)};
    return AV_TEST_RUN(argc, argv, cases);
}
