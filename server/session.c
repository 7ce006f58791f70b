/* session: the avatar.v1 protocol on one WebSocket (see session.h). */
#include "session.h"
#include "clock.h"
#include "inputs.h"
#include "log.h"
#include "metrics.h"
#include "host.h"

#include "av_proto_msg.h"
#include "av_token.h"

#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SPURT_GAP_US 200000ull     /* a later packet starts a new talk spurt */

struct avd_session {
    avd_member member;            /* how its room reaches it (member.h) */
    struct lws *wsi;
    struct avd_host *host;       /* the daemon that holds it (host.h) */
    int slot;                     /* in the host's list of open sessions */
    avd_room *room;
    avp_role role;
    int hello_done;
    int counted_listener;         /* counted in avatar_listeners (taken back at close) */
    int telemetry;
    char id[24];
    avp_error_reply reply;        /* what an error sent now answers (while a request is handled) */
    /* speaking */
    avd_avatar *avatar;
    uint32_t key;                 /* worker speaker key, 0 if none */
    avd_speaker *speaker;
    uint64_t next_audio_us;       /* server time the next packet continues at */
    uint64_t opened_us;           /* for the hello timeout (avd_mono_us, as every timeout) */
    uint64_t last_rx_us;          /* for the idle timeout (avd_mono_us) */
    int64_t token_expires;        /* Unix seconds; the session ends then (0: no token) */
    int64_t audio_ahead_us;       /* audio received minus time elapsed (rate limit) */
    uint64_t audio_clock_us;      /* when audio_ahead_us was last brought up to date (mono) */
    uint64_t last_rate_error_us;
    /* receiving */
    unsigned char *rx;
    size_t rx_len, rx_cap;
    int rx_overflow;
    /* sending */
    avd_send_queue q;             /* what waits to be written (send_queue.h) */
    uint64_t writable_asked_us;   /* a WRITEABLE callback is asked for since (avd_mono_us; 0: none) */
    int close_code;               /* close after the queue drains (0: open) */
    int close_sent;               /* our close frame is written */
    char close_reason[120];
    /* gateways (gateway.h, issue 20) */
    struct avd_rtp_stream *streams; /* a gateway's declared streams (gateway.c's list) */
    avd_session *gateway;         /* a stream's avatar (no socket): whose gateway it tells */
};

size_t avd_session_size(void) { return sizeof(avd_session); }
avd_room *avd_session_room(const avd_session *s) { return s->room; }
avd_avatar *avd_session_avatar(const avd_session *s) { return s->avatar; }
avd_speaker *avd_session_speaker(const avd_session *s) { return s->speaker; }
int avd_session_slot(const avd_session *s) { return s->slot; }
void avd_session_set_slot(avd_session *s, int slot) { s->slot = slot; }
avd_host *avd_session_host(const avd_session *s) { return s->host; }
const char *avd_session_id(const avd_session *s) { return s->id; }
avp_role avd_session_role(const avd_session *s) { return s->role; }
void avd_session_answering(avd_session *s, const char *id) { s->reply = (avp_error_reply){.id = id}; }
void avd_session_touch(avd_session *s, uint64_t mono) { s->last_rx_us = mono; }
struct avd_rtp_stream **avd_session_streams(avd_session *s) { return &s->streams; }

int avd_session_listening(const avd_session *s)
{
    return s->room && s->hello_done && (s->role & AVP_ROLE_LISTENER);
}

/* ==== Sending ==== */

int avd_session_listens(const avd_session *s)
{
    return s->hello_done && (s->role & AVP_ROLE_LISTENER) && !s->close_code;
}

#define WRITES_PER_CALLBACK 16    /* frames written per WRITEABLE while the socket takes them */

static uint8_t *room_snapshot(void *ud, size_t *len)
{
    avd_session *s = ud;
    return s->room ? avd_room_snapshot(s->room, len) : NULL;
}

static void check_backlog(avd_session *s)
{
    size_t limit = (size_t)s->host->cfg->send_queue_bytes;
    if (avd_sq_check(&s->q, limit, avd_mono_us(), room_snapshot, s) != AVD_SQ_CUT ||
        s->close_code)
        return;
    atomic_fetch_add(&avd_stats.slow_disconnects, 1);
    avd_info("session %s: send queue over %zu bytes for a second, disconnecting", s->id, limit);
    /* the error (small: it fits where the backlog was), then the close 4023 */
    avd_session_error(s, AVP_ERR_SLOW_CONSUMER, "the send queue stayed over %zu bytes for "
                      "a second", limit);
}

