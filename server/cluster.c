/* cluster: rooms across daemons over Redis pub/sub (see cluster.h).
 *
 * Two async hiredis connections on the daemon's libuv loop: `sub` only
 * SUBSCRIBEs (a subscribed connection can do nothing else), `pub` does
 * everything else (PUBLISH, the room hashes, presence). Channel messages are
 * compact JSON objects with a common header:
 *   {"t": type, "n": node, "k": node id, "r": node run, "s": sent µs, ...}
 * types: "ev" {"e": [[avatar, segment, frame, audio_seq, start, flags]...]},
 * "join" {"a": avatar}, "left" {"a": id}, "spk" {"a": id, "on": bool,
 * "time": µs}, "roster" {"av": [avatar...]} — an avatar object is
 * {"id", "name", "speaking"[, "segment", "frame", "start"]}, and the same
 * object plus "n", "k", "r" is the value of field ID in the room hash.
 * A node's run is its start time: a restarted node's messages carry a newer
 * run, and the avatars of its old run leave.
 */
#include "cluster.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"

#include "av_proto.h"

#include <hiredis/async.h>
#include <hiredis/hiredis.h>
#include <jansson.h>
#include <libwebsockets.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#define BACKOFF_MIN_MS 100
#define BACKOFF_MAX_MS 5000
#define TICK_MS 1000
#define STOP_GRACE_MS 500
#define NODES_SET "avatar:nodes"

/* ==== Types ==== */

typedef struct cl_node {
    char name[33];
    uint32_t slot;
    uint64_t run;         /* newest run seen; older runs' words are stale */
    int alive;            /* its presence key was there at the last poll */
    long speakers, listeners;
    double cpu;
} cl_node;

typedef struct avd_cluster_room {
    avd_cluster *c;
    avd_room *room;
    char channel[96], hash[96];
    avp_event *out;       /* local events since the last flush */
    int nout, capout;
} avd_cluster_room;

struct avd_cluster {
    uv_loop_t *loop;
    const avd_cluster_config *cfg;
    uint32_t slot;
    uint64_t run;
    redisAsyncContext *pub, *sub;
    int pub_up, sub_up;
    uint64_t sub_up_since;
    int backoff_ms;
    int down_logged;
    int stopping;
    uv_timer_t retry, tick, stop_timer;
    avd_cluster_room **rooms;
    int nrooms, caprooms;
    cl_node *nodes;
    int nnodes, capnodes;
    double usage_wall, usage_cpu;
    void (*events_fn)(void *ud);  /* schedules the rooms' lane flushes (dispatch.h) */
    void *events_ud;
};

static uint32_t slot_of(uint32_t avatar_id) { return avatar_id >> AVD_CLUSTER_LOCAL_BITS; }

static void update_gauges(avd_cluster *c)
{
    atomic_store(&avd_stats.cluster_connected, c->pub_up && c->sub_up);
}

/* ==== hiredis on the libuv loop ==== */

/* Our own adapter rather than hiredis 0.14's adapters/libuv.h: that one
 * ignores a poll error (libuv reports a refused connect as status < 0 and
 * stops the handle), so a reconnect to a Redis that is still down would
 * wait forever. Here an error hands the socket to hiredis, which reads the
 * error and calls the connect or disconnect callback. */
typedef struct uv_events {
    redisAsyncContext *ac;
    uv_poll_t poll;
    int events;
} uv_events;

static void ev_poll(uv_poll_t *h, int status, int events)
{
    uv_events *p = h->data;
    int ev = status ? p->events : events;
    if (p->ac && (ev & UV_READABLE))
        redisAsyncHandleRead(p->ac);
    if (p->ac && (ev & UV_WRITABLE))
        redisAsyncHandleWrite(p->ac);
}

static void ev_set(uv_events *p, int events)
{
    p->events = events;
    if (events)
        uv_poll_start(&p->poll, events, ev_poll);
    else
        uv_poll_stop(&p->poll);
}

static void ev_add_read(void *d) { ev_set(d, ((uv_events *)d)->events | UV_READABLE); }
static void ev_del_read(void *d) { ev_set(d, ((uv_events *)d)->events & ~UV_READABLE); }
static void ev_add_write(void *d) { ev_set(d, ((uv_events *)d)->events | UV_WRITABLE); }
static void ev_del_write(void *d) { ev_set(d, ((uv_events *)d)->events & ~UV_WRITABLE); }
static void ev_closed(uv_handle_t *h) { free(h->data); }

static void ev_cleanup(void *d)
{
    uv_events *p = d;
    p->ac = NULL; /* the context is going away */
    uv_close((uv_handle_t *)&p->poll, ev_closed);
}

