/* gateway: declared RTP streams as speaking avatars (see gateway.h). */
#include "gateway.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"
#include "rtp_ingest.h"
#include "rtp_jitter.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOLD_US 60000u          /* a hole's packets wait this long for it (3 packets) */
#define SILENCE_END_US 200000u  /* no packet this long: the talk spurt is over */

struct avd_rtp_stream {
    avd_rtp_source src;                 /* first: what the ingest keeps (rtp_ingest.h) */
    avd_rtp_stream *gnext;              /* the gateway's streams */
    avd_session *gateway;
    avd_session *vs;                    /* the avatar's session: no socket */
    avd_host *host;
    avd_jitter jitter;
    avd_rtp_clock clock;
    int in_spurt;                       /* packets since the last end of talk */
    uint64_t last_packet_mono_us;       /* avd_mono_us of the last packet taken */
    uint32_t last_seq;                  /* extended: the audio_seq of its events */
    uint64_t now_us, mono_us;           /* the clocks of the packet or tick being handled:
                                         * read once per batch (rtp_ingest.c) */
};

static void on_packet(avd_rtp_source *src, const avd_rtp_packet *p, uint64_t now, uint64_t mono);
static void on_tick(avd_rtp_source *src, uint64_t now, uint64_t mono);

/* ==== Declaring ==== */

__attribute__((format(printf, 3, 4)))
static void refuse(avd_session *g, const char *id, const char *fmt, ...)
{
    char msg[240];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    avd_session_answering(g, id);
    avd_session_error(g, AVP_ERR_BAD_STREAM, "%s", msg);
    avd_session_answering(g, NULL);
}