/* Asks lws for a WRITEABLE callback unless one is already asked for. Every
 * lws_callback_on_writable() is a uv_poll_start(): under libuv 1.44 alone
 * an epoll DEL at once and an ADD on the next loop turn even when nothing
 * changes (net/poll_modify.c makes it one MOD, or nothing; net/write_first.c no
 * epoll_ctl at all while the socket can take data). A room's "speaking" and
 * "joined" messages to 1,000 listeners made 60 epoll_ctl calls per frame
 * sent. The request stands until the callback (lws keeps POLLOUT on when it
 * uses a turn for its own pong), so one per queue that becomes non-empty
 * is enough; avd_session_check_timeouts() renews one older than a second. */
static void want_writable(avd_session *s, uint64_t now)
{
    if (s->writable_asked_us || !s->wsi)
        return;
    s->writable_asked_us = now ? now : 1;
    lws_callback_on_writable(s->wsi);
}

void avd_session_queue(avd_session *s, const void *data, size_t len, int binary, int is_events)
{
    if (s->close_code || !s->wsi || avd_sq_append(&s->q, data, len, binary, is_events) != 0)
        return;
    check_backlog(s);
}

void avd_session_kick(avd_session *s)
{
    if (s->q.head && !s->close_code)
        want_writable(s, avd_mono_us());
}

void avd_session_send(avd_session *s, const void *data, size_t len, int binary, int is_events)
{
    avd_session_queue(s, data, len, binary, is_events);
    avd_session_kick(s);
}

/* ==== As a room member (member.h) ==== */

#define SESSION_OF(m) ((avd_session *)((char *)(m) - offsetof(avd_session, member)))

static void member_queue(avd_member *m, const void *data, size_t len, int binary, int is_events)
{
    avd_session_queue(SESSION_OF(m), data, len, binary, is_events);
}

static void member_kick(avd_member *m)
{
    avd_session_kick(SESSION_OF(m));
}

static int member_listens(const avd_member *m)
{
    return avd_session_listens(SESSION_OF(m));
}

static const avd_member_ops MEMBER_OPS = {member_queue, member_kick, member_listens};

/* Listeners that asked for telemetry are counted for the workers, which
 * post none while there are none (worker.h). */
static void join_room(avd_session *s, avd_room *r)
{
    s->member.ops = &MEMBER_OPS;
    s->member.listener = (s->role & AVP_ROLE_LISTENER) != 0;
    s->member.telemetry = s->telemetry;
    avd_room_join(r, &s->member);
    s->room = r;
    if (s->member.listener && s->telemetry)
        avd_workers_telemetry_listeners(1);
}

static void leave_room(avd_session *s, avd_room *r)
{
    avd_room_leave(r, &s->member);
    s->room = NULL;
    if (s->member.listener && s->telemetry)
        avd_workers_telemetry_listeners(-1);
}

static void send_text(avd_session *s, char *text)
{
    if (text)
        avd_session_send(s, text, strlen(text), 0, 0);
    free(text);
}

void avd_session_close(avd_session *s, int code, const char *reason)
{
    if (s->close_code)
        return;
    s->close_code = code;
    snprintf(s->close_reason, sizeof s->close_reason, "%s", reason);
    want_writable(s, avd_mono_us());
}

void avd_session_error(avd_session *s, avp_code code, const char *fmt, ...)
{
    avp_error e = {.code = code};
    /* a stream's avatar (gateway.h) has no socket: its gateway is told which stream */
    size_t n = s->gateway ? (size_t)snprintf(e.msg, sizeof e.msg, "stream %s: ", s->id) : 0;
    if (n >= sizeof e.msg)
        n = 0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e.msg + n, sizeof e.msg - n, fmt, ap);
    va_end(ap);
    atomic_fetch_add(&avd_stats.errors_sent, 1);
    avd_debug("session %s: error %s: %s", s->id, avp_code_name(code), e.msg);
    send_text(s->gateway ? s->gateway : s, avp_msg_dump_error_reply(&e, &s->reply));
    if (avp_code_fatal(code) || s->reply.fatal)
        avd_session_close(s, AVP_CLOSE_BASE + (int)code, avp_code_name(code));
}

