/* quality_fold: one held-out fold of the quality measures (issue 19).
 *
 * Shared by tests/bench/bench_quality.c (prints the table) and
 * tests/unit/test_quality_realdata.c (keeps the figures from regressing).
 * A fold: training takes (motion as av_bvh, speech as PCM at 16 kHz) and one
 * test take. The training motion is written as BVH files and built into the
 * fold's library (its W, B fitted there), the model is trained on the
 * training pairs on that library's parameters, the controller is built for
 * the pair; then every row of the table is synthesized for the test speech
 * and measured against the test take's real motion. Deterministic: the same
 * inputs give the same figures.
 */
#ifndef QUALITY_FOLD_H
#define QUALITY_FOLD_H

#include "av_test.h"
#include "av_coupling.h"
#include "av_gen.h"
#include "av_motion_file.h"
#include "av_motion_stats.h"
#include "av_audio_file.h"
#include "av_synth.h"
#include "av_train.h"

#include <math.h>

enum { QF_REAL, QF_OFFLINE, QF_ONLINE, QF_ONLINE_UNSHARP, QF_ONLINE_PAPER_T, QF_BLIND,
       QF_RANDOM, QF_GENERATED, QF_NROWS };
static const char *const qf_row_names[QF_NROWS] = {
    "real motion", "offline (DP)", "online (MDP)", "online, beta 1", "online, paper T",
    "prosody-blind", "random, same S", "generated lib"};

typedef struct qf_row {
    int done;
    av_coupling c;
    av_variety v;
    double hellinger, jump_cm;
} qf_row;

typedef struct qf_result {
    qf_row row[QF_NROWS];
    av_eval_result fig4;
    double test_seconds;
    int segments;
} qf_result;

typedef struct qf_take {
    av_bvh motion;
    float *pcm;
    size_t n;       /* samples at 16 kHz */
} qf_take;

#define QF_RATE 16000
#define QF_LOOK_AHEAD 0.15 /* the daemon's default */

static inline int qf_fail(av_error *err, const char *what)
{
    fprintf(stderr, "quality fold: %s: %s\n", what, err->msg);
    return -1;
}

/* ==== Training ==== */

static inline int qf_library(const qf_take *takes, int n, const char *dir, const av_norm *norm,
                      const char *tag, av_library *lib, av_error *err)
{
    char paths[8][4200];
    const char *in[8];
    for (int i = 0; i < n && i < 8; i++) {
        snprintf(paths[i], sizeof paths[i], "%s/%s%d.bvh", dir, tag, i);
        if (av_bvh_save(&takes[i].motion, paths[i], err) != 0)
            return -1;
        in[i] = paths[i];
    }
    av_library_options lo = {0};
    lo.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    lo.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    lo.norm = norm;
    lo.name = tag;
    return av_library_build(in, n, &lo, NULL, NULL, lib, err);
}

/* The grids of takes[i] against clip i of lib, silence at silence_db. */
static inline int qf_grids(const qf_take *takes, int n, const av_library *lib, double silence_db,
                    const av_grid_options *go, av_grid *g, av_error *err)
{
    for (int i = 0; i < n; i++) {
        av_syllable *syl;
        int nsyl;
        if (av_synth_syllables(takes[i].pcm, takes[i].n, QF_RATE, &syl, &nsyl, err) != 0)
            return -1;
        int rc = av_grid_build(&g[i], lib, i, syl, nsyl, (double)takes[i].n / QF_RATE,
                               silence_db, go, err);
        free(syl);
        if (rc != 0)
            return -1;
    }
    return 0;
}

static inline double qf_silence_db(const qf_take *takes, int n, const av_grid_options *go)
{
    double db = INFINITY;
    for (int i = 0; i < n; i++) {
        av_syllable *syl;
        int nsyl;
        av_error err;
        if (av_synth_syllables(takes[i].pcm, takes[i].n, QF_RATE, &syl, &nsyl, &err) != 0)
            continue;
        double d = av_grid_silence_db(syl, nsyl, go);
        db = d < db ? d : db;
        free(syl);
    }
    return db;
}

