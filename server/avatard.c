/* avatard: the avatar gesture daemon.
 *
 * Receives one Opus voice stream per speaking avatar over WebSockets, runs a
 * gesture controller per speaker, and broadcasts the chosen motion segments
 * to every client in the room; serves the web client, the rooms' libraries,
 * /healthz and /metrics on the same port. This file is only the command line:
 * the configuration is config.c, the loop and shutdown server.c, SIGHUP
 * reloading reload.c (plugged into the server here).
 */
#include "av_config.h"
#include "config.h"
#include "installed.h"
#include "log.h"
#include "reload.h"
#include "server.h"

#include <getopt.h>
#include <jansson.h>
#include <opus.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <systemd/sd-daemon.h>

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatard [options]\n"
        "\n"
        "The avatar gesture daemon. With no options it runs the embedded default:\n"
        "127.0.0.1:8080, one room 'lobby' on the default controller (built by\n"
        "./setup.sh start), no authentication; installed (meson install), it reads\n"
        "the installed config, " AV_INSTALLED_CONFIG ".\n"
        "Every config key is documented in configs/README.md.\n"
        "\n"
        "SIGHUP reloads: the config file (or the embedded default) is read again with\n"
        "the same options; rooms whose controller, model or library changed move to\n"
        "the new files without dropping a session (speakers switch at their next\n"
        "decision, listeners get a new welcome when the library changed); a file that\n"
        "fails to load is logged and the running one stays. listen, port, workers,\n"
        "web_root and tls need a restart. SIGINT/SIGTERM shut down cleanly.\n"
        "\n"
        "Options:\n"
        "  -c, --config FILE       JSON config (overrides the embedded default)\n"
        "  -p, --port N            listen port (0 = any free port)\n"
        "  -l, --listen ADDR       listen address\n"
        "      --log-level LEVEL   error, warn, info or debug\n"
        "      --workers N         controller threads (0 = one per core)\n"
        "      --rtp-listen LIST   UDP HOST:PORT[,HOST:PORT...] for RTP from gateways\n"
        "                          (replaces rtp.listen; \"\" turns RTP ingest off)\n"
        "      --version           print versions and exit\n"
        "  -h, --help              this text\n");
}

static void print_versions(void)
{
    char sf[128];
    sf_command(NULL, SFC_GET_LIB_VERSION, sf, sizeof sf);
    printf("avatard %s\n  libuv %s, libwebsockets %s, %s, jansson %s, %s\n", AV_VERSION,
           uv_version_string(), lws_get_library_version(), opus_get_version_string(),
           JANSSON_VERSION, sf);
}

/* What the config is made of: the embedded default, the file, the flags.
 * Read at start and again on SIGHUP (reload.c), from the thread pool. */
typedef struct sources {
    const char *config, *listen, *level;
    const char *rtp_listen;   /* --rtp-listen: comma-separated, NULL: the config's */
    int port, workers;
} sources;

/* --rtp-listen's list replaces rtp.listen. */
static int set_rtp_listen(avd_config *cfg, const char *list, av_error *err)
{
    for (int i = 0; i < cfg->nrtp_listen; i++)
        free(cfg->rtp_listen[i]);
    cfg->nrtp_listen = 0;
    for (const char *p = list; *p;) {
        size_t n = strcspn(p, ",");
        if (cfg->nrtp_listen == 8)
            return av_error_set(err, "--rtp-listen: more than 8 addresses");
        if (n)
            cfg->rtp_listen[cfg->nrtp_listen++] = strndup(p, n);
        p += n + (p[n] == ',');
    }
    return 0;
}

static int read_config(avd_config *cfg, void *ud, av_error *err)
{
    const sources *src = ud;
    avd_config_default(cfg);
    if (src->config && avd_config_load_file(cfg, src->config, err) != 0)
        return -1;
    if (src->port >= 0)
        cfg->port = src->port;
    if (src->workers >= 0)
        cfg->workers = src->workers;
    if (src->listen) {
        free(cfg->listen);
        cfg->listen = strdup(src->listen);
    }
    if (src->rtp_listen && set_rtp_listen(cfg, src->rtp_listen, err) != 0)
        return -1;
    if (src->level && avd_log_level_parse(src->level, &cfg->log_level) != 0)
        return av_error_set(err, "--log-level: '%s' is not error, warn, info or debug", src->level);
    return 0;
}

static int parse_int(const char *opt, const char *s, int lo, int hi, int *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (end == s || *end || v < lo || v > hi) {
        fprintf(stderr, "avatard: %s: '%s' is not an integer from %d to %d\n", opt, s, lo, hi);
        return -1;
    }
    *out = (int)v;
    return 0;
}

int main(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"config", required_argument, 0, 'c'}, {"port", required_argument, 0, 'p'},
        {"listen", required_argument, 0, 'l'}, {"log-level", required_argument, 0, 'L'},
        {"workers", required_argument, 0, 'w'}, {"version", no_argument, 0, 'V'},
        {"rtp-listen", required_argument, 0, 'R'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    static sources src = {.port = -1, .workers = -1};
    int c;
    while ((c = getopt_long(argc, argv, "c:p:l:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'c': src.config = optarg; break;
        case 'p': if (parse_int("--port", optarg, 0, 65535, &src.port)) return 2; break;
        case 'l': src.listen = optarg; break;
        case 'L': src.level = optarg; break;
        case 'w': if (parse_int("--workers", optarg, 0, 256, &src.workers)) return 2; break;
        case 'R': src.rtp_listen = optarg; break;
        case 'V': print_versions(); return 0;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "avatard: unexpected argument '%s'\n", argv[optind]);
        return 2;
    }
    char *installed = src.config ? NULL : avd_installed_config();
    if (installed)
        src.config = installed;
    if (src.level) {
        avd_log_level l;
        if (avd_log_level_parse(src.level, &l) != 0) {
            fprintf(stderr, "avatard: --log-level: '%s' is not error, warn, info or debug\n",
                    src.level);
            return 2;
        }
    }
    avd_config cfg;
    av_error err;
    if (read_config(&cfg, &src, &err) != 0) {
        fprintf(stderr, "avatard: %s\n", err.msg);
        avd_config_free(&cfg);
        free(installed);
        return 1;
    }
    avd_log_set_level(cfg.log_level);
    avd_server srv;
    if (avd_server_start(&srv, &cfg, &err) != 0) {
        fprintf(stderr, "avatard: %s\n", err.msg);
        avd_config_free(&cfg);
        free(installed);
        return 1;
    }
    srv.read_config = read_config;
    srv.read_config_ud = &src;
    avd_reload_init(&srv);
    if (!cfg.auth_enabled && strcmp(cfg.listen, "127.0.0.1") != 0 &&
        strcmp(cfg.listen, "localhost") != 0 && strcmp(cfg.listen, "::1") != 0)
        avd_warn("authentication is off on %s, which is not a loopback address: anyone who "
                 "can reach it can join any room", cfg.listen);
    printf("avatard %s: serving %s://%s:%d/\n", AV_VERSION, cfg.tls_cert ? "https" : "http",
           cfg.listen, srv.port);
    fflush(stdout);
    sd_notify(0, "READY=1"); /* Type=notify in avatard.service; a no-op elsewhere */
    int rc = avd_server_run(&srv);
    avd_config_free(&cfg);
    free(installed);
    return rc;
}
