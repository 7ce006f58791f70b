/* server: the daemon's lifetime — one libuv loop on the main thread with
 * libwebsockets on it as a foreign loop, the rooms, the worker threads, the
 * signal handlers, start-up checks and the orderly shutdown (stop accepting,
 * close every session with a close frame, exit).
 *
 * avd_server is owned by the loop thread; worker threads never touch it.
 */
#ifndef AVD_SERVER_H
#define AVD_SERVER_H

#include <libwebsockets.h>
#include <uv.h>

#include "admission.h"
#include "config.h"
#include "room.h"
#include "worker.h"

#define AVD_KEY_BUCKETS 4096

typedef struct avd_server {
    const avd_config *cfg;
    uv_loop_t loop;
    uv_signal_t sigint, sigterm, sighup;
    uv_timer_t housekeeping;      /* speaking timeouts */
    uv_timer_t flush_timer;       /* rooms whose events wait for their batch (event_batch_ms) */
    uv_timer_t shutdown_timer;
    struct lws_context *lws;
    struct lws_vhost *vhost;
    struct lws_http_mount *mounts;
    int port;                     /* the bound port */
    int stopping;
    avd_workers *workers;
    struct avd_cluster *cluster;  /* NULL without cluster config */
    avd_room **rooms;
    int nrooms, caprooms;
    avd_resources *default_res;   /* for rooms created on join */
    /* speaker key → session, for routing worker results */
    avd_session *by_key[AVD_KEY_BUCKETS];
    uint32_t next_key;
    /* every open session, for shutdown */
    avd_session **sessions;
    int nsessions, capsessions;
    unsigned long long session_serial;
    /* SIGHUP (reload.c): how to read the config again, and the one read last */
    int (*read_config)(avd_config *out, void *ud, av_error *err);
    void *read_config_ud;
    avd_config *reloaded_cfg;     /* owned; NULL until a reload succeeds */
    /* keyword sets of retired rooms: a worker may still be starting a spotter
     * from one, so they are freed only after the workers stop */
    avd_room_keywords **old_keywords;
    int nold_keywords;
    int reloading;
    /* new connections per address in the current second (per-IP rate) */
    struct { char ip[48]; uint32_t count; uint64_t second; } ip_rate[256];
    avd_admission adm;            /* sockets held, refusals (admission.h) */
    struct avd_rtp_ingest *rtp;   /* RTP listeners (rtp_ingest.h); NULL: off */
} avd_server;

/* Loads the rooms, binds and prepares everything; on failure fills err. */
int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err);
/* Runs until SIGINT/SIGTERM (SIGHUP reloads, see reload.h); returns the exit code. */
int avd_server_run(avd_server *srv);

/* For sessions (loop thread). */
avd_room *avd_server_room(avd_server *srv, const char *name);
avd_room *avd_server_add_room(avd_server *srv, const char *name, avd_resources *res, int relay);
uint32_t avd_server_register(avd_server *srv, avd_session *s);
void avd_server_unregister(avd_server *srv, avd_session *s);
void avd_server_session_opened(avd_server *srv, avd_session *s);
void avd_server_session_closed(avd_server *srv, avd_session *s);
/* Counts a new connection from ip; returns how many it has made in this
 * second (monotonic), this one included (limits.connections_per_ip). */
uint32_t avd_server_rate_ip(avd_server *srv, const char *ip);

#endif