static int ev_attach(redisAsyncContext *ac, uv_loop_t *loop)
{
    uv_events *p = calloc(1, sizeof *p);
    if (!p || uv_poll_init(loop, &p->poll, ac->c.fd) != 0) {
        free(p);
        return -1;
    }
    p->ac = ac;
    p->poll.data = p;
    ac->ev.data = p;
    ac->ev.addRead = ev_add_read;
    ac->ev.delRead = ev_del_read;
    ac->ev.addWrite = ev_add_write;
    ac->ev.delWrite = ev_del_write;
    ac->ev.cleanup = ev_cleanup;
    return 0;
}

/* ==== Redis plumbing ==== */

static void connect_all(avd_cluster *c);

static void on_retry(uv_timer_t *t) { connect_all(t->data); }

static void schedule_retry(avd_cluster *c)
{
    if (c->stopping || uv_is_active((uv_handle_t *)&c->retry))
        return;
    uv_timer_start(&c->retry, on_retry, (uint64_t)c->backoff_ms, 0);
    c->backoff_ms = c->backoff_ms * 2 > BACKOFF_MAX_MS ? BACKOFF_MAX_MS : c->backoff_ms * 2;
}

static void log_down(avd_cluster *c, const char *why)
{
    avd_debug("cluster: Redis: %s", why);
    if (c->down_logged++)
        return;
    avd_warn("cluster: Redis at %s:%d is unreachable (%s); local rooms go on, retrying with "
             "backoff", c->cfg->redis_host, c->cfg->redis_port, why);
}

/* A command on the pub connection; -1 when it is down (the caller's state
 * is rewritten when it is back). */
static int cmdf(avd_cluster *c, redisCallbackFn *fn, void *priv, const char *fmt, ...)
{
    if (!c->pub_up || c->stopping)
        return -1;
    va_list ap;
    va_start(ap, fmt);
    int rc = redisvAsyncCommand(c->pub, fn, priv, fmt, ap);
    va_end(ap);
    return rc == REDIS_OK ? 0 : -1;
}

static void on_pub_up(avd_cluster *c);
static void on_both_up(avd_cluster *c);
static void subscribe_room(avd_cluster *c, avd_cluster_room *cr);

static void on_connected(avd_cluster *c)
{
    update_gauges(c);
    if (!c->pub_up || !c->sub_up)
        return;
    c->backoff_ms = BACKOFF_MIN_MS;
    if (c->down_logged)
        atomic_fetch_add(&avd_stats.cluster_reconnects, 1);
    avd_info("cluster: node '%s' (id %u) connected to Redis at %s:%d", c->cfg->node, c->slot,
             c->cfg->redis_host, c->cfg->redis_port);
    c->down_logged = 0;
    on_both_up(c);
}

static void on_pub_connect(const redisAsyncContext *ac, int status)
{
    avd_cluster *c = ac->data;
    if (status != REDIS_OK) {
        log_down(c, ac->errstr);
        c->pub = NULL; /* hiredis frees it */
        schedule_retry(c);
        return;
    }
    c->pub_up = 1;
    on_pub_up(c);
    on_connected(c);
}

static void on_sub_connect(const redisAsyncContext *ac, int status)
{
    avd_cluster *c = ac->data;
    if (status != REDIS_OK) {
        log_down(c, ac->errstr);
        c->sub = NULL;
        schedule_retry(c);
        return;
    }
    c->sub_up = 1;
    c->sub_up_since = avd_now_us();
    for (int i = 0; i < c->nrooms; i++)
        subscribe_room(c, c->rooms[i]);
    on_connected(c);
}

static void on_disconnect(const redisAsyncContext *ac, int status)
{
    avd_cluster *c = ac->data;
    if (ac == c->pub) {
        c->pub = NULL;
        c->pub_up = 0;
    } else if (ac == c->sub) {
        c->sub = NULL;
        c->sub_up = 0;
    }
    update_gauges(c);
    if (c->stopping) {
        if (!c->pub && !c->sub && uv_is_active((uv_handle_t *)&c->stop_timer)) {
            uv_timer_stop(&c->stop_timer);
            uv_close((uv_handle_t *)&c->stop_timer, NULL);
        }
        return;
    }
    log_down(c, status == REDIS_OK ? "closed" : ac->errstr);
    schedule_retry(c);
}

static redisAsyncContext *open_conn(avd_cluster *c, redisConnectCallback *on_connect)
{
    redisAsyncContext *ac = redisAsyncConnect(c->cfg->redis_host, c->cfg->redis_port);
    if (!ac)
        return NULL;
    if (ac->err || ev_attach(ac, c->loop) != 0) {
        log_down(c, ac->err ? ac->errstr : "cannot watch its socket");
        redisAsyncFree(ac);
        return NULL;
    }
    ac->data = c;
    redisAsyncSetConnectCallback(ac, on_connect);
    redisAsyncSetDisconnectCallback(ac, on_disconnect);
    return ac;
}

static void connect_all(avd_cluster *c)
{
    if (c->stopping)
        return;
    if (!c->pub)
        c->pub = open_conn(c, on_pub_connect);
    if (!c->sub)
        c->sub = open_conn(c, on_sub_connect);
    if (!c->pub || !c->sub)
        schedule_retry(c);
}

