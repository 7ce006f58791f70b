/* worker: controller threads and their queues (see worker.h). */
#include "worker.h"
#include "av_gesture.h"
#include "av_proto.h"
#include "clock.h"
#include "log.h"
#include "metrics.h"
#include "spotter.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#define TICK_NS 5000000ull           /* 5 ms */
#define TELEMETRY_US 200000ull       /* 5 per second per speaker */
#define POOLED_BYTES 240             /* audio commands this small are recycled */

struct avd_speaker {
    uint32_t key;
    int worker;
    int index;                       /* in its worker's array */
    av_gesture *g;
    avd_resources *res;              /* a reference, released on the loop thread */
    uint64_t t0_us;
    uint64_t last_arrival_us;
    uint64_t next_arrival_us;        /* when its next packet can come (0: not talking) */
    uint32_t last_seq;
    int speaking;
    uint64_t last_telemetry_us;
    int fed;                         /* given audio or a command since its last advance */
    uint64_t due_us;                 /* when its controller next has something to do unasked;
                                      * 0 until its first decision (due_us()) */
    const avd_room_keywords *kw;     /* the room's keywords (NULL: none) */
    avd_spot *spot;                  /* their spotting, on a spotter thread (spotter.h) */
};

typedef enum { CMD_AUDIO, CMD_REMOVE, CMD_SWITCH, CMD_REQUEST, CMD_STYLE, CMD_KEYWORDS } cmd_kind;

/* CMD_STYLE's data: n of these */
typedef struct style_weight {
    char name[AVP_NAME_MAX + 1];     /* as the client sent it */
    double weight;
} style_weight;

typedef struct cmd {
    struct cmd *next;
    cmd_kind kind;
    avd_speaker *s;
    avd_resources *res;              /* CMD_SWITCH */
    uint64_t stamp_us, arrival_us;
    uint32_t duration_us, seq;
    int end_of_talk;
    int lost;                        /* CMD_AUDIO: conceal duration_us; data: the next
                                      * packet (its FEC) or nothing (PLC); issue 20 */
    size_t len;                      /* CMD_REQUEST: data is the name; CMD_STYLE: len weights;
                                      * CMD_KEYWORDS: len avd_kws_hit for speaker `seq` */
    int pooled;                      /* from the worker's free list, POOLED_BYTES of data */
    uint8_t data[];
} cmd;

typedef struct worker {
    struct avd_workers *pool;
    int id;
    uv_thread_t thread;
    uv_mutex_t mutex;
    uv_cond_t cond;
    cmd *head, *tail;
    cmd *free_cmds;                  /* pooled commands the thread is done with */
    int stop;
    avd_speaker **speakers;          /* owned by the thread */
    int nspeakers, cap;
    /* speakers added but not yet picked up by the thread */
    avd_speaker **incoming;
    int nincoming, capin;
} worker;

struct avd_workers {
    int n;
    worker *w;
    uv_async_t async;                /* loop thread */
    uv_mutex_t rmutex;
    avd_result *rhead, *rtail;
    avd_results_fn fn;
    void *ud;
    uint32_t rr;                     /* round-robin assignment */
    avd_spotters *spotters;          /* keyword spotting's own threads */
};

static atomic_int telemetry_listeners; /* loop thread writes, workers read */

void avd_workers_telemetry_listeners(int delta)
{
    atomic_fetch_add(&telemetry_listeners, delta);
}

/* ==== Results, worker → loop ==== */

static void post(struct avd_workers *p, avd_result *r)
{
    r->next = NULL;
    uv_mutex_lock(&p->rmutex);
    if (p->rtail)
        p->rtail->next = r;
    else
        p->rhead = r;
    p->rtail = r;
    uv_mutex_unlock(&p->rmutex);
    uv_async_send(&p->async);
}

/* Splits out the speakers' released references; drops them after the
 * other results, which may still refer to them. */
static avd_result *take_releases(avd_result **list)
{
    avd_result *rel = NULL;
    for (avd_result **pp = list; *pp;) {
        avd_result *r = *pp;
        if (r->kind == AVD_R_RELEASE) {
            *pp = r->next;
            r->next = rel;
            rel = r;
        } else {
            pp = &r->next;
        }
    }
    return rel;
}

