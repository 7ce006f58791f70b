/* avatar loadtest: drive a running avatard with recorded voices.
 *
 *   avatar loadtest --url ws://HOST:PORT/ --speakers N --listeners M --duration S
 *                   [--ramp S] [--jitter MS] [--room R] [--rtp HOST:PORT] [--json] INPUT...
 *
 * Users load-test their world with recorded conversations, and we measure
 * our own capacity the same way. Every recording is Opus-encoded once before
 * the run (encoding costs several times decoding: hundreds of avatars must
 * replay packets, not encode live); N speaker sessions then replay those
 * packets at the real 20 ms cadence, each copy of a voice at its own offset,
 * while M listener sessions check what the daemon sends them: segments that
 * exist, start times increasing per avatar, no avatar silent for long, events
 * arriving before they start. Everything runs in one thread: libwebsockets
 * clients on a libuv loop (epoll: a thousand sessions cost no more per
 * wake-up than ten, where lws's own poll() loop scanned every socket each
 * time), paced by a 1 ms timer; the run is bounded (--duration, then a short
 * drain) and talks only to the URL given. With --rtp the speakers' voices go
 * as RTP to the daemon's rtp.listen address instead, declared by one gateway
 * session (loadtest_rtp.h; issue 20); the listeners check the same things.
 */
#include "cli.h"
#include "fd_limit.h"
#include "loadtest_rtp.h"
#include "socket_events.h"
#include "av_audio_file.h"
#include "av_config.h"
#include "av_opus.h"
#include "av_proto.h"
#include "av_proto_msg.h"
#include "av_rttm.h"

#include <dirent.h>
#include <getopt.h>
#include <jansson.h>
#include <libwebsockets.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <uv.h>

#define FRAME_S 0.02            /* packet cadence: 20 ms */
#define RING 1024               /* send times kept per speaker: 20 s of packets */
#define OUTQ_MAX 250            /* frames queued per session before we drop (5 s) */
#define SILENCE_BOUND_S 10.0    /* an avatar with no event for longer is a violation */
#define DRAIN_S 1.0             /* after --duration: still listening */
#define CLOSE_S 2.0             /* then: waiting for the closes */
#define TICK_MS 1               /* the pacing timer */
#define GOLDEN 0.6180339887498949

static const char *CMD = "loadtest";

/* ==== Inputs: recordings and the voices in them ==== */

typedef struct lt_recording {
    char *path;
    av_opus_stream s;
} lt_recording;

/* One replayable speaker: a recording, and when it talks (NULL: always). */
typedef struct lt_voice {
    int rec;
    unsigned char *mask;    /* per packet: 1 during this speaker's turns */
    char name[160];
} lt_voice;

typedef struct lt_inputs {
    lt_recording *rec;
    int nrec;
    lt_voice *voice;
    int nvoice;
} lt_inputs;

static int encode_recording(lt_inputs *in, const char *path, int *index)
{
    for (int i = 0; i < in->nrec; i++)
        if (strcmp(in->rec[i].path, path) == 0) {
            *index = i;
            return 0;
        }
    float *pcm = NULL;
    size_t n;
    int rate;
    av_error err;
    av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
    av_opus_stream s;
    if (av_audio_read_all(path, o.rate, &pcm, &n, &rate, &err) != 0 ||
        av_opus_encode(pcm, n, &o, &s, &err) != 0) {
        free(pcm);
        fprintf(stderr, "avatar %s: %s\n", CMD, err.msg);
        return -1;
    }
    free(pcm);
    if (s.npackets == 0) {
        av_opus_stream_free(&s);
        fprintf(stderr, "avatar %s: %s: no audio\n", CMD, path);
        return -1;
    }
    lt_recording *r = realloc(in->rec, (size_t)(in->nrec + 1) * sizeof *r);
    if (!r)
        return -1;
    in->rec = r;
    r[in->nrec] = (lt_recording){strdup(path), s};
    *index = in->nrec++;
    return 0;
}

static lt_voice *add_voice(lt_inputs *in, int rec, const char *name)
{
    lt_voice *v = realloc(in->voice, (size_t)(in->nvoice + 1) * sizeof *v);
    if (!v)
        return NULL;
    in->voice = v;
    v += in->nvoice++;
    memset(v, 0, sizeof *v);
    v->rec = rec;
    snprintf(v->name, sizeof v->name, "%s", name);
    return v;
}

/* --voice FILE: one speaker, talking the whole recording, looped. */
static int add_single(lt_inputs *in, const char *path)
{
    int rec;
    if (encode_recording(in, path, &rec) != 0)
        return -1;
    char id[128];
    av_rttm_file_id(path, id, sizeof id);
    return add_voice(in, rec, id) ? 0 : -1;
}

/* --conversation FILE --rttm FILE: one speaker per RTTM speaker. */
static int add_conversation(lt_inputs *in, const char *wav, const char *rttm)
{
    char id[128];
    av_rttm_file_id(wav, id, sizeof id);
    av_rttm r;
    av_error err;
    if (av_rttm_read(rttm, id, &r, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", CMD, err.msg);
        return -1;
    }
    int rec;
    if (encode_recording(in, wav, &rec) != 0) {
        av_rttm_free(&r);
        return -1;
    }
    int np = in->rec[rec].s.npackets;
    for (int s = 0; s < r.nspeakers; s++) {
        unsigned char *mask = malloc((size_t)np);
        if (!mask || av_rttm_mask(&r, s, FRAME_S, np, mask) == 0) {
            free(mask); /* a speaker whose turns all lie past the recording's end */
            continue;
        }
        char name[160];
        snprintf(name, sizeof name, "%s/%s", id, r.speakers[s]);
        lt_voice *v = add_voice(in, rec, name);
        if (!v) {
            free(mask);
            av_rttm_free(&r);
            return -1;
        }
        v->mask = mask;
    }
    av_rttm_free(&r);
    return 0;
}

/* --voices DIR: every .wav in DIR (by name), each a looped speaker. */
static int name_cmp(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int add_directory(lt_inputs *in, const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, "avatar %s: --voices %s: cannot open the directory\n", CMD, dir);
        return -1;
    }
    char **names = NULL;
    int n = 0, rc = 0;
    for (struct dirent *e; (e = readdir(d));) {
        size_t len = strlen(e->d_name);
        if (len > 4 && strcasecmp(e->d_name + len - 4, ".wav") == 0) {
            char **a = realloc(names, (size_t)(n + 1) * sizeof *a);
            if (!a)
                break;
            names = a;
            names[n++] = strdup(e->d_name);
        }
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof *names, name_cmp);
    for (int i = 0; i < n; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        if (rc == 0 && add_single(in, path) != 0)
            rc = -1;
        free(names[i]);
    }
    free(names);
    if (rc == 0 && n == 0) {
        fprintf(stderr, "avatar %s: --voices %s: no .wav files\n", CMD, dir);
        rc = -1;
    }
    return rc;
}

static void inputs_free(lt_inputs *in)
{
    for (int i = 0; i < in->nrec; i++) {
        free(in->rec[i].path);
        av_opus_stream_free(&in->rec[i].s);
    }
    for (int i = 0; i < in->nvoice; i++)
        free(in->voice[i].mask);
    free(in->rec);
    free(in->voice);
}

/* ==== Avatars seen by a listener (and our speakers' ids) ==== */

/* Latency samples in ms, sorted for quantiles at the end. */
typedef struct lt_latencies {
    float *v;
    size_t n, cap;
} lt_latencies;

