/* av_gesture: one speaker's online gesture controller (see av_gesture.h). */
#include "av_gesture.h"
#include "av_loop_guard.h"
#include "av_prosody.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define E AV_MAX_ENDPOINTS
#define MAX_PENDING 64          /* syllables known but not yet on the grid */
#define MAX_PREDICT_STEPS 120   /* α · T^m, m capped (8 s at Δ = 1/15) */
#define SPURT_GAP_S 0.1         /* audio this much after the last ends: a new spurt */
#define MAX_LABEL 64            /* gestures in one label */

struct av_gesture {
    const av_model *model;
    const av_controller *ctl;
    const av_library *lib;
    av_gesture_options opt;
    int K, C;
    double dt;
    /* prosody of the current talk spurt */
    av_prosody *pro;
    double audio_end_s;          /* stream time where the audio fed so far ends */
    double last_f0, last_db;
    av_syllable pending[MAX_PENDING];
    int npending;
    double prev_end_s;           /* end of the last syllable put on the grid */
    double known_s;              /* features are final before this time */
    /* inference */
    av_crf_filter filter;
    long next_step;              /* the next grid step to push */
    double *phi, *alpha, *pred, *tmp;
    /* control */
    int seg, k;                  /* current piece: segment, the end point it stops at */
    int piece_from;              /* clip frame the current piece starts at */
    double piece_end_s;          /* when the current piece ends; < 0: nothing played yet */
    int restart;                 /* the next decision is a fresh start (av_gesture_switch) */
    /* semantic label (lib/README.md, "Additional inputs") */
    int label[MAX_LABEL], nlabel; /* pending gestures; nlabel = 0: none */
    unsigned label_src;
    double label_t;
    int commit_seg;              /* play the clip through this segment first; -1: free */
    /* style: the blend of the value tables, NULL = neutral */
    double *mix, *mix_buf;
    av_loop_guard loops;         /* the segments entered lately */
};

/* ==== Prosody → syllables ==== */

static void on_syllable(void *user, const av_syllable *syl)
{
    av_gesture *g = user;
    if (g->npending == MAX_PENDING) { /* far behind: the oldest is stale anyway */
        memmove(g->pending, g->pending + 1, (MAX_PENDING - 1) * sizeof *g->pending);
        g->npending--;
    }
    g->pending[g->npending++] = *syl;
    if (syl->end > g->known_s)
        g->known_s = syl->end;
}

static void on_hop(void *user, long long hop, double db, double f0)
{
    (void)hop;
    av_gesture *g = user;
    g->last_db = db;
    g->last_f0 = f0;
}

static void end_spurt(av_gesture *g)
{
    if (!g->pro)
        return;
    av_prosody_flush(g->pro);
    av_prosody_free(g->pro);
    g->pro = NULL;
    if (g->audio_end_s > g->known_s)
        g->known_s = g->audio_end_s;
}

static int start_spurt(av_gesture *g, double t, int opus, av_error *err)
{
    end_spurt(g);
    av_prosody_options po = AV_PROSODY_OPTIONS_DEFAULT;
    po.rate = g->opt.rate;
    po.f0 = opus && g->opt.pitch_from_opus ? AV_F0_OPUS : AV_F0_PCM;
    po.time_offset_s = -t; /* syllable times on the stream clock */
    g->pro = av_prosody_new(&po, on_syllable, g, err);
    if (!g->pro)
        return -1;
    av_prosody_set_hop_fn(g->pro, on_hop, g);
    g->audio_end_s = t;
    return 0;
}

/* A packet continues the spurt unless it starts well after its end. */
static int place_audio(av_gesture *g, double t, int opus, av_error *err)
{
    if (!g->pro || t > g->audio_end_s + SPURT_GAP_S)
        return start_spurt(g, t > g->known_s ? t : g->known_s, opus, err);
    return 0;
}

/* Silence inside a spurt is final as soon as the front-end has seen it. */
static void settle(av_gesture *g)
{
    double s = av_prosody_settled_s(g->pro);
    if (s > g->known_s)
        g->known_s = s;
}

/* One Opus packet at t, or (lost) a lost one of `samples` samples, concealed
 * from the next packet's FEC (pkt) when it is given, else by PLC. */