/* ==== Nodes ==== */

static cl_node *find_node(avd_cluster *c, const char *name)
{
    for (int i = 0; i < c->nnodes; i++)
        if (strcmp(c->nodes[i].name, name) == 0)
            return &c->nodes[i];
    return NULL;
}

static cl_node *add_node(avd_cluster *c, const char *name, uint32_t slot)
{
    cl_node *n = find_node(c, name);
    if (n)
        return n;
    if (strlen(name) >= sizeof n->name || !strcmp(name, c->cfg->node))
        return NULL;
    if (c->nnodes == c->capnodes) {
        int cap = c->capnodes ? c->capnodes * 2 : 8;
        cl_node *a = realloc(c->nodes, (size_t)cap * sizeof *a);
        if (!a)
            return NULL;
        c->nodes = a;
        c->capnodes = cap;
    }
    n = &c->nodes[c->nnodes++];
    memset(n, 0, sizeof *n);
    snprintf(n->name, sizeof n->name, "%s", name);
    n->slot = slot;
    if (slot == c->slot)
        avd_error("cluster: nodes '%s' and '%s' have the same id %u: their avatar ids collide "
                  "(set cluster.node_id)", name, c->cfg->node, slot);
    return n;
}

static void remote_gone(void) { atomic_fetch_sub(&avd_stats.cluster_remote_avatars, 1); }

/* Every avatar of the node with this id leaves every room. */
static void drop_node(avd_cluster *c, uint32_t slot, int forget_state)
{
    for (int i = 0; i < c->nrooms; i++) {
        avd_cluster_room *cr = c->rooms[i];
        avd_room *r = cr->room;
        for (int k = avd_room_navatars(r) - 1; k >= 0; k--) {
            avd_avatar *a = avd_room_avatar(r, k);
            if (a->owner || slot_of(a->id) != slot)
                continue;
            if (forget_state)
                cmdf(c, NULL, NULL, "HDEL %s %u", cr->hash, a->id);
            avd_room_announce_left(r, a);
            remote_gone();
        }
    }
}

/* The node a message or hash entry comes from; NULL if it is stale (an
 * older run of a node that has restarted) or from this node. */
static cl_node *node_seen(avd_cluster *c, const char *name, uint32_t slot, uint64_t run)
{
    cl_node *n = add_node(c, name, slot);
    if (!n || slot == 0 || slot > 1023 || run < n->run)
        return NULL;
    if (run > n->run) {
        if (n->run) {
            avd_info("cluster: node '%s' restarted: its earlier avatars leave", name);
            drop_node(c, n->slot, 0);
        }
        n->run = run;
        n->slot = slot;
    }
    n->alive = 1;
    return n;
}

/* ==== Messages out ==== */

static json_t *avatar_json(const avd_avatar *a)
{
    json_t *o = json_pack("{s:I,s:s,s:b}", "id", (json_int_t)a->id, "name", a->name,
                          "speaking", a->speaking);
    if (o && a->has_state) {
        json_object_set_new(o, "segment", json_integer(a->segment));
        json_object_set_new(o, "frame", json_integer(a->frame));
        json_object_set_new(o, "start", json_integer((json_int_t)a->start_us));
    }
    return o;
}

static void set_origin(avd_cluster *c, json_t *o)
{
    json_object_set_new(o, "n", json_string(c->cfg->node));
    json_object_set_new(o, "k", json_integer(c->slot));
    json_object_set_new(o, "r", json_integer((json_int_t)c->run));
}

static json_t *header(avd_cluster *c, const char *type)
{
    json_t *o = json_pack("{s:s,s:I}", "t", type, "s", (json_int_t)avd_now_us());
    if (o)
        set_origin(c, o);
    return o;
}

/* Publishes and frees msg. */
static void publish(avd_cluster_room *cr, json_t *msg)
{
    char *text = msg ? json_dumps(msg, JSON_COMPACT) : NULL;
    if (text && cmdf(cr->c, NULL, NULL, "PUBLISH %s %b", cr->channel, text, strlen(text)) == 0)
        atomic_fetch_add(&avd_stats.cluster_published, 1);
    free(text);
    json_decref(msg);
}

/* The avatar's entry in the room hash, which then expires state_ttl_s later. */
static void write_state(avd_cluster_room *cr, const avd_avatar *a)
{
    avd_cluster *c = cr->c;
    if (!c->pub_up)
        return;
    json_t *o = avatar_json(a);
    if (!o)
        return;
    set_origin(c, o);
    char *text = json_dumps(o, JSON_COMPACT);
    json_decref(o);
    if (!text)
        return;
    cmdf(c, NULL, NULL, "HSET %s %u %b", cr->hash, a->id, text, strlen(text));
    cmdf(c, NULL, NULL, "EXPIRE %s %d", cr->hash, c->cfg->state_ttl_s);
    free(text);
}