typedef struct lt_avatar {
    uint32_t id;
    int used, gone;
    int speaker;            /* in the speakers' map: the session index */
    int has_start, has_seq;
    uint64_t last_start;
    uint32_t last_seq;
    int has_relay_seq;
    uint32_t last_relay_seq; /* of the last relayed packet of this avatar */
    double last_event;      /* monotonic s: last event (or join) */
} lt_avatar;

typedef struct lt_avmap {
    lt_avatar *slot;
    int cap, n;
} lt_avmap;

static lt_avatar *avmap_find(const lt_avmap *m, uint32_t id)
{
    if (!m->cap)
        return NULL;
    for (uint32_t h = id * 2654435761u;; h++) {
        lt_avatar *a = &m->slot[h & (uint32_t)(m->cap - 1)];
        if (!a->used || a->id == id)
            return a->used ? a : NULL;
    }
}

/* The entry of id, created (zeroed) if new; NULL when out of memory. */
static lt_avatar *avmap_get(lt_avmap *m, uint32_t id)
{
    lt_avatar *a = avmap_find(m, id);
    if (a)
        return a;
    if (2 * (m->n + 1) > m->cap) {
        lt_avmap bigger = {calloc((size_t)(m->cap ? 2 * m->cap : 64), sizeof(lt_avatar)),
                           m->cap ? 2 * m->cap : 64, 0};
        if (!bigger.slot)
            return NULL;
        for (int i = 0; i < m->cap; i++)
            if (m->slot[i].used)
                *avmap_get(&bigger, m->slot[i].id) = m->slot[i];
        free(m->slot);
        *m = bigger;
    }
    for (uint32_t h = id * 2654435761u;; h++) {
        a = &m->slot[h & (uint32_t)(m->cap - 1)];
        if (!a->used) {
            memset(a, 0, sizeof *a);
            a->used = 1;
            a->id = id;
            m->n++;
            return a;
        }
    }
}

/* ==== Sessions ==== */

typedef struct lt_out {
    struct lt_out *next;
    int binary, audio;
    uint32_t seq;           /* of an audio frame: its send time is recorded */
    size_t len;
    unsigned char buf[];    /* LWS_PRE bytes, then the frame */
} lt_out;

enum { LT_IDLE, LT_CONNECTING, LT_OPEN, LT_WELCOMED, LT_CLOSED };

typedef struct lt_run lt_run;

typedef struct lt_conn {
    lt_run *run;
    struct lws *wsi;
    int is_speaker, index, state, closing;
    double connect_at;      /* s after the start */
    unsigned char *rx;
    size_t rx_len, rx_cap;
    lt_out *head, *tail;
    int queued;
    /* speaker */
    const lt_voice *voice;
    long pos0, k;           /* packet k of the run plays packet (pos0 + k) mod n */
    double next_due;        /* s after the start */
    uint32_t seq;
    int talking;
    double *sent_at;        /* RING: monotonic send time of seq (sent_seq) */
    uint32_t *sent_seq;
    /* listener */
    uint32_t segments;
    int has_offset;
    double offset_us, best_rtt_us;
    double next_ping;
    lt_avmap avatars;
    /* a churning listener (--churn): joins, stays a while, leaves, again */
    int churn, churn_counted;
    double leave_at;
    /* --rtp (loadtest_rtp.h): the gateway session; a speaker declared by it */
    int is_gateway, declared;
} lt_conn;

struct lt_run {
    const char *host, *path, *room;
    int port;
    double duration, ramp, jitter_ms;
    uv_loop_t loop;
    uv_timer_t tick;
    struct lws_context *ctx;
    int ctx_live;           /* the in-loop half of destroying ctx is still to do */
    lt_conn *conn;
    int nconn, nspeakers, nlisteners, nchurn;  /* churners are the last nchurn */
    lt_avmap ours;          /* avatar id -> our speaker session */
    const lt_inputs *in;
    double t0;              /* monotonic start */
    int ended, stopping, aborting, tty, loop_live;
    double close_by, last_progress;
    unsigned rng;
    /* figures */
    long frames_sent, frames_dropped, events, relay_frames, late, errors, disconnects;
    long bad_segment, out_of_order, silent;
    long churn_connects, churn_disconnects;
    lt_latencies ev_lat;    /* audio packet sent -> event received */
    lt_latencies ev_steady; /* the same, once everyone has joined (after the ramp + SETTLE_S) */
    long late_steady;
    lt_latencies relay_lat; /* audio packet sent -> its relay received */
    long relay_lost;        /* relay frames missing between two a listener got */
    char first_error[300];
    /* connections the daemon refused, by its reason (PROTOCOL.md, Refused connections) */
    struct { char reason[64]; long n; } refused_by[8];
    int nrefused_kinds;
    long refused;
    /* --rtp: speakers send RTP, declared by the gateway session gw */
    int rtp;
    lt_rtp udp;
    lt_conn gw;
};

/* How long after the ramp the run counts as steady: the joins' burst of
 * handshakes and announcements is over by then. */
#define SETTLE_S 1.0

/* The steady part of a run: from SETTLE_S after the ramp until the avatars
 * stop talking at --duration. Both ends are bursts the run itself makes:
 * every avatar joins within the ramp, and every avatar stops at once at the
 * end, so that each listener is sent a `speaking` message per avatar in the
 * same moment (with 100 avatars and 1,000 listeners, 100,000 messages for
 * us to parse beside the events). */
