/* gateway: declared RTP streams as speaking avatars (see gateway.h). */
#include "gateway.h"
#include "clock.h"
#include "inputs.h"
#include "log.h"
#include "metrics.h"
#include "rtp_ingest.h"
#include "server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOLD_US 60000u          /* a hole's packets wait this long for it (3 packets) */
#define SILENCE_END_US 200000u  /* no packet this long: the talk spurt is over */

/* ==== Declaring ==== */

__attribute__((format(printf, 3, 4)))
static void refuse(avd_session *g, const char *id, const char *fmt, ...)
{
    char msg[240];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    g->reply = (avp_error_reply){.id = id};
    avd_session_error(g, AVP_ERR_BAD_STREAM, "%s", msg);
    g->reply = (avp_error_reply){0};
}

static avd_rtp_stream *find_stream(avd_session *g, uint32_t ssrc)
{
    for (avd_rtp_stream *st = g->streams; st; st = st->gnext)
        if (st->ssrc == ssrc)
            return st;
    return NULL;
}

/* The declare's source as a socket address. */
static int source_addr(const char *source, struct sockaddr_storage *out, socklen_t *len)
{
    char host[AVP_SOURCE_MAX + 1];
    unsigned port;
    if (avp_source_split(source, host, sizeof host, &port) != 0)
        return -1;
    memset(out, 0, sizeof *out);
    struct sockaddr_in *v4 = (struct sockaddr_in *)out;
    struct sockaddr_in6 *v6 = (struct sockaddr_in6 *)out;
    if (inet_pton(AF_INET, host, &v4->sin_addr) == 1) {
        v4->sin_family = AF_INET;
        v4->sin_port = htons((uint16_t)port);
        *len = sizeof *v4;
        return 0;
    }
    if (inet_pton(AF_INET6, host, &v6->sin6_addr) == 1) {
        v6->sin6_family = AF_INET6;
        v6->sin6_port = htons((uint16_t)port);
        *len = sizeof *v6;
        return 0;
    }
    return -1;
}

/* Why the declare cannot be taken, or NULL. */
static const char *declare_refused(avd_session *g, const avp_declare *d, char *why, size_t n)
{
    const avd_config *cfg = g->srv->cfg;
    if (!g->srv->rtp)
        snprintf(why, n, "RTP ingest is off on this server (rtp.listen, --rtp-listen)");
    else if (g->role != AVP_ROLE_GATEWAY)
        snprintf(why, n, "declare from a session that joined as %s, not gateway",
                 avp_role_name(g->role));
    else if (d->room && strcmp(d->room, g->room->name) != 0)
        snprintf(why, n, "stream %u: room '%s' is not this gateway's room '%s' (one gateway "
                 "session per room)", d->ssrc, d->room, g->room->name);
    else if (find_stream(g, d->ssrc))
        snprintf(why, n, "stream %u is declared already", d->ssrc);
    else if (avd_room_find_avatar(g->room, d->avatar))
        snprintf(why, n, "avatar '%s' is already speaking in room '%s'", d->avatar, g->room->name);
    else if (g->room->navatars >= cfg->max_speakers_per_room)
        snprintf(why, n, "room '%s' has its %d speakers", g->room->name, cfg->max_speakers_per_room);
    else
        return NULL;
    return why;
}

/* The stream's avatar session: what become_speaker (session.c) makes of a
 * WebSocket session, without the socket. */
static int start_avatar(avd_session *g, avd_rtp_stream *st, const char *name, av_error *err)
{
    avd_session *vs = &st->vs;
    avd_room *r = g->room;
    vs->srv = g->srv;
    vs->role = AVP_ROLE_SPEAKER;
    vs->hello_done = 1;
    vs->gateway = g;
    vs->all_index = -1;
    snprintf(vs->id, sizeof vs->id, "ssrc %u", st->ssrc); /* what its errors say (session.c) */
    avd_room_join(r, vs);
    vs->avatar = avd_room_add_avatar(r, name, vs);
    if (!vs->avatar)
        return av_error_set(err, "out of memory");
    vs->key = avd_server_register(g->srv, vs);
    vs->speaker = avd_workers_add(g->srv->workers, vs->key, r->res, r->keywords, avd_now_us(),
                                  g->srv->cfg->look_ahead_ms / 1000.0, err);
    return vs->speaker ? 0 : -1;
}