static void put_releases(avd_result *rel)
{
    while (rel) {
        avd_result *n = rel->next;
        avd_resources_put(rel->res);
        free(rel);
        rel = n;
    }
}

static void on_async(uv_async_t *a)
{
    struct avd_workers *p = a->data;
    uv_mutex_lock(&p->rmutex);
    avd_result *list = p->rhead;
    p->rhead = p->rtail = NULL;
    uv_mutex_unlock(&p->rmutex);
    avd_result *rel = take_releases(&list);
    if (list)
        p->fn(p->ud, list);
    put_releases(rel);
}

static void post_release(struct avd_workers *p, avd_resources *res)
{
    avd_result *r = calloc(1, sizeof *r);
    if (!r)
        return; /* keeps the resources loaded: a leak, never a use after free */
    r->kind = AVD_R_RELEASE;
    r->res = res;
    post(p, r);
}

void avd_results_free(avd_result *list)
{
    while (list) {
        avd_result *n = list->next;
        free(list);
        list = n;
    }
}

/* ==== The worker thread ==== */

static double stream_s(const avd_speaker *s, uint64_t us)
{
    return us > s->t0_us ? (double)(us - s->t0_us) * 1e-6 : 0;
}

/* ==== Keywords ==== */

/* A spotted word asks for its gestures (by name, on this speaker's
 * controller, which a reload may have changed) at the word's end. */
static void request_keyword(avd_speaker *s, const avd_kws_hit *h)
{
    int gest[64];
    int n = avd_keywords_gestures(s->kw, h->word, &s->res->ctl, gest, 64);
    av_error err;
    if (n > 0 && av_gesture_request(s->g, gest, n, AV_GESTURE_SRC_KEYWORD, h->end_s, &err) != 0)
        avd_warn("speaker %u: keyword gesture: %s", s->key, err.msg);
}

static void post_keywords(worker *w, avd_speaker *s, const avd_kws_hit *h, int n)
{
    for (int i = 0; i < n; i++) {
        request_keyword(s, &h[i]);
        avd_result *r = calloc(1, sizeof *r);
        if (!r)
            return;
        r->kind = AVD_R_KEYWORD;
        r->key = s->key;
        r->word = h[i].word;
        r->start_us = s->t0_us + (uint64_t)(h[i].start_s * 1e6);
        r->word_end_us = s->t0_us + (uint64_t)(h[i].end_s * 1e6);
        r->time_us = avd_now_us();
        post(w->pool, r);
    }
}

/* Commands wait for the worker's next 5 ms tick: nothing needs an audio
 * packet sooner (decisions are scheduled, not triggered by packets), and not
 * waking the thread per packet saves a futex round trip each time. A worker
 * that is stopping takes none (-1; the caller keeps c). */
static int enqueue(worker *w, cmd *c)
{
    c->next = NULL;
    uv_mutex_lock(&w->mutex);
    int stopped = w->stop;
    if (!stopped) {
        if (w->tail)
            w->tail->next = c;
        else
            w->head = c;
        w->tail = c;
    }
    uv_mutex_unlock(&w->mutex);
    return stopped ? -1 : 0;
}

/* Hits from a spotter thread (spotter.h), as a command to the speaker's
 * worker: the gesture controller a keyword asks a gesture of is the
 * worker's. Dropped once the workers are stopping. */
static void on_spot_hits(void *ud, int worker_id, uint32_t key, const avd_kws_hit *h, int n)
{
    struct avd_workers *p = ud;
    worker *w = &p->w[worker_id];
    cmd *c = malloc(sizeof *c + (size_t)n * sizeof *h);
    if (!c)
        return;
    memset(c, 0, sizeof *c);
    c->kind = CMD_KEYWORDS;
    c->seq = key; /* the speaker, by key: it may have gone meanwhile */
    c->len = (size_t)n;
    memcpy(c->data, h, (size_t)n * sizeof *h);
    if (enqueue(w, c) != 0)
        free(c);
}

