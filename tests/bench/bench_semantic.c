/* bench_semantic: what the additional inputs (lib/README.md, "Additional inputs")
 * do, on the embedded default (committed model, humanoid library, controller with
 * its gestures and tones) and the BEAT2 take's speech.
 *  1. Tones: the same speech synthesized online once per tone (d = e_m) and
 *     neutral; mean hand speed and spatial extent (RMS distance of the hands
 *     from their mean position) of the rendered motion, and their ratio to
 *     neutral.
 *  2. Keywords: the take's TextGrid words as an instant keyword spotter (a
 *     few words mapped to gestures); the delay from each word's end to the
 *     stroke of the gesture chosen for it, and how many words got one. */
#include "av_test.h"
#include "av_motion_stats.h"
#include "av_audio_file.h"
#include "av_synth.h"
#include "av_textgrid.h"

#include <math.h>
#include <stdlib.h>
#include <strings.h>

#define TRY(x) do { if ((x) != 0) { fprintf(stderr, "bench_semantic: %s\n", err.msg); return 1; } } while (0)

typedef struct env {
    av_model m;
    av_controller ctl;
    av_library lib;
    char *libdir;
    float *pcm;
    size_t n;
    int rate;
} env;

/* Mean hand speed (m/s) and RMS distance (m) of the hands from their mean. */
static int measure(env *e, const av_play *p, int np, double *speed, double *extent,
                   av_error *err)
{
    av_bvh b;
    if (av_synth_render(&e->lib, e->libdir, p, np, &b, err) != 0)
        return -1;
    av_traj t;
    int rc = av_traj_compute(&b, NULL, "synth", &t, err);
    av_bvh_free(&b);
    if (rc != 0)
        return -1;
    av_motion_stats st;
    av_motion_stats_compute(&t, 0, t.nframes - 1, &st);
    *speed = st.mean_speed;
    double acc = 0;
    for (int h = 0; h < t.neff; h++) {
        double mean[3] = {0};
        for (int f = 0; f < t.nframes; f++)
            for (int c = 0; c < 3; c++)
                mean[c] += t.pos[(f * t.neff + h) * 3 + c] / t.nframes;
        for (int f = 0; f < t.nframes; f++)
            for (int c = 0; c < 3; c++) {
                double d = t.pos[(f * t.neff + h) * 3 + c] - mean[c];
                acc += d * d / t.nframes / t.neff;
            }
    }
    *extent = sqrt(acc);
    av_traj_free(&t);
    return 0;
}

static int tones(env *e)
{
    av_error err;
    int M = av_controller_tone_count(&e->ctl);
    printf("Tones: the BEAT2 take's speech (%.1f s) synthesized online per tone\n",
           (double)e->n / e->rate);
    printf("%-10s %12s %8s %12s %8s %7s\n", "tone", "speed m/s", "ratio", "extent cm", "ratio",
           "plays");
    double base_v = 0, base_x = 0;
    double *w = calloc((size_t)M + 1, sizeof *w);
    for (int t = -1; t < M; t++) {
        for (int m = 0; m < M; m++)
            w[m] = m == t;
        av_synth_online_opts o = {.look_ahead_s = 0.15, .style = w};
        av_play *p;
        int np;
        double v, x;
        TRY(av_synth_online_ex(&e->m, &e->ctl, &e->lib, e->pcm, e->n, e->rate, &o, &p, &np,
                               NULL, NULL, &err));
        TRY(measure(e, p, np, &v, &x, &err));
        free(p);
        if (t < 0)
            base_v = v, base_x = x;
        printf("%-10s %12.3f %8.2f %12.1f %8.2f %7d\n",
               t < 0 ? "neutral" : av_controller_tone_name(&e->ctl, t), v, v / base_v, 100 * x,
               x / base_x, np);
    }
    free(w);
    return 0;
}

/* ==== Keywords ==== */