static void publish_roster(avd_cluster_room *cr)
{
    json_t *m = header(cr->c, "roster"), *av = json_array();
    for (int i = 0; i < avd_room_navatars(cr->room); i++)
        if (avd_room_avatar(cr->room, i)->owner)
            json_array_append_new(av, avatar_json(avd_room_avatar(cr->room, i)));
    json_object_set_new(m, "av", av);
    publish(cr, m);
}

static void on_joined(void *ud, const avd_avatar *a)
{
    avd_cluster_room *cr = ud;
    json_t *m = header(cr->c, "join");
    json_object_set_new(m, "a", avatar_json(a));
    publish(cr, m);
    write_state(cr, a);
}

static void on_left(void *ud, const avd_avatar *a)
{
    avd_cluster_room *cr = ud;
    json_t *m = header(cr->c, "left");
    json_object_set_new(m, "a", json_integer(a->id));
    publish(cr, m);
    cmdf(cr->c, NULL, NULL, "HDEL %s %u", cr->hash, a->id);
}

static void on_speaking(void *ud, const avd_avatar *a, uint64_t time)
{
    avd_cluster_room *cr = ud;
    json_t *m = header(cr->c, "spk");
    json_object_set_new(m, "a", json_integer(a->id));
    json_object_set_new(m, "on", json_boolean(a->speaking));
    json_object_set_new(m, "time", json_integer((json_int_t)time));
    publish(cr, m);
    write_state(cr, a);
}

static void on_event(void *ud, const avp_event *ev)
{
    avd_cluster_room *cr = ud;
    if (!cr->c->pub_up)
        return; /* down: nothing to keep, the state is rewritten when it is back */
    if (cr->nout == cr->capout) {
        int cap = cr->capout ? cr->capout * 2 : 64;
        avp_event *o = realloc(cr->out, (size_t)cap * sizeof *o);
        if (!o)
            return;
        cr->out = o;
        cr->capout = cap;
    }
    cr->out[cr->nout++] = *ev;
}

static void on_flush(void *ud)
{
    avd_cluster_room *cr = ud;
    if (!cr->nout)
        return;
    json_t *m = header(cr->c, "ev"), *e = json_array();
    for (int i = 0; i < cr->nout; i++) {
        const avp_event *ev = &cr->out[i];
        json_array_append_new(e, json_pack("[I,I,I,I,I,I]", (json_int_t)ev->avatar,
                                           (json_int_t)ev->segment, (json_int_t)ev->frame,
                                           (json_int_t)ev->audio_seq, (json_int_t)ev->start_time,
                                           (json_int_t)ev->flags));
    }
    json_object_set_new(m, "e", e);
    publish(cr, m);
    /* the latest state of each avatar that moved */
    for (int i = 0; i < cr->nout; i++) {
        int later = 0;
        for (int k = i + 1; k < cr->nout && !later; k++)
            later = cr->out[k].avatar == cr->out[i].avatar;
        avd_avatar *a = later ? NULL : avd_room_avatar_by_id(cr->room, cr->out[i].avatar);
        if (a)
            write_state(cr, a);
    }
    cr->nout = 0;
}

static void on_voice_out(void *ud, const uint8_t *frame, size_t len)
{
    avd_cluster_room *cr = ud;
    if (!cr->c->pub_up || len > AVP_RELAY_HEADER + AVP_OPUS_MAX)
        return; /* down: voice is live, nothing to keep */
    char b64[((AVP_RELAY_HEADER + AVP_OPUS_MAX + 2) / 3) * 4 + 4];
    if (lws_b64_encode_string((const char *)frame, (int)len, b64, (int)sizeof b64) < 0)
        return;
    json_t *m = header(cr->c, "voice");
    json_object_set_new(m, "f", json_string(b64));
    publish(cr, m);
}

/* ==== Messages in ==== */

/* Creates or updates a remote avatar from an avatar object. */
static void apply_avatar(avd_cluster_room *cr, uint32_t slot, json_t *o, uint64_t now)
{
    json_int_t id, seg = -1, frame = -1, start = -1;
    const char *name;
    int speaking;
    if (json_unpack(o, "{s:I,s:s,s:b,s?I,s?I,s?I}", "id", &id, "name", &name,
                    "speaking", &speaking, "segment", &seg, "frame", &frame, "start", &start) ||
        id <= 0 || id > UINT32_MAX || slot_of((uint32_t)id) != slot || strlen(name) > AVP_NAME_MAX)
        return;
    avd_room *r = cr->room;
    avd_avatar *a = avd_room_avatar_by_id(r, (uint32_t)id);
    if (a && a->owner)
        return;
    int is_new = !a;
    if (is_new) {
        a = avd_room_add_avatar(r, name, NULL);
        if (!a)
            return;
        a->id = (uint32_t)id;
        atomic_fetch_add(&avd_stats.cluster_remote_avatars, 1);
    }
    a->seen_us = now;
    if (seg >= 0 && frame >= 0 && start >= 0) {
        a->has_state = 1;
        a->segment = (uint32_t)seg;
        a->frame = (uint32_t)frame;
        a->start_us = (uint64_t)start;
    }
    if (is_new) {
        a->speaking = speaking;
        avd_room_announce_joined(r, a, NULL);
    } else if (a->speaking != speaking) {
        avd_room_announce_speaking(r, a, speaking, now);
    }
}

