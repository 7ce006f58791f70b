/* avatard: the avatar gesture daemon.
 *
 * Receives one Opus voice stream per speaking avatar over WebSockets, runs a
 * gesture controller per speaker, and broadcasts the chosen motion segments
 * to every client in the room; serves the web client, the rooms' libraries,
 * /healthz and /metrics on the same port. This file is only the command line:
 * the configuration is config.c, the loop and shutdown server.c.
 */
#include "av_config.h"
#include "config.h"
#include "log.h"
#include "server.h"

#include <getopt.h>
#include <jansson.h>
#include <opus.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatard [options]\n"
        "\n"
        "The avatar gesture daemon. With no options it runs the embedded default:\n"
        "127.0.0.1:8080, one room 'lobby' on the default controller (built by\n"
        "./setup.sh start), no authentication. Every config key is documented in\n"
        "configs/README.md.\n"
        "\n"
        "Options:\n"
        "  -c, --config FILE       JSON config (overrides the embedded default)\n"
        "  -p, --port N            listen port (0 = any free port)\n"
        "  -l, --listen ADDR       listen address\n"
        "      --log-level LEVEL   error, warn, info or debug\n"
        "      --workers N         controller threads (0 = one per core)\n"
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
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *config = NULL, *listen = NULL, *level = NULL;
    int port = -1, workers = -1, c;
    while ((c = getopt_long(argc, argv, "c:p:l:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'c': config = optarg; break;
        case 'p': if (parse_int("--port", optarg, 0, 65535, &port)) return 2; break;
        case 'l': listen = optarg; break;
        case 'L': level = optarg; break;
        case 'w': if (parse_int("--workers", optarg, 0, 256, &workers)) return 2; break;
        case 'V': print_versions(); return 0;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "avatard: unexpected argument '%s'\n", argv[optind]);
        return 2;
    }
    avd_config cfg;
    avd_config_default(&cfg);
    av_error err;
    if (config && avd_config_load_file(&cfg, config, &err) != 0) {
        fprintf(stderr, "avatard: %s\n", err.msg);
        avd_config_free(&cfg);
        return 1;
    }
    if (port >= 0)
        cfg.port = port;
    if (workers >= 0)
        cfg.workers = workers;
    if (listen) {
        free(cfg.listen);
        cfg.listen = strdup(listen);
    }
    if (level && avd_log_level_parse(level, &cfg.log_level) != 0) {
        fprintf(stderr, "avatard: --log-level: '%s' is not error, warn, info or debug\n", level);
        avd_config_free(&cfg);
        return 2;
    }
    avd_log_set_level(cfg.log_level);
    avd_server srv;
    if (avd_server_start(&srv, &cfg, &err) != 0) {
        fprintf(stderr, "avatard: %s\n", err.msg);
        avd_config_free(&cfg);
        return 1;
    }
    if (!cfg.auth_enabled && strcmp(cfg.listen, "127.0.0.1") != 0 &&
        strcmp(cfg.listen, "localhost") != 0 && strcmp(cfg.listen, "::1") != 0)
        avd_warn("authentication is off on %s, which is not a loopback address: anyone who "
                 "can reach it can join any room", cfg.listen);
    printf("avatard %s: serving %s://%s:%d/\n", AV_VERSION, cfg.tls_cert ? "https" : "http",
           cfg.listen, srv.port);
    fflush(stdout);
    int rc = avd_server_run(&srv);
    avd_config_free(&cfg);
    return rc;
}