static const char *const KEYWORDS[][2] = {
    {"that", "point"}, {"you", "present"}, {"not", "shake"}, {"very", "spread"},
    {"much", "spread"}, {"whole", "spread"}, {"important", "spread"}, {"think", "nod"},
    {"good", "nod"}, {"okay", "nod"},
};

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int keywords(env *e, const char *tg_path)
{
    av_error err;
    av_textgrid tg;
    TRY(av_textgrid_load(&tg, tg_path, &err));
    const av_tg_tier *words = av_textgrid_tier(&tg, "words");
    if (!words) {
        fprintf(stderr, "bench_semantic: %s has no words tier\n", tg_path);
        return 1;
    }
    int nk = (int)(sizeof KEYWORDS / sizeof KEYWORDS[0]);
    int gid[sizeof KEYWORDS / sizeof KEYWORDS[0]];
    for (int k = 0; k < nk; k++)
        gid[k] = av_controller_gesture_find(&e->ctl, KEYWORDS[k][1]);
    av_synth_label *labels = calloc((size_t)words->n + 1, sizeof *labels);
    int nl = 0;
    for (int i = 0; i < words->n; i++)
        for (int k = 0; k < nk; k++)
            if (gid[k] >= 0 && strcasecmp(words->items[i].text, KEYWORDS[k][0]) == 0)
                labels[nl++] = (av_synth_label){words->items[i].xmax, AV_GESTURE_SRC_KEYWORD, 1,
                                                &gid[k]};
    av_synth_online_opts o = {.look_ahead_s = 0.15, .labels = labels, .nlabels = nl};
    av_play *p;
    av_gesture_event *ev;
    int np, ne;
    TRY(av_synth_online_ex(&e->m, &e->ctl, &e->lib, e->pcm, e->n, e->rate, &o, &p, &np, &ev,
                           &ne, &err));
    /* Each served event answers the latest label before its decision. */
    double *delay = calloc((size_t)nl + 1, sizeof *delay);
    int nd = 0;
    for (int i = 0; i < ne; i++) {
        if (!(ev[i].flags & AV_GESTURE_EV_KEYWORD))
            continue;
        double word = -1;
        for (int l = 0; l < nl; l++)
            if (labels[l].t <= ev[i].decided_s + 0.02)
                word = labels[l].t;
        if (word >= 0)
            delay[nd++] = ev[i].stroke_s - word;
    }
    qsort(delay, (size_t)nd, sizeof *delay, cmp_double);
    double mean = 0;
    for (int i = 0; i < nd; i++)
        mean += delay[i] / nd;
    printf("\nKeywords: %d keyword occurrences in the take (", nl);
    for (int k = 0; k < nk; k++)
        printf("%s%s→%s", k ? ", " : "", KEYWORDS[k][0], KEYWORDS[k][1]);
    printf("), instant spotter\n");
    printf("words that got their gesture: %d of %d\n", nd, nl);
    if (nd)
        printf("delay word end → stroke start: mean %.3f s, median %.3f s, min %.3f s, max "
               "%.3f s\n", mean, delay[nd / 2], delay[0], delay[nd - 1]);
    free(delay);
    free(ev);
    free(p);
    free(labels);
    av_textgrid_free(&tg);
    return 0;
}

int main(void)
{
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    const char *model_path = getenv("AVATAR_FIXTURE_MODEL");
    const char *found = av_test_data("cospeech/beat2_scott_0_1_1.wav");
    if (!ctl_path || !model_path || !found)
        return found ? 1 : 77;
    char *wav = strdup(found);
    char *tg = strdup(av_test_data("cospeech/beat2_scott_0_1_1.TextGrid"));
    env e;
    av_error err;
    TRY(av_controller_load(&e.ctl, ctl_path, &err));
    TRY(av_model_load(&e.m, model_path, &err));
    e.libdir = av_controller_library_dir(&e.ctl, ctl_path);
    TRY(av_library_load(&e.lib, e.libdir, &err));
    TRY(av_audio_read_all(wav, 16000, &e.pcm, &e.n, &e.rate, &err));
    int rc = tones(&e);
    if (rc == 0)
        rc = keywords(&e, tg);
    free(e.pcm);
    free(e.libdir);
    free(wav);
    free(tg);
    av_library_free(&e.lib);
    av_model_free(&e.m);
    av_controller_free(&e.ctl);
    return rc;
}