static inline int qf_train(const qf_take *train, int ntrain, const av_library *lib, uint64_t seed,
                    av_model *m, av_error *err)
{
    memset(m, 0, sizeof *m);
    m->grid = (av_grid_options)AV_GRID_OPTIONS_DEFAULT;
    m->grid.silence_db = qf_silence_db(train, ntrain, &m->grid);
    m->norm = lib->norm;
    av_grid g[8];
    av_train_seq seq[8];
    memset(g, 0, sizeof g);
    int rc = qf_grids(train, ntrain, lib, m->grid.silence_db, &m->grid, g, err);
    for (int i = 0; i < ntrain; i++)
        seq[i] = (av_train_seq){g[i].n, g[i].x, g[i].y};
    av_train_options to = AV_TRAIN_OPTIONS_DEFAULT;
    to.K = getenv("QF_K") ? atoi(getenv("QF_K")) : 4; /* for tuning by hand */
    to.C = getenv("QF_C") ? atoi(getenv("QF_C")) : 3;
    to.W = 4;
    to.hmm.seed = to.gmm.seed = seed;
    if (rc == 0)
        rc = av_train_model(m, seq, ntrain, &to, NULL, NULL, err);
    if (rc == 0)
        rc = av_model_finish(m, err);
    for (int i = 0; i < ntrain; i++)
        av_grid_free(&g[i]);
    return rc;
}

/* ==== Rows ==== */

/* Random selection with the same smoothness cost: at each end point the next
 * choice is drawn with probability ∝ exp(−S) (continuing: S = 0). */
static inline int qf_random_plays(const av_controller *ctl, const av_succ *succ, const av_library *lib,
                           double seconds, double step, av_play **out)
{
    unsigned long r = 12345;
    int cap = 4096, n = 0;
    av_play *p = malloc((size_t)cap * sizeof *p);
    double t = 0;
    int a = 0, k = 0, first = lib->segments[0].first;
    double *w = malloc((size_t)(ctl->N + 1) * sizeof *w);
    while (t < seconds && n < cap) {
        const int *ef = ctl->policy.end_frame + a * AV_MAX_ENDPOINTS;
        double ft = lib->clips[lib->segments[a].clip].frame_time;
        double total = 0;
        for (int b = 0; b < ctl->N; b++)
            total += w[b] = exp(-av_succ_switch(succ, a, k, b));
        w[ctl->N] = k + 1 < ctl->policy.nend[a] ? 1.0 : 0.0;
        total += w[ctl->N];
        r = r * 6364136223846793005UL + 1442695040888963407UL;
        double u = (double)(r >> 11) / 9007199254740992.0 * total;
        int pick = 0;
        while (pick < ctl->N && (u -= w[pick]) > 0)
            pick++;
        if (pick == ctl->N) {
            k++;
            continue;
        }
        double dur = (ef[k] - first + 1) * ft;
        p[n++] = (av_play){a, first, ef[k], (int)lround(t / step), (int)lround((t + dur) / step) - 1};
        t += dur;
        a = pick;
        k = 0;
        first = lib->segments[a].first;
    }
    free(w);
    *out = p;
    return n;
}

/* Hand speed of the real test motion, for the Hellinger distances. */
static inline int qf_stats(const av_bvh *b, av_motion_stats *st, double *max_jump_m, av_error *err)
{
    av_traj t;
    if (av_traj_compute(b, NULL, "motion", &t, err) != 0)
        return -1;
    av_motion_stats_compute(&t, 0, t.nframes - 1, st);
    *max_jump_m = st->max_jump_m;
    av_traj_free(&t);
    return 0;
}

/* The largest hand jump where one play hands over to the next. */
static inline double qf_transition_jump(const av_bvh *anim, const av_play *plays, int np)
{
    av_traj t;
    av_error err;
    if (av_traj_compute(anim, NULL, "animation", &t, &err) != 0)
        return NAN;
    double worst = 0;
    long f = 0;
    for (int i = 0; i + 1 < np; i++) {
        f += plays[i].last_frame - plays[i].first_frame + 1;
        if (f >= t.nframes)
            break;
        for (int e = 0; e < t.neff; e++) {
            const double *x = &t.pos[((size_t)(f - 1) * t.neff + e) * 3];
            const double *y = &t.pos[((size_t)f * t.neff + e) * 3];
            double d = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                            (x[2] - y[2]) * (x[2] - y[2]));
            worst = d > worst ? d : worst;
        }
    }
    av_traj_free(&t);
    return 100 * worst;
}

