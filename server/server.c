/* server: loop, lws context, rooms, workers, signals and shutdown (see server.h). */
#include "server.h"
#include "clock.h"
#include "cluster.h"
#include "dispatch.h"
#include "fd_limit.h"
#include "socket_events.h"
#include "http.h"
#include "log.h"
#include "metrics.h"
#include "gateway.h"
#include "rtp_ingest.h"
#include "session.h"

#include "av_proto_msg.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SPEAKING_TIMEOUT_US 500000ull
#define SHUTDOWN_GRACE_MS 300

/* ==== Protocols ==== */

/* The vhost's first protocol gets the callbacks no protocol is chosen for
 * yet: the network-level filter (admission.h: the address's rate, a flood
 * answered at once), every accepted socket's creation and end (the socket
 * count), and a request's admission, WebSocket upgrade or plain HTTP. */
static int first_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                          void *in, size_t len)
{
    avd_server *srv = lws_context_user(lws_get_context(wsi));
    switch (reason) {
    case LWS_CALLBACK_FILTER_NETWORK_CONNECTION: /* wsi: the listener */
        return avd_admission_accept(&srv->adm, user);
    case LWS_CALLBACK_WSI_CREATE: /* its socket is the seam's (socket_events.h) */
        avd_admission_socket(&srv->adm, 1);
        avd_sockev_own(wsi);
        return 0;
    case LWS_CALLBACK_WSI_DESTROY:
        avd_admission_socket(&srv->adm, -1);
        avd_sockev_disown(wsi);
        return 0;
    case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE:
        return avd_admission_upgrade(&srv->adm, wsi);
    case LWS_CALLBACK_FILTER_HTTP_CONNECTION:
        return avd_admission_http(&srv->adm, wsi);
    default:
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
}

static struct lws_protocols protocols[] = {
    {"http", first_callback, 0, 0, 0, NULL, 0},
    {AVD_HTTP_PROTOCOL, avd_http_callback, sizeof(avd_http_session), 0, 0, NULL, 0},
    {AVP_SUBPROTOCOL, avd_session_callback, 0 /* avd_session_size(), set at start */,
     AVD_PROTOCOL_RX_CHUNK, 0,
     NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0}};

/* ==== Rooms ==== */

avd_room *avd_server_add_room(avd_server *srv, const char *name, avd_resources *res, int relay)
{
    if (srv->nrooms == srv->caprooms) {
        int cap = srv->caprooms ? srv->caprooms * 2 : 16;
        avd_room **r = realloc(srv->rooms, (size_t)cap * sizeof *r);
        if (!r)
            return NULL;
        srv->rooms = r;
        srv->caprooms = cap;
    }
    avd_room *r = avd_room_new(name, res, relay);
    if (r)
        srv->rooms[srv->nrooms++] = r;
    if (r && srv->cluster) /* rooms made on join or by a reload; at start, see avd_server_start */
        avd_cluster_attach(srv->cluster, r);
    return r;
}

static avd_room *host_room(avd_host *h, const char *name)
{
    avd_server *srv = (avd_server *)h;
    for (int i = 0; i < srv->nrooms; i++)
        if (strcmp(avd_room_name(srv->rooms[i]), name) == 0)
            return avd_room_retired(srv->rooms[i]) ? NULL : srv->rooms[i];
    if (!srv->host.cfg->create_rooms || !srv->default_res)
        return NULL;
    srv->default_res->refs++;
    avd_room *r = avd_server_add_room(srv, name, srv->default_res, srv->host.cfg->default_room.voice_relay);
    if (!r) {
        avd_resources_put(srv->default_res);
        return NULL;
    }
    av_error err;
    err.msg[0] = 0;
    avd_room_set_keywords(r, avd_keywords_room_new(&srv->host.cfg->default_room, name, &avd_room_res(r)->ctl, &err));
    if (!avd_room_keywords_get(r) && srv->host.cfg->default_room.nkeywords && err.msg[0])
        avd_warn("%s", err.msg); /* checked at start: the room goes on without */
    avd_room_set_library_url(r, strdup("/library/_default/"));
    avd_room_set_created(r, 1);
    avd_info("room '%s' created on first join", name);
    return r;
}

static int load_rooms(avd_server *srv, av_error *err)
{
    const avd_config *cfg = srv->host.cfg;
    for (int i = 0; i < cfg->nrooms; i++) {
        avd_resources *res = avd_resources_get(&cfg->rooms[i], err);
        if (!res)
            return -1;
        avd_room *r = avd_server_add_room(srv, cfg->rooms[i].name, res, cfg->rooms[i].voice_relay);
        if (!r) {
            avd_resources_put(res);
            return av_error_set(err, "out of memory");
        }
        err->msg[0] = 0;
        avd_room_set_keywords(r, avd_keywords_room_new(&cfg->rooms[i], avd_room_name(r), &res->ctl, err));
        if (!avd_room_keywords_get(r) && err->msg[0])
            return -1;
    }
    if (cfg->create_rooms) {
        srv->default_res = avd_resources_get(&cfg->default_room, err);
        if (!srv->default_res)
            return -1;
        err->msg[0] = 0; /* created rooms' keywords: checked now, built per room */
        avd_room_keywords *check = avd_keywords_room_new(&cfg->default_room, "default_room",
                                                         &srv->default_res->ctl, err);
        avd_keywords_room_free(check);
        if (!check && err->msg[0])
            return -1;
    }
    return 0;
}

/* ==== The sessions' host (host.h) ==== */

static uint32_t host_register_key(avd_host *h, avd_session *s)
{
    return avd_dispatch_register(&((avd_server *)h)->dispatch, s);
}

static void host_unregister_key(avd_host *h, uint32_t key)
{
    avd_dispatch_unregister(&((avd_server *)h)->dispatch, key);
}

static unsigned long long host_opened(avd_host *h, avd_session *s)
{
    avd_server *srv = (avd_server *)h;
    unsigned long long serial = ++srv->session_serial;
    if (srv->host.nsessions == srv->capsessions) {
        int cap = srv->capsessions ? srv->capsessions * 2 : 256;
        avd_session **a = realloc(srv->sessions, (size_t)cap * sizeof *a);
        if (!a) {
            avd_session_set_slot(s, -1);
            return serial;
        }
        srv->sessions = a;
        srv->capsessions = cap;
    }
    avd_session_set_slot(s, srv->host.nsessions);
    srv->sessions[srv->host.nsessions++] = s;
    atomic_fetch_add(&avd_stats.connections, 1);
    atomic_fetch_add(&avd_stats.connections_total, 1);
    return serial;
}

static void host_closed(avd_host *h, avd_session *s)
{
    avd_server *srv = (avd_server *)h;
    int i = avd_session_slot(s);
    if (i >= 0 && i < srv->host.nsessions && srv->sessions[i] == s) {
        srv->sessions[i] = srv->sessions[--srv->host.nsessions];
        avd_session_set_slot(srv->sessions[i], i);
        atomic_fetch_sub(&avd_stats.connections, 1);
    }
}

/* ==== Worker results → clients, paced (dispatch.h) ==== */

static void on_flush_timer(uv_timer_t *t);

/* Flushes every room's due lanes; arms the timer for the next one. */
static void flush_rooms(avd_server *srv)
{
    uint64_t now = avd_mono_us();
    uint64_t next = avd_dispatch_flush(srv->rooms, srv->nrooms, srv->host.cfg->event_batch_ms, now);
    if (next != UINT64_MAX && !srv->host.stopping)
        uv_timer_start(&srv->flush_timer, on_flush_timer, (next - now + 999) / 1000, 0);
}

static void on_flush_timer(uv_timer_t *t)
{
    flush_rooms(t->data);
}

/* Remote events (cluster.c) wait in the lanes like local ones. */
static void on_remote_events(void *ud)
{
    flush_rooms(ud);
}

static void on_results(void *ud, avd_result *list)
{
    avd_server *srv = ud;
    avd_dispatch_results(&srv->dispatch, list);
    flush_rooms(srv);
}

/* The gauges are kept by increments where sessions change; this walk
 * recounts what each names and says so in the log if one drifted (a refused
 * hello once drove avatar_listeners negative). Cheap: a pass over the
 * sessions four times a second. */
static void check_gauges(avd_server *srv)
{
    long listening = 0, speaking = 0;
    for (int i = 0; i < srv->host.nsessions; i++) {
        const avd_session *s = srv->sessions[i];
        listening += avd_session_listening(s);
        speaking += avd_session_speaker(s) != NULL;
    }
    long long c = atomic_load(&avd_stats.connections), l = atomic_load(&avd_stats.listeners),
              sp = atomic_load(&avd_stats.speakers);
    if (c == srv->host.nsessions && l == listening && sp == speaking)
        return;
    static uint64_t last_said;
    uint64_t now = avd_mono_us();
    if (now - last_said < 60000000u && last_said)
        return;
    last_said = now;
    avd_error("gauges drifted from the sessions: avatar_connections %lld (sessions %d), "
              "avatar_listeners %lld (%ld), avatar_speakers %lld (%ld)", c, srv->host.nsessions, l,
              listening, sp, speaking);
}

/* Sessions that never said hello are closed; speakers who stopped sending
 * without an end-of-talk flag stop speaking. */
static void on_housekeeping(uv_timer_t *t)
{
    avd_server *srv = t->data;
    uint64_t now = avd_now_us(), mono = avd_mono_us(); /* wire times; timeouts */
    if (srv->on_housekeeping)
        srv->on_housekeeping(srv);
    check_gauges(srv);
    for (int i = 0; i < srv->host.nsessions; i++)
        avd_session_check_timeouts(srv->sessions[i], now);
    for (int i = 0; i < srv->nrooms; i++) {
        avd_room *r = srv->rooms[i];
        for (int k = 0; k < avd_room_navatars(r); k++) {
            avd_avatar *a = avd_room_avatar(r, k);
            /* a remote avatar's own node says when it stops */
            if (!a->owner || !a->speaking || mono - a->last_audio_mono_us < SPEAKING_TIMEOUT_US)
                continue;
            avd_room_announce_speaking(r, a, 0, now);
        }
    }
}

/* ==== Shutdown ==== */

static void close_cb(uv_handle_t *h) { (void)h; }

static void finish_shutdown(uv_timer_t *t)
{
    avd_server *srv = t->data;
    uv_close((uv_handle_t *)&srv->shutdown_timer, close_cb);
    avd_workers_stop(srv->host.workers);
    srv->host.workers = NULL;
    avd_sockev_stop(); /* the sessions' last frames wait for epoll's POLLOUT */
    /* First of the two destroys a foreign-loop context needs: inside the loop. */
    lws_context_destroy(srv->lws);
    avd_cluster_stop(srv->cluster);
}

static void begin_shutdown(avd_server *srv, const char *why)
{
    if (srv->host.stopping)
        return;
    srv->host.stopping = 1;
    srv->adm.stopping = 1;
    avd_info("%s: closing %d sessions and shutting down", why, srv->host.nsessions);
    uv_signal_stop(&srv->sigint);
    uv_signal_stop(&srv->sigterm);
    uv_close((uv_handle_t *)&srv->sigint, close_cb);
    uv_close((uv_handle_t *)&srv->sigterm, close_cb);
    if (srv->on_stopping)
        srv->on_stopping(srv);
    avd_rtp_ingest_stop(srv->host.rtp); /* rtp_ingest.c; streams end with their gateways */
    uv_timer_stop(&srv->housekeeping);
    uv_close((uv_handle_t *)&srv->housekeeping, close_cb);
    uv_timer_stop(&srv->flush_timer);
    uv_close((uv_handle_t *)&srv->flush_timer, close_cb);
    for (int i = 0; i < srv->host.nsessions; i++) /* the error, then the close 4024 (PROTOCOL.md) */
        avd_session_error(srv->sessions[i], AVP_ERR_SHUTTING_DOWN, "the server is stopping");
    uv_timer_init(&srv->loop, &srv->shutdown_timer);
    srv->shutdown_timer.data = srv;
    uv_timer_start(&srv->shutdown_timer, finish_shutdown, srv->host.nsessions ? SHUTDOWN_GRACE_MS : 0, 0);
}

static void on_signal(uv_signal_t *h, int signum)
{
    begin_shutdown(h->data, signum == SIGINT ? "SIGINT" : "SIGTERM");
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

static void free_rooms(avd_server *srv)
{
    for (int i = 0; i < srv->nrooms; i++)
        avd_room_free(srv->rooms[i]);
    free(srv->rooms);
    srv->rooms = NULL;
    srv->nrooms = 0;
    for (int i = 0; i < srv->nold_keywords; i++)
        avd_keywords_room_free(srv->old_keywords[i]);
    free(srv->old_keywords);
    srv->old_keywords = NULL;
    srv->nold_keywords = 0;
    avd_resources_put(srv->default_res);
    srv->default_res = NULL;
}

static struct lws_http_mount *make_mounts(avd_server *srv)
{
    const char *names[AVD_MAX_ROOMS + 1], *dirs[AVD_MAX_ROOMS + 1];
    int n = 0;
    for (int i = 0; i < srv->nrooms && n < AVD_MAX_ROOMS; i++, n++) {
        names[n] = avd_room_name(srv->rooms[i]);
        dirs[n] = avd_room_res(srv->rooms[i])->library_dir;
    }
    if (srv->default_res) {
        names[n] = "_default";
        dirs[n++] = srv->default_res->library_dir;
    }
    return avd_http_mounts(srv->host.cfg->web_root, n, names, dirs);
}

int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err)
{
    memset(srv, 0, sizeof *srv);
    srv->host = (avd_host){.cfg = cfg, .room = host_room, .register_key = host_register_key,
                           .unregister_key = host_unregister_key, .opened = host_opened,
                           .closed = host_closed, .gateway_message = avd_gateway_message,
                           .gateway_closed = avd_gateway_closed};
    srv->adm.cfg = cfg;
    avd_metrics_init();
    if (load_rooms(srv, err) != 0) {
        free_rooms(srv);
        return -1;
    }
    lws_set_log_level(cfg->log_level >= AVD_LOG_DEBUG ? LLL_ERR | LLL_WARN | LLL_NOTICE : 0,
                      lws_log_to_ours);
    /* no fd_limit_per_thread: see fd_limit.h */
    unsigned long need = (unsigned long)cfg->max_connections + 64;
    unsigned long got = avd_fd_limit_raise(need);
    if (got < need)
        avd_warn("the open-file limit (%lu) is below max_connections + 64 (%lu): connections "
                 "beyond it are refused", got, need);
    uv_loop_init(&srv->loop);
    if (avd_rtp_ingest_start(&srv->loop, cfg, &srv->host.rtp, err) != 0) { /* rtp.listen (issue 20) */
        uv_loop_close(&srv->loop);
        free_rooms(srv);
        return -1;
    }
    protocols[2].per_session_data_size = avd_session_size(); /* opaque to all but session.c */
    void *loops[1] = {&srv->loop};
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_EXPLICIT_VHOSTS |
                   LWS_SERVER_OPTION_VALIDATE_UTF8 |
                   (cfg->tls_cert ? LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT : 0);
    info.foreign_loops = loops;
    info.protocols = protocols;
    info.count_threads = 1;
    info.user = srv;
    srv->lws = lws_create_context(&info);
    if (!srv->lws) {
        uv_loop_close(&srv->loop);
        free_rooms(srv);
        return av_error_set(err, "cannot create the libwebsockets context");
    }
    srv->mounts = make_mounts(srv);
    memset(&info, 0, sizeof info);
    info.port = cfg->port;
    info.iface = cfg->listen;
    info.protocols = protocols;
    info.mounts = srv->mounts;
    info.vhost_name = "avatard";
    /* TLS on this same listener when a certificate is given (the vhost's own
     * options must ask for it too, or lws serves plain text). */
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_VALIDATE_UTF8 |
                   (cfg->tls_cert ? LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT : 0);
    info.ssl_cert_filepath = cfg->tls_cert;
    info.ssl_private_key_filepath = cfg->tls_key;
    srv->vhost = lws_create_vhost(srv->lws, &info);
    if (!srv->vhost) {
        lws_context_destroy(srv->lws);
        uv_run(&srv->loop, UV_RUN_DEFAULT);
        lws_context_destroy(srv->lws);
        avd_http_mounts_free(srv->mounts);
        uv_loop_close(&srv->loop);
        free_rooms(srv);
        return av_error_set(err, "cannot listen on %s:%d (address in use, not an address of "
                            "this machine, or a TLS certificate/key that does not load)",
                            cfg->listen, cfg->port);
    }
    srv->port = lws_get_vhost_listen_port(srv->vhost);
    avd_sockev_start(&srv->loop);
    char seam[320];
    avd_sockev_describe(seam, sizeof seam);
    avd_info("socket seam (server/net): %s", seam);
    srv->host.workers = avd_workers_start(cfg->workers, &srv->loop, on_results, srv);
    uv_signal_init(&srv->loop, &srv->sigint);
    uv_signal_init(&srv->loop, &srv->sigterm);
    srv->sigint.data = srv->sigterm.data = srv;
    uv_signal_start(&srv->sigint, on_signal, SIGINT);
    uv_signal_start(&srv->sigterm, on_signal, SIGTERM);
    uv_timer_init(&srv->loop, &srv->housekeeping);
    srv->housekeeping.data = srv;
    uv_timer_start(&srv->housekeeping, on_housekeeping, 250, 250);
    uv_timer_init(&srv->loop, &srv->flush_timer);
    srv->flush_timer.data = srv;
    signal(SIGPIPE, SIG_IGN);
    if (cfg->cluster.enabled) {
        srv->cluster = avd_cluster_start(&srv->loop, &cfg->cluster, err);
        avd_cluster_on_events(srv->cluster, on_remote_events, srv);
        for (int i = 0; srv->cluster && i < srv->nrooms; i++)
            avd_cluster_attach(srv->cluster, srv->rooms[i]);
    }
    return 0;
}

int avd_server_run(avd_server *srv)
{
    uv_run(&srv->loop, UV_RUN_DEFAULT);
    /* The second destroy, after the loop has returned. */
    lws_context_destroy(srv->lws);
    avd_http_mounts_free(srv->mounts);
    uv_run(&srv->loop, UV_RUN_DEFAULT);
    int rc = uv_loop_close(&srv->loop);
    if (rc != 0)
        avd_warn("the event loop closed with handles still open (%s)", uv_strerror(rc));
    avd_cluster_free(srv->cluster);
    srv->cluster = NULL;
    avd_rtp_ingest_free(srv->host.rtp); /* rtp_ingest.c: after every gateway has closed */
    srv->host.rtp = NULL;
    free_rooms(srv);
    free(srv->sessions);
    avd_dispatch_free(&srv->dispatch);
    free(srv->adm.fd_state);
    if (srv->reloaded_cfg) {
        avd_config_free(srv->reloaded_cfg);
        free(srv->reloaded_cfg);
    }
    avd_info("stopped");
    return 0;
}