static void keyword_hits(worker *w, const cmd *c)
{
    for (int i = 0; i < w->nspeakers; i++)
        if (w->speakers[i]->key == c->seq) {
            avd_kws_hit h[16];
            size_t n = c->len < 16 ? c->len : 16;
            memcpy(h, c->data, n * sizeof *h);
            post_keywords(w, w->speakers[i], h, (int)n);
            w->speakers[i]->fed = 1; /* the requested gesture: at its next decision */
            return;
        }
}

/* ==== The worker thread, audio ==== */

static void handle_audio(worker *w, cmd *c)
{
    avd_speaker *s = c->s;
    double t0 = avd_mono_s();
    av_error err;
    /* A bare END_OF_TALK marker (PROTOCOL.md, "Audio") carries no audio. */
    int rc = c->lost ? av_gesture_feed_opus_lost(s->g, c->len ? c->data : NULL, (int)c->len,
                                                 c->duration_us * 1e-6, stream_s(s, c->stamp_us),
                                                 &err)
           : c->len ? av_gesture_feed_opus(s->g, c->data, (int)c->len, stream_s(s, c->stamp_us),
                                           &err) : 0;
    if (rc != 0) {
        atomic_fetch_add(&avd_stats.bad_frames, 1);
        avd_result *r = calloc(1, sizeof *r);
        if (r) {
            r->kind = AVD_R_AUDIO_ERROR;
            r->key = s->key;
            snprintf(r->message, sizeof r->message, "audio packet %u: %.120s", c->seq, err.msg);
            post(w->pool, r);
        }
    } else if (c->len) {
        avd_hist_record(&avd_stats.audio, avd_mono_s() - t0);
    }
    s->fed = 1;
    s->last_arrival_us = c->arrival_us;
    s->next_arrival_us = c->end_of_talk ? 0 : c->arrival_us + c->duration_us;
    s->last_seq = c->seq;
    s->speaking = !c->end_of_talk;
    if (c->end_of_talk)
        av_gesture_end_of_talk(s->g);
    if (s->spot && rc == 0 && !c->lost)
        avd_spot_audio(w->pool->spotters, s->spot, c->data, c->len, stream_s(s, c->stamp_us),
                       c->end_of_talk);
}

static void drop_speaker(worker *w, avd_speaker *s)
{
    int i = s->index;
    if (i >= 0 && i < w->nspeakers && w->speakers[i] == s) {
        w->speakers[i] = w->speakers[--w->nspeakers];
        w->speakers[i]->index = i;
    }
    av_gesture_free(s->g);
    if (s->spot)
        avd_spot_remove(w->pool->spotters, s->spot);
    post_release(w->pool, s->res);
    free(s);
}

static void switch_speaker(worker *w, avd_speaker *s, avd_resources *res)
{
    av_error err;
    if (av_gesture_switch(s->g, &res->model, &res->ctl, &res->lib, &err) != 0) {
        atomic_fetch_add(&avd_stats.switch_failures, 1);
        post_release(w->pool, res); /* stays on the old controller */
        return;
    }
    post_release(w->pool, s->res);
    s->res = res;
    s->fed = 1; /* its next decision is a fresh start: advance at the next tick */
    atomic_fetch_add(&avd_stats.switches, 1);
}

/* ==== The worker thread, requests and tone ==== */

static void request_gesture(worker *w, avd_speaker *s, const char *name)
{
    int g = av_controller_gesture_find(&s->res->ctl, name);
    av_error err;
    if (g >= 0 && av_gesture_request(s->g, &g, 1, AV_GESTURE_SRC_REQUEST,
                                     stream_s(s, avd_now_us()), &err) == 0)
        return;
    avd_result *r = calloc(1, sizeof *r);
    if (!r)
        return;
    r->kind = AVD_R_UNKNOWN_GESTURE;
    r->key = s->key;
    if (g < 0)
        snprintf(r->message, sizeof r->message, "the avatar's controller has no gesture '%.64s'",
                 name);
    else
        snprintf(r->message, sizeof r->message, "gesture '%.64s': %.120s", name, err.msg);
    post(w->pool, r);
}