static inline int qf_measure_plays(const av_library *lib, const char *libdir, const av_play *plays,
                            int np, double step, const qf_take *test,
                            const av_motion_stats *real, qf_row *row, av_error *err)
{
    av_bvh anim;
    if (av_synth_render(lib, libdir, plays, np, &anim, err) != 0)
        return -1;
    int rc = av_coupling_of(&anim, "animation", test->pcm, test->n, QF_RATE, &row->c, err);
    av_motion_stats st;
    double jump;
    if (rc == 0)
        rc = qf_stats(&anim, &st, &jump, err);
    if (rc == 0) {
        row->hellinger = av_hellinger(st.speed_hist, real->speed_hist, AV_SPEED_BINS);
        row->jump_cm = qf_transition_jump(&anim, plays, np);
        av_synth_variety(plays, np, step, 60, &row->v);
        row->done = 1;
    }
    av_bvh_free(&anim);
    return rc;
}

/* ==== A fold ==== */

typedef struct qf_fold {
    av_library lib, gen;
    av_model m;
    av_controller ctl, ctl_paper, ctl_gen;
    char libdir[4200], gendir[4200];
} qf_fold;

static inline int qf_build(qf_fold *f, const qf_take *train, int ntrain, const char *dir, uint64_t seed,
                    av_error *err)
{
    memset(f, 0, sizeof *f);
    snprintf(f->libdir, sizeof f->libdir, "%s/lib", dir);
    snprintf(f->gendir, sizeof f->gendir, "%s/gen", dir);
    if (qf_library(train, ntrain, dir, NULL, "train", &f->lib, err) != 0 ||
        av_library_save(&f->lib, f->libdir, err) != 0)
        return qf_fail(err, "library");
    if (qf_train(train, ntrain, &f->lib, seed, &f->m, err) != 0)
        return qf_fail(err, "training");
    av_succ_params sp = AV_SUCC_DEFAULTS;
    if (getenv("QF_W_POSE")) /* for tuning by hand; the bench and test set none */
        sp.w_pose = atof(getenv("QF_W_POSE"));
    if (getenv("QF_P_INT"))
        sp.interrupt_penalty = atof(getenv("QF_P_INT"));
    av_states st = av_model_state_space(&f->m);
    if (av_controller_build(&f->ctl, &f->lib, f->libdir, "", &f->m.norm, &st, "", &sp, NULL,
                            NULL, NULL, err) != 0)
        return qf_fail(err, "controller");
    av_model_set_transitions(&f->m, AV_T_CRF_SOFTMAX);
    st = av_model_state_space(&f->m);
    int rc = av_controller_build(&f->ctl_paper, &f->lib, f->libdir, "", &f->m.norm, &st, "", &sp,
                                 NULL, NULL, NULL, err);
    av_model_set_transitions(&f->m, AV_T_HMM);
    if (rc != 0)
        return qf_fail(err, "controller with the paper's T");
    av_gen_options gopt = {1, 0}; /* the embedded default's: seed 1 */
    av_gen_set set;
    st = av_model_state_space(&f->m);
    if (av_gen_generate("humanoid", &gopt, &set, err) != 0)
        return qf_fail(err, "generating the humanoid library");
    rc = av_gen_build(&set, f->gendir, "humanoid", &f->m.norm, NULL, NULL, &f->gen, err);
    av_gen_set_free(&set);
    if (rc != 0 ||
        av_controller_build(&f->ctl_gen, &f->gen, f->gendir, "", &f->m.norm, &st, "", &sp, NULL,
                            NULL, NULL, err) != 0)
        return qf_fail(err, "generated library");
    return 0;
}

static inline void qf_free(qf_fold *f)
{
    av_controller_free(&f->ctl);
    av_controller_free(&f->ctl_paper);
    av_controller_free(&f->ctl_gen);
    av_library_free(&f->lib);
    av_library_free(&f->gen);
    av_model_free(&f->m);
}