static avd_avatar *remote(avd_room *r, json_t *id, uint32_t slot)
{
    if (!json_is_integer(id))
        return NULL;
    avd_avatar *a = avd_room_avatar_by_id(r, (uint32_t)json_integer_value(id));
    return a && !a->owner && slot_of(a->id) == slot ? a : NULL;
}

static void on_events(avd_cluster_room *cr, json_t *e, uint32_t slot, uint64_t now)
{
    size_t i;
    json_t *v;
    json_array_foreach(e, i, v) {
        json_int_t f[6];
        if (json_unpack(v, "[IIIIII]", &f[0], &f[1], &f[2], &f[3], &f[4], &f[5]))
            continue;
        avd_avatar *a = remote(cr->room, json_array_get(v, 0), slot);
        if (!a)
            continue; /* not known yet: its node's next roster introduces it */
        a->seen_us = now;
        avp_event ev = {.avatar = a->id, .segment = (uint32_t)f[1], .frame = (uint32_t)f[2],
                        .audio_seq = (uint32_t)f[3], .start_time = (uint64_t)f[4],
                        .flags = (uint16_t)f[5]};
        avd_room_event(cr->room, a, &ev);
    }
    if (!avd_room_events_waiting(cr->room))
        return;
    if (cr->c->events_fn) /* the room's lanes take their turns, as for local events */
        cr->c->events_fn(cr->c->events_ud);
    else
        avd_room_flush(cr->room);
}

void avd_cluster_on_events(avd_cluster *c, void (*fn)(void *ud), void *ud)
{
    if (!c)
        return;
    c->events_fn = fn;
    c->events_ud = ud;
}

/* A remote speaker's relay frame, to this node's listeners of the room
 * (if it relays voices), byte for byte as its node sent it. */
static void on_voice(avd_cluster_room *cr, json_t *f, uint32_t slot, uint64_t now)
{
    uint8_t frame[AVP_RELAY_HEADER + AVP_OPUS_MAX];
    int n = json_is_string(f) ? lws_b64_decode_string(json_string_value(f), (char *)frame,
                                                      (int)sizeof frame) : -1;
    avp_relay rl;
    avp_error e;
    if (n <= 0 || avp_relay_decode(frame, (size_t)n, &rl, &e) != 0 || !avd_room_voice_relay(cr->room))
        return;
    json_t *id = json_integer(rl.avatar);
    avd_avatar *a = remote(cr->room, id, slot);
    json_decref(id);
    if (!a)
        return; /* not known yet, or not that node's */
    a->seen_us = now;
    avd_room_broadcast(cr->room, frame, (size_t)n, 1, 0, NULL);
    atomic_fetch_add(&avd_stats.relayed_frames, (unsigned long long)avd_room_nlisteners(cr->room));
}

/* A roster is complete: the node's avatars it does not name have left. */
static void on_roster(avd_cluster_room *cr, json_t *av, uint32_t slot, uint64_t now)
{
    size_t i;
    json_t *v;
    json_array_foreach(av, i, v)
        apply_avatar(cr, slot, v, now);
    avd_room *r = cr->room;
    for (int k = avd_room_navatars(r) - 1; k >= 0; k--) {
        avd_avatar *a = avd_room_avatar(r, k);
        if (a->owner || slot_of(a->id) != slot || a->seen_us == now)
            continue;
        avd_room_announce_left(r, a);
        remote_gone();
    }
}