/* sw: n style_weight, copied out (cmd data is not aligned for doubles). */
static void set_style(avd_speaker *s, const uint8_t *sw, size_t n)
{
    int ntones = av_controller_tone_count(&s->res->ctl);
    if (ntones <= 0)
        return;
    double *d = calloc((size_t)ntones, sizeof *d);
    if (!d)
        return;
    for (size_t i = 0; i < n; i++) {
        style_weight w;
        memcpy(&w, sw + i * sizeof w, sizeof w);
        int m = av_controller_tone_find(&s->res->ctl, w.name);
        if (m >= 0)
            d[m] = w.weight;
    }
    av_error err;
    if (av_gesture_set_style(s->g, d, ntones, &err) != 0)
        avd_warn("speaker %u: style: %s", s->key, err.msg);
    free(d);
}

/* A decision due this long before the next packet can arrive could not have
 * used it even at its deadline: the packet would be handled at a tick after
 * (one tick), and it may come a little early (2 ms). */
#define NEXT_PACKET_MARGIN_US (TICK_NS / 1000 + 2000)
#define MAX_EARLY_US 60000 /* the longest packet we decide ahead of */

/* The time up to which a talking speaker's decisions are made now: those
 * due before its next packet could be heard would see nothing more at their
 * deadline than they see now, so they are made at once and their events
 * leave up to a packet sooner (with that much more lead before their
 * segments start). Otherwise, and for a stream's first decision (whose
 * segment starts look_ahead after the decision), now. What can differ: a
 * gesture request or style arriving between such a decision and its
 * deadline waits for the next decision, and the keyword expiry (1.5 s) is
 * checked up to a packet later. */
static uint64_t decide_until(const avd_speaker *s, uint64_t now)
{
    /* due_us 0: no decision yet; next_arrival_us 0: not talking */
    if (!s->due_us || s->next_arrival_us <= now + NEXT_PACKET_MARGIN_US)
        return now;
    uint64_t until = s->next_arrival_us - NEXT_PACKET_MARGIN_US;
    return until - now <= MAX_EARLY_US ? until : now;
}

/* When the speaker's controller next has something to do that no audio
 * asked for (av_gesture_next_due), rounded down to the µs: a tick at or
 * after it advances, as every tick would. */
static uint64_t due_us(const avd_speaker *s)
{
    double due = av_gesture_next_due(s->g);
    if (!(due > 0))
        return 0; /* -INFINITY before the first decision: now */
    return s->t0_us + (uint64_t)floor(due * 1e6);
}

/* The controller is advanced when it was fed or given a command, when its
 * next decision (or the end of its silence grace) is due, or to read its
 * belief for telemetry; not on every tick: with 250 speakers per worker
 * those calls, each touching a controller's state out of cache, were 6% of
 * the daemon's time. Same decisions at the same times (av_gesture.h). */
static int tick_due(const avd_speaker *s, uint64_t now, int telemetry)
{
    return s->fed || now >= s->due_us || telemetry;
}

static void tick_speaker(worker *w, avd_speaker *s, uint64_t now)
{
    int telemetry = atomic_load_explicit(&telemetry_listeners, memory_order_relaxed) > 0 &&
                    now - s->last_telemetry_us >= TELEMETRY_US;
    if (!tick_due(s, now, telemetry))
        return;
    av_gesture_event ev[8];
    double t0 = avd_mono_s();
    int n = av_gesture_advance(s->g, stream_s(s, decide_until(s, now)), ev, 8);
    s->fed = 0;
    s->due_us = due_us(s);
    if (n > 0)
        avd_hist_record(&avd_stats.decision, (avd_mono_s() - t0) / n);
    for (int i = 0; i < n; i++) {
        avd_result *r = calloc(1, sizeof *r);
        if (!r)
            break;
        r->kind = AVD_R_EVENT;
        r->key = s->key;
        r->res = s->res;
        r->segment = (uint32_t)ev[i].segment;
        r->frame = (uint32_t)ev[i].frame;
        r->start_us = s->t0_us + (uint64_t)(ev[i].start_s * 1e6);
        r->speaking = ev[i].speaking;
        r->flags = ev[i].flags;
        r->audio_seq = s->last_seq;
        r->last_arrival_us = s->last_arrival_us;
        atomic_fetch_add(&avd_stats.decisions, 1);
        post(w->pool, r);
    }
    if (telemetry) {
        s->last_telemetry_us = now;
        avd_result *r = calloc(1, sizeof *r);
        if (!r)
            return;
        r->kind = AVD_R_TELEMETRY;
        r->key = s->key;
        r->time_us = now;
        double f0, db;
        av_gesture_last_hop(s->g, &f0, &db);
        r->pitch = (float)f0;
        r->intensity = (float)db;
        int K;
        const double *b = av_gesture_belief(s->g, &K);
        r->nstates = K < AVD_MAX_STATES ? K : AVD_MAX_STATES;
        for (int k = 0; k < r->nstates; k++)
            r->belief[k] = (float)b[k];
        r->speaking = s->speaking;
        post(w->pool, r);
    }
}