static int feed_opus(av_gesture *g, const unsigned char *pkt, int len, int lost, int samples,
                     double t, av_error *err)
{
    if (place_audio(g, t, 1, err) != 0)
        return -1;
    long long before = av_prosody_hops(g->pro);
    int rc = lost ? av_prosody_feed_opus_fec(g->pro, pkt, len, samples, err)
                         : av_prosody_feed_opus(g->pro, pkt, len, err);
    if (rc != 0)
        return -1;
    g->audio_end_s += (av_prosody_hops(g->pro) - before) * AV_PROSODY_HOP_S;
    settle(g);
    return 0;
}

int av_gesture_feed_opus(av_gesture *g, const unsigned char *pkt, int len, double t,
                         av_error *err)
{
    return feed_opus(g, pkt, len, 0, 0, t, err);
}

int av_gesture_feed_opus_lost(av_gesture *g, const unsigned char *next, int next_len,
                              double duration_s, double t, av_error *err)
{
    return feed_opus(g, next, next_len, 1, (int)(duration_s * g->opt.rate + 0.5), t, err);
}

int av_gesture_feed_pcm(av_gesture *g, const float *pcm, size_t n, double t, av_error *err)
{
    if (place_audio(g, t, 0, err) != 0)
        return -1;
    if (av_prosody_feed_pcm(g->pro, pcm, n, err) != 0)
        return -1;
    g->audio_end_s += (double)n / g->opt.rate;
    settle(g);
    return 0;
}

void av_gesture_end_of_talk(av_gesture *g) { end_spurt(g); }

/* ==== Syllables → grid → belief ==== */

/* Features of the step centred at tc, from the pending syllables. */
static void step_features(av_gesture *g, double tc, double *x)
{
    while (g->npending && g->pending[0].end <= tc) {
        g->prev_end_s = g->pending[0].end;
        memmove(g->pending, g->pending + 1, (size_t)(g->npending - 1) * sizeof *g->pending);
        g->npending--;
    }
    if (g->npending && g->pending[0].start <= tc) {
        av_grid_syllable_x(&g->pending[0], x);
        return;
    }
    /* Silence: the whole gap if the next syllable is known, else so far. */
    double gap_end = g->npending ? g->pending[0].start : tc;
    av_grid_silence_x(gap_end - g->prev_end_s, g->model->grid.silence_db, &g->model->grid, x);
}

static void push_known_steps(av_gesture *g)
{
    double x[AV_NX];
    while ((g->next_step + 0.5) * g->dt < g->known_s) {
        step_features(g, (g->next_step + 0.5) * g->dt, x);
        av_gmm_posterior(&g->model->gmm, x, g->phi);
        const double *a = av_crf_filter_push(&g->filter, g->phi);
        memcpy(g->alpha, a, (size_t)g->K * sizeof *g->alpha);
        g->next_step++;
    }
}

/* b ← b^β / Σ b^β (av_gesture.h: AV_BELIEF_SHARPNESS says why). Scaled by the
 * largest share first, so no power underflows to an all-zero belief. */
static void sharpen(double *b, int K, double beta)
{
    if (beta == 1)
        return;
    double top = 0, z = 0;
    for (int j = 0; j < K; j++)
        top = b[j] > top ? b[j] : top;
    if (!(top > 0))
        return;
    for (int j = 0; j < K; j++)
        z += b[j] = pow(b[j] / top, beta);
    for (int j = 0; j < K; j++)
        b[j] /= z;
}

/* The belief the policy acts on at stream time t: the latest one, carried
 * forward by T, then sharpened. */
static const double *predict(av_gesture *g, double t)
{
    long m = (long)floor(t / g->dt) - (g->next_step - 1);
    if (m > MAX_PREDICT_STEPS)
        m = MAX_PREDICT_STEPS;
    memcpy(g->pred, g->alpha, (size_t)g->K * sizeof *g->pred);
    const double *T = g->model->T;
    for (long s = 0; s < m; s++) {
        for (int j = 0; j < g->K; j++) {
            double v = 0;
            for (int i = 0; i < g->K; i++)
                v += g->pred[i] * T[i * g->K + j];
            g->tmp[j] = v;
        }
        memcpy(g->pred, g->tmp, (size_t)g->K * sizeof *g->pred);
    }
    sharpen(g->pred, g->K, g->opt.belief_sharpness);
    return g->pred;
}