static void stop_avatar(avd_rtp_stream *st)
{
    avd_session *vs = &st->vs;
    if (vs->speaker && vs->srv->workers)
        avd_workers_remove(vs->srv->workers, vs->speaker);
    vs->speaker = NULL;
    if (vs->key)
        avd_server_unregister(vs->srv, vs);
    if (vs->room) {
        avd_room *r = vs->room;
        avd_room_leave(r, vs);
        if (vs->avatar)
            avd_room_announce_left(r, vs->avatar);
        vs->avatar = NULL;
    }
}

static void free_stream(avd_rtp_stream *st)
{
    avd_rtp_ingest_remove(st->vs.srv->rtp, st);
    stop_avatar(st);
    avd_jitter_free(&st->jitter);
    free(st);
    atomic_fetch_sub(&avd_stats.rtp_streams, 1);
}

static void send_declared(avd_session *g, const avd_rtp_stream *st, const char *id)
{
    avp_msg m = {.type = AVP_MSG_DECLARED};
    m.declared = (avp_declared){.ssrc = st->ssrc, .avatar_id = st->vs.avatar->id,
                                .avatar = st->vs.avatar->name, .room = g->room->name, .id = id};
    avp_error e;
    char *text = avp_msg_dump(&m, &e);
    if (text)
        avd_session_send(g, text, strlen(text), 0, 0);
    free(text);
}

static void declare(avd_session *g, const avp_declare *d)
{
    char why[200];
    if (declare_refused(g, d, why, sizeof why)) {
        refuse(g, d->id, "%s", why);
        return;
    }
    avd_rtp_stream *st = calloc(1, sizeof *st);
    if (!st) {
        refuse(g, d->id, "stream %u: out of memory", d->ssrc);
        return;
    }
    st->ssrc = d->ssrc;
    st->payload_type = (uint8_t)d->payload_type;
    st->gateway = g;
    st->vs.srv = g->srv; /* free_stream needs it whatever fails next */
    avd_jitter_init(&st->jitter);
    atomic_fetch_add(&avd_stats.rtp_streams, 1);
    if (source_addr(d->source, &st->source, &st->source_len) != 0) {
        free_stream(st);
        refuse(g, d->id, "source '%s' is not an IP address and port", d->source);
        return;
    }
    av_error err = {0};
    if (start_avatar(g, st, d->avatar, &err) != 0 || avd_rtp_ingest_add(g->srv->rtp, st) != 0) {
        free_stream(st);
        refuse(g, d->id, "stream %u: %s", d->ssrc, err.msg[0] ? err.msg : "this (source, SSRC) "
               "is declared by another gateway");
        return;
    }
    st->gnext = g->streams;
    g->streams = st;
    send_declared(g, st, d->id);
    avd_room_announce_joined(g->room, st->vs.avatar, NULL);
    avd_info("session %s: stream %u from %s is avatar '%s' (%u) in room '%s'", g->id, d->ssrc,
             d->source, d->avatar, st->vs.avatar->id, g->room->name);
}

static void undeclare(avd_session *g, const avp_undeclare *u)
{
    for (avd_rtp_stream **pp = &g->streams; *pp; pp = &(*pp)->gnext)
        if ((*pp)->ssrc == u->ssrc) {
            avd_rtp_stream *st = *pp;
            *pp = st->gnext;
            free_stream(st);
            return;
        }
    refuse(g, u->id, "no stream %u is declared by this session", u->ssrc);
}

/* A style or gesture for a stream's avatar: as its own session's would be. */
static void request(avd_session *g, const avp_msg *m)
{
    uint32_t ssrc = m->type == AVP_MSG_STYLE ? m->style.ssrc : m->gesture.ssrc;
    const char *id = m->type == AVP_MSG_STYLE ? m->style.id : m->gesture.id;
    avd_rtp_stream *st = find_stream(g, ssrc);
    if (!st) {
        refuse(g, id, "no stream %u is declared by this session", ssrc);
        return;
    }
    st->vs.reply = (avp_error_reply){.id = id};
    if (m->type == AVP_MSG_STYLE)
        avd_inputs_style(&st->vs, &m->style);
    else
        avd_inputs_gesture(&st->vs, &m->gesture);
    st->vs.reply = (avp_error_reply){0};
}