static int push_speaker(worker *w, avd_speaker *s)
{
    /* its decoder is made on the spotter thread: no model load here */
    if (s->kw && w->pool->spotters && !(s->spot = avd_spot_add(w->pool->spotters, s->kw, w->id, s->key)))
        avd_warn("no keyword spotting for speaker %u: out of memory", s->key);
    if (w->nspeakers == w->cap) {
        int cap = w->cap ? w->cap * 2 : 64;
        avd_speaker **a = realloc(w->speakers, (size_t)cap * sizeof *a);
        if (!a)
            return -1;
        w->speakers = a;
        w->cap = cap;
    }
    s->index = w->nspeakers;
    w->speakers[w->nspeakers++] = s;
    return 0;
}

static void worker_main(void *arg)
{
    worker *w = arg;
    pthread_setname_np(pthread_self(), "avd-worker");
    uv_mutex_lock(&w->mutex);
    while (!w->stop) {
        /* Without speakers there is nothing to tick: it sleeps until one is
         * added (avd_workers_add signals) or it is stopped; every command
         * concerns one of its speakers. An idle daemon's workers never wake. */
        while (!w->stop && !w->nspeakers && !w->nincoming && !w->head)
            uv_cond_wait(&w->cond, &w->mutex);
        uint64_t next_tick = uv_hrtime() + TICK_NS;
        while (!w->stop && uv_hrtime() < next_tick)
            uv_cond_timedwait(&w->cond, &w->mutex, next_tick - uv_hrtime());
        cmd *list = w->head;
        w->head = w->tail = NULL;
        avd_speaker *in[256];
        int nin = 0;
        while (w->nincoming && nin < 256)
            in[nin++] = w->incoming[--w->nincoming];
        uv_mutex_unlock(&w->mutex);
        for (int i = 0; i < nin; i++)
            if (push_speaker(w, in[i]) != 0)
                drop_speaker(w, in[i]);
        cmd *done = NULL, *done_tail = NULL;
        while (list) {
            cmd *c = list;
            list = c->next;
            if (c->kind == CMD_AUDIO)
                handle_audio(w, c);
            else if (c->kind == CMD_SWITCH)
                switch_speaker(w, c->s, c->res);
            else if (c->kind == CMD_REQUEST)
                request_gesture(w, c->s, (const char *)c->data);
            else if (c->kind == CMD_STYLE)
                set_style(c->s, c->data, c->len);
            else if (c->kind == CMD_KEYWORDS)
                keyword_hits(w, c);
            else
                drop_speaker(w, c->s);
            if (c->pooled) {
                c->next = done;
                done = c;
                done_tail = done_tail ? done_tail : c;
            } else {
                free(c);
            }
        }
        uint64_t now = avd_now_us();
        for (int i = 0; i < w->nspeakers; i++)
            tick_speaker(w, w->speakers[i], now);
        uv_mutex_lock(&w->mutex);
        if (done) {
            done_tail->next = w->free_cmds;
            w->free_cmds = done;
        }
    }
    uv_mutex_unlock(&w->mutex);
}

/* ==== Loop-thread side ==== */

