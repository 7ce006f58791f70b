/* spotter: keyword spotting on threads of its own (see spotter.h). */
#include "spotter.h"
#include "log.h"
#include "metrics.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <uv.h>

#define SPOT_BACKLOG_S 2.0  /* audio a spot may have waiting before its oldest is dropped */
#define SPOT_NICE 10        /* nice steps below the workers: decisions first */

/* ==== Types ==== */

typedef enum { SPOT_AUDIO, SPOT_REMOVE } spot_kind;

typedef struct spot_cmd {
    struct spot_cmd *next;
    spot_kind kind;
    double t_s, duration_s;
    int end_of_talk;
    size_t len;
    uint8_t data[];
} spot_cmd;

/* Each spot has its own queue, so dropping its oldest audio costs O(1)
 * (one queue for all had the workers walk 10,000 packets per drop); a
 * thread serves its spots with work in turn. The queue and `ready` belong
 * to the thread's mutex; kws and failed to the thread alone. */
struct avd_spot {
    const avd_room_keywords *kw;
    int worker;
    uint32_t key;
    avd_kws *kws;            /* made on its thread at its first packet */
    int failed;              /* spotting is off for this speaker */
    struct spotter *thread;
    spot_cmd *qhead, *qtail;
    double queued_s;         /* audio waiting in its queue */
    int ready;               /* on its thread's ready list */
    avd_spot *ready_next;
};

typedef struct spotter {
    struct avd_spotters *pool;
    uv_thread_t thread;
    uv_mutex_t mutex;
    uv_cond_t cond;
    avd_spot *ready_head, *ready_tail; /* spots with queued work */
    int stop;
} spotter;

struct avd_spotters {
    int n;
    spotter *t;
    atomic_uint rr;
    avd_spot_hits_fn fn;
    void *ud;
};

/* ==== The spotter thread ==== */

static void spot_hear(spotter *t, avd_spot *s, const spot_cmd *c)
{
    if (s->failed)
        return;
    av_error err;
    if (!s->kws && !(s->kws = avd_kws_new(s->kw, &err))) {
        avd_warn("no keyword spotting for speaker %u: %s", s->key, err.msg);
        s->failed = 1;
        return;
    }
    avd_kws_hit h[16];
    int n = avd_kws_audio(s->kws, c->data, c->len, c->t_s, c->end_of_talk, h, 16, &err);
    if (n < 0) {
        avd_warn("keyword spotting off for speaker %u: %s", s->key, err.msg);
        avd_kws_free(s->kws);
        s->kws = NULL;
        s->failed = 1;
        return;
    }
    if (n > 0)
        t->pool->fn(t->pool->ud, s->worker, s->key, h, n);
}

/* Takes the next ready spot's whole queue (thread's mutex held). */
static spot_cmd *take_work(spotter *t, avd_spot **who)
{
    avd_spot *s = t->ready_head;
    t->ready_head = s->ready_next;
    if (!t->ready_head)
        t->ready_tail = NULL;
    s->ready = 0;
    spot_cmd *list = s->qhead;
    s->qhead = s->qtail = NULL;
    s->queued_s = 0;
    *who = s;
    return list;
}

static void spotter_main(void *arg)
{
    spotter *t = arg;
    pthread_setname_np(pthread_self(), "avd-spot"); /* top, ps -L; test_daemon_keywords */
    /* A thread's own nice value (Linux: per thread), SPOT_NICE below the
     * daemon's own: the workers run first. */
    id_t tid = (id_t)syscall(SYS_gettid);
    int nice_now = getpriority(PRIO_PROCESS, tid);
    int nice = nice_now + SPOT_NICE > 19 ? 19 : nice_now + SPOT_NICE;
    if (setpriority(PRIO_PROCESS, tid, nice) != 0)
        avd_debug("keyword spotter: cannot lower its priority");
    uv_mutex_lock(&t->mutex);
    for (;;) {
        while (!t->stop && !t->ready_head)
            uv_cond_wait(&t->cond, &t->mutex);
        if (!t->ready_head)
            break; /* stopping, and nothing left */
        avd_spot *s;
        spot_cmd *list = take_work(t, &s);
        uv_mutex_unlock(&t->mutex);
        int removed = 0;
        while (list) {
            spot_cmd *c = list;
            list = c->next;
            if (c->kind == SPOT_AUDIO && !t->stop && !removed)
                spot_hear(t, s, c);
            removed |= c->kind == SPOT_REMOVE;
            free(c);
        }
        if (removed) { /* its last command: the worker holds it no more */
            avd_kws_free(s->kws);
            free(s);
        }
        uv_mutex_lock(&t->mutex);
    }
    uv_mutex_unlock(&t->mutex);
}