/* Sends the close frame ourselves: with the libuv event lib, lws 4.1 drops
 * the frame lws_close_reason() prepares when the callback returns -1
 * (warmcat/libwebsockets#3569). The client's reply completes the close;
 * if it never comes, the timeout does. */
static int send_close(avd_session *s)
{
    unsigned char buf[LWS_PRE + 2 + sizeof s->close_reason];
    size_t n = strlen(s->close_reason);
    buf[LWS_PRE] = (unsigned char)(s->close_code >> 8);
    buf[LWS_PRE + 1] = (unsigned char)s->close_code;
    memcpy(buf + LWS_PRE + 2, s->close_reason, n);
    if (lws_write(s->wsi, buf + LWS_PRE, n + 2, (enum lws_write_protocol)4 /* CLOSE */) < (int)(n + 2))
        return -1;
    lws_set_timeout(s->wsi, PENDING_TIMEOUT_CLOSE_ACK, 2);
    s->close_sent = 1; /* once: a later WRITEABLE (lws draining) must not repeat it */
    return 0;
}

static int write_frame(avd_session *s)
{
    avd_out *o = s->q.head;
    int n = lws_write(s->wsi, avd_sq_data(o), o->len, o->binary ? LWS_WRITE_BINARY : LWS_WRITE_TEXT);
    if (n < (int)o->len)
        return -1;
    if (o->queued_us)
        avd_hist_record(&avd_stats.send_queue, (avd_mono_us() - o->queued_us) * 1e-6);
    avd_sq_pop(&s->q);
    return 0;
}

/* Writes queued frames while the socket takes them: each WRITEABLE round
 * costs lws two poll changes (a poll() share with write_first.c, two
 * epoll_ctl calls with poll_modify.c alone, four under libuv alone), so a
 * backlog goes out in one round, not one per frame. After
 * each write lws_partial_buffered() says whether the kernel took it all (as
 * lws documents for several writes per callback); lws_send_pipe_choked()
 * would ask with a poll() syscall per frame, 9% of a room's ramp-up. */
static int write_queue(avd_session *s)
{
    s->writable_asked_us = 0;
    if (!s->q.head)
        return s->close_code && !s->close_sent ? send_close(s) : 0;
    for (int i = 0; i < WRITES_PER_CALLBACK && s->q.head; i++) {
        if (i > 0 && lws_partial_buffered(s->wsi))
            break;
        if (write_frame(s) != 0)
            return -1;
    }
    if (s->q.head || (s->close_code && !s->close_sent))
        want_writable(s, avd_mono_us());
    return 0;
}

/* ==== hello ==== */

static int check_token(avd_session *s, const avp_hello *h)
{
    const avd_config *cfg = s->host->cfg;
    if (!cfg->auth_enabled)
        return 0;
    if (!h->token) {
        avd_session_error(s, AVP_ERR_BAD_TOKEN, "this server requires a token in hello");
        return -1;
    }
    avp_token tok;
    avp_error e;
    avp_token_status st = avp_token_verify(h->token, cfg->auth_secret, strlen(cfg->auth_secret),
                                           (int64_t)(avd_now_us() / 1000000u), &tok, &e);
    if (st == AVP_TOKEN_EXPIRED) {
        avd_session_error(s, AVP_ERR_TOKEN_EXPIRED, "the token has expired");
        return -1;
    }
    if (st != AVP_TOKEN_OK) {
        avd_session_error(s, AVP_ERR_BAD_TOKEN, "the token is not valid: %s", e.msg);
        return -1;
    }
    if (avp_token_check(&tok, h->room, h->avatar, h->role, &e) != 0) {
        avd_session_error(s, e.code, "%s", e.msg);
        return -1;
    }
    s->token_expires = tok.expires;
    return 0;
}

/* The room's avatars as welcome lists them. A speaker that does not listen
 * gets only its own: it is sent no joined/left, so the rest would be stale at
 * once, and listing 700 avatars to each of 700 joining speakers made a room's
 * ramp-up quadratic (13% of the daemon's CPU went to jansson while they joined). */