/* Fig. 4 on the test take: its motion on the training norm, its speech. */
static inline int qf_fig4(qf_fold *f, const qf_take *test, const char *dir, av_eval_result *res,
                   av_error *err)
{
    av_library tl;
    av_grid g;
    if (qf_library(test, 1, dir, &f->m.norm, "test", &tl, err) != 0)
        return -1;
    int rc = qf_grids(test, 1, &tl, f->m.grid.silence_db, &f->m.grid, &g, err);
    if (rc == 0) {
        av_train_seq s = {g.n, g.x, g.y};
        rc = av_model_evaluate(&f->m, &s, 1, res, err);
        av_grid_free(&g);
    }
    av_library_free(&tl);
    return rc;
}

/* The online controller on the test speech; beta: its belief sharpness. */
static inline int qf_online_beta(const qf_fold *f, const av_model *m, const av_controller *ctl,
                                 const av_library *lib, const char *libdir, const qf_take *test,
                                 const av_motion_stats *real, double beta, qf_row *row,
                                 av_error *err)
{
    av_play *p;
    int np;
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.belief_sharpness = beta;
    av_synth_online_opts o = {.look_ahead_s = QF_LOOK_AHEAD, .gesture = &go};
    if (av_synth_online_ex(m, ctl, lib, test->pcm, test->n, QF_RATE, &o, &p, &np, NULL, NULL,
                           err) != 0)
        return -1;
    int rc = qf_measure_plays(lib, libdir, p, np, f->m.grid.dt, test, real, row, err);
    free(p);
    return rc;
}

static inline int qf_online(const qf_fold *f, const av_model *m, const av_controller *ctl,
                            const av_library *lib, const char *libdir, const qf_take *test,
                            const av_motion_stats *real, qf_row *row, av_error *err)
{
    return qf_online_beta(f, m, ctl, lib, libdir, test, real, AV_BELIEF_SHARPNESS, row, err);
}

static inline int qf_run(const qf_take *train, int ntrain, const qf_take *test, uint64_t seed,
                  qf_result *out)
{
    memset(out, 0, sizeof *out);
    av_error err;
    const char *dir = av_test_tmpdir();
    qf_fold f;
    if (qf_build(&f, train, ntrain, dir, seed, &err) != 0) {
        qf_free(&f);
        return -1;
    }
    out->segments = f.lib.nsegments;
    out->test_seconds = (double)test->n / QF_RATE;
    av_motion_stats real;
    double jump;
    int rc = qf_stats(&test->motion, &real, &jump, &err);
    if (rc == 0 && (rc = av_coupling_of(&test->motion, "real", test->pcm, test->n, QF_RATE,
                                        &out->row[QF_REAL].c, &err)) == 0) {
        out->row[QF_REAL].jump_cm = 100 * jump;
        out->row[QF_REAL].v.distinct_share = NAN;
        out->row[QF_REAL].done = 1;
    }
    av_play *p;
    int np;
    if (rc == 0 && (rc = av_synth_offline(&f.m, &f.ctl, &f.lib, test->pcm, test->n, QF_RATE, &p,
                                          &np, &err)) == 0) {
        rc = qf_measure_plays(&f.lib, f.libdir, p, np, f.m.grid.dt, test, &real,
                              &out->row[QF_OFFLINE], &err);
        free(p);
    }
    if (rc == 0)
        rc = qf_online(&f, &f.m, &f.ctl, &f.lib, f.libdir, test, &real, &out->row[QF_ONLINE], &err);
    if (rc == 0)
        rc = qf_online_beta(&f, &f.m, &f.ctl, &f.lib, f.libdir, test, &real, 1,
                            &out->row[QF_ONLINE_UNSHARP], &err);
    if (rc == 0) {
        av_model_set_transitions(&f.m, AV_T_CRF_SOFTMAX);
        rc = qf_online(&f, &f.m, &f.ctl_paper, &f.lib, f.libdir, test, &real,
                       &out->row[QF_ONLINE_PAPER_T], &err);
        av_model_set_transitions(&f.m, AV_T_HMM);
    }
    if (rc == 0 && f.m.nvariants > 0) { /* the window-0 CRF: transitions alone */
        av_model blind = f.m;
        blind.crf = f.m.variants[0];
        blind.W = 0;
        rc = qf_online(&f, &blind, &f.ctl, &f.lib, f.libdir, test, &real, &out->row[QF_BLIND],
                       &err);
    }
    if (rc == 0) {
        av_succ succ;
        if ((rc = av_succ_init(&succ, &f.lib, &f.ctl.succ, &err)) == 0) {
            np = qf_random_plays(&f.ctl, &succ, &f.lib, out->test_seconds, f.m.grid.dt, &p);
            rc = qf_measure_plays(&f.lib, f.libdir, p, np, f.m.grid.dt, test, &real,
                                  &out->row[QF_RANDOM], &err);
            free(p);
            av_succ_free(&succ);
        }
    }
    if (rc == 0)
        rc = qf_online(&f, &f.m, &f.ctl_gen, &f.gen, f.gendir, test, &real,
                       &out->row[QF_GENERATED], &err);
    if (rc == 0)
        rc = qf_fig4(&f, test, dir, &out->fig4, &err);
    if (rc != 0)
        qf_fail(&err, "measuring");
    qf_free(&f);
    return rc;
}