/* ==== Decisions ==== */

static double piece_seconds(const av_gesture *g)
{
    const av_lib_segment *s = &g->lib->segments[g->seg];
    int to = g->ctl->policy.end_frame[g->seg * E + g->k];
    return (to - g->piece_from + 1) * g->lib->clips[s->clip].frame_time;
}

static int piece_first_frame(const av_gesture *g, int seg, int k)
{
    return k == 0 ? g->lib->segments[seg].first : g->ctl->policy.end_frame[seg * E + k - 1] + 1;
}

/* A possible entry into a label's gesture. */
typedef struct entry {
    int inst, frame, seg, k;
    double value;
} entry;

/* The best entry among the label's instances from end point k of segment a
 * (a < 0: nothing plays yet, every instance entered at its window's start
 * for free): S' + the neutral-label value of the sub-segment f'_start falls
 * in (U, or the continue value of the end point before it). */
static entry best_entry(const av_gesture *g, int a, int k, const double *alpha)
{
    const av_semantic *sem = &g->ctl->sem;
    const av_policy *pol = &g->ctl->policy;
    entry best = {.inst = -1, .value = DBL_MAX};
    size_t row = (size_t)(a < 0 ? 0 : a * E + k) * sem->ninst;
    for (int l = 0; l < g->nlabel; l++)
        for (int q = sem->inst_start[g->label[l]]; q < sem->inst_start[g->label[l] + 1]; q++) {
            const av_sem_instance *in = &sem->inst[q];
            entry e = {q, a < 0 ? in->window_first : sem->entry_frame[row + q], 0, 0, 0};
            av_sem_locate(g->lib, pol->nend, pol->end_frame, in->clip, e.frame, &e.seg, &e.k);
            double S = a < 0 ? 0 : sem->entry_S[row + q];
            e.value = S + av_policy_value(pol, e.seg, e.k - 1, alpha, g->mix);
            if (e.value < best.value)
                best = e;
        }
    return best;
}

static av_gesture_event make_event(av_gesture *g, double start, double now, int speaking,
                                   unsigned flags)
{
    av_loop_guard_enter(&g->loops, g->seg); /* every entry into a segment is an event */
    int first = g->lib->segments[g->seg].first;
    return (av_gesture_event){g->seg, g->piece_from - first, start, now, speaking,
                              flags | (speaking ? AV_GESTURE_EV_SPEAKING : 0), -1, -1};
}

/* Serves the pending label if it should be now; 1 if it entered a gesture. */
static int serve_label(av_gesture *g, int a, int k, const double *alpha, double plain,
                       double start, double now, int speaking, av_gesture_event *out)
{
    if (!g->nlabel)
        return 0;
    int request = g->label_src == AV_GESTURE_SRC_REQUEST;
    if (!request && now - g->label_t > g->opt.keyword_expiry_s) {
        g->nlabel = 0; /* the word is long past */
        return 0;
    }
    entry e = best_entry(g, a, k, alpha);
    if (e.inst < 0 || (!request && e.value > plain + g->opt.keyword_cost))
        return 0;
    const av_sem_instance *in = &g->ctl->sem.inst[e.inst];
    unsigned flags = request ? AV_GESTURE_EV_REQUESTED : AV_GESTURE_EV_KEYWORD;
    if (a >= 0 && k + 1 < g->ctl->policy.nend[a])
        flags |= AV_GESTURE_EV_INTERRUPT;
    g->seg = e.seg;
    g->k = e.k;
    g->piece_from = e.frame;
    g->commit_seg = in->stroke_segment;
    g->nlabel = 0;
    *out = make_event(g, start, now, speaking, flags);
    out->gesture = in->gesture;
    out->stroke_s = start + (in->stroke_frame - e.frame) * g->lib->clips[in->clip].frame_time;
    return 1;
}

/* While committed, the clip plays on through the stroke segment; 1 if this
 * decision was forced (a switch into the next segment emits an event). */