static int is_steady(const lt_run *r, double now)
{
    double t = now - r->t0;
    return t >= r->ramp + SETTLE_S && t < r->duration;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* The clock the server stamps times on (PROTOCOL.md: µs); ours, in µs. */
static double real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static void note_error(lt_run *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void note_error(lt_run *r, const char *fmt, ...)
{
    r->errors++;
    if (r->first_error[0])
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->first_error, sizeof r->first_error, fmt, ap);
    va_end(ap);
}

static void note_refusal(lt_run *r, const char *reason)
{
    r->refused++;
    int i = 0;
    while (i < r->nrefused_kinds && strcmp(r->refused_by[i].reason, reason) != 0)
        i++;
    if (i == r->nrefused_kinds) {
        if (i == (int)(sizeof r->refused_by / sizeof r->refused_by[0]))
            i--; /* the last kind takes the rest */
        else
            r->nrefused_kinds++;
        snprintf(r->refused_by[i].reason, sizeof r->refused_by[i].reason, "%s", reason);
    }
    r->refused_by[i].n++;
}

/* Why the daemon refused a connection: its x-avatar-refusal header, else
 * the HTTP status, else lws's words (a socket closed without an answer). */
static void refusal_reason(struct lws *wsi, const char *lws_says, char *out, size_t cap)
{
    unsigned status = wsi ? lws_http_client_http_response(wsi) : 0;
    char name[40] = "";
    if (wsi && lws_hdr_custom_copy(wsi, name, sizeof name, "x-avatar-refusal:", 17) > 0)
        snprintf(out, cap, "%s (HTTP %u)", name, status);
    else if (status)
        snprintf(out, cap, "HTTP %u", status);
    else
        snprintf(out, cap, "%.40s", lws_says ? lws_says : "no answer");
}

static void queue(lt_conn *c, const void *data, size_t len, int binary, int audio, uint32_t seq)
{
    lt_out *o = malloc(sizeof *o + LWS_PRE + len);
    if (!o)
        return;
    *o = (lt_out){NULL, binary, audio, seq, len};
    memcpy(o->buf + LWS_PRE, data, len);
    if (c->tail)
        c->tail->next = o;
    else
        c->head = o;
    c->tail = o;
    c->queued++;
    if (c->wsi && c->state >= LT_OPEN)
        lws_callback_on_writable(c->wsi);
}

static void queue_msg(lt_conn *c, const avp_msg *m)
{
    avp_error e;
    char *text = avp_msg_dump(m, &e);
    if (!text) {
        note_error(c->run, "building a %s: %s", avp_msg_type_name(m->type), e.msg);
        return;
    }
    queue(c, text, strlen(text), 0, 0, 0);
    free(text);
}

#define RTP_SSRC_BASE 0x41560000u /* speaker i's stream: SSRC base + i */
#define RTP_PT 111

/* --rtp: packet `pos` as RTP, or (pos < 0) a DTX frame (a TOC byte alone),
 * which ends the talk spurt as the end-of-talk flag does. The timestamp
 * follows the packet number, so a silence between spurts keeps its length. */
static void queue_rtp(lt_conn *c, long pos)
{
    const av_opus_stream *s = &c->run->in->rec[c->voice->rec].s;
    uint32_t samples = (uint32_t)(s->frame_samples * (48000 / s->rate));
    uint8_t dtx = (uint8_t)(s->data[s->offset[0]] & 0xfc);
    const uint8_t *payload = pos >= 0 ? s->data + s->offset[pos] : &dtx;
    size_t n = pos >= 0 ? (size_t)s->len[pos] : 1;
    if (lt_rtp_queue(&c->run->udp, c, RTP_SSRC_BASE + (uint32_t)c->index, RTP_PT, c->seq,
                     c->seq * samples, !c->talking, payload, n) != 0)
        c->run->frames_dropped++;
    c->seq++;
}

static void rtp_sent(void *who, uint32_t seq, void *ud)
{
    lt_conn *c = who;
    (void)ud;
    c->sent_at[seq & (RING - 1)] = mono_s();
    c->sent_seq[seq & (RING - 1)] = seq & 0xffff; /* events carry the RTP sequence number */
    c->run->frames_sent++;
}

/* One audio frame: packet `pos` of the voice's recording, or (pos < 0) a
 * bare end-of-talk marker. */
static void queue_audio(lt_conn *c, long pos, int end_of_talk)
{
    if (c->run->rtp) {
        queue_rtp(c, pos);
        if (end_of_talk && pos >= 0)
            queue_rtp(c, -1);
        return;
    }
    const av_opus_stream *s = &c->run->in->rec[c->voice->rec].s;
    avp_audio a = {.flags = end_of_talk ? AVP_AUDIO_END_OF_TALK : 0, .seq = c->seq};
    if (pos >= 0) {
        a.duration = (uint16_t)(s->frame_samples * (48000 / s->rate));
        a.opus = s->data + s->offset[pos];
        a.opus_len = (size_t)s->len[pos];
    }
    uint8_t buf[AVP_AUDIO_HEADER + AVP_OPUS_MAX];
    avp_error e;
    size_t n = avp_audio_encode(&a, buf, sizeof buf, &e);
    if (!n) {
        note_error(c->run, "%s: packet %ld: %s", c->voice->name, pos, e.msg);
        return;
    }
    if (c->queued >= OUTQ_MAX) {
        c->run->frames_dropped++; /* the server stopped reading: do not pile up */
    } else {
        queue(c, buf, n, 1, 1, c->seq);
    }
    c->seq++;
}

static void conn_free(lt_conn *c)
{
    while (c->head) {
        lt_out *o = c->head;
        c->head = o->next;
        free(o);
    }
    free(c->rx);
    free(c->sent_at);
    free(c->sent_seq);
    free(c->avatars.slot);
}

/* ==== What the listeners check ==== */

static void record_latency(lt_latencies *l, double ms)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 4096;
        float *a = realloc(l->v, cap * sizeof *a);
        if (!a)
            return;
        l->v = a;
        l->cap = cap;
    }
    l->v[l->n++] = (float)ms;
}

/* Latency of an event: from when we sent the audio packet ending its
 * decision's input window (audio_seq) to now. Once per packet and listener,
 * and only while talking: in silence audio_seq stays the last packet heard,
 * and the time since it says nothing about the server. */
static void event_latency(lt_conn *c, lt_avatar *a, const avp_event *ev, double now)
{
    if (!(ev->flags & AVP_EVENT_HAS_AUDIO_SEQ))
        return;
    int fresh = !a->has_seq || a->last_seq != ev->audio_seq;
    a->has_seq = 1;
    a->last_seq = ev->audio_seq;
    lt_avatar *who = avmap_find(&c->run->ours, ev->avatar);
    if (!fresh || !(ev->flags & AVP_EVENT_SPEAKING) || !who)
        return;
    const lt_conn *sp = &c->run->conn[who->speaker];
    unsigned slot = ev->audio_seq & (RING - 1);
    if (sp->sent_seq[slot] != ev->audio_seq || sp->sent_at[slot] <= 0)
        return;
    double ms = (now - sp->sent_at[slot]) * 1000.0;
    record_latency(&c->run->ev_lat, ms);
    if (is_steady(c->run, now))
        record_latency(&c->run->ev_steady, ms);
}

static void on_event(lt_conn *c, const avp_event *ev, double now, double server_now)
{
    lt_run *r = c->run;
    r->events++;
    if (ev->segment >= c->segments)
        r->bad_segment++;
    lt_avatar *a = avmap_get(&c->avatars, ev->avatar);
    if (!a)
        return;
    if (a->has_start && ev->start_time <= a->last_start)
        r->out_of_order++;
    a->has_start = 1;
    a->last_start = ev->start_time;
    a->last_event = now;
    if (c->has_offset && server_now > (double)ev->start_time) {
        r->late++;
        r->late_steady += is_steady(r, now);
    }
    event_latency(c, a, ev, now);
}

/* A relayed voice packet: its latency from our sending it, and the packets
 * of that avatar missing since the last one this listener got (each
 * speaker numbers its packets one by one, silences included: none sent). */
static void on_relay(lt_conn *c, const uint8_t *buf, size_t len, double now)
{
    lt_run *r = c->run;
    avp_relay rl;
    avp_error e;
    if (avp_relay_decode(buf, len, &rl, &e) != 0) {
        note_error(r, "a relay frame: %s", e.msg);
        return;
    }
    r->relay_frames++;
    lt_avatar *a = avmap_get(&c->avatars, rl.avatar);
    if (a) {
        uint32_t gap = rl.seq - a->last_relay_seq - 1;
        if (a->has_relay_seq && gap < (1u << 20))
            r->relay_lost += gap;
        a->has_relay_seq = 1;
        a->last_relay_seq = rl.seq;
    }
    lt_avatar *who = avmap_find(&r->ours, rl.avatar);
    if (!who)
        return;
    const lt_conn *sp = &r->conn[who->speaker];
    unsigned slot = rl.seq & (RING - 1);
    if (sp->sent_seq[slot] == rl.seq && sp->sent_at[slot] > 0)
        record_latency(&r->relay_lat, (now - sp->sent_at[slot]) * 1000.0);
}

static void check_silence(lt_conn *c, double now)
{
    for (int i = 0; i < c->avatars.cap; i++) {
        lt_avatar *a = &c->avatars.slot[i];
        if (a->used && !a->gone && now - a->last_event > SILENCE_BOUND_S) {
            c->run->silent++;
            a->last_event = now; /* once per bound */
        }
    }
}

static void avatar_present(lt_conn *c, uint32_t id, double now)
{
    lt_avatar *a = avmap_get(&c->avatars, id);
    if (a) {
        a->gone = 0;
        a->last_event = now;
    }
}