static void on_message(avd_cluster_room *cr, const char *text, size_t len)
{
    avd_cluster *c = cr->c;
    json_t *m = json_loadb(text, len, 0, NULL);
    const char *type, *name;
    json_int_t slot, run, sent;
    if (!m || json_unpack(m, "{s:s,s:s,s:I,s:I,s:I}", "t", &type, "n", &name, "k", &slot,
                          "r", &run, "s", &sent)) {
        json_decref(m);
        return;
    }
    if (strcmp(name, c->cfg->node) == 0 || !node_seen(c, name, (uint32_t)slot, (uint64_t)run)) {
        json_decref(m);
        return;
    }
    uint64_t now = avd_now_us();
    atomic_fetch_add(&avd_stats.cluster_received, 1);
    if (sent > 0 && now >= (uint64_t)sent)
        avd_hist_record(&avd_stats.cluster_latency, (double)(now - (uint64_t)sent) * 1e-6);
    uint32_t k = (uint32_t)slot;
    json_t *a = json_object_get(m, "a");
    avd_avatar *av;
    if (strcmp(type, "ev") == 0) {
        on_events(cr, json_object_get(m, "e"), k, now);
    } else if (strcmp(type, "join") == 0) {
        apply_avatar(cr, k, a, now);
    } else if (strcmp(type, "left") == 0 && (av = remote(cr->room, a, k))) {
        avd_room_announce_left(cr->room, av);
        remote_gone();
    } else if (strcmp(type, "spk") == 0 && (av = remote(cr->room, a, k))) {
        av->seen_us = now;
        int on = json_is_true(json_object_get(m, "on"));
        json_t *t = json_object_get(m, "time");
        if (av->speaking != on)
            avd_room_announce_speaking(cr->room, av, on,
                                       json_is_integer(t) ? (uint64_t)json_integer_value(t) : now);
    } else if (strcmp(type, "roster") == 0) {
        on_roster(cr, json_object_get(m, "av"), k, now);
    } else if (strcmp(type, "voice") == 0) {
        on_voice(cr, json_object_get(m, "f"), k, now);
    }
    json_decref(m);
}

static avd_cluster_room *room_by_channel(avd_cluster *c, const char *channel)
{
    for (int i = 0; i < c->nrooms; i++)
        if (strcmp(c->rooms[i]->channel, channel) == 0)
            return c->rooms[i];
    return NULL;
}

static void on_sub_reply(redisAsyncContext *ac, void *reply, void *priv)
{
    (void)priv;
    redisReply *r = reply;
    avd_cluster *c = ac->data;
    if (!r || c->stopping || r->type != REDIS_REPLY_ARRAY || r->elements < 3 ||
        r->element[0]->type != REDIS_REPLY_STRING || strcmp(r->element[0]->str, "message") ||
        r->element[1]->type != REDIS_REPLY_STRING || r->element[2]->type != REDIS_REPLY_STRING)
        return;
    avd_cluster_room *cr = room_by_channel(c, r->element[1]->str);
    if (cr)
        on_message(cr, r->element[2]->str, r->element[2]->len);
}

static void subscribe_room(avd_cluster *c, avd_cluster_room *cr)
{
    if (c->sub_up)
        redisAsyncCommand(c->sub, on_sub_reply, NULL, "SUBSCRIBE %s", cr->channel);
}

/* The room hash: every node's avatars, for a node that (re)subscribes. */
static void on_room_state(redisAsyncContext *ac, void *reply, void *priv)
{
    redisReply *r = reply;
    avd_cluster_room *cr = priv;
    avd_cluster *c = ac->data;
    if (!r || c->stopping || r->type != REDIS_REPLY_ARRAY)
        return;
    uint64_t now = avd_now_us();
    for (size_t i = 0; i + 1 < r->elements; i += 2) {
        redisReply *v = r->element[i + 1];
        json_t *o = v->type == REDIS_REPLY_STRING ? json_loadb(v->str, v->len, 0, NULL) : NULL;
        const char *name;
        json_int_t slot, run;
        if (o && !json_unpack(o, "{s:s,s:I,s:I}", "n", &name, "k", &slot, "r", &run)) {
            if (strcmp(name, c->cfg->node) == 0) {
                if ((uint64_t)run != c->run) /* left behind by this node's earlier run */
                    cmdf(c, NULL, NULL, "HDEL %s %s", cr->hash, r->element[i]->str);
            } else if (node_seen(c, name, (uint32_t)slot, (uint64_t)run)) {
                apply_avatar(cr, (uint32_t)slot, o, now);
            }
        }
        json_decref(o);
    }
}

static void read_room_state(avd_cluster *c, avd_cluster_room *cr)
{
    cmdf(c, on_room_state, cr, "HGETALL %s", cr->hash);
}

/* ==== Presence ==== */

static double cpu_load(avd_cluster *c)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double cpu = ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
                 ru.ru_stime.tv_usec * 1e-6;
    double wall = avd_mono_s();
    double load = wall > c->usage_wall && c->usage_wall > 0
                      ? (cpu - c->usage_cpu) / (wall - c->usage_wall) : 0;
    c->usage_wall = wall;
    c->usage_cpu = cpu;
    return load;
}

static void on_presence(redisAsyncContext *ac, void *reply, void *priv)
{
    avd_cluster *c = ac->data;
    redisReply *r = reply;
    cl_node *n = find_node(c, (const char *)priv);
    free(priv);
    if (!r || !n || c->stopping || r->type == REDIS_REPLY_ERROR)
        return;
    if (r->type == REDIS_REPLY_NIL) {
        if (n->alive)
            avd_info("cluster: node '%s' is gone (no presence for %d s): its avatars leave",
                     n->name, c->cfg->presence_ttl_s);
        n->alive = 0;
        drop_node(c, n->slot, 1);
        cmdf(c, NULL, NULL, "SREM " NODES_SET " %s", n->name);
        return;
    }
    json_t *o = r->type == REDIS_REPLY_STRING ? json_loadb(r->str, r->len, 0, NULL) : NULL;
    json_int_t sp = 0, li = 0;
    double cpu = 0;
    if (o && !json_unpack(o, "{s:I,s:I,s:F}", "speakers", &sp, "listeners", &li, "cpu", &cpu)) {
        n->alive = 1;
        n->speakers = (long)sp;
        n->listeners = (long)li;
        n->cpu = cpu;
    }
    json_decref(o);
}