static avp_avatar *welcome_avatars(const avd_session *s, size_t *n)
{
    const avd_room *r = s->room;
    avp_avatar *av = calloc((size_t)(avd_room_navatars(r) ? avd_room_navatars(r) : 1), sizeof *av);
    *n = 0;
    for (int i = 0; av && i < avd_room_navatars(r); i++) {
        const avd_avatar *a = avd_room_avatar(r, i);
        if (!(s->role & AVP_ROLE_LISTENER) && a != s->avatar)
            continue;
        av[(*n)++] = (avp_avatar){.id = a->id, .name = a->name, .speaking = a->speaking,
                                  .has_state = a->has_state, .segment = a->segment,
                                  .frame = a->frame, .start_time = a->start_us};
    }
    return av;
}

static void send_welcome(avd_session *s)
{
    avd_room *r = s->room;
    const avd_config *cfg = s->host->cfg;
    size_t nav;
    avp_avatar *av = welcome_avatars(s, &nav);
    if (!av)
        return;
    avp_msg m = {.type = AVP_MSG_WELCOME};
    avp_welcome *w = &m.welcome;
    w->session = s->id;
    w->server_time = avd_now_us();
    w->lookahead_us = (uint32_t)cfg->look_ahead_ms * 1000u;
    w->playout_delay_us = w->lookahead_us;
    w->max_message_bytes = (uint32_t)cfg->max_message_bytes;
    w->role = s->role;
    w->has_avatar_id = s->avatar != NULL;
    w->avatar_id = s->avatar ? s->avatar->id : 0;
    w->relay = avd_room_voice_relay(r);
    w->room = avd_room_name(r);
    w->navatars = nav;
    w->avatars = av;
    w->library.name = avd_room_res(r)->lib.name;
    w->library.url = avd_room_library_url(r);
    w->library.hash = avd_room_res(r)->library_hash;
    w->library.fps = avd_room_res(r)->fps;
    w->library.segments = (uint32_t)avd_room_res(r)->lib.nsegments;
    w->keywords = avd_room_keywords_get(r) ? avd_room_keywords_get(r)->names : NULL;
    w->nkeywords = avd_room_keywords_get(r) ? (size_t)avd_room_keywords_get(r)->n : 0;
    const char **names = avd_inputs_names(&avd_room_res(r)->ctl, &w->nstyles, &w->ngestures);
    w->styles = names;
    w->gestures = names ? names + w->nstyles : NULL;
    avp_error e;
    char *text = avp_msg_dump(&m, &e);
    if (!text)
        avd_error("welcome for session %s: %s", s->id, e.msg);
    send_text(s, text);
    free(names);
    free(av);
}

/* A speaking role is refused before the session joins the room: a refused
 * `both` never becomes a listener, so it is never counted as one (the
 * listener gauge once went negative, -1 to -3, from refused hellos). */
static int speaker_refused(avd_session *s, avd_room *r, const avp_hello *h)
{
    const avd_config *cfg = s->host->cfg;
    if (avd_room_find_avatar(r, h->avatar)) {
        avd_session_error(s, AVP_ERR_AVATAR_TAKEN, "avatar '%s' is already speaking in room '%s'",
                          h->avatar, avd_room_name(r));
        return -1;
    }
    if (avd_room_navatars(r) >= cfg->max_speakers_per_room) {
        avd_session_error(s, AVP_ERR_ROOM_FULL, "room '%s' has its %d speakers", avd_room_name(r),
                          cfg->max_speakers_per_room);
        return -1;
    }
    return 0;
}

static int become_speaker(avd_session *s, const avp_hello *h)
{
    avd_room *r = s->room;
    const avd_config *cfg = s->host->cfg;
    s->avatar = avd_room_add_avatar(r, h->avatar, s);
    if (!s->avatar) {
        avd_session_error(s, AVP_ERR_INTERNAL, "out of memory");
        return -1;
    }
    av_error err;
    s->key = s->host->register_key(s->host, s);
    s->speaker = avd_workers_add(s->host->workers, s->key, avd_room_res(r), avd_room_keywords_get(r), avd_now_us(),
                                 cfg->look_ahead_ms / 1000.0, &err);
    if (!s->speaker) {
        avd_session_error(s, AVP_ERR_INTERNAL, "cannot start a controller: %s", err.msg);
        return -1;
    }
    atomic_fetch_add(&avd_stats.speakers, 1);
    return 0;
}