static int follow_commit(av_gesture *g, double start, double now, int speaking,
                         av_gesture_event *out, int *emitted)
{
    *emitted = 0;
    if (g->commit_seg < 0)
        return 0;
    const av_lib_segment *s = &g->lib->segments[g->seg];
    if (g->k + 1 < g->ctl->policy.nend[g->seg]) {
        g->k++;
        g->piece_from = g->ctl->policy.end_frame[g->seg * E + g->k - 1] + 1;
        return 1;
    }
    if (g->seg == g->commit_seg || s->next < 0) {
        g->commit_seg = -1; /* the stroke is played: the policy is free again */
        return 0;
    }
    g->seg = s->next;
    g->k = 0;
    g->piece_from = g->lib->segments[g->seg].first;
    *out = make_event(g, start, now, speaking, 0);
    *emitted = 1;
    return 1;
}

static int first_decision(av_gesture *g, double start, double now, int speaking,
                          av_gesture_event *out)
{
    const double *alpha = predict(g, start);
    av_decision d = av_policy_start_mix(&g->ctl->policy, alpha, g->mix);
    if (!serve_label(g, -1, 0, alpha, d.value, start, now, speaking, out)) {
        g->seg = d.segment;
        g->k = 0;
        g->piece_from = g->lib->segments[g->seg].first;
        *out = make_event(g, start, now, speaking, 0);
    }
    g->piece_end_s = start + piece_seconds(g);
    return 1;
}

/* The decision at the end of the current piece; 1 if it emitted an event. */
static int next_decision(av_gesture *g, double now, int speaking, av_gesture_event *out)
{
    double start = g->piece_end_s;
    int emitted = 0;
    if (!follow_commit(g, start, now, speaking, out, &emitted)) {
        const double *alpha = predict(g, start);
        int a = g->seg, k = g->k;
        int banned[AV_LOOP_MAX_PERIOD];
        int nbanned = g->opt.loop_guard ? av_loop_guard_banned(&g->loops, banned) : 0;
        av_decision d = av_policy_decide_avoiding(&g->ctl->policy, a, k, alpha, g->mix, banned,
                                                  nbanned);
        if (d.segment < 0) /* cannot happen with a valid controller; stay put */
            d = (av_decision){a, 0, 0, 0};
        if (serve_label(g, a, k, alpha, d.value, start, now, speaking, out)) {
            emitted = 1;
        } else if (d.continues) {
            g->k = d.end_point;
            g->piece_from = piece_first_frame(g, a, g->k);
        } else {
            unsigned flags = k + 1 < g->ctl->policy.nend[a] ? AV_GESTURE_EV_INTERRUPT : 0;
            g->seg = d.segment;
            g->k = 0;
            g->piece_from = g->lib->segments[g->seg].first;
            *out = make_event(g, start, now, speaking, flags);
            emitted = 1;
        }
    }
    g->piece_end_s = start + piece_seconds(g);
    return emitted;
}

int av_gesture_advance(av_gesture *g, double now, av_gesture_event *out, int max)
{
    if (g->pro && now > g->audio_end_s + g->opt.silence_grace_s)
        end_spurt(g); /* the speaker stopped without saying so */
    if (!g->pro && now - g->opt.silence_grace_s > g->known_s)
        g->known_s = now - g->opt.silence_grace_s;
    push_known_steps(g);
    int speaking = g->pro != NULL;
    int n = 0;
    if (g->piece_end_s < 0 && max > 0) { /* the first choice of the stream */
        n += first_decision(g, (now > 0 ? now : 0) + g->opt.look_ahead_s, now, speaking, out + n);
    } else if (g->restart && max > 0 && g->piece_end_s - g->opt.look_ahead_s <= now) {
        g->restart = 0; /* the first choice after av_gesture_switch, where the piece ends */
        n += first_decision(g, g->piece_end_s, now, speaking, out + n);
    }
    while (n < max && !g->restart && g->piece_end_s >= 0 &&
           g->piece_end_s - g->opt.look_ahead_s <= now)
        n += next_decision(g, now, speaking, out + n);
    return n;
}

double av_gesture_next_due(const av_gesture *g)
{
    if (g->piece_end_s < 0)
        return -INFINITY;
    double due = g->piece_end_s - g->opt.look_ahead_s;
    if (g->pro && g->audio_end_s + g->opt.silence_grace_s < due)
        due = g->audio_end_s + g->opt.silence_grace_s;
    return due;
}