/* ==== Messages from the server ==== */

static void on_welcome(lt_conn *c, const avp_welcome *w, double now)
{
    lt_run *r = c->run;
    c->state = LT_WELCOMED;
    if (c->is_speaker) {
        lt_avatar *a = w->has_avatar_id ? avmap_get(&r->ours, w->avatar_id) : NULL;
        if (a)
            a->speaker = c->index;
        /* on the common timeline, so copies of one conversation stay in step */
        c->k = (long)ceil((now - r->t0) / FRAME_S);
        c->next_due = c->k * FRAME_S;
        return;
    }
    c->segments = w->library.segments;
    c->offset_us = (double)w->server_time - real_us();
    c->has_offset = 1;
    c->best_rtt_us = INFINITY;
    for (size_t i = 0; i < w->navatars; i++)
        avatar_present(c, w->avatars[i].id, now);
}

/* --rtp: the gateway declared speaker ssrc - RTP_SSRC_BASE; it talks from now on. */
static void on_declared(lt_run *r, const avp_declared *d, double now)
{
    uint32_t i = d->ssrc - RTP_SSRC_BASE;
    if (i >= (uint32_t)r->nconn || !r->conn[i].is_speaker)
        return;
    lt_conn *c = &r->conn[i];
    lt_avatar *a = avmap_get(&r->ours, d->avatar_id);
    if (a)
        a->speaker = c->index;
    c->state = LT_WELCOMED;
    c->k = (long)ceil((now - r->t0) / FRAME_S);
    c->next_due = c->k * FRAME_S;
}

static void declare_speaker(lt_run *r, lt_conn *c)
{
    char name[96], id[32];
    snprintf(name, sizeof name, "lt%d-%d", (int)getpid(), c->index);
    snprintf(id, sizeof id, "s%d", c->index);
    avp_msg m = {.type = AVP_MSG_DECLARE};
    m.declare = (avp_declare){.ssrc = RTP_SSRC_BASE + (uint32_t)c->index, .avatar = name,
                              .payload_type = RTP_PT, .source = r->udp.source, .id = id};
    queue_msg(&r->gw, &m);
    c->declared = 1;
}

static void on_message(lt_conn *c, const avp_msg *m, double now)
{
    lt_run *r = c->run;
    switch (m->type) {
    case AVP_MSG_DECLARED:
        on_declared(r, &m->declared, now);
        break;
    case AVP_MSG_WELCOME:
        on_welcome(c, &m->welcome, now);
        break;
    case AVP_MSG_JOINED:
        avatar_present(c, m->joined.avatar.id, now);
        break;
    case AVP_MSG_LEFT: {
        lt_avatar *a = avmap_find(&c->avatars, m->left.avatar);
        if (a)
            a->gone = 1;
        break;
    }
    case AVP_MSG_PONG: {
        double c1 = real_us(), rtt = c1 - m->pong.client_time;
        if (rtt >= 0 && rtt < c->best_rtt_us) {
            c->best_rtt_us = rtt;
            c->offset_us = (double)m->pong.server_time - (m->pong.client_time + c1) / 2;
        }
        break;
    }
    case AVP_MSG_ERROR:
        note_error(r, "%s %d: server error %s: %s",
                   c->is_gateway ? "gateway" : c->is_speaker ? "speaker" : "listener",
                   c->index, m->error.name, m->error.message);
        break;
    default:
        break;
    }
}

/* A text frame: one message or, since we say hello.batch, several. */
static void on_text(lt_conn *c, const char *text, size_t len, double now)
{
    avp_msg *m;
    size_t n;
    avp_error e;
    if (avp_msgs_parse(text, len, AVP_TO_CLIENT, &m, &n, &e) != 0) {
        note_error(c->run, "a server message: %s", e.msg);
        return;
    }
    for (size_t i = 0; i < n; i++)
        on_message(c, &m[i], now);
    avp_msgs_free(m, n);
}

static void on_binary(lt_conn *c, const uint8_t *buf, size_t len, double now)
{
    static avp_event ev[AVP_EVENTS_MAX];
    lt_run *r = c->run;
    avp_error e;
    if (c->is_gateway)
        return; /* it gets the room's events too; the listeners check them */
    int type = avp_frame_type(buf, len, AVP_TO_CLIENT, &e);
    if (type == AVP_FRAME_EVENTS) {
        size_t n;
        if (avp_events_decode(buf, len, ev, AVP_EVENTS_MAX, &n, &e) != 0) {
            note_error(r, "an events frame: %s", e.msg);
            return;
        }
        double server_now = real_us() + c->offset_us;
        for (size_t i = 0; i < n; i++)
            on_event(c, &ev[i], now, server_now);
    } else if (type == AVP_FRAME_RELAY) {
        on_relay(c, buf, len, now);
    } else if (type < 0) {
        note_error(r, "a binary frame: %s", e.msg);
    }
}

/* ==== The WebSocket client ==== */

static int write_one(lt_conn *c, struct lws *wsi)
{
    lt_out *o = c->head;
    if (!o)
        return 0;
    if (lws_write(wsi, o->buf + LWS_PRE, o->len, o->binary ? LWS_WRITE_BINARY : LWS_WRITE_TEXT) <
        (int)o->len)
        return -1;
    if (o->audio) {
        c->sent_at[o->seq & (RING - 1)] = mono_s();
        c->sent_seq[o->seq & (RING - 1)] = o->seq;
        c->run->frames_sent++;
    }
    c->head = o->next;
    if (!c->head)
        c->tail = NULL;
    c->queued--;
    free(o);
    if (c->head)
        lws_callback_on_writable(wsi);
    return 0;
}

static void on_closed(lt_conn *c, const char *why)
{
    if (c->state == LT_CLOSED)
        return;
    if (!c->closing && !c->run->stopping) {
        c->run->disconnects++;
        if (why)
            note_error(c->run, "%s %d: %s", c->is_speaker ? "speaker" : "listener", c->index, why);
    }
    c->state = LT_CLOSED;
    c->wsi = NULL;
}