static void on_hello(avd_session *s, const avp_hello *h)
{
    if (s->hello_done) {
        avd_session_error(s, AVP_ERR_DUPLICATE_HELLO, "hello was already sent");
        return;
    }
    if (check_token(s, h) != 0)
        return;
    avd_room *r = s->host->room(s->host, h->room);
    if (!r) {
        avd_session_error(s, AVP_ERR_NO_SUCH_ROOM, "no room '%s' on this server", h->room);
        return;
    }
    if ((h->role & AVP_ROLE_SPEAKER) && speaker_refused(s, r, h) != 0)
        return;
    s->role = h->role;
    s->telemetry = h->telemetry;
    s->q.batch_text = h->batch;
    join_room(s, r);
    s->hello_done = 1;
    if (h->role & AVP_ROLE_LISTENER) {
        s->counted_listener = 1; /* what on_closed takes back, whatever follows */
        atomic_fetch_add(&avd_stats.listeners, 1);
    }
    if ((h->role & AVP_ROLE_SPEAKER) && become_speaker(s, h) != 0)
        return;
    send_welcome(s);
    if (s->avatar)
        avd_room_announce_joined(r, s->avatar, &s->member);
    avd_info("session %s joined room '%s' as %s%s%s", s->id, avd_room_name(r), avp_role_name(h->role),
             s->avatar ? " " : "", s->avatar ? s->avatar->name : "");
}

/* ==== Messages ==== */

static void inputs_error(void *ud, avp_code code, const char *msg)
{
    avd_session_error(ud, code, "%s", msg);
}

/* The session as the sender of a style or gesture (inputs.h). */
static avd_inputs_from inputs_from(avd_session *s)
{
    return (avd_inputs_from){.ctl = s->room ? &avd_room_res(s->room)->ctl : NULL,
                             .room = s->room ? avd_room_name(s->room) : "",
                             .role = s->role, .workers = s->host->workers,
                             .speaker = s->avatar ? s->speaker : NULL,
                             .error = inputs_error, .ud = s};
}

void avd_session_input(avd_session *s, const avp_msg *m)
{
    avd_inputs_from f = inputs_from(s);
    if (m->type == AVP_MSG_STYLE) {
        s->reply = (avp_error_reply){.id = m->style.id};
        avd_inputs_style(&f, &m->style);
    } else if (m->type == AVP_MSG_GESTURE) {
        s->reply = (avp_error_reply){.id = m->gesture.id};
        avd_inputs_gesture(&f, &m->gesture);
    }
    s->reply = (avp_error_reply){0};
}

static void broadcast_speaking(avd_session *s, int speaking, uint64_t now)
{
    avd_room_announce_speaking(s->room, s->avatar, speaking, now);
}

static void relay_audio(avd_session *s, const avp_audio *a, uint64_t stamp)
{
    size_t size = avp_relay_size(a->opus_len);
    uint8_t *buf = malloc(size);
    avp_relay rl = {.flags = a->flags, .duration = a->duration, .avatar = s->avatar->id,
                    .time = stamp, .seq = a->seq, .opus = a->opus, .opus_len = a->opus_len};
    avp_error e;
    if (buf && avp_relay_encode(&rl, buf, size, &e) == size)
        avd_room_relay_voice(s->room, buf, size, &s->member);
    free(buf);
}

/* A speaker may send audio at most audio_burst_ms ahead of real time:
 * packets beyond that are dropped (rate_limited, said at most once a second),
 * so a client sending 10x real time costs the workers no more than one
 * sending in real time. */
int avd_session_within_rate(avd_session *s, uint16_t duration, uint64_t now)
{
    if (s->audio_clock_us) {
        s->audio_ahead_us -= (int64_t)(now - s->audio_clock_us);
        if (s->audio_ahead_us < 0)
            s->audio_ahead_us = 0;
    }
    s->audio_clock_us = now;
    int64_t d = (int64_t)duration * 1000000 / 48000;
    if (s->audio_ahead_us + d > (int64_t)s->host->cfg->audio_burst_ms * 1000) {
        atomic_fetch_add(&avd_stats.rate_limited, 1);
        if (now - s->last_rate_error_us > 1000000u) {
            s->last_rate_error_us = now;
            avd_session_error(s, AVP_ERR_RATE_LIMITED, "audio faster than real time: packets "
                              "beyond %d ms ahead are dropped", s->host->cfg->audio_burst_ms);
        }
        return 0;
    }
    s->audio_ahead_us += d;
    return 1;
}