/* ==== Labels and style ==== */

int av_gesture_request(av_gesture *g, const int *gestures, int n, unsigned source, double t,
                       av_error *err)
{
    int G = av_controller_gesture_count(g->ctl);
    if (G == 0)
        return av_error_set(err, "controller for library '%s' has no semantic gestures "
                            "(build it with --gestures)", g->ctl->library_name);
    if (n < 1 || n > MAX_LABEL)
        return av_error_set(err, "a gesture request needs 1 to %d gestures, got %d",
                            MAX_LABEL, n);
    if (source != AV_GESTURE_SRC_KEYWORD && source != AV_GESTURE_SRC_REQUEST)
        return av_error_set(err, "gesture request: unknown source %u", source);
    for (int i = 0; i < n; i++)
        if (gestures[i] < 0 || gestures[i] >= G)
            return av_error_set(err, "gesture index %d out of range (the controller has %d)",
                                gestures[i], G);
    memcpy(g->label, gestures, (size_t)n * sizeof *gestures);
    g->nlabel = n;
    g->label_src = source;
    g->label_t = t;
    return 0;
}

int av_gesture_label_pending(const av_gesture *g) { return g->nlabel > 0; }

int av_gesture_set_style(av_gesture *g, const double *weights, int n, av_error *err)
{
    int M = av_controller_tone_count(g->ctl);
    if (n != M)
        return av_error_set(err, "style: %d weights for a controller with %d tones", n, M);
    double norm = 0, sum = 0;
    for (int m = 0; m < n; m++) {
        if (!(weights[m] >= 0) || !isfinite(weights[m]))
            return av_error_set(err, "style: weight %d (%s) is %g; weights must be finite and "
                                ">= 0", m, av_controller_tone_name(g->ctl, m), weights[m]);
        norm += weights[m] * weights[m];
    }
    if (norm == 0) {
        g->mix = NULL;
        return 0;
    }
    norm = sqrt(norm);
    for (int m = 0; m < n; m++)
        sum += weights[m] / norm; /* d = w / |w|, then the blend d / Σ d */
    g->mix_buf[0] = 0;
    for (int m = 0; m < n; m++)
        g->mix_buf[m + 1] = weights[m] / norm / sum;
    g->mix = g->mix_buf;
    return 0;
}

/* ==== Life ==== */

av_gesture *av_gesture_new(const av_model *model, const av_controller *ctl,
                           const av_library *lib, const av_gesture_options *opt,
                           av_error *err)
{
    av_gesture_options def = AV_GESTURE_OPTIONS_DEFAULT;
    if (ctl->N != lib->nsegments || ctl->K != model->K) {
        av_error_set(err, "controller (%d segments, %d states) does not fit the library (%d) "
                     "or the model (%d)", ctl->N, ctl->K, lib->nsegments, model->K);
        return NULL;
    }
    av_gesture *g = calloc(1, sizeof *g);
    if (!g) {
        av_error_set(err, "out of memory");
        return NULL;
    }
    g->model = model;
    g->ctl = ctl;
    g->lib = lib;
    g->opt = opt ? *opt : def;
    g->K = model->K;
    g->C = model->C;
    g->dt = model->grid.dt;
    g->piece_end_s = -1;
    g->commit_seg = -1;
    g->mix_buf = calloc((size_t)ctl->policy.ntables, sizeof *g->mix_buf);
    g->phi = malloc((size_t)g->C * sizeof *g->phi);
    g->alpha = malloc((size_t)g->K * sizeof *g->alpha);
    g->pred = malloc((size_t)g->K * sizeof *g->pred);
    g->tmp = malloc((size_t)g->K * sizeof *g->tmp);
    if (!g->phi || !g->alpha || !g->pred || !g->tmp || !g->mix_buf) {
        av_error_set(err, "out of memory");
        av_gesture_free(g);
        return NULL;
    }
    if (av_crf_filter_init(&g->filter, &model->crf, err) != 0) {
        av_gesture_free(g);
        return NULL;
    }
    for (int i = 0; i < g->K; i++)
        g->alpha[i] = 1.0 / g->K;
    return g;
}

