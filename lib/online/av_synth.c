/* av_synth: offline and online synthesis of a recording (see av_synth.h). */
#include "av_synth.h"
#include "av_fileio.h"
#include "av_gesture.h"
#include "av_prosody.h"
#include "av_train.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== Syllables ==== */

typedef struct syl_vec { av_syllable *v; int n, cap; int oom; } syl_vec;

static void keep_syllable(void *user, const av_syllable *s)
{
    syl_vec *sv = user;
    if (sv->n == sv->cap) {
        int cap = sv->cap ? sv->cap * 2 : 256;
        av_syllable *v = realloc(sv->v, (size_t)cap * sizeof *v);
        if (!v) {
            sv->oom = 1;
            return;
        }
        sv->v = v;
        sv->cap = cap;
    }
    sv->v[sv->n++] = *s;
}

int av_synth_syllables(const float *pcm, size_t n, int rate, av_syllable **syl, int *nsyl,
                       av_error *err)
{
    syl_vec sv = {0};
    av_prosody_options po = AV_PROSODY_OPTIONS_DEFAULT;
    po.rate = rate;
    av_prosody *p = av_prosody_new(&po, keep_syllable, &sv, err);
    if (!p)
        return -1;
    int rc = av_prosody_feed_pcm(p, pcm, n, err);
    av_prosody_flush(p);
    av_prosody_free(p);
    if (rc == 0 && sv.oom)
        rc = av_error_set(err, "out of memory for syllables");
    if (rc != 0) {
        free(sv.v);
        return -1;
    }
    *syl = sv.v;
    *nsyl = sv.n;
    return 0;
}

/* ==== Offline ==== */

int av_synth_offline(const av_model *m, const av_controller *ctl, const av_library *lib,
                     const float *pcm, size_t n, int rate, av_play **plays, int *nplays,
                     av_error *err)
{
    av_syllable *syl = NULL;
    int nsyl = 0;
    if (av_synth_syllables(pcm, n, rate, &syl, &nsyl, err) != 0)
        return -1;
    int T = av_grid_steps((double)n / rate, m->grid.dt);
    double *x = malloc((size_t)(T ? T : 1) * AV_NX * sizeof *x);
    double *phi = malloc((size_t)(T ? T : 1) * m->C * sizeof *phi);
    double *gamma = malloc((size_t)(T ? T : 1) * m->K * sizeof *gamma);
    int rc = x && phi && gamma ? 0 : av_error_set(err, "out of memory for %d steps", T);
    if (rc == 0)
        rc = av_grid_prosody(syl, nsyl, m->grid.silence_db, &m->grid, T, x, err);
    if (rc == 0)
        rc = av_model_phi(m, x, T, phi, err);
    if (rc == 0)
        rc = av_crf_posteriors(&m->crf, phi, T, NULL, gamma, NULL, err);
    av_succ succ;
    if (rc == 0)
        rc = av_succ_init(&succ, lib, &ctl->succ, err);
    if (rc == 0) {
        rc = av_dp_synthesize(&succ, ctl->delta, ctl->policy.ell, m->K, gamma, T, plays,
                              nplays, NULL, err);
        av_succ_free(&succ);
    }
    free(syl);
    free(x);
    free(phi);
    free(gamma);
    return rc;
}

/* ==== Online ==== */

int av_synth_online(const av_model *m, const av_controller *ctl, const av_library *lib,
                    const float *pcm, size_t n, int rate, double look_ahead_s,
                    av_play **plays, int *nplays, av_error *err)
{
    av_synth_online_opts o = {.look_ahead_s = look_ahead_s};
    return av_synth_online_ex(m, ctl, lib, pcm, n, rate, &o, plays, nplays, NULL, NULL, err);
}