static void on_members(redisAsyncContext *ac, void *reply, void *priv)
{
    (void)priv;
    avd_cluster *c = ac->data;
    redisReply *r = reply;
    if (!r || c->stopping || r->type != REDIS_REPLY_ARRAY)
        return;
    for (size_t i = 0; i < r->elements; i++)
        if (r->element[i]->type == REDIS_REPLY_STRING && !find_node(c, r->element[i]->str))
            add_node(c, r->element[i]->str, 0); /* its id comes with its first message */
}

static void write_presence(avd_cluster *c)
{
    long sp = (long)atomic_load(&avd_stats.speakers), li = (long)atomic_load(&avd_stats.listeners);
    char text[256];
    snprintf(text, sizeof text, "{\"k\":%u,\"r\":%llu,\"speakers\":%ld,\"listeners\":%ld,"
             "\"cpu\":%.3f}", c->slot, (unsigned long long)c->run, sp, li, cpu_load(c));
    cmdf(c, NULL, NULL, "SET avatar:presence:%s %s EX %d", c->cfg->node, text,
         c->cfg->presence_ttl_s);
    cmdf(c, NULL, NULL, "SADD " NODES_SET " %s", c->cfg->node);
    /* the cluster's figures, from the last poll */
    long nodes = 1, tsp = sp, tli = li;
    for (int i = 0; i < c->nnodes; i++)
        if (c->nodes[i].alive) {
            nodes++;
            tsp += c->nodes[i].speakers;
            tli += c->nodes[i].listeners;
        }
    atomic_store(&avd_stats.cluster_nodes, nodes);
    atomic_store(&avd_stats.cluster_speakers, tsp);
    atomic_store(&avd_stats.cluster_listeners, tli);
}

static void poll_nodes(avd_cluster *c)
{
    cmdf(c, on_members, NULL, "SMEMBERS " NODES_SET);
    for (int i = 0; i < c->nnodes; i++) {
        char *name = strdup(c->nodes[i].name);
        if (name && cmdf(c, on_presence, name, "GET avatar:presence:%s", name) != 0)
            free(name);
    }
}

/* Remote avatars nothing has named for presence_ttl_s leave (a lost `left`,
 * a node that died while this one was cut off); not while cut off itself. */
static void expire_remote(avd_cluster *c, uint64_t now)
{
    uint64_t ttl = (uint64_t)c->cfg->presence_ttl_s * 1000000u;
    if (!c->sub_up || now - c->sub_up_since < ttl)
        return;
    for (int i = 0; i < c->nrooms; i++) {
        avd_room *r = c->rooms[i]->room;
        for (int k = avd_room_navatars(r) - 1; k >= 0; k--) {
            avd_avatar *a = avd_room_avatar(r, k);
            if (!a->owner && now - a->seen_us > ttl) {
                avd_room_announce_left(r, a);
                remote_gone();
            }
        }
    }
}

static int has_local(const avd_room *r)
{
    for (int i = 0; i < avd_room_navatars(r); i++)
        if (avd_room_avatar(r, i)->owner)
            return 1;
    return 0;
}

static void on_tick(uv_timer_t *t)
{
    avd_cluster *c = t->data;
    if (c->pub_up) {
        write_presence(c);
        for (int i = 0; i < c->nrooms; i++)
            if (has_local(c->rooms[i]->room))
                publish_roster(c->rooms[i]);
        poll_nodes(c);
    }
    expire_remote(c, avd_now_us());
}

/* Redis may have restarted empty: presence and this node's state again. */
static void on_pub_up(avd_cluster *c)
{
    write_presence(c);
    for (int i = 0; i < c->nrooms; i++) {
        avd_room *r = c->rooms[i]->room;
        for (int k = 0; k < avd_room_navatars(r); k++)
            if (avd_room_avatar(r, k)->owner)
                write_state(c->rooms[i], avd_room_avatar(r, k));
    }
}

/* Messages may have been missed: read every room's state, tell ours. */
static void on_both_up(avd_cluster *c)
{
    uint64_t now = avd_now_us();
    for (int i = 0; i < c->nrooms; i++) {
        avd_room *r = c->rooms[i]->room;
        for (int k = 0; k < avd_room_navatars(r); k++)
            avd_room_avatar(r, k)->seen_us = now; /* frozen meanwhile: a fresh grace period */
        read_room_state(c, c->rooms[i]);
        if (has_local(r))
            publish_roster(c->rooms[i]);
    }
}