static void on_audio_frame(avd_session *s, const uint8_t *buf, size_t len);

/* An error about an audio frame names its sequence number (the header's,
 * when the header is whole), so a client can tell which packet it was. */
static void on_audio(avd_session *s, const uint8_t *buf, size_t len)
{
    if (len >= AVP_AUDIO_HEADER)
        s->reply = (avp_error_reply){.has_seq = 1, .seq = (uint32_t)buf[4] | (uint32_t)buf[5] << 8 |
                                                          (uint32_t)buf[6] << 16 | (uint32_t)buf[7] << 24};
    on_audio_frame(s, buf, len);
    s->reply = (avp_error_reply){0};
}

static void on_audio_frame(avd_session *s, const uint8_t *buf, size_t len)
{
    avp_audio a;
    avp_error e;
    if (avp_audio_decode(buf, len, &a, &e) != 0) {
        atomic_fetch_add(&avd_stats.bad_frames, 1);
        avd_session_error(s, e.code, "%s", e.msg);
        return;
    }
    if (!s->avatar) {
        avd_session_error(s, AVP_ERR_NOT_SPEAKER, "audio from a session that joined as %s",
                          avp_role_name(s->role));
        return;
    }
    uint64_t now = avd_now_us(), mono = avd_mono_us(); /* wire times; durations */
    if (!avd_session_within_rate(s, a.duration, mono))
        return;
    atomic_fetch_add(&avd_stats.audio_frames_in, 1);
    /* Place the packet on the server clock: it continues the talk spurt
     * unless it comes late (a new spurt) or far too early. */
    uint64_t stamp = s->next_audio_us;
    if (!stamp || now > stamp + SPURT_GAP_US || stamp > now + 1000000u)
        stamp = now;
    uint32_t duration_us = (uint32_t)((uint64_t)a.duration * 1000000u / 48000u);
    s->next_audio_us = stamp + duration_us;
    int eot = (a.flags & AVP_AUDIO_END_OF_TALK) != 0;
    s->avatar->last_audio_mono_us = mono;
    if (!s->avatar->speaking && !eot)
        broadcast_speaking(s, 1, stamp);
    if (avd_room_voice_relay(s->room) &&
        (avd_room_shared(s->room) ||
         avd_room_nlisteners(s->room) > (s->role & AVP_ROLE_LISTENER ? 1 : 0)))
        relay_audio(s, &a, stamp);
    avd_workers_audio(s->host->workers, s->speaker, a.opus, a.opus_len, stamp, now, duration_us,
                      a.seq, eot);
    if (eot) {
        s->next_audio_us = 0;
        if (s->avatar->speaking)
            broadcast_speaking(s, 0, now);
    }
}

static void on_text(avd_session *s, const char *text, size_t len)
{
    avp_msg m;
    avp_error e;
    if (avp_msg_parse(text, len, AVP_TO_SERVER, &m, &e) != 0) {
        /* before hello, a broken message ends the session and says so: fatal */
        s->reply = (avp_error_reply){.fatal = !s->hello_done};
        avd_session_error(s, e.code, "%s", e.msg);
        s->reply = (avp_error_reply){0};
        return;
    }
    if (!s->hello_done && m.type != AVP_MSG_HELLO && m.type != AVP_MSG_PING) {
        avd_session_error(s, AVP_ERR_HELLO_EXPECTED, "the first message must be hello, not %s",
                          avp_msg_type_name(m.type));
    } else if (m.type == AVP_MSG_HELLO) {
        on_hello(s, &m.hello);
    } else if (m.type == AVP_MSG_PING) {
        avp_msg p = {.type = AVP_MSG_PONG};
        p.pong = (avp_pong){.client_time = m.ping.client_time, .server_time = avd_now_us(),
                            .client_time_text = m.ping.client_time_text}; /* echoed unchanged */
        send_text(s, avp_msg_dump(&p, &e));
    } else if (m.type == AVP_MSG_DECLARE || m.type == AVP_MSG_UNDECLARE ||
               (m.type == AVP_MSG_STYLE && m.style.has_ssrc) ||
               (m.type == AVP_MSG_GESTURE && m.gesture.has_ssrc)) {
        if (s->host->gateway_message) /* gateway.c: streams and their avatars' requests */
            s->host->gateway_message(s->host, s, &m);
    } else if (m.type == AVP_MSG_STYLE || m.type == AVP_MSG_GESTURE) {
        avd_session_input(s, &m);
    }
    s->reply = (avp_error_reply){0};
    avp_msg_free(&m);
}