static avd_rtp_stream *find_stream(avd_session *g, uint32_t ssrc)
{
    for (avd_rtp_stream *st = *avd_session_streams(g); st; st = st->gnext)
        if (st->src.ssrc == ssrc)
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
static const char *declare_refused(avd_host *h, avd_session *g, const avp_declare *d, char *why,
                                   size_t n)
{
    avd_room *r = avd_session_room(g);
    if (!h->rtp)
        snprintf(why, n, "RTP ingest is off on this server (rtp.listen, --rtp-listen)");
    else if (avd_session_role(g) != AVP_ROLE_GATEWAY || !r)
        snprintf(why, n, "declare from a session that joined as %s, not gateway",
                 avp_role_name(avd_session_role(g)));
    else if (d->room && strcmp(d->room, avd_room_name(r)) != 0)
        snprintf(why, n, "stream %u: room '%s' is not this gateway's room '%s' (one gateway "
                 "session per room)", d->ssrc, d->room, avd_room_name(r));
    else if (find_stream(g, d->ssrc))
        snprintf(why, n, "stream %u is declared already", d->ssrc);
    else if (avd_room_find_avatar(r, d->avatar))
        snprintf(why, n, "avatar '%s' is already speaking in room '%s'", d->avatar, avd_room_name(r));
    else if (avd_room_navatars(r) >= h->cfg->max_speakers_per_room)
        snprintf(why, n, "room '%s' has its %d speakers", avd_room_name(r),
                 h->cfg->max_speakers_per_room);
    else
        return NULL;
    return why;
}

static void free_stream(avd_rtp_stream *st)
{
    avd_rtp_ingest_remove(st->host->rtp, &st->src);
    avd_session_close_stream(st->vs);
    avd_jitter_free(&st->jitter);
    free(st);
    atomic_fetch_sub(&avd_stats.rtp_streams, 1);
}

static void send_declared(avd_session *g, const avd_rtp_stream *st, const char *id)
{
    const avd_avatar *a = avd_session_avatar(st->vs);
    avp_msg m = {.type = AVP_MSG_DECLARED};
    m.declared = (avp_declared){.ssrc = st->src.ssrc, .avatar_id = a->id, .avatar = a->name,
                                .room = avd_room_name(avd_session_room(g)), .id = id};
    avp_error e;
    char *text = avp_msg_dump(&m, &e);
    if (text)
        avd_session_send(g, text, strlen(text), 0, 0);
    free(text);
}

static void declare(avd_host *h, avd_session *g, const avp_declare *d)
{
    char why[200];
    if (declare_refused(h, g, d, why, sizeof why)) {
        refuse(g, d->id, "%s", why);
        return;
    }
    avd_rtp_stream *st = calloc(1, sizeof *st);
    if (!st) {
        refuse(g, d->id, "stream %u: out of memory", d->ssrc);
        return;
    }
    st->src.ssrc = d->ssrc;
    st->src.payload_type = (uint8_t)d->payload_type;
    st->src.packet = on_packet;
    st->src.tick = on_tick;
    st->gateway = g;
    st->host = h; /* free_stream needs it whatever fails next */
    avd_jitter_init(&st->jitter);
    atomic_fetch_add(&avd_stats.rtp_streams, 1);
    if (source_addr(d->source, &st->src.source, &st->src.source_len) != 0) {
        free_stream(st);
        refuse(g, d->id, "source '%s' is not an IP address and port", d->source);
        return;
    }
    av_error err = {0};
    char id[24];
    snprintf(id, sizeof id, "ssrc %u", d->ssrc);
    st->vs = avd_session_open_stream(g, d->avatar, id, &err);
    if (!st->vs || avd_rtp_ingest_add(h->rtp, &st->src) != 0) {
        free_stream(st);
        refuse(g, d->id, "stream %u: %s", d->ssrc, err.msg[0] ? err.msg : "this (source, SSRC) "
               "is declared by another gateway");
        return;
    }
    avd_rtp_stream **streams = avd_session_streams(g);
    st->gnext = *streams;
    *streams = st;
    send_declared(g, st, d->id);
    avd_avatar *a = avd_session_avatar(st->vs);
    avd_room_announce_joined(avd_session_room(g), a, NULL);
    avd_info("session %s: stream %u from %s is avatar '%s' (%u) in room '%s'", avd_session_id(g),
             d->ssrc, d->source, d->avatar, a->id, avd_room_name(avd_session_room(g)));
}

static void undeclare(avd_session *g, const avp_undeclare *u)
{
    for (avd_rtp_stream **pp = avd_session_streams(g); *pp; pp = &(*pp)->gnext)
        if ((*pp)->src.ssrc == u->ssrc) {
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
    avd_session_input(st->vs, m);
}

void avd_gateway_message(avd_host *h, avd_session *s, const avp_msg *m)
{
    if (m->type == AVP_MSG_DECLARE)
        declare(h, s, &m->declare);
    else if (m->type == AVP_MSG_UNDECLARE)
        undeclare(s, &m->undeclare);
    else if (m->type == AVP_MSG_STYLE || m->type == AVP_MSG_GESTURE)
        request(s, m);
}

void avd_gateway_closed(avd_host *h, avd_session *s)
{
    (void)h;
    avd_rtp_stream **streams = avd_session_streams(s);
    while (*streams) {
        avd_rtp_stream *st = *streams;
        *streams = st->gnext;
        free_stream(st);
    }
}

/* ==== Packets ==== */

static void end_spurt(avd_rtp_stream *st, uint64_t now)
{
    if (!st->in_spurt)
        return;
    st->in_spurt = 0;
    avd_avatar *a = avd_session_avatar(st->vs);
    avd_workers_audio(st->host->workers, avd_session_speaker(st->vs), NULL, 0, now, now, 0,
                      st->last_seq, 1);
    if (a->speaking)
        avd_room_announce_speaking(avd_session_room(st->vs), a, 0, now);
}

/* One packet (or a loss) out of the reorder window, in order. */
static void on_ordered(void *ud, const avd_jitter_out *o)
{
    avd_rtp_stream *st = ud;
    avd_avatar *a = avd_session_avatar(st->vs);
    avd_speaker *sp = avd_session_speaker(st->vs);
    uint64_t now = st->now_us, mono = st->mono_us;
    st->last_seq = o->seq;
    if (o->dtx) { /* DTX: silence, as an end-of-talk flag on the WebSocket path */
        end_spurt(st, now);
        return;
    }
    uint32_t duration_us = (uint32_t)((uint64_t)o->samples * 1000000u / AVD_RTP_OPUS_RATE);
    if (o->lost) {
        if (!st->in_spurt)
            return; /* nothing to conceal between talk spurts */
        uint64_t stamp = avd_rtp_clock_place(&st->clock, o->timestamp, now, 0);
        avd_workers_lost(st->host->workers, sp, o->payload, o->payload_len, stamp,
                         o->arrival_us, duration_us, o->seq);
        return;
    }
    uint64_t stamp = avd_rtp_clock_place(&st->clock, o->timestamp, now, !st->in_spurt);
    a->last_audio_mono_us = mono;
    st->in_spurt = 1;
    if (!a->speaking)
        avd_room_announce_speaking(avd_session_room(st->vs), a, 1, stamp);
    atomic_fetch_add(&avd_stats.audio_frames_in, 1);
    avd_workers_audio(st->host->workers, sp, o->payload, o->payload_len, stamp,
                      o->arrival_us, duration_us, o->seq, 0);
}

/* The window's counters, to publish what one push or expiry added. */
typedef struct jitter_counts { uint64_t duplicates, late, lost, fec; } jitter_counts;

static jitter_counts counts_of(const avd_jitter *j)
{
    return (jitter_counts){j->duplicates, j->late, j->lost, j->fec};
}

static void publish_counts(const avd_jitter *j, jitter_counts before)
{
    jitter_counts now = counts_of(j);
    if (now.duplicates != before.duplicates)
        atomic_fetch_add(&avd_stats.rtp_duplicates, now.duplicates - before.duplicates);
    if (now.late != before.late)
        atomic_fetch_add(&avd_stats.rtp_late, now.late - before.late);
    if (now.lost != before.lost)
        atomic_fetch_add(&avd_stats.rtp_lost, now.lost - before.lost);
    if (now.fec != before.fec)
        atomic_fetch_add(&avd_stats.rtp_fec, now.fec - before.fec);
}

static void on_packet(avd_rtp_source *src, const avd_rtp_packet *p, uint64_t now, uint64_t mono)
{
    avd_rtp_stream *st = (avd_rtp_stream *)src;
    if (!avd_session_within_rate(st->vs, (uint16_t)p->samples, mono)) {
        atomic_fetch_add(&avd_stats.rtp_rate_limited, 1);
        return;
    }
    st->last_packet_mono_us = mono;
    avd_session_touch(st->gateway, mono); /* its streams' voices keep the gateway from idling out */
    st->now_us = now;
    st->mono_us = mono;
    jitter_counts before = counts_of(&st->jitter);
    avd_jitter_push(&st->jitter, p, now, on_ordered, st);
    publish_counts(&st->jitter, before);
}

/* Every 20 ms (rtp_ingest.c): holes held too long given up, a talk spurt
 * whose packets stopped ended. */
static void on_tick(avd_rtp_source *src, uint64_t now, uint64_t mono)
{
    avd_rtp_stream *st = (avd_rtp_stream *)src;
    if (st->jitter.held) {
        st->now_us = now;
        st->mono_us = mono;
        jitter_counts before = counts_of(&st->jitter);
        avd_jitter_expire(&st->jitter, now, HOLD_US, on_ordered, st);
        publish_counts(&st->jitter, before);
    }
    if (st->in_spurt && mono - st->last_packet_mono_us > SILENCE_END_US)
        end_spurt(st, now);
}