/* The mean of n runs (the worst loop: the longest of any run). */
static inline void qf_mean(const qf_result *r, int n, qf_result *out)
{
    *out = r[0];
    for (int i = 0; i < QF_NROWS; i++) {
        qf_row *o = &out->row[i];
#define QF_AVG(field)                                  \
        do {                                           \
            double s_ = 0;                             \
            for (int k = 0; k < n; k++)                \
                s_ += r[k].row[i].field;               \
            o->field = s_ / n;                         \
        } while (0)
        QF_AVG(c.r);
        QF_AVG(c.null_mean);
        QF_AVG(c.null_sd);
        QF_AVG(c.z);
        QF_AVG(v.distinct_share);
        QF_AVG(v.worst_window_share);
        QF_AVG(hellinger);
        QF_AVG(jump_cm);
#undef QF_AVG
        for (int k = 0; k < n; k++)
            if (r[k].row[i].v.loop_repeats > o->v.loop_repeats) {
                o->v.loop_repeats = r[k].row[i].v.loop_repeats;
                o->v.loop_period = r[k].row[i].v.loop_period;
            }
    }
    for (int w = 0; w < AV_EVAL_MAXW; w++) {
        double c = 0, h = 0;
        for (int k = 0; k < n; k++)
            c += r[k].fig4.crf[w], h += r[k].fig4.hmm[w];
        out->fig4.crf[w] = c / n;
        out->fig4.hmm[w] = h / n;
    }
    double b = 0;
    for (int k = 0; k < n; k++)
        b += r[k].fig4.blind;
    out->fig4.blind = b / n;
}

/* ==== Takes ==== */

static inline int qf_load(qf_take *t, const char *motion, const char *speech)
{
    av_error err;
    int rate;
    memset(t, 0, sizeof *t);
    if (av_motion_load(&t->motion, motion, &err) != 0 ||
        av_audio_read_all(speech, QF_RATE, &t->pcm, &t->n, &rate, &err) != 0)
        return qf_fail(&err, motion);
    return 0;
}

/* A take of the real data: REL.npy (or REL.bvh when bvh) and speech
 * SPEECH_REL.wav (NULL: REL.wav), both under ../shared/data; skips (77)
 * without them, exits 1 on a bad file. */
static inline void qf_load_data(qf_take *t, const char *rel, const char *speech_rel, int bvh)
{
    char name[160], m[4096], s[4096];
    snprintf(name, sizeof name, "%s.%s", rel, bvh ? "bvh" : "npy");
    strcpy(m, av_test_data(name));
    snprintf(name, sizeof name, "%s.wav", speech_rel ? speech_rel : rel);
    strcpy(s, av_test_data(name));
    if (qf_load(t, m, s) != 0)
        exit(1);
}

/* Frames [from, to) of a take and the speech under them. */
static inline void qf_cut(const qf_take *src, int from, int to, qf_take *out)
{
    memset(out, 0, sizeof *out);
    out->motion = src->motion;
    out->motion.nframes = to - from;
    out->motion.motion = src->motion.motion + (size_t)from * src->motion.nchannels;
    size_t a = (size_t)(from * src->motion.frame_time * QF_RATE);
    size_t b = (size_t)(to * src->motion.frame_time * QF_RATE);
    if (b > src->n)
        b = src->n;
    out->pcm = src->pcm + a;
    out->n = b > a ? b - a : 0;
}

static inline void qf_take_free(qf_take *t)
{
    av_bvh_free(&t->motion);
    free(t->pcm);
}

#endif