static void on_binary(avd_session *s, const uint8_t *buf, size_t len)
{
    avp_error e;
    if (!s->hello_done) {
        atomic_fetch_add(&avd_stats.bad_frames, 1);
        avd_session_error(s, AVP_ERR_BINARY_BEFORE_HELLO, "a binary frame before hello");
        return;
    }
    int type = avp_frame_type(buf, len, AVP_TO_SERVER, &e);
    if (type < 0) {
        atomic_fetch_add(&avd_stats.bad_frames, 1);
        avd_session_error(s, e.code, "%s", e.msg);
        return;
    }
    if (type == AVP_FRAME_AUDIO)
        on_audio(s, buf, len);
}

/* ==== Receiving ==== */

static void on_receive(avd_session *s, const void *in, size_t len)
{
    if (s->close_code)
        return; /* closing (a fatal error was sent): nothing more is acted on */
    size_t max = (size_t)s->host->cfg->max_message_bytes;
    if (lws_is_first_fragment(s->wsi)) {
        s->rx_len = 0;
        s->rx_overflow = 0;
    }
    if (!s->rx_overflow) {
        if (s->rx_len + len > max) {
            s->rx_overflow = 1;
        } else {
            if (s->rx_len + len + 1 > s->rx_cap) {
                size_t cap = s->rx_cap ? s->rx_cap : 4096;
                while (cap < s->rx_len + len + 1)
                    cap *= 2;
                unsigned char *b = realloc(s->rx, cap);
                if (!b) {
                    s->rx_overflow = 1;
                    return;
                }
                s->rx = b;
                s->rx_cap = cap;
            }
            memcpy(s->rx + s->rx_len, in, len);
            s->rx_len += len;
        }
    }
    if (!lws_is_final_fragment(s->wsi) || lws_remaining_packet_payload(s->wsi))
        return;
    if (s->rx_overflow) {
        atomic_fetch_add(&avd_stats.bad_frames, 1);
        avd_session_error(s, AVP_ERR_MESSAGE_TOO_LARGE, "message larger than %zu bytes", max);
        return;
    }
    if (lws_frame_is_binary(s->wsi)) {
        on_binary(s, s->rx, s->rx_len);
    } else {
        s->rx[s->rx_len] = '\0';
        on_text(s, (const char *)s->rx, s->rx_len);
    }
}

/* ==== Lifetime ==== */

static void on_established(avd_session *s, struct lws *wsi)
{
    memset(s, 0, sizeof *s);
    s->wsi = wsi;
    s->host = lws_context_user(lws_get_context(wsi)); /* the context's user is the host */
    s->opened_us = s->last_rx_us = avd_mono_us();
    snprintf(s->id, sizeof s->id, "s%llu", s->host->opened(s->host, s));
    /* Over the limit: accepted only to be told why, then closed. */
    if (s->host->nsessions > s->host->cfg->max_connections) {
        atomic_fetch_add(&avd_stats.connections_refused, 1);
        avd_session_error(s, AVP_ERR_SERVER_FULL, "the server has its %d sessions",
                          s->host->cfg->max_connections);
    }
}

#define WRITABLE_RENEW_US 1000000u

void avd_session_check_timeouts(avd_session *s, uint64_t now)
{
    uint64_t mono = avd_mono_us(); /* every timeout: a wall-clock step must not fire them */
    if (s->writable_asked_us && mono - s->writable_asked_us > WRITABLE_RENEW_US) {
        s->writable_asked_us = 0; /* a request lws may have dropped: ask again */
        atomic_fetch_add(&avd_stats.writable_renewed, 1);
        want_writable(s, mono);
    }
    /* A token's rights end at its expiry, even mid-session. */
    if (s->token_expires && !s->close_code && (int64_t)(now / 1000000u) >= s->token_expires) {
        avd_session_error(s, AVP_ERR_TOKEN_EXPIRED, "the session's token expired");
        return;
    }
    if (!s->close_code && mono - s->last_rx_us > (uint64_t)s->host->cfg->idle_timeout_s * 1000000u) {
        avd_info("session %s: idle for %d s, closing", s->id, s->host->cfg->idle_timeout_s);
        avd_session_close(s, 1001, "idle");
        return;
    }
    if (!s->hello_done && !s->close_code &&
        mono - s->opened_us > (uint64_t)s->host->cfg->hello_timeout_ms * 1000u)
        avd_session_error(s, AVP_ERR_HELLO_TIMEOUT, "no hello within %d ms",
                          s->host->cfg->hello_timeout_ms);
}

