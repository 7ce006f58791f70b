/* server: loop, lws context, rooms, workers, signals and shutdown (see server.h). */
#include "server.h"
#include "clock.h"
#include "cluster.h"
#include "fd_limit.h"
#include "write_first.h"
#include "http.h"
#include "log.h"
#include "metrics.h"
#include "reload.h"
#include "rtp_ingest.h"
#include "session.h"

#include "av_gesture.h"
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
        return avd_admission_accept(srv, user);
    case LWS_CALLBACK_WSI_CREATE:
        avd_admission_socket(srv, 1);
        return 0;
    case LWS_CALLBACK_WSI_DESTROY:
        avd_admission_socket(srv, -1);
        return 0;
    case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE:
        return avd_admission_upgrade(wsi);
    case LWS_CALLBACK_FILTER_HTTP_CONNECTION:
        return avd_admission_http(wsi);
    default:
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
}

static struct lws_protocols protocols[] = {
    {"http", first_callback, 0, 0, 0, NULL, 0},
    {AVD_HTTP_PROTOCOL, avd_http_callback, sizeof(avd_http_session), 0, 0, NULL, 0},
    {AVP_SUBPROTOCOL, avd_session_callback, sizeof(avd_session), AVD_PROTOCOL_RX_CHUNK, 0,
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

avd_room *avd_server_room(avd_server *srv, const char *name)
{
    for (int i = 0; i < srv->nrooms; i++)
        if (strcmp(srv->rooms[i]->name, name) == 0)
            return srv->rooms[i]->retired ? NULL : srv->rooms[i];
    if (!srv->cfg->create_rooms || !srv->default_res)
        return NULL;
    srv->default_res->refs++;
    avd_room *r = avd_server_add_room(srv, name, srv->default_res, srv->cfg->default_room.voice_relay);
    if (!r) {
        avd_resources_put(srv->default_res);
        return NULL;
    }
    av_error err;
    err.msg[0] = 0;
    r->keywords = avd_keywords_room_new(&srv->cfg->default_room, name, &r->res->ctl, &err);
    if (!r->keywords && srv->cfg->default_room.nkeywords && err.msg[0])
        avd_warn("%s", err.msg); /* checked at start: the room goes on without */
    free(r->library_url);
    r->library_url = strdup("/library/_default/");
    r->created = 1;
    avd_info("room '%s' created on first join", name);
    return r;
}

static int load_rooms(avd_server *srv, av_error *err)
{
    const avd_config *cfg = srv->cfg;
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
        r->keywords = avd_keywords_room_new(&cfg->rooms[i], r->name, &res->ctl, err);
        if (!r->keywords && err->msg[0])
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

/* ==== Sessions and speaker keys ==== */

uint32_t avd_server_register(avd_server *srv, avd_session *s)
{
    uint32_t key = ++srv->next_key;
    if (!key)
        key = ++srv->next_key;
    s->key = key;
    avd_session **b = &srv->by_key[key % AVD_KEY_BUCKETS];
    s->map_next = *b;
    *b = s;
    return key;
}

void avd_server_unregister(avd_server *srv, avd_session *s)
{
    for (avd_session **p = &srv->by_key[s->key % AVD_KEY_BUCKETS]; *p; p = &(*p)->map_next)
        if (*p == s) {
            *p = s->map_next;
            break;
        }
    s->key = 0;
}

static avd_session *by_key(avd_server *srv, uint32_t key)
{
    for (avd_session *s = srv->by_key[key % AVD_KEY_BUCKETS]; s; s = s->map_next)
        if (s->key == key)
            return s;
    return NULL;
}

void avd_server_session_opened(avd_server *srv, avd_session *s)
{
    snprintf(s->id, sizeof s->id, "s%llu", ++srv->session_serial);
    if (srv->nsessions == srv->capsessions) {
        int cap = srv->capsessions ? srv->capsessions * 2 : 256;
        avd_session **a = realloc(srv->sessions, (size_t)cap * sizeof *a);
        if (!a) {
            s->all_index = -1;
            return;
        }
        srv->sessions = a;
        srv->capsessions = cap;
    }
    s->all_index = srv->nsessions;
    srv->sessions[srv->nsessions++] = s;
    atomic_fetch_add(&avd_stats.connections, 1);
    atomic_fetch_add(&avd_stats.connections_total, 1);
}

void avd_server_session_closed(avd_server *srv, avd_session *s)
{
    int i = s->all_index;
    if (i >= 0 && i < srv->nsessions && srv->sessions[i] == s) {
        srv->sessions[i] = srv->sessions[--srv->nsessions];
        srv->sessions[i]->all_index = i;
        atomic_fetch_sub(&avd_stats.connections, 1);
    }
}

/* A fixed table hashed by address: one slot per address per second. Two
 * addresses sharing a slot share its budget; with 256 slots that is rare,
 * and it errs on the side of refusing, never of letting a flood through. */
uint32_t avd_server_rate_ip(avd_server *srv, const char *ip)
{
    uint32_t h = 2166136261u;
    for (const char *p = ip; *p; p++)
        h = (h ^ (uint8_t)*p) * 16777619u;
    uint64_t second = avd_mono_us() / 1000000u;
    __typeof__(srv->ip_rate[0]) *slot = &srv->ip_rate[h % 256];
    if (slot->second != second || strcmp(slot->ip, ip) != 0) {
        slot->second = second;
        slot->count = 0;
        snprintf(slot->ip, sizeof slot->ip, "%s", ip);
    }
    return ++slot->count;
}

/* ==== Worker results → clients ==== */

static void send_telemetry(avd_session *s, const avd_result *r)
{
    if (!s->room->ntelemetry)
        return; /* nobody asked: not a walk over a thousand listeners each time */
    avp_telemetry t = {.flags = (uint8_t)((r->pitch > 0 ? AVP_TELEMETRY_VOICED : 0) |
                                          (r->speaking ? AVP_TELEMETRY_SPEAKING : 0)),
                       .nstates = (uint16_t)r->nstates, .avatar = s->avatar->id,
                       .time = r->time_us, .pitch = r->pitch, .intensity = r->intensity};
    memcpy(t.belief, r->belief, (size_t)r->nstates * sizeof(float));
    size_t size = avp_telemetry_size((size_t)r->nstates);
    uint8_t buf[AVP_TELEMETRY_HEADER + 4 * AVP_STATES_MAX];
    avp_error e;
    if (avp_telemetry_encode(&t, buf, sizeof buf, &e) != size)
        return;
    for (avd_session *m = s->room->listeners; m; m = m->lnext)
        if (m->telemetry && avd_session_listens(m))
            avd_session_send(m, buf, size, 1, 0);
}

/* ==== Paced room flushes ==== */

/* A frame to one listener costs the loop about 10-15 us (a send, with the
 * receiving side's TCP work on loopback; lws; POLLOUT from write_first.c's
 * poll()); 30 us of wait per listener keeps a big room's sending under half
 * the loop thread (45% with 1,000 listeners, 100 speakers: issue 9). */
#define BATCH_US_PER_LISTENER 30u

/* How long a room's events may wait to share a frame: nothing for a small
 * room, up to event_batch_ms for a big one, so the frames a room costs per
 * second stay near 1 / 30 us whatever its size. */
static uint64_t batch_us(const avd_server *srv, const avd_room *r)
{
    uint64_t cap = (uint64_t)srv->cfg->event_batch_ms * 1000u;
    uint64_t us = (uint64_t)r->nlisteners * BATCH_US_PER_LISTENER;
    return us < cap ? us : cap;
}

static void on_flush_timer(uv_timer_t *t);

/* Flushes the lanes that are due: a room's lanes take turns, one every
 * batch / AVD_LANES, so each lane is sent a frame once per batch and
 * the room's sending is spread evenly. A room idle for a whole period
 * flushes every lane at once: its first event after a pause goes out now. */
static void flush_room_lanes(avd_server *srv, avd_room *r, uint64_t now)
{
    uint64_t step = batch_us(srv, r) / AVD_LANES;
    unsigned due = 0;
    for (int n = 0; n < AVD_LANES && now >= r->next_lane_us &&
                    (avd_lanes_waiting(&r->lanes, due) || (r->text_lanes & ~due));
         n++) {
        due |= 1u << r->next_lane;
        r->next_lane = (r->next_lane + 1) % AVD_LANES;
        r->next_lane_us += step;
    }
    if (due)
        avd_room_flush_lanes(r, due);
    if (now >= r->next_lane_us)
        r->next_lane_us = now + step; /* behind by a period (idle): the turns start again */
}

/* Flushes every room's due lanes; arms the timer for the next one. `now` is
 * avd_mono_us(). */
static void flush_rooms(avd_server *srv, uint64_t now)
{
    uint64_t next = UINT64_MAX;
    for (int i = 0; i < srv->nrooms; i++) {
        avd_room *r = srv->rooms[i];
        if (!avd_room_pending(r))
            continue;
        flush_room_lanes(srv, r, now);
        if (avd_room_pending(r) && r->next_lane_us < next)
            next = r->next_lane_us;
    }
    if (next != UINT64_MAX && !srv->stopping)
        uv_timer_start(&srv->flush_timer, on_flush_timer, (next - now + 999) / 1000, 0);
}

static void on_flush_timer(uv_timer_t *t)
{
    flush_rooms(t->data, avd_mono_us());
}

/* Remote events (cluster.c) wait in the lanes like local ones. */
static void on_remote_events(void *ud)
{
    flush_rooms(ud, avd_mono_us());
}

/* Why a segment was entered: av_gesture's event flags are the protocol's bits. */
#define EVENT_WHY (AVP_EVENT_INTERRUPT | AVP_EVENT_KEYWORD | AVP_EVENT_REQUESTED)
_Static_assert(AV_GESTURE_EV_INTERRUPT == AVP_EVENT_INTERRUPT &&
               AV_GESTURE_EV_KEYWORD == AVP_EVENT_KEYWORD &&
               AV_GESTURE_EV_REQUESTED == AVP_EVENT_REQUESTED, "event flags differ");

static void on_results(void *ud, avd_result *list)
{
    avd_server *srv = ud;
    uint64_t now = avd_now_us();
    for (avd_result *r = list; r; r = r->next) {
        avd_session *s = by_key(srv, r->key);
        if (!s || !s->avatar || !s->room)
            continue;
        if (r->kind == AVD_R_EVENT && avd_reload_stale(s->room, r->res))
            continue;
        if (r->kind == AVD_R_EVENT) {
            avp_event ev = {.avatar = s->avatar->id, .segment = r->segment, .frame = r->frame,
                            .audio_seq = r->audio_seq, .start_time = r->start_us,
                            .flags = (uint16_t)((r->speaking ? AVP_EVENT_SPEAKING : 0) |
                                                (r->flags & EVENT_WHY) |
                                                (r->last_arrival_us ? AVP_EVENT_HAS_AUDIO_SEQ : 0))};
            avd_room_event(s->room, s->avatar, &ev);
            if (r->last_arrival_us && now >= r->last_arrival_us)
                avd_hist_record(&avd_stats.packet_to_event, (now - r->last_arrival_us) * 1e-6);
        } else if (r->kind == AVD_R_TELEMETRY) {
            send_telemetry(s, r);
        } else if (r->kind == AVD_R_KEYWORD) {
            avd_keywords_send(s, r);
        } else if (r->kind == AVD_R_UNKNOWN_GESTURE) {
            avd_session_error(s, AVP_ERR_UNKNOWN_GESTURE, "%s", r->message);
        } else {
            avd_session_error(s, AVP_ERR_BAD_AUDIO, "%s", r->message);
        }
    }
    avd_results_free(list);
    flush_rooms(srv, avd_mono_us());
}

/* The gauges are kept by increments where sessions change; this walk
 * recounts what each names and says so in the log if one drifted (a refused
 * hello once drove avatar_listeners negative). Cheap: a pass over the
 * sessions four times a second. */
static void check_gauges(avd_server *srv)
{
    long listening = 0, speaking = 0;
    for (int i = 0; i < srv->nsessions; i++) {
        const avd_session *s = srv->sessions[i];
        listening += s->room && s->hello_done && (s->role & AVP_ROLE_LISTENER);
        speaking += s->speaker != NULL;
    }
    long long c = atomic_load(&avd_stats.connections), l = atomic_load(&avd_stats.listeners),
              sp = atomic_load(&avd_stats.speakers);
    if (c == srv->nsessions && l == listening && sp == speaking)
        return;
    static uint64_t last_said;
    uint64_t now = avd_mono_us();
    if (now - last_said < 60000000u && last_said)
        return;
    last_said = now;
    avd_error("gauges drifted from the sessions: avatar_connections %lld (sessions %d), "
              "avatar_listeners %lld (%ld), avatar_speakers %lld (%ld)", c, srv->nsessions, l,
              listening, sp, speaking);
}

/* Sessions that never said hello are closed; speakers who stopped sending
 * without an end-of-talk flag stop speaking. */
static void on_housekeeping(uv_timer_t *t)
{
    avd_server *srv = t->data;
    uint64_t now = avd_now_us(), mono = avd_mono_us(); /* wire times; timeouts */
    avd_reload_housekeeping(srv);
    check_gauges(srv);
    for (int i = 0; i < srv->nsessions; i++)
        avd_session_check_timeouts(srv->sessions[i], now);
    for (int i = 0; i < srv->nrooms; i++) {
        avd_room *r = srv->rooms[i];
        for (int k = 0; k < r->navatars; k++) {
            avd_avatar *a = r->avatars[k];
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
    avd_workers_stop(srv->workers);
    srv->workers = NULL;
    avd_write_first_stop(); /* the sessions' last frames wait for epoll's POLLOUT */
    /* First of the two destroys a foreign-loop context needs: inside the loop. */
    lws_context_destroy(srv->lws);
    avd_cluster_stop(srv->cluster);
}

static void begin_shutdown(avd_server *srv, const char *why)
{
    if (srv->stopping)
        return;
    srv->stopping = 1;
    avd_info("%s: closing %d sessions and shutting down", why, srv->nsessions);
    uv_signal_stop(&srv->sigint);
    uv_signal_stop(&srv->sigterm);
    uv_close((uv_handle_t *)&srv->sigint, close_cb);
    uv_close((uv_handle_t *)&srv->sigterm, close_cb);
    avd_reload_stop(srv);
    avd_rtp_ingest_stop(srv->rtp); /* rtp_ingest.c; streams end with their gateways */
    uv_timer_stop(&srv->housekeeping);
    uv_close((uv_handle_t *)&srv->housekeeping, close_cb);
    uv_timer_stop(&srv->flush_timer);
    uv_close((uv_handle_t *)&srv->flush_timer, close_cb);
    for (int i = 0; i < srv->nsessions; i++) /* the error, then the close 4024 (PROTOCOL.md) */
        avd_session_error(srv->sessions[i], AVP_ERR_SHUTTING_DOWN, "the server is stopping");
    uv_timer_init(&srv->loop, &srv->shutdown_timer);
    srv->shutdown_timer.data = srv;
    uv_timer_start(&srv->shutdown_timer, finish_shutdown, srv->nsessions ? SHUTDOWN_GRACE_MS : 0, 0);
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
        names[n] = srv->rooms[i]->name;
        dirs[n] = srv->rooms[i]->res->library_dir;
    }
    if (srv->default_res) {
        names[n] = "_default";
        dirs[n++] = srv->default_res->library_dir;
    }
    return avd_http_mounts(srv->cfg->web_root, n, names, dirs);
}

int avd_server_start(avd_server *srv, const avd_config *cfg, av_error *err)
{
    memset(srv, 0, sizeof *srv);
    srv->cfg = cfg;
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
    if (avd_rtp_ingest_start(srv, err) != 0) { /* rtp_ingest.c: rtp.listen (issue 20) */
        uv_loop_close(&srv->loop);
        free_rooms(srv);
        return -1;
    }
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
    avd_write_first_start(&srv->loop); /* off (-1) is fine: POLLOUT from epoll then */
    srv->workers = avd_workers_start(cfg->workers, &srv->loop, on_results, srv);
    uv_signal_init(&srv->loop, &srv->sigint);
    uv_signal_init(&srv->loop, &srv->sigterm);
    srv->sigint.data = srv->sigterm.data = srv;
    uv_signal_start(&srv->sigint, on_signal, SIGINT);
    uv_signal_start(&srv->sigterm, on_signal, SIGTERM);
    avd_reload_init(srv);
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
    avd_rtp_ingest_free(srv->rtp); /* rtp_ingest.c: after every gateway has closed */
    srv->rtp = NULL;
    free_rooms(srv);
    free(srv->sessions);
    free(srv->adm.fd_state);
    if (srv->reloaded_cfg) {
        avd_config_free(srv->reloaded_cfg);
        free(srv->reloaded_cfg);
    }
    avd_info("stopped");
    return 0;
}
