/* server: the daemon's lifetime — one libuv loop on the main thread with
 * libwebsockets on it as a foreign loop, the signal handlers, start-up checks
 * and the orderly shutdown (stop accepting, close every session with a close
 * frame, exit).
 *
 * avd_server is owned by the loop thread; worker threads never touch it.
 */
#ifndef AVD_SERVER_H
#define AVD_SERVER_H

#include <libwebsockets.h>
#include <uv.h>

#include "config.h"

typedef struct avd_server {
    const avd_config *cfg;
    uv_loop_t loop;
    uv_signal_t sigint, sigterm;
    uv_timer_t shutdown_timer;
    struct lws_context *lws;
    struct lws_vhost *vhost;
    struct lws_http_mount *mounts;
    int port;                 /* the bound port */
    int stopping;
} avd_server;

/* Binds and prepares everything; on failure prints nothing and fills err. */
int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err);
/* Runs until SIGINT/SIGTERM; returns the exit code. */
int avd_server_run(avd_server *srv);

#endif