void avd_gateway_message(avd_session *s, const avp_msg *m)
{
    if (m->type == AVP_MSG_DECLARE)
        declare(s, &m->declare);
    else if (m->type == AVP_MSG_UNDECLARE)
        undeclare(s, &m->undeclare);
    else if (m->type == AVP_MSG_STYLE || m->type == AVP_MSG_GESTURE)
        request(s, m);
}

void avd_gateway_closed(avd_session *s)
{
    while (s->streams) {
        avd_rtp_stream *st = s->streams;
        s->streams = st->gnext;
        free_stream(st);
    }
}

/* ==== Packets ==== */

static void end_spurt(avd_rtp_stream *st, uint64_t now)
{
    avd_session *vs = &st->vs;
    if (!st->in_spurt)
        return;
    st->in_spurt = 0;
    avd_workers_audio(vs->srv->workers, vs->speaker, NULL, 0, now, now, 0, st->last_seq, 1);
    if (vs->avatar->speaking)
        avd_room_announce_speaking(vs->room, vs->avatar, 0, now);
}

/* One packet (or a loss) out of the reorder window, in order. */
static void on_ordered(void *ud, const avd_jitter_out *o)
{
    avd_rtp_stream *st = ud;
    avd_session *vs = &st->vs;
    uint64_t now = avd_now_us(), mono = avd_mono_us();
    st->last_seq = o->seq;
    uint32_t duration_us = (uint32_t)((uint64_t)o->samples * 1000000u / AVD_RTP_OPUS_RATE);
    if (o->dtx) { /* DTX: silence, as an end-of-talk flag on the WebSocket path */
        end_spurt(st, now);
        return;
    }
    if (o->lost) {
        if (!st->in_spurt)
            return; /* nothing to conceal between talk spurts */
        uint64_t stamp = avd_rtp_clock_place(&st->clock, o->timestamp, now, 0);
        avd_workers_lost(vs->srv->workers, vs->speaker, o->payload, o->payload_len, stamp,
                         o->arrival_us, duration_us, o->seq);
        return;
    }
    uint64_t stamp = avd_rtp_clock_place(&st->clock, o->timestamp, now, !st->in_spurt);
    vs->avatar->last_audio_mono_us = mono;
    st->in_spurt = 1;
    if (!vs->avatar->speaking)
        avd_room_announce_speaking(vs->room, vs->avatar, 1, stamp);
    atomic_fetch_add(&avd_stats.audio_frames_in, 1);
    avd_workers_audio(vs->srv->workers, vs->speaker, o->payload, o->payload_len, stamp,
                      o->arrival_us, duration_us, o->seq, 0);
}

void avd_gateway_packet(avd_rtp_stream *st, const avd_rtp_packet *p, uint64_t now, uint64_t mono)
{
    (void)now;
    if (!avd_session_within_rate(&st->vs, (uint16_t)p->samples, mono)) {
        atomic_fetch_add(&avd_stats.rtp_rate_limited, 1);
        return;
    }
    st->last_packet_mono_us = mono;
    st->gateway->last_rx_us = mono; /* its streams' voices keep the gateway from idling out */
    uint64_t dup = st->jitter.duplicates, late = st->jitter.late, lost = st->jitter.lost,
             fec = st->jitter.fec;
    avd_jitter_push(&st->jitter, p, now, on_ordered, st);
    atomic_fetch_add(&avd_stats.rtp_duplicates, st->jitter.duplicates - dup);
    atomic_fetch_add(&avd_stats.rtp_late, st->jitter.late - late);
    atomic_fetch_add(&avd_stats.rtp_lost, st->jitter.lost - lost);
    atomic_fetch_add(&avd_stats.rtp_fec, st->jitter.fec - fec);
}

void avd_gateway_tick(avd_rtp_stream *st, uint64_t now, uint64_t mono)
{
    if (st->jitter.held) {
        uint64_t lost = st->jitter.lost, fec = st->jitter.fec;
        avd_jitter_expire(&st->jitter, now, HOLD_US, on_ordered, st);
        atomic_fetch_add(&avd_stats.rtp_lost, st->jitter.lost - lost);
        atomic_fetch_add(&avd_stats.rtp_fec, st->jitter.fec - fec);
    }
    if (st->in_spurt && mono - st->last_packet_mono_us > SILENCE_END_US)
        end_spurt(st, now);
}