int av_synth_online_ex(const av_model *m, const av_controller *ctl, const av_library *lib,
                       const float *pcm, size_t n, int rate, const av_synth_online_opts *o,
                       av_play **plays, int *nplays, av_gesture_event **events, int *nevents,
                       av_error *err)
{
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    if (o->gesture)
        go = *o->gesture;
    go.look_ahead_s = o->look_ahead_s;
    go.pitch_from_opus = 0;
    go.rate = rate;
    av_gesture *g = av_gesture_new(m, ctl, lib, &go, err);
    if (!g)
        return -1;
    if (o->style && av_gesture_set_style(g, o->style, av_controller_tone_count(ctl), err) != 0) {
        av_gesture_free(g);
        return -1;
    }
    int nextl = 0;
    size_t chunk = (size_t)rate / 50; /* 20 ms */
    double seconds = (double)n / rate;
    int cap = 256, ne = 0;
    av_gesture_event *ev = malloc((size_t)cap * sizeof *ev);
    int rc = ev ? 0 : av_error_set(err, "out of memory");
    for (size_t off = 0; rc == 0; off += chunk) {
        double t = (double)off / rate;
        if (off < n)
            rc = av_gesture_feed_pcm(g, pcm + off, off + chunk <= n ? chunk : n - off, t, err);
        while (rc == 0 && nextl < o->nlabels && o->labels[nextl].t <= t + 0.02) {
            const av_synth_label *l = &o->labels[nextl++];
            rc = av_gesture_request(g, l->gestures, l->n, l->source, l->t, err);
        }
        if (rc != 0)
            break;
        if (ne + 16 > cap) {
            cap *= 2;
            av_gesture_event *e2 = realloc(ev, (size_t)cap * sizeof *ev);
            if (!e2) {
                rc = av_error_set(err, "out of memory");
                break;
            }
            ev = e2;
        }
        ne += av_gesture_advance(g, t + 0.02, ev + ne, 16);
        if (off >= n && (ne > 0 && ev[ne - 1].start_s > seconds))
            break; /* the animation now covers the whole recording */
        if (off > n + (size_t)rate * 30)
            break; /* a segment longer than 30 s: stop anyway */
        if (off >= n)
            av_gesture_end_of_talk(g);
    }
    av_gesture_free(g);
    if (rc != 0) {
        free(ev);
        return -1;
    }
    /* Each event plays until the next one starts. */
    av_play *p = malloc((size_t)(ne ? ne : 1) * sizeof *p);
    int np = 0;
    double step = m->grid.dt;
    for (int i = 0; p && i < ne && ev[i].start_s < seconds; i++) {
        const av_lib_segment *s = &lib->segments[ev[i].segment];
        double ft = lib->clips[s->clip].frame_time;
        double end = i + 1 < ne ? ev[i + 1].start_s : seconds;
        int frames = (int)lround((end - ev[i].start_s) / ft);
        int first = s->first + ev[i].frame;
        int last = first + (frames > 0 ? frames : 1) - 1;
        if (last > s->last)
            last = s->last;
        p[np++] = (av_play){ev[i].segment, first, last, (int)lround(ev[i].start_s / step),
                            (int)lround(end / step) - 1};
    }
    if (events && p) {
        *events = ev;
        *nevents = ne;
    } else {
        free(ev);
    }
    if (!p)
        return av_error_set(err, "out of memory");
    *plays = p;
    *nplays = np;
    return 0;
}

/* ==== Rendering ==== */

/* The client's blend (client-web/js/figures.js): from the pose held at the
 * transition (frame from − 1) into the new motion over blend_s, weight
 * rising linearly; angles by their shortest difference. */
static void blend_in(av_bvh *out, long from, long to, double blend_s)
{
    int n = (int)lround(blend_s / out->frame_time);
    const double *held = out->motion + (size_t)(from - 1) * out->nchannels;
    for (int k = 0; k < n && from + k < to; k++) {
        double w = (double)(k + 1) / (n + 1);
        double *row = out->motion + (size_t)(from + k) * out->nchannels;
        for (int j = 0; j < out->njoints; j++) {
            const av_bvh_joint *jt = &out->joints[j];
            for (int ch = 0; ch < jt->nchannels; ch++) {
                int col = jt->first_channel + ch;
                double d = row[col] - held[col];
                if (jt->channel[ch] >= AV_CH_XROT)
                    d = remainder(d, 360.0);
                row[col] = held[col] + w * d;
            }
        }
    }
}

