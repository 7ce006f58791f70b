/* server: loop, lws context, signals and shutdown (see server.h). */
#include "server.h"
#include "http.h"
#include "log.h"
#include "metrics.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== Protocols ==== */

static struct lws_protocols protocols[] = {
    {"http", lws_callback_http_dummy, 0, 0, 0, NULL, 0},
    {AVD_HTTP_PROTOCOL, avd_http_callback, sizeof(avd_http_session), 0, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0}};

/* ==== Shutdown ==== */

static void close_cb(uv_handle_t *h) { (void)h; }

static void begin_shutdown(avd_server *srv, const char *why)
{
    if (srv->stopping)
        return;
    srv->stopping = 1;
    avd_info("%s: shutting down", why);
    uv_signal_stop(&srv->sigint);
    uv_signal_stop(&srv->sigterm);
    uv_close((uv_handle_t *)&srv->sigint, close_cb);
    uv_close((uv_handle_t *)&srv->sigterm, close_cb);
    /* First of the two destroys a foreign-loop context needs: inside the loop.
     * It closes every connection (WebSocket sessions get a close frame). */
    lws_context_destroy(srv->lws);
}

static void on_signal(uv_signal_t *h, int signum)
{
    avd_server *srv = h->data;
    begin_shutdown(srv, signum == SIGINT ? "SIGINT" : "SIGTERM");
}

/* ==== Start ==== */

static void lws_log_to_ours(int level, const char *line)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", line);
    size_t n = strlen(buf);
    while (n && (buf[n - 1] == '\n' || buf[n - 1] == '\r'))
        buf[--n] = '\0';
    avd_log(level == LLL_ERR ? AVD_LOG_ERROR : level == LLL_WARN ? AVD_LOG_WARN : AVD_LOG_DEBUG,
            "lws: %s", buf);
}

int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err)
{
    memset(srv, 0, sizeof *srv);
    srv->cfg = cfg;
    avd_metrics_init();
    lws_set_log_level(cfg->log_level >= AVD_LOG_DEBUG ? LLL_ERR | LLL_WARN | LLL_NOTICE
                                                      : 0,
                      lws_log_to_ours);
    uv_loop_init(&srv->loop);
    void *loops[1] = {&srv->loop};
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_EXPLICIT_VHOSTS |
                   LWS_SERVER_OPTION_VALIDATE_UTF8;
    info.foreign_loops = loops;
    info.protocols = protocols;
    info.count_threads = 1;
    srv->lws = lws_create_context(&info);
    if (!srv->lws) {
        uv_loop_close(&srv->loop);
        return av_error_set(err, "cannot create the libwebsockets context");
    }
    const char *names[AVD_MAX_ROOMS], *libs[AVD_MAX_ROOMS];
    int nlib = 0; /* rooms' libraries are mounted by the rooms module */
    srv->mounts = avd_http_mounts(cfg->web_root, nlib, names, libs);
    memset(&info, 0, sizeof info);
    info.port = cfg->port ? cfg->port : CONTEXT_PORT_NO_LISTEN_SERVER;
    if (cfg->port == 0)
        info.port = 0; /* any free port (tests) */
    info.iface = cfg->listen;
    info.protocols = protocols;
    info.mounts = srv->mounts;
    info.vhost_name = "avatard";
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_VALIDATE_UTF8;
    srv->vhost = lws_create_vhost(srv->lws, &info);
    if (!srv->vhost) {
        lws_context_destroy(srv->lws);
        uv_run(&srv->loop, UV_RUN_DEFAULT);
        lws_context_destroy(srv->lws);
        avd_http_mounts_free(srv->mounts);
        uv_loop_close(&srv->loop);
        return av_error_set(err, "cannot listen on %s:%d (address in use, or not an address "
                            "of this machine)", cfg->listen, cfg->port);
    }
    srv->port = lws_get_vhost_listen_port(srv->vhost);
    uv_signal_init(&srv->loop, &srv->sigint);
    uv_signal_init(&srv->loop, &srv->sigterm);
    srv->sigint.data = srv->sigterm.data = srv;
    uv_signal_start(&srv->sigint, on_signal, SIGINT);
    uv_signal_start(&srv->sigterm, on_signal, SIGTERM);
    signal(SIGPIPE, SIG_IGN);
    return 0;
}

int avd_server_run(avd_server *srv)
{
    uv_run(&srv->loop, UV_RUN_DEFAULT);
    /* The second destroy, after the loop has returned. */
    lws_context_destroy(srv->lws);
    avd_http_mounts_free(srv->mounts);
    int rc = uv_loop_close(&srv->loop);
    if (rc != 0)
        avd_warn("the event loop closed with handles still open (%s)", uv_strerror(rc));
    avd_info("stopped");
    return 0;
}