static int lt_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                       size_t len)
{
    /* before the protocol is bound (a refused upgrade) lws passes no user
     * pointer: the connection is found through the wsi's opaque pointer */
    lt_conn *c = user ? user : (wsi ? lws_get_opaque_user_data(wsi) : NULL);
    switch (reason) {
    case LWS_CALLBACK_CLIENT_ESTABLISHED:
        c->state = LT_OPEN;
        if (c->head)
            lws_callback_on_writable(wsi);
        break;
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        if (c && c->state != LT_CLOSED) {
            char why[64];
            refusal_reason(wsi, in, why, sizeof why);
            note_refusal(c->run, why);
            note_error(c->run, "%s %d: refused: %s (%s)", c->is_speaker ? "speaker" : "listener",
                       c->index, why, in ? (const char *)in : "no reason given");
            c->state = LT_CLOSED;
            c->wsi = NULL;
        }
        break;
    case LWS_CALLBACK_WSI_DESTROY:
        avd_sockev_disown(wsi);
        /* lws frees the wsi now, whatever happened before: never touch it again */
        if (c && c->wsi == wsi) {
            if (c->state == LT_CONNECTING) { /* closed with no answer lws could report */
                note_refusal(c->run, "closed before the handshake");
                note_error(c->run, "%s %d: refused: the socket closed before the handshake",
                           c->is_speaker ? "speaker" : "listener", c->index);
            }
            c->wsi = NULL;
            c->state = LT_CLOSED;
        }
        break;
    case LWS_CALLBACK_CLIENT_RECEIVE:
        if (lws_is_first_fragment(wsi))
            c->rx_len = 0;
        if (c->rx_len + len + 1 > c->rx_cap) {
            size_t cap = (c->rx_len + len + 1) * 2;
            unsigned char *p = realloc(c->rx, cap);
            if (!p)
                return -1;
            c->rx = p;
            c->rx_cap = cap;
        }
        memcpy(c->rx + c->rx_len, in, len);
        c->rx_len += len;
        if (lws_is_final_fragment(wsi) && !lws_remaining_packet_payload(wsi)) {
            if (lws_frame_is_binary(wsi))
                on_binary(c, c->rx, c->rx_len, mono_s());
            else
                on_text(c, (const char *)c->rx, c->rx_len, mono_s());
        }
        break;
    case LWS_CALLBACK_WS_PEER_INITIATED_CLOSE:
        if (len >= 2 && !c->closing && !c->run->stopping) {
            const unsigned char *p = in;
            char why[160];
            snprintf(why, sizeof why, "closed by the server: %d %.*s", p[0] << 8 | p[1],
                     (int)(len - 2 > 100 ? 100 : len - 2), (const char *)p + 2);
            on_closed(c, why);
        }
        break;
    case LWS_CALLBACK_CLIENT_WRITEABLE:
        if (c->closing) {
            lws_close_reason(wsi, LWS_CLOSE_STATUS_NORMAL, (unsigned char *)"done", 4);
            return -1;
        }
        return write_one(c, wsi);
    case LWS_CALLBACK_CLIENT_CLOSED:
        on_closed(c, "the connection closed");
        break;
    default:
        break;
    }
    return 0;
}

static const struct lws_protocols lt_protocols[] = {
    {AVP_SUBPROTOCOL, lt_callback, 0, 1 << 16, 0, NULL, 0}, {NULL, NULL, 0, 0, 0, NULL, 0}};


static void conn_start(lt_run *r, lt_conn *c)
{
    struct lws_client_connect_info ci;
    memset(&ci, 0, sizeof ci);
    ci.context = r->ctx;
    ci.address = r->host;
    ci.port = r->port;
    ci.path = r->path;
    ci.host = r->host;
    ci.origin = r->host;
    ci.protocol = AVP_SUBPROTOCOL;
    ci.local_protocol_name = AVP_SUBPROTOCOL;
    ci.userdata = c;
    ci.opaque_user_data = c;
    ci.pwsi = &c->wsi;
    c->state = LT_CONNECTING;
    char name[96];
    snprintf(name, sizeof name, "lt%d-%d", (int)getpid(), c->index);
    avp_msg m = {.type = AVP_MSG_HELLO};
    m.hello = (avp_hello){.room = r->room,
                          .role = c->is_gateway ? AVP_ROLE_GATEWAY
                                  : c->is_speaker ? AVP_ROLE_SPEAKER : AVP_ROLE_LISTENER,
                          .avatar = c->is_speaker ? name : NULL,
                          .client = "avatar-loadtest/" AV_VERSION,
                          .batch = 1}; /* as the web client: waiting messages in one frame */
    queue_msg(c, &m);
    struct lws *wsi = lws_client_connect_via_info(&ci);
    if (wsi) /* its socket's later event changes go through the seam (socket_events.h) */
        avd_sockev_own(wsi);
    else if (c->state != LT_CLOSED) {
        note_error(r, "%s %d: cannot connect to %s:%d", c->is_speaker ? "speaker" : "listener",
                   c->index, r->host, r->port);
        c->state = LT_CLOSED;
    }
}

/* ==== Listener churn ==== */

/* Each churning listener is welcomed, stays 1-10 s, closes, and a new one
 * takes its slot right away, until the end of the run; while in, it checks
 * what it receives like any listener. A slot is reused only after our own
 * close completed (lws calls no more for it); one the server closed stays
 * closed, counted as a disconnect. */
static void churn_reset(lt_conn *c, double t)
{
    lt_run *r = c->run;
    int index = c->index;
    conn_free(c);
    memset(c, 0, sizeof *c);
    c->run = r;
    c->index = index;
    c->churn = 1;
    c->connect_at = t + 0.05;
}

static void churn_tick(lt_run *r, double t)
{
    for (int i = r->nconn - r->nchurn; i < r->nconn; i++) {
        lt_conn *c = &r->conn[i];
        if (c->state == LT_WELCOMED && !c->churn_counted) {
            c->churn_counted = 1;
            r->churn_connects++;
            c->leave_at = t + 1 + 9 * (rand_r(&r->rng) / (double)RAND_MAX);
        }
        if (r->stopping)
            continue;
        if (c->state == LT_WELCOMED && !c->closing && t >= c->leave_at) {
            c->closing = 1;
            lws_callback_on_writable(c->wsi);
        } else if (c->state == LT_CLOSED && c->closing) {
            r->churn_disconnects++;
            churn_reset(c, t);
        }
    }
}

/* ==== The run ==== */

/* Queues the speaker's packets due by `t` (s after the start). */
static void speak(lt_run *r, lt_conn *c, double t)
{
    const av_opus_stream *s = &r->in->rec[c->voice->rec].s;
    const unsigned char *mask = c->voice->mask;
    long n = s->npackets;
    while (c->next_due <= t) {
        long pos = (c->pos0 + c->k) % n;
        if (!mask || mask[pos]) {
            int last = mask && !mask[(pos + 1) % n];
            queue_audio(c, pos, last);
            c->talking = !last;
        }
        c->k++;
        double jitter = r->jitter_ms > 0 ? r->jitter_ms * 1e-3 * (rand_r(&r->rng) / (double)RAND_MAX) : 0;
        c->next_due = c->k * FRAME_S + jitter;
    }
}

static void progress(const lt_run *r, double t)
{
    int sp = 0, li = 0;
    for (int i = 0; i < r->nconn; i++)
        if (r->conn[i].state == LT_WELCOMED)
            *(r->conn[i].is_speaker ? &sp : &li) += 1;
    fprintf(stderr, "\r\033[Kloadtest %.1f/%.0f s  speakers %d/%d  listeners %d/%d  frames %ld  "
            "events %ld  late %ld  errors %ld", t, r->duration, sp, r->nspeakers, li, r->nlisteners,
            r->frames_sent, r->events, r->late, r->errors);
    fflush(stderr);
}

/* Once a second: listeners ping (clock offset) and check for silent avatars. */
static void every_second(lt_run *r, double now)
{
    for (int i = 0; i < r->nconn; i++) {
        lt_conn *c = &r->conn[i];
        if (c->is_speaker || c->state != LT_WELCOMED || now < c->next_ping)
            continue;
        /* about once a second, each listener on its own phase: listeners
         * that joined together must not ping (and be answered) together */
        c->next_ping = now + 0.5 + rand_r(&r->rng) / (double)RAND_MAX;
        avp_msg m = {.type = AVP_MSG_PING, .ping.client_time = floor(real_us())};
        queue_msg(c, &m);
        if (!r->stopping)
            check_silence(c, now);
    }
}