void av_gesture_free(av_gesture *g)
{
    if (!g)
        return;
    if (g->pro)
        av_prosody_free(g->pro);
    av_crf_filter_free(&g->filter);
    free(g->phi);
    free(g->alpha);
    free(g->pred);
    free(g->tmp);
    free(g->mix_buf);
    free(g);
}

const double *av_gesture_belief(const av_gesture *g, int *K)
{
    if (K)
        *K = g->K;
    return g->alpha;
}

void av_gesture_last_hop(const av_gesture *g, double *f0_hz, double *intensity_db)
{
    *f0_hz = g->last_f0;
    *intensity_db = g->last_db;
}

size_t av_gesture_state_bytes(const av_gesture *g)
{
    size_t n = sizeof *g + (size_t)(g->C + 4 * g->K) * sizeof(double);
    n += (size_t)g->K * g->K * sizeof(double) + (size_t)(g->filter.W * g->C + 3 * g->K) * sizeof(double);
    if (g->pro)
        n += av_prosody_state_bytes(g->pro);
    return n;
}

/* ==== Switching controllers ==== */

/* The speaker keeps its voice (decoder, prosody, pending syllables) and, when
 * the new controller was built for the same model, its belief; the piece now
 * playing plays to its end, and the decision at its end is a fresh start in
 * the new controller (segment ids of another library mean nothing in it). */
int av_gesture_switch(av_gesture *g, const av_model *m, const av_controller *c,
                      const av_library *l, av_error *err)
{
    if (c->N != l->nsegments || c->K != m->K)
        return av_error_set(err, "controller (%d segments, %d states) does not fit the library "
                            "(%d) or the model (%d)", c->N, c->K, l->nsegments, m->K);
    int same = m->K == g->K && m->C == g->C && m->grid.dt == g->dt &&
               strcmp(c->model_hash, g->ctl->model_hash) == 0;
    if (!same) {
        av_crf_filter f;
        double *b[4];
        size_t n[4] = {(size_t)m->C, (size_t)m->K, (size_t)m->K, (size_t)m->K};
        int ok = av_crf_filter_init(&f, &m->crf, err) == 0;
        for (int i = 0; i < 4; i++)
            b[i] = ok ? malloc(n[i] * sizeof(double)) : NULL;
        if (!ok || !b[0] || !b[1] || !b[2] || !b[3]) {
            for (int i = 0; i < 4; i++)
                free(b[i]);
            if (ok)
                av_crf_filter_free(&f);
            return ok ? av_error_set(err, "out of memory") : -1;
        }
        av_crf_filter_free(&g->filter);
        free(g->phi), free(g->alpha), free(g->pred), free(g->tmp);
        g->filter = f;
        g->phi = b[0], g->alpha = b[1], g->pred = b[2], g->tmp = b[3];
        for (int i = 0; i < m->K; i++)
            g->alpha[i] = 1.0 / m->K; /* a new model: back to its prior */
        g->next_step = (long)floor(g->next_step * g->dt / m->grid.dt);
        g->K = m->K;
        g->C = m->C;
        g->dt = m->grid.dt;
    } else {
        g->filter.mu = m->crf.mu; /* the same numbers, in the new copy */
    }
    double *mix = calloc((size_t)c->policy.ntables, sizeof *mix);
    if (!mix)
        return av_error_set(err, "out of memory");
    if (g->mix) /* the tone blend carries over by tone name */
        for (int t = 0; t < av_controller_tone_count(g->ctl); t++) {
            int j = av_controller_tone_find(c, av_controller_tone_name(g->ctl, t));
            if (j >= 0)
                mix[j + 1] = g->mix[t + 1];
        }
    int toned = 0;
    for (int t = 1; t < c->policy.ntables; t++)
        toned |= mix[t] > 0;
    free(g->mix_buf);
    g->mix_buf = mix;
    g->mix = toned ? mix : NULL;
    av_loop_guard_reset(&g->loops); /* segment ids of another library */
    g->nlabel = 0;      /* labels and commitments name the old controller's gestures */
    g->commit_seg = -1;
    g->model = m;
    g->ctl = c;
    g->lib = l;
    if (g->piece_end_s >= 0)
        g->restart = 1;
    return 0;
}