/* Its speaker off the workers, its key given back, out of its room (its
 * avatar leaves): a closing session's end, and a gateway stream's. */
static void leave_all(avd_session *s)
{
    if (s->speaker && s->host->workers) /* after shutdown stopped them, they freed every speaker */
        avd_workers_remove(s->host->workers, s->speaker);
    s->speaker = NULL;
    if (s->key)
        s->host->unregister_key(s->host, s->key);
    s->key = 0;
    avd_room *r = s->room;
    if (r) {
        leave_room(s, r);
        if (s->avatar)
            avd_room_announce_left(r, s->avatar);
    }
    s->avatar = NULL;
}

static void on_closed(avd_session *s)
{
    if (!s || !s->host)
        return; /* refused before it was established: nothing was set up */
    if (s->counted_listener)
        atomic_fetch_sub(&avd_stats.listeners, 1);
    if (s->speaker)
        atomic_fetch_sub(&avd_stats.speakers, 1);
    if (s->streams && s->host->gateway_closed)
        s->host->gateway_closed(s->host, s); /* gateway.c: its streams' avatars leave */
    leave_all(s);
    avd_sq_clear(&s->q);
    free(s->rx);
    s->host->closed(s->host, s);
    s->wsi = NULL;
}

int avd_session_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                         void *in, size_t len)
{
    avd_session *s = user;
    switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        /* admission.c decided at the upgrade (and answered a refusal in
         * HTTP); stopping in between is the one change left to catch */
        return ((avd_host *)lws_context_user(lws_get_context(wsi)))->stopping;
    case LWS_CALLBACK_ESTABLISHED:
        on_established(s, wsi);
        break;
    case LWS_CALLBACK_RECEIVE:
        s->last_rx_us = avd_mono_us();
        on_receive(s, in, len);
        break;
    case LWS_CALLBACK_SERVER_WRITEABLE:
        return write_queue(s);
    case LWS_CALLBACK_CLOSED:
        on_closed(s);
        break;
    default:
        break;
    }
    return 0;
}

void avd_session_welcome(avd_session *s) { send_welcome(s); }

/* ==== A gateway's stream: a speaker without a socket (gateway.h) ==== */

/* What become_speaker makes of a WebSocket session, without the socket; the
 * gateway checked the room's limits (gateway.c, declare_refused). */
avd_session *avd_session_open_stream(avd_session *g, const char *avatar, const char *id,
                                     av_error *err)
{
    avd_session *vs = calloc(1, sizeof *vs);
    if (!vs) {
        av_error_set(err, "out of memory");
        return NULL;
    }
    vs->host = g->host;
    vs->role = AVP_ROLE_SPEAKER;
    vs->hello_done = 1;
    vs->gateway = g;
    vs->slot = -1;              /* not among the host's open sessions: no timeouts of its own */
    snprintf(vs->id, sizeof vs->id, "%s", id); /* what its errors say (avd_session_error) */
    join_room(vs, g->room);
    vs->avatar = avd_room_add_avatar(vs->room, avatar, vs);
    if (!vs->avatar) {
        av_error_set(err, "out of memory");
        avd_session_close_stream(vs);
        return NULL;
    }
    vs->key = vs->host->register_key(vs->host, vs);
    vs->speaker = avd_workers_add(vs->host->workers, vs->key, avd_room_res(vs->room),
                                  avd_room_keywords_get(vs->room), avd_now_us(),
                                  vs->host->cfg->look_ahead_ms / 1000.0, err);
    if (!vs->speaker) {
        avd_session_close_stream(vs);
        return NULL;
    }
    return vs;
}

void avd_session_close_stream(avd_session *vs)
{
    if (!vs)
        return;
    leave_all(vs); /* a stream's speaker is not counted in avatar_speakers: not a connection */
    free(vs);
}
