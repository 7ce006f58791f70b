/* server: the daemon's lifetime — one libuv loop on the main thread with
 * libwebsockets on it as a foreign loop, the rooms, the worker threads, the
 * signal handlers, start-up checks and the orderly shutdown (stop accepting,
 * close every session with a close frame, exit).
 *
 * avd_server is owned by the loop thread; worker threads never touch it.
 * It is the sessions' host (host.h, its first member), runs the flush timer
 * of dispatch.h, and takes SIGHUP reloading as a plug-in (reload.h, set up
 * by avatard.c), so that nothing below it includes server.h but reload.c
 * (tests/unit/test_include_graph.py keeps the graph free of cycles).
 */
#ifndef AVD_SERVER_H
#define AVD_SERVER_H

#include <libwebsockets.h>
#include <uv.h>

#include "admission.h"
#include "config.h"
#include "dispatch.h"
#include "host.h"
#include "room.h"
#include "worker.h"

typedef struct avd_server {
    avd_host host;                /* first: what sessions see (host.h): cfg, workers, nsessions */
    uv_loop_t loop;
    uv_signal_t sigint, sigterm, sighup;
    uv_timer_t housekeeping;      /* speaking timeouts */
    uv_timer_t flush_timer;       /* rooms whose events wait for their batch (event_batch_ms) */
    uv_timer_t shutdown_timer;
    struct lws_context *lws;
    struct lws_vhost *vhost;
    struct lws_http_mount *mounts;
    int port;                     /* the bound port */
    struct avd_cluster *cluster;  /* NULL without cluster config */
    avd_room **rooms;
    int nrooms, caprooms;
    avd_resources *default_res;   /* for rooms created on join */
    avd_dispatch dispatch;        /* worker results out, speaker keys (dispatch.h) */
    /* every open session, for shutdown */
    avd_session **sessions;
    int capsessions;              /* (their count: host.nsessions) */
    unsigned long long session_serial;
    /* Parts plugged in from above (SIGHUP reloading: reload.h), called on
     * every housekeeping tick and when shutdown begins; NULL: none. */
    void (*on_housekeeping)(struct avd_server *srv);
    void (*on_stopping)(struct avd_server *srv);
    /* SIGHUP (reload.c): how to read the config again, and the one read last */
    int (*read_config)(avd_config *out, void *ud, av_error *err);
    void *read_config_ud;
    avd_config *reloaded_cfg;     /* owned; NULL until a reload succeeds */
    /* keyword sets of retired rooms: a worker may still be starting a spotter
     * from one, so they are freed only after the workers stop */
    avd_room_keywords **old_keywords;
    int nold_keywords;
    int reloading;
    avd_admission adm;            /* sockets held, refusals (admission.h) */
} avd_server;

/* Loads the rooms, binds and prepares everything; on failure fills err. */
int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err);
/* Runs until SIGINT/SIGTERM (SIGHUP reloads once avd_reload_init has
 * plugged in, see reload.h); returns the exit code. */
int avd_server_run(avd_server *srv);

/* A room (reload.c: rooms new in the config); shared with the cluster if any. */
avd_room *avd_server_add_room(avd_server *srv, const char *name, avd_resources *res, int relay);

#endif