/* ==== Lifetime ==== */

static uint32_t slot_from_name(const char *name)
{
    uint32_t h = 2166136261u;
    for (const char *p = name; *p; p++)
        h = (h ^ (uint8_t)*p) * 16777619u;
    return h % 1023u + 1u;
}

avd_cluster *avd_cluster_start(uv_loop_t *loop, const avd_cluster_config *cfg, av_error *err)
{
    avd_cluster *c = calloc(1, sizeof *c);
    if (!c) {
        av_error_set(err, "cluster: out of memory");
        return NULL;
    }
    c->loop = loop;
    c->cfg = cfg;
    c->slot = cfg->node_id ? (uint32_t)cfg->node_id : slot_from_name(cfg->node);
    c->run = avd_now_us();
    c->backoff_ms = BACKOFF_MIN_MS;
    uv_timer_init(loop, &c->retry);
    uv_timer_init(loop, &c->tick);
    c->retry.data = c->tick.data = c;
    uv_timer_start(&c->tick, on_tick, TICK_MS, TICK_MS);
    atomic_store(&avd_stats.cluster_enabled, 1);
    cpu_load(c);
    avd_info("cluster: node '%s' (avatar id %u << %d), Redis at %s:%d", cfg->node, c->slot,
             AVD_CLUSTER_LOCAL_BITS, cfg->redis_host, cfg->redis_port);
    connect_all(c);
    return c;
}

int avd_cluster_attach(avd_cluster *c, avd_room *r)
{
    if (c->nrooms == c->caprooms) {
        int cap = c->caprooms ? c->caprooms * 2 : 16;
        avd_cluster_room **a = realloc(c->rooms, (size_t)cap * sizeof *a);
        if (!a)
            return -1;
        c->rooms = a;
        c->caprooms = cap;
    }
    avd_cluster_room *cr = calloc(1, sizeof *cr);
    if (!cr)
        return -1;
    cr->c = c;
    cr->room = r;
    snprintf(cr->channel, sizeof cr->channel, "avatar:room:%s", avd_room_name(r));
    snprintf(cr->hash, sizeof cr->hash, "avatar:state:%s", avd_room_name(r));
    c->rooms[c->nrooms++] = cr;
    static const avd_room_hooks hooks = {.joined = on_joined, .left = on_left,
                                         .speaking = on_speaking, .event = on_event,
                                         .flush = on_flush, .voice = on_voice_out};
    avd_room_set_hooks(r, &hooks, cr, c->slot << AVD_CLUSTER_LOCAL_BITS);
    subscribe_room(c, cr);
    if (c->sub_up)
        read_room_state(c, cr);
    return 0;
}

static void on_stop_timeout(uv_timer_t *t)
{
    avd_cluster *c = t->data;
    uv_close((uv_handle_t *)&c->stop_timer, NULL);
    if (c->pub)
        redisAsyncFree(c->pub); /* Redis did not answer in time */
}

void avd_cluster_stop(avd_cluster *c)
{
    if (!c || c->stopping)
        return;
    /* Goodbye: the others drop this node's avatars at their next poll. */
    cmdf(c, NULL, NULL, "DEL avatar:presence:%s", c->cfg->node);
    cmdf(c, NULL, NULL, "SREM " NODES_SET " %s", c->cfg->node);
    c->stopping = 1;
    uv_timer_stop(&c->retry);
    uv_timer_stop(&c->tick);
    uv_close((uv_handle_t *)&c->retry, NULL);
    uv_close((uv_handle_t *)&c->tick, NULL);
    for (int i = 0; i < c->nrooms; i++)
        avd_room_clear_hooks(c->rooms[i]->room, c->rooms[i]);
    if (c->sub) {
        redisAsyncContext *s = c->sub;
        if (!c->sub_up)
            c->sub = NULL; /* still connecting: no disconnect callback comes */
        redisAsyncFree(s);
    }
    if (c->pub && !c->pub_up) {
        redisAsyncContext *p = c->pub;
        c->pub = NULL;
        redisAsyncFree(p);
    } else if (c->pub) {
        uv_timer_init(c->loop, &c->stop_timer);
        c->stop_timer.data = c;
        uv_timer_start(&c->stop_timer, on_stop_timeout, STOP_GRACE_MS, 0);
        redisAsyncDisconnect(c->pub); /* after what is queued has been answered */
    }
    update_gauges(c);
}

void avd_cluster_free(avd_cluster *c)
{
    if (!c)
        return;
    for (int i = 0; i < c->nrooms; i++) {
        avd_room_clear_hooks(c->rooms[i]->room, c->rooms[i]);
        free(c->rooms[i]->out);
        free(c->rooms[i]);
    }
    free(c->rooms);
    free(c->nodes);
    free(c);
}