static void close_one(lt_conn *c)
{
    c->closing = 1;
    if (c->wsi && c->state >= LT_OPEN)
        lws_callback_on_writable(c->wsi);
    else if (c->wsi)
        lws_set_timeout(c->wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
}

static void close_all(lt_run *r)
{
    if (r->rtp)
        close_one(&r->gw);
    for (int i = 0; i < r->nconn; i++) {
        lt_conn *c = &r->conn[i];
        if (r->rtp && c->is_speaker) { /* no socket of its own */
            c->state = LT_CLOSED;
            continue;
        }
        c->closing = 1;
        if (c->wsi && c->state >= LT_OPEN)
            lws_callback_on_writable(c->wsi);
        else if (c->wsi)
            lws_set_timeout(c->wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
    }
}

static int all_closed(const lt_run *r)
{
    if (r->rtp && r->gw.state != LT_CLOSED && r->gw.state != LT_IDLE)
        return 0;
    for (int i = 0; i < r->nconn; i++)
        if (r->conn[i].state != LT_CLOSED && r->conn[i].state != LT_IDLE)
            return 0;
    return 1;
}

/* --rtp: the gateway connects first and pings now and then (it sends
 * nothing else once it has declared: the idle timeout must not close it). */
static void rtp_gateway_step(lt_run *r, double now, double t)
{
    lt_conn *g = &r->gw;
    if (g->state == LT_IDLE && t < r->duration)
        conn_start(r, g);
    if (g->state == LT_WELCOMED && now >= g->next_ping && !r->stopping) {
        g->next_ping = now + 1;
        avp_msg m = {.type = AVP_MSG_PING, .ping.client_time = floor(real_us())};
        queue_msg(g, &m);
    }
}

/* One pacing step: connect who is due, queue due packets, end the run.
 * Returns 1 once the run is over. */
static int run_step(lt_run *r)
{
    double now = mono_s(), t = now - r->t0;
    if (r->rtp)
        rtp_gateway_step(r, now, t);
    for (int i = 0; i < r->nconn; i++) {
        lt_conn *c = &r->conn[i];
        if (r->rtp && c->is_speaker) {
            if (!c->declared && r->gw.state == LT_WELCOMED && t >= c->connect_at)
                declare_speaker(r, c);
            else if (c->state == LT_WELCOMED && !r->ended)
                speak(r, c, t < r->duration ? t : r->duration);
        } else if (c->state == LT_IDLE && t >= c->connect_at && t < r->duration)
            conn_start(r, c);
        else if (c->is_speaker && c->state == LT_WELCOMED && !r->ended)
            speak(r, c, t < r->duration ? t : r->duration);
    }
    if (!r->ended && t >= r->duration) {
        r->ended = 1; /* the avatars stop talking, we listen a little longer */
        for (int i = 0; i < r->nconn; i++)
            if (r->conn[i].is_speaker && r->conn[i].state == LT_WELCOMED && r->conn[i].talking)
                queue_audio(&r->conn[i], -1, 1);
    }
    if (r->rtp)
        lt_rtp_flush(&r->udp, rtp_sent, r); /* this tick's packets, in sendmmsg batches */
    if (r->ended && !r->stopping && t >= r->duration + DRAIN_S) {
        r->stopping = 1;
        close_all(r);
        r->close_by = t + CLOSE_S;
    }
    if (r->stopping && (all_closed(r) || t >= r->close_by))
        return 1;
    every_second(r, now);
    churn_tick(r, t);
    if (r->tty && t - r->last_progress >= 0.5) {
        progress(r, t < r->duration ? t : r->duration);
        r->last_progress = t;
    }
    return 0;
}

static void on_tick_closed(uv_handle_t *h) { (void)h; }

/* The first of the two destroys a foreign-loop lws context needs: inside
 * the loop (the second follows uv_run). */
static void run_finish_in_loop(lt_run *r)
{
    uv_timer_stop(&r->tick);
    uv_close((uv_handle_t *)&r->tick, on_tick_closed);
    avd_sockev_stop();
    if (r->ctx_live) {
        r->ctx_live = 0;
        lws_context_destroy(r->ctx);
    }
}

static void on_tick(uv_timer_t *t)
{
    lt_run *r = t->data;
    if (r->aborting || run_step(r))
        run_finish_in_loop(r);
}

static void run_loop(lt_run *r)
{
    r->tty = isatty(STDERR_FILENO);
    r->last_progress = -1;
    r->close_by = INFINITY;
    r->t0 = mono_s();
    uv_timer_start(&r->tick, on_tick, 0, TICK_MS);
    uv_run(&r->loop, UV_RUN_DEFAULT);
    if (r->tty) {
        progress(r, r->duration);
        fputc('\n', stderr);
    }
}

static int run_setup(lt_run *r, int nspeakers, int nlisteners)
{
    r->nspeakers = nspeakers;
    r->nlisteners = nlisteners;
    r->nconn = nspeakers + nlisteners + r->nchurn;
    r->conn = calloc((size_t)r->nconn, sizeof *r->conn);
    if (!r->conn)
        return -1;
    int nv = r->in->nvoice;
    for (int i = 0; i < r->nconn; i++) {
        lt_conn *c = &r->conn[i];
        c->run = r;
        c->index = i;
        if (i < nlisteners)
            continue; /* listeners connect first, at 0 */
        if (i >= nlisteners + nspeakers) { /* churners join over the first second */
            c->churn = 1;
            c->connect_at = (double)(i - nlisteners - nspeakers) / r->nchurn;
            continue;
        }
        int s = i - nlisteners, copy = s / nv;
        c->is_speaker = 1;
        c->voice = &r->in->voice[s % nv];
        long n = r->in->rec[c->voice->rec].s.npackets;
        double frac = copy * GOLDEN - floor(copy * GOLDEN);
        c->pos0 = copy ? (long)(frac * n) % n : 0;
        c->connect_at = nspeakers > 1 ? r->ramp * s / (nspeakers - 1) : 0;
        c->seq = (uint32_t)rand_r(&r->rng);
        if (r->rtp) {
            c->seq &= 0xffff; /* RTP: 16 bits on the wire, and events say those */
            c->state = LT_CONNECTING; /* until the gateway's declare is answered */
        }
        c->sent_at = calloc(RING, sizeof *c->sent_at);
        c->sent_seq = calloc(RING, sizeof *c->sent_seq);
        if (!c->sent_at || !c->sent_seq)
            return -1;
    }
    r->gw = (lt_conn){.run = r, .index = -1, .is_gateway = 1};
    /* each session holds a socket; no fd_limit_per_thread (see fd_limit.h) */
    avd_fd_limit_raise((unsigned long)r->nconn + 64);
    if (uv_loop_init(&r->loop) != 0)
        return -1;
    r->loop_live = 1;
    avd_sockev_start(&r->loop); /* our POLLOUT requests too: one per packet */
    uv_timer_init(&r->loop, &r->tick);
    r->tick.data = r;
    void *loops[1] = {&r->loop};
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.port = CONTEXT_PORT_NO_LISTEN;
    info.protocols = lt_protocols;
    info.options = LWS_SERVER_OPTION_LIBUV;
    info.foreign_loops = loops;
    lws_set_log_level(0, NULL);
    r->ctx = lws_create_context(&info);
    r->ctx_live = r->ctx != NULL;
    return r->ctx ? 0 : -1;
}

static void run_free(lt_run *r)
{
    if (r->loop_live) {
        if (!uv_is_closing((uv_handle_t *)&r->tick)) { /* the run never started */
            r->aborting = 1;
            uv_timer_start(&r->tick, on_tick, 0, 0);
            uv_run(&r->loop, UV_RUN_DEFAULT);
        }
        if (r->ctx)
            lws_context_destroy(r->ctx); /* the second destroy, after the loop */
        uv_run(&r->loop, UV_RUN_DEFAULT);
        if (uv_loop_close(&r->loop) != 0)
            fprintf(stderr, "avatar %s: the event loop closed with handles open\n", CMD);
    }
    for (int i = 0; i < r->nconn; i++)
        conn_free(&r->conn[i]);
    conn_free(&r->gw);
    lt_rtp_close(&r->udp);
    free(r->conn);
    free(r->ours.slot);
    free(r->ev_lat.v);
    free(r->ev_steady.v);
    free(r->relay_lat.v);
}

/* ==== Summary ==== */

static int by_value(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Nearest-rank quantile of the sorted latencies. */
static double quantile(const lt_latencies *l, double q)
{
    size_t i = (size_t)ceil(q * (double)l->n);
    return l->v[i ? i - 1 : 0];
}

static json_t *latency_json(lt_latencies *l)
{
    if (!l->n) /* (and qsort(NULL, 0) would be undefined) */
        return json_pack("{s:n, s:n, s:n, s:i}", "p50", "p99", "max", "samples", 0);
    qsort(l->v, l->n, sizeof *l->v, by_value);
    return json_pack("{s:f, s:f, s:f, s:I}", "p50", quantile(l, 0.5), "p99", quantile(l, 0.99),
                     "max", (double)l->v[l->n - 1], "samples", (json_int_t)l->n);
}

static void latency_line(const char *what, lt_latencies *l)
{
    if (!l->n) {
        printf("  %-19s no samples\n", what);
        return;
    }
    qsort(l->v, l->n, sizeof *l->v, by_value);
    printf("  %-19s p50 %.1f ms, p99 %.1f ms, max %.1f ms (%zu samples)\n", what,
           quantile(l, 0.5), quantile(l, 0.99), (double)l->v[l->n - 1], l->n);
}

static void print_summary(lt_run *r, double seconds, int as_json)
{
    long violations = r->bad_segment + r->out_of_order + r->silent;
    if (as_json) {
        json_t *lat = latency_json(&r->ev_lat);
        json_t *o = json_pack(
            "{s:i, s:i, s:f, s:I, s:I, s:o, s:I, s:I, s:I, s:I, s:I, s:{s:I, s:I, s:I}, s:s?}",
            "speakers", r->nspeakers, "listeners", r->nlisteners, "seconds", seconds,
            "audio_frames_sent", (json_int_t)r->frames_sent, "events_received",
            (json_int_t)r->events, "event_latency_ms", lat, "late_events", (json_int_t)r->late,
            "errors", (json_int_t)r->errors, "disconnects", (json_int_t)r->disconnects,
            "frames_dropped", (json_int_t)r->frames_dropped, "relay_frames_received",
            (json_int_t)r->relay_frames, "violations", "bad_segment", (json_int_t)r->bad_segment,
            "out_of_order", (json_int_t)r->out_of_order, "silent", (json_int_t)r->silent,
            "first_error", r->first_error[0] ? r->first_error : NULL);
        json_object_set_new(o, "steady_event_latency_ms", latency_json(&r->ev_steady));
        json_object_set_new(o, "steady_late_events", json_integer(r->late_steady));
        json_object_set_new(o, "relay_latency_ms", latency_json(&r->relay_lat));
        json_object_set_new(o, "relay_lost", json_integer(r->relay_lost));
        json_object_set_new(o, "churn_listeners", json_integer(r->nchurn));
        json_object_set_new(o, "churn_connects", json_integer(r->churn_connects));
        json_object_set_new(o, "churn_disconnects", json_integer(r->churn_disconnects));
        json_object_set_new(o, "refused", json_integer(r->refused));
        json_t *why = json_object();
        for (int i = 0; i < r->nrefused_kinds; i++)
            json_object_set_new(why, r->refused_by[i].reason, json_integer(r->refused_by[i].n));
        json_object_set_new(o, "refused_by", why);
        json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
        putchar('\n');
        json_decref(o);
        return;
    }
    printf("loadtest: %d speakers, %d listeners, %.1f s\n", r->nspeakers, r->nlisteners, seconds);
    printf("  audio frames sent   %ld (%ld dropped: server not reading)\n", r->frames_sent,
           r->frames_dropped);
    printf("  events received     %ld\n", r->events);
    latency_line("event latency", &r->ev_lat);
    latency_line("  steady part", &r->ev_steady);
    printf("  late events         %ld (%ld in the steady part)\n", r->late, r->late_steady);
    printf("  relayed frames      %ld (%ld lost)\n", r->relay_frames, r->relay_lost);
    if (r->relay_frames)
        latency_line("relay latency", &r->relay_lat);
    printf("  violations          %ld (bad segment %ld, out of order %ld, silent > %.0f s %ld)\n",
           violations, r->bad_segment, r->out_of_order, SILENCE_BOUND_S, r->silent);
    printf("  errors              %ld%s%s\n", r->errors, r->first_error[0] ? ", first: " : "",
           r->first_error);
    printf("  disconnects         %ld\n", r->disconnects);
    printf("  refused             %ld", r->refused);
    for (int i = 0; i < r->nrefused_kinds; i++)
        printf("%s%s %ld", i ? ", " : " (", r->refused_by[i].reason, r->refused_by[i].n);
    printf("%s\n", r->nrefused_kinds ? ")" : "");
    if (r->nchurn)
        printf("  churn               %d listeners: %ld joins, %ld leaves\n", r->nchurn,
               r->churn_connects, r->churn_disconnects);
}

/* ==== Command line ==== */

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar loadtest --url ws://HOST:PORT/ --speakers N --listeners M --duration S\n"
        "                       [--ramp S] [--jitter MS] [--churn K] [--room R] [--rtp HOST:PORT] [--json]\n"
        "                       INPUT...\n"
        "\n"
        "Replays recorded voices against a running avatard as N speaking avatars, with M\n"
        "listening sessions checking what the daemon sends, for S seconds (then 1 s of\n"
        "draining). Each recording is Opus-encoded once (24 kb/s, 20 ms) before the run;\n"
        "the packets are replayed at their real cadence. The speakers are drawn round-robin\n"
        "from the inputs' speakers, each copy at its own offset into its recording.\n"
        "\n"
        "INPUT (at least one, any number):\n"
        "  --conversation FILE.wav --rttm FILE.rttm\n"
        "                  one avatar per speaker of the RTTM rows whose file id is the\n"
        "                  WAV's base name: it talks during its turns (end-of-talk at each\n"
        "                  turn's end), sends nothing between them; the recording loops\n"
        "  --voice FILE.wav   one avatar talking the whole recording, looped\n"
        "  --voices DIR       every .wav in DIR, each as --voice\n"
        "\n"
        "Options:\n"
        "  --url URL        the daemon's WebSocket URL, ws://HOST[:PORT]/[PATH] (required)\n"
        "  --speakers N     speaking sessions (required, >= 0)\n"
        "  --listeners M    listening sessions (required, >= 0)\n"
        "  --duration S     seconds of talking (required, > 0, at most 86400)\n"
        "  --ramp S         spread the speakers' joins over S seconds (default 0)\n"
        "  --jitter MS      delay each packet by up to MS ms at random (default 0)\n"
        "  --churn K        K more listeners that keep joining, staying 1-10 s at random\n"
        "                   and leaving, all run long (checked like the others; counted\n"
        "                   as churn joins/leaves)\n"
        "  --room R         the room (default lobby)\n"
        "  --rtp HOST:PORT  speakers send RTP to the daemon's rtp.listen address, declared by\n"
        "                   one gateway session (the daemon needs RTP ingest on; issue 20)\n"
        "  --json           the summary as JSON on stdout\n"
        "  -h, --help       this text\n"
        "\n"
        "Listeners count violations: an event's segment outside the library, start times\n"
        "not increasing per avatar, an avatar with no event for over %.0f s. Event latency\n"
        "runs from our sending the audio packet an event's decision saw last (audio_seq)\n"
        "to the event's arrival, while the avatar talks; late events arrive after their\n"
        "start time (server clock from welcome and ping/pong); both are also given for\n"
        "the steady part alone, from %.0f s after the ramp until --duration, when every\n"
        "avatar stops talking at once. In a room that relays\n"
        "voices, relay latency runs from our sending a packet to a listener receiving it,\n"
        "and relay_lost counts the packets of an avatar missing between two a listener\n"
        "got (packets we dropped ourselves, frames_dropped, count too). Progress goes to\n"
        "stderr on a terminal. Exit status 1 when there were errors, disconnects or\n"
        "violations.\n",
        SILENCE_BOUND_S, SETTLE_S);
}

/* ws://host[:port][/path] into its parts (host and path malloc'd). */
static int parse_url(const char *url, char **host, int *port, char **path)
{
    if (strncmp(url, "ws://", 5) != 0)
        return cli_usage_error(CMD, "--url: '%s' is not ws://HOST[:PORT]/ (wss is not supported)",
                               url);
    const char *h = url + 5, *slash = strchr(h, '/'), *end = slash ? slash : h + strlen(h);
    const char *colon = memchr(h, ':', (size_t)(end - h));
    *port = 80;
    if (colon) {
        char *e;
        long p = strtol(colon + 1, &e, 10);
        if (e != end || p <= 0 || p > 65535)
            return cli_usage_error(CMD, "--url: bad port in '%s'", url);
        *port = (int)p;
    }
    size_t hl = (size_t)((colon ? colon : end) - h);
    if (hl == 0)
        return cli_usage_error(CMD, "--url: no host in '%s'", url);
    *host = strndup(h, hl);
    *path = strdup(slash ? slash : "/");
    return 0;
}

int cmd_loadtest(int argc, char **argv)
{
    enum { O_URL = 1, O_SPK, O_LIS, O_DUR, O_RAMP, O_JIT, O_ROOM, O_JSON, O_CONV, O_RTTM, O_VOICE,
           O_VOICES, O_CHURN, O_RTP };
    static const struct option longopts[] = {
        {"url", required_argument, 0, O_URL}, {"speakers", required_argument, 0, O_SPK},
        {"listeners", required_argument, 0, O_LIS}, {"duration", required_argument, 0, O_DUR},
        {"ramp", required_argument, 0, O_RAMP}, {"jitter", required_argument, 0, O_JIT},
        {"room", required_argument, 0, O_ROOM}, {"json", no_argument, 0, O_JSON},
        {"conversation", required_argument, 0, O_CONV}, {"rttm", required_argument, 0, O_RTTM},
        {"voice", required_argument, 0, O_VOICE}, {"voices", required_argument, 0, O_VOICES},
        {"churn", required_argument, 0, O_CHURN}, {"rtp", required_argument, 0, O_RTP},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *url = NULL, *room = "lobby", *conv = NULL, *rtp = NULL;
    int nspk = -1, nlis = -1, nchurn = 0, as_json = 0, c, rc = CLI_USAGE;
    double duration = 0, ramp = 0, jitter = 0;
    lt_inputs in = {0};
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        int bad = 0;
        switch (c) {
        case O_URL: url = optarg; break;
        case O_SPK: bad = cli_parse_int(CMD, "--speakers", optarg, &nspk); break;
        case O_LIS: bad = cli_parse_int(CMD, "--listeners", optarg, &nlis); break;
        case O_DUR: bad = cli_parse_double(CMD, "--duration", optarg, &duration); break;
        case O_RAMP: bad = cli_parse_double(CMD, "--ramp", optarg, &ramp); break;
        case O_JIT: bad = cli_parse_double(CMD, "--jitter", optarg, &jitter); break;
        case O_ROOM: room = optarg; break;
        case O_CHURN: bad = cli_parse_int(CMD, "--churn", optarg, &nchurn); break;
        case O_JSON: as_json = 1; break;
        case O_RTP: rtp = optarg; break;
        case O_CONV:
            if (conv) {
                cli_usage_error(CMD, "--conversation %s has no --rttm", conv);
                goto done;
            }
            conv = optarg;
            break;
        case O_RTTM:
            if (!conv) {
                cli_usage_error(CMD, "--rttm %s must follow a --conversation", optarg);
                goto done;
            }
            if (add_conversation(&in, conv, optarg) != 0) {
                rc = CLI_FAIL;
                goto done;
            }
            conv = NULL;
            break;
        case O_VOICE:
        case O_VOICES:
            if ((c == O_VOICE ? add_single(&in, optarg) : add_directory(&in, optarg)) != 0) {
                rc = CLI_FAIL;
                goto done;
            }
            break;
        case 'h': usage(stdout); rc = CLI_OK; goto done;
        default: cli_usage_error(CMD, "unknown option"); goto done;
        }
        if (bad)
            goto done;
    }
    if (optind < argc) {
        cli_usage_error(CMD, "unexpected argument '%s'", argv[optind]);
        goto done;
    }
    if (conv) {
        cli_usage_error(CMD, "--conversation %s has no --rttm", conv);
        goto done;
    }
    if (!url || nspk < 0 || nlis < 0 || duration <= 0) {
        cli_usage_error(CMD, "--url, --speakers, --listeners and --duration are required");
        goto done;
    }
    if (duration > 86400 || ramp < 0 || ramp > duration || jitter < 0 || jitter > 1000) {
        cli_usage_error(CMD, "need 0 < --duration <= 86400, 0 <= --ramp <= --duration, "
                        "0 <= --jitter <= 1000");
        goto done;
    }
    if (nchurn < 0 || nspk + nlis + nchurn == 0 || nspk + nlis + nchurn > 100000) {
        cli_usage_error(CMD, "need 1 to 100000 sessions in all");
        goto done;
    }
    if (!avp_ident_ok(room)) {
        cli_usage_error(CMD, "--room: '%s' is not an identifier", room);
        goto done;
    }
    if (nspk > 0 && in.nvoice == 0) {
        cli_usage_error(CMD, "speakers need an INPUT (--conversation/--rttm, --voice, --voices)");
        goto done;
    }
    lt_run r = {0};
    char *host = NULL, *path = NULL;
    if (parse_url(url, &host, &r.port, &path) != 0)
        goto done;
    r.host = host;
    r.path = path;
    r.room = room;
    r.duration = duration;
    r.ramp = ramp;
    r.jitter_ms = jitter;
    r.in = &in;
    r.nchurn = nchurn;
    r.rng = (unsigned)getpid() ^ (unsigned)time(NULL);
    r.udp.fd = -1;
    if (rtp && lt_rtp_open(&r.udp, rtp) != 0) {
        rc = CLI_USAGE;
    } else if ((r.rtp = rtp != NULL, run_setup(&r, nspk, nlis)) != 0) {
        fprintf(stderr, "avatar %s: cannot set up the client (out of memory or sockets)\n", CMD);
        rc = CLI_FAIL;
    } else {
        double t0 = mono_s();
        run_loop(&r);
        double secs = mono_s() - t0 - DRAIN_S;
        print_summary(&r, secs < duration ? secs : duration, as_json);
        rc = r.errors || r.disconnects || r.bad_segment || r.out_of_order || r.silent ? CLI_FAIL
                                                                                       : CLI_OK;
    }
    run_free(&r);
    free(host);
    free(path);
done:
    inputs_free(&in);
    return rc;
}