int av_synth_render(const av_library *lib, const char *dir, const av_play *plays, int nplays,
                    av_bvh *out, av_error *err)
{
    memset(out, 0, sizeof *out);
    av_bvh *clips = calloc((size_t)lib->nclips, sizeof *clips);
    char *loaded = calloc((size_t)lib->nclips, 1);
    long frames = 0;
    for (int p = 0; p < nplays; p++)
        frames += plays[p].last_frame - plays[p].first_frame + 1;
    int rc = clips && loaded ? 0 : av_error_set(err, "out of memory");
    int base = -1;
    long f = 0;
    for (int p = 0; rc == 0 && p < nplays; p++) {
        int c = lib->segments[plays[p].segment].clip;
        if (!loaded[c]) {
            char *path = av_path_join(dir, lib->clips[c].file);
            rc = path ? av_bvh_load(&clips[c], path, err) : av_error_set(err, "out of memory");
            free(path);
            if (rc != 0)
                break;
            loaded[c] = 1;
        }
        if (base < 0) {
            base = c;
            /* The output takes the first clip's skeleton and frame time. */
            *out = clips[c];
            out->joints = malloc((size_t)clips[c].njoints * sizeof *out->joints);
            out->motion = malloc((size_t)(frames ? frames : 1) * clips[c].nchannels * sizeof(double));
            if (!out->joints || !out->motion) {
                rc = av_error_set(err, "out of memory");
                break;
            }
            for (int j = 0; j < clips[c].njoints; j++) {
                out->joints[j] = clips[c].joints[j];
                out->joints[j].name = strdup(clips[c].joints[j].name);
            }
            out->nframes = 0;
        }
        if (clips[c].nchannels != out->nchannels) {
            rc = av_error_set(err, "clip '%s' has %d channels, the first clip %d: a library "
                              "with several skeletons cannot be rendered as one BVH",
                              lib->clips[c].name, clips[c].nchannels, out->nchannels);
            break;
        }
        long from = f;
        for (int k = plays[p].first_frame; k <= plays[p].last_frame; k++, f++)
            memcpy(out->motion + f * out->nchannels,
                   clips[c].motion + (size_t)k * clips[c].nchannels,
                   (size_t)out->nchannels * sizeof(double));
        int continues = p > 0 && lib->segments[plays[p - 1].segment].clip == c &&
                        plays[p].first_frame == plays[p - 1].last_frame + 1;
        if (from > 0 && !continues) /* frame-continuous plays have no jump to hide */
            blend_in(out, from, f, AV_SYNTH_BLEND_S);
    }
    out->nframes = (int)f;
    for (int c = 0; clips && c < lib->nclips; c++)
        if (loaded[c])
            av_bvh_free(&clips[c]);
    free(clips);
    free(loaded);
    if (rc != 0 || base < 0) {
        if (base >= 0)
            av_bvh_free(out);
        memset(out, 0, sizeof *out);
        return rc != 0 ? -1 : av_error_set(err, "nothing to render");
    }
    return 0;
}

/* ==== Variety ==== */

void av_synth_variety(const av_play *plays, int nplays, double step, double window_s,
                      av_variety *out)
{
    int *seg = malloc((size_t)(nplays ? nplays : 1) * sizeof *seg);
    double *t = malloc((size_t)(nplays ? nplays : 1) * sizeof *t);
    int n = 0;
    for (int i = 0; seg && t && i < nplays; i++) {
        if (n && plays[i].segment == seg[n - 1] &&
            plays[i].first_frame == plays[i - 1].last_frame + 1)
            continue;
        seg[n] = plays[i].segment;
        t[n++] = plays[i].start_step * step;
    }
    av_variety_measure(seg, t, n, window_s, out);
    free(seg);
    free(t);
}