avd_workers *avd_workers_start(int n, uv_loop_t *loop, avd_results_fn fn, void *ud)
{
    if (n <= 0) {
        uv_cpu_info_t *ci;
        int count;
        n = uv_cpu_info(&ci, &count) == 0 ? count : 1;
        if (n > 0)
            uv_free_cpu_info(ci, count);
        if (n <= 0)
            n = 1;
    }
    struct avd_workers *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    p->n = n;
    p->fn = fn;
    p->ud = ud;
    p->w = calloc((size_t)n, sizeof *p->w);
    uv_mutex_init(&p->rmutex);
    uv_async_init(loop, &p->async, on_async);
    p->async.data = p;
    for (int i = 0; i < n; i++) {
        worker *w = &p->w[i];
        w->pool = p;
        w->id = i;
        uv_mutex_init(&w->mutex);
        uv_cond_init(&w->cond);
        uv_thread_create(&w->thread, worker_main, w);
    }
    p->spotters = avd_spotters_start(n, on_spot_hits, p); /* idle until a room spots */
    return p;
}

static void async_closed(uv_handle_t *h)
{
    struct avd_workers *p = h->data;
    avd_result *rel = take_releases(&p->rhead);
    avd_results_free(p->rhead);
    put_releases(rel);
    uv_mutex_destroy(&p->rmutex);
    free(p->w);
    free(p);
}

void avd_workers_stop(avd_workers *p)
{
    for (int i = 0; i < p->n; i++) {
        worker *w = &p->w[i];
        uv_mutex_lock(&w->mutex);
        w->stop = 1; /* from now on spotters' hits are dropped (on_spot_hits) */
        uv_cond_signal(&w->cond);
        uv_mutex_unlock(&w->mutex);
        uv_thread_join(&w->thread);
    }
    for (int i = 0; i < p->n; i++) {
        worker *w = &p->w[i];
        while (w->head) {
            cmd *c = w->head;
            w->head = c->next;
            if (c->kind == CMD_REMOVE)
                drop_speaker(w, c->s);
            else if (c->kind == CMD_SWITCH)
                post_release(p, c->res);
            free(c);
        }
        while (w->free_cmds) {
            cmd *c = w->free_cmds;
            w->free_cmds = c->next;
            free(c);
        }
        for (int k = 0; k < w->nincoming; k++)
            drop_speaker(w, w->incoming[k]);
        while (w->nspeakers)
            drop_speaker(w, w->speakers[w->nspeakers - 1]);
    }
    /* the spots the drops removed are freed as the spotters drain; a hit
     * they find meanwhile meets a stopped worker whose mutex still exists */
    avd_spotters_stop(p->spotters);
    p->spotters = NULL;
    for (int i = 0; i < p->n; i++) {
        worker *w = &p->w[i];
        free(w->speakers);
        free(w->incoming);
        uv_mutex_destroy(&w->mutex);
        uv_cond_destroy(&w->cond);
    }
    uv_close((uv_handle_t *)&p->async, async_closed);
}

avd_speaker *avd_workers_add(avd_workers *p, uint32_t key, avd_resources *res,
                             const avd_room_keywords *kw, uint64_t t0_us, double look_ahead_s,
                             av_error *err)
{
    av_gesture_options opt = AV_GESTURE_OPTIONS_DEFAULT;
    opt.look_ahead_s = look_ahead_s;
    avd_speaker *s = calloc(1, sizeof *s);
    if (!s) {
        av_error_set(err, "out of memory");
        return NULL;
    }
    s->g = av_gesture_new(&res->model, &res->ctl, &res->lib, &opt, err);
    if (!s->g) {
        free(s);
        return NULL;
    }
    s->key = key;
    s->res = res;
    res->refs++;
    s->kw = kw;
    s->t0_us = t0_us;
    s->index = -1;
    s->worker = (int)(p->rr++ % (uint32_t)p->n);
    worker *w = &p->w[s->worker];
    uv_mutex_lock(&w->mutex);
    if (w->nincoming == w->capin) {
        int cap = w->capin ? w->capin * 2 : 16;
        avd_speaker **a = realloc(w->incoming, (size_t)cap * sizeof *a);
        if (!a) {
            uv_mutex_unlock(&w->mutex);
            av_gesture_free(s->g);
            res->refs--;
            free(s);
            av_error_set(err, "out of memory");
            return NULL;
        }
        w->incoming = a;
        w->capin = cap;
    }
    w->incoming[w->nincoming++] = s;
    uv_cond_signal(&w->cond);
    uv_mutex_unlock(&w->mutex);
    return s;
}