/* ==== Worker side ==== */

/* Appends c to the spot's queue, dropping its oldest audio past
 * SPOT_BACKLOG_S, and makes the spot ready. */
static void enqueue(avd_spot *s, spot_cmd *c)
{
    spotter *t = s->thread;
    c->next = NULL;
    uv_mutex_lock(&t->mutex);
    if (s->qtail)
        s->qtail->next = c;
    else
        s->qhead = c;
    s->qtail = c;
    s->queued_s += c->duration_s;
    while (s->queued_s > SPOT_BACKLOG_S && s->qhead && s->qhead->kind == SPOT_AUDIO) {
        spot_cmd *old = s->qhead;
        s->qhead = old->next;
        s->queued_s -= old->duration_s;
        free(old);
        atomic_fetch_add(&avd_stats.keyword_audio_dropped, 1);
    }
    if (!s->qhead)
        s->qtail = NULL;
    if (!s->ready) {
        s->ready = 1;
        s->ready_next = NULL;
        if (t->ready_tail)
            t->ready_tail->ready_next = s;
        else
            t->ready_head = s;
        t->ready_tail = s;
        uv_cond_signal(&t->cond);
    }
    uv_mutex_unlock(&t->mutex);
}

avd_spot *avd_spot_add(avd_spotters *p, const avd_room_keywords *kw, int worker, uint32_t key)
{
    avd_spot *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->kw = kw;
    s->worker = worker;
    s->key = key;
    s->thread = &p->t[atomic_fetch_add(&p->rr, 1) % (unsigned)p->n];
    return s;
}

void avd_spot_audio(avd_spotters *p, avd_spot *s, const uint8_t *opus, size_t len, double t_s,
                    int end_of_talk)
{
    (void)p;
    spot_cmd *c = malloc(sizeof *c + len);
    if (!c)
        return;
    /* Opus packets here are 10-60 ms; the TOC is not worth parsing for a
     * backlog bound: 20 ms each, as voice clients send */
    *c = (spot_cmd){.kind = SPOT_AUDIO, .t_s = t_s, .end_of_talk = end_of_talk, .len = len,
                    .duration_s = len ? 0.02 : 0};
    memcpy(c->data, opus, len);
    enqueue(s, c);
}

void avd_spot_remove(avd_spotters *p, avd_spot *s)
{
    (void)p;
    spot_cmd *c = calloc(1, sizeof *c);
    if (!c)
        return; /* the spot stays allocated: a leak, never a use after free */
    c->kind = SPOT_REMOVE;
    enqueue(s, c);
}

/* ==== Lifetime ==== */

avd_spotters *avd_spotters_start(int n, avd_spot_hits_fn fn, void *ud)
{
    avd_spotters *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    p->n = n > 0 ? n : 1;
    p->fn = fn;
    p->ud = ud;
    p->t = calloc((size_t)p->n, sizeof *p->t);
    if (!p->t) {
        free(p);
        return NULL;
    }
    for (int i = 0; i < p->n; i++) {
        spotter *t = &p->t[i];
        t->pool = p;
        uv_mutex_init(&t->mutex);
        uv_cond_init(&t->cond);
        uv_thread_create(&t->thread, spotter_main, t);
    }
    return p;
}

void avd_spotters_stop(avd_spotters *p)
{
    if (!p)
        return;
    for (int i = 0; i < p->n; i++) {
        spotter *t = &p->t[i];
        uv_mutex_lock(&t->mutex);
        t->stop = 1; /* the queues still run to their ends: audio skipped, spots freed */
        uv_cond_signal(&t->cond);
        uv_mutex_unlock(&t->mutex);
        uv_thread_join(&t->thread);
        uv_mutex_destroy(&t->mutex);
        uv_cond_destroy(&t->cond);
    }
    free(p->t);
    free(p);
}