void avd_workers_remove(avd_workers *p, avd_speaker *s)
{
    cmd *c = calloc(1, sizeof *c);
    if (!c)
        return; /* leaks one speaker rather than racing with its worker */
    c->kind = CMD_REMOVE;
    c->s = s;
    enqueue(&p->w[s->worker], c);
}

/* Audio commands come from the worker's free list when the packet fits
 * (one lock for taking and queueing), so the steady state allocates nothing
 * per packet; the pool grows to the most packets ever waiting at once. */
static void queue_audio(avd_workers *p, avd_speaker *s, const uint8_t *opus, size_t len,
                        uint64_t stamp_us, uint64_t arrival_us, uint32_t duration_us, uint32_t seq,
                        int end_of_talk, int lost)
{
    worker *w = &p->w[s->worker];
    int pooled = len <= POOLED_BYTES;
    uv_mutex_lock(&w->mutex);
    cmd *c = pooled ? w->free_cmds : NULL;
    if (c)
        w->free_cmds = c->next;
    uv_mutex_unlock(&w->mutex);
    if (!c)
        c = malloc(sizeof *c + (pooled ? POOLED_BYTES : len));
    if (!c) {
        atomic_fetch_add(&avd_stats.queue_drops, 1);
        return;
    }
    c->kind = CMD_AUDIO;
    c->s = s;
    c->stamp_us = stamp_us;
    c->arrival_us = arrival_us;
    c->duration_us = duration_us;
    c->seq = seq;
    c->end_of_talk = end_of_talk;
    c->lost = lost;
    c->len = len;
    c->pooled = pooled;
    if (len)
        memcpy(c->data, opus, len);
    enqueue(w, c);
}

void avd_workers_audio(avd_workers *p, avd_speaker *s, const uint8_t *opus, size_t len,
                       uint64_t stamp_us, uint64_t arrival_us, uint32_t duration_us, uint32_t seq,
                       int end_of_talk)
{
    queue_audio(p, s, opus, len, stamp_us, arrival_us, duration_us, seq, end_of_talk, 0);
}

/* RTP ingest (issue 20, rtp_ingest.c): a packet given up by the reorder window. */
void avd_workers_lost(avd_workers *p, avd_speaker *s, const uint8_t *next, size_t next_len,
                      uint64_t stamp_us, uint64_t arrival_us, uint32_t duration_us, uint32_t seq)
{
    queue_audio(p, s, next, next ? next_len : 0, stamp_us, arrival_us, duration_us, seq, 0, 1);
}

void avd_workers_switch(avd_workers *p, avd_speaker *s, avd_resources *res)
{
    cmd *c = calloc(1, sizeof *c);
    if (!c)
        return; /* stays on its old controller */
    res->refs++;
    c->kind = CMD_SWITCH;
    c->s = s;
    c->res = res;
    enqueue(&p->w[s->worker], c);
}

/* Requests and tones are rare (a click, a slider): plain allocations. */
void avd_workers_request(avd_workers *p, avd_speaker *s, const char *name)
{
    size_t n = strlen(name) + 1;
    cmd *c = calloc(1, sizeof *c + n);
    if (!c)
        return;
    c->kind = CMD_REQUEST;
    c->s = s;
    memcpy(c->data, name, n);
    enqueue(&p->w[s->worker], c);
}

void avd_workers_style(avd_workers *p, avd_speaker *s, const char *const *names,
                       const double *weights, int n)
{
    if (n < 0)
        n = 0;
    cmd *c = calloc(1, sizeof *c + (size_t)n * sizeof(style_weight) + 1);
    if (!c)
        return;
    c->kind = CMD_STYLE;
    c->s = s;
    for (int i = 0; i < n; i++) {
        style_weight w = {.weight = weights[i]};
        snprintf(w.name, sizeof w.name, "%s", names[i]);
        memcpy(c->data + (size_t)i * sizeof w, &w, sizeof w);
    }
    c->len = (size_t)n;
    enqueue(&p->w[s->worker], c);
}
